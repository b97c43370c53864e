"""Stroke-synchronous (per-cycle) feedback controllers of the bending law.

Why discrete and per cycle: a continuous controller would need its integrator states in the
simulator's state vector (:mod:`tagpipe.model.solve.simulate`), and the quantities it must hold — the mean
speed and the mean swim-path angle — are only defined over a whole stroke; inside a cycle the speed
and the path direction oscillate at the stroke frequency by design.  So the steady-state search
simulates one stroke cycle at a time with the state carried over and, after each cycle k, updates

* the relative amplitude correction c from the relative speed error e_k = Ū_k / V_ss − 1,
* the caudal-peduncle bias correction b from the path-angle error ε_k = γ̄_k − γ_target and the
  turn of the cycle ρ_k = φ(t_{k+1}) − φ(t_k) (torso pitch change over the cycle),

with PI (speed) and PID (path) laws in velocity (incremental) form:

    c_{k+1} = c_k − (1 + c_k) [K_P^U (e_k − e_{k−1}) + K_I^U e_k],
    b_{k+1} = b_k + K_P^γ (ε_k − ε_{k−1}) + K_I^γ ε_k + K_D^γ (ρ_k − ρ_{k−1}),

clipped to ±``max_amplitude_correction`` and ±``max_bias_correction_rad`` (the incremental form
cannot wind up).  The amplitude increments are relative to the amplitude in force, (1 + c_k): the
thrust grows roughly with the square of the amplitude, so relative increments keep the loop gain
the same however far the controller has to move from the baseline law.  The bending law blends
to the new values over ``blend_cycles`` at the start of the next cycle.  Signs: more amplitude gives more thrust, so a positive speed error lowers c; a
positive bias turns the posterior peduncle and fluke tail-down (nose-up fluke incidence), whose lift
pitches the animal nose-down, so a climbing path (ε > 0) raises b.

Why a derivative term on the path: the bias does not set the path angle but a pitching moment, i.e.
a *turn rate*; the path angle integrates it.  Identified on the model (bias steps of 0.5° at 0.5, 1.4
and 2.3 L/s) the turn per cycle follows a bias change like a first-order lag,
ρ_{k+1} = a ρ_k − (1 − a) β (b_k − b*), with a ≈ 0.25–0.55 per cycle and β ≈ 1.1–2.5 rad of turn per
cycle per rad of bias, and γ_{k+1} = γ_k + (ρ_k + ρ_{k+1})/2.  A PI law on γ alone cannot damp that
integrator-plus-lag robustly; feeding back the measured turn ρ can.  The speed plant is
e_{k+1} − e_k ≈ ε_U (k_c (c − c*) − k_U e_k) with ε_U = D/(m U f) ≈ 0.03 per cycle at every speed
(the speed time constant is ≈ 10–30 cycles), k_c ≈ 2, k_U ≈ 3.  The gains (``[control]`` in
``gait_tursiops.toml``) were first chosen to damp these linear models over β ∈ [0.8, 3.2],
a ∈ [0.25, 0.55], ε_U ∈ [0.015, 0.06], k_c ∈ [1.5, 3], k_U ∈ [2, 5] (tests/test_steady_control.py),
then refined on the model itself, where the two loops couple (an amplitude change also changes the
pitching moment): the set with the fewest cycles to the periodicity criterion at 0.5, 0.8, 1.4 and
2.3 L/s among those tried.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tagpipe.model.gait.params import ControlParams
from tagpipe.model.jit import kernel

__all__ = ["ControllerState", "initial_controller_state", "update_controllers", "controller_law",
           "gains"]


@dataclass(frozen=True)
class ControllerState:
    """Corrections and previous errors of B controller pairs.

    Attributes
    ----------
    amplitude_correction : ndarray, shape (B,)
        c, relative to the baseline amplitudes [-].
    bias_correction_rad : ndarray, shape (B,)
        b, added to the baseline bias along the law's bias direction [rad].
    speed_error : ndarray, shape (B,)
        e of the last cycle (NaN before the first update) [-].
    path_error_rad : ndarray, shape (B,)
        ε of the last cycle (NaN before the first update) [rad].
    turn_rad : ndarray, shape (B,)
        ρ of the last cycle (NaN before the first update) [rad].
    """

    amplitude_correction: np.ndarray
    bias_correction_rad: np.ndarray
    speed_error: np.ndarray
    path_error_rad: np.ndarray
    turn_rad: np.ndarray

    def take(self, index) -> "ControllerState":
        """The state of a subset of the rows."""
        return ControllerState(*(getattr(self, f)[index] for f in self.__dataclass_fields__))


def initial_controller_state(batch: int, amplitude_correction=0.0,
                             bias_correction_rad=0.0) -> ControllerState:
    """Controllers before the first cycle, starting from the given corrections (scalars or (B,))."""
    c = np.broadcast_to(np.asarray(amplitude_correction, dtype=float), (batch,)).copy()
    b = np.broadcast_to(np.asarray(bias_correction_rad, dtype=float), (batch,)).copy()
    return ControllerState(c, b, np.full(batch, np.nan), np.full(batch, np.nan), np.full(batch, np.nan))


@kernel(inline=True)
def controller_law(c, b, e_prev, eps_prev, rho_prev, e, eps, rho, gains):
    """One update of both laws for one row (the module docstring's equations; the one
    implementation, also run inside the driven run's compiled step loop).

    ``c`` [-], ``b`` [rad]: corrections in force; ``e_prev``, ``eps_prev``, ``rho_prev``: the last
    cycle's errors (NaN: none, so no proportional or derivative kick); ``e`` [-], ``eps``,
    ``rho`` [rad]: this cycle's; ``gains`` (:func:`gains`).  Returns the new (c, b).
    """
    de = 0.0 if np.isnan(e_prev) else e - e_prev
    deps = 0.0 if np.isnan(eps_prev) else eps - eps_prev
    drho = 0.0 if np.isnan(rho_prev) else rho - rho_prev
    c_new = c - (1.0 + c) * (gains[0] * de + gains[1] * e)
    b_new = b + gains[2] * deps + gains[3] * eps + gains[4] * drho
    return min(max(c_new, -gains[5]), gains[5]), min(max(b_new, -gains[6]), gains[6])


def gains(params: ControlParams) -> np.ndarray:
    """(K_P^U, K_I^U, K_P^γ, K_I^γ, K_D^γ, max |c|, max |b| [rad]) of :func:`controller_law`."""
    return np.array([params.speed_proportional_gain, params.speed_integral_gain,
                     params.path_proportional_gain, params.path_integral_gain,
                     params.path_derivative_gain, params.max_amplitude_correction,
                     params.max_bias_correction_rad], dtype=float)


@kernel(inline=False)
def _update_rows(c, b, e_prev, eps_prev, rho_prev, e, eps, rho, g, c_out, b_out):
    for r in range(c.shape[0]):
        c_out[r], b_out[r] = controller_law(c[r], b[r], e_prev[r], eps_prev[r], rho_prev[r], e[r],
                                            eps[r], rho[r], g)


def update_controllers(params: ControlParams, state: ControllerState, mean_speed_mps,
                       target_speed_mps, path_angle_rad, turn_rad) -> ControllerState:
    """One per-cycle update of both PI laws (see the module docstring).

    Parameters
    ----------
    params : ControlParams
    state : ControllerState
    mean_speed_mps : ndarray, shape (B,)
        Cycle-mean centre-of-mass speed Ū_k [m/s].
    target_speed_mps : ndarray, shape (B,)
        V_ss [m/s].
    path_angle_rad : ndarray, shape (B,)
        Cycle-mean swim-path angle γ̄_k, + climbing [rad].
    turn_rad : ndarray, shape (B,)
        Torso pitch change over the cycle ρ_k, + nose up [rad].

    Returns
    -------
    ControllerState
        New corrections and the errors of this cycle.
    """
    B = np.shape(state.amplitude_correction)[0]
    row = lambda a: np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), (B,)))  # noqa: E731
    e = row(np.asarray(mean_speed_mps, dtype=float) / np.asarray(target_speed_mps, dtype=float) - 1.0)
    eps = row(np.asarray(path_angle_rad, dtype=float) - params.target_path_angle_rad)
    rho = row(turn_rad)
    c, b = np.empty(B), np.empty(B)
    _update_rows(row(state.amplitude_correction), row(state.bias_correction_rad),
                 row(state.speed_error), row(state.path_error_rad), row(state.turn_rad), e, eps, rho,
                 gains(params), c, b)
    return ControllerState(c, b, e, eps, rho)
