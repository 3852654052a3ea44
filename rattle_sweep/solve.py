"""Run one case's kernel: static initial state, time loop, raw arrays (MODEL.md §7).

This is what a sweep worker executes, so it imports numpy and the kernels only
(no pandas, no matplotlib): memory is per process.
"""

import math
import time
from dataclasses import dataclass

import numpy as np

from .kernels import layout, newmark
from .kernels.bearings import EXPONENT as BEARING_EXPONENT
from .kernels.newmark import Outputs, Params, StepSettings
from .kernels.statics import fd_jacobian
from .model import Case, Solver, pack, steps_for
from .status import NAME_OF_CODE

MAX_HALVINGS = 8  # step control: sub-steps down to dt / 256


@dataclass
class Raw:
    """Raw kernel output of one case (SI). Block means at ``store_dt_s``.

    ``wheel`` (n, nw, len(WHEEL_CHANNELS)), ``shaft`` (n, 2 ns, len(SHAFT_CHANNELS)),
    ``trackers`` (nw, len(TRACKERS)), ``driveline`` (n, len(DRIVELINE_CHANNELS)) with
    a clutch damper (no rows without), layouts in :mod:`rattle_sweep.kernels.layout`.
    ``window`` is the first stored sample of the analysis window.
    """

    status: str
    message: str
    fail_time_s: float
    fail_where: str
    wheel: np.ndarray
    shaft: np.ndarray
    trackers: np.ndarray
    x0: np.ndarray
    h_static: np.ndarray  # (nm, 2) drive, coast films carrying the mean drag [m]
    store_dt_s: float
    window: int
    n_window_steps: int
    evaluations_per_step: float
    wall_s: float
    params: object = None  # the kernel's Params (packed once; the modes reuse them)
    driveline: np.ndarray | None = None  # (n, len(DRIVELINE_CHANNELS)); 0 rows: prescribed
    w_static: np.ndarray | None = None  # (nm, 2) drive, coast loads of that state [N]


def evaluate(p: Params, x: np.ndarray, t: float = 0.0,
             v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kernel force evaluation: ``(acc (ndof,), h (nm, 2) [m], loads (nm, 2) [N])``."""
    acc = np.zeros(x.size)
    h = np.zeros((p.driver.size, 2))
    loads = np.zeros((p.driver.size, 2))
    newmark.evaluate(t, x, np.zeros(x.size) if v is None else v, p, acc, h, loads)
    return acc, h, loads


def _residual(p: Params, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Generalised force residual of the static state [N m | N]."""
    acc, h, _ = evaluate(p, x)
    nw = p.inertia.size
    return acc * dof_masses(p), h, nw


def dof_masses(p: Params) -> np.ndarray:
    """Inertia [kg m^2] or mass [kg] of every DOF, in the kernel's order.

    The wheels, the lateral shafts (x, y), then the input shaft when it is a DOF
    (MODEL.md §2 driveline).
    """
    input_inertia = p.driveline[layout.D_INERTIA:layout.D_INERTIA + 1] if p.input_dof >= 0 else []
    return np.concatenate([p.inertia, np.repeat(p.mass, 2), input_inertia])


def static_state(p: Params, max_iter: int = 60) -> tuple[np.ndarray, bool]:
    """Newton solution of every wheel's torque and shaft's force balance at ``t = 0``.

    The wheels move at their kinematic speeds with ``q̈ = 0`` (so ``ḣ = 0``), the
    shafts are at rest with ``ü = 0``. With a clutch damper the input shaft's
    torque balance joins them: the damper winds up by the mean drag of the whole
    gearbox. Returns ``(x0, ok)``.
    """
    nw = p.inertia.size
    mass = dof_masses(p)
    ndof = mass.size
    n_in = ndof - nw - 2 * p.mass.size  # 1: the input shaft is a DOF
    x = np.zeros(ndof)
    # Guess: every driving flank closed to half its gap, driver first.
    for m in range(p.driver.size):
        d, w = p.driver[m], p.driven[m]
        qp = x[d] if d >= 0 else 0.0
        x[w] = (p.r_bp[m] * qp - 0.5 * p.half_backlash[m] / p.cos_bb[m]) / p.r_bw[m]
    # Shaft guess from the film forces against the bearings.
    r, _, _ = _residual(p, x)
    for s in range(p.mass.size):
        k_total = sum(p.bearing_k[b] for b in range(p.bearing_dof.size)
                      if p.bearing_dof[b] == nw + 2 * s)
        for j in range(2):
            f = r[nw + 2 * s + j]
            x[nw + 2 * s + j] = math.copysign((abs(f) / k_total) ** (1 / BEARING_EXPONENT), f)
    scale = np.concatenate([
        [p.half_backlash[list(p.driven).index(i)] / p.r_bw[list(p.driven).index(i)]
         for i in range(nw)], np.full(2 * p.mass.size, 1e-9),
        np.full(n_in, np.min(p.half_backlash / p.r_bp))])
    r, h, _ = _residual(p, x)
    for _ in range(max_iter):
        # Central differences, relative on the shafts' displacements.
        steps = [1e-7 * scale[k] + (1e-6 * abs(x[k]) if nw <= k < nw + 2 * p.mass.size else 0.0)
                 for k in range(ndof)]
        if p.input_dof < 0:  # compiled: forces() is the whole residual
            jac = fd_jacobian(p, x, np.array(steps), mass)
        else:  # the damper's balance comes after forces(): the Python residual
            jac = np.empty((ndof, ndof))
            for k, step in enumerate(steps):
                xp, xm = x.copy(), x.copy()
                xp[k] += step
                xm[k] -= step
                jac[:, k] = (_residual(p, xp)[0] - _residual(p, xm)[0]) / (2 * step)
        dx = np.linalg.lstsq(jac, -r, rcond=None)[0]
        lam = 1.0
        for _ in range(30):  # damp the step until every film stays open and r falls
            r_new, h_new, _ = _residual(p, x + lam * dx)
            if np.all(h_new > 0) and np.linalg.norm(r_new) < np.linalg.norm(r) * (1 - 1e-4 * lam):
                break
            lam *= 0.5
        else:
            break
        x = x + lam * dx
        r = r_new
        if np.all(np.abs(lam * dx) <= 1e-12 * scale):
            break
    torque_scale = np.max(np.abs(p.petrov)) * p.eta * p.mean_speed
    lat = slice(nw, nw + 2 * p.mass.size)
    ok = bool(np.all(np.abs(r[:nw]) <= 1e-9 * torque_scale)
              and np.all(np.abs(r[lat]) <= 1e-9 * max(1.0, torque_scale / np.min(p.r_bw)))
              and np.all(np.abs(r[nw + 2 * p.mass.size:]) <= 1e-9 * max(torque_scale, 1e-6)))
    return x, ok


def allocate(p: Params, n_store: int) -> Outputs:
    """Zeroed :class:`~rattle_sweep.kernels.newmark.Outputs` for ``n_store`` stored samples."""
    nw, ns2 = p.inertia.size, 2 * p.mass.size
    return newmark.Outputs(np.zeros((n_store, nw, len(layout.WHEEL_CHANNELS))),
                           np.zeros((n_store, ns2, len(layout.SHAFT_CHANNELS))),
                           np.zeros((nw, len(layout.TRACKERS))), np.zeros(layout.INFO_SIZE),
                           np.zeros((n_store if p.input_dof >= 0 else 0,
                                     len(layout.DRIVELINE_CHANNELS))))


def step_settings(solver: Solver, dt: float, n_steps: int, n_settle: int,
                  block: int) -> StepSettings:
    """The kernel's :class:`~rattle_sweep.kernels.newmark.StepSettings` of a solver."""
    return newmark.StepSettings(float(dt), int(n_steps), int(n_settle), int(block),
                                float(solver.beta), float(solver.gamma),
                                float(solver.tolerance), int(solver.max_iterations),
                                float(solver.step_error_tol), MAX_HALVINGS)


def steps_of(case: Case) -> tuple[float, int, int, int]:
    """``(dt, n_settle, n_window, block)`` in steps for a case (window = whole revs)."""
    return steps_for(case.solver, case.idle_rpm)


def _cycle_means(h_drive: np.ndarray, start: int, stop: int, cycle: int) -> np.ndarray:
    """Cycle-mean ``h_drive`` of each whole engine cycle in [start, stop), per wheel."""
    n = (stop - start) // cycle
    return h_drive[start:start + n * cycle].reshape(n, cycle, h_drive.shape[1]).mean(axis=1)


def _series_settled(series: np.ndarray, n_settle: int, cycle: int,
                    scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per column of ``series`` (n, k): whether its settling transient is over (MODEL.md §7).

    The cycle mean must change by less than 1 % of ``scale`` between the last two
    engine cycles of the settling time, or the last settling cycle must be one of
    the stationary ones: within 4 standard deviations (from successive
    differences) of the analysis window's cycle means. Returns ``(ok, change /
    scale)``.
    """
    last_two = _cycle_means(series, n_settle - 2 * cycle, n_settle, cycle)
    window = _cycle_means(series, n_settle, series.shape[0], cycle)
    change = np.abs(last_two[1] - last_two[0])
    ok = change < 0.01 * scale
    if window.shape[0] >= 3:
        # Spread from successive differences (von Neumann): a slow trend left in the
        # window does not inflate it the way it would a plain standard deviation.
        spread = np.sqrt(0.5 * np.mean(np.diff(window, axis=0) ** 2, axis=0))
        ok |= np.abs(last_two[1] - window.mean(axis=0)) <= 4.0 * spread
    return ok, change / scale


def settled(case: Case, wheel: np.ndarray, n_settle_samples: int, store_dt: float,
            shaft: np.ndarray | None = None,
            driveline: np.ndarray | None = None) -> tuple[bool, str]:
    """Whether the settling transient is over in every DOF; ``(ok, worst DOF name)``.

    MODEL.md §7 on the cycle means of one channel per DOF (``_series_settled``):
    each wheel's ``h_drive`` (scale: half its backlash, the film's), each lateral
    shaft DOF's displacement (scale: half the smallest backlash of the gearbox:
    a shaft's motion moves the films by as much) and, with a clutch damper, its
    wind-up θ, the input shaft's DOF (scale: the pre-damper travel θ_1). A
    chaotic rattling wheel never meets the 1 % rule: its cycle mean keeps
    wandering by a few % in the stationary state; the 4σ rule accepts it when
    its last settling cycle is one of the stationary ones (docs/numerics.md).
    The worst DOF is named ``W1``, ``S2.x`` or ``input`` (the input shaft).
    """
    cycle = int(round(2.0 * 60.0 / case.idle_rpm / store_dt))  # engine cycle: two revs
    if n_settle_samples < 2 * cycle:  # nothing to compare (budget.check_case refuses it)
        return False, ""
    gb = case.gearbox
    half_gap = np.array([gb.mesh_driving(w.name).geometry.backlash / 2 for w in gb.wheels])
    groups = [(wheel[:, :, layout.W_H_DRIVE], half_gap, [w.name for w in gb.wheels])]
    if shaft is not None and shaft.shape[1] > 0:
        names = [f"{sh.name}.{ax}" for sh in gb.shafts if sh.lateral for ax in "xy"]
        groups.append((shaft[:, :, layout.S_DISP], np.full(len(names), half_gap.min()), names))
    if driveline is not None and driveline.shape[0] > 0 and gb.driveline is not None:
        groups.append((driveline[:, layout.DL_ANGLE:layout.DL_ANGLE + 1],
                       np.array([gb.driveline.theta1]), ["input"]))
    worst, worst_name = -np.inf, ""
    for series, scale, names in groups:
        ok, change = _series_settled(series, n_settle_samples, cycle, scale)
        for good, c, name in zip(ok, change, names):
            if not good and c > worst:
                worst, worst_name = c, name
    return (worst_name == ""), worst_name


def drag_film(p: Params, x0: np.ndarray) -> np.ndarray:
    """Films (nm, 2) [m] of the static state at the mean speed, with no fluctuation."""
    return drag_state(p, x0)[0]


def drag_state(p: Params, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Films (nm, 2) [m] and flank loads (nm, 2) [N] at the mean speed, no fluctuation.

    The film and load that carry the mean drag: the impacts' reference (MODEL.md
    §8, §13). The state the run starts from also balances ``I κ φ̈_in(0)``, so it
    depends on the excitation's phase at t = 0 (a measured record's first sample).
    """
    steady = p._replace(exc_accel=np.zeros_like(p.exc_accel))
    x_ref, ok = static_state(steady, max_iter=60)
    return evaluate(steady, x_ref if ok else x0)[1:]


def describe_failure(case: Case, code: int, info: np.ndarray,
                     dt: float) -> tuple[float, str, str]:
    """``(fail_time_s, where, message)`` of a kernel failure, from its ``info`` slots."""
    s = case.solver
    fail_time = float(info[layout.INFO_FAIL_STEP] * dt)
    index = int(info[layout.INFO_FAIL_INDEX])
    meshes = [m.name for m in case.gearbox.meshes]
    dofs = [w.name for w in case.gearbox.wheels] + [
        f"{sh.name}.{ax}" for sh in case.gearbox.shafts if sh.lateral for ax in "xy"]
    if case.gearbox.driveline is not None:
        dofs.append("input")  # the input shaft's torsional DOF, last
    if code == layout.FILM_COLLAPSE:
        return fail_time, f"mesh {meshes[index]}", (
            f"film closed (h <= 0) in mesh {meshes[index]} at t = {fail_time:.6f} s: the time "
            f"step is too large; reduce dt_us (now {s.dt_us:g})")
    if code == layout.NO_CONVERGENCE:
        return fail_time, "step", (f"Newmark iteration did not converge in {s.max_iterations} "
                                   f"iterations at t = {fail_time:.6f} s; reduce dt_us")
    if info[layout.INFO_FAIL_ON_MESH] > 0.0:  # a NaN film: the index is the mesh's
        where = f"mesh {meshes[index]}"
    else:
        where = dofs[index] if 0 <= index < len(dofs) else ""
    return fail_time, where, f"non-finite state at t = {fail_time:.6f} s ({where})"


def run(case: Case) -> Raw:
    """Integrate one case; never raises for a numerical failure (status in ``Raw``)."""
    start = time.perf_counter()
    p = pack(case)
    dt, n_settle, n_window, block = steps_of(case)
    n_steps = n_settle + n_window
    out = allocate(p, n_steps // block)
    info = out.info
    x0, ok = static_state(p)
    h_static, w_static = drag_state(p, x0)
    fail_time, where, message = math.nan, "", ""
    if not ok:
        status = "static_failed"
        fail_time = 0.0
        message = ("no static equilibrium at t = 0: with far_flank = 'nearest' each backlash "
                   "must exceed twice the film that carries the drag; raise backlash_um or "
                   "use far_flank = 'both'")
        evals = 0.0
    else:
        s = case.solver
        code = newmark.integrate(p, x0, step_settings(s, dt, n_steps, n_settle, block), out)
        status = NAME_OF_CODE[code]
        failed = code != layout.OK
        evals = info[layout.INFO_EVALUATIONS] / max(
            1.0, info[layout.INFO_FAIL_STEP] if failed else n_steps)
        if failed:
            fail_time, where, message = describe_failure(case, code, info, dt)
        else:
            good, worst = settled(case, out.wheel, n_settle // block, dt * block, out.shaft,
                                  out.driveline)
            if not good:
                status = "not_settled"
                kind = ("input shaft" if worst == "input" else
                        "shaft DOF" if "." in worst else "wheel")
                where = f"{kind} {worst}" if worst else "settling"
                message = (f"the cycle mean of {kind} {worst} still drifted at the end of "
                           f"settling (by more than 1 % of its scale, and away from its "
                           f"stationary cycle means); raise settle_s" if worst else
                           "the settling span holds fewer than two engine cycles; raise "
                           "settle_s")
    wheel, shaft, trackers = out.wheel, out.shaft, out.trackers
    return Raw(status, message, fail_time, where, wheel, shaft, trackers, x0, h_static, dt * block,
               n_settle // block, n_window, float(evals), time.perf_counter() - start, p,
               out.driveline, w_static)
