"""Sweeps: plan cases, run them in parallel (joblib or Dask), stream them to Parquet.

Parallelism is across cases only: joblib's process pool (loky) on one machine,
or a Dask cluster, one future per case. Workers compute and return plain
columns; the parent writes every file (no shared filesystem is needed on a
cluster). Finished cases are skipped on a rerun by their case id, a content
hash of the full resolved parameters.

Faults: a case that fails, numerically or otherwise, is a row (``compute``); a
worker process that dies costs only its case (:func:`_results`, ``worker_died``
rows), with ``--jobs 1`` too (its cases run in one worker process); Ctrl-C and
SIGTERM stop the workers and keep every finished case; a worker whose sweep is
killed exits by itself (:func:`rattle_sweep.worker.run_one`); ``DIR/.lock``
keeps a second writer out of a directory in use; a result file that cannot be
written stops the sweep with one line naming it (:class:`StorageError`).
"""

import itertools
import os
import re
import sys
import time
import uuid
import warnings
from collections.abc import Generator, Iterator
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .axes import AXES, KEYWORDS  # noqa: F401 - part of this module's interface
from .budget import Budget
from .compute import failed_result
from .errors import InputError, StorageError, Terminated
from .fields import flatten, is_path
from .model import Solver, resolve_case
from .solve import steps_of
from .sound import with_wavs
from .storage import atomic_text, check_unlocked, finished_cases, locked, prepare_dir, write_case
from .worker import Outputs, _worker_version, run_one

if TYPE_CHECKING:
    from .compute import CaseResult
    from .model import Case
    from .request import Progress

CONFIRM_ABOVE = 1000
MAX_CASES = 100_000  # of any sweep or study, --yes or not: checked before any case is planned
RETRIES = 2  # reruns, alone, of a case whose joblib worker process died


@dataclass
class SweepSpec:
    """What a sweep runs: a gearbox, axes (cartesian product), fixed settings."""

    name: str
    gearbox: str
    axes: dict[str, list[Any]]  # case keyword -> list of values
    solver: Solver = field(default_factory=Solver)
    timeseries: bool = False
    audio: bool = False  # --audio: the sound at a listener, WAV files, metrics (sound.py)
    journal: str | None = None
    mesh: str | None = None
    gearbox_overrides: dict[str, Any] = field(default_factory=dict)
    # Explicit points (a Monte Carlo sample, an onset search) instead of the
    # cartesian product of ``axes``; ``design`` records which, for sweep.toml.
    points: list[dict[str, Any]] | None = None
    design: dict[str, Any] = field(default_factory=dict)
    budget: Budget = field(default_factory=Budget)  # per case; not part of the case ids

    def combinations(self) -> Iterator[dict[str, Any]]:
        """Every point of the sweep (the cartesian product, or ``points``), as dicts."""
        if self.points is not None:
            yield from (dict(p) for p in self.points)
            return
        keys = list(self.axes)
        for values in itertools.product(*(self.axes[k] for k in keys)):
            yield dict(zip(keys, values))

    def count(self) -> int:
        """Number of cases."""
        if self.points is not None:
            return len(self.points)
        n = 1
        for values in self.axes.values():
            n *= len(values)
        return n

    def as_table(self) -> dict[str, Any]:
        """The resolved sweep definition, for ``sweep.toml``."""
        table: dict[str, Any] = {"name": self.name, "gearbox": self.gearbox,
                 "axes": {k: list(v) for k, v in self.axes.items()},
                 "solver": dict(self.solver.__dict__), "outputs": {"timeseries": self.timeseries}}
        if self.audio:  # only when asked: sweep.toml files without it stay as they were
            table["outputs"]["audio"] = True
        if self.journal:
            table["journal"] = self.journal
        if self.mesh:
            table["mesh"] = self.mesh
        if self.gearbox_overrides:
            table["gearbox_overrides"] = self.gearbox_overrides
        if self.points is not None:  # the report reads axes as the values each key takes
            keys = dict.fromkeys(k for p in self.points for k in p)
            table["axes"] = {k: list(dict.fromkeys(p[k] for p in self.points if k in p))
                             for k in keys}
        if self.design:
            table["design"] = self.design
        return table


def resolve_point(spec: SweepSpec, point: dict[str, Any]) -> "Case":
    """The Case of one point of ``spec``: named axes as keywords, dotted paths as fields."""
    named = {k: v for k, v in point.items() if not is_path(k)}
    paths = {k: v for k, v in point.items() if is_path(k)}
    return resolve_case(spec.gearbox, solver=spec.solver, journal=spec.journal, mesh=spec.mesh,
                        gearbox_overrides=spec.gearbox_overrides, field_values=paths or None,
                        budget=spec.budget, **named)


def plan(spec: SweepSpec) -> list["Case"]:
    """Resolve every case (validates all input before anything runs)."""
    return [resolve_point(spec, point) for point in spec.combinations()]


def kernels_cached(case: "Case | None" = None) -> bool:
    """Whether the on-disk Numba cache holds every kernel :func:`warm_up` compiles for ``case``.

    Then the workers load machine code and the parent has nothing to warm up:
    loading the kernels here would only delay the workers' start (~0.5 s) and
    this process's exit (~0.4 s to free the loaded code). A case with a clutch damper
    never compiles ``fd_jacobian`` (its static state's Jacobian is the Python one), so
    it is not asked for; ``None``: every kernel.
    """
    from ._numba_cache import is_cached
    from .kernels import decimate, newmark, statics

    kernels = [newmark.integrate, newmark.evaluate, decimate.gather_channels,
               decimate.decimate_outputs]
    if case is None or case.gearbox.driveline is None:
        kernels.append(statics.fd_jacobian)
    return all(is_cached(d) for d in kernels)


def warm_up(case: "Case", n_jobs: int = 1) -> None:
    """Compile every kernel once, before the sweep's cases run.

    For a cold cache only (:func:`kernels_cached`): otherwise every worker would
    compile the same kernels at once (and hold a compiler's memory each). With two
    workers or more the time loop compiles in one loky worker while the static
    state's and the spectra's kernels compile in another, in the workers the sweep
    then reuses (the time loop's half is the longer: both halves compile the force
    model, ``forces_call``); with one, here.
    A case that cannot even be packed fails here too, and so may a warm-up worker
    (killed, out of memory): its cases then compile in their own workers and say
    why in their rows, so the warm-up never stops a sweep.
    """
    if n_jobs < 2:
        for part in WARM_PARTS:
            _warm_part(case, part)
        return
    try:
        _warm_in_workers(case)
    except Exception:  # noqa: BLE001 - a dead warm-up worker: the sweep's own handle it
        pass


def _warm_in_workers(case: "Case") -> None:
    """:data:`WARM_PARTS` in two loky workers at once (the sweep reuses the executor)."""
    from joblib import Parallel, delayed

    Parallel(n_jobs=len(WARM_PARTS), backend="loky")(
        delayed(_warm_part)(case, part) for part in WARM_PARTS)


WARM_PARTS = ("time loop", "static state and spectra")


def _warm_part(case: "Case", part: str) -> None:
    """Compile one of :data:`WARM_PARTS` on ``case`` (its results are thrown away)."""
    from .kernels import newmark
    from .model import pack
    from .solve import allocate, dof_masses, static_state, step_settings

    try:
        with np.errstate(all="ignore"):
            p = pack(case)
            if part == WARM_PARTS[0]:  # from a zero state: only the types matter here
                x0 = np.zeros(dof_masses(p).size)
                newmark.integrate(p, x0, step_settings(case.solver, 1e-6, 2, 0, 1),
                                  allocate(p, 2))
                return
            static_state(p, max_iter=1)
            # The spectra's kernels too, or both workers compile them at once on a cold cache.
            from .kernels.decimate import decimate_outputs, gather_channels

            index = np.zeros(1, np.int64)
            series = gather_channels(np.zeros((8, 1, 8)), np.zeros((8, 0, 3)), index, index,
                                     np.ones(1), index[:0], index[:0], np.zeros((8, 1)),
                                     np.arange(8))
            decimate_outputs(series, np.ones(3), 2, 0, 1, 0)
    except Exception:  # noqa: BLE001 - the case's own row reports it
        pass


@dataclass
class Outcome:
    """What a sweep did: how many cases were computed, skipped and failed."""

    out_dir: Path
    case_ids: list[str]
    computed: int
    skipped: int
    statuses: dict[str, str]  # case_id -> status over every planned case
    interrupted: bool = False
    signal_name: str = ""  # what interrupted it: SIGINT, SIGTERM
    planning: bool = False  # interrupted before any case ran (nothing was written)

    @property
    def failed(self) -> list[str]:
        """Case ids that ran and did not end ``ok`` (a case never run is not one)."""
        return [c for c in self.case_ids if self.statuses.get(c, "ok") != "ok"]

    @property
    def not_run(self) -> list[str]:
        """Case ids without a status: an interrupted sweep never reached them."""
        return [c for c in dict.fromkeys(self.case_ids) if c not in self.statuses]


def _dask_client(scheduler: str | None, dask_local: int | None) -> Any:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise InputError(("scheduler", "Dask is not installed; pip install "
                          "'rattle-sweep[dask]'")) from None
    if dask_local:
        cluster = LocalCluster(n_workers=dask_local, threads_per_worker=1, processes=True,
                               dashboard_address="127.0.0.1:0")  # never a fixed port
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as err:
            raise InputError(("scheduler", f"cannot reach {scheduler}: {err}")) from None
    from . import __version__

    versions = client.run(_worker_version)
    wrong = {w: v for w, v in versions.items() if v != __version__}
    if wrong:
        client.close()
        raise InputError(("scheduler", f"workers run another rattle_sweep version "
                          f"({wrong}); expected {__version__} everywhere"))
    return client


def prepare(spec: SweepSpec, jobs: int | None = None, yes: bool = False,
            out_dir: Path | str | None = None) -> list["Case"]:
    """Check the sweep's settings and resolve every case; InputError before any file.

    The limits (jobs, the number of cases, overlapping axes) are checked before
    a single case is planned. With ``out_dir``, also refuse a directory that
    another sweep is using now.
    """
    if jobs is not None and not (isinstance(jobs, int) and jobs >= 1):
        raise InputError(("jobs", f"got {jobs}; expected a number of workers >= 1"))
    n_cases = spec.count()
    if n_cases > MAX_CASES:
        raise InputError(("cases", f"the sweep has {n_cases} cases; expected at most "
                          f"{MAX_CASES} (split it into several sweeps)"))
    if n_cases > CONFIRM_ABOVE and not yes:
        raise InputError(("cases", f"the sweep has {n_cases} cases; pass --yes to run more "
                          f"than {CONFIRM_ABOVE}"))
    check_overlaps(spec)
    cases = plan(spec)
    if out_dir is not None:
        check_unlocked(out_dir)
    return cases


def interrupted_planning(err: BaseException, out_dir: Path | str | None) -> Outcome:
    """The Outcome of a Ctrl-C or SIGTERM that landed before any case ran."""
    return Outcome(Path(out_dir) if out_dir is not None else Path("."), [], 0, 0, {},
                   interrupted=True, planning=True,
                   signal_name="SIGTERM" if isinstance(err, Terminated) else "SIGINT")


# The fields a named axis sets (``journal`` / ``mesh`` restrict the first two).
NAMED_FIELDS = {"journal_clearance_um": ("journals", "clearance_um"),
                "backlash_um": ("meshes", "backlash_um"),
                "idle_rpm": ("excitation", "idle_rpm"),
                "viscosity_pa_s": ("lubricant", "viscosity_pa_s")}


def _fields_set(table: dict[str, Any], key: str,
                spec: SweepSpec) -> list[tuple[str, str | None, str]]:
    """The concrete ``(section, entry, key)`` fields an axis or path ``key`` sets."""
    from .fields import expand

    if is_path(key):
        return [f for f, _ in expand(table, key)]
    if key not in NAMED_FIELDS:
        return []
    section, name = NAMED_FIELDS[key]
    if section in ("excitation", "lubricant"):
        return [(section, None, name)]
    only = spec.journal if section == "journals" else spec.mesh
    return [(section, e, name) for e in (table.get(section) or {}) if only in (None, e)]


def check_overlaps(spec: SweepSpec) -> None:
    """InputError naming both if two axes, fixed values or parameters set one field.

    ``journals.*.clearance_um`` and ``journals.W5.clearance_um`` both set W5's
    clearance: one of them would silently win. Only paths that exist are
    compared (a bad path is the planner's one line).
    """
    keys = list(spec.axes)
    if spec.points:
        keys += [k for k in spec.points[0] if k not in keys]
    if not any(is_path(k) for k in keys):
        return
    from .design import base_table

    table = base_table(spec)
    owner: dict[tuple[str, str | None, str], str] = {}
    for key in keys:
        try:
            fields = _fields_set(table, key, spec)
        except InputError:
            continue
        for f in fields:
            other = owner.setdefault(f, key)
            if other != key:
                where = ".".join(p for p in f if p is not None)
                raise InputError((key, f"overlaps {other}: both set {where}; expected each "
                                  "field set once (by one axis, --set or --param)"))


def execute(spec: SweepSpec, out_dir: Path | str, jobs: int | None = None, fresh: bool = False,
            retry_failed: bool = False, scheduler: str | None = None,
            dask_local: int | None = None, yes: bool = False,
            progress: "Progress | None" = None, cases: list["Case"] | None = None,
            held: bool = False) -> Outcome:
    """Run a sweep into ``out_dir``; every finished case is written as it arrives.

    ``cases`` are the output of :func:`prepare` (computed here if not given).
    ``progress(done, total, result)`` is called after each case. Returns an
    :class:`Outcome`. A Ctrl-C keeps every finished case and sets ``interrupted``.
    InputError, before any case runs, if another sweep is using ``out_dir``;
    ``held``: the caller holds its lock already (an onset search, across rounds).
    """
    if cases is None:
        cases = prepare(spec, jobs, yes)
    client = _dask_client(scheduler, dask_local) if scheduler or dask_local else None
    try:
        return _execute(spec, cases, out_dir, jobs, fresh, retry_failed, client, progress,
                        held)
    finally:
        if client is not None:
            cluster = client.cluster if dask_local else None
            client.close()
            if cluster is not None:
                cluster.close()


def _execute(spec: SweepSpec, cases: list["Case"], out_dir: Path | str, jobs: int | None,
             fresh: bool, retry_failed: bool, client: Any, progress: "Progress | None",
             held: bool = False) -> Outcome:
    out = prepare_dir(out_dir)
    if held:
        return _execute_locked(spec, cases, out, jobs, fresh, retry_failed, client, progress)
    with locked(out):  # held until the last case is written: one sweep per directory
        return _execute_locked(spec, cases, out, jobs, fresh, retry_failed, client, progress)


def _execute_locked(spec: SweepSpec, cases: list["Case"], out: Path, jobs: int | None,
                    fresh: bool, retry_failed: bool, client: Any,
                    progress: "Progress | None") -> Outcome:
    import tomli_w

    if spec.design:
        check_same_design(out, spec)
    ids = [c.case_id for c in cases]
    # The case ids tell the report which files are this sweep's, without re-planning it.
    unique = list({c.case_id: c for c in cases}.values())
    # The window each case analyses: the asked one rounded to whole revolutions.
    windows = [round(steps_of(c)[2] * c.solver.dt_us * 1e-6, 9) for c in unique]
    atomic_text(tomli_w.dumps({**spec.as_table(), "case_ids": [c.case_id for c in unique],
                               "analysis_window_s": windows}), out / "sweep.toml")
    done = finished_cases(out, timeseries=spec.timeseries, audio=spec.audio)
    keep = set() if fresh else {cid for cid, st in done.items()
                                if st == "ok" or not retry_failed}
    todo = list({c.case_id: c for c in cases if c.case_id not in keep}.values())
    statuses = {cid: done[cid] for cid in ids if cid in keep}
    outcome = Outcome(out, ids, 0, len(set(ids)) - len(todo), statuses)
    if not todo:
        return outcome
    params = {c.case_id: c.parameters for c in todo}
    results = _results(todo, Outputs(spec.timeseries, spec.audio), jobs, client)
    try:
        if not kernels_cached(todo[0]):
            warm_up(todo[0], 1 if client is not None or len(todo) == 1
                    else jobs or os.cpu_count() or 1)
        for result in results:
            write_case(out, with_wavs(out, result), params[result.case_id])
            statuses[result.case_id] = result.status
            outcome.computed += 1
            if progress:
                progress(outcome.computed, len(todo), result)
    except StorageError as err:  # one line naming the file; every finished case stays
        kept = len(finished_cases(out, timeseries=spec.timeseries, audio=spec.audio))
        raise StorageError([(f, f"{m}; {kept} finished cases kept in {out}, rerun to resume")
                            for f, m in err.problems]) from None
    except KeyboardInterrupt as err:
        outcome.interrupted = True
        outcome.signal_name = "SIGTERM" if isinstance(err, Terminated) else "SIGINT"
        # The interrupt may land between a case's last file and the count: count the disk.
        on_disk = finished_cases(out, timeseries=spec.timeseries, audio=spec.audio)
        computed = [c.case_id for c in todo if c.case_id in on_disk]
        outcome.computed = len(computed)
        statuses.update({cid: on_disk[cid] for cid in computed})
    finally:
        with warnings.catch_warnings():  # joblib warns that it cancels tasks: we asked it to
            warnings.simplefilter("ignore")
            results.close()  # stops the workers now (joblib kills its loky processes)
    return outcome


def design_key(spec: SweepSpec) -> dict[str, Any]:
    """What makes a design study one design: its settings, the gearbox, solver, fixed values."""
    table = spec.as_table()
    return {"design": table.get("design", {}), "gearbox": table["gearbox"],
            "solver": table["solver"], "gearbox_overrides": table.get("gearbox_overrides", {})}


def check_same_design(out: Path | str, spec: SweepSpec) -> None:
    """InputError naming what differs if ``out`` holds another design study's cases."""
    import tomllib

    try:
        old = tomllib.loads((Path(out) / "sweep.toml").read_text())
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        return  # no study here yet (or an unreadable record: it is rewritten)
    if not old.get("design"):
        return  # a plain sweep lends its cases (an onset along its axis)
    ours = design_key(spec)
    theirs = {k: old.get(k, {}) if k != "design" else old["design"] for k in ours}
    flat_ours, flat_theirs = flatten(ours), flatten(theirs)
    differ = [k for k in dict.fromkeys([*flat_theirs, *flat_ours])
              if flat_ours.get(k) != flat_theirs.get(k)]
    if differ:
        said = "; ".join(f"{k}: {flat_theirs.get(k, 'unset')!r} there, "
                         f"{flat_ours.get(k, 'unset')!r} asked" for k in differ[:4])
        raise InputError(("out", f"{out} holds another {old['design'].get('kind', 'design')} "
                          f"study ({said}); choose another --out (the default folder is "
                          "named by the design) or remove it"))


def _results(cases: list["Case"], with_ts: Outputs, jobs: int | None,
             client: Any) -> Generator["CaseResult", None, None]:
    """Yield results as cases finish: loky processes (one for ``jobs=1``), or Dask.

    A single case runs in this process (it has nothing to share a crash with).

    A joblib worker process that dies (killed, out of memory, a crash in
    compiled code) breaks the whole batch: loky raises ``TerminatedWorkerError``.
    Every case already yielded is written by then. Of the rest, the cases that
    had been dispatched but had not come back are suspects: each runs alone
    (:func:`_alone`), which tells the killer from the bystanders; the cases not
    yet dispatched go back into a new batch.
    """
    if client is not None:
        yield from _dask_results(cases, with_ts, client)
        return
    n_jobs = jobs or os.cpu_count() or 1
    if len(cases) == 1:
        yield run_one(cases[0], with_ts)  # in this process: nothing else to lose
        return
    from joblib.externals.loky.process_executor import TerminatedWorkerError

    todo = {c.case_id: c for c in cases}
    while todo:
        sent: list[str] = []
        try:
            with closing(_batch(list(todo.values()), with_ts, n_jobs, sent)) as batch:
                for result in batch:
                    del todo[result.case_id]
                    yield result
        except TerminatedWorkerError:
            suspects = [cid for cid in dict.fromkeys(sent) if cid in todo]
            if not suspects:  # no case was running: nothing to blame, no progress
                raise
        else:
            return
        for cid in suspects:
            yield _alone(todo.pop(cid), with_ts, n_jobs)


def release_workers() -> None:
    """Stop this process's idle loky workers now, without waiting for them to exit.

    For the end of a command: a worker's own exit takes ~0.5 s (it frees its
    loaded machine code), which the parent would otherwise wait for at its exit.
    The workers hold nothing by then (every result is written); a later sweep
    in this process starts new ones.
    """
    module = sys.modules.get("joblib.externals.loky.reusable_executor")
    executor = getattr(module, "_executor", None)
    if executor is not None:
        executor.shutdown(wait=False, kill_workers=True)


def _batch(cases: list["Case"], with_ts: Outputs, n_jobs: int,
           sent: list[str]) -> Generator["CaseResult", None, None]:
    """Run ``cases`` on loky processes, results as they finish; ``sent`` gets each id sent."""
    from joblib import Parallel, delayed

    if n_jobs == 1:
        yield from _serial_batch(cases, with_ts, sent)
        return

    def tasks() -> Iterator[Any]:
        for c in cases:
            sent.append(c.case_id)
            yield delayed(run_one)(c, with_ts, os.getpid())  # the worker watches us

    # One case a task, sent as workers free up: when a worker dies, the suspects
    # are the few cases in flight, not the backlog. Never n_jobs=1 here: joblib
    # would run the case in this process.
    yield from Parallel(n_jobs=max(2, min(n_jobs, len(cases))), backend="loky", batch_size=1,
                        pre_dispatch="n_jobs", return_as="generator_unordered")(tasks())


def _serial_batch(cases: list["Case"], with_ts: Outputs,
                  sent: list[str]) -> Iterator["CaseResult"]:
    """``--jobs 1``: one case at a time in one loky worker, so a crash costs one case.

    (joblib runs ``n_jobs=1`` in this process, where a crash would end the sweep.)
    """
    from joblib.executor import get_memmapping_executor  # the executor Parallel reuses

    executor = get_memmapping_executor(1)
    finished = False
    try:
        for c in cases:
            sent.append(c.case_id)
            yield executor.submit(run_one, c, with_ts, os.getpid()).result()
        finished = True
    finally:
        if not finished:  # interrupted, or the worker died: stop it now
            executor.shutdown(wait=False, kill_workers=True)


def _alone(case: "Case", with_ts: Outputs, n_jobs: int) -> "CaseResult":
    """Rerun a suspect of a worker death by itself, up to :data:`RETRIES` times.

    Returns its result, or a ``worker_died`` row if its worker died every time.
    """
    from joblib.externals.loky.process_executor import TerminatedWorkerError

    start, codes = time.perf_counter(), None
    for _ in range(RETRIES):
        try:
            return list(_batch([case], with_ts, n_jobs, []))[0]
        except TerminatedWorkerError as err:
            codes = re.search(r"exit codes of the workers are \{([^}]*)\}", str(err))
    how = f" (exit code {codes.group(1)})" if codes else ""
    return failed_result(case, "worker_died", f"the worker process died running this case"
                         f"{how}; retried {RETRIES} times, alone, and it died every time",
                         time.perf_counter() - start)


def _dask_results(cases: list["Case"], with_ts: Outputs, client: Any) -> Iterator["CaseResult"]:
    """Yield results from a Dask cluster, one future per case, as they finish.

    Dask reschedules a case whose worker died and gives up on it after
    ``distributed.scheduler.allowed-failures`` deaths (``KilledWorker``): that
    case becomes a ``worker_died`` row. Futures rather than joblib's ``dask``
    backend, which never returns when a task fails that way (joblib 1.6).
    """
    from distributed import KilledWorker, as_completed

    # Keys name the case (for the scheduler's logs) and are unique to this sweep. One
    # map, one graph for the scheduler: a submit per case costs it ~2 ms a case more.
    sweep_id = uuid.uuid4().hex
    futures = client.map(run_one, cases, [with_ts] * len(cases),
                         key=[f"run_one-{c.case_id}-{sweep_id}" for c in cases])
    pending = dict(zip(futures, cases))
    try:
        for future in as_completed(pending):
            case = pending.pop(future)
            # result() and not the status: a case that finished on a worker that then
            # died before its result was fetched is "lost" for a moment, and Dask
            # computes it again; result() waits for that.
            try:
                result = future.result()
            except KilledWorker as err:
                result = failed_result(case, "worker_died", f"Dask gave up on this case: "
                                       f"{err.allowed_failures + 1} workers died running it "
                                       f"(distributed.scheduler.allowed-failures = "
                                       f"{err.allowed_failures})")
            yield result
    finally:
        if pending:  # interrupted: nothing more is computed for this sweep
            client.cancel(list(pending))

