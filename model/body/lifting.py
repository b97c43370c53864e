"""Quasi-steady lifting surface with trailing-edge separation (Kirchhoff form).

Shared by the pectoral fins (:mod:`tagpipe.model.body.hydro`) and the quasi-steady fluke
(:mod:`tagpipe.model.fluke.quasi_steady`).  A surface with chord axis e and normal n moves through
still water with velocity v = u e + w n.  With the acute flow angle β = atan(|w|/|u|) and the static
separation point f(β) (Beddoes exponential form, f = 1 attached, f → 0.04 separated):

* normal force   F_n = −sign(w) q S [C_Lα ((1+√f)/2)² sin β cos β + C_D90 (1 − √f) sin² β]
* chord suction  F_e = +sign(u) q S C_Lα √f sin² β (1 − C_Lα/(π e AR))
* profile drag   −q S C_D0 v/|v|

with q = ½ ρ |v|².  For small β this is lift C_Lα β and induced drag C_L²/(π e AR); fully
separated it tends to a flat plate's normal force.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tagpipe.model.jit import kernel

__all__ = ["LiftingSurface", "surface_coefficients", "separation_point", "surface_force"]

FLAT_PLATE_NORMAL_FORCE = 1.98  # C_D90 of a flat plate (Hoerner 1965)


@dataclass(frozen=True)
class LiftingSurface:
    """Coefficients of a lifting surface.

    Attributes
    ----------
    area_m2 : float
        Reference (planform) area S [m²].
    lift_slope_per_rad : float
        C_Lα [1/rad].
    aspect_ratio : float
        AR [-].
    oswald_efficiency : float
        e [-].
    profile_drag_coefficient : float
        C_D0 [-].
    stall_angle_rad, s1_rad, s2_rad : float
        Separation law f(β): 1 − 0.3 exp((β − α₁)/S₁) for β ≤ α₁, else 0.04 + 0.66 exp((α₁ − β)/S₂) [rad].
    """

    area_m2: float
    lift_slope_per_rad: float
    aspect_ratio: float
    oswald_efficiency: float
    profile_drag_coefficient: float
    stall_angle_rad: float
    s1_rad: float
    s2_rad: float


def surface_coefficients(s: LiftingSurface) -> np.ndarray:
    """The coefficients of ``s`` packed for :func:`surface_force`: area [m²], C_Lα [1/rad], AR,
    e, C_D0 [-], α₁, S₁, S₂ [rad]."""
    return np.array([s.area_m2, s.lift_slope_per_rad, s.aspect_ratio, s.oswald_efficiency,
                     s.profile_drag_coefficient, s.stall_angle_rad, s.s1_rad, s.s2_rad], dtype=float)


@kernel(inline=True)
def separation_point(beta, a1, s1, s2):
    """Static trailing-edge separation point f(β) ∈ [0.04, 1] [-] for a flow angle β ≥ 0 [rad],
    stall angle α₁ and widths S₁, S₂ [rad]."""
    if beta <= a1:
        return 1.0 - 0.3 * np.exp(min(beta - a1, 0.0) / s1)
    return 0.04 + 0.66 * np.exp(min(a1 - beta, 0.0) / s2)


@kernel
def surface_force(u, w, rho, sc):
    """Force on the surface in its own axes.

    Parameters
    ----------
    u, w : float
        Velocity of the surface through the water along its chord axis e and normal n [m/s].
    rho : float
        Water density [kg/m³].
    sc : ndarray, shape (8,)
        :func:`surface_coefficients`.

    Returns
    -------
    f_e, f_n : float
        Force components along e and n [N].
    beta : float
        Acute flow angle [rad].
    """
    sp2 = u * u + w * w
    spd = np.sqrt(sp2)
    beta = np.arctan2(abs(w), abs(u))
    sf = np.sqrt(separation_point(beta, sc[5], sc[6], sc[7]))
    sb, cb = np.sin(beta), np.cos(beta)
    cla = sc[1]
    cn = cla * (0.5 * (1 + sf)) ** 2 * sb * cb + FLAT_PLATE_NORMAL_FORCE * (1 - sf) * sb * sb
    cc = cla * sf * sb * sb * (1 - cla / (np.pi * sc[3] * sc[2]))
    qs = 0.5 * rho * sc[0] * sp2
    # profile drag along −v: components −C_D0 q S (u, w)/|v|
    inv = 1.0 / spd if spd > 0 else 0.0
    f_e = qs * (np.sign(u) * cc - sc[4] * u * inv)
    f_n = qs * (-np.sign(w) * cn - sc[4] * w * inv)
    return f_e, f_n, beta
