"""Driven run: the model over a long record with scheduled gait and controllers tracking targets.

Knows nothing about tags.  Inputs (:class:`DrivenInputs`) are schedules on a uniform time grid —
the unwrapped cycle fraction ζ, amplitude scale a, joint biases θ̄_j, bias gate g, the spring's gait
frequency f_s (see :mod:`tagpipe.model.gait.scheduled`) — and time-varying targets: speed V(t)
[m/s] and swim-path angle γ(t) [rad, + climbing].

Segments (DESIGN §4.5).  The record is tiled by cores of ``segment_s``; row k of one batch
integrates its core [T_k, T_{k+1}) preceded by a warm-up of at least ``warmup_s`` that is
discarded.  Each row starts on a cycle boundary (ζ integer) at or before T_k − ``warmup_s``, from
a steady-state-like state at the target speed there: the periodic end-of-cycle state of the
steady-state search (:func:`steady_start_table`, interpolated in speed, rotated to the target
path angle) with the controllers' converged corrections — or, in a glide, a straight animal
moving along its axis at the target speed.  Before the record the schedules continue as steady
swimming (ζ linear, everything else held), so the first core has a warm-up too (a pre-roll).
ζ stands still in a glide and, with the calibrated phase offset, not on an integer: a nominal
start shortly after a glide, in a bout that resumed mid-cycle, starts straight at the glide's end
(not at the last cycle boundary before the glide, which would stretch the warm-up by the glide).
The schedules are extended beyond the record as far as the latest row integrates.

Integration: all rows as one batch, fixed-step classical RK4 with one step for all rows (each row
on its own clock), the step from the fastest linearised mode at the highest target speed
(:func:`tagpipe.model.solve.simulate.choose_time_step`) and at least ``steps_per_cycle`` per cycle at
the highest frequency.  The right-hand side is the simulator's, except that the spring sees the
scheduled f_s(t) rather than a constant frequency.  Besides the state's joint-work integrals the
integrator accumulates (with the RK4 weights, from the stage evaluations) the positive joint work
∫max(P_j, 0), the thrust work ∫F_fluke·v_cm and drag work, the fluke loss −∫P_fluke (the power of
the fluke's loads on the animal; thrust work plus fluke loss is the fluke's work on the water), and
∫U dt, ∫v_cm dt for the controllers.
With the compiled kernel (:mod:`tagpipe.model.solve.driven_kernel`, the default where numba is present
and the fluke is the ULLT) a stage — scheduled gait, dynamics, integrands — is one compiled call
and so are stages 2–4 with the update of a step (the compiled counterpart of
:func:`tagpipe.model.solve.integrate.rk4_step`, which steps the numpy reference here); the whole
step loop of a batch, with the controllers, the saved samples and the fault checks, is one
compiled call too (:mod:`tagpipe.model.solve.driven_steps`): Python works per batch, not per step.  Batches
run in ``workers`` processes; each is interpolated to its cores' part of the output grid where
it ran, and the output is assembled as batches arrive, so the memory is the output's plus a few
batches', independent of the record's length.

Controllers (:mod:`tagpipe.model.gait.control`): per stroke cycle of each row — when its ζ passes the
next integer — from the cycle means of speed and target speed, the path-angle error against the
mean target path angle and the turn against the target's change over the cycle; new corrections
blend in over ``blend_cycles`` of the current period.  While the bias gate is below 1/2 (a glide)
there is nothing to control: the accumulation window restarts at every step, the previous errors
are cleared (no proportional or derivative kick when swimming resumes) and the corrections are
held; a window shorter than 0.8 of the current period (the first, partial cycle after a glide)
only restarts the window.

Stitching (:mod:`tagpipe.model.solve.driven_output`): the output at time t comes from the row whose
core contains t (cubic interpolation of its samples; monotone PCHIP for the integrals);
cumulative integrals (works) are re-based at each core start and continued across seams.  Rows
whose state turns non-finite, runs beyond the physical bounds of
:mod:`tagpipe.model.solve.state_bounds` (finite but runaway) or whose speed exceeds
``max_speed_factor`` times the highest target are reset, marked invalid (their cores: NaN,
``valid`` False) and listed in the meta with the fault (``"non-finite"``, ``"runaway"``,
``"speed"``); nothing raises — a zero pivot in the compiled solve gives a NaN row, see
:mod:`tagpipe.model.solve.kernels`.
"""

from __future__ import annotations

import dataclasses
import gc
import logging
import time
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from tagpipe.model.errors import ModelInputError
from tagpipe.model.jit import kernel_array
from tagpipe.model.solve import driven_kernel, driven_steps
from tagpipe.model.solve import kernels
from tagpipe.model.solve import simulate as sim
from tagpipe.model.solve.driven_inputs import DrivenConfig, DrivenInputs
from tagpipe.model.solve.driven_kernel import _BD, _BF, _BS, _BT, _CF, _CT
from tagpipe.model.solve.driven_output import (DrivenResult, _heave, _interpolate_part,
                                         _Stitcher)
from tagpipe.model.solve.integrate import rk4_step
from tagpipe.model.gait.control import gains, initial_controller_state
from tagpipe.model.gait.law import BendingLaw
from tagpipe.model.gait.params import SteadyConfig
from tagpipe.model.gait.scheduled import ScheduledGait
from tagpipe.model.solve.state_bounds import runaway_rows
from tagpipe.model.solve.steady_start import SteadyStartTable, steady_start_table
from tagpipe.model.swimmer import SwimmerModel, evaluate

__all__ = ["DrivenConfig", "DrivenInputs", "DrivenResult", "SteadyStartTable", "steady_start_table",
           "driven_run", "core_length_s"]

log = logging.getLogger(__name__)



_AUX = 9   # positive work (3), thrust work, drag work, ∫U, ∫v (2), fluke loss


@dataclass(frozen=True)
class _StageLoads:
    """The loads of one stage the driven run keeps (the compiled stage's subset of Evaluation)."""

    joint_torque_Nm: np.ndarray
    fluke_force_N: np.ndarray
    body_force_N: np.ndarray
    com_velocity_mps: np.ndarray
    corrections: tuple = ()


def _rhs(model, lay, gait: ScheduledGait, t, y, packed=None):
    """State derivative and integrands of a stage; ``packed`` (:func:`driven_kernel.pack_gait` of
    ``gait``) selects the compiled stage, which evaluates the same equations in one call."""
    if packed is not None:
        dy, aux, th, rate, s, tau, ff, bf, vcm, corr = driven_kernel.driven_stage(
            kernels.kernel_data(model), packed, t, y, lay.n_hydro, _AUX)
        return dy, aux, _StageLoads(tau, ff, bf, vcm, (corr[:, 0], corr[:, 1])), th, rate, s
    th, rate, acc, s = gait.evaluate(t, with_schedules=True)
    ev = evaluate(model, y[:, lay.q_free], y[:, lay.qd_free], y[:, lay.hydro], th, rate, acc, s[:, 6])
    dy = np.empty_like(y)
    dy[:, lay.q_free] = y[:, lay.qd_free]
    dy[:, lay.qd_free] = ev.qdd_free
    dy[:, lay.hydro] = ev.fluke_state_derivative
    p = ev.joint_torque_Nm * rate
    dy[:, lay.work] = p
    vcm = ev.com_velocity_mps
    aux = np.empty((y.shape[0], _AUX))
    aux[:, 0:3] = np.maximum(p, 0.0)
    aux[:, 3] = np.einsum("bk,bk->b", ev.fluke_force_N, vcm)
    aux[:, 4] = -np.einsum("bk,bk->b", ev.body_force_N, vcm)
    aux[:, 5] = np.hypot(vcm[:, 0], vcm[:, 1])
    aux[:, 6:8] = vcm
    aux[:, 8] = -ev.fluke_power_W
    return dy, aux, ev, th, rate, s


def _extend(inputs: DrivenInputs, n_pre: int, n_post: int):
    """Schedules on a grid extended by n_pre / n_post samples: ζ linear, the rest held."""
    h = inputs.spacing_s
    n = inputs.time_s.size
    t = inputs.time_s[0] + h * np.arange(-n_pre, n + n_post)
    pad = lambda a: np.concatenate([np.repeat(a[:1], n_pre, 0), a, np.repeat(a[-1:], n_post, 0)])  # noqa
    z = inputs.cycle_fraction
    zeta = pad(z)
    zeta[:n_pre] = z[0] - (z[1] - z[0]) * np.arange(n_pre, 0, -1)
    zeta[n_pre + n:] = z[-1] + (z[-1] - z[-2]) * np.arange(1, n_post + 1)
    return t, {"zeta": zeta, "amp": pad(inputs.amplitude_scale), "bias": pad(inputs.bias_rad),
               "gate": pad(inputs.bias_gate), "freq": pad(inputs.frequency_hz),
               "speed": pad(inputs.target_speed_mps), "path": pad(inputs.target_path_angle_rad)}


def core_length_s(duration_s: float, config: DrivenConfig) -> float:
    """Core length [s] for a record of ``duration_s`` [s]: ``segment_s``, or shorter (down to
    ``min_segment_s``) where the record would not fill one batch of ``max_rows`` rows."""
    seg = float(config.segment_s)
    if config.min_segment_s < seg:
        seg = min(seg, max(float(config.min_segment_s), float(duration_s) / int(config.max_rows)))
    return seg


def _extended_schedules(inputs: DrivenInputs, n_pre: int, n_post: int, start_table, model, steady):
    """:func:`_extend` plus the feed-forward of the start table (amplitude and bias folded in)."""
    h = inputs.spacing_s
    t_ext, ext = _extend(inputs, n_pre, n_post)
    ext["c_ff"], ext["b_ff"] = np.zeros(t_ext.size), np.zeros(t_ext.size)
    if start_table is not None:
        # feed-forward: the controllers then correct residuals only, so a segment forgets its
        # start within the warm-up
        width = max(1, int(round(1.0 / h)))
        accel = uniform_filter1d(np.gradient(ext["speed"], h), width, mode="nearest")
        c_ff, b_ff = start_table.feed_forward(ext["speed"], accel, model.mass_kg)
        ext["c_ff"] = uniform_filter1d(c_ff, width, mode="nearest")
        ext["b_ff"] = uniform_filter1d(b_ff, width, mode="nearest")
        ext["amp"] = ext["amp"] * (1.0 + ext["c_ff"])
        ext["bias"] = ext["bias"] + (ext["gate"] * ext["b_ff"])[:, None] * np.asarray(steady.gait.bias_direction)
    return t_ext, ext


def _segment_start(t_ext, ext, t_nominal: float, t_core: float) -> float:
    """Where a row starts: on a cycle boundary at or before ``t_nominal`` while swimming.

    A nominal start inside a glide moves forward to the glide's end (the last knot before the
    gate rises) but not past the core start: a straight animal at the target speed is what a
    glide is, and starting earlier in the glide would let the model's speed decay away from the
    target speed at the start of the next bout (the target is the measured speed).
    """
    gate = ext["gate"]
    if np.interp(t_nominal, t_ext, gate) < 0.5:
        i = int(np.searchsorted(t_ext, t_nominal, side="right"))
        rising = np.flatnonzero(gate[i:] > 1e-9)
        t_end = t_ext[i + rising[0] - 1] if rising.size and rising[0] > 0 else np.inf
        return float(max(min(t_end, t_core), t_nominal))
    zeta = np.maximum.accumulate(ext["zeta"])
    z0 = float(np.interp(t_nominal, t_ext, zeta))
    target = np.floor(z0 + 1e-9)
    i = int(np.searchsorted(zeta, target, side="right")) - 1
    i = min(max(i, 0), zeta.size - 2)
    dz = zeta[i + 1] - zeta[i]
    frac = 0.0 if dz <= 0 else float(np.clip((target - zeta[i]) / dz, 0.0, 1.0))
    t_start = float(min(t_ext[i] + frac * (t_ext[i + 1] - t_ext[i]), t_nominal))
    # ζ stands still in a glide: a bout that resumes mid-cycle has its last cycle boundary before
    # the glide, possibly minutes earlier (the warm-up, and with it every row's step count, would
    # grow by the glide's length and outrun the extended schedules).  Start at the end of the
    # glide instead, straight, as a nominal start inside the glide does.
    k0 = int(np.searchsorted(t_ext, t_start, side="left"))
    k1 = int(np.searchsorted(t_ext, t_nominal, side="right"))
    gliding = np.flatnonzero(gate[k0:k1] < 0.5)
    if gliding.size:
        still = np.flatnonzero(gate[k0:k1] <= 1e-9)
        k = k0 + int(still[-1] if still.size else gliding[-1])
        t_start = float(min(t_ext[k], t_nominal))
    return t_start


def _time_step(model, inputs: DrivenInputs, steady: SteadyConfig, config: DrivenConfig) -> float:
    L = model.morphology.length_m
    v = np.unique(np.clip([inputs.target_speed_mps.min(), inputs.target_speed_mps.max()], 0.2 * L, None))
    probe = BendingLaw.for_speed(v / L, L, steady.gait)
    y0 = sim.initial_state(model, v.size, speed_mps=v)
    f_max = float(max(inputs.frequency_hz.max(), probe.frequency_hz.max()))
    return sim.choose_time_step(model, probe, y0, steps_per_cycle=config.steps_per_cycle,
                                safety=config.stability_safety,
                                max_step_s=1.0 / (f_max * config.steps_per_cycle))


def driven_run(model: SwimmerModel, inputs: DrivenInputs, steady: SteadyConfig,
               config: DrivenConfig | None = None, *, start_table: SteadyStartTable | None = None,
               output_time_s: np.ndarray | None = None, workers: int = 1) -> DrivenResult:
    """Run the model over the record (see the module docstring).

    Parameters
    ----------
    model : SwimmerModel
    inputs : DrivenInputs
    steady : SteadyConfig
        Bending-law parameters (Δθ_j, φ_j, d_j) and controller gains; the path target of its
        ``control`` group is replaced by the scheduled one.
    config : DrivenConfig, optional
    start_table : SteadyStartTable, optional
        Steady start states and corrections; without one every row starts straight at the target
        speed with zero corrections and a one-cycle amplitude ramp.
    output_time_s : ndarray, shape (m,), optional
        Output grid inside the record; default the input grid.
    workers : int
        Processes; the segments are dealt to at least this many batches (rows are independent,
        so the result does not depend on it).

    Returns
    -------
    DrivenResult
    """
    cfg = DrivenConfig() if config is None else config
    wall0 = time.perf_counter()
    t_in = inputs.time_s
    t_out = t_in if output_time_s is None else np.asarray(output_time_s, dtype=float)
    if t_out.ndim != 1 or t_out.size == 0 or t_out.min() < t_in[0] - 1e-9 or t_out.max() > t_in[-1] + 1e-9:
        raise ModelInputError("output times must lie inside the schedule grid",
                                    field="output_time_s")
    if np.any(np.diff(t_out) < 0):
        raise ModelInputError("output times must be sorted", field="output_time_s")
    h = inputs.spacing_s
    dt = _time_step(model, inputs, steady, cfg)
    duration = t_in[-1] - t_in[0]
    seg_len = core_length_s(duration, cfg)
    n_seg = max(1, int(np.ceil(duration / seg_len - 1e-9)))
    core = t_in[0] + seg_len * np.arange(n_seg + 1)
    core[-1] = max(core[-1], t_in[-1])
    period_max = 1.0 / float(inputs.frequency_hz.min())
    n_pre = int(np.ceil((cfg.warmup_s + 2 * period_max + 1.0) / h)) + 4
    n_post = int(np.ceil((seg_len + cfg.warmup_s + 2 * period_max + 1.0) / h)) + 4
    t_ext, ext = _extended_schedules(inputs, n_pre, n_post, start_table, model, steady)
    starts = np.array([_segment_start(t_ext, ext, c - cfg.warmup_s, c) for c in core[:-1]])
    # the first core starts at the record start; with the pre-roll its warm-up lies before it
    n_steps = int(np.ceil(float(np.max(core[1:] - starts)) / dt - 1e-9)) + 1
    # every row integrates n_steps: the latest start needs the schedules that far (plus the
    # knots _batch_gait adds); the extension beyond the record is held, so the starts stay
    short = int(np.ceil((float(starts.max()) + n_steps * dt - t_ext[-1]) / h)) + 12
    if short > 0:
        t_ext, ext = _extended_schedules(inputs, n_pre, n_post + short, start_table, model, steady)
    save_every = max(1, int(np.floor(1.0 / (cfg.save_rate_hz * dt) + 1e-9)))
    n_batches = max(int(np.ceil(n_seg / cfg.max_rows)), min(int(workers), n_seg))
    # each batch is interpolated to its cores' part of the output grid where it runs and placed
    # into the output as it arrives, so the memory holds the output and a few batches' output
    # ranges (not their integrator samples), whatever the record's length
    stitch = _Stitcher(core, t_out, n_seg)

    def output_window(rows):
        a, b = int(stitch.lo[rows].min()), int(stitch.hi[rows].max())
        return t_out[a:b], stitch.lo[rows] - a, stitch.hi[rows] - a

    jobs = [(model, steady, cfg, *_job_window(t_ext, ext, h, starts[rows], n_steps * dt), h,
             starts[rows], core[rows], core[rows + 1], dt, n_steps, save_every, start_table, rows,
             *output_window(rows))
            for rows in np.array_split(np.arange(n_seg), n_batches)]
    segments = []
    if workers > 1 and len(jobs) > 1:
        # this process runs batches too, from the front of the list, while workers − 1 processes
        # take them from the back: one process fewer to hold in memory
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        if kernels.kernel_enabled() and kernels.kernel_data(model) is not None:
            _warm_kernels(jobs[0])   # compiled (or loaded from numba's cache) once, before the fork
        n_pool = min(int(workers), len(jobs)) - 1
        pending = list(jobs)
        # the platform's default start method (fork on Linux): a fork server or spawn would
        # re-import the caller's __main__, i.e. re-run a script without a main guard.  Frozen,
        # the parent's objects are left alone by the workers' garbage collector, which would
        # otherwise copy every page it visits (copy-on-write) into each worker.
        gc.freeze()
        try:
            with ProcessPoolExecutor(max_workers=n_pool) as pool:
                running: set = set()
                while pending or running:
                    while pending and len(running) < n_pool:
                        running.add(pool.submit(_run_batch_job, pending.pop()))
                    if pending:
                        part, seg = _run_batch_job(pending.pop(0))
                        stitch.place(part)
                        segments.extend(seg)
                    done, running = wait(running, timeout=0 if pending else None,
                                         return_when=FIRST_COMPLETED)
                    for fut in done:
                        part, seg = fut.result()
                        stitch.place(part)
                        segments.extend(seg)
        finally:
            gc.unfreeze()
    else:
        for job in jobs:
            part, seg = _run_batch_job(job)
            stitch.place(part)
            segments.extend(seg)
    # a diverged row gets one retry at half the step (same save times); if it diverges again its
    # core stays invalid (NaN, flagged downstream) and the rest of the record is untouched
    failed = np.array(sorted(s["index"] for s in segments if not s["valid"]), dtype=int)
    if failed.size:
        dt2, n2 = 0.5 * dt, 2 * n_steps
        window = _job_window(t_ext, ext, h, starts[failed], n2 * dt2)
        part, again = _run_batch_job((model, steady, cfg, *window, h, starts[failed], core[failed],
                                      core[failed + 1], dt2, n2, 2 * save_every, start_table, failed,
                                      *output_window(failed)))
        stitch.place(part)
        for sg in again:
            sg["retried_dt_s"] = dt2
        segments = [sg for sg in segments if sg["index"] not in set(failed.tolist())] + again
        log.info("driven run: %d diverged segment(s) retried at dt %.5f s, %d recovered", failed.size,
                 dt2, sum(sg["valid"] for sg in again))
    segments.sort(key=lambda s: s["index"])
    result = stitch.result()
    invalid = [s["index"] for s in segments if not s["valid"]]
    wall = time.perf_counter() - wall0
    meta = {"method": "driven segments, fixed-step RK4", "dt_s": dt, "steps": n_steps,
            "save_every": save_every, "segment_s": seg_len, "warmup_s": cfg.warmup_s,
            "knot_spacing_s": h, "segments": segments, "invalid_segments": invalid,
            "retried_segments": failed.tolist(),
            "fluke_model": type(model.fluke).__name__, "start": "steady" if start_table else "straight",
            "wall_time_s": wall, "real_time_factor": duration / wall if wall > 0 else float("inf")}
    log.info("driven run: %d segments, dt %.4f s, %d steps, %.1f s wall (%.0f× real time)",
             n_seg, dt, n_steps, wall, meta["real_time_factor"])
    return dataclasses.replace(result, meta=meta)


def _job_window(t_ext, ext, h, starts, n_span_s):
    """The part of the extended schedules a batch of rows starting at ``starts`` integrates over
    [s] (so that a batch sent to a worker carries its own knots, not the record's), with the
    grid origin t_ext[0] and the window's offset, which keep the knot indices of
    :func:`_batch_gait` those of the whole grid."""
    i = np.floor((starts - t_ext[0]) / h + 1e-9).astype(int) - 3
    K = int(np.ceil(n_span_s / h)) + 8
    lo = max(0, int(i.min()) - 4)
    hi = min(t_ext.size, int(i.max()) + K + 4)
    return t_ext[lo:hi], {k: v[lo:hi] for k, v in ext.items()}, float(t_ext[0]), lo


def _warm_kernels(job) -> None:
    """Run one step of a batch ``job`` (the compiled loop is then compiled, or loaded from numba's
    cache, once: process pools inherit it)."""
    _run_batch(*job[:12], 1, 1, *job[14:16])


def _batch_gait(model, steady: SteadyConfig, t_ext, ext, h, starts, n_span_s, table,
                origin_s=None, offset=0):
    """Initial states, gait and controller state of the rows starting at ``starts``.

    ``t_ext``, ``ext`` may be a window of the extended schedules (:func:`_job_window`) whose
    first knot has index ``offset`` on the grid starting at ``origin_s``.
    """
    R = starts.size
    origin = float(t_ext[0]) if origin_s is None else origin_s
    i0 = np.floor((starts - origin) / h + 1e-9).astype(int) - 3 - int(offset)
    K = int(np.ceil(n_span_s / h)) + 8
    if i0.min() < 0 or i0.max() + K > t_ext.size:
        raise ModelInputError("internal: the extended schedule is too short", field="time_s")
    idx = i0[:, None] + np.arange(K)
    at = lambda key: np.interp(starts, t_ext, ext[key])  # noqa: E731
    v0, g0, swim = at("speed"), at("path"), at("gate") >= 0.5
    straight = sim.initial_state(model, R, speed_mps=v0, pitch_rad=g0)
    if table is not None:
        # the feed-forward carries c*(V), b*(V): the controllers start from zero residuals
        c0, b0 = np.zeros(R), np.zeros(R)
        y0 = np.where(swim[:, None], table.start_state(model, v0, g0), straight)
        ramp = np.zeros(R)
    else:
        c0, b0 = np.zeros(R), np.zeros(R)
        y0 = straight
        ramp = np.where(swim, 1.0 / at("freq"), 0.0)
    gp = steady.gait
    gait = ScheduledGait.from_samples(
        t_ext[i0], h, ext["zeta"][idx], ext["amp"][idx], ext["bias"][idx],
        amplitude_rad=gp.joint_amplitude_rad, phase_rad=gp.joint_phase_rad,
        bias_direction=gp.bias_direction, bias_gate=ext["gate"][idx], frequency_hz=ext["freq"][idx],
        amplitude_correction=c0, bias_correction_rad=b0, ramp_start_s=starts, ramp_s=ramp)
    return y0, gait, initial_controller_state(R, c0, b0), swim


def _run_batch_job(args):
    *run, t_win, lo, hi = args
    part, segments = _run_batch(*run)
    core_lo, core_hi = run[9], run[10]          # the rows' core starts and ends
    return _interpolate_part(part, core_lo, core_hi, t_win, lo, hi), segments


def _run_batch(model, steady, cfg, t_ext, ext, origin_s, offset, h, starts, core_lo, core_hi, dt,
               n_steps, save_every, table, seg_index):
    lay = sim.state_layout(model)
    R = starts.size
    y0, gait, ctrl0, swim0 = _batch_gait(model, steady, t_ext, ext, h, starts, n_steps * dt, table,
                                         origin_s, offset)
    c = steady.control
    g_p, g_u = cfg.path_gain_scale, cfg.speed_gain_scale
    # the controller law's gains and bounds, the path target (the scheduled one replaces it: 0
    # here), blend, speed limit, body length
    prm = np.concatenate([gains(c) * np.array([g_u, g_u, g_p, g_p, g_p, 1.0, 1.0]),
                          [0.0, c.blend_cycles, cfg.max_speed_factor * float(ext["speed"].max()),
                           model.morphology.length_m]])
    n_save = n_steps // save_every + 1
    nf = lay.n_free
    widths = {**driven_steps.SAVE_COLUMNS, "q": nf}
    saved = np.empty((R, n_save, sum(widths.values())))
    edges = np.cumsum([0, *widths.values()])
    save = {k: saved[:, :, a:b] for k, a, b in zip(widths, edges[:-1], edges[1:])}
    t_save = np.empty((R, n_save))
    y = np.ascontiguousarray(y0, dtype=float)
    y0 = y.copy()
    acc = np.zeros((R, _AUX))
    valid = np.ones(R, dtype=bool)
    failed = np.full(R, np.nan)
    fault = np.zeros(R, dtype=np.int64)
    updates = np.zeros(R, dtype=np.int64)
    fields, *packed_rest = driven_kernel.pack_gait(gait)
    ctrl = np.stack([ctrl0.amplitude_correction, ctrl0.bias_correction_rad, ctrl0.speed_error,
                     ctrl0.path_error_rad, ctrl0.turn_rad], axis=1)
    # controller window: start time, pitch, ∫V dt, ∫γ dt, target path at its start, next cycle
    win = np.stack([starts, y[:, 2], np.zeros(R), np.zeros(R), np.interp(starts, t_ext, ext["path"]),
                    np.floor(gait.cycle_fraction(starts) + 1e-6) + 1.0], axis=1)
    w_acc = acc.copy()
    ff_c, ff_b = (kernel_array(ext[k]) for k in ("c_ff", "b_ff"))
    if kernels.kernel_enabled() and kernels.kernel_data(model) is not None:
        # the whole step loop in one compiled call (the same arithmetic as the loop below)
        j = driven_steps.run_steps(
            kernels.kernel_struct(kernels.kernel_data(model)), fields, *packed_rest,
            kernel_array(starts),
            float(dt), int(n_steps), int(save_every), y, y0, int(lay.n_hydro), int(nf),
            kernel_array(t_ext), kernel_array(ext["speed"]),
            kernel_array(ext["path"]), ff_c, ff_b, ctrl, win, w_acc, prm, acc,
            updates, failed, fault, valid, t_save, saved)
    else:
        j = _reference_steps(model, lay, gait, fields, starts, dt, n_steps, save_every, y, y0, t_ext,
                             ext, ctrl, win, w_acc, prm, acc, updates, failed, fault, valid, t_save,
                             save)
    fault = np.array(driven_steps.FAULTS, dtype=object)[fault]
    # a row that diverged only after its core ends keeps its core; samples from the failure on
    # are dropped so that they cannot reach the output interpolation
    late = ~valid & (failed >= core_hi + 2 * dt)
    valid |= late
    j_keep = np.full(R, j)
    for r in np.flatnonzero(~np.isnan(failed)):
        j_keep[r] = max(4, int(np.searchsorted(t_save[r, :j], failed[r] - dt)))
    _heave(model, save, t_save)
    segments = []
    for r in range(R):
        segments.append({"index": int(seg_index[r]), "start_s": float(starts[r]),
                         "core_start_s": float(core_lo[r]), "core_end_s": float(core_hi[r]),
                         "start": "steady" if (table is not None and swim0[r]) else "straight",
                         "valid": bool(valid[r]),
                         "failed_at_s": None if np.isnan(failed[r]) else float(failed[r]),
                         "fault": fault[r],
                         "controller_updates": int(updates[r])})
    return ({"t": t_save[:, :j], "save": {k: v[:, :j] for k, v in save.items()}, "valid": valid,
             "rows": np.asarray(seg_index), "keep": j_keep}, segments)


def _reference_steps(model, lay, gait, fields, starts, dt, n_steps, save_every, y, y0, t_ext, ext,
                     ctrl, win, w_acc, prm, acc, updates, failed, fault, valid, t_save, save):
    """The step loop of :func:`tagpipe.model.solve.driven_steps.run_steps` with the numpy stages
    and :func:`~tagpipe.model.integrate.rk4_step` (the reference); arrays updated in place."""
    R, n_state = y.shape
    bad = np.zeros(R, dtype=bool)

    def stage(t, yy):
        fin = np.all(np.isfinite(yy), axis=1)
        if not fin.all():
            bad[~fin] = True
            yy = np.where(fin[:, None], yy, y0)
        # a diverging row overflows before it is caught; that is handled, not a warning
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return _rhs(model, lay, gait, t, yy)

    def with_integrands(t, ya):
        # the run's integrals ride along as extra states (their rates do not feed back)
        dy, aux, *_ = stage(t, ya[:, :n_state])
        return np.concatenate([dy, aux], axis=1)

    j = 0
    for i in range(n_steps + 1):
        t = starts + i * dt
        k1, a1, ev, th, rate, s = stage(t, y)
        c_in, b_in = gait.corrections_at(t)
        n_up = updates.sum()
        driven_steps.bookkeep(t, y[:, 2].copy(), acc, np.ascontiguousarray(s), np.interp(t, t_ext, ext["speed"]),
                              np.interp(t, t_ext, ext["path"]), float(dt), fields, ctrl, win, w_acc,
                              prm, updates)
        if updates.sum() != n_up:
            f = fields.T
            gait = gait._replace(correction_from=f[_CF].copy(), correction_to=f[_CT].copy(),
                                 bias_from_rad=f[_BF].copy(), bias_to_rad=f[_BT].copy(),
                                 blend_start_s=f[_BS].copy(), blend_s=f[_BD].copy())
        if i % save_every == 0:
            # report the corrections in force: feed-forward and feedback combined
            c = (1.0 + np.interp(t, t_ext, ext["c_ff"])) * (1.0 + c_in) - 1.0
            b = b_in + np.interp(t, t_ext, ext["b_ff"])
            t_save[:, j] = t
            for key, val in (("theta", th), ("rate", rate), ("tau", ev.joint_torque_Nm),
                             ("theta_f", y[:, 3:4]), ("ff", ev.fluke_force_N), ("bf", ev.body_force_N),
                             ("vcm", ev.com_velocity_mps), ("pitch", y[:, 2:3]), ("c", c[:, None]),
                             ("b", b[:, None]), ("zeta", s[:, 0:1]), ("heave", 0.0),
                             ("work", y[:, lay.work]), ("pos_work", acc[:, 0:3]),
                             ("thrust_work", acc[:, 3:4]), ("drag_work", acc[:, 4:5]),
                             ("fluke_loss", acc[:, 8:9]), ("q", y[:, lay.q_free])):
                save[key][:, j] = val
            j += 1
        if i == n_steps:
            break
        with np.errstate(over="ignore", invalid="ignore"):
            ya = rk4_step(with_integrands, t, np.concatenate([y, acc], axis=1), dt,
                          k1=np.concatenate([k1, a1], axis=1))
        y[:], acc[:] = ya[:, :n_state], ya[:, n_state:]
        nonfinite = bad | ~np.all(np.isfinite(y), axis=1) | ~np.all(np.isfinite(acc), axis=1)
        runaway = runaway_rows(y, lay, prm[10])
        bad |= nonfinite | runaway | (a1[:, 5] > prm[9])
        if bad.any():
            newly = bad & valid
            failed[newly] = t[newly]
            fault[newly] = np.where(nonfinite, 1, np.where(runaway, 2, 3))[newly]
            valid &= ~bad
            y[bad] = y0[bad]
            acc[bad] = 0.0
            bad[:] = False
    return j
