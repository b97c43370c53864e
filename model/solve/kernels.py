"""The swimmer's right-hand side: one batch loop over rows that calls the model's parts in order.

The parts live with their physics and are written once (compiled by numba where it imports, run
as plain Python under ``NUMBA_DISABLE_JIT=1``; ``tests/test_kernels.py`` checks both agree):

1. chain kinematics, point velocities — :mod:`tagpipe.model.body.chain_rows`
2. mass matrix and bias: rigid bodies, strip added mass, floating-frame modal terms — the same
3. body and fin hydrodynamics — :func:`tagpipe.model.body.hydro.body_loads`
4. gravity and buoyancy (constant vertical forces, generalised forces packed once)
5. the fluke: unsteady lifting line with dynamic stall, or the quasi-steady surface —
   :func:`tagpipe.model.fluke.rows.fluke_loads`; the blades' stiffness, damping and net weight
6. q space, the ball-vertebra spring (:func:`tagpipe.model.fluke.spring.spring_torque`) and the
   hybrid solve for the free accelerations and the joint torques — :mod:`tagpipe.model.body.chain_rows`

Scratch arrays are allocated once per batch; everything that depends only on the parameter set is
packed once per model (:mod:`tagpipe.model.solve.kernel_data`).  A zero or non-finite pivot gives
a NaN row instead of raising (:func:`~tagpipe.model.body.chain_rows.gaussian_solve`); the other rows
of the batch are untouched.
"""

from __future__ import annotations

import numpy as np

from tagpipe.model.body.chain_rows import (
    add_point_force, chain_angles, hybrid_solve, modal_mass_terms, point_velocities,
    rigid_mass_matrix, strip_added_mass, to_q_space)
from tagpipe.model.body.hydro import body_loads
from tagpipe.model.fluke.rows import SCRATCH_ROWS, fluke_loads, scratch_width
from tagpipe.model.fluke.spring import spring_torque
from tagpipe.model.jit import kernel, kernel_array
from tagpipe.model.solve.kernel_data import (  # noqa: F401  (re-exported)
    N_BODIES, S_G, S_GZ_TOTAL, S_MTOT, S_NADD, S_NDRAG, S_NM, S_RHO, KernelData, kernel_available,
    kernel_data, kernel_enabled, kernel_struct)

__all__ = ["KernelData", "kernel_available", "kernel_enabled", "kernel_data", "evaluate_kernel"]


@kernel
def _rows(kd, q_free, qd_free, states, th_p, rate_p, acc_p, freq, qdd_out, tau_out, dstate_out,
          ff_out, bf_out, vcm_out, aoa_out, spring_out, modal_out, fpow_out, M_out, h_out, Q_out):
    """The right-hand side of every row; M_out, h_out, Q_out (B, …) receive the q-space mass
    matrix, bias and generalised forces when they have B rows (else they are skipped)."""
    sc = kd.scal
    nm = int(sc[S_NM])
    S = int(sc[S_NADD])
    Nd = int(sc[S_NDRAG])
    rho = sc[S_RHO]
    g = sc[S_G]
    nf = 4 + nm
    nq = 7 + nm
    B = q_free.shape[0]
    keep = M_out.shape[0] == B
    xi, ze = kd.xi, kd.zeta
    i_add = 5
    i_hinge = i_add + S
    i_fric = i_hinge + 1
    i_drag = i_fric + 4
    i_fref = i_drag + Nd
    i_fac = i_fref + 1
    # scratch, reused for every row
    q = np.empty(nq)
    qd = np.empty(nq)
    th = np.empty(N_BODIES)
    om = np.empty(N_BODIES)
    cth = np.empty(N_BODIES)
    sth = np.empty(N_BODIES)
    om2 = np.empty(N_BODIES)
    nu = np.empty(nq)
    vel = np.empty((xi.shape[0], 2))
    Mn = np.empty((nq, nq))
    hn = np.empty(nq)
    Qn = np.empty(nq)
    MT = np.empty((nq, nq))
    M = np.empty((nq, nq))
    h = np.empty(nq)
    Q = np.empty(nq)
    gv = np.empty(7)
    gpv = np.empty(7)
    jb = np.empty((N_BODIES, 2))
    g_n = np.zeros(nq)
    g_e = np.zeros(nq)
    Meta = np.empty(nm)
    gen = np.empty(1 + nm)
    ws = np.empty((SCRATCH_ROWS, scratch_width(kd.fluke)))
    Af = np.empty((nf, nf))
    rf = np.empty(nf)
    u_seg = np.empty(4)
    thin = np.empty(4)
    vn_d = np.empty(Nd)
    fpt = np.empty((i_fac + 1 - i_fric, 2))
    for r in range(B):
        # 1. chain state and point velocities
        for k in range(nf):
            q[k] = q_free[r, k]
            qd[k] = qd_free[r, k]
        for k in range(3):
            q[nf + k] = th_p[r, k]
            qd[nf + k] = rate_p[r, k]
        chain_angles(kd.amap, q, qd, th, om, cth, sth, om2)
        nu[0] = qd[0]
        nu[1] = qd[1]
        for b in range(N_BODIES):
            nu[2 + b] = om[b]
        for i in range(nm):
            nu[7 + i] = qd[4 + i]
        point_velocities(xi, ze, qd[0], qd[1], om, cth, sth, vel)
        eta = q[4:4 + nm]
        eta_d = qd[4:4 + nm]
        vbx, vbz = vel[i_hinge, 0], vel[i_hinge, 1]
        # 2. mass matrix and bias (ν space)
        rigid_mass_matrix(kd.mass, kd.inertia, sc[S_MTOT], xi, ze, cth, sth, om2, jb, Mn, hn)
        strip_added_mass(kd.added_mu, kd.added_body, kd.added_axial, i_add, xi, ze, cth, sth, om,
                         om2, nu, gv, gpv, Mn, hn)
        if nm > 0:
            modal_mass_terms(kd.modal, kd.modal_mass, kd.fluid_modal_mass, eta, eta_d, i_hinge, xi,
                             ze, cth, sth, om, om2, vbx, vbz, jb, g_n, g_e, Meta, Mn, hn)
        # 3. body and fin hydrodynamics
        for i in range(nq):
            Qn[i] = 0.0
        fbx, fbz = body_loads(kd.hydro, kd.fins, kd.wet_area, kd.drag_w, kd.drag_body, kd.thin_w,
                              rho, xi, ze, vel, cth, sth, i_fric, i_drag, i_fref, i_fac, u_seg, vn_d,
                              thin, fpt, Qn)
        bf_out[r, 0] = fbx
        bf_out[r, 1] = fbz
        # 4. gravity and buoyancy
        Qn[1] += sc[S_GZ_TOTAL]
        for b in range(N_BODIES):
            Qn[2 + b] -= sth[b] * kd.grav_z[b] + cth[b] * kd.grav_x[b]
        # 5. the fluke's loads at the ball vertebra; the blades' net weight, stiffness, damping
        wF = om[4]
        ffx, ffz, aoa = fluke_loads(kd.fluke, rho, th[4], wF, vbx, vbz, eta, eta_d, states[r],
                                    dstate_out[r], gen, ws)
        aoa_out[r] = aoa
        ff_out[r, 0] = ffx
        ff_out[r, 1] = ffz
        add_point_force(xi, ze, i_hinge, cth, sth, ffx, ffz, Qn)
        Qn[6] += gen[0]
        if nm > 0:
            A = 0.0
            for i in range(nm):
                A += q[4 + i] * kd.modal[6, i]
            Qn[6] += g * (-sth[4]) * A
            for i in range(nm):
                Qn[7 + i] += (g * cth[4] * kd.modal[6, i] - kd.modal[4, i] * q[4 + i]
                              - kd.modal[5, i] * qd[4 + i] + gen[1 + i])
                modal_out[r, i] = gen[1 + i]
        # power of the fluke's hydrodynamic loads on the animal: force at the hinge, moment on the
        # fluke's rotation, modal forces on the blades' deflection rates
        fpow = ffx * vbx + ffz * vbz + gen[0] * wF
        for i in range(nm):
            fpow += gen[1 + i] * qd[4 + i]
        fpow_out[r] = fpow
        # 6. q space, spring, hybrid solve
        to_q_space(kd.T, Mn, hn, Qn, MT, M, h, Q)
        tau_s = spring_torque(q_free[r, 3], qd_free[r, 3], freq[r], kd.spring)
        spring_out[r] = tau_s
        Q[3] += tau_s
        hybrid_solve(M, h, Q, acc_p[r], Af, rf, qdd_out[r], tau_out[r])
        if keep:
            for i in range(nq):
                h_out[r, i] = h[i]
                Q_out[r, i] = Q[i]
                for j in range(nq):
                    M_out[r, i, j] = M[i, j]
        # centre-of-mass velocity
        vcx = 0.0
        vcz = 0.0
        for p in range(5):
            vcx += kd.mass[p] * vel[p, 0]
            vcz += kd.mass[p] * vel[p, 1]
        vcm_out[r, 0] = vcx / sc[S_MTOT]
        vcm_out[r, 1] = vcz / sc[S_MTOT]


@kernel(inline=True)
def _evaluate_rows(kd, q_free, qd_free, states, th_p, rate_p, acc_p, freq, qdd_out, tau_out,
                   dstate_out, ff_out, bf_out, vcm_out, aoa_out, spring_out, modal_out, fpow_out):
    """:func:`_rows` without the matrices (the compiled stages of the runs)."""
    # the matrices' types of evaluate_kernel, so that _rows compiles once for both
    _rows(kd, q_free, qd_free, states, th_p, rate_p, acc_p, freq, qdd_out, tau_out, dstate_out,
          ff_out, bf_out, vcm_out, aoa_out, spring_out, modal_out, fpow_out, np.empty((0, 0, 0)),
          np.empty((0, 0)), np.empty((0, 0)))


def evaluate_kernel(kd: KernelData, q_free, qd_free, fluke_states, joint_angle_rad, joint_rate_rad_s,
                    joint_acceleration_rad_s2, frequency_hz, keep_matrices: bool = False):
    """The right-hand side's outputs for a batch (see :func:`tagpipe.model.swimmer.evaluate`).

    Returns
    -------
    tuple of ndarray
        qdd_free (B, 4 + N), joint torques (B, 3), fluke state derivative (B, n_h), fluke force
        (B, 2), body force (B, 2), CoM velocity (B, 2), fluke angle of attack (B,), spring torque
        (B,), modal hydrodynamic forces (B, N), power of the fluke's loads on the animal (B,), and
        the q-space mass matrix (B, 7 + N, 7 + N), bias and generalised forces (B, 7 + N) (rows
        0 without ``keep_matrices``).
    """
    c = kernel_array
    qf = c(q_free)
    B = qf.shape[0]
    nm = int(kd.scal[S_NM])
    nq = 7 + nm
    st = c(fluke_states)
    Bm = B if keep_matrices else 0
    out = (np.empty((B, 4 + nm)), np.empty((B, 3)), np.empty((B, st.shape[1])), np.empty((B, 2)),
           np.empty((B, 2)), np.empty((B, 2)), np.empty(B), np.empty(B), np.empty((B, nm)),
           np.empty(B), np.empty((Bm, nq, nq)), np.empty((Bm, nq)), np.empty((Bm, nq)))
    freq = np.broadcast_to(np.asarray(frequency_hz, dtype=np.float64), (B,))
    _rows(kernel_struct(kd), qf, c(qd_free), st, c(joint_angle_rad), c(joint_rate_rad_s),
          c(joint_acceleration_rad_s2), c(freq), *out)
    return out
