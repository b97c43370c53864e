"""State layout, right-hand side, integrators and batch simulation.

State layout (the one place it is defined; :class:`StateLayout`), per batch row, ``y`` of shape
(B, n), with N_η plate modes, N_Γ lifting-line stations and n_f = 4 + N_η free coordinates::

    y[:, 0:n_f]             q_f  = [x, z, φ, θ_F, η_1..η_Nη]     [m, m, rad, rad, m…]
    y[:, n_f:2n_f]          q̇_f  = [ẋ, ż, φ̇, θ̇_F, η̇_1..η̇_Nη]    [m/s, m/s, rad/s, rad/s, m/s…]
    y[:, 2n_f:2n_f+n_h]     fluke hydrodynamic states (n_h = 5 N_Γ for ``"ullt"``):
                              G_1..G_NΓ      circulation harmonics (V⊥ A_n, n = 1, 3, …) [m/s]
                              x1, x2         two Wagner deficiency states per station [-]
                              α′, f″         dynamic-stall lagged angle [rad] and separation [-]
    y[:, 2n_f+n_h:+3]       joint work W_1..W_3 = ∫ τ_j θ̇_j dt  [J] (diagnostic integrals)

n = 2 n_f + n_h + 3: 11 for the quasi-steady fluke (N_η = n_h = 0); 40 for the default ULLT fluke
(N_η = 2, N_Γ = 5: 12 mechanical + 25 hydrodynamic + 3 work integrals).  (x, z) is the torso CoM,
φ the torso pitch, θ_F the ball-vertebra deflection, η_i the blade modes (see
:mod:`tagpipe.model.body.multibody`).  The prescribed joints θ1..θ3 are not states: they come
analytically from the gait.  Controller states (steady-swimming work) will extend this layout here.

Every right-hand side takes (B, n) and returns (B, n).  Integrators: fixed-step classical RK4
(:func:`integrate_rk4`, the model's one integrator :mod:`tagpipe.model.solve.integrate`, step from
the fastest linearised mode by :func:`choose_time_step`) and an
adaptive reference (:func:`integrate_reference`, ``scipy.integrate.solve_ivp``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from tagpipe.model.errors import ModelConfigError
from tagpipe.model.solve import driven_kernel
from tagpipe.model.solve import kernels
from tagpipe.model.solve.integrate import integrate_fixed_step
from tagpipe.model.gait.sinusoidal import SinusoidalGait
from tagpipe.model.gait.law import BendingLaw
from tagpipe.model.swimmer import Evaluation, SwimmerModel, evaluate

__all__ = ["StateLayout", "state_layout", "initial_state", "rhs", "diagnostics", "choose_time_step",
           "integrate_rk4", "integrate_reference", "SimulationResult", "simulate"]


@dataclass(frozen=True)
class StateLayout:
    """Where each quantity sits in a state row (see the module docstring).

    Attributes
    ----------
    n_hydro : int
        Number of fluke hydrodynamic states n_h.
    n_modes : int
        Number of blade plate modes N_η.
    hydro_names : tuple of str, optional
        Names of the hydrodynamic states (default ``fluke_state_i``).
    """

    n_hydro: int
    n_modes: int = 0
    hydro_names: tuple = ()
    q_free: slice = field(init=False)
    qd_free: slice = field(init=False)
    modes: slice = field(init=False)
    mode_rates: slice = field(init=False)
    hydro: slice = field(init=False)
    work: slice = field(init=False)
    size: int = field(init=False)

    def __post_init__(self):
        nh, nm = int(self.n_hydro), int(self.n_modes)
        nf = 4 + nm
        object.__setattr__(self, "q_free", slice(0, nf))
        object.__setattr__(self, "qd_free", slice(nf, 2 * nf))
        object.__setattr__(self, "modes", slice(4, nf))
        object.__setattr__(self, "mode_rates", slice(nf + 4, 2 * nf))
        object.__setattr__(self, "hydro", slice(2 * nf, 2 * nf + nh))
        object.__setattr__(self, "work", slice(2 * nf + nh, 2 * nf + nh + 3))
        object.__setattr__(self, "size", 2 * nf + nh + 3)

    @property
    def n_free(self) -> int:
        """Free coordinates 4 + N_η."""
        return 4 + int(self.n_modes)

    @property
    def dynamic(self) -> slice:
        """The states that feed back into the dynamics (everything but the work integrals)."""
        return slice(0, self.work.start)

    def names(self) -> list[str]:
        """Names of the state components, in order."""
        modes = [f"mode{i + 1}_m" for i in range(self.n_modes)]
        rates = [f"mode{i + 1}_rate_mps" for i in range(self.n_modes)]
        hydro = list(self.hydro_names) or [f"fluke_state_{i}" for i in range(self.n_hydro)]
        return (["x_m", "z_m", "pitch_rad", "fluke_angle_rad"] + modes
                + ["vx_mps", "vz_mps", "pitch_rate_rad_s", "fluke_rate_rad_s"] + rates
                + hydro + ["joint1_work_J", "joint2_work_J", "joint3_work_J"])

    def describe(self) -> str:
        """A printable table of the layout (blocks, index ranges, counts)."""
        blocks = [("q_f", self.q_free), ("q̇_f", self.qd_free), ("fluke hydrodynamic", self.hydro),
                  ("joint work", self.work)]
        names = self.names()
        lines = [f"state vector: {self.size} per row (N_η = {self.n_modes}, n_h = {self.n_hydro})"]
        for label, sl in blocks:
            if sl.stop > sl.start:
                lines.append(f"  [{sl.start:3d}:{sl.stop:3d}] {label:20s} {sl.stop - sl.start:3d}  "
                             f"{names[sl.start]} … {names[sl.stop - 1]}")
        return "\n".join(lines)


def state_layout(model: SwimmerModel) -> StateLayout:
    """The layout for a model (its fluke model decides n_h, its chain N_η; cached on the model,
    since the right-hand side asks for it at every call)."""
    lay = model.__dict__.get("_state_layout")
    if lay is None:
        names = tuple(model.fluke.state_names()) if hasattr(model.fluke, "state_names") else ()
        lay = StateLayout(model.fluke.n_states, model.n_modes, names)
        object.__setattr__(model, "_state_layout", lay)
    return lay


def initial_state(model: SwimmerModel, batch: int, *, speed_mps=0.0, pitch_rad=0.0,
                  z_m=0.0) -> np.ndarray:
    """A straight animal moving forward along its axis (B, n).

    Parameters
    ----------
    speed_mps, pitch_rad, z_m : float or ndarray, shape (B,)
        Initial speed along the torso axis [m/s], torso pitch [rad], depth of the torso CoM [m].
    """
    lay = state_layout(model)
    y = np.zeros((batch, lay.size))
    th = np.broadcast_to(np.asarray(pitch_rad, dtype=float), (batch,))
    u = np.broadcast_to(np.asarray(speed_mps, dtype=float), (batch,))
    nf = lay.n_free
    y[:, 1] = z_m
    y[:, 2] = th
    y[:, nf] = u * np.cos(th)
    y[:, nf + 1] = -u * np.sin(th)
    y[:, lay.hydro] = model.fluke.initial_states(batch)
    return y


def _evaluate(model: SwimmerModel, gait: SinusoidalGait, t, y: np.ndarray,
              keep_matrices: bool = False) -> tuple[Evaluation, np.ndarray]:
    lay = state_layout(model)
    th, rate, acc = gait.evaluate(t)
    ev = evaluate(model, y[:, lay.q_free], y[:, lay.qd_free], y[:, lay.hydro], th, rate, acc,
                  gait.frequency_hz, keep_matrices=keep_matrices)
    return ev, rate


_LAW_PACK: tuple = (None, None)     # the last BendingLaw and its packed fields (one tuple, so
                                     # that concurrent threads never see a mismatched pair)


def rhs(model: SwimmerModel, gait: SinusoidalGait, t, y: np.ndarray) -> np.ndarray:
    """dy/dt (B, n) for states y (B, n) at time t [s] (scalar or (B,)).

    With a :class:`~tagpipe.model.gait.law.BendingLaw` gait and the compiled kernel available
    (:mod:`tagpipe.model.solve.kernels`) the gait and the dynamics are evaluated in one compiled call
    (the same equations; the numpy path is the reference).
    """
    global _LAW_PACK
    lay = state_layout(model)
    if type(gait) is BendingLaw and kernels.kernel_enabled():
        kd = kernels.kernel_data(model)
        if kd is not None:
            law, packed = _LAW_PACK
            if law is not gait:
                packed = driven_kernel.pack_law(gait)
                _LAW_PACK = (gait, packed)
            return driven_kernel.law_stage(kd, packed, t, y, lay.n_hydro)
    ev, rate = _evaluate(model, gait, t, y)
    dy = np.empty_like(y)
    dy[:, lay.q_free] = y[:, lay.qd_free]
    dy[:, lay.qd_free] = ev.qdd_free
    dy[:, lay.hydro] = ev.fluke_state_derivative
    dy[:, lay.work] = ev.joint_torque_Nm * rate
    return dy


def diagnostics(model: SwimmerModel, gait: SinusoidalGait, t, y: np.ndarray,
                keep_matrices: bool = False) -> Evaluation:
    """The full :class:`~tagpipe.model.swimmer.Evaluation` at states y (B, n), time t [s]."""
    return _evaluate(model, gait, t, y, keep_matrices)[0]


def choose_time_step(model: SwimmerModel, gait: SinusoidalGait, y0: np.ndarray, *,
                     steps_per_cycle: int = 200, safety: float = 0.4,
                     max_step_s: float = 0.01) -> float:
    """RK4 step [s] from the fastest mode of the linearised dynamics at (t = 0, y0).

    dt = min(1/(f_max · steps_per_cycle), safety · 2.78 / max|λ|, max_step_s), with λ the eigenvalues
    of a finite-difference Jacobian of the dynamic states (2.78 bounds RK4's real-axis stability).
    """
    lay = state_layout(model)
    dyn = lay.dynamic
    nd = dyn.stop
    B = y0.shape[0]
    # the prescribed joints do not depend on the state: the gait once, then the base state and
    # its nd perturbations as one batch of the right-hand side (row k·B + b: state k − 1 of row b)
    th, rate, acc = (np.tile(a, (nd + 1, 1)) for a in gait.evaluate(0.0))
    eps = 1e-6 * np.maximum(1.0, np.max(np.abs(y0[:, :nd]), axis=0))
    ys = np.repeat(y0[None], nd + 1, axis=0)
    ys[1 + np.arange(nd), :, np.arange(nd)] += eps[:, None]
    ys = ys.reshape((nd + 1) * B, -1)
    ev = evaluate(model, ys[:, lay.q_free], ys[:, lay.qd_free], ys[:, lay.hydro], th, rate, acc,
                  np.tile(np.broadcast_to(gait.frequency_hz, (B,)), nd + 1))
    dy = np.concatenate([ys[:, lay.qd_free], ev.qdd_free, ev.fluke_state_derivative], axis=1)
    dy = dy.reshape(nd + 1, B, -1)[:, :, :nd]
    jac = np.moveaxis((dy[1:] - dy[0]) / eps[:, None, None], 0, -1)
    lam = np.max(np.abs(np.linalg.eigvals(jac)))
    f_max = float(np.max(gait.frequency_hz)) if gait.batch else 0.0
    candidates = [max_step_s]
    if f_max > 0:
        candidates.append(1.0 / (f_max * steps_per_cycle))
    if np.isfinite(lam) and lam > 0:
        candidates.append(safety * 2.78 / lam)
    return float(min(candidates))


def integrate_rk4(model: SwimmerModel, gait: SinusoidalGait, y0: np.ndarray, duration_s: float,
                  dt_s: float, save_every: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Fixed-step classical RK4 on the whole batch, one clock for all rows.

    The model's integrator (:func:`tagpipe.model.solve.integrate.integrate_fixed_step`) on
    :func:`rhs`.

    Parameters
    ----------
    duration_s, dt_s : float
        Simulated time and the step [s] (shortened so that whole steps end on ``duration_s``).
    save_every : int
        Keep every ``save_every``-th step.

    Returns
    -------
    time_s : ndarray, shape (T,)
    states : ndarray, shape (B, T, n)
    """
    n_steps = int(np.ceil(duration_s / dt_s - 1e-9))
    dt = duration_s / n_steps if n_steps else 0.0
    return integrate_fixed_step(lambda t, s: rhs(model, gait, t, s), y0, 0.0, dt, n_steps,
                                save_every=save_every)


def integrate_reference(model: SwimmerModel, gait: SinusoidalGait, y0: np.ndarray,
                        duration_s: float, t_eval: np.ndarray, *, rtol: float = 1e-8,
                        atol: float = 1e-10, method: str = "DOP853") -> tuple[np.ndarray, np.ndarray]:
    """Adaptive reference with ``scipy.integrate.solve_ivp`` on the flattened batch.

    Returns
    -------
    time_s : ndarray, shape (T,)
    states : ndarray, shape (B, T, n)
    """
    B, n = y0.shape

    def fun(t, yflat):
        return rhs(model, gait, t, yflat.reshape(B, n)).ravel()

    sol = solve_ivp(fun, (0.0, duration_s), np.asarray(y0, float).ravel(), method=method,
                    t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    return sol.t, sol.y.reshape(B, n, -1).transpose(0, 2, 1)


@dataclass(frozen=True)
class SimulationResult:
    """Time series of a batch run; arrays have shape (B, T, ...) unless stated.

    Attributes
    ----------
    time_s : ndarray, shape (T,)
        Time [s].
    state : ndarray, shape (B, T, n)
        States in :class:`StateLayout` order.
    layout : StateLayout
    dt_s : float
        Integrator step (0 for the adaptive reference) [s].
    x_m, z_m : ndarray, shape (B, T)
        Torso CoM position, forward and down [m].
    pitch_rad : ndarray, shape (B, T)
        Torso pitch, + nose up [rad].
    fluke_angle_rad : ndarray, shape (B, T)
        Ball-vertebra deflection θ_F, + ventral [rad].
    com_velocity_mps : ndarray, shape (B, T, 2)
        Centre-of-mass velocity (x, z) [m/s].
    speed_mps : ndarray, shape (B, T)
        Centre-of-mass speed [m/s].
    joint_angle_rad, joint_rate_rad_s : ndarray, shape (B, T, 3)
        Prescribed θ1..3 [rad] and rates [rad/s].
    joint_torque_Nm : ndarray, shape (B, T, 3)
        τ1..3 [N m].
    joint_power_W : ndarray, shape (B, T, 3)
        P_j = τ_j θ̇_j [W].
    joint_work_J : ndarray, shape (B, T, 3)
        ∫ P_j dt from t = 0, integrated with the states [J].
    fluke_force_N : ndarray, shape (B, T, 2)
        Fluke hydrodynamic force (x, z), without added-mass reaction [N].
    thrust_N : ndarray, shape (B, T)
        Fluke force along the CoM velocity direction [N].
    drag_N : ndarray, shape (B, T)
        Minus the body + fin force along the CoM velocity direction [N].
    fluke_angle_of_attack_rad : ndarray, shape (B, T)
        [rad].
    fluke_mode_m : ndarray, shape (B, T, N_η)
        Blade plate-mode coordinates η (largest ventral deflection of each mode) [m].
    """

    time_s: np.ndarray
    state: np.ndarray
    layout: StateLayout
    dt_s: float
    x_m: np.ndarray
    z_m: np.ndarray
    pitch_rad: np.ndarray
    fluke_angle_rad: np.ndarray
    com_velocity_mps: np.ndarray
    speed_mps: np.ndarray
    joint_angle_rad: np.ndarray
    joint_rate_rad_s: np.ndarray
    joint_torque_Nm: np.ndarray
    joint_power_W: np.ndarray
    joint_work_J: np.ndarray
    fluke_force_N: np.ndarray
    thrust_N: np.ndarray
    drag_N: np.ndarray
    fluke_angle_of_attack_rad: np.ndarray
    fluke_mode_m: np.ndarray

    def take(self, index) -> "SimulationResult":
        """The result of a subset of the batch rows."""
        kw = {}
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            kw[name] = v[index] if name not in ("time_s", "layout", "dt_s") else v
        return SimulationResult(**kw)


def _series(model, gait, time_s, states, dt_s, chunk_rows: int = 4096) -> SimulationResult:
    lay = state_layout(model)
    B, T, n = states.shape
    flat = states.reshape(B * T, n)
    tt = np.tile(time_s, B)
    g_rep = gait.repeat(T)
    tau = np.empty((B * T, 3))
    ff = np.empty((B * T, 2))
    bf = np.empty((B * T, 2))
    vcm = np.empty((B * T, 2))
    aoa = np.empty(B * T)
    th = np.empty((B * T, 3))
    rate = np.empty((B * T, 3))
    for a in range(0, B * T, chunk_rows):
        sl = slice(a, min(a + chunk_rows, B * T))
        gsub = g_rep.take(sl)
        ev = diagnostics(model, gsub, tt[sl], flat[sl])
        tau[sl], ff[sl], bf[sl], vcm[sl] = ev.joint_torque_Nm, ev.fluke_force_N, ev.body_force_N, ev.com_velocity_mps
        aoa[sl] = ev.fluke_angle_of_attack_rad
        th[sl], rate[sl], _ = gsub.evaluate(tt[sl])
    speed = np.hypot(vcm[:, 0], vcm[:, 1])
    safe = np.where(speed > 0, speed, 1.0)
    uhat = np.where(speed[:, None] > 0, vcm / safe[:, None], np.array([1.0, 0.0]))
    thrust = np.einsum("bk,bk->b", ff, uhat)
    drag = -np.einsum("bk,bk->b", bf, uhat)
    r = lambda a: a.reshape((B, T) + a.shape[1:])  # noqa: E731
    return SimulationResult(
        time_s=time_s, state=states, layout=lay, dt_s=dt_s, x_m=states[..., 0], z_m=states[..., 1],
        pitch_rad=states[..., 2], fluke_angle_rad=states[..., 3], com_velocity_mps=r(vcm),
        speed_mps=r(speed), joint_angle_rad=r(th), joint_rate_rad_s=r(rate),
        joint_torque_Nm=r(tau), joint_power_W=r(tau * rate), joint_work_J=states[..., lay.work],
        fluke_force_N=r(ff), thrust_N=r(thrust), drag_N=r(drag), fluke_angle_of_attack_rad=r(aoa),
        fluke_mode_m=states[..., lay.modes])


def simulate(model: SwimmerModel, gait: SinusoidalGait, duration_s: float, *,
             initial: np.ndarray | None = None, initial_speed_mps=0.0, dt_s: float | None = None,
             output_dt_s: float | None = None, method: str = "rk4", rtol: float = 1e-8,
             atol: float = 1e-10) -> SimulationResult:
    """Simulate B segments with prescribed joint trajectories.

    Parameters
    ----------
    model : SwimmerModel
    gait : SinusoidalGait
        B rows of prescribed joint motion.
    duration_s : float
        Simulated time [s].
    initial : ndarray, shape (B, n), optional
        Initial states; default :func:`initial_state` with ``initial_speed_mps``.
    initial_speed_mps : float or ndarray, shape (B,)
        Initial forward speed [m/s] when ``initial`` is not given.
    dt_s : float, optional
        RK4 step [s]; default :func:`choose_time_step`.
    output_dt_s : float, optional
        Output interval [s] (a multiple of the step for RK4); default every step.
    method : {"rk4", "solve_ivp"}
        Fixed-step RK4 or the adaptive reference (DOP853 with ``rtol``, ``atol``).

    Returns
    -------
    SimulationResult
    """
    if not np.isfinite(duration_s) or duration_s <= 0:
        raise ModelConfigError(f"must be > 0, got {duration_s!r}", field="duration_s")
    B = gait.batch
    y0 = initial_state(model, B, speed_mps=initial_speed_mps) if initial is None else np.asarray(initial, float)
    lay = state_layout(model)
    if y0.shape != (B, lay.size):
        raise ModelConfigError(f"initial state must have shape ({B}, {lay.size}), got {y0.shape}",
                          field="initial")
    if method == "rk4":
        dt = choose_time_step(model, gait, y0) if dt_s is None else float(dt_s)
        if not np.isfinite(dt) or dt <= 0:
            raise ModelConfigError(f"must be > 0, got {dt_s!r}", field="dt_s")
        n_steps = int(np.ceil(duration_s / dt - 1e-9))
        dt = duration_s / n_steps
        every = 1 if output_dt_s is None else max(1, int(round(output_dt_s / dt)))
        t, ys = integrate_rk4(model, gait, y0, duration_s, dt, every)
    elif method == "solve_ivp":
        dt = 0.0
        out_dt = output_dt_s or min(0.01, 1.0 / (50 * max(float(np.max(gait.frequency_hz)), 1e-9)))
        t_eval = np.linspace(0.0, duration_s, int(round(duration_s / out_dt)) + 1)
        t, ys = integrate_reference(model, gait, y0, duration_s, t_eval, rtol=rtol, atol=atol)
    else:
        raise ModelConfigError(f"unknown method {method!r} (rk4, solve_ivp)", field="method")
    return _series(model, gait, t, ys, dt)
