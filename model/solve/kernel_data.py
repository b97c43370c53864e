"""The parameter set packed once for the compiled right-hand side (:mod:`tagpipe.model.solve.kernels`).

:func:`kernel_data` packs, once per :class:`~tagpipe.model.swimmer.SwimmerModel` (cached on it),
everything that depends only on the parameter set: chain geometry and inertia, the strip added mass,
the modal integrals, the body and fin coefficients (:func:`tagpipe.model.body.hydro.hydro_scalars`,
:func:`tagpipe.model.body.lifting.surface_coefficients`), the spring constants and the fluke's
packed data (:class:`tagpipe.model.fluke.rows.FlukeData`) — plus the generalised forces of gravity
and buoyancy, which are constant vertical forces at fixed body points, so their generalised forces
on the body angles are Σ_p F_z (−sin θ_b ζ_pb − cos θ_b ξ_pb) with constant sums.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from tagpipe.model.fluke.rows import fluke_struct
from tagpipe.model.jit import (StructProxy, StructType, cached_struct, define_struct, kernel,
                               kernel_array, kernel_arrays, numba_available)

__all__ = ["KernelData", "KernelStruct", "kernel_available", "kernel_enabled", "kernel_data",
           "kernel_struct"]


#: packed arrays of one parameter set, one array type throughout (see :func:`kernel_data`)
KernelData = namedtuple("KernelData", [
    "scal", "amap", "T", "mass", "inertia", "xi", "zeta", "added_mu", "added_axial", "added_body",
    "grav_x", "grav_z", "modal", "modal_mass", "fluid_modal_mass", "hydro", "fins", "drag_w",
    "drag_body", "thin_w", "wet_area", "spring", "fluke"])


class KernelStructType(StructType):
    """The numba type of :class:`KernelStruct`."""


class KernelStruct(StructProxy):
    """A :class:`KernelData` as the one struct the compiled kernels take, its fluke a
    :class:`~tagpipe.model.fluke.rows.FlukeStruct` (see :func:`tagpipe.model.jit.define_struct`)."""


define_struct(KernelStructType, KernelStruct, KernelData._fields)


@kernel
def _kernel_struct(scal, amap, T, mass, inertia, xi, zeta, added_mu, added_axial, added_body,
                   grav_x, grav_z, modal, modal_mass, fluid_modal_mass, hydro, fins, drag_w,
                   drag_body, thin_w, wet_area, spring, fluke):
    return KernelStruct(scal, amap, T, mass, inertia, xi, zeta, added_mu, added_axial, added_body,
                        grav_x, grav_z, modal, modal_mass, fluid_modal_mass, hydro, fins, drag_w,
                        drag_body, thin_w, wet_area, spring, fluke)


def kernel_struct(kd: KernelData):
    """``kd`` as the compiled kernels take it (built once per ``kd``): a :class:`KernelStruct`,
    or ``kd`` itself where the kernels run as plain Python."""
    return cached_struct(kd, lambda *f: _kernel_struct(*f[:-1], fluke_struct(f[-1])))


# scalar slots of KernelData.scal
S_NM, S_NADD, S_NDRAG, S_RHO, S_G, S_MTOT, S_GZ_TOTAL, _S_SIZE = range(8)

# point blocks in KernelData.xi / zeta: com (5), added (S), hinge, friction (4), drag (Nd),
# fin 3/4-chord (flow), fin aerodynamic centre (force)
N_BODIES = 5


def kernel_available() -> bool:
    """Whether numba imported (else the same source runs as plain Python)."""
    return numba_available()


def kernel_enabled() -> bool:
    """Whether the compiled stages of the runs apply: numba present (the right-hand side itself has
    one implementation, compiled or not)."""
    return numba_available()


def kernel_data(model) -> KernelData:
    """The packed arrays of a :class:`~tagpipe.model.swimmer.SwimmerModel` (cached on it)."""
    cached = model.__dict__.get("_kernel_data")
    if cached is None:
        cached = _pack(model)
        object.__setattr__(model, "_kernel_data", cached)
    return cached


def _pack(model) -> KernelData:
    from tagpipe.model.body import multibody as mb
    from tagpipe.model.body.hydro import hydro_scalars, thinning_weights
    from tagpipe.model.body.lifting import surface_coefficients

    chain = model.chain
    nm = chain.n_modes
    sl = model.slices
    pts = model.points
    hb = model.hydro
    rho, g = model.water_density_kg_m3, model.gravity_m_s2
    f64 = kernel_array
    # kinematic points in the kernel's order
    blocks = [chain.com, chain.added_points, pts.take(sl["hinge"]), pts.take(sl["friction"]),
              pts.take(sl["drag"]), pts.take(sl["fin_ref"]), pts.take(sl["fin_ac"])]
    ps = mb.PointSet.concatenate(blocks)
    # gravity at the CoMs and buoyancy at the CoBs: constant vertical forces, so their generalised
    # forces on the body angles are Σ_p F_z (−s_b ζ_pb − c_b ξ_pb) with constant sums
    com, cob = pts.take(sl["com"]), pts.take(sl["cob"])
    fz_com = chain.mass_kg * g
    fz_cob = -rho * model.volume_m3 * g
    grav_x = fz_com @ com.xi + fz_cob @ cob.xi
    grav_z = fz_com @ com.zeta + fz_cob @ cob.zeta
    scal = np.zeros(_S_SIZE)
    for k, v in ((S_NM, nm), (S_NADD, chain.added_points.size), (S_NDRAG, hb.drag_body.size),
                 (S_RHO, rho), (S_G, g), (S_MTOT, chain.mass_kg.sum()),
                 (S_GZ_TOTAL, fz_com.sum() + fz_cob.sum())):
        scal[k] = float(v)
    mi = chain.modal
    if mi is not None:
        modal = np.stack([mi.mass_moment_kg, mi.x_moment_kg_m, mi.fluid_heave_kg, mi.fluid_pitch_kg_m,
                          mi.stiffness_N_m, mi.damping_Ns_m, mi.net_weight_kg])
        modal_mass, fluid_mass = mi.modal_mass_kg, mi.fluid_modal_mass_kg
    else:
        modal, modal_mass, fluid_mass = np.zeros((7, 0)), np.zeros((0, 0)), np.zeros((0, 0))
    i64 = lambda a: kernel_array(a, np.int64)  # noqa: E731
    return kernel_arrays(KernelData(
        scal=scal, amap=f64(mb.angle_map(nm)), T=f64(mb.nu_from_qdot(nm)), mass=f64(chain.mass_kg),
        inertia=f64(chain.inertia_kg_m2 + chain.added_inertia_kg_m2), xi=f64(ps.xi), zeta=f64(ps.zeta),
        added_mu=f64(chain.added_mass_kg), added_axial=i64(chain.added_axial),
        added_body=i64(chain.added_points.body), grav_x=f64(grav_x), grav_z=f64(grav_z),
        modal=f64(modal), modal_mass=f64(modal_mass), fluid_modal_mass=f64(fluid_mass),
        hydro=hydro_scalars(hb), fins=surface_coefficients(hb.fins), drag_w=f64(hb.drag_width_m2),
        drag_body=i64(hb.drag_body), thin_w=f64(thinning_weights(hb)), wet_area=f64(hb.wetted_area_m2),
        spring=model.spring.constants(), fluke=model.fluke.packed()))
