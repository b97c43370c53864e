"""Dynamic stall: trailing-edge separation with Leishman–Beddoes-type lags, per lifting-line station.

Static curve.  The trailing-edge separation point f ∈ [0, 1] of the section at angle α follows the
Beddoes exponential law

    f(α) = 1 − 0.3 exp((|α| − α₁)/S₁)    for |α| ≤ α₁,
    f(α) = 0.04 + 0.66 exp((α₁ − |α|)/S₂)  for |α| > α₁,

and Kirchhoff's flow gives the static lift c_l = a₀ α ((1 + √f)/2)² and chord (suction) force
reduced by √f.  The fluke's default constants (α₁ = 14°, S₁ = 3.5°, S₂ = 2°) describe a thick
(≈ 18–21 % t/c) symmetric section with gradual trailing-edge stall, c_l,max ≈ 1.3 near 14°
(``fluke_unsteady.*`` in the parameter file; shaped after NACA 0018/0021 polars).  Given a measured
polar instead, :func:`separation_from_polar` inverts Kirchhoff's law (Hansen, Gaunaa & Madsen 2004):
f = (2 √(c_l / (a₀ (α − α₀))) − 1)², clipped to [0, 1].

Dynamics (two states per station, reduced time in semichords ds = 2V/c dt):

    dα′/ds = (α_c − α′)/T_p          pressure lag of the attached circulatory angle α_c,
    df″/ds = (f(α′) − f″)/T_f        separation (boundary-layer) lag,

with T_p ≈ 1.7 and T_f ≈ 3 (Leishman & Beddoes 1989).  The section then carries the normal force
a₀ α_c ((1 + √f″)/2)² and the suction a₀ α_s² √f″.  On a fast upstroke f″ stays above the static f,
so the lift overshoots the static maximum; on the downstroke it stays below — the standard clockwise
hysteresis loop.  (No leading-edge vortex shedding: the thick fluke section stalls from the trailing
edge.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tagpipe.model.jit import kernel

__all__ = ["DynamicStall", "static_separation", "kirchhoff", "kirchhoff_factor", "separation_from_polar"]


@kernel(inline=True)
def static_separation(alpha_rad, a1_rad, s1_rad, s2_rad):
    """f(α) of the static law (module docstring) for one angle α [rad], with α₁, S₁, S₂ [rad]:
    the one source that the lifting line's sections (:func:`tagpipe.model.fluke.rows.ullt_section`)
    and :meth:`DynamicStall.static_separation` run [-]."""
    aa = abs(alpha_rad)
    if aa <= a1_rad:
        return 1.0 - 0.3 * np.exp(min(aa - a1_rad, 0.0) / s1_rad)
    return 0.04 + 0.66 * np.exp(min(a1_rad - aa, 0.0) / s2_rad)


@kernel
def _static_separation_array(alpha_rad, a1_rad, s1_rad, s2_rad, out):
    for i in range(alpha_rad.shape[0]):
        out[i] = static_separation(alpha_rad[i], a1_rad, s1_rad, s2_rad)


@kernel(inline=True)
def kirchhoff(f):
    """((1 + √f)/2)², the lift reduction of trailing-edge separation, for one f (clipped to
    [0, 1]) [-]."""
    kf = 0.5 * (1.0 + np.sqrt(min(max(f, 0.0), 1.0)))
    return kf * kf


@kernel
def _kirchhoff_array(f, out):
    for i in range(f.shape[0]):
        out[i] = kirchhoff(f[i])


def kirchhoff_factor(f: np.ndarray) -> np.ndarray:
    """:func:`kirchhoff` at every f [-]."""
    a = np.asarray(f, dtype=np.float64)
    out = np.empty(a.size)
    _kirchhoff_array(np.ascontiguousarray(a.reshape(-1)), out)
    return out.reshape(a.shape)


def separation_from_polar(cl: np.ndarray, alpha_rad: np.ndarray, lift_slope_per_rad: float,
                          zero_lift_angle_rad: float = 0.0) -> np.ndarray:
    """Static separation point from a lift polar (Hansen, Gaunaa & Madsen 2004) [-]."""
    da = np.asarray(alpha_rad, float) - zero_lift_angle_rad
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(np.abs(da) > 1e-12, np.asarray(cl, float) / (lift_slope_per_rad * da), 1.0)
    f = (2.0 * np.sqrt(np.clip(ratio, 0.0, None)) - 1.0) ** 2
    return np.clip(f, 0.0, 1.0)


@dataclass(frozen=True)
class DynamicStall:
    """Constants of the separation model.

    Attributes
    ----------
    stall_angle_rad, s1_rad, s2_rad : float
        α₁, S₁, S₂ of the static law [rad].
    pressure_lag_semichords, separation_lag_semichords : float
        T_p, T_f [semichords].
    minimum_speed_mps : float
        Speed floor for the angle α_c = w_c / V (undefined at rest) [m/s].
    """

    stall_angle_rad: float
    s1_rad: float
    s2_rad: float
    pressure_lag_semichords: float = 1.7
    separation_lag_semichords: float = 3.0
    minimum_speed_mps: float = 0.05

    @classmethod
    def from_params(cls, up) -> "DynamicStall":
        """From :class:`~tagpipe.model.params.UnsteadyFlukeParams`."""
        return cls(np.deg2rad(up.stall_angle_deg), np.deg2rad(up.separation_s1_deg),
                   np.deg2rad(up.separation_s2_deg), up.pressure_lag_semichords,
                   up.separation_lag_semichords, up.minimum_speed_mps)

    def static_separation(self, alpha_rad: np.ndarray) -> np.ndarray:
        """f(α), even in α (:func:`static_separation` at every angle) [-]."""
        a = np.asarray(alpha_rad, dtype=np.float64)
        out = np.empty(a.size)
        _static_separation_array(np.ascontiguousarray(a.reshape(-1)), float(self.stall_angle_rad),
                                 float(self.s1_rad), float(self.s2_rad), out)
        return out.reshape(a.shape)

    def static_lift_coefficient(self, alpha_rad: np.ndarray, lift_slope_per_rad: float) -> np.ndarray:
        """Static c_l(α) = a₀ α ((1 + √f)/2)² [-]."""
        alpha_rad = np.asarray(alpha_rad, float)
        return lift_slope_per_rad * alpha_rad * kirchhoff_factor(self.static_separation(alpha_rad))
