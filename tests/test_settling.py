"""The settling check (MODEL.md §7 as completed in docs/numerics.md), on constructed films."""

import numpy as np

from rattle_sweep.model import resolve_case
from rattle_sweep.solve import settled

CASE = resolve_case("pair")  # 800 rpm: an engine cycle is 0.15 s = 7500 samples of 20 µs
STORE_DT = 20e-6
CYCLE = 7500
SETTLE = 4 * CYCLE
HALF_GAP = 39.5e-6


def films(values):
    """A (n, 1, 8) stored-channel array whose h_drive is ``values``."""
    wheel = np.zeros((len(values), 1, 8))
    wheel[:, 0, 0] = values
    return wheel


def test_steady_film_is_settled():
    h = np.full(SETTLE + 8 * CYCLE, 20e-6)
    assert settled(CASE, films(h), SETTLE, STORE_DT) == (True, "")


def test_a_drifting_film_is_not_settled():
    t = np.arange(SETTLE + 8 * CYCLE) * STORE_DT
    h = 20e-6 + 5e-6 * np.exp(-t / 0.3)  # still 1.7 µm off at the end of settling
    assert settled(CASE, films(h), SETTLE, STORE_DT) == (False, "W5")


def test_stationary_chaos_is_settled_but_a_jump_out_of_it_is_not():
    rng = np.random.default_rng(3)
    # Cycle means wandering by ~3 % of half the backlash, as a chaotic wheel's do.
    means = 20e-6 + 1.2e-6 * rng.standard_normal(12)
    h = np.repeat(means, CYCLE)
    assert settled(CASE, films(h), SETTLE, STORE_DT)[0]
    h[SETTLE - CYCLE:SETTLE] += 15e-6  # a last settling cycle far from every stationary one
    assert not settled(CASE, films(h), SETTLE, STORE_DT)[0]


DAMPER = resolve_case("pair", gearbox_overrides={"driveline": {"kind": "damper"}})


def windup(values):
    """A (n, 4) driveline block-mean array whose damper angle θ is ``values``."""
    from rattle_sweep.kernels import layout

    out = np.zeros((len(values), len(layout.DRIVELINE_CHANNELS)))
    out[:, layout.DL_ANGLE] = values
    return out


def test_a_drifting_damper_is_not_settled_while_the_wheel_is():
    # Issue 21 item 7: settled() looked at the wheels' films only.
    n = SETTLE + 8 * CYCLE
    t = np.arange(n) * STORE_DT
    theta1 = DAMPER.gearbox.driveline.theta1
    h = np.full(n, 20e-6)
    drifting = 0.5 * theta1 + 0.1 * theta1 * np.exp(-t / 0.3)  # 1 % of θ1 is 0.01 x 1
    assert settled(DAMPER, films(h), SETTLE, STORE_DT) == (True, "")
    assert settled(DAMPER, films(h), SETTLE, STORE_DT, np.zeros((n, 0, 3)),
                   windup(drifting)) == (False, "input")
    steady = np.full(n, 0.5 * theta1)
    assert settled(DAMPER, films(h), SETTLE, STORE_DT, np.zeros((n, 0, 3)),
                   windup(steady)) == (True, "")


def test_a_drifting_shaft_is_not_settled():
    case = resolve_case("transaxle")
    lateral = [f"{s.name}.{ax}" for s in case.gearbox.shafts if s.lateral for ax in "xy"]
    nw = len(case.gearbox.wheels)
    n = SETTLE + 8 * CYCLE
    t = np.arange(n) * STORE_DT
    wheel = np.zeros((n, nw, 8))
    wheel[:, :, 0] = 20e-6
    shaft = np.zeros((n, len(lateral), 3))
    assert settled(case, wheel, SETTLE, STORE_DT, shaft, np.zeros((n, 4)))[0]
    shaft[:, 1, 0] = 5e-6 * np.exp(-t / 0.3)  # far more than 1 % of the smallest half gap
    assert settled(case, wheel, SETTLE, STORE_DT, shaft, np.zeros((n, 4))) == (False, lateral[1])
