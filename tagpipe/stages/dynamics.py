"""Tag-driven model run: the bending profile of :mod:`tagpipe.stages.bending.core` through :mod:`tagpipe.model.solve.driven`.

:func:`run_model` turns a :class:`~tagpipe.kinematics.Kinematics` into the driven run's inputs —
the gait phase ζ_g (with the calibrated offset), amplitude scale, biases, bias gate and spring
frequency as spline knots (the kinematics' time base, decimated to at most ``knot_rate_hz``), the
smoothed fused speed as the speed target and the stroke-averaged fused pitch minus the steady
mean pitch-minus-path angle at that speed as the path-angle target (the controller holds the swim
path, the tag sees the torso) — runs the segmented batch integration and returns a
:class:`~tagpipe.kinematics.ModelSeries` on the kinematics' time base, with the segments, the step,
the invalid segments and the wall time in its meta.  Segments start from the steady states of
:func:`tagpipe.model.solve.driven.steady_start_table` at the speeds the bending calibration used (the
same cached table).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np

from tagpipe.errors import ConfigError, model_errors
from tagpipe.kinematics import Kinematics, ModelSeries
from tagpipe.model.checks import check_fields
from tagpipe.run.executors import effective_workers
from tagpipe.stages.bending.core import calibration_speeds_bl_s

__all__ = ["DynamicsConfig", "run_model", "build_model"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DynamicsConfig:
    """Settings of the tag-driven model run.

    Attributes
    ----------
    segment_s, warmup_s : float
        Kept core and discarded warm-up of each segment [s]; the warm-up is set for strokes at
        ``segment_frequency_hz`` and lengthened by ``segment_frequency_hz / f`` for a record of
        slower median strokes f (never shortened).
    segment_frequency_hz : float
        The stroke frequency the warm-up is set for [Hz]: 10 s are 15 strokes of a dolphin at
        1.5 Hz; a whale's 0.1–0.3 Hz strokes get as many, so that the speed loop has settled
        from the steady start when the core begins, as it has for the dolphin.  The core keeps
        its length in seconds: a segment withdrawn for implausible inputs or a fault takes no
        more of the record than it does for a dolphin.
    min_segment_s : float
        Shortest core when a short record is cut finer to fill one batch (default: never; see
        :class:`tagpipe.model.solve.driven.DrivenConfig` — use with a longer warm-up, e.g. 30 s + 15 s)
        [s]; scaled with ``segment_s`` when the stroke periods lengthen the segments.
    fluke_model : str or None
        Fluke hydrodynamics, one of :data:`tagpipe.model.params.FLUKE_MODEL_OPTIONS` (``ullt``:
        unsteady lifting line with flexible blades; ``quasi-steady``: rigid blades), overriding
        the parameter file's ``fluke_unsteady.model``; unset (default): the file's choice.
    steps_per_cycle : int
        Minimum RK4 steps per stroke cycle [-].
    stability_safety : float
        Step as a fraction of RK4's stability bound [-].
    save_rate_hz : float
        Rate of the integrator samples that are interpolated to the output [Hz].
    knot_rate_hz : float
        Highest rate of the gait schedule's spline knots [Hz].
    steady_start : bool
        Start segments from tabulated steady states (else straight, zero corrections, ramp); a
        record without strokes needs no table (every segment is a glide from a straight start).
    workers : int
        Processes for the segments (and the steady table); 0 (default): automatic, see
        :func:`tagpipe.run.executors.effective_workers` (results do not depend on it: rows are
        independent).
    max_rows : int
        Segments per batch [-].
    speed_gain_scale, path_gain_scale : float
        Factors on the controller gains in the driven run (see
        :class:`tagpipe.model.solve.driven.DrivenConfig`) [-].
    steady_max_cycles : int
        Cap on the steady-state search of the start table [-].
    """

    segment_s: float = 60.0
    warmup_s: float = 10.0
    segment_frequency_hz: float = 1.5
    min_segment_s: float = 60.0
    fluke_model: str | None = None
    steps_per_cycle: int = 100
    stability_safety: float = 0.7
    save_rate_hz: float = 100.0
    knot_rate_hz: float = 25.0
    steady_start: bool = True
    workers: int = 0
    max_rows: int = 64
    speed_gain_scale: float = 0.5
    path_gain_scale: float = 1.0
    steady_max_cycles: int = 40

    def __post_init__(self):
        check_fields(self, {"knot_rate_hz": "> 0", "segment_frequency_hz": "> 0",
                            "workers": "integer >= 0", "steady_max_cycles": "integer >= 1"},
                     table="dynamics", error=ConfigError)
        with model_errors():
            self.driven()       # validates the rest

    def driven(self, stroke_frequency_hz: float | None = None):
        """The :class:`~tagpipe.model.solve.driven.DrivenConfig` part: every DrivenConfig field this
        config has under the same name (the others keep DrivenConfig's defaults), the warm-up
        lengthened to the stroke periods of a record of median stroke frequency
        ``stroke_frequency_hz`` [Hz]."""
        from tagpipe.model.solve.driven import DrivenConfig

        scale = 1.0
        if stroke_frequency_hz and np.isfinite(stroke_frequency_hz) and stroke_frequency_hz > 0:
            scale = max(1.0, self.segment_frequency_hz / stroke_frequency_hz)
        shared = {f.name: getattr(self, f.name) for f in dataclasses.fields(DrivenConfig)
                  if hasattr(self, f.name)}
        return DrivenConfig(**{**shared, "warmup_s": self.warmup_s * scale})


def _table_speeds_bl_s(kin: Kinematics, L: float) -> np.ndarray:
    cal = dict(kin.meta).get("calibration") if kin.meta else None
    if cal and cal.get("speed_mps"):
        return np.round(np.asarray(cal["speed_mps"], dtype=float) / L, 6)
    v = kin.target_speed_mps[kin.swimming] if kin.swimming.any() else kin.target_speed_mps
    return calibration_speeds_bl_s(v / L, length_m=L)


def build_model(model_params=None, config: DynamicsConfig | None = None, *, path=None):
    """The deployment's swimmer, built once and passed to every stage that runs the model.

    The fluke model is chosen here, once: ``config.fluke_model`` when set, else the parameter
    file's ``fluke_unsteady.model``; the swimmer's ``fluke.name`` records the choice.

    Parameters
    ----------
    model_params : tagpipe.model.params.ModelParams, optional
        Default :func:`tagpipe.model.params.default_params`.
    config : DynamicsConfig, optional
    path : path-like, optional
        The parameter file, for error messages.

    Returns
    -------
    tagpipe.model.swimmer.SwimmerModel
    """
    from tagpipe.model.params import default_params
    from tagpipe.model.swimmer import build_swimmer

    cfg = DynamicsConfig() if config is None else config
    with model_errors(path, fields={"fluke_model": "dynamics.fluke_model"}):
        return build_swimmer(default_params() if model_params is None else model_params,
                             cfg.fluke_model)


def run_model(kinematics: Kinematics, model_params=None, gait_params=None,
              config: DynamicsConfig | None = None, *, model=None,
              start_model=None) -> ModelSeries:
    """The tag-driven model run of one deployment (module docstring).

    Parameters
    ----------
    kinematics : Kinematics
        From :func:`tagpipe.stages.bending.core.estimate_bending`.
    model_params : ModelParams, optional
        Default :func:`tagpipe.model.params.default_params`.
    gait_params : SteadyConfig, optional
        Default :func:`tagpipe.model.gait.params.load_gait_params`.
    config : DynamicsConfig, optional
    model : tagpipe.model.swimmer.SwimmerModel, optional
        The deployment's swimmer (:func:`build_model`); default: built from ``model_params``
        and ``config``.
    start_model : tagpipe.model.swimmer.SwimmerModel, optional
        The swimmer whose steady states start the segments (default ``model``): a variant of the
        deployment's swimmer (:mod:`tagpipe.stages.energetics.inverse_response`) starts from the
        deployment's table, which the segments' warm-up forgets, instead of searching its own.

    Returns
    -------
    ModelSeries
        On ``kinematics.time_s``.
    """
    from tagpipe.model.solve.driven import DrivenInputs, driven_run
    from tagpipe.stages.steady import steady_table
    from tagpipe.model.gait.params import load_gait_params

    cfg = DynamicsConfig() if config is None else config
    workers = effective_workers(cfg.workers)
    gp = load_gait_params() if gait_params is None else gait_params
    kin = kinematics
    model = build_model(model_params, cfg) if model is None else model
    fluke = model.fluke.name
    L = model.morphology.length_m
    t = np.asarray(kin.time_s, dtype=float)
    if t.size < 4:
        raise ConfigError("the kinematics hold fewer than 4 samples", field="time_s")
    rate = 1.0 / float(np.median(np.diff(t)))
    step = max(1, int(np.ceil(rate / cfg.knot_rate_hz - 1e-6)))
    idx = np.arange(0, t.size, step)
    if idx[-1] != t.size - 1:
        # keep the knot grid uniform and covering the record: one knot past the end
        idx = np.append(idx, idx[-1] + step)
    tk = t[0] + (t[1] - t[0]) * idx
    pick = lambda a: np.interp(tk, t, np.asarray(a, dtype=float))  # noqa: E731
    zeta = kin.gait_cycle_fraction if kin.gait_cycle_fraction is not None else (
        kin.cycle_fraction + kin.phase_offset_rad / (2 * np.pi))
    gate = kin.bias_gate if kin.bias_gate is not None else kin.swimming.astype(float)
    f_s = kin.spring_frequency_hz if kin.spring_frequency_hz is not None else (
        gp.gait.frequency_hz(kin.target_speed_mps / L))
    speed = pick(kin.target_speed_mps)
    table = None
    if cfg.steady_start and kin.swimming.any():
        table = steady_table(model if start_model is None else start_model, gp,
                             _table_speeds_bl_s(kin, L), workers=workers,
                             max_cycles=cfg.steady_max_cycles)
        pmp = np.interp(speed, table.speed_mps, table.mean_pitch_rad - table.path_angle_rad)
    else:
        pmp = np.zeros_like(speed)
    # the guard: implausible knots are repaired for the run and their segments withdrawn after it
    inputs, implausible = DrivenInputs.screened(
        L, time_s=tk, cycle_fraction=pick(zeta), amplitude_scale=pick(kin.amplitude_scale),
        bias_rad=np.stack([pick(kin.bias_rad[:, j]) for j in range(3)], axis=1),
        bias_gate=pick(gate), frequency_hz=pick(f_s), target_speed_mps=speed,
        target_path_angle_rad=pick(kin.target_pitch_rad) - pmp)
    freq = np.asarray(kin.frequency_hz, dtype=float)[np.asarray(kin.swimming, dtype=bool)]
    freq = freq[np.isfinite(freq) & (freq > 0)]
    driven = cfg.driven(float(np.median(freq)) if freq.size else None)
    if dict(kin.meta or {}).get("amplitude", {}).get("source") == "tag":
        from dataclasses import replace

        # the tag sets the amplitude: the speed loop must not pull it to the fused speed
        driven = replace(driven, speed_gain_scale=0.0)
    res = driven_run(model, inputs, gp, driven, start_table=table, output_time_s=t,
                     workers=workers)
    res = inputs.withdraw(res, implausible)
    meta = dict(res.meta)
    meta.update({"fluke_model": fluke, "knot_spacing_s": float(tk[1] - tk[0]),
                 "config": {k: getattr(cfg, k) for k in cfg.__dataclass_fields__},
                 "segment_s": driven.segment_s, "warmup_s": driven.warmup_s,
                 "steady_table_speeds_mps": None if table is None else table.speed_mps.tolist(),
                 "steady_table_converged": None if table is None else table.converged.tolist()})
    cal_fluke = dict(kin.meta).get("fluke_model") if kin.meta else None
    if cal_fluke is not None and cal_fluke != fluke:
        log.warning("the bending phase was calibrated with fluke model %s, the run uses %s",
                    cal_fluke, fluke)
    valid = res.valid & np.all(np.isfinite(res.joint_torque_Nm), axis=1)
    return ModelSeries.from_result(res, time_s=t, valid=valid, meta=meta)
