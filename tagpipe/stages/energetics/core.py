"""Per-stroke energetics of a deployment: the model's work and power per fluke stroke, beside the
tag's own measures and the acceleration proxies.

:func:`stroke_energetics_table` takes the detected strokes (:class:`~tagpipe.stages.strokes.StrokeTable`),
the fused kinematics (:class:`~tagpipe.stages.fusion.Fused`) and the tag-driven model run
(:class:`~tagpipe.kinematics.ModelSeries`) and returns an :class:`EnergeticsTable`, one row per
stroke.  The physical definitions (joint power and work, thrust, drag, efficiency, Strouhal number,
drag coefficient, cost of transport) are DESIGN §4.7's and live in
:mod:`tagpipe.model.energetics`; this module only cuts the series into strokes and calls them.

Cutting into strokes
--------------------
Each stroke [t_start, t_end] takes the model samples strictly inside it plus the series linearly
interpolated *at* both ends, so the integrals run exactly from the stroke's start to its end.
Strokes of different lengths are batched by padding every row with copies of its last sample:
a zero-length interval adds nothing to a trapezoid or to W⁺/W⁻, so padding is exact.

Works and powers come from the model's own cumulative integrals (∫P_j dt, ∫max(P_j, 0) dt, ∫T U dt,
∫D U dt, integrated with its states) when the :class:`ModelSeries` carries them — differences at the
stroke ends — and from the output samples otherwise (:func:`_from_integrals`).

Speed and the power band
------------------------
``speed_mps`` is the fused (tag) speed over the stroke, ``model_speed_mps`` the model's
centre-of-mass speed; Strouhal number, drag coefficient and cost of transport use the model's (they
are model quantities; the controllers hold it on the fused speed).  The speed's 1-σ is propagated to
the powers to first order::

    σ_P = |P| · n(Ū) · σ_U / Ū,         n = d ln P / d ln U,

with ``n`` from the model itself (:mod:`tagpipe.stages.energetics.sensitivity`).  σ_U of a stroke is the mean of
the smoother's per-sample σ over the stroke: the smoother's errors are correlated over far longer
than a stroke, so averaging does not shrink them.  With the gait-law amplitude the band is
``P ∓ σ_P`` (``*_lo_W``, ``*_hi_W``), with the parameter priors added in quadrature when the
run measured their response; with the tag's amplitude it is the Monte Carlo band of
:mod:`tagpipe.stages.energetics.bands` (amplitude σ, the model's per-stroke σ, the fused speed's
level and the priors through the inverse, :mod:`tagpipe.stages.energetics.inverse_response`).

Quality
-------
``quality`` carries the stroke detector's bits and those of the energetics and the amplitude
(:data:`tagpipe.stages.schema.QUALITY_FLAGS`, the table's columns :data:`tagpipe.stages.schema.ENERGETICS`).  Model columns of a stroke with any invalid model sample are
NaN *and* flagged ``model_invalid``; an efficiency that is not meaningful is NaN *and* flagged
``efficiency_undefined``.  A NaN in this table always has a flag that says why.  ``damaged_data``
marks a stroke that a damaged stretch of the record found by :func:`tagpipe.stages.qc.assess` reaches (a NaN
gap, a clipped plateau, a spike or the margin around a tag slip; :data:`DAMAGE_KINDS`): by overlap,
through the zero-phase filters of the fusion and the stroke detector (``damage_reach_s``), or
through the model's state and controllers (``damage_memory_strokes``; :mod:`tagpipe.stages.energetics.damage_window`).
Its values are computed as usual but rest on repaired or interpolated sensor data.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from tagpipe.stages.energetics.bands import amplitude_power_bands, deployment_rel_std
from tagpipe.stages.energetics.damage_window import DAMAGE_KINDS, damaged_strokes
from tagpipe.errors import ConfigError
from tagpipe.kinematics import ModelSeries
from tagpipe.model.checks import check_fields
from tagpipe.model import energetics as me
from tagpipe.stages.energetics.proxies import msa, odba, vedba
from tagpipe.stages.energetics.sensitivity import PowerSpeedSensitivity
from tagpipe.stages.schema import ENERGETICS, ENERGETICS_FLAGS, MODEL_COLUMNS, QUALITY_FLAGS
from tagpipe.stages.strokes.table import ColumnTable, StrokeTable
from tagpipe.units import G0

logger = logging.getLogger(__name__)

__all__ = ["DAMAGE_KINDS", "ENERGETICS_FLAGS", "QUALITY_FLAGS", "EnergeticsConfig", "EnergeticsTable",
           "damaged_strokes", "stroke_energetics_table", "stroke_proxies_g", "fluke_efficiency"]


@dataclasses.dataclass(frozen=True)
class EnergeticsConfig:
    """Settings of the per-stroke energetics.

    Attributes
    ----------
    band_method : {"steady", "glide"}
        How ``n = d ln P / d ln U`` of the power band is obtained (module docstring).
    band_speeds : int
        Speeds of the ``glide`` method (≥ 2) [-].
    band_speed_spread : float
        The ``glide`` speeds span at least ±this fraction around the median stroke speed [-].
    min_power_fraction : float
        η is reported where ⟨Σ P_j⟩ > this × ⟨Σ |P_j|⟩ [-] (tagpipe.model.energetics).
    max_speed_rel_std : float
        ``speed_uncertain`` when σ_U / U exceeds this [-].
    max_speed_mismatch : float
        ``model_speed_mismatch`` when |Ū_model − U| > this × U + 2 σ_U [-].
    proxy_highpass_fraction : float
        ODBA/VeDBA high-pass cut-off as a fraction of the record's stroke frequency [-].
    damage_reach_s : float or None
        ``damaged_data`` reaches this far before and after a damaged interval (the support of
        the fusion's and the stroke detector's zero-phase filters); None: derived from the run,
        ``2 / f_attitude + 2 / f_band`` (:mod:`tagpipe.stages.energetics.damage_window`; 43 s with a gyroscope)
        [s].
    damage_memory_strokes : float or None
        ``damaged_data`` also marks this many strokes after a damaged interval's reach within
        the same model segment (the driven run's state and controllers carry the damage); None:
        derived from the speed loop's settling to 2 % with the run's gains
        (:mod:`tagpipe.stages.energetics.damage_window`; 61 strokes at K_P = 4, K_I = 0.5) [-].
    prior_mass_rel_std : float
        Relative σ of the animal's mass in the power band (:mod:`tagpipe.stages.energetics.bands`):
        0.10, assumed — adults of one length differ in mass by body condition (blubber) by about
        this much; 0 for an animal of known mass [-].
    prior_fluke_area_rel_std : float
        Relative σ of the fluke's area at its aspect ratio: 0.10, assumed — the parameter sets'
        areas are single published or allometric animals [-].
    prior_stiffness_rel_std : float
        Relative σ of the ball-vertebra stiffness: 0.30, assumed — the stiffnesses are assumed
        values (``[spring]`` of the parameter files) and their frequency law a calibration with
        σ 1 on the exponent [-].
    band_model_rel_std : float
        Relative σ of the model's reconstruction of one stroke in the tag-driven band
        (:mod:`tagpipe.stages.energetics.bands`) [-].  Calibration: model-driven synthetic
        deployment, 30 min, ``--amplitude-variation 0.3``, seed 11 (never the acceptance seeds
        1–3), with and without a speed sensor, priors 0 (the synthetic animal is the parameter
        set), ``[bending] tag_model_std = 0.025``: the smallest of 0, 0.02, 0.03, 0.04 whose
        joint-power ±3σ band holds ≥ 97 % of the true strokes in both files with a margin:
        0.03 (±1σ 0.708 / 0.756, ±3σ 0.974 / 0.972; 0.02: ±3σ 0.970 / 0.969, at the bar; 0:
        0.966 / 0.963); σ 0.01, the grid's step.
    response_windows : int
        Stretches of the record the band's inverse response is measured on
        (:mod:`tagpipe.stages.energetics.inverse_response`); 0: no response runs, the band
        without the priors (and, tag-driven, without the fused speed's level) [-].
    response_window_s : float
        Length of each stretch, × ``[dynamics] segment_frequency_hz`` / f for strokes slower
        than that, as the driven run's segments [s].
    """

    band_method: str = "steady"
    band_speeds: int = 3
    band_speed_spread: float = 0.2
    min_power_fraction: float = me.MIN_POWER_FRACTION
    max_speed_rel_std: float = 0.5
    max_speed_mismatch: float = 0.15
    proxy_highpass_fraction: float = 0.5
    damage_reach_s: float | None = None
    damage_memory_strokes: float | None = None
    prior_mass_rel_std: float = 0.10
    prior_fluke_area_rel_std: float = 0.10
    prior_stiffness_rel_std: float = 0.30
    band_model_rel_std: float = 0.03
    response_windows: int = 1
    response_window_s: float = 90.0

    def prior_rel_std(self) -> dict:
        """Prior parameter name → relative σ [-] (:data:`tagpipe.stages.energetics.inverse_response.PARAMETERS`)."""
        return {"mass": self.prior_mass_rel_std, "fluke_area": self.prior_fluke_area_rel_std,
                "stiffness": self.prior_stiffness_rel_std}

    def __post_init__(self):
        def check(cond, field, msg):
            if not cond:
                raise ConfigError(msg, field=f"energetics.{field}")

        check(self.band_method in ("steady", "glide"), "band_method", "must be 'steady' or 'glide'")
        check_fields(self, {"band_speeds": "integer >= 2", "band_speed_spread": "(0, 1)",
                            "min_power_fraction": "[0, 1)", "max_speed_rel_std": "> 0",
                            "max_speed_mismatch": "> 0", "proxy_highpass_fraction": "(0, 1)",
                            "damage_reach_s": ">= 0 or None",
                            "damage_memory_strokes": ">= 0 or None",
                            "prior_mass_rel_std": "[0, 1)", "prior_fluke_area_rel_std": "[0, 1)",
                            "prior_stiffness_rel_std": "[0, 1)", "band_model_rel_std": "[0, 1)",
                            "response_windows": "integer >= 0", "response_window_s": "> 0"},
                     table="energetics", error=ConfigError)


@dataclasses.dataclass(frozen=True, eq=False)
class EnergeticsTable(ColumnTable):
    """One row per stroke: kinematics from the tag, energetics from the model, proxies.

    Units are in the column names; ``1`` = dimensionless.

    Columns
    -------
    stroke, t_start_s, t_end_s, duration_s, frequency_hz
        From the stroke detector.
    speed_mps, speed_std_mps, depth_m, pitch_deg
        Fused speed (mean and 1-σ over the stroke), depth, pitch (+ nose up).
    model_speed_mps, distance_m
        Model centre-of-mass speed ⟨U⟩ and ∫U dt.
    fluke_amplitude_m, strouhal
        Peak-to-peak fluke-notch heave (model) and f A / ⟨U⟩.
    thrust_N, drag_N, drag_coefficient
        ⟨T⟩, ⟨D⟩ (DESIGN §4.7) and ⟨D⟩ / (½ ρ ⟨U⟩² S_wet).
    thrust_power_W, drag_power_W, joint_power_W
        ⟨T U⟩, ⟨D U⟩, ⟨Σ_j P_j⟩.
    positive_work_J, negative_work_J
        Σ_j W⁺_j, Σ_j W⁻_j.
    efficiency
        P_T / ⟨Σ P_j⟩ where meaningful, else NaN (flag ``efficiency_undefined``).
    fluke_efficiency
        The fluke's Froude efficiency W_T / (W_T + L_fluke) (:func:`fluke_efficiency`), the
        quantity published fluke-efficiency estimates describe; NaN with η, or where the fluke's
        work on the water is not positive (flag ``efficiency_undefined``), or when the model series
        carries no fluke-loss integral (a :class:`ModelSeries` built without one).
    cost_of_transport_J_per_kg_m
        ⟨Σ P_j⟩ / (M ⟨U⟩).
    thrust_power_lo_W, thrust_power_hi_W, joint_power_lo_W, joint_power_hi_W,
    positive_work_lo_J, positive_work_hi_J
        ±1-σ band: first order from the speed uncertainty (gait-law amplitude), or from the
        amplitude's σ (tag-driven amplitude, :mod:`tagpipe.stages.energetics.bands`).
    thrust_power_speed_exponent, joint_power_speed_exponent
        n = d ln P / d ln U used for the band.
    odba_g, vedba_g, msa_g
        Means of the proxies over the stroke [g].
    joint{j}_power_W, positive_work_joint{j}_J, negative_work_joint{j}_J
        Per active joint j = 1..3.
    amplitude_scale, amplitude_scale_std, amplitude_source, tag_pitch_amplitude_rad,
    model_pitch_amplitude_rad, tag_signal_residual
        The stroke's amplitude and the tag signal against the model's
        (:mod:`tagpipe.stages.bending.amplitude_columns`).
    model_valid_fraction
        Share of the stroke's model samples marked valid.
    quality
        Bit flags of :data:`QUALITY_FLAGS`.
    """

    COLUMNS: ClassVar[Mapping[str, str]] = ENERGETICS.columns
    INTEGER: ClassVar[tuple[str, ...]] = ENERGETICS.integer
    TEXT: ClassVar[tuple[str, ...]] = ENERGETICS.text

    def flagged(self, flag: str) -> np.ndarray:
        """Rows carrying quality flag ``flag`` (a key of :data:`QUALITY_FLAGS`)."""
        return (self.columns["quality"] & QUALITY_FLAGS[flag]) != 0


# ----------------------------------------------------------------------------------------------
# cutting series into strokes

def _stroke_windows(time_s: np.ndarray, t0: np.ndarray, t1: np.ndarray):
    """Index windows: for each stroke the samples strictly inside (t0, t1), as a padded (S, T)
    gather index plus per-row counts; the interpolated end points are added by the caller."""
    i0 = np.searchsorted(time_s, t0, side="right")
    i1 = np.searchsorted(time_s, t1, side="left")
    count = np.maximum(i1 - i0, 0)
    width = int(count.max()) if count.size else 0
    k = np.arange(width)
    idx = i0[:, None] + np.minimum(k[None, :], np.maximum(count[:, None] - 1, 0))
    return np.clip(idx, 0, max(time_s.size - 1, 0)), count


def _cut(time_s: np.ndarray, values: np.ndarray, t0: np.ndarray, t1: np.ndarray):
    """``values`` (n, ...) on each stroke: (S, T+2, ...) from t0 to t1 and the matching times.

    Rows are padded with their last sample (t1), which leaves every integral unchanged.
    """
    idx, count = _stroke_windows(time_s, t0, t1)
    v = np.asarray(values, dtype=float)
    flat = v.reshape(v.shape[0], -1)
    ends = np.stack([np.stack([np.interp(t, time_s, flat[:, c]) for c in range(flat.shape[1])], -1)
                     for t in (t0, t1)])                                   # (2, S, C)
    inner = flat[idx]                                                       # (S, W, C)
    width = idx.shape[1]
    pad = np.arange(width)[None, :] >= count[:, None]                       # (S, W)
    inner = np.where(pad[..., None], ends[1][:, None, :], inner)
    out = np.concatenate([ends[0][:, None, :], inner, ends[1][:, None, :]], axis=1)
    tt = np.where(pad, t1[:, None], time_s[idx])
    times = np.concatenate([t0[:, None], tt, t1[:, None]], axis=1)
    return times, out.reshape(out.shape[:2] + v.shape[1:])


def _interval_means(time_s: np.ndarray, values: np.ndarray, t0: np.ndarray, t1: np.ndarray):
    """NaN-ignoring mean of the samples with t0 ≤ t < t1 (rows of ``values``)."""
    v = np.asarray(values, dtype=float)
    i0 = np.searchsorted(time_s, t0, side="left")
    i1 = np.searchsorted(time_s, t1, side="left")
    ok = np.isfinite(v)
    cs = np.concatenate([[0.0], np.cumsum(np.where(ok, v, 0.0))])
    cn = np.concatenate([[0], np.cumsum(ok)])
    n = cn[i1] - cn[i0]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, (cs[i1] - cs[i0]) / np.maximum(n, 1), np.nan)


def stroke_proxies_g(fused, strokes: StrokeTable, stroke_frequency_hz: float | None,
                     config: EnergeticsConfig | None = None) -> dict[str, np.ndarray]:
    """Per-stroke means of ODBA, VeDBA (FIR high-pass at ``proxy_highpass_fraction`` of the stroke
    frequency) and MSA [g] over the strokes' intervals (:mod:`tagpipe.stages.energetics.proxies`)."""
    cfg = config or EnergeticsConfig()
    a = np.asarray(fused.accel_mps2, dtype=float)
    t0, t1 = np.asarray(strokes.t_start_s), np.asarray(strokes.t_end_s)
    f = stroke_frequency_hz
    if f is None or not np.isfinite(f) or f <= 0:
        f = float(np.median(strokes.frequency_hz)) if len(strokes) else 1.0
    fh = cfg.proxy_highpass_fraction * f
    out = {}
    for name, series in (("odba_g", odba(a, fused.fs_hz, highpass_hz=fh)),
                         ("vedba_g", vedba(a, fused.fs_hz, highpass_hz=fh)),
                         ("msa_g", msa(a))):
        out[name] = _interval_means(fused.time_s, series / G0, t0, t1)
    return out


def _stroke_delta(t, cum, t0, t1) -> np.ndarray:
    """Change of a cumulative integral sampled at ``t`` over each stroke [t0, t1]."""
    c = np.asarray(cum, dtype=float)
    if c.ndim == 1:
        return np.interp(t1, t, c) - np.interp(t0, t, c)
    return np.stack([np.interp(t1, t, c[:, j]) - np.interp(t0, t, c[:, j])
                     for j in range(c.shape[1])], axis=-1)


def fluke_efficiency(model: ModelSeries, t0, t1) -> np.ndarray:
    """The fluke's Froude efficiency W_T / (W_T + L_fluke) over each stroke [-].

    W_T the thrust work and L_fluke the energy the fluke leaves in the water beyond it (the
    model's cumulative integrals; W_T + L_fluke is the work the fluke does on the water); NaN
    where the model does not carry them or where that work is not positive.
    """
    n = np.size(t0)
    if model.thrust_work_J is None or model.fluke_loss_J is None or np.size(model.time_s) < 2:
        return np.full(n, np.nan)
    t = np.asarray(model.time_s, dtype=float)
    w_t = _stroke_delta(t, model.thrust_work_J, t0, t1)
    loss = _stroke_delta(t, model.fluke_loss_J, t0, t1)
    working = w_t + loss > 0
    return np.where(working, w_t / np.where(working, w_t + loss, 1.0), np.nan)


def _from_integrals(en: me.StrokeEnergetics, model: ModelSeries, t0, t1,
                    min_power_fraction: float) -> me.StrokeEnergetics:
    """The works and mean powers from the model's cumulative integrals, where it has them.

    :class:`ModelSeries` may carry ∫P_j dt, ∫max(P_j, 0) dt, ∫T U dt and ∫D U dt integrated with
    the model's states; their differences at the stroke ends are the §4.7 integrals without the
    sampling error of integrating the output samples, so they replace those.  W⁻ = W − W⁺, and
    ⟨Σ|P_j|⟩ = Σ(2 W⁺_j − W_j)/duration for the efficiency threshold (as in
    :func:`tagpipe.model.energetics.stroke_energetics`).
    """
    t = np.asarray(model.time_s, dtype=float)
    dur = np.asarray(t1, float) - np.asarray(t0, float)

    def delta(cum):
        return _stroke_delta(t, cum, t0, t1)

    changes = {}
    if model.joint_work_J is not None and model.joint_positive_work_J is not None:
        w = delta(model.joint_work_J)
        wp = delta(model.joint_positive_work_J)
        wn = w - wp
        total = w.sum(axis=-1) / dur
        gross = (2 * wp - w).sum(axis=-1) / dur
        changes.update(joint_power_W=w / dur[:, None], total_joint_power_W=total,
                       positive_work_J=wp, negative_work_J=wn,
                       total_positive_work_J=wp.sum(axis=-1), total_negative_work_J=wn.sum(axis=-1))
        valid = total > min_power_fraction * gross
        changes["efficiency_valid"] = valid
    if model.thrust_work_J is not None:
        changes["thrust_power_W"] = delta(model.thrust_work_J) / dur
    if model.drag_work_J is not None:
        changes["drag_power_W"] = delta(model.drag_work_J) / dur
    if not changes:
        return en
    out = dataclasses.replace(en, **changes)
    valid = out.efficiency_valid
    eff = np.where(valid, out.thrust_power_W / np.where(valid, out.total_joint_power_W, 1.0), np.nan)
    return dataclasses.replace(out, efficiency=eff)


# ----------------------------------------------------------------------------------------------
# the table

def stroke_energetics_table(strokes: StrokeTable, fused, model: ModelSeries, *,
                            mass_kg: float, wetted_area_m2: float, water_density_kg_m3: float,
                            sensitivity: PowerSpeedSensitivity | None,
                            stroke_frequency_hz: float | None = None,
                            outside_calibration: bool = False,
                            config: EnergeticsConfig | None = None,
                            qc=None, damage_window: tuple[float, float] | None = None,
                            kinematics=None, tag_model_std: float | None = None,
                            response=None) -> EnergeticsTable:
    """One row per stroke (columns in :class:`EnergeticsTable`).

    Parameters
    ----------
    strokes : StrokeTable
        Detected strokes (times in s from the deployment start).
    fused : tagpipe.stages.fusion.Fused
        Fused kinematics (speed and its σ, depth, pitch, animal-frame acceleration).
    model : ModelSeries
        Tag-driven model run on any time base covering the strokes.
    mass_kg, wetted_area_m2, water_density_kg_m3 : float
        The model animal's mass [kg], wetted area [m²] and the water density [kg/m³].
    sensitivity : PowerSpeedSensitivity or None
        For the power band; None (or a failed fit) gives NaN bands flagged ``band_undefined``.
    stroke_frequency_hz : float, optional
        Record stroke frequency for the proxy filter [Hz] (default: median of the strokes).
    outside_calibration : bool
        Flag every row ``outside_calibration``.
    config : EnergeticsConfig, optional
    qc : tagpipe.stages.qc.QCReport, optional
        The record's QC findings: strokes the findings of :data:`DAMAGE_KINDS` reach are flagged
        ``damaged_data`` (:func:`tagpipe.stages.energetics.damage_window.damaged_strokes`).
    damage_window : (float, float), optional
        ``(reach_s, memory_strokes)`` of that flag as derived for the run (the pipeline passes
        them); default the config's values, unset ones 0 (overlap only).
    kinematics : tagpipe.kinematics.Kinematics, optional
        The run's bending profile: the amplitude columns and, for a tag-driven amplitude, the
        band (:mod:`tagpipe.stages.bending.amplitude_columns`, :mod:`tagpipe.stages.energetics.bands`); without it
        the amplitude is reported as the gait law's.
    tag_model_std : float, optional
        Relative σ of the observation model (``[bending] tag_model_std``; default its default)
        [-].
    response : tagpipe.stages.energetics.inverse_response.InverseResponse, optional
        The inverse's response to the priors and the fused speed's level, for the band
        (:mod:`tagpipe.stages.energetics.bands`); None: the band without them.
    """
    cfg = config or EnergeticsConfig()
    if tag_model_std is None:
        from tagpipe.stages.bending.config import BendingConfig

        tag_model_std = BendingConfig().tag_model_std
    n = len(strokes)
    if n == 0:
        return EnergeticsTable.empty()
    t0 = np.asarray(strokes.t_start_s, dtype=float)
    t1 = np.asarray(strokes.t_end_s, dtype=float)
    tm = np.asarray(model.time_s, dtype=float)
    quality = np.asarray(strokes.quality, dtype=np.int64).copy()
    cols: dict[str, np.ndarray] = {name: np.asarray(strokes.columns[name]) for name in
                                   ("stroke", "t_start_s", "t_end_s", "duration_s", "frequency_hz")}
    speed = np.asarray(strokes.speed_mps, dtype=float)
    speed_std = _interval_means(fused.time_s, fused.speed_std_mps, t0, t1)
    cols.update(speed_mps=speed, speed_std_mps=speed_std,
                depth_m=np.asarray(strokes.depth_m, float),
                pitch_deg=np.degrees(np.asarray(strokes.pitch_rad, float)))

    # model validity over each stroke
    valid = np.asarray(model.valid, dtype=bool)
    covered = (t0 >= tm[0]) & (t1 <= tm[-1]) if tm.size >= 2 else np.zeros(n, bool)
    _, valid_cut = _cut(tm, valid.astype(float), t0, t1) if tm.size >= 2 else (None, None)
    if valid_cut is not None:
        frac = valid_cut[:, 1:-1].mean(axis=1) if valid_cut.shape[1] > 2 else valid_cut.min(axis=1)
        all_valid = covered & (valid_cut.min(axis=1) >= 1.0)
        frac = np.where(covered, frac, 0.0)
    else:
        frac, all_valid = np.zeros(n), np.zeros(n, bool)
    cols["model_valid_fraction"] = frac

    nan = np.full(n, np.nan)
    model_cols = {name: nan.copy() for name in MODEL_COLUMNS}
    eff_valid = np.zeros(n, dtype=bool)
    if tm.size >= 2:
        times, tau = _cut(tm, model.joint_torque_Nm, t0, t1)
        _, rate = _cut(tm, model.joint_rate_rad_s, t0, t1)
        _, thrust = _cut(tm, model.thrust_N, t0, t1)
        _, drag = _cut(tm, model.drag_N, t0, t1)
        _, u = _cut(tm, model.speed_mps, t0, t1)
        _, heave = _cut(tm, model.notch_heave_m, t0, t1)
        with np.errstate(invalid="ignore", divide="ignore"):
            en = me.stroke_energetics(times, tau, rate, thrust, drag, u,
                                      min_power_fraction=cfg.min_power_fraction)
            en = _from_integrals(en, model, t0, t1, cfg.min_power_fraction)
            um = en.mean_speed_mps
            amp = heave.max(axis=1) - heave.min(axis=1)
            freq = np.asarray(strokes.frequency_hz, float)
            model_cols.update(
                model_speed_mps=um, distance_m=en.distance_m, fluke_amplitude_m=amp,
                strouhal=me.strouhal_number(freq, amp, um),
                thrust_N=en.thrust_N, drag_N=en.drag_N,
                drag_coefficient=me.drag_coefficient(en.drag_N, um, water_density_kg_m3,
                                                     wetted_area_m2),
                thrust_power_W=en.thrust_power_W, drag_power_W=en.drag_power_W,
                joint_power_W=en.total_joint_power_W, positive_work_J=en.total_positive_work_J,
                negative_work_J=en.total_negative_work_J, efficiency=en.efficiency,
                fluke_efficiency=fluke_efficiency(model, t0, t1),
                cost_of_transport_J_per_kg_m=me.cost_of_transport_J_per_kg_m(
                    en.total_joint_power_W, mass_kg, um))
            for j in range(3):
                model_cols[f"joint{j + 1}_power_W"] = en.joint_power_W[:, j]
                model_cols[f"positive_work_joint{j + 1}_J"] = en.positive_work_J[:, j]
                model_cols[f"negative_work_joint{j + 1}_J"] = en.negative_work_J[:, j]
        eff_valid = np.asarray(en.efficiency_valid, dtype=bool)

    # power band from the speed uncertainty (module docstring)
    if sensitivity is not None:
        n_t, n_j = sensitivity.exponents(speed)
    else:
        n_t = n_j = nan.copy()
    priors = cfg.prior_rel_std()
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = speed_std / speed
        # positive work: the joint power's exponent; the priors in quadrature (bands module)
        for key, exponent, unit, law in (("thrust_power", n_t, "W", "thrust_power"),
                                         ("joint_power", n_j, "W", "joint_power"),
                                         ("positive_work", n_j, "J", "joint_power")):
            p = model_cols[f"{key}_{unit}"]
            par = response.parameter_exponents[law] if response is not None else {}
            # the per-stroke speed term n σ_U/U enters as a relative σ with exponent 1 (a NaN n
            # stays NaN: band_undefined)
            half = np.abs(p) * deployment_rel_std(exponent * rel, 1.0, par,
                                                  priors if response is not None else {})
            model_cols[f"{key}_lo_{unit}"] = p - half
            model_cols[f"{key}_hi_{unit}"] = p + half
    cols["thrust_power_speed_exponent"] = n_t
    cols["joint_power_speed_exponent"] = n_j
    amp_cols, amp_quality = _amplitude(strokes, fused, kinematics, model, speed, speed_std,
                                       model_cols, tag_model_std, response,
                                       priors if response is not None else {},
                                       cfg.band_model_rel_std)
    model_cols.update({k: amp_cols.pop(k) for k in ("model_pitch_amplitude_rad",
                                                    "tag_signal_residual")})
    cols.update(amp_cols)
    quality |= amp_quality

    # quality flags
    for name in MODEL_COLUMNS:
        model_cols[name] = np.where(all_valid, model_cols[name], np.nan)
    quality |= np.where(all_valid, 0, ENERGETICS_FLAGS["model_invalid"])
    quality |= np.where(all_valid & ~eff_valid, ENERGETICS_FLAGS["efficiency_undefined"], 0)
    model_cols["efficiency"] = np.where(eff_valid, model_cols["efficiency"], np.nan)
    model_cols["fluke_efficiency"] = np.where(eff_valid, model_cols["fluke_efficiency"], np.nan)
    if model.fluke_loss_J is not None:
        quality |= np.where(all_valid & eff_valid & np.isnan(model_cols["fluke_efficiency"]),
                            ENERGETICS_FLAGS["efficiency_undefined"], 0)
    with np.errstate(invalid="ignore"):
        uncertain = ~np.isfinite(speed) | ~np.isfinite(speed_std) | (rel > cfg.max_speed_rel_std)
        mismatch = (np.abs(model_cols["model_speed_mps"] - speed)
                    > cfg.max_speed_mismatch * speed + 2 * np.nan_to_num(speed_std))
    quality |= np.where(uncertain, ENERGETICS_FLAGS["speed_uncertain"], 0)
    quality |= np.where(all_valid & ~uncertain & mismatch, ENERGETICS_FLAGS["model_speed_mismatch"], 0)
    if outside_calibration:
        quality |= ENERGETICS_FLAGS["outside_calibration"]
    quality |= np.where(np.isfinite(n_t) & np.isfinite(n_j), 0, ENERGETICS_FLAGS["band_undefined"])
    if qc is not None:
        reach, memory = damage_window or (cfg.damage_reach_s or 0.0, cfg.damage_memory_strokes or 0.0)
        hit = damaged_strokes(qc, t0, t1, reach_s=reach, memory_strokes=memory,
                              row_start_s=_row_starts(model, t0))
        quality |= np.where(hit, ENERGETICS_FLAGS["damaged_data"], 0)
    cols.update(model_cols)
    cols.update(stroke_proxies_g(fused, strokes, stroke_frequency_hz, cfg))
    cols["quality"] = quality
    table = EnergeticsTable(cols)
    logger.info("energetics: %d strokes, %d with a valid model run, %d with an efficiency",
                n, int(all_valid.sum()), int(np.isfinite(table.efficiency).sum()))
    return table


def _amplitude(strokes, fused, kinematics, model, speed, speed_std, model_cols, tag_model_std,
               response, priors, model_std):
    """Amplitude columns and their bits; a tag-driven amplitude's band replaces the speed band
    in ``model_cols``."""
    from tagpipe.stages.bending.amplitude_columns import amplitude_columns

    cols, quality = amplitude_columns(strokes.t_start_s, strokes.t_end_s, fused, kinematics, model,
                                      speed_mps=speed, speed_std_mps=speed_std,
                                      model_speed_mps=model_cols["model_speed_mps"],
                                      tag_model_std=tag_model_std)
    rec = dict(getattr(kinematics, "meta", None) or {}).get("amplitude") or {}
    if rec.get("source") == "tag":
        exponents = rec.get("power_amplitude_exponent") or {}
        for key, unit, law in (("thrust_power", "W", "thrust_power"),
                               ("joint_power", "W", "joint_power"),
                               ("positive_work", "J", "joint_power")):
            with np.errstate(invalid="ignore", divide="ignore"):
                dep = (np.zeros(speed.shape) if response is None else deployment_rel_std(
                    speed_std / speed, response.speed_exponents[law],
                    response.parameter_exponents[law], priors))
            n_a = float(exponents.get(law, np.nan) or np.nan)
            if response is not None and np.isfinite(response.amplitude_exponents[law]):
                n_a = response.amplitude_exponents[law]
            lo, hi = amplitude_power_bands(model_cols[f"{key}_{unit}"], cols["amplitude_scale"],
                                           cols["amplitude_scale_std"], n_a,
                                           deployment_std=dep, model_std=model_std)
            model_cols[f"{key}_lo_{unit}"], model_cols[f"{key}_hi_{unit}"] = lo, hi
    return cols, quality


def _row_starts(model: ModelSeries, t_s: np.ndarray) -> np.ndarray | None:
    """Integration start [s] of the driven-run segment whose core holds each time (None when the
    model run lists no segments)."""
    segments = (model.meta or {}).get("segments") if model is not None else None
    if not segments:
        return None
    core = np.array([s["core_start_s"] for s in segments], dtype=float)
    start = np.array([s["start_s"] for s in segments], dtype=float)
    order = np.argsort(core)
    k = np.clip(np.searchsorted(core[order], t_s, side="right") - 1, 0, core.size - 1)
    return start[order][k]


def flag_names(quality: int) -> list[str]:
    """Names of the bits set in a ``quality`` value."""
    return [name for name, bit in QUALITY_FLAGS.items() if int(quality) & bit]
