"""Design studies on the sweep engine: a tolerance sample and an onset search in a directory.

Both plan explicit points (:attr:`SweepSpec.points`) and run them with
:func:`rattle_sweep.sweep.execute`, so they inherit its hashing, resume,
joblib/Dask parallelism and Parquet layout: a case already in the directory is
found by its case id and never recomputed. Their own results go beside the
cases: ``sample/`` (the probability and influence tables) and ``onsets/`` (one
file per search).
"""

import hashlib
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from .errors import InputError
from .storage import atomic_write, prepare_dir
from .sweep import execute, prepare, resolve_point


class Interrupted(Exception):  # noqa: N818 - an outcome, not an error
    """A study stopped by Ctrl-C (or a hook): every finished case is kept."""

    def __init__(self, outcome):
        super().__init__("interrupted")
        self.outcome = outcome


def _base_table(spec):
    """The gearbox table a study's paths are looked up in (its overrides merged)."""
    from .gearbox import deep_merge, read_gearbox_table

    table, _ = read_gearbox_table(str(spec.gearbox))
    return deep_merge(table, spec.gearbox_overrides or {})


def _rr_max(out_dir, case_ids):
    """``{case_id: {wheel: RR max}}`` of the finished, analysed cases among ``case_ids``."""
    from .storage import load

    frame = load(out_dir, "metrics", columns=["wheel", "rr_max"],
                 filters=[("case_id", "in", list(case_ids))])
    out = {cid: {} for cid in case_ids}
    for cid, wheel, rr in zip(frame.get("case_id", []), frame.get("wheel", []),
                              frame.get("rr_max", [])):
        out[cid][wheel] = float(rr)
    return out


def _run(spec, cases, out_dir, run_options):
    """Execute ``cases`` of ``spec``; Interrupted if stopped, keeping what finished."""
    outcome = execute(spec, out_dir, cases=cases, **run_options)
    if outcome.interrupted:
        raise Interrupted(outcome)
    return outcome


# --------------------------------------------------------------------------- sample
@dataclass
class SampleResult:
    """A finished tolerance sample."""

    out_dir: Path
    params: list
    frame: object  # one row per case: case_id, status, each parameter, each wheel's RR max
    wheels: list
    probabilities: list  # per wheel: cases, rattling, p_rattle, p_low, p_high (Wilson 95 %)
    influence: list  # per wheel and parameter: spearman, p_value, sobol_s1, sobol_s1_conf
    notes: list = field(default_factory=list)
    outcome: object = None


def plan_sample(spec, params, n, method="sobol", seed=0):
    """The sample's SweepSpec: ``n`` points of ``params`` (bounded to their fields)."""
    from .sampling import MAX_CASES, METHODS, bounded, sample_points

    if not (isinstance(n, int) and 1 <= n <= MAX_CASES):
        raise InputError(("N", f"got {n!r}; expected 1 to {MAX_CASES} cases"))
    if method not in METHODS:
        raise InputError(("method", f"got {method!r}; expected one of {', '.join(METHODS)}"))
    if not (isinstance(seed, int) and 0 <= seed < 2**63):
        raise InputError(("seed", f"got {seed!r}; expected an integer >= 0"))
    if not params:
        raise InputError(("param", "expected at least one --param PATH~DIST(a,b)"))
    keys = [p.key for p in params]
    if len(set(keys)) != len(keys):
        raise InputError(("param", "a parameter is given twice: " + ", ".join(keys)))
    table = _base_table(spec)
    params = [bounded(p, table) for p in params]
    fixed = dict(spec.points[0]) if spec.points else {}
    both = [k for k in keys if k in fixed]
    if both:
        raise InputError(("set", f"{', '.join(both)}: sampled and fixed at once; expected one"))
    points = [{**fixed, **p} for p in sample_points(params, n, method, seed)]
    design = {"kind": "sample", "params": [p.text for p in params], "n": n, "method": method,
              "seed": seed}
    return replace(spec, points=points, design=design), params


def run_sample(spec, params, n, method="sobol", seed=0, out_dir=None, **run_options):
    """Run (or resume) a tolerance sample into ``out_dir`` and summarise it.

    ``spec.points``, if given, holds one dict of fixed values (temperature_c,
    paths) applied to every sampled point. ``run_options`` go to ``execute``.
    """
    spec, params = plan_sample(spec, params, n, method, seed)
    cases = prepare(spec, run_options.get("jobs"), yes=True, out_dir=out_dir)
    outcome = _run(spec, cases, out_dir, run_options)
    return summarise_sample(out_dir, spec, params, cases, outcome)


def summarise_sample(out_dir, spec, params, cases, outcome):
    """The sample's table and summary, written to ``out_dir/sample/``."""
    import pandas as pd

    from .sampling import summarise

    ids = [c.case_id for c in cases]
    rr = _rr_max(out_dir, ids)
    wheels = [w.name for w in cases[0].gearbox.wheels]
    keys = [p.key for p in params]
    frame = pd.DataFrame([{"case_id": cid, "status": outcome.statuses.get(cid, "missing"),
                           **{k: point[k] for k in keys},
                           **{w: rr[cid].get(w, math.nan) for w in wheels}}
                          for cid, point in zip(ids, spec.points)])
    probabilities, influence, notes = summarise(frame, params, wheels, spec.design["seed"])
    failed = int((frame.status != "ok").sum())
    if failed:
        notes.append(f"{failed} case(s) did not finish ok; cases without RR max are left out "
                     "of the probabilities")
    folder = Path(out_dir) / "sample"
    folder.mkdir(exist_ok=True)
    import pyarrow as pa

    atomic_write(pa.Table.from_pandas(frame, preserve_index=False), folder / "cases.parquet")
    atomic_write(pa.Table.from_pylist(probabilities), folder / "rattle_probability.parquet")
    atomic_write(pa.Table.from_pylist(influence), folder / "influence.parquet")
    return SampleResult(Path(out_dir), params, frame, wheels, probabilities, influence, notes,
                        outcome)


# ---------------------------------------------------------------------------- onset
@dataclass
class OnsetResult:
    """A finished onset search."""

    out_dir: Path
    key: str
    rows: list  # the onsets table (onset.rows), with the axis and search id
    search_id: str
    evaluated: dict  # axis value -> {wheel: RR max}
    computed: int = 0
    skipped: int = 0


def run_onset(spec, key, low, high, tol=None, coarse=None, wheels=None, out_dir=None,
              **run_options):
    """Search every (or the named) wheel's onset along ``key`` in ``[low, high]``.

    Each round of the search is one ``execute`` of every point so far (the
    finished ones are skipped by case id), so ``sweep.toml`` lists all of them
    and a rerun after an interruption resumes. ``spec.points``, if given, holds
    one dict of fixed values applied to every point.
    """
    from . import onset

    tol = onset.default_tol(key, low, high) if tol is None else tol
    coarse = onset.DEFAULT_COARSE if coarse is None else coarse
    onset.check_search(low, high, tol, coarse)
    fixed = dict(spec.points[0]) if spec.points else {}
    if key in fixed:
        raise InputError(("set", f"{key} is the searched axis; it cannot also be fixed"))
    design = {"kind": "onset", "axis": key, "range": [low, high], "tol": tol, "coarse": coarse}
    (base,) = prepare(replace(spec, points=[{**fixed, key: low}]), run_options.get("jobs"),
                      yes=True, out_dir=out_dir)  # input errors, a busy folder: before any case
    known = [w.name for w in base.gearbox.wheels]
    unknown = [w for w in wheels or () if w not in known]
    if unknown:
        raise InputError(("wheel", f"{', '.join(unknown)}: not a wheel of this gearbox; "
                          f"accepted: all, {', '.join(known)}"))
    prepare_dir(out_dir)
    cases = {}  # axis value -> Case, in the order they were planned
    totals = {"computed": 0, "skipped": 0}

    def points():
        return [{**fixed, key: v} for v in cases]

    def evaluate(values):
        for v in values:
            if v not in cases:
                cases[v] = resolve_point(spec, {**fixed, key: v})
        if not values:
            return {}
        round_spec = replace(spec, points=points(), design=design)
        outcome = _run(round_spec, list(cases.values()), out_dir, run_options)
        totals["computed"] += outcome.computed
        rr = _rr_max(out_dir, [cases[v].case_id for v in values])
        return {v: rr[cases[v].case_id] for v in values}

    rows, evaluated = onset.search(evaluate, low, high, tol, coarse, wheels)
    totals["skipped"] = len(cases) - totals["computed"]
    first = next(iter(cases.values()))
    text = json.dumps({"design": design, "fixed": fixed, "wheels": wheels,
                       "base": first.parameters}, sort_keys=True, default=str)
    search_id = hashlib.sha256(text.encode()).hexdigest()[:16]
    rows = [{"search_id": search_id, "axis": key, **r} for r in rows]
    _write_onsets(out_dir, rows, search_id, design)
    return OnsetResult(Path(out_dir), key, rows, search_id, evaluated, totals["computed"],
                       totals["skipped"])


ONSET_COLUMNS = ("search_id", "axis", "wheel", "onset", "bracket_low", "bracket_high",
                 "status", "crossing", "crossings", "direction", "rr_low", "rr_high", "note")


def _write_onsets(out_dir, rows, search_id, design):
    import pyarrow as pa

    folder = Path(out_dir) / "onsets"
    folder.mkdir(exist_ok=True)
    columns = {c: [r[c] for r in rows] for c in ONSET_COLUMNS}
    table = pa.table({c: pa.array(v, pa.float64() if c in ("onset", "bracket_low",
                                                          "bracket_high", "rr_low", "rr_high")
                                  else pa.int64() if c in ("crossing", "crossings")
                                  else pa.string()) for c, v in columns.items()})
    meta = {b"rattle_sweep_onset": json.dumps(design, sort_keys=True).encode()}
    atomic_write(table.replace_schema_metadata(meta), folder / f"{search_id}.parquet")


def read_onsets(out_dir):
    """Every search's rows in ``out_dir/onsets/`` as a DataFrame (empty if none)."""
    import pandas as pd

    files = sorted((Path(out_dir) / "onsets").glob("*.parquet"))
    if not files:
        return pd.DataFrame(columns=list(ONSET_COLUMNS))
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)


__all__ = ["run_sample", "run_onset", "plan_sample", "read_onsets", "Interrupted",
           "SampleResult", "OnsetResult", "ONSET_COLUMNS"]
