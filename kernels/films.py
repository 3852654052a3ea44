"""Lubricated tooth and journal contact forces (MODEL.md §5).

Per unit length of contact line, then per flank from the mesh integrals of
MODEL.md §3 (``Σ∫ r_eq ρ_p``, ``Σ∫ r_eq ρ_w``, ``Σ∫ r_eq^{3/2}``, and the
friction integrals split at the pitch point). Everything in SI.
"""

import math

from .jit import kernel

ROLL_COEFF = 4.0  # half-Sommerfeld rolling load, with u the mean surface speed
SQUEEZE_COEFF = 3.0 * math.sqrt(2.0) * math.pi  # exact normal approach of a cylinder
FRICTION_COEFF = math.pi / math.sqrt(2.0)  # Couette shear over the inlet half (eq. 4)


@kernel
def rolling_load_per_length(eta: float, u: float, r_eq: float, h: float) -> float:
    """Rolling (entraining) film load per unit length, eq. (2) first term [N/m].

    ``w_roll = 4 η u r_eq / h`` with ``u`` the mean surface speed [m/s],
    ``r_eq`` the normal-plane equivalent radius [m], ``h`` the film [m].
    """
    return ROLL_COEFF * eta * u * r_eq / h


@kernel
def squeeze_load_per_length(eta: float, r_eq: float, h: float, hdot: float) -> float:
    """Squeeze film load per unit length, eq. (2) second term [N/m].

    ``w_sq = 3√2 π η (r_eq/h)^{3/2} max(-ḣ, 0)``: only while the film closes.
    """
    closing = -hdot if hdot < 0.0 else 0.0
    return SQUEEZE_COEFF * eta * (r_eq / h) ** 1.5 * closing


@kernel
def friction_per_length(eta: float, u_s: float, r_eq: float, h: float) -> float:
    """Flank friction force per unit length, eq. (4) [N/m]: ``π η |u_s| √(r_eq/(2h))``."""
    return math.pi * eta * abs(u_s) * math.sqrt(r_eq / (2.0 * h))


@kernel
def flank_loads(eta: float, h: float, hdot: float, omega_p: float, omega_w: float, s_rp: float,
                s_rw: float, s_r32: float) -> tuple[float, float]:
    """Rolling and squeeze load of one flank from its mesh integrals [N].

    Parameters
    ----------
    eta : float [Pa s]
    h, hdot : float [m], [m/s]
        Film thickness of the flank and its rate.
    omega_p, omega_w : float [rad/s]
        Driver and driven speeds, each in its own sense of rotation.
    s_rp, s_rw, s_r32 : float [m^3], [m^3], [m^2.5]
        ``Σ∫ r_eq ρ_p dl``, ``Σ∫ r_eq ρ_w dl``, ``Σ∫ r_eq^{3/2} dl``.

    Returns
    -------
    w_roll, w_sq : float [N]
    """
    # ROLL_COEFF η u r_eq / h with u = (ω_p ρ_p + ω_w ρ_w) / 2 under the integral.
    w_roll = 0.5 * ROLL_COEFF * eta / h * (omega_p * s_rp + omega_w * s_rw)
    closing = -hdot if hdot < 0.0 else 0.0
    w_sq = SQUEEZE_COEFF * eta * closing * s_r32 / (h * math.sqrt(h))
    return w_roll, w_sq


@kernel
def flank_friction_torques(eta: float, h: float, omega_p: float, omega_w: float, a_lo: float,
                           b_lo: float, c_lo: float, a_hi: float, b_hi: float, c_hi: float,
                           signed: bool) -> tuple[float, float]:
    """Friction torques of one flank on the driven and the driving body [N m].

    The ``_lo`` integrals cover ``ξ < ξ_P`` (``u_s < 0`` at kinematic speeds),
    the ``_hi`` ones ``ξ > ξ_P``: ``a = Σ∫ √r_eq ρ_w ρ_p``, ``b = Σ∫ √r_eq ρ_w²``,
    ``c = Σ∫ √r_eq ρ_p²`` [m^2.5].

    Returns
    -------
    t_driven, t_driver : float [N m]
        Paper's reading (``signed`` false): ``-∫ f ρ_w`` and ``-∫ f ρ_p``, always
        resisting. Signed: ``+∫ f ρ_w sgn(u_s)`` and ``-∫ f ρ_p sgn(u_s)``.
    """
    k = FRICTION_COEFF * eta / math.sqrt(h)
    # ∫ |u_s| √r_eq ρ_w split at the pitch point (MODEL.md §3).
    w_lo = omega_w * b_lo - omega_p * a_lo
    w_hi = omega_p * a_hi - omega_w * b_hi
    p_lo = omega_w * a_lo - omega_p * c_lo
    p_hi = omega_p * c_hi - omega_w * a_hi
    if signed:
        return k * (w_hi - w_lo), -k * (p_hi - p_lo)
    return -k * (w_lo + w_hi), -k * (p_lo + p_hi)


@kernel
def petrov_drag(eta: float, omega_w: float, coefficient: float) -> float:
    """Petrov journal drag torque, eq. (5), opposing the wheel's rotation [N m].

    ``F_p = π η v l r_s / C`` with ``v = ω r_s``; torque ``F_p r_s = π η ω r_s³ l / C``.
    ``coefficient`` is the journal's ``r_s³ l / C`` [m³] (``Params.petrov``).
    """
    return -math.pi * eta * omega_w * coefficient
