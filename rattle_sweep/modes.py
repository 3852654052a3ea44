"""Linearised natural frequencies about the static state (MODEL.md §8).

Stiffness and damping are built analytically from the film, drag and bearing
laws at the static state of t = 0, with the mesh integrals averaged over one
mesh cycle:

* film of each loaded flank: ``h = C_b/2 − cos β_b g·x`` with ``g`` the flank's
  gradient vector (``r_bp`` on the driver, ``−r_bw`` on the driven wheel,
  ``±n`` on the shafts), load ``W(h)`` acting as ``F = −cos β_b W g``; so
  ``K = cos² β_b (W_roll / h) g gᵀ`` (``∂W_roll/∂h = −W_roll/h``);
* bearings: tangent stiffness ``1.11 K (|d̄| − Δ)^0.11`` per direction;
* damping: half the squeeze coefficient (it only acts while closing), the
  ``∂W_roll/∂φ̇`` terms, Petrov and extra viscous drag, bearing damping.

(a) Undamped eigenfrequencies from ``K`` and the mass matrix (what MODEL.md
§11 compares with); (b) damped modes from the state-space matrix; a real
eigenvalue pair is an overdamped mode.
"""

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .kernels.bearings import bearing_tangent_stiffness
from .kernels.films import SQUEEZE_COEFF
from .model import pack
from .solve import dof_masses, evaluate, static_state

if TYPE_CHECKING:
    from .kernels.newmark import Params
    from .model import Case


@dataclass(frozen=True)
class Mode:
    """One linearised mode."""

    frequency_hz: float  # undamped
    damped_frequency_hz: float  # nan when overdamped
    damping_ratio: float
    dominant: str  # body (wheel or shaft direction) with most kinetic energy
    shape: np.ndarray  # undamped mode shape (mass-normalised)


def dof_names(case: "Case") -> list[str]:
    """Wheel names, then ``S1.x, S1.y, ...`` for the lateral shafts, then ``input`` (damper)."""
    return [w.name for w in case.gearbox.wheels] + [
        f"{s.name}.{ax}" for s in case.gearbox.shafts if s.lateral for ax in "xy"] + (
        ["input"] if case.gearbox.driveline is not None else [])


def _gradients(p: "Params") -> np.ndarray:
    """Per mesh and flank, the vector ``g`` with ``δh = −cos β_b g·δx``."""
    nw = p.inertia.size
    ndof = dof_masses(p).size
    grads = np.zeros((p.driver.size, 2, ndof))
    for m in range(p.driver.size):
        for f, (sign, n) in enumerate(((1.0, p.n_drive[m]), (-1.0, p.n_coast[m]))):
            g = grads[m, f]
            if p.driver[m] >= 0:
                g[p.driver[m]] += sign * p.r_bp[m]
            elif p.input_dof >= 0:  # the input shaft as a DOF (clutch damper)
                g[p.input_dof] += sign * p.r_bp[m]
            g[p.driven[m]] -= sign * p.r_bw[m]
            for dof, s in ((p.driver_dof[m], 1.0), (p.driven_dof[m], -1.0)):
                if dof >= 0:
                    frame = p.frame[(dof - nw) // 2]  # rows x, y: u_global = frameᵀ u_local
                    g[dof:dof + 2] += s * frame @ n
    return grads


def matrices(case: "Case", p: "Params | None" = None,
             x0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, stiffness and damping matrices about the static state (SI)."""
    p = p or pack(case)
    if x0 is None:
        x0, _ = static_state(p)
    nw = p.inertia.size
    ndof = x0.size
    input_is_dof = p.input_dof >= 0
    mass = np.diag(dof_masses(p))
    stiff = np.zeros((ndof, ndof))
    damp = np.zeros((ndof, ndof))
    _, h, _ = evaluate(p, x0)  # films of the static state; input speed at t = 0:
    grads = _gradients(p)
    means = p.table.mean(axis=1)  # (nm, 10): cycle-averaged line integrals
    w_in = p.mean_speed - float(np.sum(p.exc_accel / p.exc_omega * np.cos(p.exc_phase)))
    for m in range(p.driver.size):
        d = p.driver[m]
        om_p = (p.kin_ratio[d] if d >= 0 else 1.0) * w_in
        om_w = p.kin_ratio[p.driven[m]] * w_in
        s_rp, s_rw, s_r32 = means[m, 1], means[m, 2], means[m, 3]
        loaded = [0, 1] if p.both_flanks else [0 if h[m, 0] <= h[m, 1] else 1]
        cb = p.cos_bb[m]
        for f in loaded:
            g = grads[m, f]
            hf = h[m, f]
            w_roll = 2.0 * p.eta / hf * (om_p * s_rp + om_w * s_rw)
            stiff += cb**2 * (w_roll / hf) * np.outer(g, g)
            c_sq = SQUEEZE_COEFF * p.eta * s_r32 / hf**1.5
            damp += 0.5 * c_sq * cb**2 * np.outer(g, g)
            dw_dv = np.zeros(ndof)  # ∂W_roll/∂(wheel speed deviations)
            if d >= 0:
                dw_dv[d] += 2.0 * p.eta * s_rp / hf
            elif input_is_dof:
                dw_dv[p.input_dof] += 2.0 * p.eta * s_rp / hf
            dw_dv[p.driven[m]] += 2.0 * p.eta * s_rw / hf
            damp += cb * np.outer(g, dw_dv)
    for i in range(nw):
        damp[i, i] += math.pi * p.eta * p.petrov[i] + p.extra_c1[i]
    for b in range(p.bearing_dof.size):
        dof = p.bearing_dof[b]
        for j in range(2):
            stiff[dof + j, dof + j] += bearing_tangent_stiffness(x0[dof + j], p.bearing_k[b],
                                                                 p.bearing_gap[b])
            damp[dof + j, dof + j] += p.bearing_c[b]
    if input_is_dof:  # the damper's stage stiffness at the static wind-up; c_in. The dry
        # hysteresis friction sticks about a static state: it has no linear damping.
        k = p.input_dof
        from .kernels.layout import D_C_IN, D_K1, D_K2, D_THETA1

        dl = p.driveline
        stiff[k, k] += dl[D_K1] if abs(x0[k]) <= dl[D_THETA1] else dl[D_K2]
        damp[k, k] += dl[D_C_IN]
    return mass, stiff, damp


def natural_modes(case: "Case", x0: np.ndarray | None = None,
                  p: "Params | None" = None) -> list[Mode]:
    """Every linearised mode, sorted by undamped frequency.

    ``x0``: a known static state, ``p``: the case's packed Params (else packed here).
    """
    mass, stiff, damp = matrices(case, p=p, x0=x0)
    if not all(np.all(np.isfinite(a)) for a in (mass, stiff, damp)):
        # LAPACK would print its own complaint on stdout and fail: say where instead.
        raise FloatingPointError("the linearised mass, stiffness or damping matrix is not "
                                 "finite (a film closed or overflowed in the static state)")
    names = dof_names(case)
    m_half_inv = np.diag(1.0 / np.sqrt(np.diag(mass)))
    sym = m_half_inv @ stiff @ m_half_inv
    omega2, vecs = np.linalg.eigh(0.5 * (sym + sym.T))
    shapes = m_half_inv @ vecs
    n = mass.shape[0]
    minv = np.diag(1.0 / np.diag(mass))
    state = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ stiff, -minv @ damp]])
    lam, lvecs = np.linalg.eig(state)
    modes = []
    for k in range(n):
        w = math.sqrt(max(omega2[k], 0.0))
        shape = shapes[:, k]
        energy = np.diag(mass) * shape**2
        # The damped eigenvalue whose displacement part best matches this shape.
        match = np.abs(np.conj(lvecs[:n].T) @ (mass @ shape)) / np.linalg.norm(lvecs[:n], axis=0)
        j = int(np.argmax(match))
        if abs(lam[j].imag) > 1e-9 * max(abs(lam[j]), 1e-30):
            zeta = -lam[j].real / abs(lam[j])
            damped = abs(lam[j].imag) / (2 * math.pi)
        else:
            zeta = float("inf")  # overdamped: a real eigenvalue pair
            damped = float("nan")
        modes.append(Mode(w / (2 * math.pi), damped, zeta, names[int(np.argmax(energy))], shape))
    return modes


def modes_columns(modes: list[Mode]) -> dict[str, Any]:
    """The ``modes`` dataset of a case: one row per linearised mode, lowest first."""
    return {
        "mode": np.arange(1, len(modes) + 1, dtype=np.int64),
        "frequency_hz": np.array([m.frequency_hz for m in modes], float),
        "damped_frequency_hz": np.array([m.damped_frequency_hz for m in modes], float),
        "damping_ratio": np.array([m.damping_ratio for m in modes], float),
        "dominant": np.array([m.dominant for m in modes], dtype=object),
    }
