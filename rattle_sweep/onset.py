"""Rattle onset: where each wheel's RR max crosses 1 along one axis (``rattle-sweep onset``).

A coarse grid over the range brackets every crossing (adjacent grid points on
either side of RR = 1), then each bracket is halved until it is no wider than
the tolerance. Every bisection round evaluates all brackets' midpoints at once
(one case gives every wheel's RR max, so wheels share cases). Values are
rounded to 12 significant digits, so a rerun plans the same points, hence the
same case ids, and a resumed search recomputes nothing it had finished.

RR max need not be monotone (the motion can be chaotic): a wheel whose coarse
grid shows several sign changes is reported with each crossing, and one that
never crosses is reported as rattling or quiet throughout, never forced into a
single number. Crossings closer together than the coarse grid's step can hide
each other: the grid's step is the resolution of that check.
"""

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .errors import InputError
from .ranges import canonical
from .reference import RATTLE_RR

RROf = Mapping[float, Mapping[str, float]]  # axis value -> {wheel: RR max}

DEFAULT_COARSE = 7  # coarse grid points: 20:80 °C -> every 10 °C
MAX_COARSE = 1000
TEMPERATURE_TOL_C = 0.5
RELATIVE_TOL = 0.01  # default tolerance of other axes: 1 % of the searched range
MAX_ROUNDS = 60
CROSSES, NEVER, MANY, UNRESOLVED = ("crosses", "never crosses", "crosses more than once",
                                    "unresolved")


def default_tol(key: str, low: float, high: float) -> float:
    """0.5 °C for temperature; 1 % of the range for every other axis."""
    return TEMPERATURE_TOL_C if key == "temperature_c" else RELATIVE_TOL * (high - low)


def check_search(low: float, high: float, tol: float, coarse: int) -> None:
    """InputError naming the bad setting of a search."""
    if not (math.isfinite(low) and math.isfinite(high) and low < high
            and math.isfinite(high - low)):
        raise InputError(("range", f"got {low:g}:{high:g}; expected LOW:HIGH with LOW < HIGH "
                          "and a finite width"))
    if not (isinstance(tol, (int, float)) and math.isfinite(tol)
            and (high - low) * 1e-9 < tol <= high - low):
        raise InputError(("tol", f"got {tol!r}; expected a tolerance in "
                          f"({(high - low) * 1e-9:g}, {high - low:g}] (the range's width)"))
    if not (isinstance(coarse, int) and 2 <= coarse <= MAX_COARSE):
        raise InputError(("coarse", f"got {coarse!r}; expected 2 to {MAX_COARSE} grid points"))


def coarse_grid(low: float, high: float, n: int) -> list[float]:
    """``n`` evenly spaced canonical values from ``low`` to ``high``."""
    return [canonical(low + (high - low) * k / (n - 1)) for k in range(n)]


@dataclass
class Bracket:
    """One crossing of one wheel: RR max is on either side of 1 at ``low`` and ``high``."""

    wheel: str
    low: float
    high: float
    status: str = CROSSES

    def width(self) -> float:
        """``high - low``."""
        return self.high - self.low


def _rattles(rr: float) -> bool:
    return rr > RATTLE_RR


def brackets_of(values: Iterable[float], rr_of: RROf, wheel: str) -> list[Bracket]:
    """The crossings on a grid: adjacent finite points on either side of RR = 1."""
    finite = [v for v in values if math.isfinite(rr_of[v].get(wheel, math.nan))]
    return [Bracket(wheel, a, b) for a, b in zip(finite, finite[1:])
            if _rattles(rr_of[a][wheel]) != _rattles(rr_of[b][wheel])]


def search(evaluate: Callable[[list[float]], RROf], low: float, high: float, tol: float,
           coarse: int = DEFAULT_COARSE, wheels: Sequence[str] | None = None
           ) -> tuple[list[dict[str, Any]], dict[float, Mapping[str, float]]]:
    """Find every wheel's crossings of RR max = 1 in ``[low, high]``.

    ``evaluate(values)`` returns ``{value: {wheel: RR max}}`` for a list of
    axis values (NaN for a case that failed). Returns ``(rows, rr_of)``: the
    rows of the onsets table (:func:`rows`) and every value evaluated.
    """
    check_search(low, high, tol, coarse)
    grid = coarse_grid(low, high, coarse)
    rr_of = dict(evaluate(grid))
    known = list(dict.fromkeys(w for v in grid for w in rr_of[v]))
    if wheels is None:
        wheels = known
    unknown = [w for w in wheels if w not in known]
    if unknown and known:
        raise InputError(("wheel", f"{', '.join(unknown)}: not a wheel of this gearbox; "
                          f"accepted: all, {', '.join(known)}"))
    brackets = [b for w in wheels for b in brackets_of(grid, rr_of, w)]
    for _ in range(MAX_ROUNDS):
        open_ = [b for b in brackets if b.status == CROSSES and b.width() > tol]
        if not open_:
            break
        mids = list(dict.fromkeys(canonical(0.5 * (b.low + b.high)) for b in open_))
        rr_of.update(evaluate([m for m in mids if m not in rr_of]))
        for b in open_:
            mid = canonical(0.5 * (b.low + b.high))
            if mid in (b.low, b.high):  # no representable midpoint left
                b.status = UNRESOLVED
                continue
            rr_mid = rr_of[mid].get(b.wheel, math.nan)
            if not math.isfinite(rr_mid):
                b.status = UNRESOLVED  # the midpoint case failed: keep the bracket
            elif _rattles(rr_mid) == _rattles(rr_of[b.low][b.wheel]):
                b.low = mid
            else:
                b.high = mid
    return rows(wheels, grid, brackets, rr_of, low, high), rr_of


def rows(wheels: Iterable[str], grid: Sequence[float], brackets: Sequence[Bracket], rr_of: RROf,
         low: float, high: float) -> list[dict[str, Any]]:
    """One row per crossing (or one per wheel that never crosses)."""
    out = []
    for wheel in wheels:
        found = [b for b in brackets if b.wheel == wheel]
        coarse = [rr_of[v].get(wheel, math.nan) for v in grid]
        finite = [r for r in coarse if math.isfinite(r)]
        failed = [v for v, r in zip(grid, coarse) if not math.isfinite(r)]
        note = f"failed cases at {', '.join(f'{v:g}' for v in failed)}" if failed else ""
        if not found:
            side = ("no finished case" if not finite else
                    "rattles throughout" if all(_rattles(r) for r in finite) else
                    "quiet throughout")
            out.append({"wheel": wheel, "onset": math.nan, "bracket_low": low,
                        "bracket_high": high, "status": NEVER, "crossing": 0, "crossings": 0,
                        "direction": side, "rr_low": math.nan, "rr_high": math.nan,
                        "note": note})
            continue
        status = CROSSES if len(found) == 1 else MANY
        for k, b in enumerate(found, 1):
            ra, rb = rr_of[b.low][wheel], rr_of[b.high][wheel]
            # Linear interpolation of RR = 1 inside the final bracket.
            onset = b.low + (1.0 - ra) * (b.high - b.low) / (rb - ra)
            out.append({"wheel": wheel, "onset": onset, "bracket_low": b.low,
                        "bracket_high": b.high,
                        "status": UNRESOLVED if b.status == UNRESOLVED else status,
                        "crossing": k, "crossings": len(found),
                        "direction": "rattles above" if rb > ra else "rattles below",
                        "rr_low": ra, "rr_high": rb, "note": note})
    return out


__all__ = ["search", "rows", "coarse_grid", "default_tol", "check_search", "DEFAULT_COARSE",
           "CROSSES", "NEVER", "MANY", "UNRESOLVED"]
