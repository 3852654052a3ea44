"""MoSQITo's ISO 532-1 nonlinear temporal decay, compiled (the same arithmetic, ~100x faster).

``mosqito.sq_metrics.loudness_zwtv`` spends ~95 % of its time in
``_nl_loudness``: a Python loop over 48 000 sub-samples per second of sound,
each a dozen NumPy calls on 20-row columns (25 s per second of sound here).
:func:`nl_loudness` runs the very same per-element steps in one Numba loop,
in the same order, with the same wrap-around of column ``-1`` at the start;
:func:`install` puts it in place of MoSQITo's. A test holds it equal to
MoSQITo's own to rounding on a rattle-like signal. Nothing else of MoSQITo's
computation changes.
"""

import math
import sys
from typing import Any

import numpy as np
from numba import njit

SAMPLE_RATE_HZ = 2000  # MoSQITo's core loudness rate
NL_ITER = 24  # its virtual upsampling
T_SHORT, T_LONG, T_VAR = 0.005, 0.015, 0.075  # its time constants [s]


def _coefficients() -> np.ndarray:
    delta_t = 1.0 / (SAMPLE_RATE_HZ * NL_ITER)
    p = (T_VAR + T_LONG) / (T_VAR * T_SHORT)
    q = 1.0 / (T_SHORT * T_VAR)
    l1 = -p / 2 + math.sqrt(p * p / 4 - q)
    l2 = -p / 2 - math.sqrt(p * p / 4 - q)
    den = T_VAR * (l1 - l2)
    e1, e2 = math.exp(l1 * delta_t), math.exp(l2 * delta_t)
    return np.array([(e1 - e2) / den,
                     ((T_VAR * l2 + 1) * e1 - (T_VAR * l1 + 1) * e2) / den,
                     ((T_VAR * l1 + 1) * e1 - (T_VAR * l2 + 1) * e2) / den,
                     (T_VAR * l1 + 1) * (T_VAR * l2 + 1) * (e1 - e2) / den,
                     math.exp(-delta_t / T_LONG), math.exp(-delta_t / T_VAR)])


@njit(cache=True, fastmath=False, error_model="numpy")
def _decay(ui: np.ndarray, uo: np.ndarray, u2: np.ndarray,
           b: np.ndarray) -> None:  # pragma: no cover - compiled
    """MoSQITo's column loop, element by element (its masks as branches, same order)."""
    nrow, ncol = ui.shape
    for col in range(ncol):
        pc = col - 1 if col > 0 else ncol - 1  # NumPy's column -1 at col = 0
        for r in range(nrow):
            uo_p = uo[r, pc]
            u2_p = u2[r, pc]
            ui_c = ui[r, col]
            uo2 = uo_p * b[2] - u2_p * b[3]
            if uo_p > u2_p and uo2 >= ui_c:
                uo[r, col] = uo2
            uo2 = uo_p * b[4]
            if uo_p <= u2_p and uo2 >= ui_c:
                uo[r, col] = uo2
            u2[r, col] = uo[r, col]
            u22 = uo_p * b[0] - u2_p * b[1]
            if ui_c < uo_p and uo_p > u2_p and u22 <= uo[r, col]:
                u2[r, col] = u22
            u2_2 = (u2_p - ui_c) * b[5] + ui_c
            if ui_c >= uo_p and not (abs(ui_c - uo_p) < 1e-5 and uo[r, col] <= u2_p):
                u2[r, col] = u2_2


def nl_loudness(core_loudness: np.ndarray) -> np.ndarray:
    """Drop-in for MoSQITo's ``_nl_loudness(core_loudness)`` (nrow, ncol) at 2 kHz."""
    core = np.asarray(core_loudness, float)
    b = _coefficients()
    delta = np.roll(core, -1, axis=1)
    delta[:, -1] = 0
    delta = (delta - core) / NL_ITER
    ui: np.ndarray = np.empty((core.shape[0], core.shape[1], NL_ITER))
    ui[:, :, 0] = core
    for i in range(1, NL_ITER):
        ui[:, :, i] = ui[:, :, i - 1] + delta
    ui = ui.reshape(core.shape[0], core.shape[1] * NL_ITER)
    uo = ui.copy()
    u2 = np.zeros_like(uo)
    mask = core[:, 0] >= 1e-5
    u2[mask, 0] = core[mask, 0] * (1 - b[5])
    _decay(ui, uo, u2, b)
    return uo.reshape(core.shape[0], core.shape[1], NL_ITER)[:, :, 0]


MODULE = "mosqito.sq_metrics.loudness.loudness_zwtv.loudness_zwtv"


def install() -> Any:
    """Use :func:`nl_loudness` inside MoSQITo's ``loudness_zwtv`` (idempotent); the original."""
    import mosqito.sq_metrics  # noqa: F401 - imports MODULE

    module: Any = sys.modules[MODULE]
    original = getattr(module, "_rattle_sweep_original", module._nl_loudness)
    module._rattle_sweep_original = original
    module._nl_loudness = nl_loudness
    return original
