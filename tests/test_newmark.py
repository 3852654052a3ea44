"""The Newmark update on a linear oscillator: closed forms, order, energy."""

import math

import numpy as np
import pytest

from rattle_sweep.kernels.oscillator import integrate_oscillator

M, K = 0.2, 8.0e5  # kg, N/m: ~318 Hz, the order of a film mode
OMEGA_N = math.sqrt(K / M)


def run(dt, n, beta=1 / 6, gamma=0.5, c=0.0, force=0.0, omega=0.0, x0=1e-6, v0=0.0):
    x = np.empty(n)
    v = np.empty(n)
    evals = integrate_oscillator(M, c, K, force, omega, x0, v0, dt, n, beta, gamma, 1e-12, 50,
                                 x, v)
    t = dt * np.arange(1, n + 1)
    return t, x, v, evals


def forced_exact(t, c, force, omega, x0, v0):
    """Closed-form response of m x'' + c x' + k x = F sin(w t), underdamped."""
    zeta = c / (2 * math.sqrt(K * M))
    wd = OMEGA_N * math.sqrt(1 - zeta**2)
    amp = force / math.hypot(K - M * omega**2, c * omega)
    lag = math.atan2(c * omega, K - M * omega**2)
    xp0, vp0 = -amp * math.sin(lag), amp * omega * math.cos(lag)
    a = x0 - xp0
    b = (v0 - vp0 + zeta * OMEGA_N * a) / wd
    return (np.exp(-zeta * OMEGA_N * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))
            + amp * np.sin(omega * t - lag))


@pytest.mark.parametrize("beta", [1 / 6, 1 / 4])
def test_free_vibration_matches_cosine_and_is_second_order(beta):
    periods = 10
    errors = []
    for dt in (4e-6, 2e-6, 1e-6):
        n = int(round(periods * 2 * math.pi / OMEGA_N / dt))
        t, x, _, _ = run(dt, n, beta=beta)
        errors.append(np.max(np.abs(x - 1e-6 * np.cos(OMEGA_N * t))) / 1e-6)
    # omega dt = 0.008 at 4 µs: the phase error is ~ (omega dt)^2 periods.
    assert errors[-1] < 1e-3
    for coarse, fine in zip(errors, errors[1:]):
        assert 3.7 < coarse / fine < 4.3  # second order: halving dt quarters the error


def test_forced_damped_response_matches_closed_form():
    c = 0.05 * 2 * math.sqrt(K * M)  # 5 % damping
    omega = 2 * math.pi * 466.67  # a mesh frequency above resonance
    dt = 1e-6
    n = 40_000
    t, x, _, _ = run(dt, n, c=c, force=2.0, omega=omega, x0=0.0)
    exact = forced_exact(t, c, 2.0, omega, 0.0, 0.0)
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(x - exact)) < 2e-4 * scale


def test_undamped_energy_conserved():
    dt = 2e-6
    n = int(round(200 * 2 * math.pi / OMEGA_N / dt))
    energy0 = 0.5 * K * 1e-12
    # Average acceleration (beta = 1/4) conserves a linear oscillator's energy exactly.
    _, x, v, _ = run(dt, n, beta=0.25)
    energy = 0.5 * M * v**2 + 0.5 * K * x**2
    assert np.max(np.abs(energy / energy0 - 1)) < 1e-9
    # Linear acceleration (beta = 1/6): bounded O((omega dt)^2) oscillation, no drift.
    _, x, v, _ = run(dt, n, beta=1 / 6)
    energy = 0.5 * M * v**2 + 0.5 * K * x**2
    wobble = np.abs(energy / energy0 - 1)
    assert wobble.max() < (OMEGA_N * dt) ** 2
    first, last = wobble[: n // 10].max(), wobble[-n // 10:].max()
    assert last < 1.01 * first


def test_linear_acceleration_unstable_beyond_its_bound():
    # beta = 1/6 is stable for omega dt < 2 sqrt(3); the kernel's dt bound relies on it.
    dt = 3.6 / OMEGA_N
    _, x, _, _ = run(dt, 400, beta=1 / 6)
    assert not np.all(np.abs(x) < 1e-3)


def test_predictor_needs_few_iterations():
    dt = 1e-6
    n = 20_000
    _, _, _, evals = run(dt, n, c=10.0, force=1.0, omega=2 * math.pi * 100)
    assert evals / n <= 2.5
