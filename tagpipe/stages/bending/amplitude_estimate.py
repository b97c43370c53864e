"""Per-stroke bending amplitude from what the tag measured (``[bending] amplitude_source = "tag"``).

The driven run plays the amplitude scale ``a`` on top of the speed balance: the joint amplitude is
``a (1 + c_ff) Δθ⁰`` with ``1 + c_ff = (1 + c*(V)) √(1 + M V̇ / D(V))`` the steady correction at
the fused speed V with the thrust for its change (:meth:`SteadyStartTable.feed_forward`).  So
``a = 1`` is the speed balance and the gait law (the documented prior), and ``a`` is what the tag
adds to it, stroke by stroke.

Observation model (:class:`ObservationModel`).  Over the periodic steady state at speed V the
model's torso pitch has the fundamental amplitude ``P*(V)`` at the joint amplitude
``(1 + c*(V)) Δθ⁰`` (the start table the phase calibration and the driven run use, cached per
parameter set).  The torso's pitch response to the joint motion is taken as linear in the
amplitude, so a stroke of scale ``a`` shows the pitch amplitude ``a √(1 + M V̇/D) P*(V)`` and the
pitch-rate amplitude ``2π f`` times it.  The torso is one rigid segment, so both are the same at
every tag position on it (the specific forces, which are not used here, are not).

Measurements (:func:`tag_stroke_signals`).  Per stroke, a least-squares fit over the stroke of
``c₀ + c₁ (t − t_m) + c cos 2πζ + s sin 2πζ`` and the second harmonic (ζ the stroke phase of
:func:`tagpipe.stages.bending.core.
stroke_phase`) to the gyroscope's pitch rate when the record has one (pitch-rate amplitude divided
by 2π f: the pitch amplitude it implies), else to the fused pitch.  The fit's σ is the residual
RMS × √(2 / (N_eff − 6)), N_eff = duration × :data:`INDEPENDENT_RATE_HZ` (the residual is
correlated over about 0.04 s; at most the samples, at least 8; the fit took 6 degrees of freedom), combined with a relative floor ``tag_model_std`` for the observation model
itself (linearity, the frequency off the gait law).  A stroke whose ``a_tag`` falls outside
[1/:data:`TAG_SCALE_RANGE`, :data:`TAG_SCALE_RANGE`] has no tag measurement (its pitch
oscillation is not the bending's: a roll, a turn, a pitch change within the stroke).

Smoother (:func:`smooth_amplitudes`).  A Kalman filter with Rauch–Tung–Striebel smoother
(``filterpy``) over the stroke sequence: the state is ``a − 1``, AR(1) from stroke to stroke with
coefficient ``amplitude_stroke_correlation`` and stationary σ ``amplitude_prior_std`` (the prior:
the gait law's amplitude ± that), reset to the prior after a glide; per stroke two measurements:
the tag's ``a_tag`` with its σ, and the speed balance ``a = 1`` with σ
``√(speed_balance_std² + (σ_V/V)²)`` (a stroke that is stronger than the speed needs barely
changes the speed within the stroke; the speed's own σ adds).  Per stroke: the estimate, its σ and
the source that carries the larger share of the information (``"tag"`` or ``"speed-balance"``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["ObservationModel", "TagStrokeSignals", "AmplitudeEstimate", "tag_stroke_signals",
           "fit_fundamental", "smooth_amplitudes", "estimate_stroke_amplitudes", "amplitude_series",
           "stroke_means", "INDEPENDENT_RATE_HZ", "TAG_SCALE_RANGE"]

#: A stroke whose pitch implies a scale outside [1/this, this] measures something else than the
#: bending (a roll, a turn, a pitch change within the stroke): no tag measurement (assumed) [-].
TAG_SCALE_RANGE = 4.0
#: Independent residual samples per second of a stroke fit (correlation ≈ 0.04 s, assumed: the
#: sensors' noise after their anti-alias filters) [Hz].
INDEPENDENT_RATE_HZ = 25.0


@dataclasses.dataclass(frozen=True, eq=False)
class ObservationModel:
    """How a tag on the torso sees the amplitude scale, from the model's steady states.

    Attributes
    ----------
    speed_mps : ndarray, shape (S,)
    pitch_amplitude_rad : ndarray, shape (S,)
        Steady torso-pitch fundamental amplitude P*(V) at the speed balance (a = 1) [rad].
    frequency_hz : ndarray, shape (S,)
        Gait frequency of the steady state [Hz].
    drag_N : ndarray, shape (S,)
        Steady drag D(V) [N].
    mass_kg : float
        Mass of the acceleration term [kg].
    """

    speed_mps: np.ndarray
    pitch_amplitude_rad: np.ndarray
    frequency_hz: np.ndarray
    drag_N: np.ndarray
    mass_kg: float

    @classmethod
    def from_start_table(cls, table, mass_kg: float) -> "ObservationModel":
        """From a :class:`~tagpipe.model.solve.steady_start.SteadyStartTable` (its converged rows when
        there are any)."""
        ok = np.asarray(table.converged, dtype=bool)
        ok = ok if ok.any() else np.ones_like(ok)
        return cls(np.asarray(table.speed_mps, float)[ok],
                   np.asarray(table.pitch_amplitude_rad, float)[ok],
                   np.asarray(table.frequency_hz, float)[ok],
                   np.asarray(table.mean_drag_N, float)[ok], float(mass_kg))

    def pitch_amplitude_at(self, speed_mps, acceleration_mps2=0.0) -> np.ndarray:
        """Pitch amplitude of a stroke with a = 1 at speed and acceleration [rad]."""
        v = np.asarray(speed_mps, dtype=float)
        vc = np.clip(v, self.speed_mps[0], self.speed_mps[-1])
        p = np.interp(vc, self.speed_mps, self.pitch_amplitude_rad)
        drag = np.interp(vc, self.speed_mps, self.drag_N) * (v / vc) ** 2
        ratio = 1.0 + self.mass_kg * np.asarray(acceleration_mps2, float) / np.maximum(drag, 1e-9)
        return p * np.sqrt(np.maximum(ratio, 0.04))

    def as_dict(self) -> dict:
        """JSON-able form (for the run's provenance)."""
        return {"speed_mps": self.speed_mps.tolist(),
                "pitch_amplitude_rad": self.pitch_amplitude_rad.tolist(),
                "frequency_hz": self.frequency_hz.tolist(), "drag_N": self.drag_N.tolist(),
                "mass_kg": self.mass_kg}


def fit_fundamental(time_s, values, zeta, t0, t1):
    """Fundamental amplitude of ``values`` against the stroke phase over each [t0, t1).

    Returns
    -------
    amplitude, sigma : ndarray, shape (k,)
        √(c² + s²) and its σ from the residual (module docstring); NaN where the stroke holds
        fewer than 8 finite samples [unit of ``values``].
    """
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(values, dtype=float)
    z = np.asarray(zeta, dtype=float)
    i0 = np.searchsorted(t, t0)
    i1 = np.searchsorted(t, t1)
    amp = np.full(len(i0), np.nan)
    sig = np.full(len(i0), np.nan)
    for k, (a, b) in enumerate(zip(i0, i1)):
        tt, xx, zz = t[a:b], x[a:b], z[a:b]
        ok = np.isfinite(xx)
        if ok.sum() < 8:
            continue
        tt, xx, zz = tt[ok], xx[ok], zz[ok]
        w = 2 * np.pi * zz
        # the second harmonic (the surge's and the heave's share of the pitch) leaves the residual
        design = np.stack([np.ones_like(tt), tt - tt.mean(), np.cos(w), np.sin(w), np.cos(2 * w),
                           np.sin(2 * w)], axis=1)
        coef, *_ = np.linalg.lstsq(design, xx, rcond=None)
        res = xx - design @ coef
        amp[k] = float(np.hypot(coef[2], coef[3]))
        # the residual lost 6 of the N_eff degrees of freedom to the fit
        n_eff = max(8.0, min(tt.size, (tt[-1] - tt[0]) * INDEPENDENT_RATE_HZ))
        sig[k] = float(np.sqrt(np.mean(res * res)) * np.sqrt(2.0 / (n_eff - 6.0)))
    return amp, sig


@dataclasses.dataclass(frozen=True, eq=False)
class TagStrokeSignals:
    """Per-stroke pitch-oscillation amplitude as the tag measured it.

    Attributes
    ----------
    pitch_amplitude_rad, pitch_amplitude_std_rad : ndarray, shape (k,)
        Implied torso-pitch fundamental amplitude and its fit σ [rad].
    signal : str
        ``"gyro pitch rate"`` or ``"fused pitch"``.
    """

    pitch_amplitude_rad: np.ndarray
    pitch_amplitude_std_rad: np.ndarray
    signal: str


def tag_stroke_signals(fused, zeta, t0, t1, frequency_hz) -> TagStrokeSignals:
    """The tag's per-stroke pitch amplitude (module docstring).

    Parameters
    ----------
    fused : tagpipe.stages.fusion.Fused
        ``time_s``, ``pitch_rad`` and, when present, ``gyro_radps`` (FRD, [p, q, r]).
    zeta : ndarray
        Stroke phase on ``fused.time_s`` [cycles].
    t0, t1, frequency_hz : ndarray, shape (k,)
        Stroke start, end [s] and frequency [Hz].
    """
    gyro = getattr(fused, "gyro_radps", None)
    if gyro is not None and np.isfinite(np.asarray(gyro)[:, 1]).mean() > 0.5:
        a, s = fit_fundamental(fused.time_s, np.asarray(gyro)[:, 1], zeta, t0, t1)
        w = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
        return TagStrokeSignals(a / w, s / w, "gyro pitch rate")
    a, s = fit_fundamental(fused.time_s, fused.pitch_rad, zeta, t0, t1)
    return TagStrokeSignals(a, s, "fused pitch")


@dataclasses.dataclass(frozen=True, eq=False)
class AmplitudeEstimate:
    """Smoothed per-stroke amplitude scale (module docstring), arrays of shape (k,).

    Attributes
    ----------
    scale, scale_std : ndarray
        a and its σ [-].
    source : ndarray of str
        ``"tag"`` or ``"speed-balance"``: the measurement with the larger information share.
    tag_scale, tag_scale_std : ndarray
        The tag's own a_tag and σ (NaN where it has none) [-].
    reference_pitch_amplitude_rad : ndarray
        P*(V) √(1 + M V̇/D): the observation model's pitch amplitude at a = 1 [rad].
    measured_pitch_amplitude_rad, measured_pitch_amplitude_std_rad : ndarray
        The tag's pitch amplitude and its fit σ [rad].
    signal : str
        The tag signal measured (:class:`TagStrokeSignals`).
    """

    scale: np.ndarray
    scale_std: np.ndarray
    source: np.ndarray
    tag_scale: np.ndarray
    tag_scale_std: np.ndarray
    reference_pitch_amplitude_rad: np.ndarray
    measured_pitch_amplitude_rad: np.ndarray
    measured_pitch_amplitude_std_rad: np.ndarray
    signal: str


def smooth_amplitudes(tag_scale, tag_scale_std, speed_rel_std, new_bout, *, prior_std: float,
                      correlation: float, speed_balance_std: float, centre: float = 1.0) -> tuple:
    """RTS-smoothed a − centre over the strokes (module docstring).

    Parameters
    ----------
    tag_scale, tag_scale_std : ndarray, shape (k,)
        The tag's a_tag and σ (NaN: no tag measurement) [-].
    speed_rel_std : ndarray, shape (k,)
        σ_V / V of the stroke's fused speed (NaN taken as 1) [-].
    new_bout : ndarray of bool, shape (k,)
        The stroke follows a glide or a gap (the state restarts from the prior).
    prior_std, correlation, speed_balance_std : float
        Stationary σ of a, stroke-to-stroke AR(1) coefficient, σ of the speed balance [-].
    centre : float
        The scale of the speed balance and the prior's mean [-]: 1 for the parameter set's own
        drag; √k_D for a model whose drag is × k_D (thrust grows as the amplitude², so that is
        the amplitude it needs at the fused speed; :mod:`tagpipe.stages.bending.amplitude_refine`).

    Returns
    -------
    scale, scale_std, tag_share : ndarray, shape (k,)
        a, its σ and the tag's share of the information of a.
    """
    from filterpy.kalman import KalmanFilter

    k = len(tag_scale)
    if k == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    zt = np.asarray(tag_scale, dtype=float) - centre
    st = np.asarray(tag_scale_std, dtype=float)
    has_tag = np.isfinite(zt) & np.isfinite(st) & (st > 0)
    rel = np.nan_to_num(np.asarray(speed_rel_std, dtype=float), nan=1.0)
    s_sb = np.sqrt(speed_balance_std ** 2 + rel ** 2)
    kf = KalmanFilter(dim_x=1, dim_z=2)
    kf.x = np.zeros((1, 1))
    kf.P = np.array([[prior_std ** 2]])
    kf.H = np.ones((2, 1))
    phi = float(correlation)
    Fs, Qs, zs, Rs = [], [], [], []
    for i in range(k):
        restart = i == 0 or bool(new_bout[i])
        Fs.append(np.array([[0.0 if restart else phi]]))
        Qs.append(np.array([[prior_std ** 2 * (1.0 if restart else 1.0 - phi * phi)]]))
        r_tag = st[i] ** 2 if has_tag[i] else 1e12
        zs.append(np.array([[zt[i] if has_tag[i] else 0.0], [0.0]]))
        Rs.append(np.diag([r_tag, s_sb[i] ** 2]))
    kf.x = np.zeros((1, 1))
    kf.P = np.array([[prior_std ** 2]])
    means, covs, _, _ = kf.batch_filter(zs, Fs=Fs, Qs=Qs, Rs=Rs, update_first=False)
    xs, ps, _, _ = kf.rts_smoother(means, covs, Fs=Fs, Qs=Qs)
    info_tag = np.where(has_tag, 1.0 / np.where(has_tag, st, 1.0) ** 2, 0.0)
    share = info_tag / (info_tag + 1.0 / s_sb ** 2)
    return centre + xs[:, 0, 0], np.sqrt(ps[:, 0, 0]), share


def estimate_stroke_amplitudes(fused, zeta, t0, t1, frequency_hz, speed_mps, speed_std_mps,
                               acceleration_mps2, observation: ObservationModel, *, prior_std: float,
                               correlation: float, speed_balance_std: float,
                               tag_model_std: float, touch_tolerance_s: float = 1e-3
                               ) -> AmplitudeEstimate:
    """The per-stroke amplitude scale of a deployment (module docstring).

    Parameters
    ----------
    fused : tagpipe.stages.fusion.Fused
    zeta : ndarray
        Stroke phase on ``fused.time_s`` [cycles].
    t0, t1, frequency_hz : ndarray, shape (k,)
        Strokes, sorted [s], [s], [Hz].
    speed_mps, speed_std_mps, acceleration_mps2 : ndarray, shape (k,)
        Fused speed, its σ and its change over each stroke [m/s], [m/s], [m/s²].
    observation : ObservationModel
    prior_std, correlation, speed_balance_std, tag_model_std : float
        See :func:`smooth_amplitudes`; ``tag_model_std`` is the observation model's relative σ.
    touch_tolerance_s : float
        Strokes closer than this belong to one bout [s].
    """
    t0 = np.asarray(t0, dtype=float)
    t1 = np.asarray(t1, dtype=float)
    sig = tag_stroke_signals(fused, zeta, t0, t1, frequency_hz)
    p_ref = observation.pitch_amplitude_at(speed_mps, acceleration_mps2)
    with np.errstate(invalid="ignore", divide="ignore"):
        a_tag = sig.pitch_amplitude_rad / p_ref
        a_tag = np.where((a_tag > 1 / TAG_SCALE_RANGE) & (a_tag < TAG_SCALE_RANGE), a_tag, np.nan)
        s_tag = np.hypot(sig.pitch_amplitude_std_rad / p_ref, tag_model_std * a_tag)
        rel = np.asarray(speed_std_mps, float) / np.asarray(speed_mps, float)
    new_bout = np.ones(t0.size, dtype=bool)
    if t0.size > 1:
        new_bout[1:] = t0[1:] - t1[:-1] > touch_tolerance_s
    a, s, share = smooth_amplitudes(a_tag, s_tag, rel, new_bout, prior_std=prior_std,
                                    correlation=correlation, speed_balance_std=speed_balance_std)
    source = np.where(share >= 0.5, "tag", "speed-balance")
    return AmplitudeEstimate(a, s, source, a_tag, s_tag, p_ref, sig.pitch_amplitude_rad,
                             sig.pitch_amplitude_std_rad, sig.signal)


def amplitude_series(time_s, t0, t1, scale, transition_fraction: float) -> np.ndarray:
    """Per-stroke scales as a C² time series: held over each stroke, quintic smooth steps of
    ``transition_fraction`` × the shorter stroke centred on the boundaries of touching strokes,
    held through glides (the gate switches the amplitude off there) [-]."""
    t = np.asarray(time_s, dtype=float)
    a = np.asarray(scale, dtype=float)
    if a.size == 0:
        return np.ones(t.shape)
    t0 = np.asarray(t0, dtype=float)
    t1 = np.asarray(t1, dtype=float)
    bnd = 0.5 * (t1[:-1] + t0[1:])
    out = a[np.searchsorted(bnd, t)]
    for k in np.flatnonzero(np.diff(a)) + 1:
        w = max(transition_fraction * min(t1[k - 1] - t0[k - 1], t1[k] - t0[k]), 1e-6)
        lo, hi = np.searchsorted(t, [bnd[k - 1] - 0.5 * w, bnd[k - 1] + 0.5 * w])
        x = (t[lo:hi] - (bnd[k - 1] - 0.5 * w)) / w
        out[lo:hi] = a[k - 1] + (a[k] - a[k - 1]) * x ** 3 * (10 - 15 * x + 6 * x * x)
    return out


def stroke_means(t, x, t0, t1):
    """Means of a series over intervals (trapezoid rule).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, increasing [s].
    x : ndarray, shape (n,)
        Values [any unit].
    t0, t1 : ndarray, shape (k,)
        Interval starts and ends [s].

    Returns
    -------
    ndarray, shape (k,)
        Mean of ``x`` over each interval [unit of ``x``].
    """
    c = np.concatenate([[0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * np.diff(t))])
    return (np.interp(t1, t, c) - np.interp(t0, t, c)) / np.maximum(t1 - t0, 1e-9)
