"""The tag-driven model run with the model as its own observation model (``amplitude_source = "tag"``).

The first pass of :mod:`tagpipe.stages.bending.amplitude_estimate` sees a stroke through the steady states: the
torso's pitch amplitude at a = 1 and the speed, linear in a.  In a record the torso responds to
its neighbours too (the strokes before it, the speed they left, the gait phase that straddles the
tag's stroke boundaries), so :func:`run_model_refined` then iterates with the driven run itself:
after a run, the model's torso pitch is fitted over every stroke as the tag's signal was, and the tag's measurement of the stroke's scale
becomes ``a · measured / predicted`` (same relative σ); the smoother of
:func:`~tagpipe.stages.bending.amplitude_estimate.smooth_amplitudes` combines it again with the speed balance and
the prior, and the run is repeated, ``amplitude_iterations`` times.  After the last run the
per-stroke misfit ``(predicted − measured) / σ`` of the tag signal is the ``tag_signal_residual``
(σ: the fit's ⊕ the observation model's relative σ); the powers of the last two runs at one drag
factor give the model's power–amplitude exponents of the band
(:mod:`tagpipe.stages.energetics.bands`).

The outer loop (``[bending] drag_factor_loop``): the speed controller is off, so the speed is
not the amplitude's source; instead, between the runs, the body's resistive drag is scaled by a
deployment drag factor k (:meth:`tagpipe.model.swimmer.SwimmerModel.with_drag_factor`) until the
model's median speed over the strokes the tag leads is the fused speed (:func:`next_drag_factor`),
and the speed balance and the prior centre on √k, the amplitude the scaled model needs at the
fused speed.  Strokes the speed balance leads say nothing about k (they play what the scaled
model needs, whatever k is), so with fewer than :data:`MIN_TAG_LED_STROKES` tag-led strokes the
loop does not run.  The reported factor and its σ (:func:`drag_factor`) are the last run's
``k · (U_model / U_fused)^p`` (:data:`DRAG_SPEED_EXPONENT`): an animal whose drag is k_D times
the parameter set's swims the tag's amplitudes at the fused speed.  Without the loop the factor
is only reported, with p = 2 (the stroke held).
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from tagpipe.stages.bending.amplitude_estimate import (TAG_SCALE_RANGE, amplitude_series, fit_fundamental,
                                        smooth_amplitudes, stroke_means)
from tagpipe.stages.bending.core import joint_series
from tagpipe.stages.dynamics import build_model, run_model

logger = logging.getLogger(__name__)

__all__ = ["run_model_refined", "model_pitch_amplitudes", "stroke_powers", "stroke_means",
           "power_amplitude_exponents", "drag_factor", "next_drag_factor", "speed_loop_drag_factor",
           "MIN_SCALE", "DRAG_FACTOR_RANGE", "DRAG_SPEED_EXPONENT",
           "MIN_TAG_LED_STROKES"]

#: Lowest amplitude scale played (a stroke the smoother drives to ≤ 0 stays a weak stroke) [-].
MIN_SCALE = 0.05
#: The outer loop's drag factors stay within this range [-]; beyond it the model and the animal
#: differ by more than drag (the flag ``model-mismatch`` then says so).
DRAG_FACTOR_RANGE = (0.1, 10.0)
#: p in U ∝ k^(−1/p), the model's speed against its drag factor as the loop sees it [-].  With
#: the stroke held, p would be 2 or more (the whole drag scaled; the thrust of a fixed stroke
#: falls with speed).  But the tag's amplitude moves with k too — the model's body pitches
#: differently against another drag, so the same measured pitch asks for another stroke — and
#: the coupled response measured between successive runs of model-driven round trips (drag ×
#: 0.7 and × 1.5, 5 min, seed 5) scatters over p ≈ 0.6–4: the amplitudes shift the median
#: speed by a few per cent from run to run.  p = 2 overshot once (ratios 1.21, 0.94, 1.10),
#: p = 1 under-corrected (1.18, 1.08, 1.06); the reported factor's σ carries the spread
#: (:func:`run_model_refined`).
DRAG_SPEED_EXPONENT = 1.5
#: The outer loop runs when the tag leads at least this many strokes' amplitude (fewer: the
#: parameter set's drag, and the factor reported from every stroke's speed) [-].
MIN_TAG_LED_STROKES = 10


def power_amplitude_exponents(scale_1, scale_2, power_1, power_2, min_change: float = 0.02):
    """Least-squares slope through 0 of ln(P₂/P₁) on ln(a₂/a₁) over the strokes whose scale
    changed by more than ``min_change`` (relative); NaN with fewer than 10 such strokes [-]."""
    with np.errstate(invalid="ignore", divide="ignore"):
        x = np.log(np.asarray(scale_2, float) / np.asarray(scale_1, float))
        y = np.log(np.asarray(power_2, float) / np.asarray(power_1, float))
    ok = np.isfinite(x) & np.isfinite(y) & (np.abs(x) > min_change)
    if ok.sum() < 10:
        return float("nan")
    return float(np.sum(x[ok] * y[ok]) / np.sum(x[ok] * x[ok]))


def _array(rec: dict, key: str) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in rec[key]], dtype=float)


def model_pitch_amplitudes(model, zeta, t0, t1) -> np.ndarray:
    """The model's torso-pitch fundamental over each stroke, fitted like the tag's against the
    stroke phase ``zeta`` on ``model.time_s`` [rad].

    The pitch itself, also when the tag measured the pitch rate: the rate's fundamental over
    2π f is the same quantity, and differentiating the model's output samples (25 Hz) would
    attenuate it (by 3 % at 1.8 Hz).
    """
    t = np.asarray(model.time_s, dtype=float)
    pitch = np.where(np.asarray(model.valid, dtype=bool), np.asarray(model.pitch_rad, float), np.nan)
    return fit_fundamental(t, pitch, np.asarray(zeta, float), t0, t1)[0]


def stroke_powers(model, t0, t1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-stroke mean joint power ⟨Σ P_j⟩ [W], thrust power ⟨T U⟩ [W] and speed ⟨U⟩ [m/s] of a
    driven run (NaN where it is invalid)."""
    t = np.asarray(model.time_s, dtype=float)
    valid = np.asarray(model.valid, dtype=bool)
    bad = stroke_means(t, (~valid).astype(float), t0, t1) > 0
    out = []
    for x in (np.sum(model.joint_power_W, axis=1), model.thrust_N * model.speed_mps,
              model.speed_mps):
        m = stroke_means(t, np.where(valid, np.asarray(x, float), 0.0), t0, t1)
        out.append(np.where(bad, np.nan, m))
    return tuple(out)


def drag_factor(model_speed_mps, fused_speed_mps, fused_speed_std_mps, *, applied: float = 1.0,
                exponent: float = 2.0) -> tuple[float, float]:
    """Deployment drag factor k_D and its σ from a run's speed [-].

    At the amplitude and frequency the tag measured, the model's thrust balances its drag; a
    model whose drag is × k swims as ``k^{-1/p}`` (p = 2 when the whole drag scales; larger when
    only part of it does), so the factor that brings the run at ``applied`` to the fused speed is
    ``applied · median(U_model / U_fused)^p``.  σ: p k_D × (median σ_U/U ⊕ the median's own
    scatter, 1.25 MAD / √(n/10) for strokes correlated over about ten) — the fused speed's error is
    correlated over the whole record and does not average out.
    """
    um = np.asarray(model_speed_mps, float)
    uf = np.asarray(fused_speed_mps, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = um / uf
        rel = np.asarray(fused_speed_std_mps, float) / uf
    ok = np.isfinite(r) & (r > 0) & np.isfinite(rel)
    if ok.sum() < 3:
        return float("nan"), float("nan")
    med = float(np.median(r[ok]))
    scatter = 1.25 * float(np.median(np.abs(r[ok] - med))) / med / np.sqrt(max(ok.sum() / 10, 1))
    k = float(applied) * med ** exponent
    return k, exponent * k * float(np.hypot(np.median(rel[ok]), scatter))


def next_drag_factor(applied: float, speed_ratio: float) -> float:
    """The outer loop's next drag factor: ``applied · speed_ratio^DRAG_SPEED_EXPONENT`` within
    :data:`DRAG_FACTOR_RANGE` [-].

    ``speed_ratio`` is the last run's median model-to-fused speed ratio over the tag-led strokes.
    """
    return float(np.clip(applied * speed_ratio ** DRAG_SPEED_EXPONENT, *DRAG_FACTOR_RANGE))


def speed_loop_drag_factor(kinematics, model) -> tuple[float, float]:
    """Drag factor and σ of a gait-law run: its speed loop's amplitude correction c holds the
    fused speed, and thrust grows as the amplitude², so k_D = median over the swimming samples of
    (1 + c)², σ = 2 k_D (median σ_U/U ⊕ the median's scatter, as :func:`drag_factor`) [-]."""
    swim = np.asarray(kinematics.swimming, dtype=bool) & np.asarray(model.valid, dtype=bool)
    c = np.asarray(model.amplitude_correction, dtype=float)[swim]
    v = np.asarray(kinematics.target_speed_mps, dtype=float)[swim]
    sv = np.asarray(kinematics.target_speed_std_mps, dtype=float)[swim]
    ok = np.isfinite(c) & np.isfinite(v) & np.isfinite(sv) & (v > 0)
    if ok.sum() < 10:
        return float("nan"), float("nan")
    ratio = 1.0 + c[ok]
    med = float(np.median(ratio))
    # samples at the kinematics' rate: about 25 per stroke, strokes correlated over ten
    n_eff = max(ok.sum() / 250.0, 1.0)
    scatter = 1.25 * float(np.median(np.abs(ratio - med))) / med / np.sqrt(n_eff)
    k = med * med
    return k, 2 * k * float(np.hypot(np.median(sv[ok] / v[ok]), scatter))


def _with_scale(kin, rec: dict, scale: np.ndarray, gait_params, transition_fraction: float):
    t0, t1 = _array(rec, "t_start_s"), _array(rec, "t_end_s")
    t = np.asarray(kin.time_s, dtype=float)
    old = amplitude_series(t, t0, t1, np.maximum(_array(rec, "scale"), MIN_SCALE),
                           transition_fraction)
    new = amplitude_series(t, t0, t1, np.maximum(scale, MIN_SCALE), transition_fraction)
    amp = np.asarray(kin.amplitude_scale, dtype=float) * new / old
    th, rate = joint_series(t, kin.gait_cycle_fraction, amp, kin.bias_rad, kin.bias_gate,
                            kin.spring_frequency_hz, gait_params)
    return dataclasses.replace(kin, amplitude_scale=amp, joint_angle_rad=th, joint_rate_rad_s=rate)


def run_model_refined(kinematics, model_params, gait_params, dynamics_config, bending_config, *,
                      swimmer=None):
    """:func:`tagpipe.stages.dynamics.run_model`, iterated for a tag-driven amplitude (module docstring).

    ``swimmer`` is the deployment's :class:`tagpipe.model.swimmer.SwimmerModel` (default: built
    from ``model_params`` and ``dynamics_config`` once).

    Returns
    -------
    kinematics : Kinematics
        With the final amplitude scale and, in ``meta["amplitude"]``, the final per-stroke
        estimate, ``model_pitch_amplitude_rad``, ``tag_signal_residual`` and ``iterations``.
    model : ModelSeries
    """

    kin = kinematics
    if swimmer is None:
        swimmer = build_model(model_params, dynamics_config)
    model = run_model(kin, model_params, gait_params, dynamics_config, model=swimmer)
    rec = dict(dict(kin.meta or {}).get("amplitude") or {})
    if rec.get("source") != "tag":
        if rec:
            rec.update(zip(("drag_factor", "drag_factor_std"), speed_loop_drag_factor(kin, model)))
            kin = dataclasses.replace(kin, meta={**dict(kin.meta), "amplitude": rec})
        return kin, model
    cfg = bending_config
    t0, t1 = _array(rec, "t_start_s"), _array(rec, "t_end_s")
    measured = _array(rec, "measured_pitch_amplitude_rad")
    tag = _array(rec, "tag_scale")
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = _array(rec, "tag_scale_std") / tag
    new_bout = np.ones(t0.size, dtype=bool)
    new_bout[1:] = t0[1:] - t1[:-1] > cfg.touch_tolerance_s
    exponents = {"joint_power": float("nan"), "thrust_power": float("nan")}
    u_fused = _array(rec, "speed_mps")
    u_fused_std = _array(rec, "speed_rel_std") * u_fused
    applied, ratios = [1.0], []            # the outer loop: drag factor of each run, speed ratio
    # Only the strokes whose amplitude the tag leads identify the drag: a stroke the speed
    # balance leads plays the amplitude that the scaled model needs at the fused speed, whatever
    # the factor, so its speed says nothing about it (and would let the loop drift).
    led = np.asarray(rec.get("scale_source", []), dtype=object) == "tag"
    if led.size != t0.size:
        led = np.zeros(t0.size, dtype=bool)
    loop = bool(cfg.drag_factor_loop) and led.sum() >= MIN_TAG_LED_STROKES
    n_iter = int(cfg.amplitude_iterations)
    for it in range(n_iter):
        pred = model_pitch_amplitudes(model, kin.cycle_fraction, t0, t1)
        scale = _array(rec, "scale")
        before = stroke_powers(model, t0, t1)
        with np.errstate(invalid="ignore", divide="ignore"):
            seen = np.maximum(scale, MIN_SCALE) * measured / pred
        # where the model has no prediction the first pass's measurement stands
        plausible = (seen > 1 / TAG_SCALE_RANGE) & (seen < TAG_SCALE_RANGE)
        tag = np.where(np.isfinite(seen), np.where(plausible, seen, np.nan), tag)
        k_before = applied[-1]
        centre = float(np.sqrt(k_before))
        # the first refinement moves the amplitudes off the steady states' first pass, which
        # moves the speed too: the drag follows from the second run on (when there is one)
        if loop and (it > 0 or n_iter == 1):
            ratios.append(drag_factor(before[2][led], u_fused[led], u_fused_std[led],
                                      exponent=1.0)[0])
            if np.isfinite(ratios[-1]) and ratios[-1] > 0:
                applied.append(next_drag_factor(applied[-1], ratios[-1]))
            else:
                applied.append(applied[-1])
            centre = float(np.sqrt(applied[-1]))
        a, s, share = smooth_amplitudes(tag, rel * tag, _array(rec, "speed_rel_std"), new_bout,
                                        prior_std=cfg.amplitude_prior_std,
                                        correlation=cfg.amplitude_stroke_correlation,
                                        speed_balance_std=cfg.speed_balance_std, centre=centre)
        kin = _with_scale(kin, rec, a, gait_params, cfg.transition_fraction)
        rec.update(scale=a.tolist(), scale_std=s.tolist(), tag_scale=tag.tolist(),
                   tag_scale_std=(rel * tag).tolist(),
                   scale_source=np.where(share >= 0.5, "tag", "speed-balance").tolist())
        model = run_model(kin, model_params, gait_params, dynamics_config,
                          model=swimmer.with_drag_factor(applied[-1]))
        after = stroke_powers(model, t0, t1)
        if applied[-1] == k_before:     # the power's response to the amplitude alone
            exponents = {key: power_amplitude_exponents(scale, a, before[i], after[i])
                         for i, key in enumerate(("joint_power", "thrust_power"))}
    pred = model_pitch_amplitudes(model, kin.cycle_fraction, t0, t1)
    _, _, u_model = stroke_powers(model, t0, t1)
    # the factor the last run points to, with its σ; the run itself was made at applied[-1]
    use = led if loop else np.ones(t0.size, dtype=bool)
    if loop:
        ratios.append(drag_factor(u_model[led], u_fused[led], u_fused_std[led], exponent=1.0)[0])
    k_d, k_d_std = drag_factor(u_model[use], u_fused[use], u_fused_std[use], applied=applied[-1],
                               exponent=DRAG_SPEED_EXPONENT if loop else 2.0)
    if loop and np.isfinite(k_d):
        # the last step's extrapolation is uncertain by its exponent (±1): k |ln(k / applied)| / p
        k_d_std = float(np.hypot(k_d_std, k_d * abs(np.log(k_d / applied[-1]))
                                 / DRAG_SPEED_EXPONENT))
    sigma = np.hypot(_array(rec, "measured_pitch_amplitude_std_rad"), cfg.tag_model_std * measured)
    with np.errstate(invalid="ignore", divide="ignore"):
        residual = (pred - measured) / sigma
    listed = lambda x: [None if not np.isfinite(v) else float(v) for v in x]  # noqa: E731
    rec.update(model_pitch_amplitude_rad=listed(pred), tag_signal_residual=listed(residual),
               iterations=int(cfg.amplitude_iterations), power_amplitude_exponent=exponents,
               drag_factor=k_d, drag_factor_std=k_d_std, drag_factor_applied=applied[-1],
               drag_factor_loop=loop, drag_factor_strokes=int(use.sum()),
               drag_factor_runs=[float(x) for x in applied],
               speed_ratio_runs=[float(x) for x in ratios])
    for key in ("scale", "scale_std", "tag_scale", "tag_scale_std"):
        rec[key] = listed(_array(rec, key))
    logger.info("amplitude from the tag: %d strokes, %d led by the tag, drag factor %.3g ± %.2g "
                "(run at %.3g)", t0.size, rec["scale_source"].count("tag"), k_d, k_d_std,
                applied[-1])
    meta = dict(kin.meta)
    meta["amplitude"] = rec
    return dataclasses.replace(kin, meta=meta), model
