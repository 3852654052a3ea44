"""Clutch damper and input-shaft torsional DOF (MODEL.md §2 v3, driveline).

The prescribed motion is the flywheel's ``φ_f``; the input shaft is the DOF
``q_in = φ_in − φ_f = −θ`` (its deviation from the flywheel), appended after
the lateral shaft DOFs. Its pinions' kinematic angle is the flywheel's, so the
wheels' ``q_i`` stay deviations from ``κ_i φ_f``.
"""

import math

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
def damper_torque(theta, theta_dot, d):
    """Torque [N m] of the damper on the input shaft at wind-up ``θ``, rate ``θ̇``.

    ``k(θ)`` piecewise linear and continuous (``k_1`` over ``|θ| ≤ θ_1``, ``k_2``
    beyond) plus each stage's hysteresis ``T_h(|θ|) tanh(θ̇/ω_ε)``.
    """
    a = abs(theta)
    if a <= d[D_THETA1]:
        spring = d[D_K1] * theta
        hyst = d[D_HYST1]
    else:
        s = 1.0 if theta > 0.0 else -1.0
        spring = s * (d[D_K1] * d[D_THETA1] + d[D_K2] * (a - d[D_THETA1]))
        hyst = d[D_HYST2]
    return spring + hyst * math.tanh(theta_dot / d[D_OMEGA_EPS])


@kernel(inline="always")
def input_shaft(x, v, p, wk, w_f, a_f):
    """The input shaft's acceleration ``q̈_in`` into ``wk.acc`` (no-op when prescribed).

    ``wk.force[in]`` already holds ``−Σ r_bp cos β_b (W_d − W_c)`` of its meshes;
    add the damper, ``−c_in φ̇_in − T_0,in sgn φ̇_in``, then
    ``q̈_in = T / I_in − φ̈_f``. ``wk.damper`` gets ``(T_d, θ, θ̇)``.
    """
    k = p.input_dof
    if k < 0:
        return
    d = p.driveline
    theta, theta_dot = -x[k], -v[k]
    td = damper_torque(theta, theta_dot, d)
    om = w_f + v[k]
    sense = 1.0 if om >= 0.0 else -1.0
    wk.force[k] += td - d[D_C_IN] * om - d[D_T0_IN] * sense
    wk.acc[k] = wk.force[k] / d[D_INERTIA] - a_f
    wk.damper[0] = td
    wk.damper[1] = theta
    wk.damper[2] = theta_dot


@kernel
def record_driveline(n, block, p, wk, a, a_f, acc, out):
    """Accumulate the driveline channels of step ``n``; store block means (``layout``)."""
    k = p.input_dof
    if k >= 0:
        acc[DL_INPUT_ACCEL] += a_f + a[k]
        acc[DL_TORQUE] += wk.damper[0]
        acc[DL_ANGLE] += wk.damper[1]
        acc[DL_RATE] += wk.damper[2]
    else:
        acc[DL_INPUT_ACCEL] += a_f
    if (n + 1) % block == 0:
        j = (n + 1) // block - 1
        if j < out.shape[0]:
            for c in range(acc.size):
                out[j, c] = acc[c] / block
                acc[c] = 0.0
