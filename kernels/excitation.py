"""Prescribed input-shaft motion as a harmonic series (MODEL.md §2)."""

import math

import numpy as np

from .jit import kernel


@kernel(inline="always")  # in the time loop: its arrays are the caller's, no call
def input_motion(t: float, mean_speed: float, omega: np.ndarray, accel: np.ndarray,
                 phase: np.ndarray, phi_offset: float) -> tuple[float, float, float]:
    """Angle [rad], speed [rad/s] and acceleration [rad/s^2] of the input at ``t`` [s].

    ``φ̈ = Σ a_k sin(ω_k t + θ_k)``, ``φ̇ = Ω − Σ (a_k/ω_k) cos(ω_k t + θ_k)``,
    ``φ = Ω t − Σ (a_k/ω_k²) sin(ω_k t + θ_k) + φ_0``: exact integrals of each other.
    """
    ang = mean_speed * t + phi_offset
    vel = mean_speed
    acc = 0.0
    for k in range(omega.size):
        arg = omega[k] * t + phase[k]
        s = math.sin(arg)
        c = math.cos(arg)
        acc += accel[k] * s
        vel -= accel[k] / omega[k] * c
        ang -= accel[k] / (omega[k] * omega[k]) * s
    return ang, vel, acc
