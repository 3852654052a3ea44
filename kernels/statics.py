"""Compiled finite-difference Jacobian of the static residual (``rattle_sweep.solve``).

The same arithmetic as the Python loop it replaces (central differences of
``acc · mass`` at ``t = 0``, zero velocities), one compiled call per Newton
iteration instead of ``2 ndof`` Python-level force evaluations.
"""

import numpy as np

from .jit import kernel
from .newmark import Params, forces_call, make_work


@kernel
def fd_jacobian(p: Params, x: np.ndarray, steps: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """``J[:, k] = (r(x + s_k e_k) − r(x − s_k e_k)) / (2 s_k)``, ``r = acc · mass``."""
    n = x.size
    wk = make_work(p)
    v = np.zeros(n)
    jac = np.empty((n, n))
    xs = x.copy()
    r_plus = np.empty(n)
    for k in range(n):
        xs[k] = x[k] + steps[k]
        forces_call(0.0, xs, v, p, wk)
        for i in range(n):
            r_plus[i] = wk.acc[i] * mass[i]
        xs[k] = x[k] - steps[k]
        forces_call(0.0, xs, v, p, wk)
        for i in range(n):
            jac[i, k] = (r_plus[i] - wk.acc[i] * mass[i]) / (2 * steps[k])
        xs[k] = x[k]
    return jac
