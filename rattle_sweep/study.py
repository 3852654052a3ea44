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
"""

from pathlib import Path

from .errors import InputError
from .model import Solver
from .ranges import parse_range
from .readers import read_toml
from .schema import NAME_RULE, Field, check_table, plain_name
from .sweep import KEYWORDS, SweepSpec

TOP = {"name", "description", "gearbox", "mesh", "journal", "axes", "solver", "outputs"}
SOLVER_FIELDS = {
    "dt_us": Field(float, None), "beta": Field(float, None), "gamma": Field(float, None),
    "tolerance": Field(float, None), "max_iterations": Field(int, None),
    "settle_s": Field(float, None), "duration_s": Field(float, None),
    "step_error_tol": Field(float, None),
}
OUTPUT_FIELDS = {"timeseries": Field(bool, False)}


def builtin_study(name):
    """Path of the built-in study ``name`` (``fig16``), shipped as package data."""
    from importlib import resources

    return Path(str(resources.files("rattle_sweep.studies").joinpath(f"{name}.toml")))


def builtin_study_names():
    """Names of the built-in studies."""
    from importlib import resources

    return sorted(p.name[:-5] for p in resources.files("rattle_sweep.studies").iterdir()
                  if p.name.endswith(".toml"))


def read_study(path):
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
    raw_axes = table.get("axes", {})
    if not isinstance(raw_axes, dict) or not raw_axes:
        problems.append(("axes", "expected a table of at least one axis: "
                         + ", ".join(KEYWORDS)))
        raw_axes = {}
    for key, value in raw_axes.items():
        if key not in KEYWORDS:
            problems.append((f"axes.{key}", "unknown axis; accepted: " + ", ".join(KEYWORDS)))
            continue
        try:
            if isinstance(value, str):
                axes[key] = parse_range(value, f"axes.{key}")
            elif isinstance(value, list):
                axes[key] = parse_range(",".join(str(v) for v in value), f"axes.{key}")
            else:
                axes[key] = parse_range(str(value), f"axes.{key}")
        except InputError as err:
            problems.extend(err.problems)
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
                     timeseries=outputs["timeseries"], journal=table.get("journal"),
                     mesh=table.get("mesh"), gearbox_overrides=overrides or {})
