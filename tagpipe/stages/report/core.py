"""Outputs of one deployment (DESIGN §5): the per-stroke CSV, the columnar HDF5 file, the summary.

* ``OUTDIR/<depid>/<depid>.strokes.csv`` — :func:`write_strokes_csv`: one row per stroke, units in
  the column names, no comment lines, empty field for NaN;
* ``OUTDIR/<depid>/<depid>.tagpipe.h5`` — :func:`write_deployment_h5`: groups ``/deployment``
  (metadata; one row per sensor), ``/fused``, ``/strokes`` (the per-stroke table), ``/glides``,
  ``/kinematics`` (the bending profile), ``/model`` (the tag-driven model run, with its cumulative
  works ``joint{j}_work_J``, ``joint{j}_positive_work_J``, ``thrust_work_J``, ``drag_work_J`` and
  ``fluke_loss_J`` from the first sample: a window's work is their difference), each columnar —
  one 1-D dataset per column with a ``units`` attribute, the first column a dimension scale
  (:mod:`tagpipe.io.columnar_h5`) — so plain h5py and
  ``xarray.open_dataset(path, group="strokes", engine="h5netcdf")`` read them; (n, 3) series are
  split into one column per joint (``joint1_torque_Nm`` ...).  Root attributes: provenance
  (tagpipe version, resolved config JSON and its hash, input path/size/sha256, software versions,
  start/end times) and the quality-flag bits;
* ``OUTDIR/summary.csv`` — :func:`write_summary_csv` (in :mod:`tagpipe.stages.report.summary`);
* plots — :mod:`tagpipe.stages.report.plots`;
* ``OUTDIR/<depid>/report.html`` — :mod:`tagpipe.stages.report.html`; ``OUTDIR/index.html`` —
  :mod:`tagpipe.stages.report.index`.

Every file is written under a temporary name and renamed when complete
(:func:`tagpipe.io.atomic.atomic_path`): an error leaves no half-written output.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tagpipe.config import to_json_data
from tagpipe.io.atomic import atomic_path
from tagpipe.io.columnar_h5 import provenance, write_group
from tagpipe.kinematics import Kinematics, ModelSeries
from tagpipe.stages.report.csv_table import write_table_csv
from tagpipe.stages.report.summary import DeploymentSummary, SUMMARY_COLUMNS, write_summary_csv

__all__ = ["DeploymentSummary", "SUMMARY_COLUMNS", "write_summary_csv", "write_strokes_csv",
           "write_deployment_h5", "kinematics_columns", "model_columns", "deployment_columns",
           "output_paths"]

_JOINTS = (1, 2, 3)


def output_paths(outdir: str | os.PathLike, depid: str) -> dict[str, Path]:
    """Where the outputs of deployment ``depid`` go under ``outdir``."""
    d = Path(outdir) / depid
    return {"dir": d, "strokes_csv": d / f"{depid}.strokes.csv", "h5": d / f"{depid}.tagpipe.h5",
            "log": d / f"{depid}.log", "plots": d / "plots", "report": d / "report.html"}


def write_strokes_csv(table, path: str | os.PathLike) -> Path:
    """The per-stroke table as CSV (atomic; header row, no comment lines, NaN as empty)."""
    write_table_csv(table, path)
    return Path(path)


def _split(name: str, values: np.ndarray, unit: str, cols: dict) -> None:
    """A (n, 3) joint series as three columns ``joint{j}_<name>``."""
    for j in _JOINTS:
        cols[f"joint{j}_{name}"] = (values[:, j - 1], unit)


def kinematics_columns(kin: Kinematics) -> dict[str, tuple[np.ndarray, str]]:
    """Columns of the ``/kinematics`` group (time_s first)."""
    cols: dict[str, tuple[np.ndarray, str]] = {
        "time_s": (kin.time_s, "s"),
        "cycle_fraction": (kin.cycle_fraction, "1"),
        "frequency_hz": (kin.frequency_hz, "Hz"),
        "amplitude_scale": (kin.amplitude_scale, "1"),
    }
    _split("bias_rad", np.asarray(kin.bias_rad), "rad", cols)
    _split("angle_rad", np.asarray(kin.joint_angle_rad), "rad", cols)
    _split("rate_rad_s", np.asarray(kin.joint_rate_rad_s), "rad/s", cols)
    cols.update({
        "target_speed_mps": (kin.target_speed_mps, "m/s"),
        "target_speed_std_mps": (kin.target_speed_std_mps, "m/s"),
        "target_pitch_rad": (kin.target_pitch_rad, "rad"),
        "swimming": (np.asarray(kin.swimming, dtype=np.int8), "1"),
    })
    return cols


def model_columns(ms: ModelSeries, fused=None) -> dict[str, tuple[np.ndarray, str]]:
    """Columns of the ``/model`` group (time_s first).

    With ``fused`` (:class:`tagpipe.stages.fusion.fused.Fused`), ``tag_pitch_rad`` is what the
    tag measured — the fused pitch, interpolated onto the model's time base — beside the
    model's torso pitch ``pitch_rad``, the tag signal the model predicts [rad].
    """
    cols: dict[str, tuple[np.ndarray, str]] = {"time_s": (ms.time_s, "s")}
    _split("angle_rad", np.asarray(ms.joint_angle_rad), "rad", cols)
    _split("rate_rad_s", np.asarray(ms.joint_rate_rad_s), "rad/s", cols)
    _split("torque_Nm", np.asarray(ms.joint_torque_Nm), "N m", cols)
    _split("power_W", np.asarray(ms.joint_power_W), "W", cols)
    ff = np.asarray(ms.fluke_force_N)
    cols.update({
        "fluke_angle_rad": (ms.fluke_angle_rad, "rad"),
        "fluke_force_x_N": (ff[:, 0], "N"),
        "fluke_force_z_N": (ff[:, 1], "N"),
        "thrust_N": (ms.thrust_N, "N"),
        "drag_N": (ms.drag_N, "N"),
        "speed_mps": (ms.speed_mps, "m/s"),
        "pitch_rad": (ms.pitch_rad, "rad"),
        **({} if fused is None else {"tag_pitch_rad": (np.interp(
            np.asarray(ms.time_s, float), np.asarray(fused.time_s, float),
            np.asarray(fused.pitch_rad, float), left=np.nan, right=np.nan), "rad")}),
        "notch_heave_m": (ms.notch_heave_m, "m"),
        "amplitude_correction": (ms.amplitude_correction, "1"),
        "valid": (np.asarray(ms.valid, dtype=np.int8), "1"),
    })
    # cumulative integrals from the first sample (a window's work is the difference at its ends)
    if ms.joint_work_J is not None:
        _split("work_J", np.asarray(ms.joint_work_J), "J", cols)
    if ms.joint_positive_work_J is not None:
        _split("positive_work_J", np.asarray(ms.joint_positive_work_J), "J", cols)
    for name in ("thrust_work_J", "drag_work_J", "fluke_loss_J"):
        if getattr(ms, name) is not None:
            cols[name] = (getattr(ms, name), "J")
    return cols


def deployment_columns(deployment) -> dict[str, tuple[np.ndarray, str]]:
    """Columns of the ``/deployment`` group: one row per sensor of the input."""
    names = list(deployment.sensors)
    sensors = [deployment.sensors[n] for n in names]
    return {
        "sensor_index": (np.arange(len(names)), "1"),
        "sensor": (np.array(names, dtype=object), ""),
        "fs_hz": (np.array([np.nan if s.fs_hz is None else s.fs_hz for s in sensors], float), "Hz"),
        "n_samples": (np.array([s.n_samples for s in sensors], np.int64), "1"),
        "duration_s": (np.array([s.duration_s for s in sensors], float), "s"),
        "unit": (np.array([s.unit for s in sensors], dtype=object), ""),
        "original_unit": (np.array([s.original_unit for s in sensors], dtype=object), ""),
        "frame": (np.array([s.frame or "" for s in sensors], dtype=object), ""),
    }


def _deployment_attrs(deployment) -> dict[str, Any]:
    return {
        "deployment_id": deployment.deployment_id,
        "species": deployment.species or "",
        "device": deployment.device or "",
        "start_utc": deployment.start_utc.isoformat() if deployment.start_utc else "",
        "source_format": deployment.source_format or "",
        "duration_s": float(deployment.duration_s),
        "metadata_json": json.dumps(to_json_data(dict(deployment.metadata)), sort_keys=True,
                                    default=str),
        "warnings_json": json.dumps(list(deployment.warnings)),
    }


def write_deployment_h5(path: str | os.PathLike, *, depid: str, input_path: str | os.PathLike,
                        config_data: Mapping[str, Any], config_hash: str,
                        started_utc: _dt.datetime, deployment, fused, strokes_result,
                        energetics, kinematics: Kinematics | None, model: ModelSeries | None,
                        records: Mapping[str, Any], quality_flags: Mapping[str, int],
                        input_sha256: str | None = None) -> Path:
    """Write ``<depid>.tagpipe.h5`` atomically (layout in the module docstring).

    Parameters
    ----------
    path : path-like
    depid : str
        Deployment id (the output folder's name).
    input_path : path-like
        The input file (size and sha256 go into the provenance).
    config_data : mapping
        The resolved run config as plain data; stored as JSON with ``config_hash``.
    config_hash : str
        Hash of the resolved config (:func:`tagpipe.run.manifest.config_digest`).
    started_utc : datetime
        When processing started.
    deployment, fused, strokes_result, energetics
        The stage products (:class:`~tagpipe.deployment.Deployment`,
        :class:`~tagpipe.stages.fusion.Fused`, :class:`~tagpipe.stages.strokes.StrokeResult`,
        :class:`~tagpipe.stages.energetics.core.EnergeticsTable`).
    kinematics, model : optional
        Bending profile and model run; a deployment without strokes has none (the groups are
        written empty with a ``reason`` attribute).
    records : mapping
        Per-stage method records (JSON-ready), stored as ``record_json`` group attributes.
    quality_flags : mapping
        Name → bit of the ``quality`` column.
    input_sha256 : str, optional
        Precomputed hash of the input (else computed here).
    """
    prov = provenance(input_path=None, config=None, started_utc=started_utc)
    prov["config_json"] = json.dumps(config_data, sort_keys=True, default=str)
    prov["config_hash"] = config_hash
    prov["input_path"] = os.fspath(input_path)
    prov["input_size_bytes"] = os.path.getsize(input_path)
    if input_sha256 is None:
        from tagpipe.io.columnar_h5 import file_sha256

        input_sha256 = file_sha256(input_path)
    prov["input_sha256"] = input_sha256
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as h5:
            for key, value in prov.items():
                h5.attrs[key] = value
            h5.attrs["deployment_id"] = depid
            h5.attrs["frame_convention"] = "NED navigation, FRD animal (tagpipe DESIGN §3)"
            h5.attrs["quality_flags_json"] = json.dumps(dict(quality_flags), sort_keys=True)
            write_group(h5, "deployment", deployment_columns(deployment),
                        attrs=_deployment_attrs(deployment))
            write_group(h5, "fused", fused.to_columns(include_sensors=False),
                        attrs={"record_json": records.get("fusion", {}), "fs_hz": fused.fs_hz,
                               **fused.jiggle_attrs()})
            write_group(h5, "strokes", energetics.to_columns(),
                        attrs={"record_json": records.get("strokes", {}),
                               "quality_flags_json": dict(quality_flags),
                               "energetics_json": records.get("energetics", {})})
            write_group(h5, "glides", strokes_result.glides.to_columns())
            if records.get("species") is not None:
                h5.attrs["species_json"] = json.dumps(records["species"], sort_keys=True)
            if records.get("plausibility") is not None:
                from tagpipe.stages.energetics.plausibility import plausibility_columns

                write_group(h5, "plausibility", plausibility_columns(records["plausibility"]),
                            attrs={"table_json": records["plausibility"]})
            reason = records.get("no_model_reason", "")
            if kinematics is not None:
                write_group(h5, "kinematics", kinematics_columns(kinematics),
                            attrs={"record_json": dict(kinematics.meta),
                                   "phase_offset_rad": float(kinematics.phase_offset_rad)})
            else:
                write_group(h5, "kinematics", {}, attrs={"reason": reason})
            if model is not None:
                write_group(h5, "model", model_columns(model, fused),
                            attrs={"record_json": dict(model.meta)})
            else:
                write_group(h5, "model", {}, attrs={"reason": reason})
            # the end time is when the file is complete
            h5.attrs["end_utc"] = _dt.datetime.now(_dt.timezone.utc).isoformat()
    return Path(path)
