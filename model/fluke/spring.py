"""Ball-vertebra spring: asymmetric, hardening, stiffness modulated by gait frequency.

Torque on the fluke (relative to the posterior peduncle)

    τ_F = −u_κ(f) κ⁰(θ_F) θ_F − c θ̇_F,
    κ⁰ = k_lin^V + k_qdr^V |θ_F| for θ_F ≥ 0 (ventral), k_lin^D + k_qdr^D |θ_F| otherwise,
    u_κ(f) = (f / f_ref)^p,

with the potential V = u_κ (k_lin θ_F²/2 + k_qdr |θ_F|³/3) (each side with its own constants).  The
exponent p is a calibration (``spring.frequency_exponent``, default p = 4, declared in the parameter
file's ``[calibration.spring_frequency_law]``): p = 2 would keep the joint's natural frequency
proportional to the gait frequency; p = 4 stiffens the joint faster (tail-stock co-contraction), so
that the passive fluke feathers more at slow strokes and less at fast ones, chosen to hold the
fluke's thrust near the drag across 0.5–2.3 L/s (DESIGN §4.4 asks for a documented law).  Stiffnesses
are given at a reference body length and scale as (L / L_ref)^5 (dynamic similarity at equal length-
specific speed and frequency).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tagpipe.model.jit import kernel
from tagpipe.model.params import SpringParams

__all__ = ["BallVertebraSpring", "spring_torque"]


@dataclass(frozen=True)
class BallVertebraSpring:
    """Spring constants at the animal's length.

    Attributes
    ----------
    k_lin_ventral_Nm_rad, k_qdr_ventral_Nm_rad2, k_lin_dorsal_Nm_rad, k_qdr_dorsal_Nm_rad2 : float
        κ⁰ constants [N m/rad, N m/rad²].
    reference_frequency_hz : float
        f_ref [Hz].
    frequency_exponent : float
        p [-].
    damping_Nms_rad : float
        Viscous damping c [N m s/rad].
    """

    k_lin_ventral_Nm_rad: float
    k_qdr_ventral_Nm_rad2: float
    k_lin_dorsal_Nm_rad: float
    k_qdr_dorsal_Nm_rad2: float
    reference_frequency_hz: float
    frequency_exponent: float
    damping_Nms_rad: float

    @classmethod
    def from_params(cls, sp: SpringParams, length_m: float, hinge_inertia_kg_m2: float):
        """Scale to the body length; damping from the damping ratio and the fluke's inertia about
        the hinge [kg m²] at the reference frequency."""
        s = (length_m / sp.reference_length_m) ** 5
        k = sp.k_lin_ventral_Nm_rad * s
        c = 2.0 * sp.damping_ratio * np.sqrt(k * hinge_inertia_kg_m2)
        return cls(k, sp.k_qdr_ventral_Nm_rad2 * s, sp.k_lin_dorsal_Nm_rad * s,
                   sp.k_qdr_dorsal_Nm_rad2 * s, sp.reference_frequency_hz, sp.frequency_exponent,
                   float(c))

    def stiffness_scale(self, frequency_hz: np.ndarray) -> np.ndarray:
        """u_κ(f) [-]."""
        return (np.asarray(frequency_hz) / self.reference_frequency_hz) ** self.frequency_exponent

    def constants(self) -> np.ndarray:
        """The constants packed for :func:`spring_torque`: k_lin^V, k_qdr^V, k_lin^D, k_qdr^D,
        f_ref, p, c."""
        return np.array([self.k_lin_ventral_Nm_rad, self.k_qdr_ventral_Nm_rad2, self.k_lin_dorsal_Nm_rad,
                         self.k_qdr_dorsal_Nm_rad2, self.reference_frequency_hz,
                         self.frequency_exponent, self.damping_Nms_rad], dtype=float)

    def energy_J(self, theta_rad: np.ndarray, frequency_hz: np.ndarray) -> np.ndarray:
        """Elastic energy stored in the spring [J]."""
        ventral = theta_rad >= 0
        kl = np.where(ventral, self.k_lin_ventral_Nm_rad, self.k_lin_dorsal_Nm_rad)
        kq = np.where(ventral, self.k_qdr_ventral_Nm_rad2, self.k_qdr_dorsal_Nm_rad2)
        a = np.abs(theta_rad)
        return self.stiffness_scale(frequency_hz) * (0.5 * kl * a ** 2 + kq * a ** 3 / 3.0)


@kernel(inline=True)
def spring_torque(theta_rad, rate_rad_s, frequency_hz, k):
    """Spring + damper torque on the fluke about the ball vertebra [N m] for θ_F [rad], θ̇_F
    [rad/s], the gait frequency [Hz] and the constants ``k`` (:meth:`BallVertebraSpring.constants`)."""
    if theta_rad >= 0:
        kl, kq = k[0], k[1]
    else:
        kl, kq = k[2], k[3]
    u = (frequency_hz / k[4]) ** k[5]
    return -u * (kl + kq * abs(theta_rad)) * theta_rad - k[6] * rate_rad_s
