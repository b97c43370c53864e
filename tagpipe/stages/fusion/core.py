"""``fuse(deployment, config) -> Fused``: orient, attitude, depth, jiggle, speed smoother."""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from tagpipe.deployment import Deployment, Sensor
from tagpipe.errors import MissingSensorError
from tagpipe.stages.orient.core import estimate_orientation
from tagpipe.stages.orient.rotation import VECTOR_SENSORS, apply_orientation, needs_orientation
from tagpipe.stages.fusion import filters
from tagpipe.stages.fusion.attitude import (dominant_stroke_frequency, estimate_attitude,
                                     estimate_lever_arm, lever_arm_acceleration)
from tagpipe.stages.fusion.config import FusionConfig
from tagpipe.stages.fusion.depth import clean_depth
from tagpipe.stages.fusion.fused import Fused, FusionRecord
from tagpipe.stages.fusion.given_attitude import (given_attitude, has_given_attitude,
                                           with_gravity_accelerometer)
from tagpipe.stages.fusion.jiggle import MIN_RATE_HZ, fit_jiggle, jiggle_db, jiggle_speed
from tagpipe.stages.fusion.speed import SpeedObservation, smooth_speed

logger = logging.getLogger(__name__)

__all__ = ["fuse", "to_animal_frame"]


def to_animal_frame(deployment: Deployment, config: FusionConfig
                    ) -> tuple[Deployment, str, dict | None, list[str]]:
    """Bring the vector sensors into the animal frame as ``config.orientation`` says.

    Returns
    -------
    deployment : Deployment
        With animal-frame ``A``, ``M``, ``G``.
    source : str
        ``animal-frame``, ``file``, ``estimated`` or ``assumed-aligned``.
    orientation : dict or None
        Table (and estimate details) used.
    warnings : list of str
    """
    warnings: list[str] = []
    if not needs_orientation(deployment):
        return deployment, "animal-frame", None, warnings
    frames = {n: deployment[n].frame for n in VECTOR_SENSORS if n in deployment}
    if "sensor" in frames.values():
        warnings.append("orientation: sensors in a 'sensor' frame are treated as tag-frame: "
                        + ", ".join(n for n, f in frames.items() if f == "sensor"))
    mode = config.orientation
    if mode == "none":
        warnings.append("orientation: tag-frame data treated as animal-frame "
                        "(orientation='none'); attitude is the tag's, not the animal's")
        return _relabel(deployment), "assumed-aligned", None, warnings
    if deployment.orientation is not None and mode in ("auto", "file"):
        out = apply_orientation(deployment)
        return out, "file", {"table": deployment.orientation.rows.tolist()}, warnings
    if mode == "file":
        raise MissingSensorError("orientation='file' but the file has no orientation table",
                                 path=deployment.source_path, field="orientation")
    est = estimate_orientation(deployment, config.orient)
    warnings.extend(est.warnings)
    if est.table is None:
        warnings.append("orientation: estimation failed; tag frame treated as animal frame")
        return _relabel(deployment), "assumed-aligned", est.as_dict(), warnings
    out = apply_orientation(deployment, est.table)
    return out, "estimated", est.as_dict(), warnings


def _relabel(deployment: Deployment) -> Deployment:
    out = deployment
    for name in VECTOR_SENSORS:
        if name in deployment and deployment[name].frame not in (None, "animal"):
            out = out.with_sensor(deployment[name].replace(frame="animal"))
    return out


#: Below this fraction of finite samples a magnetometer or gyroscope is fused as absent.
MIN_SENSOR_COVERAGE = 0.05


def _usable(deployment: Deployment, name: str, warnings: list[str]) -> bool:
    """True when the deployment has sensor ``name`` with enough finite samples to fuse.

    A channel that is (almost) all NaN -- a dead gyroscope, a magnetometer that
    never logged -- would otherwise turn every fused sample into a gap; the
    fusion runs as if the sensor were absent and says so.
    """
    if name not in deployment:
        return False
    data = deployment[name].data
    covered = float(np.isfinite(data).all(axis=-1).mean()) if data.size else 0.0
    if covered < MIN_SENSOR_COVERAGE:
        warnings.append(f"{name}: only {covered:.1%} of its samples are finite; fused without it")
        return False
    return True


def _fused_timebase(acc: Sensor, max_rate_hz: float) -> tuple[np.ndarray, float, int]:
    factor = max(1, math.ceil(acc.fs_hz / max_rate_hz - 1e-9))
    fs = acc.fs_hz / factor
    n = (acc.n_samples + factor - 1) // factor
    return acc.t0_s + np.arange(n) / fs, fs, factor


def _on_timebase(sensor: Sensor, t: np.ndarray, fs: float) -> np.ndarray:
    if not sensor.regular:
        raise MissingSensorError("an irregular sensor cannot be fused", field=sensor.name)
    if (sensor.n_samples == t.size and abs(sensor.fs_hz - fs) < 1e-9 * fs
            and abs(sensor.t0_s - t[0]) < 1e-6 / fs):
        return sensor.data          # already on the fused time base: no copy (read-only)
    return filters.resample_to(sensor.data, sensor.fs_hz, sensor.t0_s, t, fs_out_hz=fs)


def fuse(deployment: Deployment, config: FusionConfig | None = None) -> Fused:
    """Fuse a deployment's sensors into attitude, depth and speed on one time base.

    Parameters
    ----------
    deployment : Deployment
        Must have ``A``, or the file's own ``pitch_file``/``roll_file`` (then these are the
        attitude: :mod:`tagpipe.stages.fusion.given_attitude`); ``M`` gives heading, ``G`` is
        fused when present, ``depth`` is needed for the speed smoother, ``speed`` (a flow-speed
        sensor) becomes an extra smoother observation.
    config : FusionConfig, optional

    Returns
    -------
    Fused

    Raises
    ------
    MissingSensorError
        No accelerometer; or no depth while ``config.estimate_speed``.
    """
    cfg = config or FusionConfig()
    path = deployment.source_path
    given = has_given_attitude(deployment)
    if given:  # the file's attitude is the attitude (tagpipe.stages.fusion.given_attitude)
        deployment = with_gravity_accelerometer(deployment)
        cfg = dataclasses.replace(cfg, jiggle="off", correct_motion_acceleration=False)
    if "A" not in deployment:
        raise MissingSensorError("fusion needs an accelerometer", path=path, field="A")
    if cfg.estimate_speed and "depth" not in deployment:
        raise MissingSensorError("the speed/depth smoother needs a depth (pressure) sensor",
                                 path=path, field="depth")
    if "depth" in deployment and not deployment["depth"].regular:
        raise MissingSensorError("depth must be regularly sampled for fusion", path=path,
                                 field="depth")
    warnings = list(deployment.warnings)
    dep, orient_source, orient_info, w = to_animal_frame(deployment, cfg)
    warnings += w

    acc = dep["A"]
    t, fs, factor = _fused_timebase(acc, cfg.output_rate_max_hz)
    accel = acc.data if factor == 1 else filters.decimate(acc.data, factor)[: t.size]
    mag = _on_timebase(dep["M"], t, fs) if _usable(dep, "M", warnings) else None
    gyro = _on_timebase(dep["G"], t, fs) if (cfg.use_gyro and _usable(dep, "G", warnings)) \
        else None
    if mag is None and not given:
        warnings.append("no magnetometer: heading is NaN")

    f_stroke = dominant_stroke_frequency(accel, fs)
    if cfg.attitude_lowpass_hz is not None:
        lp = cfg.attitude_lowpass_hz
    elif f_stroke is not None:
        lp = float(np.clip(0.5 * f_stroke, 0.1, 1.0))
    else:
        lp = 0.5
    lp = min(lp, 0.4 * fs)
    # the file's own declination (a reader's metadata["declination_rad"], e.g. CATS
    # INFO.magfield.dec) makes heading true unless the config gives one
    declination = cfg.declination_rad if cfg.declination_rad is not None else \
        deployment.metadata.get("declination_rad")

    def attitude(acc_in):
        if given:
            return given_attitude(dep, t, fs)
        return estimate_attitude(acc_in, fs, mag_uT=mag, gyro_radps=gyro, lowpass_hz=lp,
                                 crossover_hz=min(cfg.gyro_crossover_hz, 0.4 * fs),
                                 declination_rad=declination,
                                 use_mag_rotation=cfg.use_mag_rotation, stroke_hz=f_stroke)

    att = attitude(accel)

    # depth on its own time base, then on the fused one
    depth_info: dict = {}
    dres = None
    if "depth" in dep:
        ds = dep["depth"]
        dres = clean_depth(ds.data, ds.fs_hz, lowpass_hz=cfg.depth_lowpass_hz,
                           correct_offset=cfg.depth_correct_offset)
        warnings += list(dres.warnings)
        depth = filters.resample_to(dres.depth_m, ds.fs_hz, ds.t0_s, t)
        vspeed = filters.resample_to(dres.vertical_speed_mps, ds.fs_hz, ds.t0_s, t)
        depth_info = {"n_surfacings": dres.n_surfacings,
                      "offset_mean_m": float(np.nanmean(dres.offset_m)),
                      "offset_range_m": float(np.ptp(dres.offset_m)),
                      "noise_std_m": dres.noise_std_m, "lowpass_hz": cfg.depth_lowpass_hz}
    else:
        depth = np.full(t.size, np.nan)
        vspeed = np.full(t.size, np.nan)

    speed = np.full(t.size, np.nan)
    speed_std = np.full(t.size, np.nan)
    jig_speed = jig_std = None
    smoother_info: dict = {}
    jiggle_info = None
    obs_counts: dict = {}
    motion_corrected = False
    lever_info = None
    if cfg.estimate_speed:
        ds = dep["depth"]
        model = cfg.smoother
        noise = cfg.depth_noise_std_m
        if noise is None:
            noise = dres.noise_std_m if np.isfinite(dres.noise_std_m) else model.depth_noise_std_m
        model = dataclasses.replace(model, depth_noise_std_m=float(noise))
        rate = min(model.rate_hz, fs)
        grid = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * rate)) + 1) / rate
        fixed_obs = []
        if "speed" in dep and dep["speed"].regular:
            ss = dep["speed"]
            std = np.sqrt(cfg.speed_sensor_std_mps ** 2
                          + (cfg.speed_sensor_rel_std * np.abs(ss.data)) ** 2)
            fixed_obs.append(SpeedObservation("speed_sensor", ss.time_s, ss.data, std))
        j_db, w = _jiggle_db(deployment, cfg, grid)
        warnings += w

        def run_smoother(pitch):
            obs = list(fixed_obs)
            infos, msgs = {"observation": None}, []
            ocdr = _ocdr_on_grid(cfg, t, fs, pitch, vspeed, depth, grid)
            if j_db is not None:
                steep = ocdr["abs_pitch"] > cfg.jiggle_min_pitch_rad
                jig, infos["jiggle"], m = _jiggle_observation(
                    j_db, cfg, np.where(steep, ocdr["speed"], np.nan), grid)
                msgs += m
                if jig is not None:
                    obs.append(jig[0])
                    infos["observation"] = jig
            res = smooth_speed(t, pitch, fs, dres.corrected_m, ds.fs_hz, ds.t0_s,
                               observations=tuple(obs), model=model,
                               gyro_attitude="gyro" in att.method, manoeuvre_lowpass_hz=lp)
            return res, infos, msgs

        res, infos, msgs = run_smoother(att.pitch_rad)
        if cfg.correct_motion_acceleration:
            # second pass: remove the specific force of the animal's own motion, then redo
            u, _ = res.interpolate(t)
            motion = _motion_acceleration(att, gyro, u, fs, min(0.2, lp))
            if gyro is not None and cfg.estimate_lever_arm and f_stroke is not None:
                fit = estimate_lever_arm(accel - motion, gyro, att.pitch_rad, att.roll_rad, fs,
                                         f_stroke)
                if fit is not None and np.linalg.norm(fit[0]) <= cfg.max_lever_arm_m:
                    lever_info = {"lever_arm_m": fit[0].tolist(), "explained": fit[1]}
                    motion = motion + lever_arm_acceleration(gyro, fs, fit[0])
                elif fit is not None:
                    warnings.append(f"lever arm estimate {np.round(fit[0], 2).tolist()} m is "
                                    "implausible; not corrected")
            att = attitude(accel - motion)
            res, infos, msgs = run_smoother(att.pitch_rad)
            motion_corrected = True
        warnings += msgs
        jiggle_info = infos.get("jiggle")
        if infos["observation"] is not None:
            jig_speed, jig_std = _jiggle_on_timebase(*infos["observation"], t)
        speed, speed_std = res.interpolate(t)
        obs_counts = dict(res.n_speed_obs)
        smoother_info = dataclasses.asdict(model)
        smoother_info.update(rate_hz=rate, depth_obs_std_m=res.depth_obs_std_m,
                             n_depth_obs=res.n_depth_obs,
                             state="[depth_m, speed_mps, mean_speed_mps]")
    warnings += [w for w in att.warnings if "magnetometer" not in w or mag is not None]

    record = FusionRecord(
        deployment_id=deployment.deployment_id, source_path=path, fs_hz=fs,
        attitude_method=att.method + (" (motion-corrected)" if motion_corrected else ""),
        attitude_lowpass_hz=att.lowpass_hz, lever_arm=lever_info,
        stroke_frequency_hz=f_stroke, heading_reference=att.heading_reference,
        orientation_source=orient_source, orientation=orient_info, depth=depth_info,
        smoother=smoother_info, jiggle=jiggle_info, speed_observations=obs_counts,
        warnings=tuple(dict.fromkeys(warnings)))
    for msg in record.warnings:
        logger.debug("fuse %s: %s", deployment.deployment_id, msg)
    return Fused(time_s=t, pitch_rad=att.pitch_rad, roll_rad=att.roll_rad,
                 heading_rad=att.heading_rad, depth_m=depth, vertical_speed_mps=vspeed,
                 speed_mps=speed, speed_std_mps=speed_std, accel_mps2=accel, mag_uT=mag,
                 gyro_radps=gyro, record=record, jiggle_speed_mps=jig_speed,
                 jiggle_speed_std_mps=jig_std)


def _jiggle_on_timebase(obs: SpeedObservation, std_mps: np.ndarray, t: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The jiggle speed and its 1-σ on the fused time base, linearly interpolated between
    its windows; NaN where a window had no data."""
    ok = np.isfinite(obs.speed_mps) & np.isfinite(std_mps)
    if not ok.any():
        return np.full(t.size, np.nan), np.full(t.size, np.nan)
    step = obs.time_s[1] - obs.time_s[0] if obs.time_s.size > 1 else 1.0
    nearest = np.clip(np.rint((t - obs.time_s[0]) / step).astype(np.int64), 0, ok.size - 1)
    gap = ~ok[nearest]
    out = [np.where(gap, np.nan, np.interp(t, obs.time_s[ok], x[ok]))
           for x in (obs.speed_mps, std_mps)]
    return out[0], out[1]


def _jiggle_db(deployment, cfg, grid):
    """Jiggle [dB re 1 g] on the smoother grid from the raw accelerometer, or None."""
    if cfg.jiggle == "off":
        return None, []
    acc = deployment["A"]
    if acc.fs_hz < MIN_RATE_HZ:
        msg = [f"jiggle: accelerometer at {acc.fs_hz:g} Hz < {MIN_RATE_HZ:g} Hz; not used"]
        return None, msg if cfg.jiggle == "on" else []
    # |A| of the band-passed vector does not depend on the tag's orientation: raw frame is fine
    return jiggle_db(acc.data, acc.fs_hz, acc.t0_s, grid, band_hz=cfg.jiggle_band_hz,
                     window_s=cfg.jiggle_window_s), []


def _ocdr_on_grid(cfg, t, fs, pitch, vspeed, depth, grid) -> dict:
    """Orientation-corrected depth rate ``s = -v / sin(pitch)`` on the smoother grid.

    tag tools ``ocdr`` with its sign fixed (v positive descending, pitch
    negative then, so s > 0); pitch and depth rate low-passed at
    ``ocdr_lowpass_hz``. Only samples deeper than ``jiggle_min_depth_m`` are kept.
    """
    p_lp = filters.lowpass(pitch, fs, cfg.ocdr_lowpass_hz)
    v_lp = filters.lowpass(vspeed, fs, cfg.ocdr_lowpass_hz)
    p_g, v_g, d_g = (np.interp(grid, t, x) for x in (p_lp, v_lp, depth))
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(d_g > cfg.jiggle_min_depth_m, -v_g / np.sin(p_g), np.nan)
    return {"speed": s, "abs_pitch": np.abs(p_g)}


def _jiggle_observation(j_db, cfg, ocdr, grid):
    """Calibrated jiggle speed on the smoother grid: ``((observation, its 1-σ [m/s]),
    calibration info, messages)``; ``(None, None, [reason])`` when it cannot be calibrated."""
    rate = 1.0 / (grid[1] - grid[0]) if grid.size > 1 else 1.0
    j_lp = filters.lowpass(j_db, rate, min(cfg.ocdr_lowpass_hz, 0.4 * rate))
    fit = fit_jiggle(j_lp, ocdr, min_windows=cfg.jiggle_min_windows)
    if fit is None:
        return None, None, [f"jiggle: only {int(np.isfinite(ocdr).sum())} steep calibration "
                            f"windows (need {cfg.jiggle_min_windows}); jiggle speed not used"]
    u = jiggle_speed(j_db, fit)
    hf = j_db - j_lp
    hf = hf[np.isfinite(hf)]
    j_noise = 1.4826 * np.median(np.abs(hf - np.median(hf))) if hf.size else 0.0
    # Errors, relative (log) units. White: the window-to-window scatter of J. Correlated
    # over jiggle_error_time_s (a smoother state, see tagpipe.stages.fusion.speed): the
    # calibration's residual -- the law's own slow scatter and the depth-rate speed's,
    # which cannot be told apart -- and the fit's slope error at this J, which grows away
    # from the calibration's mean J. Constant over the record (one more state): the fit's
    # level error. (The slope error as a constant state of its own was tried: the speed's
    # spread prior then pushes speed variations into it and biases level speeds by 5-10 %.)
    cov = fit.param_cov
    rel_white = fit.b_per_db * j_noise
    # The errors are relative, so in m/s they scale with the local speed: the jiggle speed
    # of the low-passed J, never the noisy sample itself (z = U + u_k e with u_k = z_k
    # would let "U = 0, e = 1" explain every sample: a bias toward zero). The record's
    # median instead doubled the error of slow surface speeds (half the median), and the
    # smoother blamed their whole difference from the dive speed on the jiggle.
    dj_lp = np.where(np.isfinite(j_lp), j_lp, fit.j_mean_db) - fit.j_mean_db
    u_lp = jiggle_speed(fit.j_mean_db + dj_lp, fit)
    dj = j_db - fit.j_mean_db
    column_std = u * np.sqrt(rel_white ** 2 + fit.log_residual_std ** 2 + cov[0, 0]
                             + 2 * dj * cov[0, 1] + dj * dj * cov[1, 1])
    rel_corr = np.sqrt(fit.log_residual_std ** 2
                       + np.maximum(2 * dj_lp * cov[0, 1] + dj_lp * dj_lp * cov[1, 1], 0.0))
    obs = SpeedObservation("jiggle", grid, u, u_lp * rel_white,
                           correlated_std_mps=u_lp * rel_corr,
                           correlation_time_s=cfg.jiggle_error_time_s,
                           calibration_coef_mps=u_lp[:, None],
                           calibration_cov=np.asarray(cov, dtype=np.float64)[:1, :1])
    used = np.isfinite(j_lp) & np.isfinite(ocdr) & (ocdr > 0)
    runs = np.flatnonzero(np.diff(np.concatenate([[0], used.astype(np.int8), [0]]))).reshape(-1, 2)
    half = 0.5 / rate
    info = fit.as_dict()
    info.update(
        law="speed_mps = a_mps * exp(b_per_db * J_db)", window_noise_db=float(j_noise),
        window_s=cfg.jiggle_window_s, band_hz=list(cfg.jiggle_band_hz),
        calibration="orientation-corrected depth rate where |pitch| > "
                    f"{np.degrees(cfg.jiggle_min_pitch_rad):g} deg and depth > "
                    f"{cfg.jiggle_min_depth_m:g} m, both low-passed at {cfg.ocdr_lowpass_hz:g} Hz",
        calibration_intervals_s=[[float(grid[a] - half), float(grid[b - 1] + half)]
                                 for a, b in runs],
        white_rel_std=float(rel_white), correlated_rel_std=float(fit.log_residual_std),
        level_rel_std=float(np.sqrt(cov[0, 0])), slope_rel_std_per_db=float(np.sqrt(cov[1, 1])),
        error_time_s=cfg.jiggle_error_time_s)
    return (obs, column_std), info, []


def _motion_acceleration(att, gyro, speed_mps, fs, speed_lowpass_hz):
    """Specific force of the animal's own motion along its body axis, FRD [m/s²].

    For a body moving along its x axis at speed U and turning at body rates
    ``(p, q, r)``, the acceleration in body axes is ``(dU/dt, r U, -q U)``. The
    accelerometer adds it to gravity's reaction, so it biases the low-passed
    attitude in every turn, pitch change and speed change. Rates come from the
    gyro when there is one, else from the derivatives of the first-pass
    attitude. (The tag's lever arm about the centre of rotation is unknown and
    ignored.) The speed is taken below ``speed_lowpass_hz`` (the caller gives 0.2 Hz, the
    smoother's manoeuvre band, or its attitude low-pass when lower): the smoothed speed
    resolves no stroke, and its faster wiggles — depth noise the smoother follows — would enter
    through dU/dt and the rates × U (at 1 Hz, with a 0.5-Hz cut, a beaked whale's record gave
    70 strokes at a median 0.15 Hz instead of 167 at 0.22 Hz).
    """
    u = filters.lowpass(speed_mps, fs, speed_lowpass_hz, keep_nan=False)
    du = filters.lowpass(filters.central_difference(u, fs), fs, speed_lowpass_hz, keep_nan=False)
    if gyro is not None:
        rates, _ = filters.bridge_nans(gyro)
    else:
        p, _ = filters.bridge_nans(att.pitch_rad)
        r, _ = filters.bridge_nans(np.unwrap(filters.bridge_nans(att.roll_rad)[0]))
        h = att.heading_rad
        h = np.zeros_like(p) if not np.isfinite(h).any() else np.unwrap(filters.bridge_nans(h)[0])
        dp, dr, dh = (filters.central_difference(x, fs) for x in (p, r, h))
        cp, sp, cr, sr = np.cos(p), np.sin(p), np.cos(r), np.sin(r)
        rates = np.column_stack([dr - dh * sp, dp * cr + dh * sr * cp, -dp * sr + dh * cr * cp])
    out = np.column_stack([du, rates[:, 2] * u, -rates[:, 1] * u])
    return np.where(np.isfinite(out), out, 0.0)
