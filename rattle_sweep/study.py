"""Study files (TOML): a named sweep with its gearbox, axes, solver and overrides.

.. code-block:: toml

    name = "fig09-backlash"          # output folder results/<name>
    description = "..."
    gearbox = "pair"                 # built-in or a path relative to this file, or:
    mesh = "5th"                     # optional: backlash axis on this mesh only
    journal = "W5"                   # optional: clearance axis on this journal only
    [axes]                           # cartesian product; a list or a range string
    backlash_um = [79, 150]
    temperature_c = "20:80:10"
    [solver]                         # any Solver field
    duration_s = 1.2
    [outputs]
    timeseries = true
    [gearbox]                        # base gearbox, and fields deep-merged over it
    base = "pair"
    excitation.accel_rad_s2 = [7.2, 48.0, 14.4, 6.0, 3.0]

An axis is a named one (``temperature_c``, ``backlash_um``, ... or ``temperature``)
or a gearbox field by its dotted path, quoted (``"meshes.5th.backlash_um" =
"50:150:25"``) or as nested keys (``journals.W1.clearance_um = [10, 20]``). A
study file holds instead of ``[axes]`` one of:

.. code-block:: toml

    [sample]                         # rattle-sweep sample
    n = 32
    method = "sobol"                 # sobol, lhs or random
    seed = 1
    params = ["meshes.*.backlash_um~uniform(60,100)", "journals.W5.clearance_um~normal(35,5)"]
    [onset]                          # rattle-sweep onset
    axis = "temperature"             # or a path: "excitation.scale"
    range = "20:80"
    wheel = "all"                    # or a list of wheels
    tol = 0.5                        # optional (default: 0.5 °C, else 1 % of the range)
    coarse = 7                       # optional
    [fixed]                          # optional, sample and onset: one value per axis
    temperature_c = 30
"""

from pathlib import Path
from typing import Any

from .axes import axis_keyword
from .errors import InputError
from .fields import flatten
from .model import Solver
from .onset import MAX_COARSE
from .ranges import parse_range
from .readers import read_toml
from .sampling import MAX_CASES, METHODS
from .schema import NAME_RULE, Field, check_table, check_value, plain_name
from .sweep import KEYWORDS, SweepSpec

TOP = {"name", "description", "gearbox", "mesh", "journal", "axes", "solver", "outputs",
       "sample", "onset", "fixed"}
SAMPLE_FIELDS = {"n": Field(int, low=1, high=MAX_CASES), "method": Field(str, "sobol",
                 choices=METHODS), "seed": Field(int, 0, low=0)}
ONSET_FIELDS = {"axis": Field(str), "range": Field(str), "wheel": Field(str, "all"),
                "tol": Field(float, None, low=0.0, open_low=True),
                "coarse": Field(int, None, low=2, high=MAX_COARSE)}
SOLVER_FIELDS = {
    "dt_us": Field(float, None), "beta": Field(float, None), "gamma": Field(float, None),
    "tolerance": Field(float, None), "max_iterations": Field(int, None),
    "settle_s": Field(float, None), "duration_s": Field(float, None),
    "step_error_tol": Field(float, None),
}
OUTPUT_FIELDS = {"timeseries": Field(bool, False), "audio": Field(bool, False)}


def builtin_study(name: str) -> Path:
    """Path of the built-in study ``name`` (``fig16``), shipped as package data."""
    from importlib import resources

    return Path(str(resources.files("rattle_sweep.studies").joinpath(f"{name}.toml")))


def builtin_study_names() -> list[str]:
    """Names of the built-in studies."""
    from importlib import resources

    return sorted(p.name[:-5] for p in resources.files("rattle_sweep.studies").iterdir()
                  if p.name.endswith(".toml"))


def read_study(path: str | Path) -> SweepSpec:
    """Parse and check a study file (a path, or a built-in study's name) into a SweepSpec."""
    path = Path(path)
    if not path.is_file() and str(path) in builtin_study_names():
        path = builtin_study(str(path))
    if not path.is_file():
        raise InputError(("study", f"{path}: no such file; expected a study TOML file or a "
                          "built-in study: " + ", ".join(builtin_study_names())))
    table = read_toml(path, "study")
    problems = []
    overrides = None
    gearbox_section = table.get("gearbox", "transaxle")
    if isinstance(gearbox_section, dict):  # [gearbox]: base = NAME|PATH, the rest overrides
        overrides = dict(gearbox_section)
        gearbox = overrides.pop("base", "transaxle")
    else:
        gearbox = gearbox_section
    for key in table:
        if key not in TOP | {"gearbox"}:
            problems.append((key, "unknown key; accepted: " + ", ".join(sorted(TOP))))
    name = table.get("name", path.stem)
    if not plain_name(name):  # it names the output folder results/<name>
        problems.append(("name", f"got {name!r}; expected {NAME_RULE}"))
    if not isinstance(gearbox, str):
        problems.append(("gearbox", "expected a built-in name or a path"))
        gearbox = "pair"
    elif not gearbox.endswith(".toml") or Path(gearbox).is_absolute():
        pass
    else:
        gearbox = str((path.parent / gearbox).resolve())
    axes = {}
    kinds = [k for k in ("axes", "sample", "onset") if k in table]
    if len(kinds) != 1:
        problems.append(("axes", "expected exactly one of [axes] (a sweep), [sample] or "
                         f"[onset]; found {', '.join(kinds) or 'none'}"))
    raw_axes = flatten(table.get("axes", {})) if kinds == ["axes"] else {}
    if kinds == ["axes"] and not raw_axes:
        problems.append(("axes", "expected a table of at least one axis: "
                         + ", ".join(KEYWORDS) + " or a gearbox path"))
    for key, value in raw_axes.items():
        try:
            keyword = axis_keyword(key, f"axes.{key}")
            if isinstance(value, str):
                axes[keyword] = parse_range(value, f"axes.{key}")
            elif isinstance(value, list):
                axes[keyword] = parse_range(",".join(str(v) for v in value), f"axes.{key}")
            else:
                axes[keyword] = parse_range(str(value), f"axes.{key}")
        except InputError as err:
            problems.extend(err.problems)
    design, points = _design(table, problems)
    solver = check_table(table.get("solver", {}), SOLVER_FIELDS, "solver", problems)
    outputs = check_table(table.get("outputs", {}), OUTPUT_FIELDS, "outputs", problems)
    if problems:
        raise InputError(problems)
    settings = {k: v for k, v in solver.items() if v is not None}
    try:
        solver_obj = Solver(**settings).check()
    except InputError as err:
        raise InputError([(f"solver.{f}", m) for f, m in err.problems]) from None
    return SweepSpec(name=name, gearbox=gearbox, axes=axes, solver=solver_obj,
                     timeseries=outputs["timeseries"], audio=outputs["audio"],
                     journal=table.get("journal"), mesh=table.get("mesh"),
                     gearbox_overrides=overrides or {}, points=points, design=design)


def _design(table: dict[str, Any],
            problems: list[tuple[str, str]]) -> tuple[dict[str, Any],
                                                      list[dict[str, float]] | None]:
    """The ``[sample]`` or ``[onset]`` table, checked, and the ``[fixed]`` point."""
    fixed = {}
    for key, value in flatten(table.get("fixed", {})).items():
        try:
            number = check_value(Field(float), value, f"fixed.{key}", problems)
            if number is not None:
                fixed[axis_keyword(key, f"fixed.{key}")] = number
        except InputError as err:
            problems.extend(err.problems)
    points = [fixed] if fixed else None
    if "sample" in table:
        raw = dict(table["sample"]) if isinstance(table["sample"], dict) else table["sample"]
        params = raw.pop("params", None) if isinstance(raw, dict) else None
        checked = check_table(raw, SAMPLE_FIELDS, "sample", problems)
        if not (isinstance(params, list) and params and all(isinstance(p, str) for p in params)):
            problems.append(("sample.params", "expected a list of 'PATH~DIST(a,b)' strings"))
            params = []
        return {"kind": "sample", **checked, "params": params}, points
    if "onset" in table:
        checked = check_table(table["onset"], ONSET_FIELDS, "onset", problems)
        return {"kind": "onset", **checked}, points
    if fixed:
        problems.append(("fixed", "only for [sample] and [onset] studies; a sweep fixes a "
                         "value with a one-value axis"))
    return {}, None
