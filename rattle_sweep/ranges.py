"""The range grammar of sweep axes: ``start:stop:step`` or a comma list.

``20:80:5`` is 20, 25, ..., 80 (the stop is included when it lies on the grid,
to 1e-9 of the step); ``-20:40:10`` works; ``20,39.4,80`` lists values. Values
are canonicalised (rounded to 12 significant digits) so that ``0.1 * 3`` and
``0.3`` hash to the same case.
"""

import math

from .errors import InputError

GRID_TOLERANCE = 1e-9  # of the step
MAX_VALUES = 100_000


def canonical(value: float) -> float:
    """Round to 12 significant digits (then -0.0 becomes 0.0)."""
    return float(f"{value:.12g}") + 0.0


def _number(text: str, field: str, what: str) -> float:
    if not text.isascii():  # float() reads '２０' and '٢٠' too: not what anyone typed
        raise InputError((field, f"{what} {text!r} has non-ASCII characters; expected digits "
                          "0-9, a sign, a point or an exponent"))
    try:
        value = float(text)
    except ValueError:
        raise InputError((field, f"{what} {text!r} is not a number; expected "
                          "start:stop:step (e.g. 20:80:5) or a comma list (20,40,80)")) from None
    if not math.isfinite(value):
        raise InputError((field, f"{what} {text!r} is not finite; expected a finite number"))
    return value


def parse_range(text: str, field: str = "range") -> list[float]:
    """Parse a range into a list of canonical floats (raises InputError)."""
    text = text.strip()
    if not text:
        raise InputError((field, "empty range; expected start:stop:step or a comma list"))
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise InputError((field, f"{text!r}: expected start:stop:step with three numbers"))
        start, stop, step = (_number(p.strip(), field, name)
                             for p, name in zip(parts, ("start", "stop", "step")))
        if step <= 0:
            raise InputError((field, f"{text!r}: step must be positive"))
        if stop < start:
            raise InputError((field, f"{text!r}: stop {stop:g} is below start {start:g}; "
                              "expected start <= stop"))
        steps = (stop - start) / step  # inf for 0:1:5e-324, or -1e308:1e308:1
        count = math.floor(steps + GRID_TOLERANCE) + 1 if math.isfinite(steps) else math.inf
        if count > MAX_VALUES:
            raise InputError((field, f"{text!r} gives {count:.6g} values; at most {MAX_VALUES}"))
        grid = (start + k * step for k in range(int(count)))  # count is an int here
        # A grid point meant to be 0 (-0.3:0.3:0.1) is 0, not 5.55e-17.
        return [0.0 if abs(v) <= GRID_TOLERANCE * step else canonical(v) for v in grid]
    parts = [p.strip() for p in text.split(",")]
    if parts[-1] == "" and len(parts) > 1:  # a trailing comma, as Python and TOML allow
        parts.pop()
    if "" in parts:
        raise InputError((field, f"{text!r} has an empty item; expected values separated by "
                          "single commas (20,40,80)"))
    values = [_number(p, field, "value") for p in parts]
    unique = list(dict.fromkeys(canonical(v) for v in values))
    return unique
