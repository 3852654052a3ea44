"""Gearbox fields named by a dotted path, as sweep axes and sampled parameters.

``meshes.5th.backlash_um`` is the key ``backlash_um`` of the entry ``5th`` of the
named-entry table ``[meshes]``; ``excitation.scale`` a key of a single table.
``*`` (or any ``fnmatch`` pattern) in the entry matches every entry:
``journals.*.clearance_um``. A value is never checked here: it is deep-merged
into the gearbox table as an override and the result goes through
:func:`~rattle_sweep.gearbox.parse_gearbox`, the path a gearbox file takes, so
every bound of the schema (and every cross-check) applies to an axis as it
applies to a file. This module only says which keys exist and are numbers.

Which tables have which keys comes from the gearbox schema: the named-entry
tables of ``gearbox.schema.SECTIONS``, ``[excitation]`` (by its kind),
``[model]``, ``[lubricant]``, and any other top-level table ``X`` whose keys
are declared as ``gearbox.schema.X_FIELDS`` (``[driveline]`` once it exists).
"""

import fnmatch
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from .errors import InputError

if TYPE_CHECKING:
    from .schema import Field

NUMERIC = (float, int)


def is_path(name: object) -> bool:
    """True for a dotted gearbox path (the named axes have no dot)."""
    return isinstance(name, str) and "." in name


def _single_tables(table: dict[str, Any]) -> dict[str, dict[str, "Field"]]:
    """``{table name: fields}`` of the gearbox's single (not named-entry) tables."""
    from .excitation import MEASURED_FIELDS, ORDER_FIELDS
    from .gearbox.schema import CASING_FIELDS, DRIVELINE_FIELDS, MODEL_FIELDS
    from .lubricant import LUBRICANT_FIELDS

    exc = table.get("excitation")
    exc = exc if isinstance(exc, dict) else {}
    return {"excitation": MEASURED_FIELDS if exc.get("kind") == "measured" else ORDER_FIELDS,
            "model": MODEL_FIELDS, "lubricant": LUBRICANT_FIELDS,
            "driveline": DRIVELINE_FIELDS, "casing": CASING_FIELDS}


def _numeric_keys(fields: dict[str, "Field"]) -> list[str]:
    return sorted(k for k, f in fields.items() if f.kind in NUMERIC)


def expand(table: dict[str, Any],
           pattern: str) -> list[tuple[tuple[str, str | None, str], "Field"]]:
    """The concrete paths a pattern names in ``table``, with their schema Field.

    Returns ``[((section, entry or None, key), Field), ...]`` (at least one).
    Raises InputError, one problem naming ``pattern`` and what is accepted, for
    an unknown table, entry or key, or a key that is not a number.
    """
    from .gearbox.schema import SECTIONS

    parts = pattern.split(".") if isinstance(pattern, str) else []
    section = parts[0] if parts else ""
    singles = _single_tables(table)
    tables = sorted([*SECTIONS, *singles])
    if len(parts) < 2 or section not in tables:
        raise InputError((pattern, "not a gearbox field path; expected TABLE.ENTRY.KEY "
                          f"(named-entry tables: {', '.join(SECTIONS)}) or TABLE.KEY "
                          f"(single tables: {', '.join(singles)})"))
    if section in SECTIONS:
        fields = SECTIONS[section]
        if len(parts) < 3:
            raise InputError((pattern, f"expected {section}.ENTRY.KEY (ENTRY a name or *), "
                              f"KEY one of {', '.join(_numeric_keys(fields))}"))
        entry, key = ".".join(parts[1:-1]), parts[-1]
        known = list(table.get(section, {}) or {})
        entries = [e for e in known if fnmatch.fnmatchcase(e, entry)]
        if not entries:
            raise InputError((pattern, f"{entry!r} matches no entry of [{section}]; accepted: "
                              + ", ".join([*known, "*"])))
    else:
        fields = singles[section]
        entry, key, entries = None, ".".join(parts[1:]), [None]
    field = fields.get(key)
    where = f"[{section}]" if entry is None else f"a [{section}] entry"
    if field is None:
        raise InputError((pattern, f"{key!r} is not a key of {where}; accepted numeric keys: "
                          + ", ".join(_numeric_keys(fields))))
    if field.kind not in NUMERIC:
        kind = {str: "a string", bool: "true or false", list: "a list"}.get(field.kind, "")
        raise InputError((pattern, f"{key!r} is {kind}, not a number; accepted numeric keys "
                          f"of {where}: " + ", ".join(_numeric_keys(fields))))
    return [((section, e, key), field) for e in entries]


def field_of(table: dict[str, Any], pattern: str) -> "Field":
    """The schema Field of the key a pattern names (the same for every match)."""
    return expand(table, pattern)[0][1]


def _typed(field: "Field", value: float) -> float:
    """An integral value for an integer key (a range gives floats); else as given."""
    if field.kind is int and isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def overrides(table: dict[str, Any], values: Mapping[str, float]) -> dict[str, Any]:
    """The override table that sets every ``{pattern: value}`` in ``table``.

    Deep-merged over the gearbox table, it gives the gearbox the values
    describe; nothing is checked but that the paths exist and are numbers.
    """
    out: dict[str, Any] = {}
    for pattern, value in values.items():
        for (section, entry, key), field in expand(table, pattern):
            target = out.setdefault(section, {})
            if entry is not None:
                target = target.setdefault(entry, {})
            target[key] = _typed(field, value)
    return out


__all__ = ["expand", "field_of", "is_path", "overrides"]


def flatten(table: object, prefix: str = "") -> dict[str, Any]:
    """``{"journals": {"W1": {"clearance_um": v}}}`` -> ``{"journals.W1.clearance_um": v}``.

    Not a table: ``{}`` (the caller reports its type).
    """
    if not isinstance(table, dict):
        return {}
    out = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out
