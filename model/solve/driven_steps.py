"""The per-step work of a driven batch around the right-hand side: controllers, windows, saves, faults.

A driven batch (:func:`tagpipe.model.solve.driven._run_batch`) takes thousands of RK4 steps, and
each step had a Python layer around the compiled stages: the targets at the row clocks, the
detection of finished stroke cycles, the per-cycle controller update with its new blend of the
gait's corrections (a new :class:`~tagpipe.model.gait.scheduled.ScheduledGait`, ~0.4 ms), the
accumulation windows, the saved samples and the fault checks.  Written here once, row by row over
preallocated arrays, it runs inside the compiled loop :func:`run_steps` (one call per batch) and,
as :func:`bookkeep`, after each numpy stage of the reference path.

The controllers act on the gait's packed per-row fields (:func:`tagpipe.model.solve.driven_kernel.pack_gait`)
in place, with :func:`tagpipe.model.gait.control.controller_law` (the law of
:func:`~tagpipe.model.gait.control.update_controllers`) and the arithmetic of
:meth:`~tagpipe.model.gait.scheduled.ScheduledGait.with_corrections`.

State arrays (rows R): ``ctrl`` (R, 5) the corrections c [-], b [rad] and the last errors e [-],
ε [rad], ρ [rad] (NaN: none); ``win`` (R, 6) the window's start time [s], pitch at its start
[rad], ∫V dt [m], ∫γ dt [rad s], target path angle at its start [rad] and the next cycle count
ζ [cycles] that ends it; ``w_acc`` (R, n_aux) the integrals at its start.  ``prm`` holds
(K_P^U, K_I^U, K_P^γ, K_I^γ, K_D^γ, max |c|, max |b| [rad], target path angle [rad], blend
cycles, speed limit [m/s], body length [m]).
"""

from __future__ import annotations

import numpy as np

from tagpipe.model.gait.control import controller_law
from tagpipe.model.jit import kernel
from tagpipe.model.solve.driven_output import _CUM, _INST
from tagpipe.model.solve.driven_kernel import (_BD, _BF, _BS, _BT, _CF, _CT, _rk4_rest, _smooth,
                                              _stage, stage_outputs)
from tagpipe.model.solve.state_bounds import (MAX_FLUKE_DEFLECTION_RAD, MAX_PITCH_RAD,
                                              MAX_RATE_RAD_S, MAX_SPEED_MPS)

__all__ = ["SAVE_COLUMNS", "FAULTS", "bookkeep", "run_steps"]

#: columns of the saved samples of :func:`run_steps` (name: width, in the order the loop writes
#: them; then "q", n_free wide)
SAVE_COLUMNS = {**_INST, **_CUM}
#: fault codes of :func:`run_steps` (0: none)
FAULTS = (None, "non-finite", "runaway", "speed")


@kernel(inline=True)
def _control_row(r, t, pitch, acc, sched, v_t, g_t, dt, fields, ctrl, win, w_acc, prm, updates):
    """One row after a stage at ``t``: a finished cycle updates the controllers and starts a new
    blend; a glide or a finished cycle restarts the window (see :mod:`tagpipe.model.solve.driven`)."""
    zeta, gate, freq = sched[r, 0], sched[r, 5], sched[r, 6]
    glide = gate < 0.5
    done = (not glide) and zeta >= win[r, 5] - 1e-9
    if done:
        span = t - win[r, 0]
        if span >= 0.8 / freq and t >= fields[r, _BS] + fields[r, _BD] - 1e-12:
            span_safe = span if span > 0 else 1.0
            u_mean = (acc[r, 5] - w_acc[r, 5]) / span_safe
            gamma = np.arctan2(-(acc[r, 7] - w_acc[r, 7]), acc[r, 6] - w_acc[r, 6])
            target = max(win[r, 2] / span_safe, 1e-6)
            # the controllers' update (velocity-form PI on speed, PID on the path)
            e = u_mean / target - 1.0
            eps = (gamma - win[r, 3] / span_safe) - prm[7]
            rho = (pitch - win[r, 1]) - (g_t - win[r, 4])
            c, b = controller_law(ctrl[r, 0], ctrl[r, 1], ctrl[r, 2], ctrl[r, 3], ctrl[r, 4], e,
                                  eps, rho, prm)
            ctrl[r, 0], ctrl[r, 1], ctrl[r, 2], ctrl[r, 3], ctrl[r, 4] = c, b, e, eps, rho
            # with_corrections: blend from the corrections in force at t
            s, _, _ = _smooth(t, fields[r, _BS], fields[r, _BD])
            c_now = fields[r, _CF] + (fields[r, _CT] - fields[r, _CF]) * s
            b_now = fields[r, _BF] + (fields[r, _BT] - fields[r, _BF]) * s
            fields[r, _CF], fields[r, _CT], fields[r, _BF], fields[r, _BT] = c_now, c, b_now, b
            fields[r, _BS], fields[r, _BD] = t, prm[8] / freq
            updates[r] += 1
    if glide or done:
        win[r, 0], win[r, 1], win[r, 2], win[r, 3], win[r, 4] = t, pitch, 0.0, 0.0, g_t
        win[r, 5] = np.floor(zeta + 1e-6) + 1.0
        for k in range(w_acc.shape[1]):
            w_acc[r, k] = acc[r, k]
        if glide:
            # nothing to control in a glide: no proportional or derivative kick when it ends
            ctrl[r, 2], ctrl[r, 3], ctrl[r, 4] = np.nan, np.nan, np.nan
    win[r, 2] = win[r, 2] + v_t * dt
    win[r, 3] = win[r, 3] + g_t * dt


@kernel
def bookkeep(t, pitch, acc, sched, v_t, g_t, dt, fields, ctrl, win, w_acc, prm, updates):
    """:func:`_control_row` for every row (the reference path's per-step call).

    Parameters
    ----------
    t, pitch, v_t, g_t : ndarray, shape (R,)
        Row clocks [s], torso pitch [rad], target speed [m/s] and path angle [rad] at them.
    acc : ndarray, shape (R, n_aux)
        The run's integrals at ``t``.
    sched : ndarray, shape (R, 7)
        Schedule values of the stage at ``t`` (ζ [cycles], gate [-], f_s [Hz] used).
    dt : float
        Step [s].
    fields, ctrl, win, w_acc, prm, updates
        See the module docstring; all but ``prm`` are updated in place.
    """
    for r in range(t.shape[0]):
        _control_row(r, t[r], pitch[r], acc, sched, v_t[r], g_t[r], dt, fields, ctrl, win, w_acc,
                     prm, updates)


@kernel(inline=True)
def _fault(y, r, nf, length_m):
    """Fault code of row r of a state batch after a step: 1 non-finite, 2 beyond the bounds of
    :mod:`tagpipe.model.solve.state_bounds`, else 0."""
    for k in range(y.shape[1]):
        if not np.isfinite(y[r, k]):
            return 1
    if np.hypot(y[r, nf], y[r, nf + 1]) > MAX_SPEED_MPS or abs(y[r, 2]) > MAX_PITCH_RAD:
        return 2
    if abs(y[r, 3]) > MAX_FLUKE_DEFLECTION_RAD:
        return 2
    if abs(y[r, nf + 2]) > MAX_RATE_RAD_S or abs(y[r, nf + 3]) > MAX_RATE_RAD_S:
        return 2
    for k in range(4, nf):
        if abs(y[r, k]) > length_m or abs(y[r, nf + k]) > MAX_SPEED_MPS:
            return 2
    return 0


@kernel
def run_steps(kd, fields, amp_rad, phase, direction, poly, starts, dt, n_steps, save_every, y, y0,
              nh, nf, t_ext, speed, path, c_ff, b_ff, ctrl, win, w_acc, prm, acc, updates, failed,
              fault, valid, t_save, saved):
    """The whole step loop of a driven batch, compiled: per step the first stage, the controllers
    (:func:`_control_row`), the saved samples every ``save_every`` steps, stages 2–4 with the
    update (:func:`tagpipe.model.solve.driven_kernel._rk4_rest`) and the fault checks; ``y`` and
    ``acc`` end as the last state and integrals.

    The arithmetic is that of the reference loop in :func:`tagpipe.model.solve.driven._run_batch`.
    A row that turns non-finite, runs beyond the physical bounds or faster than ``prm[9]`` [m/s]
    gets ``failed`` (its time [s]) and ``fault`` (index into :data:`FAULTS`) the first time, loses
    ``valid`` and restarts from ``y0`` with zero integrals.  ``saved`` (R, n_save, Σ widths of
    :data:`SAVE_COLUMNS` + n_free) receives the samples at ``t_save`` (R, n_save) [s].
    """
    B, n = y.shape
    na = acc.shape[1]
    k1 = np.empty((B, n))
    a1 = np.empty((B, na))
    th, rate, sched, tau, ff, bf, vcm, corr = stage_outputs(B)
    t = np.empty(B)
    yy = np.empty((B, n))
    y_new = np.empty((B, n))
    incr = np.empty((B, na))
    bad = np.zeros(B, dtype=np.bool_)
    q0 = saved.shape[2] - nf
    j = 0
    for i in range(n_steps + 1):
        for r in range(B):
            t[r] = starts[r] + i * dt
            fin = True
            for k in range(n):
                if not np.isfinite(y[r, k]):
                    fin = False
            if not fin:
                bad[r] = True
            for k in range(n):
                yy[r, k] = y[r, k] if fin else y0[r, k]
        _stage(kd, fields, amp_rad, phase, direction, poly, t, yy, nh, k1, a1, th, rate, sched,
               tau, ff, bf, vcm, corr)
        keep = i % save_every == 0
        for r in range(B):
            # the corrections in force at t (a controller update at t does not change them)
            c_in, b_in = corr[r, 0], corr[r, 1]
            g_t = np.interp(t[r], t_ext, path)
            _control_row(r, t[r], y[r, 2], acc, sched, np.interp(t[r], t_ext, speed), g_t, dt,
                         fields, ctrl, win, w_acc, prm, updates)
            if keep:
                # the corrections reported: feed-forward and feedback combined
                o = saved[r, j]
                t_save[r, j] = t[r]
                for k in range(3):
                    o[k], o[3 + k], o[6 + k] = th[r, k], rate[r, k], tau[r, k]
                    o[21 + k], o[24 + k] = y[r, 2 * nf + nh + k], acc[r, k]
                o[9] = y[r, 3]
                for k in range(2):
                    o[10 + k], o[12 + k], o[14 + k] = ff[r, k], bf[r, k], vcm[r, k]
                o[16] = y[r, 2]
                o[17] = (1.0 + np.interp(t[r], t_ext, c_ff)) * (1.0 + c_in) - 1.0
                o[18] = b_in + np.interp(t[r], t_ext, b_ff)
                o[19], o[20] = sched[r, 0], 0.0
                o[27], o[28], o[29] = acc[r, 3], acc[r, 4], acc[r, 8]
                for k in range(nf):
                    o[q0 + k] = y[r, k]
        if keep:
            j += 1
        if i == n_steps:
            break
        _rk4_rest(kd, fields, amp_rad, phase, direction, poly, t, y, k1, a1, dt, y0, nh, y_new,
                  incr, bad)
        for r in range(B):
            for k in range(n):
                y[r, k] = y_new[r, k]
            for k in range(na):
                acc[r, k] = acc[r, k] + incr[r, k]
            code = 1 if bad[r] else 0
            for k in range(na):
                if not np.isfinite(acc[r, k]):
                    code = 1
            if code == 0:
                code = _fault(y, r, nf, prm[10])
            if code == 0 and a1[r, 5] > prm[9]:
                code = 3
            if code != 0:
                if valid[r]:
                    failed[r] = t[r]
                    fault[r] = code
                valid[r] = False
                for k in range(n):
                    y[r, k] = y0[r, k]
                for k in range(na):
                    acc[r, k] = 0.0
                bad[r] = False
    return j
