"""Forward speed and depth from a Kalman filter + RTS smoother (filterpy).

State and model
---------------
The smoother runs on a decimated grid (``rate_hz``, default 2 Hz: hours of
data cost seconds in filterpy's Python loop) with state::

    x = [d, U, m, e_θ]    depth [m], forward speed [m/s], local mean speed [m/s],
                          pitch error [units of σ_θ]

and the time-varying transition over one step ``Δt``::

    d_k = d_{k-1} − Δt s_k U_{k-1} + Δt Ū c_k σ_θ,k e_θ,k-1   (d(depth)/dt = −U sin θ)
    U_k = a U_{k-1} + (1 − a) m_{k-1} + w_U,     a = exp(−Δt/τ)
    m_k = m_{k-1} + w_m
    e_θ,k = b e_θ,k-1 + w_θ,                     b = exp(−Δt/τ_θ)

``s_k`` and ``c_k`` are the means of ``sin θ`` and ``cos θ`` of the fused pitch
over the step (exact for the depth increment when U is constant within it),
after the low-pass that anti-aliases the depth: the increments are those of
the filtered depth, and an unfiltered ``sin θ`` aliases the stroke's pitch
oscillation onto the grid as depth rates the depth never shows (level speed
biased low: the sample's median fused speed was 1.68 m/s against a true 2.00).

Speed is an Ornstein–Uhlenbeck process about a slowly wandering mean ``m``
rather than a pure random walk: when the animal swims level and depth says
nothing about speed, the estimate relaxes toward the speed learnt on the
observable (steep) parts with a σ that grows to the stationary spread ``σ_U``
of speed about its mean — honest, bounded, never blowing up. ``m`` carries the
information from dives across level stretches. (A random walk instead makes σ
grow without bound through long level stretches and over-covers.) Speed
strays further from its mean in the surface band (``surface_band_m``:
breathing, setting off into a dive) and while the animal manoeuvres, so ``σ_U``
is ``surface_speed_spread_std_mps`` for steps that start or end in the band and
is scaled by ``1 + (g − 1)(1 − exp(−|θ̇|/ω))`` while the low-passed pitch
changes at ``θ̇``.

Pitch error. The fused pitch ``θ + δθ`` differs from the path's by a slowly
varying error (attitude low-pass, motion residuals, the angle of attack):
``ż = −U sin(θ + δθ) + U cos θ δθ + O(δθ²)`` adds ``U cos θ δθ`` to the depth
rate, linearised at the prior speed ``Ū``. The error is correlated over ``τ_θ``
and carried as the unit-variance Ornstein–Uhlenbeck state ``e_θ`` (``Q_θ =
1 − b²``), scaled by ``σ_θ,k = σ_θ + (σ_max − σ_θ)(1 − exp(−|θ̇_k|/ω_θ))``.
(It used to be white depth-rate noise of the same low-frequency density
``(Ū cos θ σ_θ)² 2τ_θ``, right only for averages much longer than ``τ_θ``: over
the few seconds on which a steep dive resolves speed it overstated the
depth-rate variance about ``2τ_θ/T`` times, and steep dives over-covered.)
The term keeps speed honest in level swimming (DTAG ``kalmanspeedest``):
without it every centimetre of unexplained depth change at ``θ ≈ 0`` would be
blamed on speed. It shrinks with ``cos θ``, so steep segments inform speed
strongly.

Process noise ``Q = diag(Q_d, Q_U, Q_m, Q_θ)``:

* ``Q_d = q_d Δt`` — vertical motion the model does not explain (heave, waves);
* ``Q_U = σ_U,k² (1 − a²)`` — keeps the stationary spread of ``U − m`` at ``σ_U``;
* ``Q_m = q_m Δt`` — the mean speed may drift over hours;
* ``Q_θ = 1 − b²`` — keeps the pitch error at its σ.

Calibrations (synthetic presets ``dolphin_scenario`` and
``steep_dive_scenario``, 1 h each, default sensor noise, with and without a
gyroscope, against the ground truth; seeds 5–7 only — the acceptance tests
use seeds 1–4):

* ``σ_θ = 0.4°`` without and ``0.15°`` with a gyroscope: rms of the fused-minus-true
  pitch low-passed at 0.1 Hz, 0.30–0.43° and 0.13–0.17°.
* The pitch rate θ̇ is that of the fused pitch low-passed at
  ``manoeuvre_lowpass_hz`` = 0.2 Hz (manoeuvres of several seconds, below any
  dolphin's strokes; the fusion lowers it to its attitude low-pass for slow
  strokers).
* ``σ_max = 1.4°``, ``ω_θ = 1°/s`` (``τ_θ = 10 s``): rms of the fused pitch (as
  the depth equation sees it, low-passed at 0.8 Hz) minus the true path pitch,
  binned by θ̇: without gyroscope 0.4–0.7° at rest, 1.0–1.2° at 0.5–1°/s,
  1.1–1.7° faster; with one 0.3–0.4° at rest, 0.5–1.2° at 0.5–2°/s, 0.1–0.6°
  faster (the curve is wide there).
* ``g = 3``, ``ω = 15°/s``: σ_U implied by the true speed's 0.5-s changes,
  ``rms ΔU / √(1 − a²)``, binned the same way: 0.11–0.12 m/s below 4°/s,
  0.13–0.16 at 4–8°/s, 0.20–0.38 above.
* ``surface_speed_spread_std_mps = 0.75``: rms of the true speed about the
  record's mean in the 1-m surface band, 0.67–0.84 m/s.
* ``σ_U = 0.2 m/s`` (τ = 5 s): among σ_U ∈ {0.2, 0.225, 0.25} the one whose mean
  ±1σ coverage over both presets with and without gyroscope lies nearest 0.683
  while ±3σ stays ≥ 0.97: mean 0.686 (0.59–0.75), ±3σ ≥ 0.986 (0.225: 0.714;
  0.25: 0.740). On the acceptance seeds 1–4 the same defaults give
  0.63–0.76 and ±3σ ≥ 0.981, speed error in steep dives ≤ 4.6 %.
  Physiological for a 2–3 m animal cruising at 1–3 m/s; change them for
  other species.

Measurements: depth (``H = [1, 0, 0]``, variance from the data's own noise
after the anti-alias filter, plus a floor) and any number of speed
observations (speed sensor, accelerometer jiggle; ``H = [0, 1, 0]``) with their
own variances.

Correlated observation errors: an RTS smoother that takes every 0.5-s jiggle
speed as independent averages its error down by the square root of the
number of observations within the speed's correlation time, so its σ is far
too small where the error is really a slowly varying bias (a calibration that
is 10 % off for a whole dive; a flow regime that shifts the jiggle law for a
minute). An observation may therefore split its error into a white part
(``std_mps``) and a correlated part (``correlated_std_mps`` with correlation
time ``correlation_time_s``). The correlated part is a state of its own, a
unit-variance Ornstein–Uhlenbeck error ``e`` (``e_k = c e_{k-1} + w``,
``c = exp(−Δt/τ_e)``, ``Q = 1 − c²``) entering its observation as
``z = U + σ_c,k e + v`` (``H = [0, 1, 0, …, σ_c,k, …]``). The smoother can
then learn the bias only where another source (steep depth rate, a speed
sensor) observes speed, and its σ returns to the correlated part's size
elsewhere — honest, where the white assumption is not.

An observation made through a fitted calibration (the jiggle law) also shares
the fit's parameter errors ``δ`` over the whole record: ``z = U + C_k δ + …``
with ``δ ~ N(0, calibration_cov)`` constant (``F = 1``, ``Q = 0``) and the
sensitivities ``C_k`` (``calibration_coef_mps``) of each sample. Were they
folded into a per-sample variance, the smoother would average a record-long
error away as if it were independent between samples — and the local mean
speed ``m``, learnt from those same samples, would double-count it.
``correlated_std_mps`` and ``calibration_coef_mps`` are coefficients of the
measurement model and must not be computed from the noisy sample itself
(``H`` would then be correlated with ``z`` and "U = 0, error = 1" would
explain every sample: a bias toward zero of 15 % in a test); scale them by a
typical or low-passed value. Steps without any measurement are passed to filterpy as
``None``; steps with some channels missing get ``H``/``R`` with only the
present rows. NaN never reaches filterpy. Pitch gaps decouple depth from speed
for the step (``s = 0``) and widen ``Q_d``.

How the σ was checked. Against an independent speed -- the synthetic truth,
and a flow-speed sensor withheld from the fusion, its own 0.05 m/s noise added
in quadrature -- on seeds not used to choose any constant
(tests/test_fusion_jiggle_column.py): with a 400 Hz jiggle whose law scatters
by 10 % over 30 s, ±1σ covers 0.67/0.69 of the truth/sensor on steep dives and
the smoothed speed beats the jiggle alone (rms 0.10 vs 0.25 m/s); on a
level-swimming dolphin (42 calibration windows) it beats it too (0.15 vs 0.20)
but its σ is narrow: ±1σ 0.53/0.56 (seeds 5–6: 0.43–0.56, ±3σ 0.91–0.96; the
jiggle's error model, not σ_U, sets it there). Without jiggle, 0.68/0.66
(steep dives) and 0.62/0.62 (level-swimming dolphin; ±3σ ≥ 0.98). A
thrust-based speed for level swimming is not modelled.

Non-negativity: the linear-Gaussian posterior of U is truncated at zero and its
mean and standard deviation replaced by those of the truncated normal, so the
reported speed is positive and its σ shrinks only where the data push toward
zero.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy import special

from tagpipe.stages.fusion import filters

__all__ = ["SpeedObservation", "SpeedModel", "SpeedResult", "smooth_speed",
           "truncated_normal_moments"]

# Vertical speed an animal can reach without any help from the model [m/s]; used
# to let depth wander freely through pitch gaps.
_FREE_VERTICAL_SPEED_MPS = 3.0
# state layout: [depth, speed, mean speed, pitch error], then the observations' error states
_PITCH_ERROR = 3
_N_CORE = 4


@dataclasses.dataclass(frozen=True)
class SpeedObservation:
    """Direct observations of forward speed with their own uncertainty.

    Attributes
    ----------
    name : str
        What produced them (``speed_sensor``, ``jiggle``).
    time_s : ndarray, shape (n,)
        Sample times [s].
    speed_mps : ndarray, shape (n,)
        Observed speed [m/s]; NaN where missing.
    std_mps : ndarray, shape (n,)
        1-σ white (sample-to-sample independent) error [m/s].
    correlated_std_mps : ndarray, shape (n,), optional
        1-σ of an error correlated over ``correlation_time_s`` [m/s]; carried
        as a smoother state.
    correlation_time_s : float, optional
        Correlation time of that error [s].
    calibration_coef_mps : ndarray, shape (n, k), optional
        Sensitivity of each observation to the ``k`` parameter errors of the
        calibration it was made through [m/s per unit of parameter].
    calibration_cov : ndarray, shape (k, k), optional
        Covariance of those parameter errors (constant over the record).
    """

    name: str
    time_s: np.ndarray
    speed_mps: np.ndarray
    std_mps: np.ndarray
    correlated_std_mps: np.ndarray | None = None
    correlation_time_s: float | None = None
    calibration_coef_mps: np.ndarray | None = None
    calibration_cov: np.ndarray | None = None

    @property
    def n_calibration(self) -> int:
        return 0 if self.calibration_cov is None else int(np.shape(self.calibration_cov)[0])

    @property
    def correlated(self) -> bool:
        return self.correlated_std_mps is not None and self.correlation_time_s is not None


@dataclasses.dataclass(frozen=True)
class SpeedModel:
    """Parameters of the smoother (units in the names).

    Attributes
    ----------
    rate_hz : float
        Rate of the decimated grid.
    speed_prior_mps, speed_prior_std_mps : float
        Prior of the mean speed ``m``.
    speed_spread_std_mps : float
        Stationary standard deviation σ_U of speed about its local mean [m/s].
    surface_speed_spread_std_mps : float
        σ_U for steps that start or end in the surface band [m/s]: at the surface the animal
        breathes slowly and sets off into a dive, so its speed strays further from the mean.
    surface_band_m : float
        Depth of the surface band [m].
    manoeuvre_spread_gain, manoeuvre_pitch_rate_radps : float
        While pitch changes at θ̇ the animal changes speed too (dive starts, turns at the
        bottom): σ_U is scaled by ``1 + (gain − 1)(1 − exp(−|θ̇|/ω))`` [-], ω [rad/s].
    manoeuvre_lowpass_hz : float
        θ̇ (here and in the pitch error) is that of the pitch low-passed at this [Hz], or at the
        caller's ``manoeuvre_lowpass_hz`` when that is lower: manoeuvres, not strokes.
    speed_time_constant_s : float
        Correlation time τ of speed about its mean.
    mean_speed_drift_m2ps3 : float
        Spectral density q_m of the random walk of the mean speed.
    depth_process_m2ps : float
        Spectral density q_d of unexplained vertical motion.
    pitch_error_std_rad, pitch_error_time_s : float
        σ_θ [rad] and τ_θ [s] of the slowly varying pitch error (the state ``e_θ``).
    pitch_error_std_gyro_rad : float
        σ_θ when the attitude fused a gyroscope [rad] (:func:`smooth_speed`'s ``gyro_attitude``).
    pitch_error_max_rad, pitch_error_rate_scale_radps : float
        While pitch changes at θ̇ the body's pitch leaves the path's (angle of attack) and the
        attitude low-pass smears it: the error grows toward σ_max [rad] as
        ``σ_θ + (σ_max − σ_θ)(1 − exp(−|θ̇|/ω_θ))``, ω_θ [rad/s].
    depth_noise_std_m : float
        White noise of the depth readings at their own rate.
    depth_noise_floor_m : float
        Added (in quadrature) to the decimated depth's noise.
    """

    rate_hz: float = 2.0
    speed_prior_mps: float = 1.5
    speed_prior_std_mps: float = 1.0
    speed_spread_std_mps: float = 0.2
    surface_speed_spread_std_mps: float = 0.75
    surface_band_m: float = 1.0
    manoeuvre_spread_gain: float = 3.0
    manoeuvre_pitch_rate_radps: float = float(np.deg2rad(15.0))
    manoeuvre_lowpass_hz: float = 0.2
    speed_time_constant_s: float = 5.0
    mean_speed_drift_m2ps3: float = 1e-4
    depth_process_m2ps: float = 1e-3
    pitch_error_std_rad: float = float(np.deg2rad(0.4))
    pitch_error_std_gyro_rad: float = float(np.deg2rad(0.15))
    pitch_error_max_rad: float = float(np.deg2rad(1.4))
    pitch_error_rate_scale_radps: float = float(np.deg2rad(1.0))
    pitch_error_time_s: float = 10.0
    depth_noise_std_m: float = 0.05
    depth_noise_floor_m: float = 0.01


@dataclasses.dataclass(frozen=True)
class SpeedResult:
    """Smoother output on its decimated grid.

    Attributes
    ----------
    time_s : ndarray
    speed_mps, speed_std_mps : ndarray
        Posterior mean and 1-σ of speed (truncated at zero).
    depth_m, depth_std_m : ndarray
        Smoothed depth and its 1-σ.
    mean_speed_mps : ndarray
        Smoothed local mean speed ``m``.
    n_depth_obs : int
    n_speed_obs : dict of str to int
    depth_obs_std_m : float
        Measurement σ used for the decimated depth.
    """

    time_s: np.ndarray
    speed_mps: np.ndarray
    speed_std_mps: np.ndarray
    depth_m: np.ndarray
    depth_std_m: np.ndarray
    mean_speed_mps: np.ndarray
    n_depth_obs: int
    n_speed_obs: dict
    depth_obs_std_m: float

    def interpolate(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Speed and its σ linearly interpolated to ``t_s`` (held at the ends)."""
        return (np.interp(t_s, self.time_s, self.speed_mps),
                np.interp(t_s, self.time_s, self.speed_std_mps))


def truncated_normal_moments(mean: np.ndarray, std: np.ndarray, lower: float = 0.0
                             ) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation of N(mean, std²) truncated to ``[lower, ∞)``."""
    mean = np.asarray(mean, dtype=float)
    std = np.maximum(np.asarray(std, dtype=float), 1e-12)
    alpha = (lower - mean) / std
    # inverse Mills ratio φ(α)/(1 − Φ(α)), computed stably through erfcx
    lam = np.sqrt(2.0 / np.pi) / special.erfcx(alpha / np.sqrt(2.0))
    t_mean = mean + std * lam
    t_var = std ** 2 * np.maximum(1.0 + alpha * lam - lam ** 2, 0.0)
    return np.maximum(t_mean, lower), np.sqrt(t_var)


def _grid(t_start: float, t_end: float, rate_hz: float) -> np.ndarray:
    n = int(np.floor((t_end - t_start) * rate_hz)) + 1
    return t_start + np.arange(max(n, 1)) / rate_hz


def _bin_observation(obs: SpeedObservation, grid: np.ndarray, dt: float):
    """Mean observation, white σ, correlated σ and calibration sensitivities per grid
    step (window ±Δt/2); NaN where none (None for the parts the observation lacks)."""
    t = np.asarray(obs.time_s, float)
    v = np.asarray(obs.speed_mps, float)
    s = np.broadcast_to(np.asarray(obs.std_mps, float), v.shape)
    c = (np.broadcast_to(np.asarray(obs.correlated_std_mps, float), v.shape) if obs.correlated
         else np.zeros(v.shape))
    coef = (np.asarray(obs.calibration_coef_mps, float).reshape(v.size, -1)
            if obs.n_calibration else np.zeros((v.size, 0)))
    ok = (np.isfinite(t) & np.isfinite(v) & np.isfinite(s) & (s > 0) & np.isfinite(c)
          & np.isfinite(coef).all(axis=1))
    order = np.flatnonzero(ok)[np.argsort(t[ok])]
    t, v, s, c, coef = t[order], v[order], s[order], c[order], coef[order]
    edges = np.searchsorted(t, np.concatenate([grid - dt / 2, [grid[-1] + dt / 2]]))
    # σ is averaged, not divided by √n: errors of one sensor are correlated in time
    return (filters.block_mean(v, edges), filters.block_mean(s, edges),
            filters.block_mean(c, edges) if obs.correlated else None,
            np.column_stack([filters.block_mean(coef[:, j], edges)
                             for j in range(coef.shape[1])]) if coef.shape[1] else None)


def smooth_speed(time_s: np.ndarray, pitch_rad: np.ndarray, fs_hz: float,
                 depth_m: np.ndarray, depth_fs_hz: float, depth_t0_s: float = 0.0, *,
                 observations: tuple[SpeedObservation, ...] = (),
                 model: SpeedModel | None = None, gyro_attitude: bool = False,
                 manoeuvre_lowpass_hz: float | None = None) -> SpeedResult:
    """Run the speed/depth Kalman filter and RTS smoother.

    Parameters
    ----------
    time_s : ndarray, shape (n,)
        Regular time base of ``pitch_rad`` [s] (the fused one); the smoother
        grid spans it.
    pitch_rad : ndarray, shape (n,)
        Fused pitch [rad] (NaN in gaps).
    fs_hz : float
        Rate of ``time_s`` [Hz].
    depth_m : ndarray
        Offset-corrected, unsmoothed depth [m] on its own time base (NaN in gaps).
    depth_fs_hz, depth_t0_s : float
        Time base of ``depth_m``.
    observations : tuple of SpeedObservation
        Extra speed observations.
    model : SpeedModel, optional
    manoeuvre_lowpass_hz : float, optional
        A lower cut-off than the model's ``manoeuvre_lowpass_hz`` for the pitch rate that widens
        σ_U and σ_θ [Hz] (the fusion passes its attitude low-pass, half the stroke frequency:
        slow strokers' strokes are not manoeuvres).
    gyro_attitude : bool
        The pitch came from an attitude filter that fused a gyroscope (its slowly varying error
        is ``pitch_error_std_gyro_rad``, not ``pitch_error_std_rad``).

    Returns
    -------
    SpeedResult
    """
    mdl = model or SpeedModel()
    time_s = np.asarray(time_s, float)
    rate = min(mdl.rate_hz, fs_hz)
    pitch_rad = np.asarray(pitch_rad, float)
    dt = 1.0 / rate
    grid = _grid(time_s[0], time_s[-1], rate)
    k_n = grid.size

    # depth measurements: anti-aliased, sampled on the grid
    z_depth = filters.resample_to(depth_m, depth_fs_hz, depth_t0_s, grid, fs_out_hz=rate)
    kept = min(1.0, 0.8 * rate / depth_fs_hz)
    r_depth = mdl.depth_noise_std_m ** 2 * kept + mdl.depth_noise_floor_m ** 2

    # mean sin(pitch) over each step (k-1 -> k); step 0 is the prior. The increments are those
    # of the anti-aliased depth, so sin θ goes through the same low-pass: unfiltered, it would
    # alias the stroke's pitch oscillation onto the grid as depth rates the depth never shows
    sin_p, cos_p = np.sin(pitch_rad), np.cos(pitch_rad)
    if rate < 0.999 * depth_fs_hz:
        n_taps = int(round(6 * fs_hz / rate))
        sin_p = filters.lowpass(sin_p, fs_hz, 0.4 * rate, n_taps=n_taps)
        cos_p = filters.lowpass(cos_p, fs_hz, 0.4 * rate, n_taps=n_taps)
    edges = np.searchsorted(time_s, np.concatenate([[grid[0]], grid]), side="left")
    sin_mean = filters.block_mean(sin_p, edges)
    cos_mean = filters.block_mean(cos_p, edges)
    # pitch rate over each step of the pitch below the strokes (0 across gaps) [rad/s]
    cut = min(mdl.manoeuvre_lowpass_hz, 0.4 * rate, manoeuvre_lowpass_hz or np.inf)
    slow = np.unwrap(np.nan_to_num(np.arctan2(sin_p, cos_p)))
    slow = filters.lowpass(slow, fs_hz, cut)
    pitch_lp = np.interp(grid, time_s, slow)
    pitch_rate = np.abs(np.diff(pitch_lp, prepend=pitch_lp[0])) / dt
    manoeuvre = 1.0 + (mdl.manoeuvre_spread_gain - 1.0) * -np.expm1(
        -pitch_rate / mdl.manoeuvre_pitch_rate_radps)
    pitch_gap = ~np.isfinite(sin_mean)
    s = np.where(pitch_gap, 0.0, sin_mean)
    c = np.where(pitch_gap, 1.0, cos_mean)

    a = np.exp(-dt / mdl.speed_time_constant_s)
    binned = [(o.name, *_bin_observation(o, grid, dt)) for o in observations]
    # one unit-variance error state per observation with a correlated part
    err_state, err_decay = {}, []
    for i, o in enumerate(observations):
        if o.correlated:
            err_state[i] = _N_CORE + len(err_decay)
            err_decay.append(np.exp(-dt / o.correlation_time_s))
    # constant states: the parameter errors of each observation's calibration
    cal_state, cal_cov = {}, []
    for i, o in enumerate(observations):
        if o.n_calibration:
            cal_state[i] = _N_CORE + len(err_decay) + sum(cv.shape[0] for cv in cal_cov)
            cal_cov.append(np.asarray(o.calibration_cov, float))
    n_x = _N_CORE + len(err_decay) + sum(cv.shape[0] for cv in cal_cov)
    fs_mats = np.zeros((k_n, n_x, n_x))
    fs_mats[:, 0, 0] = 1.0
    fs_mats[:, 0, 1] = -dt * s
    fs_mats[:, 1, 1] = a
    fs_mats[:, 1, 2] = 1.0 - a
    fs_mats[:, 2, 2] = 1.0
    # the pitch error's depth rate U cos θ δθ, linearised at the prior speed
    pitch_std = mdl.pitch_error_std_gyro_rad if gyro_attitude else mdl.pitch_error_std_rad
    pitch_std = pitch_std + (max(mdl.pitch_error_max_rad, pitch_std) - pitch_std) * -np.expm1(
        -pitch_rate / mdl.pitch_error_rate_scale_radps)
    fs_mats[:, 0, _PITCH_ERROR] = dt * mdl.speed_prior_mps * c * pitch_std
    b = np.exp(-dt / mdl.pitch_error_time_s)
    fs_mats[:, _PITCH_ERROR, _PITCH_ERROR] = b
    n_cal = n_x - _N_CORE - len(err_decay)
    fs_mats[:, n_x - n_cal:, n_x - n_cal:] = np.eye(n_cal)
    q_d = (mdl.depth_process_m2ps * dt
           + np.where(pitch_gap, (_FREE_VERTICAL_SPEED_MPS * dt) ** 2, 0.0))
    qs_mats = np.zeros((k_n, n_x, n_x))
    qs_mats[:, 0, 0] = q_d
    shallow = z_depth < mdl.surface_band_m       # NaN depth: not shallow
    near_surface = shallow | np.concatenate([[False], shallow[:-1]])
    spread = np.where(near_surface, mdl.surface_speed_spread_std_mps, mdl.speed_spread_std_mps)
    qs_mats[:, 1, 1] = (spread * manoeuvre) ** 2 * (1.0 - a * a)
    qs_mats[:, 2, 2] = mdl.mean_speed_drift_m2ps3 * dt
    qs_mats[:, _PITCH_ERROR, _PITCH_ERROR] = 1.0 - b * b
    for j, c_e in enumerate(err_decay):
        fs_mats[:, _N_CORE + j, _N_CORE + j] = c_e
        qs_mats[:, _N_CORE + j, _N_CORE + j] = 1.0 - c_e * c_e
    fs_mats[0] = np.eye(n_x)        # the prior is the state at grid[0]
    qs_mats[0] = 0.0

    n_speed = {name: int(np.isfinite(v).sum()) for name, v, *_ in binned}
    h_depth = np.zeros(n_x)
    h_depth[0] = 1.0
    zs, hs, rs = [], [], []
    for k in range(k_n):  # per-step measurement sets: filterpy takes lists (decimated rate)
        z, h, r = [], [], []
        if np.isfinite(z_depth[k]):
            z.append(z_depth[k]); h.append(h_depth); r.append(r_depth)
        for i, (_, v, sd, corr, coef) in enumerate(binned):
            if np.isfinite(v[k]):
                h_k = np.zeros(n_x)
                h_k[1] = 1.0
                if corr is not None:
                    h_k[err_state[i]] = corr[k]
                if coef is not None:
                    h_k[cal_state[i]:cal_state[i] + coef.shape[1]] = coef[k]
                z.append(v[k]); h.append(h_k); r.append(sd[k] ** 2)
        if z:
            zs.append(np.asarray(z)); hs.append(np.asarray(h)); rs.append(np.diag(r))
        else:  # a gap: filterpy skips the update for None
            zs.append(None); hs.append(None); rs.append(None)

    kf = KalmanFilter(dim_x=n_x, dim_z=1)
    first = np.flatnonzero(np.isfinite(z_depth))
    d0 = z_depth[first[0]] if first.size else 0.0
    u0 = mdl.speed_prior_mps
    kf.x = np.concatenate([[d0, u0, u0], np.zeros(n_x - 3)])   # pitch and error states at 0
    var_m, var_u = mdl.speed_prior_std_mps ** 2, mdl.speed_spread_std_mps ** 2
    kf.P = np.eye(n_x)              # error states start at their stationary unit variance
    for i, cov in zip(cal_state.values(), cal_cov):
        kf.P[i:i + cov.shape[0], i:i + cov.shape[0]] = cov
    kf.P[:3, :3] = [[r_depth + 1.0, 0.0, 0.0],
                    [0.0, var_u + var_m, var_m],
                    [0.0, var_m, var_m]]
    means, covs, _, _ = kf.batch_filter(zs, Fs=fs_mats, Qs=qs_mats, Hs=hs, Rs=rs)
    xs, ps, _, _ = kf.rts_smoother(means, covs, Fs=fs_mats, Qs=qs_mats)
    u_std = np.sqrt(np.maximum(ps[:, 1, 1], 0.0))
    u_mean, u_std = truncated_normal_moments(xs[:, 1], u_std)
    return SpeedResult(
        time_s=grid, speed_mps=u_mean, speed_std_mps=u_std, depth_m=xs[:, 0],
        depth_std_m=np.sqrt(np.maximum(ps[:, 0, 0], 0.0)), mean_speed_mps=xs[:, 2],
        n_depth_obs=int(np.isfinite(z_depth).sum()), n_speed_obs=n_speed,
        depth_obs_std_m=float(np.sqrt(r_depth)))
