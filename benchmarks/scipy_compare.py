"""Newmark against adaptive integrators on the same compiled equations, at equal accuracy.

Peers: SciPy's ``solve_ivp`` (LSODA, Radau; a Python loop, pair only), and the
compiled adaptive ones of the ``[bench]`` extra: CyRK's ``nbsolve_ivp`` (RK45,
DOP853; the whole integration one Numba-compiled call with a Numba-compiled
right-hand side) and SUNDIALS CVODE (BDF and Adams) through scikit-sundae. A
peer that is not installed is reported as such.

The right-hand side is the kernel's own compiled force function (the best a
user of those libraries could do: the same equations, Numba-compiled, work
arrays allocated once), so only the integrators differ. Each method runs at
its cheapest setting (tolerance, or dt for Newmark) that meets the same
accuracy on the reported quantities of every wheel: film mean, peak-to-peak and
minimum, the largest wheel acceleration (RR max), and the mesh-line and
order-2 amplitudes of the wheel acceleration spectrum, all within a relative
``target`` of a reference (Newmark at dt = 0.25 µs).

Window: 0.4 s simulated from the static state, the last 0.3 s (four crank
revolutions) analysed. The pair at 80 °C flies off its flank from 0.03 s on
and closes again every mesh-excitation cycle there (impacts counted and
reported with each case, so that a comparison without rattle shows).
"""

import importlib.util
import math
import time

import numpy as np
from numba import njit

from rattle_sweep.kernels import newmark
from rattle_sweep.kernels.layout import (
    INFO_EVALUATIONS,
    TR_MAX_ABS_ACCEL,
    W_ACCEL,
    W_H_DRIVE,
    W_LOAD_DRIVE,
)
from rattle_sweep.kernels.newmark import forces, make_work
from rattle_sweep.metrics import FLIGHT_FRACTION, flank_impacts, mesh_frequency_hz
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.solve import allocate, drag_state, static_state, step_settings
from rattle_sweep.spectra import amplitude_spectrum

TARGET = 0.01  # relative accuracy asked of every quantity
SPAN_S = 0.4  # simulated time
WINDOW_S = 0.3  # the last four crank revolutions are analysed
SAMPLE_S = 20e-6  # the kernel's storage interval
FINE_S = 2e-6  # the peers' output interval (block means of 10, as the kernel stores)
CASES = (("pair", 20.0), ("pair", 80.0), ("transaxle", 39.4))
NEWMARK_DT_US = (20.0, 10.0, 5.0, 2.0, 1.0, 0.5)
MAX_WALL_S = 120.0  # a peer slower than this at one setting is not tried tighter


def installed(module):
    """True when ``module`` can be imported."""
    return importlib.util.find_spec(module) is not None


@njit(cache=True)
def _rhs(t, y, p):
    return _rhs_work(t, y, p, make_work(p))


@njit(cache=True)
def _rhs_work(t, y, p, wk):
    """``ẏ`` with caller-owned work arrays (no allocation but the result)."""
    n = y.size // 2
    forces(t, y[:n], y[n:], p, wk)
    out = np.empty(y.size)
    out[:n] = y[n:]
    out[n:] = wk.acc
    return out


@njit(cache=True)
def _rhs_into(t, y, yp, p, wk):
    n = y.size // 2
    forces(t, y[:n], y[n:], p, wk)
    yp[:n] = y[n:]
    yp[n:] = wk.acc


@njit(cache=True)
def _films_and_accel(ts, ys, p):
    """Drive films, hdot and absolute wheel accelerations at ``ts`` -> (n, nw) each."""
    n = ys.shape[0] // 2
    nw = p.inertia.size
    wk = make_work(p)
    h = np.empty((ts.size, nw))
    hdot = np.empty((ts.size, nw))
    acc = np.empty((ts.size, nw))
    for k in range(ts.size):
        forces(ts[k], ys[:n, k], ys[n:, k], p, wk)
        for m in range(p.driver.size):
            w = p.driven[m]
            h[k, w] = wk.h[m, 0]
            hdot[k, w] = wk.hdot[m, 0]
        for i in range(nw):
            acc[k, i] = wk.wheel_acc_abs[i]
    return h, hdot, acc


class Problem:
    """One case: packed model, static state, the lines to read."""

    def __init__(self, gearbox, temperature_c):
        case = resolve_case(gearbox, temperature_c=temperature_c)
        self.name = f"{gearbox} {temperature_c:g} °C"
        self.p = pack(case)
        self.x0, _ = static_state(self.p)
        gb = case.gearbox
        self.mesh_hz = np.array([mesh_frequency_hz(case, gb.mesh_driving(w.name))
                                 for w in gb.wheels])
        self.order2_hz = 2.0 * case.idle_rpm / 60.0
        _, loads = drag_state(self.p, self.x0)
        self.w_static = np.array([loads[gb.meshes.index(gb.mesh_driving(w.name))].max()
                                  for w in gb.wheels])  # the drive flank's

    def quantities(self, h, acc, abs_acc_max):
        """The compared quantities of every wheel from 20 µs samples over the window."""
        freq, amp = amplitude_spectrum(acc, 1.0 / SAMPLE_S)

        def line(f0, i):
            return amp[np.argmin(np.abs(freq - f0)), i]

        rows = [[h[:, i].mean(), np.ptp(h[:, i]), h[:, i].min(), abs_acc_max[i],
                 line(self.mesh_hz[i], i), line(self.order2_hz, i)] for i in range(h.shape[1])]
        return np.array(rows).ravel()

    def closures(self, load):
        """Drive-flank impacts (closures after a free flight, metrics.flank_impacts)."""
        return sum(flank_impacts(load[:, i], self.w_static[i],
                                 FLIGHT_FRACTION * self.w_static[i], SAMPLE_S)[0].size
                   for i in range(load.shape[1]))


def _block_means(a):
    per = int(round(SAMPLE_S / FINE_S))
    return a[: a.shape[0] // per * per].reshape(-1, per, a.shape[1]).mean(axis=1)


def newmark_run(prob, dt, solver=None):
    """Quantities, wall time [s], impacts and evaluations per step of the kernel at ``dt``."""
    p, x0 = prob.p, prob.x0
    block = max(1, round(SAMPLE_S / dt))
    n_steps = int(round(SPAN_S / dt))
    n_window = int(round(WINDOW_S / dt))
    out = allocate(p, n_steps // block)
    settings = step_settings(solver or Solver(), dt, n_steps, n_steps - n_window, block)
    start = time.perf_counter()
    newmark.integrate(p, x0, settings, out)
    wall = time.perf_counter() - start
    w = out.wheel[-(n_window // block):, :, :]
    q = prob.quantities(w[:, :, W_H_DRIVE], w[:, :, W_ACCEL], out.trackers[:, TR_MAX_ABS_ACCEL])
    return (q, wall, prob.closures(w[:, :, W_LOAD_DRIVE]),
            out.info[INFO_EVALUATIONS] / n_steps)


def _from_samples(prob, t, y):
    h, _, acc = _films_and_accel(t, y, prob.p)
    n_window = int(round(WINDOW_S / FINE_S))
    h, acc = h[-n_window:], acc[-n_window:]
    return prob.quantities(_block_means(h), _block_means(acc), np.abs(acc).max(axis=0))


def _tolerances(prob, rtol):
    n = prob.x0.size
    nw = prob.p.inertia.size
    # Angles in rad (backlash / r ~ 1e-3 rad), lateral displacements in m (~1e-7).
    scale_x = np.where(np.arange(n) < nw, 1e-6, 1e-10)
    return rtol * np.concatenate([scale_x, 1e3 * scale_x])


def _t_eval():
    return np.arange(int(round(SPAN_S / FINE_S)) + 1) * FINE_S


def ivp_run(prob, method, rtol):
    """SciPy solve_ivp (a Python loop over compiled RHS calls)."""
    from scipy.integrate import solve_ivp

    p = prob.p
    y0 = np.concatenate([prob.x0, np.zeros_like(prob.x0)])
    start = time.perf_counter()
    sol = solve_ivp(lambda t, y: _rhs(t, y, p), (0.0, SPAN_S), y0, method=method, rtol=rtol,
                    atol=_tolerances(prob, rtol), t_eval=_t_eval())
    wall = time.perf_counter() - start
    return _from_samples(prob, sol.t, sol.y), wall, sol.status == 0


def cyrk_run(prob, method, rtol):
    """CyRK's nbsolve_ivp: RK45 (1) or DOP853 (2), all compiled."""
    from CyRK import nbsolve_ivp

    p = prob.p
    wk = make_work(p)
    y0 = np.concatenate([prob.x0, np.zeros_like(prob.x0)])
    rk = {"RK45": 1, "DOP853": 2}[method]
    start = time.perf_counter()
    res = nbsolve_ivp(_rhs_work, (0.0, SPAN_S), y0, args=(p, wk), rtol=rtol,
                      atols=_tolerances(prob, rtol), rk_method=rk, t_eval=_t_eval(),
                      warnings=False)
    wall = time.perf_counter() - start
    if not res.success:
        return None, wall, False
    return _from_samples(prob, res.t, res.y), wall, True


def cvode_run(prob, method, rtol):
    """SUNDIALS CVODE (BDF or Adams) through scikit-sundae; a Python RHS callback."""
    from sksundae.cvode import CVODE

    p = prob.p
    wk = make_work(p)
    y0 = np.concatenate([prob.x0, np.zeros_like(prob.x0)])

    def rhs(t, y, yp):
        _rhs_into(t, y, yp, p, wk)

    solver = CVODE(rhs, method=method, rtol=rtol, atol=_tolerances(prob, rtol),
                   max_num_steps=1_000_000)
    t = _t_eval()
    start = time.perf_counter()
    sol = solver.solve(t, y0)
    wall = time.perf_counter() - start
    if not sol.success:
        return None, wall, False
    return _from_samples(prob, np.asarray(sol.t), np.ascontiguousarray(np.asarray(sol.y).T)), \
        wall, True


PEERS = {  # name -> (runner, method, module needed, pair only)
    "LSODA": (ivp_run, "LSODA", "scipy", True),
    "Radau": (ivp_run, "Radau", "scipy", True),
    "CyRK RK45": (cyrk_run, "RK45", "CyRK", False),
    "CyRK DOP853": (cyrk_run, "DOP853", "CyRK", False),
    "CVODE BDF": (cvode_run, "BDF", "sksundae", False),
    "CVODE Adams": (cvode_run, "Adams", "sksundae", False),
}
COMPILED_PEERS = ("CyRK RK45", "CyRK DOP853", "CVODE BDF", "CVODE Adams")


def _warm(prob):
    y0 = np.concatenate([prob.x0, 0 * prob.x0])
    _rhs(0.0, y0, prob.p)
    wk = make_work(prob.p)
    _rhs_work(0.0, y0, prob.p, wk)
    _rhs_into(0.0, y0, np.empty_like(y0), prob.p, wk)
    _films_and_accel(np.zeros(1), np.zeros((y0.size, 1)), prob.p)
    newmark_run(prob, 20e-6)


def compare(gearbox="pair", temperature_c=20.0, targets=(TARGET,), peers=None, log=print,
            extra_newmark=()):
    """Cheapest setting of each method meeting each target.

    Returns ``{target: {method: {setting, wall_s, error} or {"missing": reason}}}``
    and, under the key ``"impacts"``, the reference's impacts in the window.
    ``extra_newmark``: ``(label, Solver)`` variants of the kernel, also searched over dt.
    """
    prob = Problem(gearbox, temperature_c)
    _warm(prob)
    ref, _, n_impacts, _ = newmark_run(prob, 0.25e-6)

    def error(q):
        return float(np.max(np.abs(q - ref) / np.abs(ref)))

    out = {t: {} for t in targets}
    out["impacts"] = n_impacts
    variants = [("Newmark", Solver()), *extra_newmark]
    for label, solver in variants:
        todo = sorted(targets, reverse=True)
        for dt_us in NEWMARK_DT_US:
            if not todo:
                break
            q, wall, _, _ = newmark_run(prob, dt_us * 1e-6, solver)
            err = error(q)
            log(prob.name, label, dt_us, err, wall)
            while todo and err <= todo[0]:
                out[todo.pop(0)][label] = {"setting": f"dt = {dt_us:g} µs", "wall_s": wall,
                                           "error": err}
    for name in peers or PEERS:
        runner, method, module, pair_only = PEERS[name]
        if pair_only and gearbox != "pair":
            continue
        if not installed(module):
            for t in targets:
                out[t][name] = {"missing": "not installed"}
            continue
        todo = sorted(targets, reverse=True)
        runner(prob, method, 1e-2)  # compile / warm
        for exponent in range(2, 11):
            rtol = 10.0**-exponent
            q, wall, ok = runner(prob, method, rtol)
            err = error(q) if ok else math.inf
            log(prob.name, name, rtol, err, wall)
            while todo and ok and err <= todo[0]:
                out[todo.pop(0)][name] = {"setting": f"rtol = 1e-{exponent}", "wall_s": wall,
                                          "error": err}
            if not todo:
                break
            if wall > MAX_WALL_S:
                break
        for t in todo:
            out[t][name] = {"missing": f"none up to rtol 1e-{exponent}"}
    return out


def best_compiled_peer(result):
    """``(name, wall_s)`` of the fastest compiled peer meeting the target, or None."""
    found = [(name, r["wall_s"]) for name, r in result.items()
             if name in COMPILED_PEERS and "wall_s" in r]
    return min(found, key=lambda item: item[1]) if found else None


if __name__ == "__main__":
    for gearbox, temperature in CASES:
        print(compare(gearbox, temperature, targets=(1e-2, 1e-3)))
