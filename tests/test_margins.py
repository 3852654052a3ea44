"""The margin search (MODEL.md §13) on synthetic criteria: exact edges, few evaluations."""

import pytest

from rattle_sweep.margins import GRID, Margin, margin, memoised


def interval(lo, hi):
    return memoised(lambda s: lo <= s <= hi)


@pytest.mark.parametrize("lo, hi", [(0.83, 1.27), (0.95, 1.6), (0.6, 1.05), (0.71, 1.93)])
def test_bisection_finds_each_edge_to_one_percent(lo, hi):
    holds = interval(lo, hi)
    m = margin(holds)
    # the reported edges hold, and lie within 1 % inside the true edges
    assert holds(m.low) and holds(m.high)
    assert lo <= m.low <= lo * 1.01 and hi / 1.01 <= m.high <= hi
    assert m.holds == (lo <= 0.9 and hi >= 1.1)
    # 7 grid points at most, and ~5 bisection steps per edge in a grid cell
    assert len(holds.seen) <= len(GRID) + 2 * 6


def test_open_ends_and_a_failure_at_one():
    assert margin(interval(0.1, 10.0)) == Margin(0.5, 2.0, True, True)
    assert margin(interval(0.1, 10.0)).text() == "≤ 0.50×–2.00×+"
    m = margin(interval(1.2, 1.8))
    assert m.low is None and not m.holds and m.text() == "fails at 1.0×"
    assert m.as_list() is None


def test_only_the_run_containing_one_counts():
    # holds at 0.5 and around 1 but not at 0.7: the interval starts above 0.7
    holds = memoised(lambda s: s < 0.55 or 0.8 <= s <= 1.3)
    m = margin(holds)
    assert 0.8 <= m.low <= 0.81 and 1.29 <= m.high <= 1.3 and not m.low_open


def test_fragile_when_the_interval_misses_0_9_or_1_1():
    assert not margin(interval(0.93, 1.5)).holds
    assert not margin(interval(0.7, 1.08)).holds
    assert margin(interval(0.89, 1.11)).holds


def test_criteria_with_edges_in_one_grid_cell_share_the_midpoints():
    calls = []

    def run(scale):  # stands for the studies at one scale, shared by two criteria
        calls.append(round(scale, 9))
        return scale

    cache = {}

    def shared(scale):
        key = round(scale, 9)
        if key not in cache:
            cache[key] = run(scale)
        return cache[key]

    margin(memoised(lambda s: 0.8 <= shared(s) <= 1.2))
    first = len(calls)
    margin(memoised(lambda s: 0.8 <= shared(s) <= 1.25))  # same low edge, high in same cell
    new = calls[first:]
    # the grid and the whole lower edge are reused: only the upper edge's steps are new
    assert 0 < len(new) <= 5 and all(1.1 < s < 1.4 for s in new)
