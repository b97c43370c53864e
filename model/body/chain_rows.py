"""The chain's part of the right-hand side, one state (row) at a time: kinematics, mass matrix with
the strip added mass and the floating-frame modal terms, generalised forces, and the hybrid solve.

Conventions (:mod:`tagpipe.model.body.multibody`): the quasi-velocities ν = (ẋ, ż, ω_1..ω_5, η̇…)
with ω_b = Σ_k A_bk q̇_k (``amap``), q = T⁻¹-related to ν by ν = T q̇ (``T``); a point p of body
frames b has the offsets (ξ_pb, ζ_pb) along the body axes e_b = (cos θ_b, −sin θ_b) and
n_b = (sin θ_b, cos θ_b).  Points 0..4 are the bodies' centres of mass.  Every function writes into
arrays the caller allocates once per batch (no temporaries), and is compiled by
:func:`tagpipe.model.jit.kernel`.
"""

from __future__ import annotations

import numpy as np

from tagpipe.model.jit import kernel

__all__ = ["N_BODIES", "chain_angles", "point_velocities", "point_jacobian", "add_point_force",
           "add_point_forces", "rigid_mass_matrix", "strip_added_mass", "modal_mass_terms", "to_q_space",
           "hybrid_solve", "gaussian_solve"]

N_BODIES = 5


@kernel(inline=True)
def chain_angles(amap, q, qd, th, om, cth, sth, om2):
    """Body angles θ_b [rad], rates ω_b [rad/s], their cosines, sines and ω_b² from q, q̇."""
    for b in range(N_BODIES):
        a = 0.0
        w = 0.0
        for k in range(q.shape[0]):
            a += amap[b, k] * q[k]
            w += amap[b, k] * qd[k]
        th[b] = a
        om[b] = w
        cth[b] = np.cos(a)
        sth[b] = np.sin(a)
        om2[b] = w * w


@kernel(inline=True)
def point_velocities(xi, ze, vx0, vz0, om, cth, sth, vel):
    """Velocities (x, z) [m/s] of every point into ``vel`` (P, 2), for the head's velocity (vx0, vz0)."""
    for p in range(xi.shape[0]):
        vx = vx0
        vz = vz0
        for b in range(N_BODIES):
            x_, z_ = xi[p, b], ze[p, b]
            vx += om[b] * (cth[b] * z_ - sth[b] * x_)
            vz -= om[b] * (sth[b] * z_ + cth[b] * x_)
        vel[p, 0] = vx
        vel[p, 1] = vz


@kernel(inline=True)
def point_jacobian(xi, ze, p, cth, sth, om2, jb):
    """Fill ``jb`` (5, 2) with ∂(point p's position)/∂θ_b [m/rad] and return its centripetal
    acceleration −Σ ω_b² r_b (x, z) [m/s²]."""
    ax = 0.0
    az = 0.0
    for b in range(N_BODIES):
        x_, z_ = xi[p, b], ze[p, b]
        c, s = cth[b], sth[b]
        jb[b, 0] = z_ * c - x_ * s
        jb[b, 1] = -z_ * s - x_ * c
        ax -= om2[b] * (x_ * c + z_ * s)
        az -= om2[b] * (-x_ * s + z_ * c)
    return ax, az


@kernel(inline=True)
def add_point_force(xi, ze, p, cth, sth, fx, fz, Qn):
    """Add the generalised force of a force (fx, fz) [N] at point p to Qn (ν space) [N, N m]."""
    Qn[0] += fx
    Qn[1] += fz
    for b in range(N_BODIES):
        Qn[2 + b] += ze[p, b] * (cth[b] * fx - sth[b] * fz) - xi[p, b] * (sth[b] * fx + cth[b] * fz)


@kernel(inline=True)
def add_point_forces(xi, ze, p0, cth, sth, f, Qn):
    """Add the generalised forces of forces f (P, 2) [N] at the points p0.. p0 + P − 1 to Qn (ν
    space) [N, N m] and return their sum (x, z) [N]."""
    fsx = 0.0
    fsz = 0.0
    for k in range(f.shape[0]):
        p = p0 + k
        fx, fz = f[k, 0], f[k, 1]
        fsx += fx
        fsz += fz
        for b in range(N_BODIES):
            Qn[2 + b] += ze[p, b] * (cth[b] * fx - sth[b] * fz) - xi[p, b] * (sth[b] * fx + cth[b] * fz)
    Qn[0] += fsx
    Qn[1] += fsz
    return fsx, fsz


@kernel
def rigid_mass_matrix(mass, inertia, mtot, xi, ze, cth, sth, om2, jb, Mn, hn):
    """Mass matrix Mn and bias hn (ν space) of the rigid bodies: point masses ``mass`` [kg] at the
    points 0..4 (total ``mtot``) and rotary inertias ``inertia`` [kg m²] (structural + strip
    added); Mn, hn are overwritten."""
    n = Mn.shape[0]
    for i in range(n):
        hn[i] = 0.0
        for j in range(n):
            Mn[i, j] = 0.0
    Mn[0, 0] = mtot
    Mn[1, 1] = mtot
    for p in range(N_BODIES):
        m = mass[p]
        bx, bz = point_jacobian(xi, ze, p, cth, sth, om2, jb)
        hn[0] += m * bx
        hn[1] += m * bz
        for i in range(N_BODIES):
            Mn[0, 2 + i] += m * jb[i, 0]
            Mn[1, 2 + i] += m * jb[i, 1]
            hn[2 + i] += m * (jb[i, 0] * bx + jb[i, 1] * bz)
            for j in range(N_BODIES):
                Mn[2 + i, 2 + j] += m * (jb[i, 0] * jb[j, 0] + jb[i, 1] * jb[j, 1])
    for i in range(N_BODIES):
        Mn[2 + i, 0] = Mn[0, 2 + i]
        Mn[2 + i, 1] = Mn[1, 2 + i]
        Mn[2 + i, 2 + i] += inertia[i]


@kernel
def strip_added_mass(mu, body, axial, p0, xi, ze, cth, sth, om, om2, nu, gv, gpv, Mn, hn):
    """Add the strip added mass to Mn, hn: fluid kinetic energy ½ μ_k u_k², u_k = d_k · v_k, at the
    points p0 + k of body ``body[k]``, along the body axis (``axial[k]``) or its normal [kg]."""
    for k in range(mu.shape[0]):
        p = p0 + k
        m = mu[k]
        bs = body[k]
        if axial[k] != 0:
            dx, dz = cth[bs], -sth[bs]          # e
            dpx, dpz = -sth[bs], -cth[bs]       # −n
        else:
            dx, dz = sth[bs], cth[bs]           # n
            dpx, dpz = cth[bs], -sth[bs]        # e
        gv[0], gv[1] = dx, dz
        gpv[0], gpv[1] = dpx, dpz
        relx = 0.0
        relz = 0.0
        for b in range(N_BODIES):
            x_, z_ = xi[p, b], ze[p, b]
            c, s = cth[b], sth[b]
            jx = z_ * c - x_ * s
            jz = -z_ * s - x_ * c
            gv[2 + b] = dx * jx + dz * jz
            gpv[2 + b] = dpx * jx + dpz * jz
            relx += om2[b] * (x_ * c + z_ * s)
            relz += om2[b] * (-x_ * s + z_ * c)
        u = 0.0
        up = 0.0
        for i in range(7):
            u += gv[i] * nu[i]
            up += gpv[i] * nu[i]
        wb = om[bs]
        dP = dx * relx + dz * relz
        c1 = m * (wb * up - dP)
        c2 = m * u * wb
        for i in range(7):
            hn[i] += c1 * gv[i] + c2 * gpv[i]
            mg = m * gv[i]
            for j in range(7):
                Mn[i, j] += mg * gv[j]
        hn[2 + bs] -= m * u * up


@kernel
def modal_mass_terms(modal, modal_mass, fluid_modal_mass, eta, eta_d, ph, xi, ze, cth, sth, om,
                     om2, vbx, vbz, jb, g_n, g_e, Meta, Mn, hn):
    """Add the floating-frame terms of the blades' plate modes (:mod:`tagpipe.model.fluke.modal_inertia`)
    to Mn, hn, for mode amplitudes ``eta`` [m] and rates ``eta_d`` [m/s], hinge point ph with
    velocity (vbx, vbz) [m/s].  ``modal`` rows: mass moment, x moment, fluid heave, fluid pitch,
    stiffness, damping, net weight; g_n, g_e (7 + N) must be zero beyond index 6."""
    nm = eta.shape[0]
    nq = Mn.shape[0]
    abx, abz = point_jacobian(xi, ze, ph, cth, sth, om2, jb)
    cF, sF = cth[4], sth[4]
    ex, ez = cF, -sF
    nx, nz = sF, cF
    wF = om[4]
    g_n[0], g_n[1] = nx, nz
    g_e[0], g_e[1] = ex, ez
    for b in range(N_BODIES):
        g_n[2 + b] = jb[b, 0] * nx + jb[b, 1] * nz
        g_e[2 + b] = jb[b, 0] * ex + jb[b, 1] * ez
    A = 0.0
    Ad = 0.0
    alpha_d = 0.0
    eMe = 0.0
    eMed = 0.0
    for i in range(nm):
        A += eta[i] * modal[0, i]
        Ad += eta_d[i] * modal[0, i]
        alpha_d += eta_d[i] * modal[2, i]
        s_ = 0.0
        for j in range(nm):
            s_ += eta[j] * modal_mass[j, i]
        Meta[i] = s_
    for i in range(nm):
        eMe += Meta[i] * eta[i]
        eMed += Meta[i] * eta_d[i]
    for i in range(nq):
        Mn[i, 6] += A * g_e[i]
        Mn[6, i] += A * g_e[i]
    Mn[6, 6] += eMe
    for i in range(nm):
        ai = modal[0, i] + modal[2, i]
        for k in range(nq):
            Mn[k, 7 + i] += g_n[k] * ai
            Mn[7 + i, k] += g_n[k] * ai
        bi = modal[1, i] + modal[3, i]
        Mn[6, 7 + i] += bi
        Mn[7 + i, 6] += bi
        for j in range(nm):
            Mn[7 + i, 7 + j] += modal_mass[i, j] + fluid_modal_mass[i, j]
    an = nx * abx + nz * abz
    ae = ex * abx + ez * abz
    ue_bv = ex * vbx + ez * vbz
    w2 = wF * wF
    ce = 2.0 * wF * Ad
    cn = w2 * A
    cf = alpha_d * wF
    for i in range(nq):
        hn[i] += ce * g_e[i] - cn * g_n[i]
    hn[6] += A * ae + 2.0 * wF * eMed
    for i in range(nm):
        hn[7 + i] += an * modal[0, i] - w2 * Meta[i]
    for i in range(nq):
        hn[i] += cf * g_e[i]
    hn[6] -= alpha_d * ue_bv
    for i in range(nm):
        hn[7 + i] += (wF * ue_bv + an) * modal[2, i]


@kernel
def to_q_space(T, Mn, hn, Qn, MT, M, h, Q):
    """M = Tᵀ Mn T, h = Tᵀ hn, Q = Tᵀ Qn (ν space to q space; MT scratch)."""
    nq = Mn.shape[0]
    for i in range(nq):
        for j in range(nq):
            s_ = 0.0
            for k in range(nq):
                s_ += Mn[i, k] * T[k, j]
            MT[i, j] = s_
    for i in range(nq):
        s_ = 0.0
        s2_ = 0.0
        for k in range(nq):
            s_ += T[k, i] * hn[k]
            s2_ += T[k, i] * Qn[k]
        h[i] = s_
        Q[i] = s2_
        for j in range(nq):
            s_ = 0.0
            for k in range(nq):
                s_ += T[k, i] * MT[k, j]
            M[i, j] = s_


@kernel
def gaussian_solve(A, b, x, n):
    """x = A⁻¹ b for the leading n×n block (Gaussian elimination, partial pivoting; A, b clobbered).

    A zero or non-finite pivot (a singular or overflowed matrix: a runaway state) fills x with NaN
    and returns False, so that the caller's finite checks flag the row instead of anything raising.
    """
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
        piv = A[k, k]
        if piv == 0.0 or not np.isfinite(piv):
            for j in range(n):
                x[j] = np.nan
            return False
        for i in range(k + 1, n):
            f = A[i, k] / piv
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
                b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, n):
            s -= A[k, j] * x[j]
        x[k] = s / A[k, k]
    return True


@kernel
def hybrid_solve(M, h, Q, acc_p, Af, rf, qdd, tau):
    """Free accelerations ``qdd`` (nf) and the torques ``tau`` (3) [N m] that enforce the prescribed
    joint accelerations ``acc_p`` (3) [rad/s²]: M q̈ + h = Q + (0, τ), the joints last."""
    nf = qdd.shape[0]
    for i in range(nf):
        s_ = Q[i] - h[i]
        for j in range(3):
            s_ -= M[i, nf + j] * acc_p[j]
        rf[i] = s_
        for j in range(nf):
            Af[i, j] = M[i, j]
    gaussian_solve(Af, rf, qdd, nf)
    for i in range(3):
        s_ = h[nf + i] - Q[nf + i]
        for j in range(nf):
            s_ += M[nf + i, j] * qdd[j]
        for j in range(3):
            s_ += M[nf + i, nf + j] * acc_p[j]
        tau[i] = s_
