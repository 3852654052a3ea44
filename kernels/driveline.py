"""Clutch damper and input-shaft torsional DOF (MODEL.md §2 v3, driveline).

The prescribed motion is the flywheel's ``φ_f``; the input shaft is the DOF
``q_in = φ_in − φ_f = −θ`` (its deviation from the flywheel), appended after
the lateral shaft DOFs. The wheels' ``q_i`` stay deviations from ``κ_i φ_f``
(their drag and accelerations need nothing new); the meshes driven by the input
take its angle ``φ_f + q_in`` (``Params.input_on · x[input_slot]``, branch-free).
The input shaft's own balance is applied after ``forces()`` by the time loop,
not inside it: any new branch inside ``forces()`` made the transaxle step ~50 %
slower (measured: 1.1 -> 1.65 µs/step; Numba's reference-count pruning).
"""

import math

import numpy as np

from .jit import kernel
from .layout import (
    D_C_IN,
    D_HYST1,
    D_HYST2,
    D_INERTIA,
    D_K1,
    D_K2,
    D_OMEGA_EPS,
    D_T0_IN,
    D_THETA1,
    DL_ANGLE,
    DL_INPUT_ACCEL,
    DL_RATE,
    DL_TORQUE,
)


@kernel(inline="always")
def main_stage(theta: float, theta1: float) -> float:
    """1.0 when the wind-up ``θ`` is beyond the pre-damper travel ``θ_1``, else 0.0."""
    return 1.0 if abs(theta) > theta1 else 0.0


@kernel(inline="always")
def damper_torque(theta: float, theta_dot: float, d: np.ndarray, stage: float) -> float:
    """Torque [N m] of the damper on the input shaft at wind-up ``θ``, rate ``θ̇``.

    ``k(θ)`` piecewise linear and continuous (``k_1`` over ``|θ| ≤ θ_1``, ``k_2``
    beyond) plus each stage's hysteresis ``T_h(|θ|) tanh(θ̇/ω_ε)``. ``stage``
    (:func:`main_stage`) says which stage acts: the time loop holds it through a
    step and switches it where ``|θ|`` crosses ``θ_1`` (located inside the step,
    docs/numerics.md), since the friction jumps there. Both stages' springs agree
    at ``|θ| = θ_1``, so a held stage stays continuous across the crossing.
    """
    return stage_torque(theta, theta_dot, d[D_K1], d[D_THETA1], d[D_K2], d[D_HYST1],
                        d[D_HYST2], d[D_OMEGA_EPS], stage)


@kernel(inline="always")  # scalars only: the time loop calls it at a stage change
def stage_torque(theta: float, theta_dot: float, k1: float, theta1: float, k2: float, hyst1: float,
                 hyst2: float, omega_eps: float, stage: float) -> float:
    """:func:`damper_torque` from the damper's parameters [SI]."""
    if stage < 0.5:
        spring = k1 * theta
        hyst = hyst1
    else:
        s = 1.0 if theta > 0.0 else -1.0
        spring = s * (k1 * theta1 + k2 * (abs(theta) - theta1))
        hyst = hyst2
    return spring + hyst * math.tanh(theta_dot / omega_eps)


@kernel(inline="always")  # scalars only: the time loop's stage changes
def stage_jump(theta: float, theta_dot: float, k1: float, theta1: float, k2: float, hyst1: float,
               hyst2: float, omega_eps: float, stage: float) -> float:
    """The damper torque's jump [N m] from ``stage`` to the other one at ``(θ, θ̇)``."""
    return (stage_torque(theta, theta_dot, k1, theta1, k2, hyst1, hyst2, omega_eps, 1.0 - stage)
            - stage_torque(theta, theta_dot, k1, theta1, k2, hyst1, hyst2, omega_eps, stage))


@kernel(inline="always")  # called by the time loop, guarded: inlined there
def input_shaft(k: int, d: np.ndarray, x: np.ndarray, v: np.ndarray, w_f: float, a_f: float,
                driver: np.ndarray, r_bp: np.ndarray, cos_bb: np.ndarray, w_roll: np.ndarray,
                w_sq: np.ndarray, force: np.ndarray, acc: np.ndarray, damper: np.ndarray,
                stage: float) -> None:
    """The input shaft's acceleration ``q̈_in`` into ``acc[k]`` (nothing when prescribed).

    ``I_in φ̈_in = T_d − Σ_{m driven by the input} r_bp cos β_b (W_d − W_c)
    − c_in φ̇_in − T_0,in sgn φ̇_in``, ``q̈_in = φ̈_in − φ̈_f``; ``damper`` gets
    ``(T_d, θ, θ̇)``; ``stage``: the damper stage in effect (:func:`damper_torque`).
    """
    if k < 0:
        return
    torque = 0.0
    for m in range(driver.size):
        if driver[m] < 0:
            torque -= r_bp[m] * cos_bb[m] * (w_roll[m, 0] + w_sq[m, 0] - w_roll[m, 1]
                                             - w_sq[m, 1])
    theta, theta_dot = -x[k], -v[k]
    td = damper_torque(theta, theta_dot, d, stage)
    om = w_f + v[k]
    sense = 1.0 if om >= 0.0 else -1.0
    force[k] = torque + td - d[D_C_IN] * om - d[D_T0_IN] * sense
    acc[k] = force[k] / d[D_INERTIA] - a_f
    damper[0] = td
    damper[1] = theta
    damper[2] = theta_dot


@kernel(inline="always")  # once per step, on arrays: no copy of the Params/Work tuples
def record_driveline(n: int, block: int, k: int, damper: np.ndarray, a: np.ndarray, a_f: float,
                     acc: np.ndarray, out: np.ndarray) -> None:
    """Accumulate the driveline channels of step ``n`` (input DOF ``k``); store block means."""
    acc[DL_INPUT_ACCEL] += a_f + a[k]
    acc[DL_TORQUE] += damper[0]
    acc[DL_ANGLE] += damper[1]
    acc[DL_RATE] += damper[2]
    if (n + 1) % block == 0:
        j = (n + 1) // block - 1
        if j < out.shape[0]:
            for c in range(acc.size):
                out[j, c] = acc[c] / block
                acc[c] = 0.0
