"""The text forms of a study request: the CLI's arguments, parsed as the library's records.

Each parser raises :class:`~rattle_sweep.errors.InputError` with the one line
the CLI prints (``error: <field>: <message>``), so the CLI and a Python caller
see the same errors:

================== ========================================= ============================
parser             text                                       gives
================== ========================================= ============================
``parse_range``    ``20:80:5``, ``20,39.4,80``                a list of canonical floats
``parse_axes``     ``temperature=20:80:10`` (``grid``)        {keyword or path: values}
``parse_fixed``    ``meshes.5th.backlash_um=90`` (``--set``)  {keyword or path: value}
``parse_span``     ``20:80`` (``onset``)                      (low, high)
``parse_wheels``   ``all``, ``W1,W5`` (``--wheel``)           a tuple of wheels, or None
``parse_params``   ``PATH~uniform(a,b)`` (``--param``)        a tuple of ``Param``
================== ========================================= ============================
"""

from collections.abc import Iterable, Sequence

from .axes import AXES, axis_keyword
from .errors import InputError
from .ranges import parse_range
from .sampling import Param, parse_param


def parse_axes(items: Sequence[str], option: str = "grid") -> dict[str, list[float]]:
    """``AXIS=RANGE`` items as ``{case keyword or path: values}``, in their order."""
    parsed: dict[str, list[float]] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep:
            raise InputError((option, f"{item!r}: expected AXIS=RANGE with AXIS one of "
                              f"{', '.join(AXES)} or a gearbox field path "
                              "(meshes.5th.backlash_um=50:150:25)"))
        keyword = axis_keyword(name.strip(), option)
        if keyword in parsed:
            raise InputError((option, f"axis {name!r} given twice"))
        parsed[keyword] = parse_range(text, name.strip())
    return parsed


def parse_fixed(items: Iterable[str] | None, temperature_c: float | None = None,
                option: str = "set") -> dict[str, float]:
    """``AXIS=VALUE`` items (and a fixed temperature) as one point of case keywords."""
    fixed = {} if temperature_c is None else {"temperature_c": float(temperature_c)}
    for item in items or []:
        name, sep, text = item.partition("=")
        values = parse_range(text, name.strip()) if sep else []
        if len(values) != 1:
            raise InputError((option, f"{item!r}: expected AXIS=VALUE with one number"))
        keyword = axis_keyword(name.strip(), option)
        if keyword in fixed:
            raise InputError((option, f"{name!r} given twice"))
        fixed[keyword] = values[0]
    return fixed


def parse_span(text: str | None, option: str = "range") -> tuple[float, float]:
    """``LOW:HIGH`` as two floats, ``LOW < HIGH``."""
    parts = (text or "").split(":")
    if len(parts) != 2:
        raise InputError((option, f"{text!r}: expected LOW:HIGH, e.g. 20:80"))
    low, high = (parse_range(p, option)[0] for p in parts)
    if not low < high:
        raise InputError((option, f"{text!r}: expected LOW < HIGH"))
    return low, high


def parse_wheels(text: str | None, option: str = "wheel") -> tuple[str, ...] | None:
    """``all`` (or nothing) as None, else a comma list of wheels, each once."""
    if text is None or text.strip() == "all":
        return None
    wheels = [w.strip() for w in text.split(",") if w.strip()]
    if not wheels:
        raise InputError((option, f"got {text!r}; expected all or a comma list of wheels"))
    twice = sorted({w for w in wheels if wheels.count(w) > 1})
    if twice:
        raise InputError((option, f"{', '.join(twice)} given twice; expected each wheel once"))
    return tuple(wheels)


def parse_params(items: Iterable[str], option: str = "param") -> tuple[Param, ...]:
    """``PATH~uniform(a,b)`` / ``PATH~normal(mean,sd)`` items (their bounds come at planning)."""
    return tuple(parse_param(p, option) for p in items)


__all__ = ["parse_range", "parse_axes", "parse_fixed", "parse_span", "parse_wheels",
           "parse_params", "axis_keyword"]
