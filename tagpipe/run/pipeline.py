"""The orchestrator of ``tagpipe run``: ingest → orient → fuse → strokes → bending → dynamics →
energetics → report.

* :func:`run_deployment` runs the stages on one deployment (a path or a
  :class:`~tagpipe.deployment.Deployment` already read) and returns a :class:`DeploymentResult`;
  it writes nothing.  :func:`run_from_fused` starts from a :class:`~tagpipe.stages.fusion.Fused`
  (strokes on) and :func:`run_from_kinematics` from a :class:`~tagpipe.kinematics.Kinematics`
  (dynamics on), as pvlib's ModelChain has ``run_model_from_poa``; all three return the same
  result object.
* :func:`process_deployment` is the unit of work of the batch engine (:mod:`tagpipe.run.batch`): a
  module-level function of picklable arguments that reads the file itself, writes its own outputs
  atomically under ``OUTDIR/<depid>/`` (:mod:`tagpipe.stages.report.core`, :mod:`tagpipe.stages.report.plots`,
  :mod:`tagpipe.stages.report.html`) and
  returns a small frozen :class:`~tagpipe.stages.report.summary.DeploymentSummary`.  Bad input (a
  :class:`~tagpipe.errors.TagpipeError`) gives a summary with ``status="failed"`` and the one-line
  reason; a deployment without strokes gives ``status="no-strokes"`` with an empty per-stroke table
  (header only), the fused series and the overview plot.
* The per-deployment log file around it is the callers' (:mod:`tagpipe.run.logs`).

Damaged records (issue 10): the QC stage (:func:`tagpipe.stages.qc.assess`) finds gaps, clipping, spikes
and tag slips; the orientation table is split at the slips (:func:`_split_at_slips`), clipped and
spiking samples reach the fusion as gaps (:func:`tagpipe.stages.energetics.damage_window.without_faulty_samples`),
and strokes the damage reaches carry ``damaged_data``
(:func:`tagpipe.stages.energetics.damage_window.deployment_damage_window`).

Species (issue 22): the parameter files come from the deployment's species metadata, its id's
prefix or the config (:func:`tagpipe.species.choose_species`); a record of another species than
the file's, or an animal outside the file's calibrated length range, makes every stroke carry the
``outside_calibration`` flag (:func:`tagpipe.species.outside_calibration`).  The plausibility table
(:mod:`tagpipe.stages.energetics.plausibility`) goes to the result, the log, the HDF5 file and the summary; a run
whose model could not hold the tag's speed on most modelled strokes ends ``model-mismatch``.
:func:`outside_calibration` is the older test against the Tursiops calibration alone.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import logging
import math
import os
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from tagpipe.stages.energetics import core as te
from tagpipe.stages.energetics.damage_window import deployment_damage_window
from tagpipe.stages.energetics.inverse_response import band_response
from tagpipe.stages.energetics.sensitivity import PowerSpeedSensitivity, band_sensitivity
from tagpipe.deployment import Deployment, OrientationTable
from tagpipe.errors import TagpipeError, model_errors
from tagpipe.stages.fusion import fuse
from tagpipe.stages.fusion.fused import Fused
from tagpipe.io import read_deployment
from tagpipe.io.columnar_h5 import file_sha256
from tagpipe.kinematics import Kinematics, ModelSeries
from tagpipe.stages.dynamics import build_model
from tagpipe.run.depid import default_depid
from tagpipe.run.executors import effective_workers
from tagpipe.run.manifest import config_digest
from tagpipe.run.run_config import DOLPHIN_CALIBRATION, RunConfig, resolve_parameter_file, run_config_data
from tagpipe.stages.orient.slip_policy import table_after_slips
from tagpipe.stages.strokes import StrokeResult
from tagpipe.stages.strokes.gate import gated_strokes

logger = logging.getLogger(__name__)

__all__ = ["DeploymentResult", "run_deployment", "run_from_fused", "run_from_kinematics",
           "process_deployment", "model_parameters", "outside_calibration"]


@dataclasses.dataclass(frozen=True, eq=False)
class DeploymentResult:
    """Every stage product of one deployment.

    Attributes
    ----------
    deployment : Deployment
        As read (SI units, FRD frame), with any orientation override applied, or the table the
        run split at tag slips (then tag-frame); without sensors when the run started from a
        product without its record (:func:`run_from_fused`, :func:`run_from_kinematics`).
    fused : Fused
        Attitude [rad], depth [m], speed and its 1-σ [m/s] on one time base [s].
    strokes : StrokeResult
        Strokes, glides and ζ(t) [cycles].
    kinematics : Kinematics or None
        Bending profile θ_j(t) [rad] (None without strokes).
    model : ModelSeries or None
        Tag-driven model run: torques [N m], powers [W], forces [N] (None without strokes).
    energetics : tagpipe.stages.energetics.core.EnergeticsTable
        One row per stroke, units in the column names.
    params : tagpipe.model.params.ModelParams
        The morphology the model ran with (after any rescaling).
    sensitivity : tagpipe.stages.energetics.sensitivity.PowerSpeedSensitivity or None
        The power–speed sensitivity of the band [W at m/s].
    outside_calibration : bool
        The species or size is outside what the parameter file was calibrated for.
    stage_seconds : dict of str to float
        Wall time of each stage [s].
    warnings : tuple of str
        Warnings of all stages, in order.
    no_model_reason : str
        Why there is no model run ("" when there is one).
    qc : tagpipe.stages.qc.QCReport or None
        Data-quality findings on the record as read (None when the QC itself failed); strokes
        a gap, clip, spike or tag slip reaches carry ``damaged_data``.
    species : tagpipe.species.SpeciesChoice or None
        Which parameter files the run used and why.
    plausibility : tagpipe.stages.energetics.plausibility.PlausibilityTable or None
        The run's figures against published bounds (None without a model run).
    status_reason : str
        Why the status is not ``ok`` though strokes were modelled (``model-mismatch``).
    swimmer : tagpipe.model.swimmer.SwimmerModel or None
        The deployment's one assembled model animal (its ``fluke.name`` the fluke model chosen);
        None for a strokes-only run.
    """

    deployment: Deployment
    fused: Fused
    strokes: StrokeResult
    kinematics: Kinematics | None
    model: ModelSeries | None
    energetics: te.EnergeticsTable
    params: Any
    sensitivity: PowerSpeedSensitivity | None
    outside_calibration: bool
    stage_seconds: dict
    warnings: tuple[str, ...]
    no_model_reason: str = ""
    qc: Any = None
    species: Any = None
    plausibility: Any = None
    status_reason: str = ""
    swimmer: Any = None

    @property
    def status(self) -> str:
        """``ok``, ``no-strokes`` (none detected, or only sensor noise: ``no_model_reason``) or
        ``model-mismatch`` (``status_reason``)."""
        if not len(self.energetics):
            return "no-strokes"
        return "model-mismatch" if self.status_reason else "ok"


def model_parameters(config: RunConfig, choice=None):
    """The morphology (scaled to the given size) and the gait parameters of the run.

    ``choice`` (:class:`tagpipe.species.SpeciesChoice`) gives the files and the size; without
    it, the config's files (default: the Tursiops ones) and size."""
    from tagpipe.model.gait.params import load_gait_params
    from tagpipe.model.params import load_params, scaled
    from tagpipe.species import DEFAULT_GAIT, DEFAULT_PARAMS

    animal = config.animal
    if choice is None:
        files, length, mass = ((animal.params or DEFAULT_PARAMS, animal.gait or DEFAULT_GAIT),
                               animal.length_m, animal.mass_kg)
    else:
        files, length, mass = (choice.params_file, choice.gait_file), choice.length_m, \
            choice.mass_kg
    params_path = resolve_parameter_file(files[0], field="animal.params")
    with model_errors(params_path):
        params = load_params(params_path)
    if length is not None or mass is not None:
        with model_errors():
            params = scaled(params, length_m=length, mass_kg=mass)
    gait_path = resolve_parameter_file(files[1], field="animal.gait")
    with model_errors(gait_path):
        gait = load_gait_params(gait_path)
    return params, gait


def outside_calibration(params) -> bool:
    """Whether a morphology lies outside the dolphin model's calibration (module docstring)."""
    lo, hi = DOLPHIN_CALIBRATION["length_m"]
    named = str(params.name).startswith(DOLPHIN_CALIBRATION["name_prefix"])
    return not (named and lo <= params.body.length_m <= hi)


def _apply_orientation(deployment: Deployment, config: RunConfig) -> tuple[Deployment, RunConfig]:
    rows = config.orientation.table_deg
    if not rows:
        return deployment, config
    table = np.array(rows, dtype=float)
    table[:, 2:] = np.radians(table[:, 2:])
    logger.info("orientation: the config's table (%d rows) replaces the file's", len(rows))
    fusion = dataclasses.replace(config.fusion, orientation="file")
    return (deployment.replace(orientation=OrientationTable(table)),
            dataclasses.replace(config, fusion=fusion))


def _split_at_slips(deployment: Deployment, config: RunConfig, qc, warnings: list[str]
                    ) -> tuple[Deployment, RunConfig]:
    """The record with the orientation table split at the QC's tag slips, and the config whose
    fusion then applies that table as it stands (:func:`tagpipe.stages.orient.slip_policy.table_after_slips`)."""
    split = table_after_slips(deployment, qc, table_given=bool(config.orientation.table_deg),
                              orientation=config.fusion.orientation, warnings=warnings)
    if split is None:
        return deployment, config
    fusion = dataclasses.replace(config.fusion, orientation="file")
    return split, dataclasses.replace(config, fusion=fusion)


class _Run:
    """What the stages of one run share: the wall time of each stage and the warnings, in order."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self.warnings: list[str] = []

    @contextlib.contextmanager
    def timed(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        yield
        self.seconds[name] = time.perf_counter() - start
        logger.info("%s: %.2f s", name, self.seconds[name])


def _choose_species(deployment: Deployment, config: RunConfig, run: _Run):
    from tagpipe.species import choose_species

    choice = choose_species(deployment, config.animal)
    logger.info("species: %s; gait %s; size: %s", choice.reason, choice.gait_file,
                choice.size_source)
    run.warnings.extend(choice.warnings)
    return choice


def _model_choice(config: RunConfig, choice, with_model: bool, run: _Run):
    """The parameter sets of the chosen species, whether the animal is outside their calibration and
    the deployment's swimmer (None without the model)."""
    from tagpipe.species import outside_calibration as species_outside

    params, gait = model_parameters(config, choice)
    outside, why = species_outside(choice, params.body.length_m)
    if outside and with_model:
        run.warnings.append(f"model: outside calibration: {why}; every stroke is flagged")
    # the deployment's one swimmer, its fluke chosen here (the config's, else the file's)
    swimmer = build_model(params, config.dynamics, path=choice.params_file) if with_model else None
    return params, gait, outside, swimmer


def _record(deployment: Deployment | None) -> Deployment:
    # a run started from a product without its record: the config's [animal] chooses the species
    return deployment if deployment is not None else Deployment(deployment_id="", sensors={})


@model_errors()     # the model's errors end the deployment as tagpipe's (a failed status)
def run_deployment(source: str | os.PathLike | Deployment, config: RunConfig | None = None,
                   *, with_model: bool = True) -> DeploymentResult:
    """Run every stage on one deployment (module docstring); writes nothing.

    ``with_model=False`` stops after the strokes stage (``tagpipe strokes``: the same
    ingest, orientation, QC, fusion and strokes as a full run, no model and no energetics).

    Raises
    ------
    TagpipeError
        Unreadable input, a sensor a stage needs is missing, a bad parameter file.
    """
    cfg = config or RunConfig()
    run = _Run()
    with run.timed("ingest"):
        deployment = source if isinstance(source, Deployment) else read_deployment(
            source, **cfg.input.reader_options())
    run.warnings.extend(deployment.warnings)
    choice = _choose_species(deployment, cfg, run)
    deployment, cfg = _apply_orientation(deployment, cfg)
    with run.timed("qc"):
        qc = _assess(deployment)     # after the override: the QC's orientation check uses its table
        deployment, cfg = _split_at_slips(deployment, cfg, qc, run.warnings)
        measured = deployment
        if qc is not None:
            from tagpipe.stages.energetics.damage_window import without_faulty_samples

            # clipped and spiking samples are gaps to the fusion (the result keeps the record as read)
            measured = without_faulty_samples(deployment, qc)
    params, gait, outside, swimmer = _model_choice(cfg, choice, with_model, run)
    with run.timed("fuse"):
        fused = fuse(measured, cfg.fusion)
    run.warnings.extend(fused.warnings)
    return _from_fused(run, cfg, fused, deployment, qc, choice, params, gait, outside, with_model,
                       swimmer)


@model_errors()
def run_from_fused(fused: Fused, config: RunConfig | None = None, *,
                   deployment: Deployment | None = None, qc=None,
                   with_model: bool = True) -> DeploymentResult:
    """Run the stages from the fused series on: strokes, bending, dynamics, energetics.

    The entry point for a record fused elsewhere, or once for many model settings; on the
    :attr:`DeploymentResult.fused` of :func:`run_deployment` (with its ``deployment`` and ``qc``)
    it gives the same result.

    Parameters
    ----------
    fused : tagpipe.stages.fusion.Fused
        Attitude [rad], depth [m] and speed with its 1-σ [m/s] on one time base [s].
    config : RunConfig, optional
        Its ``[input]``, ``[orientation]`` and ``[fusion]`` have acted already and are not used.
    deployment : Deployment, optional
        The record the series came from: its species metadata and id choose the parameter files
        (:func:`tagpipe.species.choose_species`).  Without it the config's ``[animal]`` decides
        and the result's ``deployment`` holds no sensors.
    qc : tagpipe.stages.qc.QCReport, optional
        The record's QC report; the strokes its damage reaches carry ``damaged_data``.
    with_model : bool
        False: stop after the strokes stage.

    Returns
    -------
    DeploymentResult

    Raises
    ------
    TagpipeError
        A bad parameter file, a field a stage needs is missing.
    """
    cfg = config or RunConfig()
    run, deployment, choice, model = _start_from_series(cfg, deployment, fused, with_model)
    return _from_fused(run, cfg, fused, deployment, qc, choice, *model[:3], with_model, model[3])


def _start_from_series(cfg: RunConfig, deployment: Deployment | None, fused: Fused,
                       with_model: bool):
    """The set-up both in-memory entry points share: the record, its species, the model choice."""
    run = _Run()
    deployment = _record(deployment)
    run.warnings.extend(deployment.warnings)
    choice = _choose_species(deployment, cfg, run)
    model = _model_choice(cfg, choice, with_model, run)
    run.warnings.extend(fused.warnings)
    return run, deployment, choice, model


@model_errors()
def run_from_kinematics(kinematics: Kinematics, config: RunConfig | None = None, *,
                        fused: Fused, strokes: StrokeResult, deployment: Deployment | None = None,
                        qc=None) -> DeploymentResult:
    """Run the stages from the bending profile on: dynamics, energetics.

    Parameters
    ----------
    kinematics : Kinematics
        The bending profile θ_j(t) [rad] and the controller targets, as
        :func:`tagpipe.stages.bending.core.estimate_bending` gives them for ``fused`` and
        ``strokes`` (its meta holds the phase calibration's speeds [m/s]).
    config : RunConfig, optional
        Its ``[animal]``, ``[dynamics]``, ``[bending]`` (the amplitude refinement) and
        ``[energetics]`` act.
    fused : tagpipe.stages.fusion.Fused
        The fused series the kinematics were estimated from.
    strokes : tagpipe.stages.strokes.StrokeResult
        Its strokes (one row of the per-stroke table each).
    deployment, qc : optional
        As for :func:`run_from_fused`.

    Returns
    -------
    DeploymentResult
        As :func:`run_from_fused`'s; it raises as that does.
    """
    cfg = config or RunConfig()
    run, deployment, choice, (params, gait, outside, swimmer) = _start_from_series(
        cfg, deployment, fused, True)
    run.warnings.extend(strokes.warnings)
    return _from_kinematics(run, cfg, kinematics, fused, strokes, deployment, qc, choice, params,
                            gait, outside, swimmer)


def _from_fused(run: _Run, cfg: RunConfig, fused: Fused, deployment: Deployment, qc, choice,
                params, gait, outside: bool, with_model: bool, swimmer) -> DeploymentResult:
    from tagpipe.stages.bending.core import estimate_bending

    with run.timed("strokes"):
        record_species = choice.record_species.latin if choice.record_species else None
        strokes = gated_strokes(fused, cfg.strokes, cfg.gate, record_species or deployment.species)
    run.warnings.extend(strokes.warnings)
    reason = strokes.record.gate_reason
    if len(strokes.strokes) == 0 and not reason:
        reason = "no strokes detected: " + ("; ".join(strokes.warnings) or "no stroking found")
    if reason or not with_model:
        if reason:
            run.warnings.append(reason)
        else:
            reason = "strokes only: the model was not run"
        return _result(run, deployment, fused, strokes, None, None, te.EnergeticsTable.empty(),
                       params, None, outside, qc, choice, None, reason, "", swimmer)
    with run.timed("bending"):
        kin = estimate_bending(fused, strokes, params, gait, cfg.bending, model=swimmer,
                               workers=cfg.dynamics.workers)
    return _from_kinematics(run, cfg, kin, fused, strokes, deployment, qc, choice, params, gait,
                            outside, swimmer)


def _from_kinematics(run: _Run, cfg: RunConfig, kin: Kinematics, fused: Fused,
                     strokes: StrokeResult, deployment: Deployment, qc, choice, params, gait,
                     outside: bool, swimmer) -> DeploymentResult:
    from tagpipe.stages.bending.amplitude_refine import run_model_refined
    from tagpipe.stages.energetics.plausibility import model_mismatch_reason, plausibility_table

    run.warnings.extend(kin.meta.get("warnings", ()))
    with run.timed("dynamics"):
        kin, model = run_model_refined(kin, params, gait, cfg.dynamics, cfg.bending,
                                       swimmer=swimmer)
    run.warnings.extend(model.meta.get("warnings", ()))
    with run.timed("sensitivity"):
        sens = band_sensitivity(swimmer, gait,
                                cfg.energetics, kin, strokes.strokes.speed_mps,
                                workers=effective_workers(cfg.dynamics.workers))
        kin, response = band_response(kin, swimmer, params, gait, cfg.dynamics, cfg.energetics,
                                      (strokes.strokes.t_start_s, strokes.strokes.t_end_s))
    with run.timed("energetics"):
        swimmer_mass, s_wet, rho = _animal_constants(swimmer)
        table = te.stroke_energetics_table(
            strokes.strokes, fused, model, mass_kg=swimmer_mass, wetted_area_m2=s_wet,
            water_density_kg_m3=rho, sensitivity=sens,
            stroke_frequency_hz=strokes.record.record_frequency_hz, outside_calibration=outside,
            config=cfg.energetics, qc=qc, damage_window=deployment_damage_window(
                cfg.energetics, fused, strokes, control=gait.control,
                speed_gain_scale=cfg.dynamics.speed_gain_scale),
            kinematics=kin, tag_model_std=cfg.bending.tag_model_std, response=response)
    plaus = plausibility_table(energetics=table, fused=fused, strokes=strokes, choice=choice,
                               mass_kg=swimmer_mass, quality_flags=te.QUALITY_FLAGS)
    logger.info("plausibility:\n  %s", "\n  ".join(plaus.lines()))
    mismatch = model_mismatch_reason(plaus, str(params.name))
    if mismatch:
        run.warnings.append(mismatch)
    return _result(run, deployment, fused, strokes, kin, model, table, params, sens, outside, qc,
                   choice, plaus, "", mismatch, swimmer)


def _result(run: _Run, deployment, fused, strokes, kin, model, table, params, sens, outside, qc,
            choice, plaus, reason: str, mismatch: str, swimmer) -> DeploymentResult:
    warnings = list(dict.fromkeys(str(w) for w in run.warnings))     # stages repeat their inputs'
    for message in warnings:
        logger.warning("%s", message)
    return DeploymentResult(deployment=deployment, fused=fused, strokes=strokes, kinematics=kin,
                            model=model, energetics=table, params=params, sensitivity=sens,
                            outside_calibration=outside, stage_seconds=run.seconds,
                            warnings=tuple(warnings), no_model_reason=reason,
                            qc=qc, species=choice, plausibility=plaus, status_reason=mismatch,
                            swimmer=swimmer)


def _assess(deployment: Deployment):
    """The record's QC report (:func:`tagpipe.stages.qc.assess`), or None when the QC itself fails: the
    flags are a service to the run, a QC fault must not stop it."""
    from tagpipe.stages.qc import assess

    try:
        return assess(deployment)
    except (TagpipeError, ValueError, FloatingPointError) as exc:
        logger.warning("qc: the data-quality assessment failed (%s); strokes are not checked "
                       "for damaged data", exc)
        return None


def _animal_constants(swimmer) -> tuple[float, float, float]:
    """Mass [kg], wetted area [m²] and water density [kg/m³] of the deployment's swimmer."""
    morph = swimmer.morphology
    return float(morph.mass_kg), float(morph.wetted_area_m2), float(
        swimmer.params.environment.water_density_kg_m3)


def _records(result: DeploymentResult) -> dict[str, Any]:
    from tagpipe.config import to_json_data

    return {"fusion": result.fused.record.as_dict(), "strokes": result.strokes.record.as_dict(),
            "energetics": {"sensitivity": None if result.sensitivity is None
                           else result.sensitivity.as_dict(),
                           "quality_flags": dict(te.QUALITY_FLAGS),
                           "qc_counts": None if result.qc is None else result.qc.counts(),
                           "model_params": result.params.name,
                           "fluke_model": None if result.swimmer is None
                           else result.swimmer.fluke.name,
                           "outside_calibration": result.outside_calibration,
                           "status_reason": result.status_reason,
                           "stage_seconds": to_json_data(result.stage_seconds),
                           "warnings": list(result.warnings)},
            "no_model_reason": result.no_model_reason,
            "species": None if result.species is None else result.species.as_dict(),
            "plausibility": None if result.plausibility is None
            else result.plausibility.as_dict()}


def process_deployment(path: str | os.PathLike, config: RunConfig | None, outdir: str | os.PathLike,
                       *, depid: str | None = None):
    """Process one deployment and write its outputs under ``OUTDIR/<depid>/`` (module docstring).

    Parameters
    ----------
    path : path-like
        The tag file.
    config : RunConfig or None
        None: the defaults.
    outdir : path-like
        Output root.
    depid : str, optional
        Output folder name (the batch engine passes its collision-free id); default
        :func:`tagpipe.run.depid.default_depid`.

    Returns
    -------
    tagpipe.stages.report.summary.DeploymentSummary
    """
    from tagpipe.stages.report import core as report
    from tagpipe.stages.report.summary import (DeploymentSummary, amplitude_summary, glide_fraction,
                                               stroke_totals)

    t0 = time.perf_counter()
    started = _dt.datetime.now(_dt.timezone.utc)
    cfg = config or RunConfig()
    depid = depid or default_depid(path)
    paths = report.output_paths(outdir, depid)
    log_path = paths["log"] if paths["log"].is_file() else None
    chash = config_digest(cfg)
    base = dict(depid=depid, input_path=os.fspath(path), config_hash=chash,
                log_path=None if log_path is None else os.fspath(log_path))
    try:
        sha = file_sha256(path)
    except OSError as exc:
        return DeploymentSummary(status="failed", error=f"{path}: cannot read: {exc.strerror}",
                                 elapsed_s=time.perf_counter() - t0, **base)
    base["input_sha256"] = sha
    try:
        result = run_deployment(path, cfg)
    except TagpipeError as exc:
        logger.error("%s", exc)
        return DeploymentSummary(status="failed", error=str(exc).splitlines()[0],
                                 elapsed_s=time.perf_counter() - t0, **base)
    table = result.energetics
    mass_kg = math.nan if result.swimmer is None else _animal_constants(result.swimmer)[0]
    paths["dir"].mkdir(parents=True, exist_ok=True)
    report.write_strokes_csv(table, paths["strokes_csv"])
    report.write_deployment_h5(
        paths["h5"], depid=depid, input_path=path, config_data=run_config_data(cfg),
        config_hash=chash, started_utc=started, deployment=result.deployment, fused=result.fused,
        strokes_result=result.strokes, energetics=table, kinematics=result.kinematics,
        model=result.model, records=_records(result), quality_flags=te.QUALITY_FLAGS,
        input_sha256=sha)
    plots: tuple[str, ...] = ()
    if cfg.output.plots:
        from tagpipe.stages.report.plots import write_plots

        plots = write_plots(paths["plots"], depid, result.fused, table, result.model)
    totals = stroke_totals(table, mass_kg)
    report_path = None
    if cfg.output.report:
        from tagpipe.stages.report.html import write_report_files

        report_path, figures = write_report_files(
            paths["report"], paths["plots"] if cfg.output.plots else None, plots, depid=depid,
            result=result, config=_with_chosen_files(cfg, result), input_path=path,
            input_sha256=sha, config_hash=chash, started_utc=started, totals=totals)
        plots += figures
    logger.info("%s: %d strokes, outputs in %s", depid, len(table), paths["dir"])
    choice = result.species
    return DeploymentSummary(
        status=result.status, status_reason=result.status_reason,
        species_file=choice.params_file, species_reason=choice.reason,
        **amplitude_summary(result.kinematics),
        **({} if result.plausibility is None else result.plausibility.summary_columns()),
        n_strokes=len(table), n_glides=len(result.strokes.glides),
        duration_s=float(result.fused.time_s[-1] - result.fused.time_s[0]),
        glide_fraction=glide_fraction(result.strokes, len(table)), **totals, report_path=report_path,
        species=result.deployment.species or "", model_params=str(result.params.name),
        fluke_model="" if result.swimmer is None else result.swimmer.fluke.name,
        outside_calibration=result.outside_calibration,
        strokes_csv_path=os.fspath(paths["strokes_csv"]), h5_path=os.fspath(paths["h5"]),
        plot_paths=plots, elapsed_s=time.perf_counter() - t0, n_warnings=len(result.warnings),
        error=None, **base)


def _with_chosen_files(config: RunConfig, result: DeploymentResult) -> RunConfig:
    """``config`` naming the parameter files the run chose (for the report's provenance)."""
    if result.species is None:
        return config
    animal = dataclasses.replace(config.animal, params=result.species.params_file,
                                 gait=result.species.gait_file)
    return dataclasses.replace(config, animal=animal)
