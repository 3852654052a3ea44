"""The naive pair kernel (benchmarks/naive_pair.py) against the production time loop.

Two code paths of the same equations (MODEL.md §2, §4, §5, §7) sharing only the
mesh table: the naive one is straight-line code with one DOF, the production one
the general kernel with its helpers and recorder. On the built-in pair at 80 °C
(which leaves its flank from ~0.03 s on: free flights and closures inside the
run) their drive films agree to rounding. Measured (numba 0.68.1, 2 µs steps,
block means of 10): max difference 1.7e-16 × C_b/2 after 0.04 s, 3.0e-15 after
0.2 s. The tolerance, 1e-12 × C_b/2 (0.04 fm), is rounding grown through the
flights with three decades of margin; any difference in the physics (a
coefficient, a flank choice, the predictor) shows at 1e-6 or more, as the second
test checks with a viscosity 1e-6 away.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from rattle_sweep.kernels import newmark
from rattle_sweep.kernels.layout import W_H_DRIVE
from rattle_sweep.model import pack, resolve_case
from rattle_sweep.solve import allocate, static_state, step_settings

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))

import naive_pair  # noqa: E402

pytestmark = pytest.mark.fast

N_STEPS = 20_000  # 0.04 s at 2 µs: the first free flights (from ~0.03 s) included
BLOCK = 10
TOL = 1e-12  # of the half backlash: see the module docstring


@pytest.fixture(scope="module")
def pair():
    case = resolve_case("pair", temperature_c=80.0)
    p = pack(case)
    x0, ok = static_state(p)
    assert ok
    out = allocate(p, N_STEPS // BLOCK)
    status = newmark.integrate(p, x0, step_settings(case.solver, 2e-6, N_STEPS, 0, BLOCK), out)
    assert status == 0
    return case, p, x0, out.wheel[:, 0, W_H_DRIVE]


def naive_films(case, p, x0):
    s = case.solver
    h = np.zeros(N_STEPS)
    evaluations = naive_pair.run(p, x0[0], 2e-6, N_STEPS, s.beta, s.gamma, s.tolerance,
                                 s.max_iterations, h)
    assert evaluations >= N_STEPS
    return h.reshape(-1, BLOCK).mean(axis=1)


def test_naive_kernel_matches_production_films(pair):
    case, p, x0, h_production = pair
    naive_pair.check_pair(p)
    h_naive = naive_films(case, p, x0)
    # The run does fly: the drive film rises well above its static value.
    assert h_production.max() > 3 * h_production.min()
    np.testing.assert_allclose(h_naive, h_production, rtol=0, atol=TOL * p.half_backlash[0])


def test_comparison_sees_a_small_physics_change(pair):
    case, p, x0, h_production = pair
    h_other = naive_films(case, p._replace(eta=p.eta * (1 + 1e-6)), x0)
    assert np.max(np.abs(h_other - h_production)) > 1e3 * TOL * p.half_backlash[0]


def test_naive_kernel_refuses_what_it_does_not_model():
    p = pack(resolve_case("transaxle"))
    with pytest.raises(ValueError, match="one mesh"):
        naive_pair.check_pair(p)
