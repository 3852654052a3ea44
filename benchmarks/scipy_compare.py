"""The pair on SciPy's ``solve_ivp`` (LSODA, Radau) against the Newmark kernel.

The right-hand side is the kernel's own compiled force function (the best a
SciPy user could do: the same equations, Numba-compiled), so only the
integrators differ. Each method runs at its cheapest setting (tolerance, or dt
for Newmark) that meets the same accuracy on the reported quantities: film
mean, peak-to-peak and minimum, the largest wheel acceleration (RR max), and
the mesh-line and order-2 amplitudes of the wheel acceleration spectrum, all
within a relative ``target`` of a reference (Newmark at dt = 0.25 µs).
"""

import math
import time

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from rattle_sweep.kernels import newmark
from rattle_sweep.kernels.layout import TR_MAX_ABS_ACCEL, W_ACCEL, W_H_DRIVE
from rattle_sweep.kernels.newmark import forces, make_work
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.solve import allocate, static_state, step_settings
from rattle_sweep.spectra import amplitude_spectrum

TARGET = 0.01  # relative accuracy asked of every quantity
SPAN_S = 0.2  # simulated time
WINDOW_S = 0.15  # the last two crank revolutions are analysed
SAMPLE_S = 20e-6  # the kernel's storage interval


@njit(cache=True)
def _rhs(t, y, p):
    n = y.size // 2
    wk = make_work(p)
    forces(t, y[:n], y[n:], p, wk)
    out = np.empty(y.size)
    out[:n] = y[n:]
    out[n:] = wk.acc
    return out


@njit(cache=True)
def _films_and_accel(ts, ys, p):
    n = ys.shape[0] // 2
    wk = make_work(p)
    h = np.empty(ts.size)
    acc = np.empty(ts.size)
    for k in range(ts.size):
        forces(ts[k], ys[:n, k], ys[n:, k], p, wk)
        h[k] = wk.h[0, 0]
        acc[k] = wk.wheel_acc_abs[0]
    return h, acc


def quantities(h, acc, abs_acc_max):
    """The compared quantities from 20 µs samples over the window."""
    freq, amp = amplitude_spectrum(acc, 1.0 / SAMPLE_S)

    def line(f0):
        return amp[np.argmin(np.abs(freq - f0))]

    return np.array([h.mean(), h.max() - h.min(), h.min(), abs_acc_max, line(466.667),
                     line(26.667)])


def newmark_run(p, x0, dt):
    block = max(1, round(SAMPLE_S / dt))
    n_steps = int(round(SPAN_S / dt))
    n_window = int(round(WINDOW_S / dt))
    out = allocate(p, n_steps // block)
    settings = step_settings(Solver(), dt, n_steps, n_steps - n_window, block)
    start = time.perf_counter()
    newmark.integrate(p, x0, settings, out)
    wall = time.perf_counter() - start
    w = out.wheel[-(n_window // block):, 0, :]
    return quantities(w[:, W_H_DRIVE], w[:, W_ACCEL], out.trackers[0, TR_MAX_ABS_ACCEL]), wall


def ivp_run(p, x0, method, rtol):
    y0 = np.concatenate([x0, np.zeros_like(x0)])
    scale = np.concatenate([np.full(x0.size, 1e-6), np.full(x0.size, 1e-3)])
    fine = 2e-6
    t_eval = np.arange(int(round(SPAN_S / fine)) + 1) * fine
    start = time.perf_counter()
    sol = solve_ivp(lambda t, y: _rhs(t, y, p), (0.0, SPAN_S), y0, method=method, rtol=rtol,
                    atol=rtol * scale, t_eval=t_eval)
    wall = time.perf_counter() - start
    h, acc = _films_and_accel(sol.t, sol.y, p)
    n_window = int(round(WINDOW_S / fine))
    h, acc = h[-n_window:], acc[-n_window:]
    per = int(round(SAMPLE_S / fine))  # block means, as the kernel stores
    h_b = h[: h.size // per * per].reshape(-1, per).mean(axis=1)
    a_b = acc[: acc.size // per * per].reshape(-1, per).mean(axis=1)
    return quantities(h_b, a_b, np.abs(acc).max()), wall, sol.status


def compare(temperature_c=20.0, target=TARGET, log=print):
    """Cheapest setting of each method meeting ``target``; returns a dict of results."""
    case = resolve_case("pair", temperature_c=temperature_c)
    p = pack(case)
    x0, _ = static_state(p)
    _rhs(0.0, np.concatenate([x0, 0 * x0]), p)
    _films_and_accel(np.zeros(1), np.zeros((2, 1)), p)
    newmark_run(p, x0, 2e-6)  # compile
    ref, _ = newmark_run(p, x0, 0.25e-6)

    def error(q):
        return float(np.max(np.abs(q - ref) / np.abs(ref)))

    out = {}
    for dt_us in (20.0, 10.0, 5.0, 2.0, 1.0, 0.5):
        q, wall = newmark_run(p, x0, dt_us * 1e-6)
        if error(q) <= target:
            out["Newmark"] = {"setting": f"dt = {dt_us:g} µs", "wall_s": wall, "error": error(q)}
            break
    log("newmark", out.get("Newmark"))
    for method in ("LSODA", "Radau"):
        for exponent in range(2, 11):
            rtol = 10.0**-exponent
            q, wall, status = ivp_run(p, x0, method, rtol)
            log(method, rtol, error(q), wall)
            if status == 0 and error(q) <= target:
                out[method] = {"setting": f"rtol = 1e-{exponent}", "wall_s": wall,
                               "error": error(q)}
                break
            if wall > 300:
                out[method] = {"setting": f"none up to rtol 1e-{exponent} (stopped)",
                               "wall_s": math.inf, "error": error(q)}
                break
    return out
