"""Quasi-steady hydrodynamics of the body segments and the pectoral fins.

Added mass (strip theory with the lateral width, axial spheroid share, Munk/Kirchhoff terms) lives in
the mass matrix and bias forces (:mod:`tagpipe.model.body.multibody`).  This module gives the remaining,
velocity-dependent forces; each acts at a fixed point of a segment, so pitching moments follow from
the distributions through the chain Jacobians.

* Axial skin friction per segment, at its centre of volume:
  F = −½ ρ C_f(Re) (1 + k) S_wet |u| u e, with u the axial velocity, Re = |u| L / ν (whole-body
  length), the ITTC-1957 line C_f = 0.075/(log₁₀ Re − 2)² (Re floored at ``minimum_reynolds_number``)
  and Hoerner's form factor 1 + k = 1 + 1.5 (D/L)^1.5 + 7 (D/L)³.
* Active skin friction (boundary-layer thinning): a surface moving normal to itself at V_n thins its
  boundary layer on the side moving into the water (the Bone–Lighthill hypothesis, Lighthill 1971);
  the longitudinal friction then grows with √V_n (G. I. Taylor's yawed cylinder, derived by
  Ehrenstein & Eloy 2013 J Fluid Mech 718:321).  Each segment's C_f is multiplied by the
  breadth-weighted mean over its cross-flow points of √(1 + k_bl(Re) |v_n|/|u|)
  (:func:`thinning_factor`), which is 1 for the straight, gliding body and ∝ √V_n for large V_n.
  The thinned layer is laminar-like, so relative to the turbulent flat plate its share falls with
  Re: k_bl(Re) = k_bl,ref C_f(Re_ref)² Re_ref / (C_f(Re)² Re) (:func:`thinning_coefficient`).
* Cross-flow drag at Gauss–Legendre points along each segment:
  F = −½ ρ C_dc (∫w ds) |v_n| v_n n.
* Pectoral fins, fixed to the head at zero incidence (the orientation of least resistance in steady
  straight travel): quasi-steady lifting surface with trailing-edge separation
  (:mod:`tagpipe.model.body.lifting`), flow taken at the 3/4-chord point, force at the aerodynamic centre;
  they damp heave and pitch of the head.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tagpipe.model.body.chain_rows import add_point_forces
from tagpipe.model.body.lifting import LiftingSurface, surface_force
from tagpipe.model.jit import kernel

__all__ = ["BodyHydro", "ittc_friction_coefficient", "hydro_scalars", "thinning_weights",
           "thinning_coefficient", "thinning_factors", "body_loads"]


@kernel(inline=True)
def ittc_friction_coefficient(reynolds):
    """ITTC-1957 model–ship correlation line C_f = 0.075/(log₁₀ Re − 2)² [-]."""
    lg = np.log10(reynolds) - 2.0
    return 0.075 / (lg * lg)


@dataclass(frozen=True)
class BodyHydro:
    """Precomputed body and fin hydrodynamic constants.

    Attributes
    ----------
    wetted_area_m2 : ndarray, shape (4,)
        Segment wetted areas [m²].
    form_factor : float
        1 + k [-].
    length_m : float
        Reynolds length (body length) [m].
    kinematic_viscosity_m2_s : float
        ν [m²/s].
    minimum_reynolds_number : float
        Floor on Re [-].
    crossflow_drag_coefficient : float
        C_dc [-].
    drag_width_m2 : ndarray, shape (Nd,)
        ∫w ds per cross-flow point [m²].
    drag_body : ndarray of int, shape (Nd,)
        Segment of each cross-flow point.
    fins : LiftingSurface
        Pectoral fin pair.
    boundary_layer_thinning : float
        k_bl,ref in the active-friction factor √(1 + k_bl(Re) |v_n|/|u|) (0: none) [-].
    thinning_reference_reynolds_number : float
        Re at which k_bl = k_bl,ref [-].
    """

    wetted_area_m2: np.ndarray
    form_factor: float
    length_m: float
    kinematic_viscosity_m2_s: float
    minimum_reynolds_number: float
    crossflow_drag_coefficient: float
    drag_width_m2: np.ndarray
    drag_body: np.ndarray
    fins: LiftingSurface
    boundary_layer_thinning: float = 0.0
    thinning_reference_reynolds_number: float = 1.0e7


# slots of :func:`hydro_scalars`
H_FORM, H_LENGTH, H_NU, H_RE_MIN, H_CROSSFLOW, H_THINNING, H_THINNING_RE = range(7)


def hydro_scalars(hb: BodyHydro) -> np.ndarray:
    """The scalar constants of ``hb`` packed for :func:`body_loads` (slots ``H_*``): 1 + k [-],
    L [m], ν [m²/s], Re floor [-], C_dc [-], k_bl,ref [-], Re_ref [-]."""
    return np.array([hb.form_factor, hb.length_m, hb.kinematic_viscosity_m2_s,
                     hb.minimum_reynolds_number, hb.crossflow_drag_coefficient,
                     hb.boundary_layer_thinning, hb.thinning_reference_reynolds_number], dtype=float)


def thinning_weights(hb: BodyHydro) -> np.ndarray:
    """Breadth weights of the cross-flow points within their segment (Nd,) [-] (sum 1 per segment)."""
    totals = np.zeros(4)
    np.add.at(totals, hb.drag_body, hb.drag_width_m2)
    return hb.drag_width_m2 / totals[hb.drag_body]


@kernel(inline=True)
def thinning_coefficient(speed_mps, hs):
    """k_bl(Re) = k_bl,ref C_f(Re_ref)² Re_ref / (C_f(Re)² Re) for an axial speed |u| [m/s] [-]
    (``hs``: :func:`hydro_scalars`).

    The thinned layer on a surface moving into the water is laminar-like, δ_n ∝ √(ν a/V_n), so its
    friction relative to the turbulent flat plate's, τ_n/τ₀ ∝ √(V_n/U) / (C_f √Re), falls with the
    Reynolds number (the √V_n law of Ehrenstein & Eloy 2013); squared, that is the 1/(C_f² Re) here.
    """
    re_ref = hs[H_THINNING_RE]
    cref = ittc_friction_coefficient(re_ref)
    re = max(speed_mps * hs[H_LENGTH] / hs[H_NU], hs[H_RE_MIN])
    ci = ittc_friction_coefficient(re)
    return hs[H_THINNING] * (cref * cref * re_ref / (ci * ci * re))


@kernel(inline=True)
def thinning_factors(hs, drag_body, thin_w, u_seg, vn_d, thin):
    """Boundary-layer-thinning factor on each segment's skin friction into ``thin`` (4,) [-]: the
    breadth-weighted mean over the segment's cross-flow points of √(1 + k_bl |v_n|/|u|), for the
    segments' axial velocities ``u_seg`` (4,) and the points' normal velocities ``vn_d`` [m/s]."""
    if hs[H_THINNING] == 0.0:
        for sg in range(4):
            thin[sg] = 1.0
        return
    for sg in range(4):
        thin[sg] = 0.0
    for k in range(vn_d.shape[0]):
        bd = drag_body[k]
        speed = max(abs(u_seg[bd]), 1e-3)
        thin[bd] += np.sqrt(1.0 + thinning_coefficient(speed, hs) * abs(vn_d[k]) / speed) * thin_w[k]


@kernel
def body_loads(hs, fins, wet_area, drag_w, drag_body, thin_w, rho, xi, ze, vel, cth, sth, i_fric,
               i_drag, i_fref, i_fac, u_seg, vn_d, thin, fpt, Qn):
    """Add the body's hydrodynamic loads to the generalised forces Qn and return their sum (x, z) [N].

    Skin friction along each segment's axis at the points i_fric + s (ITTC line × form factor ×
    thinning), cross-flow drag at the points i_drag + k, the pectoral fins' force with the flow at
    their 3/4-chord point i_fref applied at their aerodynamic centre i_fac (the points i_fric..i_fac
    are consecutive).  ``hs``: :func:`hydro_scalars`; ``fins``:
    :func:`~tagpipe.model.body.lifting.surface_coefficients`; ``vel``: point velocities [m/s];
    u_seg (4,), vn_d (Nd,), thin (4,), fpt (i_fac + 1 − i_fric, 2) scratch.
    """
    nd = drag_w.shape[0]
    for sg in range(4):
        p = i_fric + sg
        u_seg[sg] = vel[p, 0] * cth[sg] + vel[p, 1] * (-sth[sg])
    for k in range(nd):
        p = i_drag + k
        bd = drag_body[k]
        vn_d[k] = vel[p, 0] * sth[bd] + vel[p, 1] * cth[bd]
    thinning_factors(hs, drag_body, thin_w, u_seg, vn_d, thin)
    for sg in range(4):
        u = u_seg[sg]
        re = max(abs(u) * hs[H_LENGTH] / hs[H_NU], hs[H_RE_MIN])
        cf = ittc_friction_coefficient(re) * thin[sg]
        mag = -0.5 * rho * hs[H_FORM] * cf * wet_area[sg] * abs(u) * u
        fpt[sg, 0] = mag * cth[sg]
        fpt[sg, 1] = -mag * sth[sg]
    for k in range(nd):
        bd = drag_body[k]
        vn = vn_d[k]
        mag = -0.5 * rho * hs[H_CROSSFLOW] * drag_w[k] * abs(vn) * vn
        fpt[i_drag - i_fric + k, 0] = mag * sth[bd]
        fpt[i_drag - i_fric + k, 1] = mag * cth[bd]
    vfx, vfz = vel[i_fref, 0], vel[i_fref, 1]
    f_e, f_n, _ = surface_force(vfx * cth[0] - vfz * sth[0], vfx * sth[0] + vfz * cth[0], rho, fins)
    fpt[i_fref - i_fric, 0] = 0.0
    fpt[i_fref - i_fric, 1] = 0.0
    fpt[i_fac - i_fric, 0] = f_e * cth[0] + f_n * sth[0]
    fpt[i_fac - i_fric, 1] = -f_e * sth[0] + f_n * cth[0]
    # the forces collected per point and mapped in one pass: one call in the row loop, not 6 + Nd
    return add_point_forces(xi, ze, i_fric, cth, sth, fpt, Qn)
