"""Unsteady lifting line in state-space form: Fourier circulation, Wagner deficiency states, stall.

Span b, spanwise coordinate y = (b/2) cos ϑ; the symmetric circulation is

    Γ(ϑ, t) = 2 b V⊥ Σ_{n odd} A_n(t) sin nϑ,   V⊥ = V_F cos Λ_e,

collocated at N stations ϑ_k = kπ/(2N), k = 1..N (the root is ϑ = π/2), so N odd harmonics.  The
states are held in velocity units, G_n = V⊥ A_n, so that nothing divides by the speed (the animal
may be at rest).  Per station (chord c_k, reduced time ds = 2V⊥/c dt):

* induced downwash   w_i = κ_w Σ n G_n sin nϑ / sin ϑ  (κ_w: downwash factor) — Prandtl's, instantaneous
  (the strip wake); with the 3-D wake (``wake``) the downwash of the whole wake minus the 2-D shed
  wake that the Wagner states already carry, through lag states (:mod:`~tagpipe.model.fluke.wake_gains`);
* effective upwash   w_e = Q − w_i, Q the lift-weighted (3/4-chord) kinematic upwash of the section
  (rigid motion, plate-mode velocity, and the plate deformation's camber = zero-lift angle);
* two Wagner deficiency states (R. T. Jones' φ(s) = 1 − A₁e^(−b₁s) − A₂e^(−b₂s))

      dx_j/dt = (2/c) b_j (A_j w̃ − V⊥ x_j),   w̃ = Γ_c w_e (Γ_c: 3-D cross-coupling, identity = strip),

  whose circulatory upwash w_c = (1 − A₁ − A₂) w_e + V⊥ (x₁ + x₂) is Duhamel's integral of φ;
* dynamic stall (:mod:`~tagpipe.model.fluke.dynamic_stall`): lagged angle α′ and separation f″;
* section lift per unit span and density  ℓ = L′/ρ = (a₀/2) c V⊥ w_c ((1 + √f″)/2)²;
* the loading equation  c_l = 2Γ/(V⊥c) + (2/V⊥²) ∂Γ/∂t,  i.e. L′ = ρV⊥Γ + ρc Γ̇, solved for Γ̇ at the
  stations and projected on the harmonics:  E Ġ = (ℓ − V⊥Γ)/(2bc),  E_kn = sin nϑ_k — the system
  E ẋ_A = A x_A + (V⊥/4b) c_l of the state-space ULLT with x_A = A_n;
* leading-edge suction per span and density  (a₀/2) c w_s² √f″,  w_s = w_c − (Q − A₀), A₀ the
  leading-edge-weighted upwash (Garrick's suction with the non-circulatory correction).

Steady, attached and rigid this is Prandtl's lifting line; with κ_w = 0 every station is a 2-D
section whose lift responds to Q exactly with Jones' transfer function (tests/test_fluke_ullt.py).
Apparent-mass (non-circulatory) loads proportional to acceleration are not here: they are in the
multibody mass matrix.  Spanwise integrals use the quadrature that is exact for the sine series.

The equations are written once, in :func:`tagpipe.model.fluke.rows.ullt_section` (compiled by numba):
the swimmer's fluke runs it inside its right-hand side, :meth:`UnsteadyLiftingLine.evaluate` over a
batch (the validation tests).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tagpipe.model.errors import ModelConfigError
from tagpipe.model.fluke import rows
from tagpipe.model.fluke.dynamic_stall import DynamicStall
from tagpipe.model.fluke.wake_gains import WakeGains

__all__ = ["WagnerFunction", "JONES", "LiftingLineGeometry", "SectionLoads", "UnsteadyLiftingLine",
           "theodorsen", "apparent_mass_lift_per_rho"]


@dataclass(frozen=True)
class WagnerFunction:
    """Two-term exponential Wagner function φ(s) = 1 − A₁e^(−b₁s) − A₂e^(−b₂s) (s in semichords)."""

    a1: float = 0.165
    b1: float = 0.0455
    a2: float = 0.335
    b2: float = 0.3

    def phi(self, s) -> np.ndarray:
        """φ(s) [-]."""
        s = np.asarray(s, float)
        return 1.0 - self.a1 * np.exp(-self.b1 * s) - self.a2 * np.exp(-self.b2 * s)

    def transfer(self, k) -> np.ndarray:
        """Its lift-deficiency function C(k) = 1 − A₁ − A₂ + Σ A_j b_j/(b_j + ik) (k = ωc/2V) [-]."""
        k = np.asarray(k, float)
        return (1.0 - self.a1 - self.a2 + self.a1 * self.b1 / (self.b1 + 1j * k)
                + self.a2 * self.b2 / (self.b2 + 1j * k))


#: R. T. Jones' incompressible coefficients (not Beddoes–Leishman's compressible set)
JONES = WagnerFunction()


def theodorsen(k) -> np.ndarray:
    """Theodorsen's C(k) = H₁⁽²⁾(k) / (H₁⁽²⁾(k) + i H₀⁽²⁾(k)) (reference for tests) [-]."""
    from scipy.special import hankel2
    k = np.asarray(k, float)
    h1, h0 = hankel2(1, k), hankel2(0, k)
    return h1 / (h1 + 1j * h0)


def apparent_mass_lift_per_rho(chord_m, heave_acceleration_mps2, pitch_rate_rad_s=0.0,
                               speed_mps=0.0):
    """Non-circulatory (apparent-mass) lift per unit span and density of a section [m³/s²].

    Theodorsen's π b² (ḧ + V α̇) with ḧ the mid-chord's ventral acceleration and α̇ the nose-up pitch
    rate (the reaction of the entrained water, upward = −n positive like the circulatory lift).  For
    standalone wings (tests, diagnostics); in the swimmer the same terms come from the fluke's
    apparent mass in the mass matrix (acceleration) and its Lagrangian velocity terms (V α̇).
    """
    b = 0.5 * np.asarray(chord_m, float)
    return np.pi * b * b * (np.asarray(heave_acceleration_mps2, float)
                            + np.asarray(speed_mps, float) * np.asarray(pitch_rate_rad_s, float))


@dataclass(frozen=True)
class LiftingLineGeometry:
    """Stations and precomputed matrices of a symmetric lifting line.

    Attributes
    ----------
    span_m : float
        Tip-to-tip span b [m].
    theta_rad : ndarray, shape (N,)
        Station angles ϑ_k = kπ/(2N) (last = root).
    span_fraction : ndarray, shape (N,)
        η_k = cos ϑ_k = 2y/b.
    chord_m : ndarray, shape (N,)
        Chords at the stations [m].
    harmonics : ndarray of int, shape (N,)
        n = 1, 3, …, 2N − 1.
    induced_matrix : ndarray, shape (N, N)
        w_i = induced_matrix @ G (includes the downwash factor) [-].
    circulation_matrix : ndarray, shape (N, N)
        Γ = circulation_matrix @ G = 2b E G [m].
    harmonic_solve : ndarray, shape (N, N)
        (2b E)⁻¹: Ġ = harmonic_solve @ Γ̇ [1/m].
    span_weight_m : ndarray, shape (N,)
        ∫_{−b/2}^{b/2} f dy ≈ Σ_k W_k f(ϑ_k), exact for odd sine series in ϑ [m].
    """

    span_m: float
    theta_rad: np.ndarray
    span_fraction: np.ndarray
    chord_m: np.ndarray
    harmonics: np.ndarray
    induced_matrix: np.ndarray
    circulation_matrix: np.ndarray
    harmonic_solve: np.ndarray
    span_weight_m: np.ndarray

    @property
    def n_stations(self) -> int:
        """N."""
        return int(self.theta_rad.shape[0])

    @classmethod
    def from_chord(cls, span_m: float, chord_m, n_stations: int,
                   downwash_factor: float = 1.0) -> "LiftingLineGeometry":
        """Stations for a chord law.

        Parameters
        ----------
        span_m : float
            Span b [m].
        chord_m : callable
            c(η) for span fractions η = 2|y|/b ∈ [0, 1] [m].
        n_stations : int
            N ≥ 1.
        downwash_factor : float
            κ_w [-].
        """
        if n_stations < 1:
            raise ModelConfigError("need at least one station", field="n_stations")
        k = np.arange(1, n_stations + 1)
        th = k * np.pi / (2 * n_stations)
        eta = np.cos(th)
        eta[-1] = 0.0
        n = 2 * k - 1
        E = np.sin(np.outer(th, n))
        induced = downwash_factor * E * n[None, :] / np.sin(th)[:, None]
        circ = 2.0 * span_m * E
        solve = np.linalg.inv(circ)
        weights = 0.25 * np.pi * span_m * np.linalg.inv(E)[0]
        chord = np.asarray(chord_m(eta), float) * np.ones_like(eta)
        return cls(float(span_m), th, eta, chord, n, induced, circ, solve, weights)


@dataclass(frozen=True)
class SectionLoads:
    """Section loads and state derivative of one evaluation (arrays (B, N) unless stated).

    Attributes
    ----------
    lift_per_rho : ndarray
        L′/ρ, circulatory normal force per unit span and water density [m³/s²].
    suction_per_rho : ndarray
        Leading-edge suction per unit span and density (along the chord, forward) [m³/s²].
    separation : ndarray
        f″ (1 = attached) [-].
    effective_upwash_mps : ndarray
        w_e = Q − w_i [m/s].
    circulation_m2_s : ndarray
        Γ at the stations [m²/s].
    state_derivative : ndarray, shape (B, n_states)
    """

    lift_per_rho: np.ndarray
    suction_per_rho: np.ndarray
    separation: np.ndarray
    effective_upwash_mps: np.ndarray
    circulation_m2_s: np.ndarray
    state_derivative: np.ndarray


@dataclass(frozen=True)
class UnsteadyLiftingLine:
    """The state-space ULLT (module docstring).

    State layout per batch row (N stations): ``[G_1..G_N | x1_1..x1_N | x2_1..x2_N | α′_1..α′_N |
    f″_1..f″_N]`` — circulation harmonics [m/s], Wagner states [-], lagged angle [rad] and lagged
    separation [-]; the last two blocks only with dynamic stall.

    Attributes
    ----------
    geometry : LiftingLineGeometry
    wagner : WagnerFunction
    lift_slope_per_rad : float
        Section lift slope a₀ [1/rad].
    stall : DynamicStall or None
        None: attached flow (no separation states).
    coupling : ndarray, shape (N, N) or None
        Neighbour averaging Γ_c of the deficiency relaxation (None = identity).
    wake : WakeGains or None
        3-D shed-wake lag states and cross-coupling gains (:mod:`~tagpipe.model.fluke.wake_gains`):
        the induced downwash is w_3D = P G − Σ_j D_j (G − z_j), ż_j = U r_j (G − z_j) instead of
        Prandtl's instantaneous P G (None: strip wake, the documented limit).
    """

    geometry: LiftingLineGeometry
    wagner: WagnerFunction = JONES
    lift_slope_per_rad: float = 2.0 * np.pi
    stall: DynamicStall | None = None
    coupling: np.ndarray | None = None
    wake: WakeGains | None = None
    n_states: int = field(init=False)

    def __post_init__(self):
        N = self.geometry.n_stations
        n_wake = 0 if self.wake is None else self.wake.n_poles
        object.__setattr__(self, "n_states", ((5 if self.stall is not None else 3) + n_wake) * N)
        object.__setattr__(self, "_packed", {})      # packed() per sweep, built on first use

    @staticmethod
    def neighbour_coupling(n_stations: int, kappa: float) -> np.ndarray | None:
        """Γ_c = (1 − κ) I + κ (mean of the neighbouring stations); None for κ = 0.

        A simple symmetric-span choice for the optional cross-coupling (κ < 1 keeps Γ_c diagonally
        dominant, hence invertible, hence the steady state).
        """
        if kappa == 0.0:
            return None
        N = n_stations
        nb = np.zeros((N, N))
        for k in range(N):
            idx = [j for j in (k - 1, k + 1) if 0 <= j < N]
            if k == N - 1 and N > 1:        # the root's other neighbour is its mirror image
                idx = [N - 2, N - 2]
            for j in idx:
                nb[k, j] += 1.0 / len(idx)
        return (1.0 - kappa) * np.eye(N) + kappa * nb

    def state_names(self) -> list[str]:
        """Names of the states in layout order."""
        N = self.geometry.n_stations
        names = [f"circulation_harmonic_{2 * k + 1}_mps" for k in range(N)]
        names += [f"wagner1_station{k + 1}" for k in range(N)]
        names += [f"wagner2_station{k + 1}" for k in range(N)]
        if self.stall is not None:
            names += [f"lagged_angle_station{k + 1}_rad" for k in range(N)]
            names += [f"separation_station{k + 1}" for k in range(N)]
        for j in range(0 if self.wake is None else self.wake.n_poles):
            names += [f"wake{j + 1}_harmonic_{2 * k + 1}_mps" for k in range(N)]
        return names

    def initial_states(self, batch: int) -> np.ndarray:
        """Undisturbed, attached flow (f″ = 1)."""
        y = np.zeros((batch, self.n_states))
        if self.stall is not None:
            N = self.geometry.n_stations
            y[:, 4 * N:5 * N] = 1.0
        return y

    def packed(self, cos_sweep: float = 1.0, simple_sweep: bool = False) -> rows.FlukeData:
        """The lifting line's slots of :class:`~tagpipe.model.fluke.rows.FlukeData` (the rest zero
        or empty; :meth:`UnsteadyFluke.packed <tagpipe.model.fluke.ullt_fluke.UnsteadyFluke.packed>`
        adds the fluke's), for sections swept by Λ_e with cos Λ_e = ``cos_sweep`` [-], simple sweep
        or the strip limit (:func:`~tagpipe.model.fluke.rows.ullt_section`)."""
        geo, st, wk = self.geometry, self.stall, self.wake
        N = geo.n_stations
        scal = np.zeros(rows.F_SIZE)
        for k, v in ((rows.F_KIND, rows.KIND_ULLT), (rows.F_NST, N),
                     (rows.F_STALL, 0.0 if st is None else 1.0), (rows.F_COS_SWEEP, cos_sweep),
                     (rows.F_WA1, self.wagner.a1), (rows.F_WB1, self.wagner.b1),
                     (rows.F_WA2, self.wagner.a2), (rows.F_WB2, self.wagner.b2),
                     (rows.F_HALF_SLOPE, 0.5 * self.lift_slope_per_rad),
                     (rows.F_SWEEP_MODE, 1.0 if simple_sweep else 0.0),
                     (rows.F_NWAKE, 0 if wk is None else wk.n_poles)):
            scal[k] = float(v)
        if st is not None:
            for k, v in ((rows.F_ST_A1, st.stall_angle_rad), (rows.F_ST_S1, st.s1_rad),
                         (rows.F_ST_S2, st.s2_rad), (rows.F_ST_TP, st.pressure_lag_semichords),
                         (rows.F_ST_TF, st.separation_lag_semichords),
                         (rows.F_ST_VMIN, st.minimum_speed_mps)):
                scal[k] = float(v)
        f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
        return rows.empty_fluke_data(scal)._replace(
            chord=f64(geo.chord_m), wspan=f64(geo.span_weight_m),
            chord_span=f64(geo.chord_m * geo.span_weight_m), induced=f64(geo.induced_matrix),
            circ=f64(geo.circulation_matrix), hsolve=f64(geo.harmonic_solve),
            coupling=f64(np.eye(N) if self.coupling is None else self.coupling),
            wake_rate=f64(np.zeros((0, N)) if wk is None else wk.rate_per_m),
            wake_gain=f64(np.zeros((0, N)) if wk is None else wk.gain.reshape(-1, N)))

    def evaluate(self, speed_mps: np.ndarray, upwash_lift_mps: np.ndarray,
                 upwash_le_mps: np.ndarray, states: np.ndarray, cos_sweep: float = 1.0,
                 simple_sweep: bool = False) -> SectionLoads:
        """Section loads and state derivatives: :func:`~tagpipe.model.fluke.rows.ullt_section`
        (the sections of the swimmer's fluke) at every row.

        Parameters
        ----------
        speed_mps : ndarray, shape (B,)
            Forward speed U (clipped at 0) [m/s]; unswept (the default) it is V⊥.
        upwash_lift_mps : ndarray, shape (B, N)
            Lift-weighted kinematic upwash Q of each station [m/s].
        upwash_le_mps : ndarray, shape (B, N)
            Leading-edge-weighted kinematic upwash A₀ [m/s].
        states : ndarray, shape (B, n_states)
        cos_sweep : float
            cos Λ_e [-]: the sections see V⊥ = U cos Λ_e (strip limit) or, ``simple_sweep``, U
            with their lift scaled by cos Λ_e; ``suction_per_rho`` is without it.
        simple_sweep : bool

        Returns
        -------
        SectionLoads
        """
        key = (float(cos_sweep), bool(simple_sweep))
        fd = self._packed.get(key)
        if fd is None:
            fd = self._packed.setdefault(key, self.packed(*key))
        N = self.geometry.n_stations
        c = np.ascontiguousarray
        y = c(states, dtype=np.float64)
        B = y.shape[0]
        speed = c(np.maximum(np.broadcast_to(np.asarray(speed_mps, np.float64), (B,)), 0.0))
        qb = np.empty((B, 2 * N))
        qb[:, :N] = upwash_lift_mps
        qb[:, N:] = upwash_le_mps
        dy = np.empty_like(y)
        sec = np.empty((B, 8, N))
        rows.batch_sections(rows.fluke_struct(fd), speed, qb, y, dy, sec)
        return SectionLoads(sec[:, rows.S_LIFT], sec[:, rows.S_SUCTION], sec[:, rows.S_SEP],
                            sec[:, rows.S_WE], sec[:, rows.S_GAMMA], dy)

    def steady_circulation(self, upwash_lift_mps: np.ndarray) -> np.ndarray:
        """Steady attached harmonics G (N,) [m/s] for a steady upwash Q (N,) [m/s] (Prandtl's solution).

        Steady, Γ̇ = 0 and x_j = A_j w_e / V⊥, so V⊥Γ = (a₀/2) c V⊥ (Q − w_i), i.e.
        (2bE + (a₀/2) c ⊙ induced) G = (a₀/2) c Q — independent of V⊥ in velocity units.
        """
        geo = self.geometry
        a = 0.5 * self.lift_slope_per_rad * geo.chord_m
        lhs = geo.circulation_matrix + a[:, None] * geo.induced_matrix
        return np.linalg.solve(lhs, a * np.asarray(upwash_lift_mps, float))
