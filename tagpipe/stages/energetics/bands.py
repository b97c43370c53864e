"""±1σ power (and positive-work) bands of a tag-driven run from the amplitude's σ (``amplitude_source = "tag"``).

With the amplitude from the tag the driven run's speed loop is off, so the fused speed's σ no longer
reaches the powers through the speed (today's first-order band of :mod:`tagpipe.stages.energetics.core`), but
through the amplitude scale a: its σ (from the tag fit, the speed balance with σ_U and the prior,
:mod:`tagpipe.stages.bending.amplitude_estimate`) is the uncertainty of what the model played.  The model's own
response of a stroke's power to its amplitude, ``n_a = d ln P / d ln a``, is measured on the
driven runs of the refinement at one drag factor
(:func:`tagpipe.stages.bending.amplitude_refine.power_amplitude_exponents`: the per-stroke powers
of the last two runs against their amplitude scales, a least-squares slope through the origin of
ln(P₂/P₁) on ln(a₂/a₁)); without two runs it is 2 (thrust ∝ amplitude² at one speed, assumed).
The band is a seeded Monte Carlo over the strokes: ``a_s ~ N(a, σ_a)`` (bounded below by
:data:`tagpipe.stages.bending.amplitude_refine.MIN_SCALE`), ``P_s = P (a_s / a)^{n_a}``, lo/hi the 15.9 and
84.1 % points.  The drag factor's σ (:func:`tagpipe.stages.bending.amplitude_refine.drag_factor`) and the
parameter priors (mass, fluke area, ball-vertebra stiffness) are deployment-level and reported
beside the table; they are not in this per-stroke band.
"""

from __future__ import annotations

import numpy as np

from tagpipe.stages.bending.amplitude_refine import MIN_SCALE

__all__ = ["amplitude_power_bands", "DEFAULT_EXPONENT", "BAND_SAMPLES"]

#: n_a without a measured one [-] (assumed: thrust ∝ amplitude² at one speed).
DEFAULT_EXPONENT = 2.0
#: Monte Carlo samples per stroke [-].
BAND_SAMPLES = 1000


def amplitude_power_bands(power_W, scale, scale_std, exponent: float, *, seed: int = 0):
    """(lo, hi) ±1σ of per-stroke powers from the amplitude's σ (module docstring) [W]."""
    p = np.asarray(power_W, dtype=float)
    a = np.maximum(np.asarray(scale, dtype=float), MIN_SCALE)
    s = np.asarray(scale_std, dtype=float)
    n = DEFAULT_EXPONENT if not np.isfinite(exponent) else float(exponent)
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((BAND_SAMPLES, p.size))
    ratio = np.maximum(a + s * z, MIN_SCALE) / a
    samples = p * ratio ** n
    lo, hi = np.quantile(samples, [0.15866, 0.84134], axis=0)
    bad = ~(np.isfinite(p) & np.isfinite(a) & np.isfinite(s))
    return np.where(bad, np.nan, lo), np.where(bad, np.nan, hi)
