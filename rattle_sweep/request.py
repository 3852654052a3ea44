"""One typed study request: what runs (``CaseSpec``, a ``Design``) and how (``RunOptions``).

Every verb of the CLI that runs a study (``temperature``, ``clearance``,
``backlash``, ``speed``, ``grid``, ``sample``, ``onset``, ``study``) maps its
options onto these frozen records and calls :func:`run_study`, which is also
the Python API::

    from rattle_sweep.request import CaseSpec, Grid, RunOptions, run_study

    outcome = run_study(CaseSpec("pair"), Grid({"temperature_c": [20.0, 50.0, 80.0]}),
                        RunOptions(out=Path("results/pair-temperature"), jobs=1))

A :class:`Grid` runs on the sweep engine (:func:`rattle_sweep.sweep.execute`);
a :class:`Sample` and an :class:`Onset` plan explicit points and run them on the
same engine (:mod:`rattle_sweep.design`). The text forms of these records (the
CLI's ranges, ``--set``, ``--param``) are parsed by :mod:`rattle_sweep.parsers`.
"""

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, overload

from .budget import Budget
from .errors import InputError
from .model import Solver
from .sampling import Param

if TYPE_CHECKING:
    from .design import OnsetResult, SampleResult
    from .model import Case
    from .sweep import Outcome, SweepSpec

DEFAULT_ROOT = Path("results")


@dataclass(frozen=True)
class CaseSpec:
    """What every case of a study shares: the gearbox, fixed values, solver and outputs.

    ``fixed`` maps case keywords (``temperature_c``, ``backlash_um``, ...) or
    gearbox paths (``meshes.5th.backlash_um``) to one value for every case: the
    CLI's ``--set`` and ``--temperature-c``, a study file's ``[fixed]``.
    ``journal`` / ``mesh`` restrict a clearance / backlash value to one journal
    or mesh. ``name`` names the study (``sweep.toml``'s name and its default
    folder); None: a name from the gearbox and the design (:func:`default_name`).
    """

    gearbox: str = "transaxle"
    fixed: Mapping[str, float] = field(default_factory=dict)
    solver: Solver = field(default_factory=Solver)
    budget: Budget = field(default_factory=Budget)  # per case; not part of the case ids
    timeseries: bool = False
    audio: bool = False  # the sound at a listener, WAV files and metrics (MODEL.md §14)
    journal: str | None = None
    mesh: str | None = None
    gearbox_overrides: Mapping[str, Any] = field(default_factory=dict)
    name: str | None = None


@dataclass(frozen=True)
class Grid:
    """A sweep: every point of the cartesian product of ``axes`` (keyword or path -> values)."""

    axes: Mapping[str, Sequence[float]]

    def count(self) -> int:
        """Number of cases."""
        n = 1
        for values in self.axes.values():
            n *= len(values)
        return n


@dataclass(frozen=True)
class Sample:
    """A tolerance Monte Carlo: ``n`` points of ``params`` drawn by ``method`` from ``seed``."""

    params: tuple[Param, ...]
    n: int
    method: str = "sobol"  # sobol, lhs or random (sampling.METHODS)
    seed: int = 0


@dataclass(frozen=True)
class Onset:
    """An onset search along ``key`` in ``[low, high]`` down to brackets of ``tol``.

    ``tol`` None: 0.5 °C for temperature, 1 % of the range otherwise; ``coarse``
    None: 7 points of the bracketing grid; ``wheels`` None: every wheel.
    """

    key: str
    low: float
    high: float
    tol: float | None = None
    coarse: int | None = None
    wheels: tuple[str, ...] | None = None


Design = Grid | Sample | Onset
Progress = Callable[[int, int, Any], None]  # (done, to do, the case's result)


@dataclass(frozen=True)
class RunOptions:
    """How a study runs: where to, on what, resumed or not, and who is told.

    ``out`` None: ``results/<name>`` for a grid, ``results/<name>-<digest of the
    design>`` for a sample or an onset (:func:`rattle_sweep.design.default_out`:
    two designs of one gearbox never share a folder). ``jobs`` None: every core. ``fresh``
    recomputes finished cases, ``retry_failed`` reruns failed ones.
    ``scheduler`` (``tcp://HOST:PORT``) or ``dask_local`` (N workers) runs the
    cases on Dask. ``yes`` allows more than 1000 cases. ``progress`` is called
    after each case; ``on_planned(count)`` once every case is planned and
    checked, before the first runs. ``folders``: sub-folders of ``out`` the
    caller will write (the CLI's ``figures``), refused before any case if a
    file is in the way.
    """

    out: Path | None = None
    jobs: int | None = None
    fresh: bool = False
    retry_failed: bool = False
    scheduler: str | None = None
    dask_local: int | None = None
    yes: bool = False
    progress: Progress | None = None
    on_planned: Callable[[int], None] | None = None
    folders: tuple[str, ...] = ()


def folder_name(text: str) -> str:
    """A folder name from free text: ``*`` and other unsafe characters become ``_``."""
    import re

    return re.sub(r"[^A-Za-z0-9_.+-]", "_", text)[:120]


def default_name(spec: CaseSpec, design: Design) -> str:
    """A study's default name, as the CLI's verbs name theirs.

    ``<gearbox>-<axis>`` for a grid of one named axis (``rattle-sweep
    temperature``), else ``<gearbox>-grid-<axes>``, ``<gearbox>-sample-<method>-<seed>``
    and ``<gearbox>-onset-<axis>``.
    """
    from .axes import KEYWORDS

    stem = Path(spec.gearbox).stem
    if isinstance(design, Grid) and len(design.axes) == 1 and set(design.axes) <= set(KEYWORDS):
        kind = KEYWORDS[next(iter(design.axes))]
    elif isinstance(design, Grid):
        kind = "grid-" + "-".join(KEYWORDS.get(k, k) for k in design.axes)
    elif isinstance(design, Sample):
        kind = f"sample-{design.method}-{design.seed}"
    else:
        kind = f"onset-{KEYWORDS.get(design.key, design.key)}"
    return folder_name(f"{stem}-{kind}")


def sweep_spec(spec: CaseSpec, design: Design) -> "SweepSpec":
    """The sweep engine's record of a request (no cases are planned here).

    A Grid: its axes after one-value axes for the fixed values. A Sample or an
    Onset: no axes, the fixed values as the one point the design's points extend.
    """
    from .sweep import SweepSpec

    name = spec.name or default_name(spec, design)
    common: dict[str, Any] = {
        "name": name, "gearbox": spec.gearbox, "solver": spec.solver,
        "timeseries": spec.timeseries, "audio": spec.audio, "journal": spec.journal,
        "mesh": spec.mesh, "gearbox_overrides": dict(spec.gearbox_overrides),
        "budget": spec.budget}
    fixed = dict(spec.fixed)
    if isinstance(design, Grid):
        both = [k for k in design.axes if k in fixed]
        if both:
            raise InputError(("set", f"{', '.join(both)}: swept and fixed at once; expected "
                              "one"))
        axes = {**{k: [v] for k, v in fixed.items()},
                **{k: list(v) for k, v in design.axes.items()}}
        return SweepSpec(axes=axes, **common)
    return SweepSpec(axes={}, points=[fixed] if fixed else None, **common)


def resolve(spec: CaseSpec) -> "Case":
    """The one case of ``spec`` alone: its fixed values over the gearbox (``rattle-sweep run``)."""
    from .sweep import resolve_point

    return resolve_point(sweep_spec(spec, Grid({})), dict(spec.fixed))


@overload
def run_study(spec: CaseSpec, design: Grid, options: RunOptions | None = None) -> "Outcome": ...
@overload
def run_study(spec: CaseSpec, design: Sample,
              options: RunOptions | None = None) -> "SampleResult": ...
@overload
def run_study(spec: CaseSpec, design: Onset,
              options: RunOptions | None = None) -> "OnsetResult": ...
def run_study(spec: CaseSpec, design: Design,
              options: RunOptions | None = None) -> "Outcome | SampleResult | OnsetResult":
    """Run (or resume) a study into ``options.out``; every finished case is kept.

    Returns the sweep's :class:`~rattle_sweep.sweep.Outcome` (a Grid), a
    :class:`~rattle_sweep.design.SampleResult` or an
    :class:`~rattle_sweep.design.OnsetResult`. InputError, before any case
    runs, for bad input; :class:`~rattle_sweep.design.Interrupted` (holding the
    outcome so far) on Ctrl-C or SIGTERM.
    """
    from . import design as studies

    options = options or RunOptions()
    spec.solver.check()
    spec.budget.check()
    if isinstance(design, Grid):
        return _run_grid(sweep_spec(spec, design), options)
    if isinstance(design, Sample):
        return studies.sample_study(sweep_spec(spec, design), design, options)
    if isinstance(design, Onset):
        return studies.onset_study(sweep_spec(spec, design), design, options)
    raise TypeError(f"expected a Grid, Sample or Onset; got {type(design).__name__}")


def _run_grid(spec: "SweepSpec", options: RunOptions) -> "Outcome":
    """Plan every case (all input errors first), then run them into the folder."""
    from . import sweep
    from .design import Interrupted
    from .storage import check_folder

    out = Path(options.out) if options.out is not None else DEFAULT_ROOT / spec.name
    try:
        for name in options.folders:
            check_folder(out / name, name)
        cases = sweep.prepare(spec, options.jobs, options.yes, out_dir=out)
    except KeyboardInterrupt as err:  # nothing has run
        raise Interrupted(sweep.interrupted_planning(err, out)) from None
    if options.on_planned:
        options.on_planned(len(cases))
    outcome = sweep.execute(spec, out, jobs=options.jobs, fresh=options.fresh,
                            retry_failed=options.retry_failed, scheduler=options.scheduler,
                            dask_local=options.dask_local, progress=options.progress,
                            cases=cases)
    if outcome.interrupted:
        raise Interrupted(outcome)
    return outcome


def study_request(study: "SweepSpec") -> tuple[CaseSpec, Design]:
    """The request of a study file as :func:`rattle_sweep.study.read_study` read it."""
    from .axes import axis_keyword
    from .parsers import parse_params, parse_span, parse_wheels

    fixed = dict(study.points[0]) if study.points else {}
    spec = CaseSpec(gearbox=study.gearbox, fixed=fixed, solver=study.solver,
                    budget=study.budget, timeseries=study.timeseries, audio=study.audio,
                    journal=study.journal, mesh=study.mesh,
                    gearbox_overrides=dict(study.gearbox_overrides), name=study.name)
    table = study.design or {}
    design: Design
    if table.get("kind") == "sample":
        design = Sample(parse_params(table["params"], "sample.params"), table["n"],
                        table["method"], table["seed"])
    elif table.get("kind") == "onset":
        key = axis_keyword(table["axis"], "onset.axis")
        low, high = parse_span(table["range"], "onset.range")
        design = Onset(key, low, high, table["tol"], table["coarse"],
                       parse_wheels(table["wheel"]))
    else:
        design = Grid(dict(study.axes))
    return spec, design


def read_request(path: str | Path) -> tuple[CaseSpec, Design, RunOptions]:
    """A study file (or a built-in study's name) as a request; its folder is ``results/<name>``."""
    from .study import read_study

    spec, design = study_request(read_study(path))
    return spec, design, RunOptions(out=DEFAULT_ROOT / str(spec.name))


__all__ = ["CaseSpec", "Grid", "Sample", "Onset", "Design", "RunOptions", "run_study",
           "read_request", "study_request", "sweep_spec", "resolve", "default_name",
           "folder_name"]
