"""The assembled swimmer: chain + hydrodynamics + fluke, and one evaluation of its dynamics.

:func:`build_swimmer` precomputes everything that depends only on the parameter set;
:func:`evaluate` computes, for a batch of states and prescribed joint motions, the free
accelerations, the joint torques and the hydrodynamic loads.  It knows nothing about the state
vector layout, which lives in :mod:`tagpipe.model.solve.simulate`.

Loads: gravity m g (+z) at each CoM, buoyancy −ρ V g at each CoB, skin friction, cross-flow drag,
pectoral fins (all :mod:`tagpipe.model.body.hydro`), the fluke's hydrodynamic force and moment
about the ball vertebra (a :class:`~tagpipe.model.fluke.base.FlukeModel`), the ball-vertebra
spring on θ_F, and — with flexible blades — the generalised hydrodynamic forces on the plate modes,
their stiffness −Kη, damping −Cη̇ and net weight (gravity minus buoyancy of the deflected blades).

Fluke options: :data:`tagpipe.model.fluke.FLUKE_MODELS` (``"ullt"``: unsteady lifting line,
dynamic stall and N_η = ``params.plate.n_modes`` plate modes; ``"quasi-steady"``: rigid blades,
quasi-steady lift); the parameter file's ``fluke_unsteady.model`` unless the caller names one.  Precomputations (plate modes, lifting-line matrices) are cached per parameter set.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from tagpipe.model.solve import kernels
from tagpipe.model.body import multibody as mb
from tagpipe.model.fluke.base import FlukeModel
from tagpipe.model.fluke import build_fluke
from tagpipe.model.fluke.spring import BallVertebraSpring
from tagpipe.model.body.hydro import BodyHydro
from tagpipe.model.body.lifting import LiftingSurface
from tagpipe.model.body.morphology import Morphology, build_morphology
from tagpipe.model.errors import ModelInputError
from tagpipe.model.params import ModelParams

__all__ = ["SwimmerModel", "Evaluation", "build_swimmer", "evaluate", "mass_matrix_and_bias",
           "kinetic_energy"]


@dataclass(frozen=True)
class SwimmerModel:
    """Everything precomputed for one parameter set.

    Attributes
    ----------
    params : ModelParams
    morphology : Morphology
    chain : Chain
        Multibody geometry and inertia (with added mass).
    points : PointSet
        All points whose kinematics one evaluation needs, in the order of ``slices``.
    slices : dict[str, slice]
        ``com``, ``added``, ``cob``, ``friction``, ``drag``, ``fin_ac``, ``fin_ref``, ``hinge``.
    hydro : BodyHydro
    fluke : FlukeModel
    spring : BallVertebraSpring
    water_density_kg_m3, gravity_m_s2 : float
    volume_m3 : ndarray, shape (5,)
        Displaced volume per body [m³].
    """

    params: ModelParams
    morphology: Morphology
    chain: mb.Chain
    points: mb.PointSet
    slices: dict
    hydro: BodyHydro
    fluke: FlukeModel
    spring: BallVertebraSpring
    water_density_kg_m3: float
    gravity_m_s2: float
    volume_m3: np.ndarray

    @property
    def mass_kg(self) -> float:
        """Total mass [kg]."""
        return float(self.chain.mass_kg.sum())

    @property
    def n_modes(self) -> int:
        """Number of fluke plate modes N_η (0: rigid blades)."""
        return self.chain.n_modes

    @property
    def n_free(self) -> int:
        """Number of free coordinates 4 + N_η."""
        return 4 + self.chain.n_modes

    def with_drag_factor(self, factor: float) -> "SwimmerModel":
        """This swimmer with its body's resistive drag × ``factor`` [-]: the skin friction's form
        factor and the cross-flow drag coefficient scaled, geometry, inertia, fins and fluke
        shared, nothing rebuilt.

        The tag-driven run's outer loop carries a deployment's drag factor with it: the friction
        line, form factor and cross-flow coefficient are the least certain part of an active
        animal's drag.
        """
        factor = float(factor)
        if not (np.isfinite(factor) and factor > 0):
            raise ModelInputError(f"drag factor must be finite and > 0, got {factor!r}")
        if factor == 1.0:
            return self
        hb = self.hydro
        hydro = dataclasses.replace(hb, form_factor=hb.form_factor * factor,
                                    crossflow_drag_coefficient=hb.crossflow_drag_coefficient * factor)
        return dataclasses.replace(self, hydro=hydro)

    def elastic_energy_J(self, q_free: np.ndarray, frequency_hz) -> np.ndarray:
        """Ball-vertebra spring + blade strain energy for free coordinates (B, 4 + N) [J]."""
        e = self.spring.energy_J(q_free[:, 3], frequency_hz)
        if self.chain.modal is not None:
            eta = q_free[:, 4:4 + self.n_modes]
            e = e + 0.5 * (eta * eta) @ self.chain.modal.stiffness_N_m
        return e


def build_swimmer(params: ModelParams, fluke_model: str | None = None) -> SwimmerModel:
    """Assemble the swimmer.

    Parameters
    ----------
    params : ModelParams
    fluke_model : str, optional
        Fluke hydrodynamics option (a key of :data:`tagpipe.model.fluke.FLUKE_MODELS`); default
        ``params.fluke_unsteady.model``.  The choice is checked here, once; the model's
        ``fluke.name`` records it.
    """
    field = "fluke_model"
    if fluke_model is None:
        fluke_model, field = params.fluke_unsteady.model, "fluke_unsteady.model"
    morph: Morphology = build_morphology(params)
    segs = morph.segments
    fl = morph.fluke
    env = params.environment
    fluke = build_fluke(fluke_model, fl, params, field=field)
    modes = getattr(fluke, "blade_modes", None)       # flexible blades: the chain's modal terms
    modal = None if modes is None else modes.inertia
    chain = mb.build_chain(morph, modal)
    pec = morph.pectoral
    cob = [(b, *chain.local(b, sg.cob_station_m, sg.cob_ventral_m)) for b, sg in enumerate(segs)]
    cob.append((mb.FLUKE, -fl.com_m, 0.0))
    friction = [(b, *chain.local(b, sg.cob_station_m, sg.cob_ventral_m)) for b, sg in enumerate(segs)]
    drag, drag_body, drag_w = [], [], []
    for b, sg in enumerate(segs):
        for s, z, w in zip(sg.drag_station_m, sg.drag_ventral_m, sg.drag_width_m2):
            drag.append((b, *chain.local(b, s, z)))
            drag_body.append(b)
            drag_w.append(w)
    fin_ac = [(mb.HEAD, *chain.local(mb.HEAD, pec.station_m, pec.ventral_m))]
    fin_ref = [(mb.HEAD, *chain.local(mb.HEAD, pec.three_quarter_station_m, pec.ventral_m))]
    hinge = [(mb.FLUKE, 0.0, 0.0)]
    groups = [("com", chain.com), ("added", chain.added_points), ("cob", chain.points(cob)),
              ("friction", chain.points(friction)), ("drag", chain.points(drag)),
              ("fin_ac", chain.points(fin_ac)), ("fin_ref", chain.points(fin_ref)),
              ("hinge", chain.points(hinge))]
    slices, start = {}, 0
    for name, ps in groups:
        slices[name] = slice(start, start + ps.size)
        start += ps.size
    points = mb.PointSet.concatenate(ps for _, ps in groups)
    pp = params.pectoral
    fins = LiftingSurface(
        area_m2=pec.area_m2, lift_slope_per_rad=pec.lift_slope_per_rad, aspect_ratio=pec.aspect_ratio,
        oswald_efficiency=0.9, profile_drag_coefficient=pp.profile_drag_coefficient,
        stall_angle_rad=np.deg2rad(pp.stall_angle_deg), s1_rad=np.deg2rad(pp.separation_s1_deg),
        s2_rad=np.deg2rad(pp.separation_s2_deg))
    hydro = BodyHydro(
        wetted_area_m2=np.array([sg.wetted_area_m2 for sg in segs]), form_factor=morph.form_factor,
        length_m=morph.length_m, kinematic_viscosity_m2_s=env.kinematic_viscosity_m2_s,
        minimum_reynolds_number=params.hydro.minimum_reynolds_number,
        crossflow_drag_coefficient=params.hydro.crossflow_drag_coefficient,
        drag_width_m2=np.array(drag_w), drag_body=np.array(drag_body, dtype=int), fins=fins,
        boundary_layer_thinning=params.hydro.boundary_layer_thinning,
        thinning_reference_reynolds_number=params.hydro.thinning_reference_reynolds_number)
    hinge_inertia = fl.pitch_inertia_kg_m2 + fl.mass_kg * fl.com_m ** 2
    spring = BallVertebraSpring.from_params(params.spring, morph.length_m, hinge_inertia)
    volume = np.array([sg.volume_m3 for sg in segs] + [fl.volume_m3])
    return SwimmerModel(params, morph, chain, points, slices, hydro, fluke, spring,
                        env.water_density_kg_m3, env.gravity_m_s2, volume)


@dataclass(frozen=True)
class Evaluation:
    """Result of one dynamics evaluation for a batch.

    Attributes
    ----------
    qdd_free : ndarray, shape (B, 4 + N)
        (ẍ, z̈, φ̈, θ̈_F, η̈…) [m/s², m/s², rad/s², rad/s², m/s²…].
    joint_torque_Nm : ndarray, shape (B, 3)
        Torques τ1..τ3 that enforce the prescribed joints [N m].
    fluke_state_derivative : ndarray, shape (B, n_states)
        Derivative of the fluke model's hydrodynamic states.
    fluke_force_N : ndarray, shape (B, 2)
        Fluke hydrodynamic force (x, z), without the added-mass reaction [N].
    body_force_N : ndarray, shape (B, 2)
        Friction + cross-flow + fin force (x, z) [N].
    com_velocity_mps : ndarray, shape (B, 2)
        Velocity of the centre of mass (x, z) [m/s].
    fluke_angle_of_attack_rad : ndarray, shape (B,)
        [rad].
    spring_torque_Nm : ndarray, shape (B,)
        Ball-vertebra spring + damper torque on the fluke [N m].
    mass_matrix : ndarray, shape (B, 7 + N, 7 + N) or None
    bias : ndarray, shape (B, 7 + N) or None
    generalized_force : ndarray, shape (B, 7 + N) or None
    fluke_modal_force_N : ndarray, shape (B, N) or None
        Hydrodynamic generalised forces on the plate modes [N].
    fluke_power_W : ndarray, shape (B,)
        Power of the fluke's hydrodynamic loads on the animal (force at the hinge, moment on the
        fluke's rotation, modal forces on the deflection rates) [W]; −∫ over a cycle is the energy
        the fluke leaves in the water beyond its thrust work.
    """

    qdd_free: np.ndarray
    joint_torque_Nm: np.ndarray
    fluke_state_derivative: np.ndarray
    fluke_force_N: np.ndarray
    body_force_N: np.ndarray
    com_velocity_mps: np.ndarray
    fluke_angle_of_attack_rad: np.ndarray
    spring_torque_Nm: np.ndarray
    mass_matrix: np.ndarray | None = None
    bias: np.ndarray | None = None
    generalized_force: np.ndarray | None = None
    fluke_modal_force_N: np.ndarray | None = None
    fluke_power_W: np.ndarray | None = None


def evaluate(model: SwimmerModel, q_free: np.ndarray, qd_free: np.ndarray,
             fluke_states: np.ndarray, joint_angle_rad: np.ndarray, joint_rate_rad_s: np.ndarray,
             joint_acceleration_rad_s2: np.ndarray, frequency_hz: np.ndarray,
             keep_matrices: bool = False) -> Evaluation:
    """Free accelerations, joint torques and loads for a batch.

    The one implementation of the right-hand side: :mod:`tagpipe.model.solve.kernels` (compiled
    by numba where it imports; the same source runs as plain Python without it).

    Parameters
    ----------
    model : SwimmerModel
    q_free, qd_free : ndarray, shape (B, 4 + N)
        (x, z, φ, θ_F, η_1..η_N) [m, m, rad, rad, m…] and their rates.
    fluke_states : ndarray, shape (B, n_states)
    joint_angle_rad, joint_rate_rad_s, joint_acceleration_rad_s2 : ndarray, shape (B, 3)
        Prescribed θ1..3 and derivatives.
    frequency_hz : ndarray, shape (B,)
        Gait frequency, for the spring's stiffness law [Hz].
    keep_matrices : bool
        Also return the q-space mass matrix M, bias h and generalised forces Q.
    """
    nm = model.chain.n_modes
    if q_free.shape[1] != 4 + nm:
        raise ValueError(f"q_free must have {4 + nm} columns for {nm} plate modes, got {q_free.shape[1]}")
    qdd, tau, dstate, ff, bf, vcm, aoa, tau_s, modal, fpow, M, h, Q = kernels.evaluate_kernel(
        kernels.kernel_data(model), q_free, qd_free, fluke_states, joint_angle_rad, joint_rate_rad_s,
        joint_acceleration_rad_s2, frequency_hz, keep_matrices)
    if not keep_matrices:
        M = h = Q = None
    return Evaluation(qdd, tau, dstate, ff, bf, vcm, aoa, tau_s, M, h, Q,
                      fluke_modal_force_N=modal if nm else None, fluke_power_W=fpow)


def mass_matrix_and_bias(model: SwimmerModel, q: np.ndarray,
                         qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mass matrix M(q) (rigid bodies, strip added mass, modal terms) and bias forces h(q, q̇) in
    q space, from the right-hand side's one implementation (:func:`evaluate` with the matrices;
    neither depends on the fluke's states, the joint accelerations or the gait frequency).

    Parameters
    ----------
    model : SwimmerModel
    q, qd : ndarray, shape (B, 7 + N)
        Coordinates (x, z, φ, θ_F, η…, θ1..θ3) [m, rad] and their rates.

    Returns
    -------
    M : ndarray, shape (B, 7 + N, 7 + N)
        Mass matrix [kg, kg m, kg m²].
    h : ndarray, shape (B, 7 + N)
        Bias (velocity-product) forces [N, N m].
    """
    q, qd = np.atleast_2d(np.asarray(q, float)), np.atleast_2d(np.asarray(qd, float))
    nf, B = model.n_free, q.shape[0]
    ev = evaluate(model, q[:, :nf], qd[:, :nf], model.fluke.initial_states(B), q[:, nf:], qd[:, nf:],
                  np.zeros((B, 3)), np.ones(B), keep_matrices=True)
    return ev.mass_matrix, ev.bias


def kinetic_energy(model: SwimmerModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Kinetic energy ½ q̇ᵀ M q̇ of the bodies and (ρ > 0) the entrained fluid, (B,) [J], for
    coordinates and rates ``q``, ``qd`` (B, 7 + N) (:func:`mass_matrix_and_bias`)."""
    M, _ = mass_matrix_and_bias(model, q, qd)
    qd = np.atleast_2d(np.asarray(qd, float))
    return 0.5 * np.einsum("bi,bij,bj->b", qd, M, qd)
