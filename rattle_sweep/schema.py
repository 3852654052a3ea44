"""A small declarative checker for TOML tables: types, ranges, choices, unknown keys.

Every problem is collected (never the first only) as ``(dotted.path, message)``
so that a gearbox or study file gets one complete report.
"""

import math
import re
from dataclasses import dataclass, replace
from typing import Any

REQUIRED = object()
# Names become file and channel names (figures, spectra channels): keep them
# plain so that no name from a file can make a path escape its directory.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")
NAME_RULE = ("a name of 1-64 letters, digits, '_', '.', '+' or '-', starting with a letter "
             "or digit")


def plain_name(name: object) -> bool:
    """True for a name safe to use in file names (no separators, no '..')."""
    return isinstance(name, str) and NAME_PATTERN.fullmatch(name) is not None and ".." not in name


@dataclass(frozen=True)
class Field:
    """One key of a table.

    ``kind`` is ``float``, ``int``, ``str``, ``bool`` or ``list`` (of floats);
    ``low``/``high`` bound numbers (``open_low`` makes the lower bound strict);
    ``choices`` restricts strings; ``unit`` is shown in messages. ``per_item``
    (lists only) checks each item on its own and reports a bad one as
    ``path[i]``, one problem per bad item, instead of one for the whole list.
    ``why`` says why the bounds are where they are (the format's key tables).
    ``max_items`` bounds the length of a list.
    """

    kind: type
    default: object = REQUIRED
    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False
    choices: tuple[Any, ...] | None = None
    unit: str = ""
    per_item: bool = False
    why: str = ""
    max_items: int = 64

    def accepted(self) -> str:
        """Describe what is accepted, for error messages."""
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        name = {float: "a finite number", int: "an integer", str: "a string",
                bool: "true or false",
                list: f"a list of at most {self.max_items} finite numbers"}[self.kind]
        if self.low is None and self.high is None:
            return name
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        lb = "(" if self.open_low or self.low is None else "["
        rb = ")" if self.open_high or self.high is None else "]"
        unit = f" {self.unit}" if self.unit else ""
        return f"{name} in {lb}{lo}, {hi}{rb}{unit}"


def positive(unit: str = "", kind: type = float, default: object = REQUIRED,
             high: float | None = None, why: str = "") -> "Field":
    """A strictly positive number, at most ``high`` (a plausibility bound, said in ``why``)."""
    return Field(kind, default, low=0.0, open_low=True, high=high, unit=unit, why=why)


def _short(value: object, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters: a message stays one short line."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _in_range(field: Field, x: float) -> bool:
    if field.low is not None and (x < field.low or (field.open_low and x == field.low)):
        return False
    if field.high is not None and (x > field.high or (field.open_high and x == field.high)):
        return False
    return True


def check_value(field: Field, value: Any, path: str, problems: list[tuple[str, str]]) -> Any:
    """Return the converted value, or ``None`` after appending a problem."""
    bad = (path, f"got {_short(value)}; expected {field.accepted()}")
    if field.kind is bool:
        if not isinstance(value, bool):
            problems.append(bad)
            return None
        return value
    if field.kind is str:
        if not isinstance(value, str) or (field.choices and value not in field.choices):
            problems.append(bad)
            return None
        return value
    if field.kind is list and field.per_item:
        return _check_items(field, value, path, problems)
    if field.kind is list:
        if (not isinstance(value, list) or len(value) > field.max_items
                or not all(_is_number(v) for v in value)):
            problems.append(bad)
            return None
        values = [float(v) for v in value]
        if not all(math.isfinite(v) and _in_range(field, v) for v in values):
            problems.append(bad)
            return None
        return values
    if not _is_number(value) or (field.kind is int and not isinstance(value, int)):
        problems.append(bad)
        return None
    if not math.isfinite(value) or not _in_range(field, value):
        problems.append(bad)
        return None
    return field.kind(value)


def _check_items(field: Field, value: Any, path: str,
                 problems: list[tuple[str, str]]) -> list[float] | None:
    """A ``per_item`` list: the list of floats, or ``None`` after its problems.

    A value that is not a list (a tuple is accepted, for Python callers) is one
    problem at ``path``; otherwise each bad item is one problem at ``path[i]``.
    """
    if not isinstance(value, (list, tuple)) or len(value) > field.max_items:
        problems.append((path, f"got {_short(value)}; expected {field.accepted()}"))
        return None
    item = replace(field, kind=float, default=REQUIRED, per_item=False)
    values = [check_value(item, v, f"{path}[{i}]", problems) for i, v in enumerate(value)]
    return None if any(v is None for v in values) else values


def check_table(table: Any, fields: dict[str, Field], path: str,
                problems: list[tuple[str, str]]) -> dict[str, Any]:
    """Check ``table`` against ``fields``; return a dict with defaults filled in.

    Missing required keys, unknown keys and bad values are appended to
    ``problems``; a bad value is returned as ``None``.
    """
    if not isinstance(table, dict):
        problems.append((path, f"expected a table, got {type(table).__name__}"))
        return {name: None for name in fields}
    for key in table:
        if key not in fields:
            problems.append((f"{path}.{key}", "unknown key; accepted keys: "
                             + ", ".join(sorted(fields))))
    out = {}
    for name, field in fields.items():
        if name in table:
            out[name] = check_value(field, table[name], f"{path}.{name}", problems)
        elif field.default is REQUIRED:
            problems.append((f"{path}.{name}", f"missing; expected {field.accepted()}"))
            out[name] = None
        else:
            out[name] = field.default
    return out
