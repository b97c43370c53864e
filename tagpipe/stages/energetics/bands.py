"""±1σ power (and positive-work) bands: the amplitude's σ, the fused speed's σ and the parameter
priors, propagated through the model's own responses.

Tag-driven amplitude (``amplitude_source = "tag"``).  With the amplitude from the tag the driven
run's speed loop is off, so the fused speed's σ reaches the powers through the inverse (the
amplitude and the drag factor it finds), not through a speed the model is made to hold:

* **per stroke, the amplitude scale a**: its σ (from the tag fit, the speed balance with σ_U and
  the prior, :mod:`tagpipe.stages.bending.amplitude_estimate`) is the uncertainty of what the
  model played.  The model's own response of a stroke's power to its amplitude at the speed
  held, ``n_a = d ln P / d ln a``, is measured by the response runs
  (:attr:`~tagpipe.stages.energetics.inverse_response.InverseResponse.amplitude_exponents`);
  without them, on the driven runs of the refinement at one drag factor
  (:func:`tagpipe.stages.bending.amplitude_refine.power_amplitude_exponents`, noisier: the
  speeds of the two runs differ too); without two runs it is 2 (thrust ∝ amplitude² at one
  speed, assumed).
* **per stroke, the model's reconstruction of the stroke**: a relative σ ``band_model_rel_std``
  (:class:`~tagpipe.stages.energetics.core.EnergeticsConfig`, a calibration) for what a known
  amplitude scale does not fix — the amplitude's course within and between strokes, the bout
  edges, the segments' starts.
* **deployment-level, the fused speed's level and the parameter priors**: ``n_U`` and
  ``n_θ = d ln P / d ln θ`` through the inverse (:mod:`tagpipe.stages.energetics.inverse_response`)
  times the stroke's σ_U/U (the fused speed's error is correlated over far longer than a stroke)
  and the priors' relative σ of mass, fluke area and ball-vertebra stiffness
  (:class:`~tagpipe.stages.energetics.core.EnergeticsConfig`).  They add up, independent, to one
  log-normal factor of σ ``s_D = √((n_U σ_U/U)² + Σ (n_θ σ_θ)²)``.

The band is a seeded Monte Carlo over the strokes: ``a_s ~ N(a, σ_a)`` (bounded below by
:data:`tagpipe.stages.bending.amplitude_refine.MIN_SCALE`),
``P_s = P (a_s / a)^{n_a} e^{σ_m z_1 + s_D z_2}`` (σ_m the model's relative σ, z₁ per stroke,
z₂ shared by the strokes of one sample), lo/hi the 15.9 and 84.1 % points.

Gait-law amplitude: the first-order speed band of :mod:`tagpipe.stages.energetics.core`,
``σ_P = |P| n σ_U/U``, with the priors added in quadrature: ``|P| √((n σ_U/U)² + Σ (n_θ σ_θ)²)``
(the run's speed loop holds the fused speed, so a prior's response needs no inverse).
"""

from __future__ import annotations

import numpy as np

from tagpipe.stages.bending.amplitude_refine import MIN_SCALE

__all__ = ["amplitude_power_bands", "deployment_rel_std", "DEFAULT_EXPONENT", "BAND_SAMPLES"]

#: n_a without a measured one [-] (assumed: thrust ∝ amplitude² at one speed).
DEFAULT_EXPONENT = 2.0
#: Monte Carlo samples per stroke [-].
BAND_SAMPLES = 1000


def deployment_rel_std(speed_rel_std, speed_exponent: float, parameter_exponents: dict,
                       prior_rel_std: dict) -> np.ndarray:
    """s_D of the module docstring per stroke [-].

    Parameters
    ----------
    speed_rel_std : ndarray, shape (k,)
        σ_U / U of each stroke [-].
    speed_exponent : float
        n_U (NaN: the speed adds nothing) [-].
    parameter_exponents : dict
        Parameter name → n_θ [-] (a NaN exponent of a parameter with a prior σ > 0 gives NaN).
    prior_rel_std : dict
        Parameter name → σ_θ, relative [-].
    """
    rel = np.asarray(speed_rel_std, dtype=float)
    n_u = float(speed_exponent) if np.isfinite(speed_exponent) else 0.0
    var = (n_u * rel) ** 2
    for name, s in prior_rel_std.items():
        if s > 0:
            var = var + (float(parameter_exponents.get(name, np.nan)) * s) ** 2
    return np.sqrt(var)


def amplitude_power_bands(power_W, scale, scale_std, exponent: float, *, seed: int = 0,
                          deployment_std=0.0, model_std: float = 0.0):
    """(lo, hi) ±1σ of per-stroke powers from the amplitude's σ, the model's per-stroke
    relative σ ``model_std`` and the deployment-level log-σ ``deployment_std`` (module
    docstring) [W]."""
    p = np.asarray(power_W, dtype=float)
    a = np.maximum(np.asarray(scale, dtype=float), MIN_SCALE)
    s = np.asarray(scale_std, dtype=float)
    d = np.broadcast_to(np.asarray(deployment_std, dtype=float), p.shape)
    n = DEFAULT_EXPONENT if not np.isfinite(exponent) else float(exponent)
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((BAND_SAMPLES, p.size))
    ratio = np.maximum(a + s * z, MIN_SCALE) / a
    # the deployment-level draw is shared by the strokes of one sample (its marginal per stroke
    # is the same either way)
    samples = p * ratio ** n * np.exp(d * rng.standard_normal((BAND_SAMPLES, 1)))
    if model_std > 0:
        samples *= np.exp(model_std * rng.standard_normal((BAND_SAMPLES, p.size)))
    lo, hi = np.quantile(samples, [0.15866, 0.84134], axis=0)
    bad = ~(np.isfinite(p) & np.isfinite(a) & np.isfinite(s) & np.isfinite(d))
    return np.where(bad, np.nan, lo), np.where(bad, np.nan, hi)
