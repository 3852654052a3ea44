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
