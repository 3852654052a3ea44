"""Step control (Solver.step_error_tol): flank switches located inside the step, errors halved.

Reference: the same kernel at dt = 0.25 µs. Compared: the drive film at the
20 µs instants on the two-sided rattling pair (120 °C, flank switches), from
point samples (block = 1), so that the stored block means' quadrature does not
mask the integration error.
"""

import numpy as np
import pytest

from rattle_sweep.errors import InputError
from rattle_sweep.kernels import newmark
from rattle_sweep.kernels.layout import INFO_EVALUATIONS, OK, W_H_COAST, W_H_DRIVE
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.solve import allocate, static_state, step_settings

SPAN_S = 0.05


@pytest.fixture(scope="module")
def pair_120():
    p = pack(resolve_case("pair", temperature_c=120.0))
    x0, ok = static_state(p)
    assert ok
    return p, x0


def _film_at_20us(p, x0, dt, tol):
    n = int(round(SPAN_S / dt))
    out = allocate(p, n)
    code = newmark.integrate(p, x0, step_settings(Solver(step_error_tol=tol), dt, n, 0, 1), out)
    assert code == OK
    k = int(round(20e-6 / dt))
    return out.wheel[k - 1::k, 0, W_H_DRIVE], out.wheel[k - 1::k, 0, W_H_COAST], out.info[2] / n


def test_step_control_cuts_the_error_across_flank_switches(pair_120):
    p, x0 = pair_120
    ref_d, ref_c, _ = _film_at_20us(p, x0, 0.25e-6, 0.0)
    assert np.any(np.diff((ref_c < ref_d).astype(int)) != 0)  # the window has flank switches
    fixed, _, _ = _film_at_20us(p, x0, 10e-6, 0.0)
    controlled, _, evals = _film_at_20us(p, x0, 10e-6, 1e-4)
    err_fixed = np.mean(np.abs(fixed - ref_d))
    err_controlled = np.mean(np.abs(controlled[1:] - ref_d[1:]))
    assert err_controlled < 0.5 * err_fixed
    assert 1.0 < evals < 3.0  # refined only around switches and large estimates


def test_no_control_is_the_fixed_step(pair_120):
    p, x0 = pair_120
    a = _film_at_20us(p, x0, 10e-6, 0.0)[0]
    settings = step_settings(Solver(), 10e-6, int(round(SPAN_S / 10e-6)), 0, 1)
    assert settings.err_tol == 0.0
    out = allocate(p, settings.n_steps)
    newmark.integrate(p, x0, settings, out)
    assert np.array_equal(out.wheel[1::2, 0, W_H_DRIVE], a)
    # The count the kernel reports: at least one force evaluation a step, at most
    # max_iter (a count of 0 is how a dropped store showed, benchmarks/NOTES.md).
    assert 1.0 <= out.info[INFO_EVALUATIONS] / settings.n_steps <= settings.max_iter


def test_step_error_tol_range_is_checked():
    with pytest.raises(InputError, match="step_error_tol"):
        Solver(step_error_tol=0.5).check()
    assert Solver(step_error_tol=1e-4).check()


def test_fixed_step_case_ids_unchanged_by_the_option():
    a = resolve_case("pair", solver=Solver())
    b = resolve_case("pair", solver=Solver(step_error_tol=1e-4))
    assert "step_error_tol" not in a.parameters["solver"]
    assert a.case_id != b.case_id
