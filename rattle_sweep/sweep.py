"""Sweeps: plan cases, run them in parallel (joblib or Dask), stream them to Parquet.

Parallelism is across cases only: joblib's process pool on one machine, or an
existing Dask cluster through joblib's ``dask`` backend. Workers compute and
return plain columns; the parent writes every file (no shared filesystem is
needed on a cluster). Finished cases are skipped on a rerun by their case id,
a content hash of the full resolved parameters.
"""

import itertools
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from .compute import compute, strip_raw
from .errors import InputError
from .model import Solver, resolve_case
from .storage import atomic_text, finished_cases, prepare_dir, write_case

# CLI axis name -> (case keyword, unit shown in tables)
AXES = {
    "temperature": ("temperature_c", "°C"),
    "clearance": ("journal_clearance_um", "µm"),
    "backlash": ("backlash_um", "µm"),
    "speed": ("idle_rpm", "rpm"),
    "viscosity": ("viscosity_pa_s", "Pa s"),
}
KEYWORDS = {kw: axis for axis, (kw, _) in AXES.items()}
CONFIRM_ABOVE = 1000


@dataclass
class SweepSpec:
    """What a sweep runs: a gearbox, axes (cartesian product), fixed settings."""

    name: str
    gearbox: str
    axes: dict  # case keyword -> list of values
    solver: Solver = field(default_factory=Solver)
    timeseries: bool = False
    journal: str | None = None
    mesh: str | None = None
    gearbox_overrides: dict = field(default_factory=dict)

    def combinations(self):
        """Every point of the cartesian product, as keyword dicts."""
        keys = list(self.axes)
        for values in itertools.product(*(self.axes[k] for k in keys)):
            yield dict(zip(keys, values))

    def count(self):
        """Number of cases."""
        n = 1
        for values in self.axes.values():
            n *= len(values)
        return n

    def as_table(self):
        """The resolved sweep definition, for ``sweep.toml``."""
        table = {"name": self.name, "gearbox": self.gearbox,
                 "axes": {k: list(v) for k, v in self.axes.items()},
                 "solver": dict(self.solver.__dict__), "outputs": {"timeseries": self.timeseries}}
        if self.journal:
            table["journal"] = self.journal
        if self.mesh:
            table["mesh"] = self.mesh
        if self.gearbox_overrides:
            table["gearbox_overrides"] = self.gearbox_overrides
        return table


def plan(spec: SweepSpec):
    """Resolve every case (validates all input before anything runs)."""
    cases = []
    for point in spec.combinations():
        cases.append(resolve_case(spec.gearbox, solver=spec.solver, journal=spec.journal,
                                  mesh=spec.mesh, gearbox_overrides=spec.gearbox_overrides,
                                  **point))
    return cases


def run_one(case, with_timeseries):
    """Worker entry point: one case to plain columns. An unexpected error is a row."""
    try:
        return strip_raw(compute(case, with_timeseries))
    except Exception as err:  # a bug must cost one case, not the sweep; said in the row
        from .compute import case_row
        from .solve import Raw

        raw = Raw("error", f"{type(err).__name__}: {err}", float("nan"), "", None, None, None,
                  None, 0.0, 0, 0, 0.0, 0.0)
        return {"case_id": case.case_id, "case": case_row(case, raw), "metrics": None,
                "shafts": None, "spectra": None, "timeseries": None, "raw": None}


def warm_up(case):
    """Compile (or load from the on-disk cache) every kernel once, in the parent."""
    import numpy as np

    from .kernels import newmark
    from .model import pack
    from .solve import static_state

    p = pack(case)
    x0, _ = static_state(p, max_iter=1)
    nw, ns2 = p.inertia.size, 2 * p.mass.size
    newmark.integrate(p, x0, 1e-6, 2, 0, 1, 1 / 6, 0.5, 1e-6, 20,
                      np.zeros((2, nw, len(newmark.WHEEL_CHANNELS))),
                      np.zeros((2, ns2, len(newmark.SHAFT_CHANNELS))),
                      np.zeros((nw, len(newmark.TRACKERS))), np.zeros(4))


@dataclass
class Outcome:
    """What a sweep did: how many cases were computed, skipped and failed."""

    out_dir: Path
    case_ids: list
    computed: int
    skipped: int
    statuses: dict  # case_id -> status over every planned case
    interrupted: bool = False

    @property
    def failed(self):
        """Case ids whose status is not ``ok``."""
        return [c for c in self.case_ids if self.statuses.get(c) != "ok"]


def _dask_client(scheduler, dask_local):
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


def _worker_version():
    import rattle_sweep

    return rattle_sweep.__version__


def prepare(spec, jobs=None, yes=False):
    """Check the sweep's settings and resolve every case; InputError before any file."""
    if jobs is not None and jobs < 1:
        raise InputError(("jobs", f"got {jobs}; expected a number of workers >= 1"))
    n_cases = spec.count()
    if n_cases > CONFIRM_ABOVE and not yes:
        raise InputError(("cases", f"the sweep has {n_cases} cases; pass --yes to run more "
                          f"than {CONFIRM_ABOVE}"))
    return plan(spec)


def execute(spec, out_dir, jobs=None, fresh=False, retry_failed=False, scheduler=None,
            dask_local=None, yes=False, progress=None, cases=None):
    """Run a sweep into ``out_dir``; every finished case is written as it arrives.

    ``cases`` are the output of :func:`prepare` (computed here if not given).
    ``progress(done, total, result)`` is called after each case. Returns an
    :class:`Outcome`. A Ctrl-C keeps every finished case and sets ``interrupted``.
    """
    if cases is None:
        cases = prepare(spec, jobs, yes)
    client = _dask_client(scheduler, dask_local) if scheduler or dask_local else None
    try:
        return _execute(spec, cases, out_dir, jobs, fresh, retry_failed, client, progress)
    finally:
        if client is not None:
            cluster = client.cluster if dask_local else None
            client.close()
            if cluster is not None:
                cluster.close()


def _execute(spec, cases, out_dir, jobs, fresh, retry_failed, client, progress):
    out = prepare_dir(out_dir)
    import tomli_w

    atomic_text(tomli_w.dumps(spec.as_table()), out / "sweep.toml")
    ids = [c.case_id for c in cases]
    done = finished_cases(out)
    keep = set() if fresh else {cid for cid, st in done.items()
                                if st == "ok" or not retry_failed}
    todo = list({c.case_id: c for c in cases if c.case_id not in keep}.values())
    statuses = {cid: done[cid] for cid in ids if cid in keep}
    outcome = Outcome(out, ids, 0, len(set(ids)) - len(todo), statuses)
    if not todo:
        return outcome
    warm_up(todo[0])
    params = {c.case_id: c.parameters for c in todo}
    try:
        for result in _results(todo, spec.timeseries, jobs, client):
            write_case(out, result, params[result["case_id"]])
            statuses[result["case_id"]] = result["case"]["status"]
            outcome.computed += 1
            if progress:
                progress(outcome.computed, len(todo), result)
    except KeyboardInterrupt:
        outcome.interrupted = True
    return outcome


def _results(cases, with_ts, jobs, client):
    """Yield results as cases finish: serial, joblib processes, or Dask (``client``)."""
    from joblib import Parallel, delayed, parallel_config

    tasks = (delayed(run_one)(c, with_ts) for c in cases)
    if client is not None:
        with parallel_config(backend="dask", client=client):
            yield from Parallel(n_jobs=-1, return_as="generator_unordered")(tasks)
        return
    n_jobs = jobs or os.cpu_count() or 1
    if n_jobs == 1 or len(cases) == 1:
        for c in cases:
            yield run_one(c, with_ts)
        return
    yield from Parallel(n_jobs=min(n_jobs, len(cases)), backend="loky",
                        return_as="generator_unordered")(tasks)


def timed(func):
    """Return ``(result, seconds)``."""
    start = time.perf_counter()
    return func(), time.perf_counter() - start
