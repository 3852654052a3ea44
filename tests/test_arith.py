"""The time loop's exact arithmetic helpers against Python's own operators."""

import numpy as np
import pytest
from numba import njit

from rattle_sweep.kernels.arith import floor_mod


@njit
def _python_mod(a, b, out):
    for i in range(a.size):
        out[i] = a[i] % b[i]


@njit
def _floor_mod(a, b, out):
    for i in range(a.size):
        out[i] = floor_mod(a[i], b[i], 1.0 / b[i])


def _cases(kind, rng, n=200_000):
    b = 10 ** rng.uniform(-4, -1, n)  # base pitches of 0.1 to 100 mm [m]
    k = rng.integers(-10**6, 10**6, n).astype(float)
    if kind == "random":
        a = rng.normal(size=n) * 10 ** rng.uniform(-6, 3, n)
    elif kind == "near multiples":  # a / b rounds onto an integer: the quotient is one off
        a = k * b + rng.normal(size=n) * b * 1e-15
    elif kind == "next to multiples":
        a = np.nextafter(k * b, rng.choice([-np.inf, np.inf], n))
    elif kind == "multiples":
        a = k * b
    else:  # the library's path: huge quotients, signed zeros, non-finite values
        a = np.resize([np.nan, np.inf, -np.inf, 0.0, -0.0, 1e300, -1e300, 5e-324, -5e-324,
                       2.0**60, -(2.0**60)], n)
    return a, b


@pytest.mark.parametrize("kind", ["random", "near multiples", "next to multiples", "multiples",
                                  "special"])
def test_floor_mod_is_pythons_mod_bit_for_bit(kind):
    a, b = _cases(kind, np.random.default_rng(7))
    expected, got = np.empty_like(a), np.empty_like(a)
    _python_mod(a, b, expected)
    _floor_mod(a, b, got)
    same = (expected.view(np.int64) == got.view(np.int64)) | (np.isnan(expected) & np.isnan(got))
    assert same.all(), (a[~same][:3], b[~same][:3], expected[~same][:3], got[~same][:3])
