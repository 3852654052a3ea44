"""The pair model end to end: static state and start-up (its claims: tests/test_claims.py)."""

import numpy as np

from rattle_sweep.kernels import newmark
from rattle_sweep.kernels.layout import OK, W_H_DRIVE
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.solve import allocate, static_state, step_settings


def test_static_state_has_zero_residual_torque():
    case = resolve_case("pair", temperature_c=20.0)
    p = pack(case)
    x0, ok = static_state(p)
    assert ok
    acc = np.zeros(1)
    h = np.zeros((1, 2))
    newmark.evaluate(0.0, x0, np.zeros(1), p, acc, h, np.zeros((1, 2)))
    drag = np.pi * p.eta * p.petrov[0] * p.kin_ratio[0] * p.mean_speed
    assert abs(acc[0] * p.inertia[0]) < 1e-9 * drag  # torque residual vs the drag torque
    assert 0 < h[0, 0] < h[0, 1]  # the drive flank carries the drag


def _run_steps(case, n_steps, block=20):
    p = pack(case)
    x0, ok = static_state(p)
    assert ok
    out = allocate(p, n_steps // block)
    code = newmark.integrate(p, x0, step_settings(Solver(), 1e-6, n_steps, 0, block), out)
    assert code == OK
    return out.wheel[:, 0, W_H_DRIVE], x0, p


def test_static_start_has_no_transient_without_excitation():
    """Started at the t = 0 equilibrium, the film only follows the mesh-phase variation.

    The static state balances the film integrals at the mesh phase of t = 0
    (MODEL.md §7), while the running mean over a mesh period sees their cycle
    average: a start-up offset of a few % of the static film, which the
    rolling-film damping removes within a few tens of milliseconds.
    """
    quiet = {"excitation": {"accel_rad_s2": [0.0] * 5}}
    case = resolve_case("pair", temperature_c=20.0, gearbox_overrides=quiet)
    h, _, p = _run_steps(case, 100_000)
    per_mesh = 107  # samples of 20 µs in one 466.7 Hz mesh period
    mean = np.convolve(h, np.ones(per_mesh) / per_mesh, mode="valid")
    settled = mean[-1000:].mean()
    assert np.max(np.abs(mean - settled)) < 0.03 * h[0]  # 3 % of the static film (0.7 % of C_b)
    after_30ms = mean[1500:]
    assert np.max(np.abs(after_30ms - settled)) < 1e-3 * h[0]


def test_static_start_transient_with_excitation_is_small():
    case = resolve_case("pair", temperature_c=20.0, solver=Solver())
    h, _, p = _run_steps(case, 600_000)  # four engine cycles of 0.15 s
    cycle = 7500  # samples of 20 µs per engine cycle at 800 rpm
    first = h[:cycle]
    last = h[3 * cycle:4 * cycle]
    # The first cycle already follows the steady response within 2 % of the backlash.
    assert np.max(np.abs(first - last)) < 0.02 * 2 * p.half_backlash[0]


def test_compiled_jacobian_equals_python_central_differences():
    """The static solve's compiled Jacobian: the same central differences, bit for bit."""
    from rattle_sweep.kernels.statics import fd_jacobian
    from rattle_sweep.solve import evaluate

    p = pack(resolve_case("transaxle", temperature_c=40.0))
    x, _ = static_state(p)
    mass = np.concatenate([p.inertia, np.repeat(p.mass, 2)])
    steps = 1e-9 + 1e-6 * np.abs(x)
    expected = np.empty((x.size, x.size))
    for k in range(x.size):
        xp, xm = x.copy(), x.copy()
        xp[k] += steps[k]
        xm[k] -= steps[k]
        expected[:, k] = (evaluate(p, xp)[0] * mass - evaluate(p, xm)[0] * mass) / (2 * steps[k])
    assert np.array_equal(fd_jacobian(p, x, steps, mass), expected)
