"""The flukes' part of the right-hand side, one state (row) at a time, compiled by numba.

:func:`fluke_loads` gives, for the fluke's pitch θ_F [rad], pitch rate ω_F [rad/s], the ball
vertebra's velocity (x, z) [m/s], the plate-mode amplitudes η [m] and rates η̇ [m/s] and the
hydrodynamic states of one row: the hydrodynamic force on the fluke (x, z) [N], its moment about
the ball vertebra and the modal forces (``gen``) [N m, N], the state derivatives and the angle of
attack.  Two models share one packed layout (:class:`FlukeData`, built by the fluke classes'
``packed``): the unsteady lifting line with Wagner states and dynamic stall
(:func:`ullt_loads` over the sections of :func:`ullt_section`, :mod:`tagpipe.model.fluke.ullt_fluke`
explains the terms) and the quasi-steady
lifting surface (:func:`quasi_steady_loads`, :mod:`tagpipe.model.fluke.quasi_steady`).
:func:`batch_loads` runs a batch (the fluke alone under prescribed motion, the flukes' tests); the
swimmer's compiled right-hand side (:mod:`tagpipe.model.solve.kernels`) calls :func:`fluke_loads`.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from tagpipe.model.body.lifting import surface_force
from tagpipe.model.fluke.dynamic_stall import kirchhoff, static_separation
from tagpipe.model.jit import StructProxy, StructType, cached_struct, define_struct, kernel

__all__ = ["FlukeData", "fluke_loads", "ullt_loads", "ullt_section", "batch_sections",
           "quasi_steady_loads", "batch_loads", "loads", "empty_fluke_data", "scratch_width",
           "SCRATCH_ROWS", "FlukeStruct", "fluke_struct"]

#: the packed, read-only arrays of one fluke: ``scal`` (slots ``F_*``) and, for the lifting line,
#: its matrices (see UnsteadyFluke.packed)
FlukeData = namedtuple("FlukeData", [
    "scal", "station_w", "att", "sep", "remainder", "mid", "modal_munk", "slope_att", "slope_sep",
    "chord", "wspan", "chord_span", "induced", "circ", "hsolve", "coupling", "wake_rate",
    "wake_gain"])


class FlukeStructType(StructType):
    """The numba type of :class:`FlukeStruct`."""


class FlukeStruct(StructProxy):
    """A :class:`FlukeData` as the one struct the compiled kernels take (see
    :func:`tagpipe.model.jit.define_struct`)."""


define_struct(FlukeStructType, FlukeStruct, FlukeData._fields)


@kernel
def _fluke_struct(scal, station_w, att, sep, remainder, mid, modal_munk, slope_att, slope_sep,
                  chord, wspan, chord_span, induced, circ, hsolve, coupling, wake_rate, wake_gain):
    return FlukeStruct(scal, station_w, att, sep, remainder, mid, modal_munk, slope_att,
                       slope_sep, chord, wspan, chord_span, induced, circ, hsolve, coupling,
                       wake_rate, wake_gain)


def fluke_struct(fd: FlukeData):
    """``fd`` as the kernels take it: a :class:`FlukeStruct` where they are compiled, else ``fd``."""
    return cached_struct(fd, _fluke_struct)


KIND_ULLT, KIND_QUASI_STEADY = 0, 1
# scalar slots of FlukeData.scal; the quasi-steady surface's coefficients take F_QS_SURF..+8
# F_SWEEP_MODE: 0 = the sections see V⊥ = U cos Λ_e everywhere (strip limit), 1 = simple sweep
# (lift × cos Λ_e, wake and Wagner time at U); F_NWAKE: lag poles J of the 3-D wake
# (:mod:`tagpipe.model.fluke.wake_gains`; wake_rate (J, N) [1/m], wake_gain (J·N, N) [-])
(F_KIND, F_NM, F_NST, F_STALL, F_COS_SWEEP, F_CD0, F_MUNK_M, F_MUNK_X, F_WA1, F_WB1, F_WA2, F_WB2,
 F_HALF_SLOPE, F_ST_A1, F_ST_S1, F_ST_S2, F_ST_TP, F_ST_TF, F_ST_VMIN, F_SWEEP_MODE, F_NWAKE,
 F_QS_XAC, F_QS_XREF, F_QS_SURF) = range(24)
F_SIZE = F_QS_SURF + 8


def empty_fluke_data(scal: np.ndarray, n_stations: int = 0, n_modes: int = 0) -> FlukeData:
    """A :class:`FlukeData` with ``scal`` and empty (zero-size) matrices (the quasi-steady fluke)."""
    z1, z2 = np.zeros(0), np.zeros((0, 0))
    return FlukeData(scal, z2, z2, z2, z2, z1, z1, z2, z2, z1, z1, z1, z2, z2, z2, z2, z2, z2)


#: rows of the scratch array that :func:`fluke_loads` needs (4 for the fluke, 8 for its sections)
SCRATCH_ROWS = 12
#: rows of :func:`ullt_section`'s output ``sec``
S_WE, S_LIFT, S_SUCTION, S_SEP, S_GAMMA, S_D1, S_D2, S_UT = range(8)


@kernel(inline=True)
def scratch_width(fd):
    """Columns of the scratch array (SCRATCH_ROWS, width) that :func:`fluke_loads` needs."""
    return max(2 * int(fd.scal[F_NST]), 2 + 2 * int(fd.scal[F_NM]), 1)


@kernel
def ullt_section(fd, u_fwd, qb, st, dst, sec):
    """The lifting line's sections for one row: state derivatives and section loads.

    Parameters
    ----------
    fd : FlukeData
        Only the lifting line's slots are read (:meth:`UnsteadyLiftingLine.packed
        <tagpipe.model.fluke.ullt.UnsteadyLiftingLine.packed>`).
    u_fwd : float
        Forward speed U ≥ 0 [m/s]; the sections see V⊥ = U cos Λ_e (``F_SWEEP_MODE`` 0) or, with
        simple sweep, U with their lift and suction scaled by cos Λ_e (the caller applies the
        suction's); the 3-D wake convects at U.
    qb : ndarray, shape (2N,)
        Lift-weighted (3/4-chord) kinematic upwash Q, then the leading-edge-weighted A₀ [m/s].
    st : ndarray
        Hydrodynamic states (layout of :class:`~tagpipe.model.fluke.ullt.UnsteadyLiftingLine`);
        ``dst`` receives their derivatives.
    sec : ndarray, shape (8, ≥ N)
        Receives per station, in the rows ``S_*``: effective upwash w_e [m/s], lift ℓ = L′/ρ
        [m³/s²], suction per span and density without cos Λ_e [m³/s²], separation f″ ∈ [0, 1] [-],
        circulation Γ [m²/s]; the rows S_D1, S_D2, S_UT are scratch.
    """
    # the packed arrays as locals and ``sec`` indexed in two dimensions: read through ``fd`` inside
    # the loops of an inlined function, or as row views, a 40-row batch of the fluke ran 10-25 % slower
    sc, induced, coupling, chord = fd.scal, fd.induced, fd.coupling, fd.chord
    circ, hsolve, wake_rate, wake_gain = fd.circ, fd.hsolve, fd.wake_rate, fd.wake_gain
    N = int(sc[F_NST])
    stall = sc[F_STALL] != 0.0
    n_wake = int(sc[F_NWAKE])
    z0 = (5 if stall else 3) * N                       # first 3-D wake state
    v_perp = u_fwd * sc[F_COS_SWEEP]
    if sc[F_SWEEP_MODE] != 0.0:
        # simple sweep: the normal section (chord c cos Λ at U cos Λ) keeps the streamwise reduced
        # time 2Ut/c and L′ = ρUΓ; only its lift (and suction) carry cos Λ
        V = u_fwd
        lift_scale = sc[F_COS_SWEEP]
    else:
        V = v_perp
        lift_scale = 1.0
    for k in range(N):
        s_ = qb[k]
        for j in range(N):
            s_ -= induced[k, j] * st[j]
        sec[S_WE, k] = s_
    # 3-D wake counted once: Prandtl's downwash less what the lagging wake has not yet built,
    # w_3D = P G − Σ_p D_p (G − z_p), ż_p = U r_p (G − z_p) (the wake convects at U)
    for p in range(n_wake):
        for j in range(N):
            lag = st[j] - st[z0 + p * N + j]
            dst[z0 + p * N + j] = u_fwd * wake_rate[p, j] * lag
            for k in range(N):
                sec[S_WE, k] += wake_gain[p * N + k, j] * lag
    # Wagner deficiency states, coupled across the span
    wa1, wa2 = sc[F_WA1], sc[F_WA2]
    for k in range(N):
        sec[S_D1, k] = wa1 * sec[S_WE, k] - V * st[N + k]
        sec[S_D2, k] = wa2 * sec[S_WE, k] - V * st[2 * N + k]
    for k in range(N):
        s1_ = 0.0
        s2_ = 0.0
        for j in range(N):
            s1_ += coupling[k, j] * sec[S_D1, j]
            s2_ += coupling[k, j] * sec[S_D2, j]
        c = chord[k]
        dst[N + k] = (2.0 * sc[F_WB1] / c) * s1_
        dst[2 * N + k] = (2.0 * sc[F_WB2] / c) * s2_
    # section loads, dynamic stall (lagged angle α′ and separation f″), edge suction
    hs_ = sc[F_HALF_SLOPE]
    for k in range(N):
        c = chord[k]
        w_c = (1.0 - wa1 - wa2) * sec[S_WE, k] + V * (st[N + k] + st[2 * N + k])
        if stall:
            a_lag = st[3 * N + k]
            f_lag = st[4 * N + k]
            alpha_c = w_c / np.sqrt(v_perp * v_perp + sc[F_ST_VMIN] ** 2)
            rs = 2.0 * V / c
            fst = static_separation(a_lag, sc[F_ST_A1], sc[F_ST_S1], sc[F_ST_S2])
            dst[3 * N + k] = rs * (alpha_c - a_lag) / sc[F_ST_TP]
            dst[4 * N + k] = rs * (fst - f_lag) / sc[F_ST_TF]
            f = min(max(f_lag, 0.0), 1.0)
            lpr = hs_ * c * V * w_c * kirchhoff(f) * lift_scale
            sfac = np.sqrt(f)
        else:
            f = 1.0
            lpr = hs_ * c * V * w_c * lift_scale
            sfac = 1.0
        w_s = w_c - (qb[k] - qb[N + k])
        sec[S_SUCTION, k] = hs_ * c * w_s * w_s * sfac
        gam = 0.0
        for j in range(N):
            gam += circ[k, j] * st[j]
        sec[S_GAMMA, k] = gam
        sec[S_UT, k] = (lpr - V * gam) / c            # Γ̇ at the station
        sec[S_LIFT, k] = lpr
        sec[S_SEP, k] = f
    for k in range(N):
        s_ = 0.0
        for j in range(N):
            s_ += hsolve[k, j] * sec[S_UT, j]
        dst[k] = s_


@kernel
def ullt_loads(fd, rho, thF, wF, vbx, vbz, eta, eta_d, st, dst, gen, ws):
    """Unsteady lifting line with Wagner states, 3-D wake states and dynamic stall: see
    :func:`fluke_loads`; the sections are :func:`ullt_section`."""
    sc, station_w, wspan, chord_span, mid = fd.scal, fd.station_w, fd.wspan, fd.chord_span, fd.mid
    att, sep, remainder, modal_munk = fd.att, fd.sep, fd.remainder, fd.modal_munk
    slope_att, slope_sep = fd.slope_att, fd.slope_sep
    nm = eta.shape[0]
    N = int(sc[F_NST])
    cF, sF = np.cos(thF), np.sin(thF)
    ex, ez = cF, -sF
    nx, nz = sF, cF
    u_in, qb = ws[0], ws[1]
    lift, fsep = ws[2], ws[3]
    # kinematic inputs u = (u_n, ω_F, η̇, u_e η)
    u_e = cF * vbx - sF * vbz
    u_in[0] = sF * vbx + cF * vbz
    u_in[1] = wF
    for i in range(nm):
        u_in[2 + i] = eta_d[i]
        u_in[2 + nm + i] = u_e * eta[i]
    nu_in = 2 + 2 * nm
    u_fwd = max(u_e, 0.0)
    v_perp = u_fwd * sc[F_COS_SWEEP]
    # lift-weighted (3/4-chord) and leading-edge-weighted upwash per station
    for k in range(2 * N):
        s_ = 0.0
        for i in range(nu_in):
            s_ += u_in[i] * station_w[i, k]
        qb[k] = s_
    sec = ws[4:]
    ullt_section(fd, u_fwd, qb, st, dst, sec)
    # section loads integrated over the span
    f_n_total = 0.0
    suction_sum = 0.0
    for k in range(N):
        suction_sum += sec[S_SUCTION, k] * wspan[k]
        lift[k] = (rho * wspan[k]) * sec[S_LIFT, k]
        fsep[k] = np.sqrt(sec[S_SEP, k])
        f_n_total -= lift[k]
    # generalised forces [θ_F, modes], blending quarter- and mid-chord loading, + the remainder
    for i in range(1 + nm):
        s_ = 0.0
        for k in range(N):
            lr = lift[k] * fsep[k]
            s_ += lr * att[k, i] + (lift[k] - lr) * sep[k, i]
        rem = 0.0
        for j in range(nu_in):
            rem += remainder[i, j] * u_in[j]
        gen[i] = s_ + (rho * v_perp) * rem
    # the Munk moment of the apparent mass is cancelled (Kutta condition), and with it its partner,
    # the axial force of the rotating impulse μ u_n
    impulse = sc[F_MUNK_M] * (u_in[0] + u_in[1] * sc[F_MUNK_X])
    for i in range(nm):
        impulse += u_in[2 + i] * modal_munk[i]
    gen[0] -= u_e * impulse
    f_e_fl = (rho * sc[F_COS_SWEEP]) * suction_sum
    if nm > 0:
        # the normal force acts on the deformed surface: its tilt −ℓ ∂w/∂x is an axial share
        tilt = 0.0
        for k in range(N):
            lr = lift[k] * fsep[k]
            sa = 0.0
            ss = 0.0
            for i in range(nm):
                sa += eta[i] * slope_att[k, i]
                ss += eta[i] * slope_sep[k, i]
            tilt += lr * sa + (lift[k] - lr) * ss
        f_e_fl -= tilt
    # profile drag at the stations' mid-chords, v_k = v_BV + ω x_k n
    dxs = 0.0
    dzs = 0.0
    dxm = 0.0
    dzm = 0.0
    qref = 0.0
    csum = 0.0
    for k in range(N):
        mk = mid[k]
        vx = vbx + wF * mk * nx
        vz = vbz + wF * mk * nz
        kk = (-0.5 * rho * sc[F_CD0]) * chord_span[k] * np.sqrt(vx * vx + vz * vz)
        dxs += kk * vx
        dzs += kk * vz
        dxm += kk * vx * mk
        dzm += kk * vz * mk
        qref += qb[k] * chord_span[k]
        csum += chord_span[k]
    ffx = f_n_total * nx + (f_e_fl + impulse * wF) * ex + dxs
    ffz = f_n_total * nz + (f_e_fl + impulse * wF) * ez + dzs
    gen[0] += dzm * ex - dxm * ez
    return ffx, ffz, np.arctan2(qref / csum, abs(u_e))


@kernel
def quasi_steady_loads(fd, rho, thF, wF, vbx, vbz, eta, eta_d, st, dst, gen, ws):
    """Quasi-steady lifting surface, flow at the 3/4-chord point, force at the aerodynamic centre:
    see :func:`fluke_loads` (no states, rigid blades)."""
    sc = fd.scal
    c, s = np.cos(thF), np.sin(thF)
    ex, ez = c, -s
    nx, nz = s, c
    x_ref = sc[F_QS_XREF]
    # velocity of the point x behind the hinge: v_BV + ω x n
    vx = vbx + wF * x_ref * nx
    vz = vbz + wF * x_ref * nz
    u = vx * ex + vz * ez
    w = vx * nx + vz * nz
    f_e, f_n, _ = surface_force(u, w, rho, sc[F_QS_SURF:F_QS_SURF + 8])
    fx = f_e * ex + f_n * nx
    fz = f_e * ez + f_n * nz
    # moment about the hinge of a force at r = −x_ac e: M_y = r_z F_x − r_x F_z
    x_ac = sc[F_QS_XAC]
    gen[0] = (-x_ac * ez) * fx - (-x_ac * ex) * fz
    return fx, fz, np.arctan2(w, abs(u))


@kernel
def fluke_loads(fd, rho, thF, wF, vbx, vbz, eta, eta_d, st, dst, gen, ws):
    """The fluke's hydrodynamic loads for one row.

    Parameters
    ----------
    fd : FlukeData
    rho : float
        Water density [kg/m³].
    thF, wF : float
        Fluke pitch [rad] and pitch rate [rad/s].
    vbx, vbz : float
        Velocity of the ball vertebra [m/s].
    eta, eta_d : ndarray, shape (N_η,)
        Plate-mode amplitudes [m] and rates [m/s].
    st : ndarray
        Hydrodynamic states; ``dst`` (same shape) receives their derivatives.
    gen : ndarray, shape (1 + N_η,)
        Receives the moment about the ball vertebra [N m] and the modal forces [N].
    ws : ndarray, shape (SCRATCH_ROWS, scratch_width(fd))
        Scratch.

    Returns
    -------
    fx, fz : float
        Hydrodynamic force on the fluke [N] (without the added-mass reaction).
    aoa : float
        Angle of attack [rad].
    """
    if fd.scal[F_KIND] == KIND_QUASI_STEADY:
        return quasi_steady_loads(fd, rho, thF, wF, vbx, vbz, eta, eta_d, st, dst, gen, ws)
    return ullt_loads(fd, rho, thF, wF, vbx, vbz, eta, eta_d, st, dst, gen, ws)


@kernel
def batch_loads(fd, rho, pitch, rate, vb, eta, eta_d, states, force, gen, dstates, aoa):
    """:func:`fluke_loads` for every row of a batch (outputs: force (B, 2) [N], gen (B, 1 + N_η)
    [N m, N], dstates like ``states``, aoa (B,) [rad])."""
    ws = np.empty((SCRATCH_ROWS, scratch_width(fd)))
    for r in range(pitch.shape[0]):
        fx, fz, a = fluke_loads(fd, rho, pitch[r], rate[r], vb[r, 0], vb[r, 1], eta[r], eta_d[r],
                                states[r], dstates[r], gen[r], ws)
        force[r, 0] = fx
        force[r, 1] = fz
        aoa[r] = a


@kernel
def batch_sections(fd, speed, qb, states, dstates, sec):
    """:func:`ullt_section` for every row of a batch: forward speed (B,) [m/s], upwash qb (B, 2N)
    [m/s], states and dstates (B, n_states), section outputs sec (B, 8, N)."""
    for r in range(speed.shape[0]):
        ullt_section(fd, speed[r], qb[r], states[r], dstates[r], sec[r])


def loads(fd: FlukeData, kin, states: np.ndarray, rho: float):
    """:class:`~tagpipe.model.fluke.base.FlukeLoads` of a batch of
    :class:`~tagpipe.model.fluke.base.FlukeKinematics` and states, water density ``rho`` [kg/m³]."""
    from tagpipe.model.fluke.base import FlukeLoads

    c = np.ascontiguousarray
    pitch = c(kin.pitch_rad, dtype=np.float64)
    B = pitch.shape[0]
    nm = int(fd.scal[F_NM])
    eta = np.zeros((B, nm)) if kin.mode_amplitude_m is None else c(kin.mode_amplitude_m, dtype=np.float64)
    eta_d = np.zeros((B, nm)) if kin.mode_rate_mps is None else c(kin.mode_rate_mps, dtype=np.float64)
    st = c(states, dtype=np.float64)
    force, gen, dst, aoa = np.empty((B, 2)), np.empty((B, 1 + nm)), np.empty(st.shape), np.empty(B)
    batch_loads(fluke_struct(fd), float(rho), pitch, c(kin.pitch_rate_rad_s, dtype=np.float64),
                c(kin.hinge_velocity_mps, dtype=np.float64), eta, eta_d, st, force, gen, dst, aoa)
    return FlukeLoads(force, gen[:, 0], dst, aoa, gen[:, 1:] if nm else None)
