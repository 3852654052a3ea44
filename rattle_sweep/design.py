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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import InputError, StorageError
from .request import DEFAULT_ROOT, Onset, Progress, RunOptions, Sample
from .sampling import Param
from .storage import atomic_write, check_folder, locked, prepare_dir
from .sweep import Outcome, SweepSpec, execute, interrupted_planning, prepare, resolve_point

if TYPE_CHECKING:
    import pandas as pd


class Interrupted(Exception):  # noqa: N818 - an outcome, not an error
    """A study stopped by Ctrl-C (or a hook): every finished case is kept."""

    def __init__(self, outcome: Outcome) -> None:
        super().__init__("interrupted")
        self.outcome = outcome


def base_table(spec: SweepSpec) -> dict:
    """The gearbox table a study's paths are looked up in (its overrides merged)."""
    from .gearbox import deep_merge, read_gearbox_table

    table, _ = read_gearbox_table(str(spec.gearbox))
    return deep_merge(table, spec.gearbox_overrides or {})


def _rr_max(out_dir: Path, case_ids: list[str]) -> dict[str, dict[str, float]]:
    """``{case_id: {wheel: RR max}}`` of the finished, analysed cases among ``case_ids``."""
    from .storage import load

    frame = load(out_dir, "metrics", columns=["wheel", "rr_max"],
                 filters=[("case_id", "in", list(case_ids))])
    out: dict[str, dict[str, float]] = {cid: {} for cid in case_ids}
    for cid, wheel, rr in zip(frame.get("case_id", []), frame.get("wheel", []),
                              frame.get("rr_max", [])):
        out[cid][wheel] = float(rr)
    return out


def _run(spec: SweepSpec, cases: list, out_dir: Path, options: RunOptions,
         held: bool = False) -> Outcome:
    """Execute ``cases`` of ``spec``; Interrupted if stopped, keeping what finished."""
    outcome = execute(spec, out_dir, jobs=options.jobs, fresh=options.fresh,
                      retry_failed=options.retry_failed, scheduler=options.scheduler,
                      dask_local=options.dask_local, progress=options.progress, cases=cases,
                      held=held)
    if outcome.interrupted:
        raise Interrupted(outcome)
    return outcome


def design_digest(spec: SweepSpec) -> str:
    """12 hex digits naming a design, so two designs never share a default folder.

    They hash its settings (ranges, method, seed, count; axis, range, tolerance),
    its fixed values, the gearbox and the solver.
    """
    from .sweep import design_key

    text = json.dumps(design_key(spec), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def default_out(spec: SweepSpec) -> Path:
    """``results/<spec.name>-<design digest>``: the default folder of a design study."""
    return DEFAULT_ROOT / f"{spec.name}-{design_digest(spec)}"


def _write_summary(write: Callable[[], object], path: Path) -> None:
    """Write one summary file; StorageError naming it (every case is kept) if it cannot."""
    try:
        write()
    except OSError as err:
        raise StorageError(("out", f"cannot write {path}: {err.strerror or type(err).__name__}; "
                            "every finished case is kept, rerun to write it")) from None


# --------------------------------------------------------------------------- sample
@dataclass
class SampleResult:
    """A finished tolerance sample."""

    out_dir: Path
    params: list[Param]
    frame: "pd.DataFrame"  # one row per case: case_id, status, each parameter, each wheel's RR max
    wheels: list[str]
    # per wheel: cases, rattling, p_rattle, p_low, p_high (Wilson 95 %)
    probabilities: list[dict[str, Any]]
    # per wheel and parameter: spearman, p_value, sobol_s1, sobol_s1_conf
    influence: list[dict[str, Any]]
    notes: list[str] = field(default_factory=list)
    outcome: Outcome | None = None  # the sweep that ran the cases (always set by run_study)


def plan_sample(spec: SweepSpec, params: Sequence[Param], n: int, method: str = "sobol",
                seed: int = 0) -> tuple[SweepSpec, list[Param]]:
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
    table = base_table(spec)
    params = [bounded(p, table) for p in params]
    fixed = dict(spec.points[0]) if spec.points else {}
    both = [k for k in keys if k in fixed]
    if both:
        raise InputError(("set", f"{', '.join(both)}: sampled and fixed at once; expected one"))
    points = [{**fixed, **p} for p in sample_points(params, n, method, seed)]
    design = {"kind": "sample", "params": [p.text for p in params], "n": n, "method": method,
              "seed": seed, "fixed": fixed}
    return replace(spec, points=points, design=design), params


def run_sample(spec: SweepSpec, params: Sequence[Param], n: int, method: str = "sobol",
               seed: int = 0, out_dir: Path | str | None = None, *, jobs: int | None = None,
               progress: Progress | None = None) -> SampleResult:
    """:func:`sample_study` of a SweepSpec, for scripts and tests (more than 1000 cases allowed).

    :func:`rattle_sweep.request.run_study` is the whole request (resume,
    retries, Dask); this is its sample with every case kept and the rest default.
    """
    return sample_study(spec, Sample(tuple(params), n, method, seed),
                        RunOptions(out=None if out_dir is None else Path(out_dir), jobs=jobs,
                                   progress=progress, yes=True))


def sample_study(spec: SweepSpec, sample: Sample, options: RunOptions) -> SampleResult:
    """Run (or resume) a tolerance sample into ``options.out`` and summarise it.

    ``spec.points``, if given, holds one dict of fixed values (temperature_c,
    paths) applied to every sampled point. ``options.out`` defaults to
    :func:`default_out`.
    """
    out_dir = options.out
    try:
        spec, params = plan_sample(spec, list(sample.params), sample.n, sample.method,
                                   sample.seed)
        out_dir = Path(out_dir) if out_dir is not None else default_out(spec)
        for name in ("sample", *options.folders):
            check_folder(out_dir / name, f"sample's {name}")
        cases = prepare(spec, options.jobs, yes=options.yes, out_dir=out_dir)
    except KeyboardInterrupt as err:  # nothing has run: say so, exit 130/143
        raise Interrupted(interrupted_planning(err, out_dir)) from None
    if options.on_planned:
        options.on_planned(len(cases))
    outcome = _run(spec, cases, out_dir, options)
    return summarise_sample(out_dir, spec, params, cases, outcome)


def summarise_sample(out_dir: Path, spec: SweepSpec, params: list[Param], cases: list,
                     outcome: Outcome) -> SampleResult:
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
                          for cid, point in zip(ids, spec.points or [])])
    probabilities, influence, notes = summarise(frame, params, wheels, spec.design["seed"])
    failed = int((frame.status != "ok").sum())
    if failed:
        notes.append(f"{failed} case(s) did not finish ok; cases without RR max are left out "
                     "of the probabilities")
    folder = Path(out_dir) / "sample"
    import pyarrow as pa

    _write_summary(lambda: folder.mkdir(exist_ok=True), folder)
    for table, name in ((pa.Table.from_pandas(frame, preserve_index=False), "cases"),
                        (pa.Table.from_pylist(probabilities), "rattle_probability"),
                        (pa.Table.from_pylist(influence), "influence")):
        path = folder / f"{name}.parquet"
        _write_summary(lambda: atomic_write(table, path), path)  # noqa: B023 - called at once
    return SampleResult(Path(out_dir), params, frame, wheels, probabilities, influence, notes,
                        outcome)


# ---------------------------------------------------------------------------- onset
@dataclass
class OnsetResult:
    """A finished onset search."""

    out_dir: Path
    key: str
    rows: list[dict[str, Any]]  # the onsets table (onset.rows), with the axis and search id
    search_id: str
    evaluated: dict[float, Any]  # axis value -> {wheel: RR max}
    computed: int = 0
    skipped: int = 0
    failed: list[str] = field(default_factory=list)  # case ids of the search that did not end ok


def run_onset(spec: SweepSpec, key: str, low: float, high: float, tol: float | None = None,
              coarse: int | None = None, wheels: Sequence[str] | None = None,
              out_dir: Path | str | None = None, *, jobs: int | None = None,
              progress: Progress | None = None) -> OnsetResult:
    """:func:`onset_study` of a SweepSpec, for scripts and tests.

    :func:`rattle_sweep.request.run_study` is the whole request (resume,
    retries, Dask); this is its onset search with the rest default.
    """
    onset = Onset(key, low, high, tol, coarse, None if wheels is None else tuple(wheels))
    return onset_study(spec, onset, RunOptions(out=None if out_dir is None else Path(out_dir),
                                               jobs=jobs, progress=progress))


def onset_study(spec: SweepSpec, onset: Onset, options: RunOptions) -> OnsetResult:
    """Search every (or the named) wheel's onset along ``onset.key`` in its range.

    Each round of the search is one ``execute`` of every point so far (the
    finished ones are skipped by case id), so ``sweep.toml`` lists all of them
    and a rerun after an interruption resumes. ``spec.points``, if given, holds
    one dict of fixed values applied to every point. The folder's lock is held
    from the first round to the last.
    """
    try:
        return _onset_study(spec, onset, options)
    except KeyboardInterrupt as err:  # outside a round (planning one): its cases are kept
        from .storage import finished_cases

        out_dir = options.out
        outcome = interrupted_planning(err, out_dir or DEFAULT_ROOT)
        done = finished_cases(outcome.out_dir) if out_dir is not None else {}
        outcome.computed, outcome.planning = len(done), not done
        raise Interrupted(outcome) from None


def _onset_study(spec: SweepSpec, onset: Onset, options: RunOptions) -> OnsetResult:
    from . import onset as search

    key, low, high = onset.key, onset.low, onset.high
    wheels = None if onset.wheels is None else list(onset.wheels)
    tol = search.default_tol(key, low, high) if onset.tol is None else onset.tol
    coarse = search.DEFAULT_COARSE if onset.coarse is None else onset.coarse
    search.check_search(low, high, tol, coarse)
    fixed = dict(spec.points[0]) if spec.points else {}
    if key in fixed:
        raise InputError(("set", f"{key} is the searched axis; it cannot also be fixed"))
    named = wheels or []
    twice = sorted({w for w in named if named.count(w) > 1})
    if twice:
        raise InputError(("wheel", f"{', '.join(twice)} given twice; expected each wheel once"))
    design = {"kind": "onset", "axis": key, "range": [low, high], "tol": tol, "coarse": coarse,
              "fixed": fixed}
    designed = replace(spec, design=design)
    out_dir = Path(options.out) if options.out is not None else default_out(designed)
    for name in ("onsets", *options.folders):
        check_folder(out_dir / name, f"search's {name}")
    (base,) = prepare(replace(designed, points=[{**fixed, key: low}]), options.jobs,
                      yes=True, out_dir=out_dir)  # input errors, a busy folder: before any case
    known = [w.name for w in base.gearbox.wheels]
    unknown = [w for w in named if w not in known]
    if unknown:
        raise InputError(("wheel", f"{', '.join(unknown)}: not a wheel of this gearbox; "
                          f"accepted: all, {', '.join(known)}"))
    if options.on_planned:
        options.on_planned(1)
    with locked(prepare_dir(out_dir)):  # across every round: no other sweep in between
        return _search(designed, key, low, high, tol, coarse, wheels, out_dir, fixed, options)


def _search(spec: SweepSpec, key: str, low: float, high: float, tol: float, coarse: int,
            wheels: list[str] | None, out_dir: Path, fixed: dict, options: RunOptions
            ) -> OnsetResult:
    from . import onset

    design = spec.design
    cases: dict = {}  # axis value -> Case, in the order they were planned
    totals = {"computed": 0, "skipped": 0}
    statuses = {}

    def points() -> list[dict[str, float]]:
        return [{**fixed, key: v} for v in cases]

    def evaluate(values: Sequence[float]) -> dict[float, dict[str, float]]:
        for v in values:
            if v not in cases:
                cases[v] = resolve_point(spec, {**fixed, key: v})
        if not values:
            return {}
        round_spec = replace(spec, points=points())
        outcome = _run(round_spec, list(cases.values()), out_dir, options, held=True)
        totals["computed"] += outcome.computed
        statuses.update(outcome.statuses)
        rr = _rr_max(out_dir, [cases[v].case_id for v in values])
        return {v: rr[cases[v].case_id] for v in values}

    rows, evaluated = onset.search(evaluate, low, high, tol, coarse, wheels)
    totals["skipped"] = len(cases) - totals["computed"]
    first = next(iter(cases.values()))
    search = {k: v for k, v in design.items() if k != "fixed"}  # ids as before the field
    text = json.dumps({"design": search, "fixed": fixed, "wheels": wheels,
                       "base": first.parameters}, sort_keys=True, default=str)
    search_id = hashlib.sha256(text.encode()).hexdigest()[:16]
    rows = [{"search_id": search_id, "axis": key, **r} for r in rows]
    _write_onsets(out_dir, rows, search_id, search)
    failed = [c.case_id for c in cases.values() if statuses.get(c.case_id, "ok") != "ok"]
    return OnsetResult(Path(out_dir), key, rows, search_id, evaluated, totals["computed"],
                       totals["skipped"], list(dict.fromkeys(failed)))


ONSET_COLUMNS = ("search_id", "axis", "wheel", "onset", "bracket_low", "bracket_high",
                 "status", "crossing", "crossings", "direction", "rr_low", "rr_high", "note")


def _write_onsets(out_dir: Path, rows: list[dict], search_id: str, design: dict) -> None:
    import pyarrow as pa

    folder = Path(out_dir) / "onsets"
    _write_summary(lambda: folder.mkdir(exist_ok=True), folder)
    columns = {c: [r[c] for r in rows] for c in ONSET_COLUMNS}
    table = pa.table({c: pa.array(v, pa.float64() if c in ("onset", "bracket_low",
                                                          "bracket_high", "rr_low", "rr_high")
                                  else pa.int64() if c in ("crossing", "crossings")
                                  else pa.string()) for c, v in columns.items()})
    meta = {b"rattle_sweep_onset": json.dumps(design, sort_keys=True).encode()}
    path = folder / f"{search_id}.parquet"
    _write_summary(lambda: atomic_write(table.replace_schema_metadata(meta), path), path)


def read_onsets(out_dir: Path | str) -> "pd.DataFrame":
    """Every search's rows in ``out_dir/onsets/`` as a DataFrame (empty if none)."""
    import pandas as pd

    files = sorted((Path(out_dir) / "onsets").glob("*.parquet"))
    if not files:
        return pd.DataFrame(columns=list(ONSET_COLUMNS))
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)


__all__ = ["sample_study", "onset_study", "run_sample", "run_onset", "plan_sample",
           "read_onsets", "Interrupted", "SampleResult", "OnsetResult", "ONSET_COLUMNS"]
