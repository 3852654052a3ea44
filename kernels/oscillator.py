"""A linear oscillator run through the Newmark update of ``newmark.py`` (for tests).

``m ẍ + c ẋ + k x = F sin(ω t)``. It uses the same ``place`` update, the same
extrapolating predictor and the same fixed-point iteration as the gearbox
kernel, so the scheme's order, stability and energy behaviour can be checked
against closed forms.
"""

import math

import numpy as np

from .jit import kernel
from .newmark import place


@kernel
def integrate_oscillator(m: float, c: float, k: float, force: float, omega: float, x0: float,
                         v0: float, dt: float, n_steps: int, beta: float, gamma: float, tol: float,
                         max_iter: int, x_out: np.ndarray, v_out: np.ndarray) -> int:
    """Integrate ``n_steps``; write ``x, v`` after every step into ``x_out, v_out``.

    Returns the total number of force evaluations.
    """
    x = np.array([x0])
    v = np.array([v0])
    a = np.array([(force * 0.0 - c * v0 - k * x0) / m])
    a_prev = a.copy()
    a_new = np.empty(1)
    x_new = np.empty(1)
    v_new = np.empty(1)
    evaluations = 0
    for n in range(n_steps):
        t1 = (n + 1) * dt
        a_new[0] = 2.0 * a[0] - a_prev[0]
        for _ in range(max_iter):
            place(x, v, a, a_new, dt, beta, gamma, x_new, v_new)
            x_old = x_new[0]
            a_new[0] = (force * math.sin(omega * t1) - c * v_new[0] - k * x_new[0]) / m
            evaluations += 1
            place(x, v, a, a_new, dt, beta, gamma, x_new, v_new)
            if abs(x_new[0] - x_old) <= tol * max(abs(x_new[0]), 1e-300):
                break
        a_prev[0] = a[0]
        a[0] = a_new[0]
        x[0] = x_new[0]
        v[0] = v_new[0]
        x_out[n] = x[0]
        v_out[n] = v[0]
    return evaluations
