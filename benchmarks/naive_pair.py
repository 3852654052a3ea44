"""A naive single-purpose pair kernel: the second baseline of issue 22.

One mesh (the input drives the loose wheel), one DOF, straight-line code written
from MODEL.md (§2 input motion, §4 films, §5 rolling and squeeze loads from the
mesh tables the production kernel uses, eq. 4 friction, eq. 5 Petrov drag, §7
Newmark-β with the same β, γ, predictor and fixed-point tolerance test). It
shares no helper with ``kernels/`` but the table itself (``Params.table``, built
by ``rattle_sweep.tables``): no tuples, no helpers, no scratch arrays, no
recorder but the drive film of every step. So it is two things:

* an independent check of the production pair loop (a different code path of
  the same equations: ``tests/test_naive_pair.py`` compares the films), and
* the speed a step of the pair *can* have in Numba on this machine: the bench
  (``benchmarks/targets.py``) reports the production loop's steps/s as a ratio
  to this kernel's, both in the same process.

Only what the built-in pair uses: prescribed input (no damper DOF), no lateral
shafts, the paper's far-flank choice (only the thinner film loads), the paper's
friction reading (always resisting, no driver reaction), no extra drag.
"""

import math

from numba import njit

from rattle_sweep.kernels.layout import (
    T_A_HI,
    T_A_LO,
    T_B_HI,
    T_B_LO,
    T_S_R32,
    T_S_RP,
    T_S_RW,
)

ROLL = 4.0  # eq. (2): w_roll = 4 η u r_eq / h per unit length
SQUEEZE = 3.0 * math.sqrt(2.0) * math.pi  # eq. (2): 3√2 π η (r_eq/h)^1.5 max(-ḣ, 0)
FRICTION = math.pi / math.sqrt(2.0)  # eq. (4): π η |u_s| √(r_eq / 2h)


def check_pair(p) -> None:
    """Refuse a Params this kernel does not model (ValueError naming what differs)."""
    if p.driver.size != 1 or p.driver[0] != -1 or p.inertia.size != 1:
        raise ValueError("naive pair kernel: one mesh driven by the input, one wheel")
    if p.mass.size or p.input_dof >= 0:
        raise ValueError("naive pair kernel: no lateral shafts, prescribed input")
    if p.both_flanks or p.signed_friction or p.driver_reaction:
        raise ValueError("naive pair kernel: the paper's flank and friction options only")
    if p.extra_t0[0] != 0.0 or p.extra_c1[0] != 0.0:
        raise ValueError("naive pair kernel: no extra drag")


@njit(cache=True)
def _accel(t, q, qd, omega, accel, phase, mean_speed, phi0, kin, inertia, petrov, eta, r_bp,
           r_bw, cb, hb, pitch, coast_shift, mesh_phase, table):
    """``(q̈, h_drive, h_coast)`` of the wheel at ``t`` for deviation ``q``, rate ``qd``."""
    # Input motion (MODEL.md §2): exact integrals of the harmonic acceleration.
    phi_in = mean_speed * t + phi0
    w_in = mean_speed
    a_in = 0.0
    for k in range(omega.size):
        s = math.sin(omega[k] * t + phase[k])
        c = math.cos(omega[k] * t + phase[k])
        a_in += accel[k] * s
        w_in -= accel[k] / omega[k] * c
        phi_in -= accel[k] / (omega[k] * omega[k]) * s
    # Films (§4): the input's deviation is zero, the wheel's q moves both flanks.
    h_d = hb + r_bw * q * cb
    h_c = hb - r_bw * q * cb
    hd_d = r_bw * qd * cb
    hd_c = -r_bw * qd * cb
    om_p = w_in
    om_w = kin * w_in + qd
    # The thinner film carries the load (eq. 3); its offset in the table's base pitch.
    off = (r_bp * phi_in + mesh_phase) % pitch
    if h_d <= h_c:
        h, hdot, sign = h_d, hd_d, 1.0
    else:
        off = (coast_shift - off) % pitch
        h, hdot, sign = h_c, hd_c, -1.0
    n = table.shape[1]
    pos = off / pitch * n
    i0 = int(math.floor(pos))
    fr = pos - i0
    i0 = i0 % n
    i1 = (i0 + 1) % n
    s_rp = table[0, i0, T_S_RP] * (1.0 - fr) + table[0, i1, T_S_RP] * fr
    s_rw = table[0, i0, T_S_RW] * (1.0 - fr) + table[0, i1, T_S_RW] * fr
    s_r32 = table[0, i0, T_S_R32] * (1.0 - fr) + table[0, i1, T_S_R32] * fr
    a_lo = table[0, i0, T_A_LO] * (1.0 - fr) + table[0, i1, T_A_LO] * fr
    b_lo = table[0, i0, T_B_LO] * (1.0 - fr) + table[0, i1, T_B_LO] * fr
    a_hi = table[0, i0, T_A_HI] * (1.0 - fr) + table[0, i1, T_A_HI] * fr
    b_hi = table[0, i0, T_B_HI] * (1.0 - fr) + table[0, i1, T_B_HI] * fr
    # Loads (eq. 2 over the contact lines): u = (ω_p ρ_p + ω_w ρ_w) / 2.
    w_roll = 0.5 * ROLL * eta / h * (om_p * s_rp + om_w * s_rw)
    closing = -hdot if hdot < 0.0 else 0.0
    w_sq = SQUEEZE * eta * closing * s_r32 / (h * math.sqrt(h))
    # Friction on the wheel (eq. 4, always resisting), |u_s| split at the pitch point.
    k_f = FRICTION * eta / math.sqrt(h)
    t_fric = -k_f * ((om_w * b_lo - om_p * a_lo) + (om_p * a_hi - om_w * b_hi))
    torque = sign * r_bw * cb * (w_roll + w_sq) + t_fric - math.pi * eta * petrov * om_w
    return torque / inertia - kin * a_in, h_d, h_c


@njit(cache=True)
def run(p, q0, dt, n_steps, beta, gamma, tol, max_iter, h_drive):
    """``n_steps`` Newmark steps from ``q0`` at rest (``t = 0``); ``h_drive[n]`` after step n.

    Returns the number of force evaluations, or ``-(n + 1)`` when step ``n`` did not
    converge in ``max_iter`` iterations.
    """
    omega, accel, phase = p.exc_omega, p.exc_accel, p.exc_phase
    mean_speed, phi0, eta = p.mean_speed, p.exc_offset, p.eta
    kin, inertia, petrov = p.kin_ratio[0], p.inertia[0], p.petrov[0]
    r_bp, r_bw, cb, hb = p.r_bp[0], p.r_bw[0], p.cos_bb[0], p.half_backlash[0]
    pitch, coast_shift, mesh_phase, table = p.base_pitch[0], p.coast_shift[0], p.phase[0], p.table
    c1 = dt * dt * (0.5 - beta)
    c2 = dt * dt * beta
    q = q0
    qd = 0.0
    a, _, _ = _accel(0.0, q, qd, omega, accel, phase, mean_speed, phi0, kin, inertia, petrov,
                     eta, r_bp, r_bw, cb, hb, pitch, coast_shift, mesh_phase, table)
    a_prev = a
    evaluations = 0
    for n in range(n_steps):
        t1 = (n + 1) * dt
        a_new = 2.0 * a - a_prev  # predictor: linear extrapolation
        ok = False
        h_d = 0.0
        for _ in range(max_iter):
            q1 = q + dt * qd + c1 * a + c2 * a_new
            qd1 = qd + dt * ((1.0 - gamma) * a + gamma * a_new)
            a_new, hd_old, hc_old = _accel(t1, q1, qd1, omega, accel, phase, mean_speed, phi0,
                                           kin, inertia, petrov, eta, r_bp, r_bw, cb, hb, pitch,
                                           coast_shift, mesh_phase, table)
            evaluations += 1
            # Corrected state and its films against the films the forces saw (§7).
            q1 = q + dt * qd + c1 * a + c2 * a_new
            h_d = hb + r_bw * q1 * cb
            h_c = hb - r_bw * q1 * cb
            if h_d <= h_c:
                change, h_min = abs(h_d - hd_old), h_d
            else:
                change, h_min = abs(h_c - hc_old), h_c
            if change <= tol * h_min:
                ok = True
                break
        if not ok:
            return -(n + 1)
        qd = qd + dt * ((1.0 - gamma) * a + gamma * a_new)  # q1 already used the old qd
        q = q1
        a_prev = a
        a = a_new
        h_drive[n] = h_d
    return evaluations
