"""Compiled stage of the driven run: scheduled gait, swimmer dynamics and the run's integrands.

One call evaluates, for every row of a driven batch, what :func:`tagpipe.model.solve.driven._rhs`
computes in numpy: the scheduled bending law θ, θ̇, θ̈ with its schedule values
(:meth:`tagpipe.model.gait.scheduled.ScheduledGait.evaluate`, the same arithmetic row by row), the
swimmer's dynamics (:mod:`tagpipe.model.solve.kernels`), the state derivative and the auxiliary
integrands (positive joint power, thrust and drag power, speed, CoM velocity); and stages 2–4 with
the update of an RK4 step (:func:`rk4_rest`, the compiled counterpart of
:func:`tagpipe.model.solve.integrate.rk4_step`).  The numpy path stays the reference;
``tests/test_kernels.py`` and ``tests/test_integrate.py`` compare the two.

The gait's per-row fields are packed once per gait object (:func:`pack_gait`; a driven batch's
controllers then update the packed corrections in place, :mod:`tagpipe.model.solve.driven_steps`).
"""

from __future__ import annotations

import numpy as np

from tagpipe.model.jit import kernel, kernel_array, kernel_arrays
from tagpipe.model.solve.kernel_data import S_NM, kernel_struct
from tagpipe.model.solve.kernels import _evaluate_rows

__all__ = ["pack_gait", "pack_law", "driven_stage", "law_stage", "rk4_rest"]

# columns of the packed per-row gait fields
_T0, _H, _CF, _CT, _BF, _BT, _BS, _BD, _RS, _RD, _ROW = range(11)


def pack_gait(gait):
    """Per-row fields of a :class:`~tagpipe.model.gait.scheduled.ScheduledGait` as arrays
    ``(fields (B, 11), amplitude (B, 3), phase (B, 3), direction (B, 3), polynomials)``."""
    f = np.stack([gait.t0_s, gait.knot_spacing_s, gait.correction_from, gait.correction_to,
                  gait.bias_from_rad, gait.bias_to_rad, gait.blend_start_s, gait.blend_s,
                  gait.ramp_start_s, gait.ramp_s, gait.row.astype(float)], axis=1)
    return kernel_arrays((f, gait.amplitude_rad, gait.phase_rad, gait.bias_direction,
                          gait.polynomials))


@kernel(inline=True)
def _smooth(t, start, duration):
    """Quintic smoothstep and its two rates (tagpipe.model.gait.law.smoothstep, one value)."""
    if duration > 0:
        x = min(max((t - start) / duration, 0.0), 1.0)
        d = duration
    else:
        x = 1.0 if t - start >= 0 else 0.0
        d = 1.0
    x2 = x * x
    s = x2 * x * (10 - 15 * x + 6 * x2)
    if duration > 0 and x > 0 and x < 1:
        return s, 30 * x2 * (1 - x) ** 2 / d, 60 * x * (1 - x) * (1 - 2 * x) / (d * d)
    return s, 0.0, 0.0


@kernel
def _gait_rows(fields, amp_rad, phase, direction, poly, t, th, rate, acc, sched, corr):
    B = t.shape[0]
    K = poly.shape[1] + 1
    s = np.empty(7)
    s1 = np.empty(7)
    s2 = np.empty(7)
    two_pi = 2 * np.pi
    for r in range(B):
        h = fields[r, _H]
        u = (t[r] - fields[r, _T0]) / h
        uc = min(max(u, 0.0), K - 1.0)
        i = int(min(np.floor(uc), K - 2))
        x = uc - i
        ri = int(fields[r, _ROW])
        for c in range(7):
            p0, p1, p2, p3 = poly[ri, i, 0, c], poly[ri, i, 1, c], poly[ri, i, 2, c], poly[ri, i, 3, c]
            s[c] = p0 + x * (p1 + x * (p2 + x * p3))
            s1[c] = (p1 + x * (2.0 * p2 + 3.0 * x * p3)) / h
            s2[c] = (2.0 * p2 + 6.0 * x * p3) / (h * h)
        if u != uc:
            # linear continuation beyond the ends
            for c in range(7):
                s[c] = s[c] + (u - uc) * h * s1[c]
                s2[c] = 0.0
        for c in range(7):
            sched[r, c] = s[c]
        zeta, z1, z2 = s[0], s1[0], s2[0]
        a, a1, a2 = s[1], s1[1], s2[1]
        q, q1, q2 = s[5], s1[5], s2[5]
        dc = fields[r, _CT] - fields[r, _CF]
        db = fields[r, _BT] - fields[r, _BF]
        e, e1, e2 = _smooth(t[r], fields[r, _BS], fields[r, _BD])
        # the corrections in force (ScheduledGait.corrections_at), reported by the run
        corr[r, 0] = fields[r, _CF] + dc * e
        corr[r, 1] = fields[r, _BF] + db * e
        c0, c1, c2 = 1.0 + fields[r, _CF] + dc * e, dc * e1, dc * e2
        b0, b1, b2 = fields[r, _BF] + db * e, db * e1, db * e2
        g, g1, g2 = _smooth(t[r], fields[r, _RS], fields[r, _RD])
        G = g * a * c0
        G1 = g1 * a * c0 + g * a1 * c0 + g * a * c1
        G2 = (g2 * a * c0 + g * a2 * c0 + g * a * c2
              + 2 * (g1 * a1 * c0 + g1 * a * c1 + g * a1 * c1))
        H, H1, H2 = q * b0, q1 * b0 + q * b1, q2 * b0 + 2 * q1 * b1 + q * b2
        P1, P2 = two_pi * z1, two_pi * z2
        for j in range(3):
            psi = two_pi * zeta + phase[r, j]
            sn, cs = np.sin(psi), np.cos(psi)
            S1 = cs * P1
            S2 = -sn * P1 * P1 + cs * P2
            A = amp_rad[r, j]
            d = direction[r, j]
            th[r, j] = s[2 + j] + H * d + A * (G * sn)
            rate[r, j] = s1[2 + j] + H1 * d + A * (G1 * sn + G * S1)
            acc[r, j] = s2[2 + j] + H2 * d + A * (G2 * sn + 2 * G1 * S1 + G * S2)


@kernel(inline=True)
def _stage(kd, fields, amp_rad, phase, direction, poly, t, y, nh, dy, aux, th, rate, sched,
           tau, ff, bf, vcm, corr):
    B = y.shape[0]
    nm = int(kd.scal[S_NM])
    nf = 4 + nm
    acc = np.empty((B, 3))
    _gait_rows(fields, amp_rad, phase, direction, poly, t, th, rate, acc, sched, corr)
    qf = np.ascontiguousarray(y[:, :nf])
    qdf = np.ascontiguousarray(y[:, nf:2 * nf])
    hyd = np.ascontiguousarray(y[:, 2 * nf:2 * nf + nh])
    freq = np.ascontiguousarray(sched[:, 6])
    qdd = np.empty((B, nf))
    dst = np.empty((B, nh))
    aoa = np.empty(B)
    spring = np.empty(B)
    modal = np.empty((B, nm))
    fpow = np.empty(B)
    _evaluate_rows(kd, qf, qdf, hyd, th, rate, acc, freq, qdd, tau, dst, ff, bf, vcm, aoa, spring,
                   modal, fpow)
    for r in range(B):
        for k in range(nf):
            dy[r, k] = y[r, nf + k]
            dy[r, nf + k] = qdd[r, k]
        for k in range(nh):
            dy[r, 2 * nf + k] = dst[r, k]
        for j in range(3):
            p = tau[r, j] * rate[r, j]
            dy[r, 2 * nf + nh + j] = p
            aux[r, j] = max(p, 0.0)
        aux[r, 3] = ff[r, 0] * vcm[r, 0] + ff[r, 1] * vcm[r, 1]
        aux[r, 4] = -(bf[r, 0] * vcm[r, 0] + bf[r, 1] * vcm[r, 1])
        aux[r, 5] = np.hypot(vcm[r, 0], vcm[r, 1])
        aux[r, 6] = vcm[r, 0]
        aux[r, 7] = vcm[r, 1]
        aux[r, 8] = -fpow[r]


@kernel(inline=True)
def stage_outputs(B):
    """The per-stage outputs of :func:`_stage` besides dy and aux, for B rows: θ, θ̇ (B, 3),
    schedules (B, 7), joint torque (B, 3), fluke force, body force, CoM velocity and corrections
    (B, 2) each."""
    return (np.empty((B, 3)), np.empty((B, 3)), np.empty((B, 7)), np.empty((B, 3)),
            np.empty((B, 2)), np.empty((B, 2)), np.empty((B, 2)), np.empty((B, 2)))


@kernel(inline=True)
def _rk4_rest(kd, fields, amp_rad, phase, direction, poly, t, y, k1, a1, dt, y0, nh, y_new,
              acc_incr, bad):
    """Stages 2–4 of a classical RK4 step from k1 (dy) and a1 (aux) at t, and the step's state
    and integrand increments: the compiled counterpart of the model's one integrator,
    :func:`tagpipe.model.solve.integrate.rk4_step` given k1 (the same arithmetic, the integrands as
    extra states whose rates do not feed back), fused with the compiled stage.  A row whose stage
    input is not finite is evaluated at its start state ``y0`` and flagged in ``bad``."""
    B, n = y.shape
    na = a1.shape[1]
    h2 = 0.5 * dt
    ks = np.empty((3, B, n))
    aa = np.empty((3, B, na))
    yy = np.empty((B, n))
    ts = np.empty(B)
    th, rate, sched, tau, ff, bf, vcm, corr = stage_outputs(B)
    for st in range(3):
        hs = dt if st == 2 else h2
        for r in range(B):
            ts[r] = t[r] + hs
            fin = True
            for k in range(n):
                kp = k1[r, k] if st == 0 else ks[st - 1, r, k]
                v = y[r, k] + hs * kp
                yy[r, k] = v
                if not np.isfinite(v):
                    fin = False
            if not fin:
                bad[r] = True
                for k in range(n):
                    yy[r, k] = y0[r, k]
        _stage(kd, fields, amp_rad, phase, direction, poly, ts, yy, nh, ks[st], aa[st], th, rate,
               sched, tau, ff, bf, vcm, corr)
    w = dt / 6.0
    for r in range(B):
        for k in range(n):
            y_new[r, k] = y[r, k] + w * (k1[r, k] + 2 * ks[0, r, k] + 2 * ks[1, r, k] + ks[2, r, k])
        for k in range(na):
            acc_incr[r, k] = w * (a1[r, k] + 2 * aa[0, r, k] + 2 * aa[1, r, k] + aa[2, r, k])


def rk4_rest(kd, packed, t, y, k1, a1, dt: float, y0, n_hydro: int, bad):
    """Stages 2–4 and the update of one driven RK4 step from time ``t`` [s] by ``dt`` [s].

    The compiled counterpart of :func:`tagpipe.model.solve.integrate.rk4_step` with ``k1`` given
    (see :func:`_rk4_rest`; ``tests/test_integrate.py`` checks that they agree).

    Returns
    -------
    y_new : ndarray, shape (B, n)
    acc_increment : ndarray, shape (B, n_aux)
        (dt/6)(a1 + 2 a2 + 2 a3 + a4), to add to the integrals.
    ``bad`` (B,) is set in place for rows with a non-finite stage input.
    """
    c = kernel_array
    y_new = np.empty(y.shape)
    acc_incr = np.empty(a1.shape)
    _rk4_rest(kernel_struct(kd), *packed, c(t), c(y), c(k1), c(a1), float(dt), c(y0), int(n_hydro), y_new,
              acc_incr, bad)
    return y_new, acc_incr


def pack_law(law):
    """Per-row fields of a :class:`~tagpipe.model.gait.law.BendingLaw` as arrays
    ``(fields (B, 8), amplitude (B, 3), phase (B, 3), bias (B, 3), direction (B, 3))``."""
    f = np.stack([law.frequency_hz, law.cycle_offset, law.correction_from, law.correction_to,
                  law.bias_from_rad, law.bias_to_rad, law.blend_start_s, law.blend_s, law.ramp_s],
                 axis=1)
    return kernel_arrays((f, law.amplitude_rad, law.phase_rad, law.bias_rad, law.bias_direction))


@kernel
def _law_rows(fields, amp_rad, phase, bias, direction, t, th, rate, acc):
    """:meth:`tagpipe.model.gait.law.BendingLaw.evaluate`, row by row (same arithmetic)."""
    two_pi = 2 * np.pi
    for r in range(t.shape[0]):
        f, z0 = fields[r, 0], fields[r, 1]
        cf, ct, bf, bt = fields[r, 2], fields[r, 3], fields[r, 4], fields[r, 5]
        w = two_pi * f
        zeta = z0 + f * t[r]
        s, s1, s2 = _smooth(t[r], fields[r, 6], fields[r, 7])
        dc = ct - cf
        db = bt - bf
        c, c1, c2 = cf + dc * s, dc * s1, dc * s2
        g0, g1_, g2_ = _smooth(t[r], 0.0, fields[r, 8])
        g = g0 * (1 + c)
        g1 = g1_ * (1 + c) + g0 * c1
        g2 = g2_ * (1 + c) + 2 * g1_ * c1 + g0 * c2
        for j in range(3):
            arg = two_pi * zeta + phase[r, j]
            sn, cs = np.sin(arg), np.cos(arg)
            d = direction[r, j]
            a_sn = amp_rad[r, j] * sn
            a_cs = amp_rad[r, j] * w * cs
            th[r, j] = bias[r, j] + (bf + db * s) * d + g * a_sn
            rate[r, j] = (db * s1) * d + g1 * a_sn + g * a_cs
            acc[r, j] = (db * s2) * d + g2 * a_sn + 2 * g1 * a_cs - g * w * w * a_sn


def law_stage(kd, packed, t, y, n_hydro: int):
    """dy/dt (B, n) of :func:`tagpipe.model.solve.simulate.rhs` for a :class:`BendingLaw` gait at
    time ``t`` [s]."""
    B = y.shape[0]
    dy = np.empty(y.shape)
    _law_rhs(kernel_struct(kd), *packed, kernel_array(np.broadcast_to(np.asarray(t, dtype=np.float64), (B,))),
             kernel_array(y), int(n_hydro), dy)
    return dy


@kernel
def _law_rhs(kd, fields, amp_rad, phase, bias, direction, t, y, nh, dy):
    B = y.shape[0]
    nm = int(kd.scal[S_NM])
    nf = 4 + nm
    th = np.empty((B, 3))
    rate = np.empty((B, 3))
    acc = np.empty((B, 3))
    _law_rows(fields, amp_rad, phase, bias, direction, t, th, rate, acc)
    freq = np.ascontiguousarray(fields[:, 0])
    qdd = np.empty((B, nf))
    tau = np.empty((B, 3))
    dst = np.empty((B, nh))
    _evaluate_rows(kd, np.ascontiguousarray(y[:, :nf]), np.ascontiguousarray(y[:, nf:2 * nf]),
                   np.ascontiguousarray(y[:, 2 * nf:2 * nf + nh]), th, rate, acc, freq,
                   qdd, tau, dst, np.empty((B, 2)), np.empty((B, 2)), np.empty((B, 2)),
                   np.empty(B), np.empty(B), np.empty((B, nm)), np.empty(B))
    for r in range(B):
        for k in range(nf):
            dy[r, k] = y[r, nf + k]
            dy[r, nf + k] = qdd[r, k]
        for k in range(nh):
            dy[r, 2 * nf + k] = dst[r, k]
        for j in range(3):
            dy[r, 2 * nf + nh + j] = tau[r, j] * rate[r, j]


def driven_stage(kd, packed, t, y, n_hydro: int, n_aux: int):
    """One stage of a driven batch.

    Parameters
    ----------
    kd : KernelData
    packed : tuple
        :func:`pack_gait` of the batch's gait.
    t : ndarray, shape (B,)
        Row clocks [s].
    y : ndarray, shape (B, n)
        States (layout of :mod:`tagpipe.model.solve.simulate`).
    n_hydro, n_aux : int
        Fluke hydrodynamic states and auxiliary integrands (9).

    Returns
    -------
    dy, aux, theta, rate, schedules, joint torque, fluke force, body force, CoM velocity, corrections
        (B, n), (B, n_aux), (B, 3), (B, 3), (B, 7), (B, 3), (B, 2), (B, 2), (B, 2), (B, 2): the
        last the amplitude and bias corrections in force, c [-] and b [rad].
    """
    B = y.shape[0]
    out = (np.empty(y.shape), np.empty((B, n_aux)), *stage_outputs.py_func(B))
    _stage(kernel_struct(kd), *packed, kernel_array(t), kernel_array(y), int(n_hydro), *out)
    return out
