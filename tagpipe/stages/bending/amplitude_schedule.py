"""The tag-driven amplitude schedule of :func:`tagpipe.stages.bending.core.estimate_bending` (``amplitude_source
= "tag"``): the observation model from the cached steady states, the per-stroke estimate of
:mod:`tagpipe.stages.bending.amplitude_estimate`, and its C² time series for the driven run.

The per-stroke results travel in the kinematics' meta under ``"amplitude"`` (one list entry per
modelled stroke, keyed by ``t_start_s``), where :mod:`tagpipe.stages.bending.amplitude_columns` finds them for
the strokes table.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter1d

from tagpipe.stages.bending.amplitude_estimate import (ObservationModel, amplitude_series,
                                                      estimate_stroke_amplitudes, stroke_means)
from tagpipe.stages.bending.phase import stroke_phase

__all__ = ["tag_amplitude_schedule"]


def tag_amplitude_schedule(fused, t0, t1, time_s, speed_full_mps, *, model, gait_params,
                           speeds_bl_s, workers: int, config) -> tuple[np.ndarray, dict]:
    """Amplitude scale on ``time_s`` and the per-stroke record (module docstring).

    Parameters
    ----------
    fused : tagpipe.stages.fusion.Fused
    t0, t1 : ndarray, shape (k,)
        Sorted, valid strokes [s].
    time_s : ndarray
        The kinematics' time base [s].
    speed_full_mps : ndarray
        The smoothed fused speed on ``fused.time_s`` [m/s].
    model : tagpipe.model.swimmer.SwimmerModel
    gait_params : SteadyConfig
    speeds_bl_s : ndarray
        Speeds of the steady start table (the phase calibration's) [L/s].
    workers : int
        Processes for the steady-state search (when not cached).
    config : tagpipe.stages.bending.config.BendingConfig

    Returns
    -------
    scale : ndarray
        a(t) on ``time_s`` [-].
    record : dict
        JSON-able per-stroke estimate and the observation model.
    """
    from tagpipe.stages.steady import steady_table

    table = steady_table(model, gait_params, speeds_bl_s, workers=workers)
    obs = ObservationModel.from_start_table(table, float(model.mass_kg))
    tf = np.asarray(fused.time_s, dtype=float)
    zeta = stroke_phase(t0, t1, tf, config).cycle_fraction
    v = np.asarray(speed_full_mps, dtype=float)
    std = np.asarray(fused.speed_std_mps, dtype=float)
    std = np.interp(tf, tf[np.isfinite(std)], std[np.isfinite(std)]) if np.isfinite(std).any() \
        else np.full(tf.size, np.nan)
    h = float(np.median(np.diff(tf)))
    # the acceleration as the driven run's feed-forward sees it (1-s smoothed gradient)
    accel = uniform_filter1d(np.gradient(v, h), max(1, int(round(1.0 / h))), mode="nearest")
    freq = 1.0 / (t1 - t0)
    v_k, std_k = stroke_means(tf, v, t0, t1), stroke_means(tf, std, t0, t1)
    est = estimate_stroke_amplitudes(
        fused, zeta, t0, t1, freq, v_k, std_k,
        stroke_means(tf, accel, t0, t1), obs, prior_std=config.amplitude_prior_std,
        correlation=config.amplitude_stroke_correlation,
        speed_balance_std=config.speed_balance_std, tag_model_std=config.tag_model_std,
        touch_tolerance_s=config.touch_tolerance_s)
    scale = amplitude_series(time_s, t0, t1, est.scale, config.transition_fraction)
    listed = lambda x: [None if not np.isfinite(v) else float(v) for v in np.asarray(x, float)]  # noqa: E731
    record = {"source": "tag", "signal": est.signal,
              "t_start_s": listed(t0), "t_end_s": listed(t1), "speed_mps": listed(v_k),
              "speed_rel_std": listed(std_k / v_k),
              "scale": listed(est.scale), "scale_std": listed(est.scale_std),
              "scale_source": [str(s) for s in est.source], "tag_scale": listed(est.tag_scale),
              "tag_scale_std": listed(est.tag_scale_std),
              "measured_pitch_amplitude_rad": listed(est.measured_pitch_amplitude_rad),
              "measured_pitch_amplitude_std_rad": listed(est.measured_pitch_amplitude_std_rad),
              "reference_pitch_amplitude_rad": listed(est.reference_pitch_amplitude_rad),
              "observation_model": obs.as_dict(),
              "tag_position_sensitivity": "none: pitch and pitch rate are those of the rigid "
                                          "torso at every position on it"}
    return scale, record
