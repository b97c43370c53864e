"""How the tag-driven inverse's powers respond to what it assumed: the parameter priors and the
fused speed's level, for the power band (:mod:`tagpipe.stages.energetics.bands`).

The inverse fixes two unknowns of a deployment from two measurements: the per-stroke amplitude
scale a from the torso's pitch oscillation the tag measured (the observation model), and the
drag factor k from the fused speed (the outer loop of
:mod:`tagpipe.stages.bending.amplitude_refine`).  Had the animal's mass, fluke area or
ball-vertebra stiffness been other than the parameter set's, or the fused speed's level other
than it is, the inverse would have found other a and k, and other powers.  This module measures
that to first order on the model itself, in prescribed motion:

1. On up to ``windows`` stretches of the record (``window_s`` each, centred on the stroking of
   equal parts of it), the final kinematics is run through :func:`tagpipe.stages.dynamics.run_model`
   (both × f_seg / f for strokes slower than the driven run's ``segment_frequency_hz`` f_seg)
   with the deployment's swimmer at its drag factor (the base) and with variants, one change
   each: the amplitude scale × (1 + h_a), the drag factor × (1 + h), the body mass × (1 + h)
   (the girth follows, :func:`tagpipe.model.params.scaled`), the fluke area × (1 + h) at its
   aspect ratio, and the spring's stiffnesses × (1 + h).  A variant starts its segments from the
   base's steady states; their warm-up, and the first :data:`SETTLE_S` of a window, are not used.
2. Per variant, over the strokes inside the windows, the medians of ln(X_variant / X_base) per
   unit of ln(1 + h) for the torso-pitch fundamental Π, the model speed U, and the stroke means
   of the joint and thrust power: the log-slopes α, β, γ.
3. The inverse's answer to a change ε of a parameter θ keeps what it measured: the pitch and the
   speed stay, so the amplitude and the drag factor move by (δa, δk) solving
   ``α_a δa + α_k δk = −α_θ ε`` and ``β_a δa + β_k δk = −β_θ ε``; the power then changes by
   ``n_θ ε = (γ_θ + γ_a δa/ε + γ_k δk/ε) ε``.  A change ε of the fused speed's level moves the
   right-hand side of the speed equation to ε (pitch unchanged): ``n_U``.  Without the outer loop
   (k fixed) the pitch equation alone gives δa and the fused speed does not reach the powers.
   With the gait-law amplitude the run's speed loop holds the fused speed itself, so a variant's
   power change is already the answer (``n_θ = γ_θ``, and no amplitude or drag runs are needed).

Positive work uses the joint power's exponents.  The exponents are the model's; the prior σ that
multiply them are the configuration's (:class:`tagpipe.stages.energetics.core.EnergeticsConfig`).
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from tagpipe.errors import TagpipeError

logger = logging.getLogger(__name__)

__all__ = ["InverseResponse", "band_response", "inverse_response", "variant_params", "solve_response",
           "response_windows", "PARAMETERS", "SETTLE_S"]

#: The parameters with a prior, in the order of the band's draws.
PARAMETERS = ("mass", "fluke_area", "stiffness")
#: Strokes starting less than this after a window's start are not used (the segments' start) [s].
SETTLE_S = 15.0


@dataclasses.dataclass(frozen=True)
class InverseResponse:
    """First-order response of a deployment's powers to the priors (module docstring).

    Attributes
    ----------
    parameter_exponents : dict
        ``{"joint_power": {"mass": n, "fluke_area": n, "stiffness": n}, "thrust_power": {...}}``,
        d ln P / d ln θ through the inverse [-] (NaN where not measured).
    speed_exponents : dict
        ``{"joint_power": n_U, "thrust_power": n_U}``, d ln P / d ln U_fused through the inverse
        [-] (0 without the outer loop).
    amplitude_exponents : dict
        ``{"joint_power": n_a, "thrust_power": n_a}``, a stroke's d ln P / d ln a at the speed
        held, ``γ_a − β_a γ_k / β_k`` (the amplitude run's change less that of its speed change,
        which the drag run measures at a fixed amplitude) [-]: the per-stroke exponent of the
        band (a stroke stronger than estimated barely changes the speed within it).  NaN with
        the gait-law amplitude.
    slopes : dict
        Per variant, the measured log-slopes ``{"pitch": α, "speed": β, "joint_power": γ,
        "thrust_power": γ}`` [-].
    mode : str
        ``"tag-loop"``, ``"tag"`` (no outer loop) or ``"speed-loop"`` (gait-law amplitude).
    windows_s : list of (float, float)
        The stretches run [s].
    strokes : int
        Strokes the medians are taken over [-].
    """

    parameter_exponents: dict
    speed_exponents: dict
    amplitude_exponents: dict
    slopes: dict
    mode: str
    windows_s: list
    strokes: int

    def as_dict(self) -> dict:
        """JSON-able fields (NaN as None)."""
        def clean(x):
            if isinstance(x, dict):
                return {k: clean(v) for k, v in x.items()}
            if isinstance(x, (list, tuple)):
                return [clean(v) for v in x]
            if isinstance(x, float) and not np.isfinite(x):
                return None
            return x
        return clean(dataclasses.asdict(self))


def variant_params(params, parameter: str, factor: float):
    """The parameter set with one prior parameter × ``factor`` [-].

    ``mass``: :func:`tagpipe.model.params.scaled` (same length, the girth follows);
    ``fluke_area``: span and chords × √factor (the aspect ratio and chord law kept), the stated
    area × factor; ``stiffness``: every ball-vertebra stiffness coefficient × factor.
    """
    from tagpipe.model.params import scaled

    if parameter == "mass":
        return scaled(params, mass_kg=params.body.mass_kg * factor)
    if parameter == "fluke_area":
        r = float(np.sqrt(factor))
        fp = params.fluke
        fluke = dataclasses.replace(fp, span_per_length=fp.span_per_length * r,
                                    root_chord_per_length=fp.root_chord_per_length * r,
                                    tip_chord_per_length=fp.tip_chord_per_length * r,
                                    area_per_length2=fp.area_per_length2 * factor)
        return dataclasses.replace(params, fluke=fluke)
    if parameter == "stiffness":
        sp = params.spring
        keys = ("k_lin_ventral_Nm_rad", "k_qdr_ventral_Nm_rad2", "k_lin_dorsal_Nm_rad",
                "k_qdr_dorsal_Nm_rad2")
        return dataclasses.replace(params, spring=dataclasses.replace(
            sp, **{k: getattr(sp, k) * factor for k in keys}))
    raise ValueError(f"unknown prior parameter {parameter!r}")


def solve_response(slopes: dict, mode: str) -> tuple[dict, dict]:
    """``(parameter_exponents, speed_exponents)`` from the measured slopes (module docstring,
    step 3) [-]."""
    powers = ("joint_power", "thrust_power")
    nan = float("nan")
    par = {p: {} for p in powers}
    spd = {p: 0.0 for p in powers}
    if mode == "speed-loop":
        for p in powers:
            for name in PARAMETERS:
                par[p][name] = slopes.get(name, {}).get(p, nan)
        return par, spd
    a, k = slopes.get("amplitude", {}), slopes.get("drag", {})
    if mode == "tag-loop":
        A = np.array([[a.get("pitch", nan), k.get("pitch", nan)],
                      [a.get("speed", nan), k.get("speed", nan)]], dtype=float)
        ok = np.all(np.isfinite(A)) and abs(np.linalg.det(A)) > 1e-6 * max(np.abs(A).max(), 1e-12) ** 2
    else:
        A = np.array([[a.get("pitch", nan)]], dtype=float)
        ok = bool(np.isfinite(A[0, 0]) and abs(A[0, 0]) > 1e-6)

    def answer(rhs):
        if not ok or not np.all(np.isfinite(rhs)):
            return {p: nan for p in powers}
        d = np.linalg.solve(A, rhs)
        g = [np.array([a.get(p, nan), k.get(p, nan)][:d.size]) for p in powers]
        return {p: float(gp @ d) for p, gp in zip(powers, g)}

    for name in PARAMETERS:
        s = slopes.get(name, {})
        rhs = -np.array([s.get("pitch", nan), s.get("speed", nan)][:A.shape[0]], dtype=float)
        move = answer(rhs)
        for p in powers:
            par[p][name] = s.get(p, nan) + move[p]
    if mode == "tag-loop":
        spd = answer(np.array([0.0, 1.0]))
    return par, spd


def response_windows(t0, t1, t_min: float, t_max: float, windows: int,
                     window_s: float) -> list[tuple[float, float]]:
    """Up to ``windows`` non-overlapping stretches of ``window_s`` inside [t_min, t_max], each
    centred on the median stroke of an equal part of the stroking (parts with < 10 strokes are
    skipped) [s]."""
    mid = 0.5 * (np.asarray(t0, float) + np.asarray(t1, float))
    mid = np.sort(mid[np.isfinite(mid)])
    if mid.size < 10:
        return []
    span = min(window_s, t_max - t_min)
    out: list[tuple[float, float]] = []
    for part in np.array_split(mid, max(1, min(windows, mid.size // 10))):
        if part.size < 10:
            continue
        c = float(np.clip(np.median(part), t_min + span / 2, t_max - span / 2))
        w = (c - span / 2, c + span / 2)
        if out and w[0] < out[-1][1]:
            w = (out[-1][1], min(out[-1][1] + span, t_max))
            if w[1] - w[0] < 0.5 * span:
                continue
        out.append(w)
    return out


def _crop(kin, lo: float, hi: float):
    t = np.asarray(kin.time_s, dtype=float)
    sl = slice(int(np.searchsorted(t, lo)), int(np.searchsorted(t, hi, side="right")))
    n = t.size
    values = {f.name: getattr(kin, f.name) for f in dataclasses.fields(kin)}
    return dataclasses.replace(kin, **{k: v[sl] for k, v in values.items()
                                       if isinstance(v, np.ndarray) and v.ndim >= 1
                                       and v.shape[0] == n})


def _scaled_amplitude(kin, factor: float, gait_params):
    from tagpipe.stages.bending.core import joint_series

    amp = np.asarray(kin.amplitude_scale, dtype=float) * factor
    th, rate = joint_series(np.asarray(kin.time_s, float), kin.gait_cycle_fraction, amp,
                            kin.bias_rad, kin.bias_gate, kin.spring_frequency_hz, gait_params)
    return dataclasses.replace(kin, amplitude_scale=amp, joint_angle_rad=th, joint_rate_rad_s=rate)


def _stroke_signals(model, kin, s0, s1) -> dict:
    from tagpipe.stages.bending.amplitude_refine import model_pitch_amplitudes, stroke_powers
    from tagpipe.stages.bending.phase import stroke_phase

    jp, tp, u = stroke_powers(model, s0, s1)
    zeta = stroke_phase(s0, s1, np.asarray(model.time_s, float)).cycle_fraction
    return {"joint_power": jp, "thrust_power": tp, "speed": u,
            "pitch": model_pitch_amplitudes(model, zeta, s0, s1)}


def inverse_response(kinematics, swimmer, model_params, gait_params, dynamics_config, *,
                     strokes_s, windows: int = 1, window_s: float = 90.0, step: float = 0.1,
                     amplitude_step: float = 0.05) -> InverseResponse | None:
    """Measure the response of module docstring on the deployment's final kinematics.

    Parameters
    ----------
    kinematics : tagpipe.kinematics.Kinematics
        The final bending profile (its ``meta["amplitude"]`` says the source and the drag factor
        the last run was made at).
    swimmer : tagpipe.model.swimmer.SwimmerModel
        The deployment's swimmer (drag factor 1).
    model_params : tagpipe.model.params.ModelParams
        Its parameter set (the variants are built from it).
    gait_params : tagpipe.model.gait.params.SteadyConfig
    dynamics_config : tagpipe.stages.dynamics.DynamicsConfig
    strokes_s : (ndarray, ndarray)
        Stroke starts and ends [s].
    windows, window_s : int, float
        Stretches run and their length [-, s].
    step, amplitude_step : float
        Relative change h of each variant parameter, and h_a of the amplitude scale [-].

    Returns
    -------
    InverseResponse or None
        None when the record has fewer than 10 strokes inside the stretches.
    """
    from tagpipe.stages.dynamics import build_model, run_model

    rec = dict(dict(kinematics.meta or {}).get("amplitude") or {})
    if rec.get("source") == "tag":
        mode = "tag-loop" if rec.get("drag_factor_loop") else "tag"
    else:
        mode = "speed-loop"
    k_run = float(rec.get("drag_factor_applied") or 1.0) if mode != "speed-loop" else 1.0
    t = np.asarray(kinematics.time_s, dtype=float)
    t0, t1 = (np.asarray(x, dtype=float) for x in strokes_s)
    # slower strokers get longer stretches, as the driven run's segments do
    dur = (t1 - t0)[np.isfinite(t1 - t0) & (t1 > t0)]
    stretch = max(1.0, float(np.median(dur)) * dynamics_config.segment_frequency_hz) \
        if dur.size else 1.0
    settle = SETTLE_S * stretch
    spans = response_windows(t0, t1, float(t[0]), float(t[-1]), windows, window_s * stretch)
    if not spans:
        return None
    base = swimmer.with_drag_factor(k_run)
    variants = {name: (lambda n=name: build_model(variant_params(model_params, n, 1 + step),
                                                  dynamics_config).with_drag_factor(k_run), step)
                for name in PARAMETERS}
    if mode != "speed-loop":
        variants["drag"] = (lambda: swimmer.with_drag_factor(k_run * (1 + step)), step)
        variants["amplitude"] = (None, amplitude_step)
    built = {name: (make() if make is not None else base) for name, (make, _) in variants.items()}
    acc: dict[str, dict[str, list]] = {name: {} for name in variants}
    used = 0
    for lo, hi in spans:
        inside = (t0 >= lo + settle) & (t1 <= hi) & np.isfinite(t0) & np.isfinite(t1)
        if inside.sum() < 3:
            continue
        kin = _crop(kinematics, lo, hi)
        s0, s1 = t0[inside], t1[inside]
        ref = _stroke_signals(run_model(kin, model_params, gait_params, dynamics_config,
                                        model=base), kin, s0, s1)
        used += int(inside.sum())
        for name, (_, h) in variants.items():
            kv = _scaled_amplitude(kin, 1 + h, gait_params) if name == "amplitude" else kin
            out = _stroke_signals(run_model(kv, model_params, gait_params, dynamics_config,
                                            model=built[name], start_model=base), kv, s0, s1)
            with np.errstate(invalid="ignore", divide="ignore"):
                for key, x in out.items():
                    acc[name].setdefault(key, []).append(np.log(x / ref[key]) / np.log1p(h))
    if used < 10:
        return None
    slopes = {}
    for name, per in acc.items():
        slopes[name] = {}
        for key, parts in per.items():
            x = np.concatenate(parts)
            x = x[np.isfinite(x)]
            slopes[name][key] = float(np.median(x)) if x.size >= 10 else float("nan")
    par, spd = solve_response(slopes, mode)
    amp = {p: float("nan") for p in ("joint_power", "thrust_power")}
    if mode != "speed-loop":
        a, k = slopes["amplitude"], slopes["drag"]
        with np.errstate(invalid="ignore", divide="ignore"):
            amp = {p: float(a.get(p, np.nan) - a.get("speed", np.nan) * k.get(p, np.nan)
                            / k.get("speed", np.nan)) for p in amp}
    logger.info("inverse response (%s, %d strokes in %d stretches): joint power vs mass %.2f, "
                "fluke area %.2f, stiffness %.2f, fused speed %.2f", mode, used, len(spans),
                par["joint_power"]["mass"], par["joint_power"]["fluke_area"],
                par["joint_power"]["stiffness"], spd["joint_power"])
    return InverseResponse(parameter_exponents=par, speed_exponents=spd,
                           amplitude_exponents=amp, slopes=slopes,
                           mode=mode, windows_s=[list(map(float, w)) for w in spans],
                           strokes=used)


def _usable(response: InverseResponse, priors: dict) -> bool:
    """Every exponent the band needs is finite (a prior with σ 0 needs none)."""
    for law in ("joint_power", "thrust_power"):
        needed = [response.parameter_exponents[law].get(name, np.nan)
                  for name, s in priors.items() if s > 0]
        if response.mode == "tag-loop":
            needed.append(response.speed_exponents[law])
        if not np.all(np.isfinite(needed)):
            return False
    return True


def band_response(kinematics, swimmer, model_params, gait_params, dynamics_config,
                  energetics_config, strokes_s):
    """The deployment's :func:`inverse_response` for its power band, recorded in the
    kinematics' meta under ``"band_response"``.

    Returns
    -------
    kinematics : tagpipe.kinematics.Kinematics
    response : InverseResponse or None
        None when not measured: ``response_windows = 0``, nothing to propagate (gait-law
        amplitude and every prior σ 0), no swimmer, or too few strokes.
    """
    ec = energetics_config
    tag = dict(kinematics.meta or {}).get("amplitude", {}).get("source") == "tag"
    wanted = tag or any(v > 0 for v in ec.prior_rel_std().values())
    if swimmer is None or ec.response_windows == 0 or not wanted:
        return kinematics, None
    try:
        response = inverse_response(kinematics, swimmer, model_params, gait_params,
                                    dynamics_config, strokes_s=strokes_s,
                                    windows=ec.response_windows, window_s=ec.response_window_s)
    except TagpipeError as exc:
        # a variant the parameter set does not allow (e.g. a fluke too large for its joints)
        # costs the band its priors, not the deployment its results
        logger.warning("power band without the parameter priors and the fused speed's level: "
                       "a response run failed (%s)", exc)
        return kinematics, None
    if response is None:
        logger.warning("power band without the parameter priors and the fused speed's level: "
                       "fewer than 10 strokes in the response stretches")
    elif not _usable(response, ec.prior_rel_std()):
        logger.warning("power band without the parameter priors and the fused speed's level: "
                       "the response runs gave no finite exponents (%s)", response.as_dict())
        response = None
    meta = {**dict(kinematics.meta), "band_response": None if response is None
            else response.as_dict()}
    return dataclasses.replace(kinematics, meta=meta), response
