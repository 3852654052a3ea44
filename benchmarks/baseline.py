"""The direct-transcription baseline kernel (what MODEL.md reads as, line by line).

Same equations, same Newmark loop and tolerance as ``kernels/newmark.py``, but
every force evaluation integrates each contact line afresh with 8-point
Gauss-Legendre at the true sign change of ``u_s`` (no tables), loops over the
tooth pairs of every mesh, and evaluates the excitation's trigonometry every
time. Kept here only to measure the production kernel against.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from rattle_sweep.kernels.bearings import bearing_force
from rattle_sweep.kernels.excitation import input_motion
from rattle_sweep.kernels.newmark import films, place

GL_X, GL_W = np.polynomial.legendre.leggauss(8)


class Lines(NamedTuple):
    """Per-mesh geometry for the direct line integrals [m]."""

    xi_start: np.ndarray
    xi_end: np.ndarray
    loa: np.ndarray
    tan_bb: np.ndarray
    face: np.ndarray
    pairs: np.ndarray  # int: j runs over -pairs..pairs


def lines_of(case):
    """The :class:`Lines` of a case."""
    g = [m.geometry for m in case.gearbox.meshes]
    return Lines(np.array([x.xi_start for x in g]), np.array([x.xi_end for x in g]),
                 np.array([x.loa_length for x in g]),
                 np.array([math.tan(x.base_helix_angle) for x in g]),
                 np.array([x.face_width for x in g]),
                 np.array([int(math.ceil((x.xi_end - x.xi_start + x.lead) / x.base_pitch)) + 1
                           for x in g], dtype=np.int64))


@njit(cache=True)
def _flank(ln, m, off, pitch, cb, h, hdot, om_p, om_w, eta):
    """Direct integrals of one flank: rolling, squeeze loads [N], friction torque [N m]."""
    w_roll = 0.0
    w_sq = 0.0
    t_f = 0.0
    t = ln.tan_bb[m]
    g = ln.loa[m]
    xi_zero = om_w * g / (om_p + om_w)  # u_s = 0
    closing = -hdot if hdot < 0.0 else 0.0
    for j in range(-ln.pairs[m], ln.pairs[m] + 1):
        xi0 = ln.xi_start[m] + off + j * pitch
        z_a = min(max((ln.xi_start[m] - xi0) / t, 0.0), ln.face[m])
        z_b = min(max((ln.xi_end[m] - xi0) / t, 0.0), ln.face[m])
        z_s = min(max((xi_zero - xi0) / t, z_a), z_b)
        for lo, hi in ((z_a, z_s), (z_s, z_b)):
            half = 0.5 * (hi - lo)
            if half <= 0.0:
                continue
            for k in range(GL_X.size):
                xi = xi0 + (0.5 * (lo + hi) + half * GL_X[k]) * t
                rho_p = xi
                rho_w = g - xi
                r_eq = rho_p * rho_w / (g * cb)
                dl = GL_W[k] * half / cb
                u = 0.5 * (om_p * rho_p + om_w * rho_w)
                u_s = om_p * rho_p - om_w * rho_w
                w_roll += 4.0 * eta * u * r_eq / h * dl
                w_sq += 3.0 * math.sqrt(2.0) * math.pi * eta * (r_eq / h) ** 1.5 * closing * dl
                t_f -= math.pi * eta * abs(u_s) * math.sqrt(r_eq / (2.0 * h)) * rho_w * dl
    return w_roll, w_sq, t_f


@njit(cache=True)
def forces_direct(t, x, v, p, ln, h, hdot, acc):
    """All forces at ``(t, x, v)`` with direct line integrals; accelerations into ``acc``."""
    nw = p.inertia.size
    phi_in, w_in, a_in = input_motion(t, p.mean_speed, p.exc_omega, p.exc_accel, p.exc_phase,
                                      p.exc_offset)
    films(x, v, p, h, hdot)
    force = np.zeros(acc.size)
    for m in range(p.driver.size):
        d = p.driver[m]
        w = p.driven[m]
        phi_p = p.kin_ratio[d] * phi_in + x[d] if d >= 0 else phi_in
        om_p = p.kin_ratio[d] * w_in + v[d] if d >= 0 else w_in
        om_w = p.kin_ratio[w] * w_in + v[w]
        pitch = p.base_pitch[m]
        off_d = (p.r_bp[m] * phi_p + p.phase[m]) % pitch
        off_c = (p.coast_shift[m] - off_d) % pitch
        cb = p.cos_bb[m]
        loads = np.zeros(2)
        t_w = 0.0
        for f in range(2):
            if p.both_flanks or (f == 0 and h[m, 0] <= h[m, 1]) or (f == 1 and h[m, 1] < h[m, 0]):
                wr, ws, tf = _flank(ln, m, off_d if f == 0 else off_c, pitch, cb, h[m, f],
                                    hdot[m, f], om_p, om_w, p.eta)
                loads[f] = wr + ws
                t_w += tf
        force[w] += p.r_bw[m] * cb * (loads[0] - loads[1]) + t_w
        if d >= 0:
            force[d] -= p.r_bp[m] * cb * (loads[0] - loads[1])
        fx = cb * (loads[0] * p.n_drive[m, 0] + loads[1] * p.n_coast[m, 0])
        fy = cb * (loads[0] * p.n_drive[m, 1] + loads[1] * p.n_coast[m, 1])
        for dof, sign in ((p.driven_dof[m], 1.0), (p.driver_dof[m], -1.0)):
            if dof >= 0:
                k = (dof - nw) // 2
                force[dof] += sign * (p.frame[k, 0, 0] * fx + p.frame[k, 0, 1] * fy)
                force[dof + 1] += sign * (p.frame[k, 1, 0] * fx + p.frame[k, 1, 1] * fy)
    for i in range(nw):
        om = p.kin_ratio[i] * w_in + v[i]
        force[i] -= math.pi * p.eta * p.petrov[i] * om
        acc[i] = force[i] / p.inertia[i] - p.kin_ratio[i] * a_in
    for b in range(p.bearing_dof.size):
        dof = p.bearing_dof[b]
        for j in range(2):
            force[dof + j] -= bearing_force(x[dof + j], p.bearing_k[b], p.bearing_gap[b])
    for s in range(p.mass.size):
        for j in range(2):
            acc[nw + 2 * s + j] = force[nw + 2 * s + j] / p.mass[s]


@njit(cache=True)
def integrate_direct(p, ln, x0, dt, n_steps, beta, gamma, tol, max_iter):
    """Newmark with fixed-point iteration, as the production kernel; returns
    ``(min h over the run [m], force evaluations)``."""
    ndof = x0.size
    nm = p.driver.size
    x = x0.copy()
    v = np.zeros(ndof)
    h = np.zeros((nm, 2))
    hdot = np.zeros((nm, 2))
    h_old = np.zeros((nm, 2))
    acc = np.zeros(ndof)
    forces_direct(0.0, x, v, p, ln, h, hdot, acc)
    a = acc.copy()
    a_prev = a.copy()
    a_new = np.empty(ndof)
    x_new = np.empty(ndof)
    v_new = np.empty(ndof)
    h_min = 1e300
    evaluations = 0
    for n in range(n_steps):
        t1 = (n + 1) * dt
        for i in range(ndof):
            a_new[i] = 2.0 * a[i] - a_prev[i]
        for _ in range(max_iter):
            place(x, v, a, a_new, dt, beta, gamma, x_new, v_new)
            films(x_new, v_new, p, h_old, hdot)
            forces_direct(t1, x_new, v_new, p, ln, h, hdot, acc)
            evaluations += 1
            a_new[:] = acc
            place(x, v, a, a_new, dt, beta, gamma, x_new, v_new)
            films(x_new, v_new, p, h, hdot)
            dmax = 0.0
            hmin = 1e300
            for m in range(nm):
                f = 0 if h[m, 0] <= h[m, 1] else 1
                dmax = max(dmax, abs(h[m, f] - h_old[m, f]))
                hmin = min(hmin, h[m, f])
            if dmax <= tol * hmin:
                break
        a_prev[:] = a
        a[:] = a_new
        x[:] = x_new
        v[:] = v_new
        h_min = min(h_min, h.min())
    return h_min, evaluations
