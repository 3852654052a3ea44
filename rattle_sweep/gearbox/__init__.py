"""The gearbox file format (TOML): schema, records, reading (MODEL.md §1, §3, §10).

A gearbox is a graph: **bodies** (the prescribed ``input`` and loose wheels),
**shafts** (fixed, or lateral with two DOF), **meshes** (driver -> driven),
**journals** (a wheel on its shaft) and **bearings** (shaft supports), plus the
lubricant, the excitation and model options. Units are in the key names. The
format is documented in ``docs/gearbox-format.md``; the built-ins live in
``rattle_sweep/gearboxes/*.toml``.

======= ===============================================================
module  job
======= ===============================================================
schema  the keys of every table: types, units, ranges, defaults
records the validated gearbox as frozen records in SI
reading TOML or table -> checked -> records; every problem at once
======= ===============================================================
"""

from .reading import (
    builtin_names,
    builtin_text,
    deep_merge,
    load_gearbox,
    parse_gearbox,
    practical_min_shift,
    read_gearbox_table,
)
from .records import INPUT, Bearing, Gearbox, Journal, Mesh, ModelOptions, Shaft, Wheel
from .schema import (
    BEARING_FIELDS,
    BODY_FIELDS,
    JOURNAL_FIELDS,
    MESH_FIELDS,
    MODEL_FIELDS,
    SECTIONS,
    SHAFT_FIELDS,
    TOP_FIELDS,
)

__all__ = ["BEARING_FIELDS", "BODY_FIELDS", "INPUT", "JOURNAL_FIELDS", "MESH_FIELDS",
           "MODEL_FIELDS", "SECTIONS", "SHAFT_FIELDS", "TOP_FIELDS", "Bearing", "Gearbox",
           "Journal", "Mesh", "ModelOptions", "Shaft", "Wheel", "builtin_names", "builtin_text",
           "deep_merge", "load_gearbox", "parse_gearbox", "practical_min_shift",
           "read_gearbox_table"]
