"""Amplitude margins of a criterion (MODEL.md §13): the scale interval over which it holds.

A criterion is judged at an excitation amplitude scale ``s`` (every order
scaled together). Its *margin* is the interval of scales around the calibrated
1.0× over which it holds, searched in 0.5×–2×: a coarse geometric grid first
(shared by every criterion, so one run of each study serves them all), then a
geometric bisection of each edge of the holding run that contains 1.0×, until
the bracket is within ``rel_tol`` (1 %). The reported edges are the outermost
scales *seen to hold*, so the interval never claims more than was run.

``holds(scale)`` is expected to be memoised by its caller (the cases behind it
are content-hashed, so a repeated scale is free anyway); the midpoints are
deterministic, so criteria whose edges fall in the same grid cell share them.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

LOW, HIGH = 0.5, 2.0  # the searched amplitude scales
GRID = (0.5, 0.7, 0.9, 1.0, 1.1, 1.4, 2.0)  # coarse, geometric-ish, holds 0.9 and 1.1
REL_TOL = 0.01  # bisection to 1 %
ROBUST = (0.9, 1.1)  # a margin containing these is a hold


@dataclass(frozen=True)
class Margin:
    """The holding interval around 1.0× (``None`` edges: it fails at 1.0×)."""

    low: float | None
    high: float | None
    low_open: bool = False  # holds down to the searched edge 0.5× (may hold below)
    high_open: bool = False  # holds up to 2× (may hold above)

    @property
    def holds(self) -> bool:
        """The interval contains 0.9×–1.1×."""
        return (self.low is not None and self.high is not None
                and self.low <= ROBUST[0] and self.high >= ROBUST[1])

    def text(self) -> str:
        """E.g. ``0.93×–1.62×``, ``≤ 0.5×–2×+``, or ``fails at 1.0×``."""
        if self.low is None:
            return "fails at 1.0×"
        lo = ("≤ " if self.low_open else "") + f"{self.low:.2f}×"
        hi = f"{self.high:.2f}×" + ("+" if self.high_open else "")
        return f"{lo}–{hi}"

    def as_list(self) -> list[float | None] | None:
        """``[low, high]`` for JSON (``None`` when it fails at 1.0×)."""
        return None if self.low is None else [self.low, self.high]


def _bisect(holds: Callable[[float], bool], good: float, bad: float, rel_tol: float) -> float:
    """The outermost scale seen to hold between ``good`` (holds) and ``bad`` (fails)."""
    while max(good, bad) / min(good, bad) > 1.0 + rel_tol:
        mid = math.sqrt(good * bad)
        if holds(mid):
            good = mid
        else:
            bad = mid
    return good


def margin(holds: Callable[[float], bool], rel_tol: float = REL_TOL,
           grid: tuple = GRID) -> Margin:
    """The interval of scales around 1.0× over which ``holds`` is true (see module doc)."""
    grid = tuple(sorted(grid))
    i = grid.index(1.0)
    if not holds(1.0):
        return Margin(None, None)
    lo = i
    while lo > 0 and holds(grid[lo - 1]):
        lo -= 1
    hi = i
    while hi < len(grid) - 1 and holds(grid[hi + 1]):
        hi += 1
    low = grid[0] if lo == 0 else _bisect(holds, grid[lo], grid[lo - 1], rel_tol)
    high = grid[-1] if hi == len(grid) - 1 else _bisect(holds, grid[hi], grid[hi + 1], rel_tol)
    return Margin(low, high, low_open=lo == 0, high_open=hi == len(grid) - 1)


def memoised(holds: Callable[[float], bool]) -> Callable[[float], bool]:
    """``holds`` evaluated once per scale (rounded to 1e-9), with ``.calls`` counting runs."""
    seen: dict[float, bool] = {}

    def wrapped(scale: float) -> bool:
        key = round(scale, 9)
        if key not in seen:
            seen[key] = bool(holds(scale))
        return seen[key]

    wrapped.seen = seen  # type: ignore[attr-defined]
    return wrapped
