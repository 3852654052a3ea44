"""Every status a case can end with: code -> name -> what it means (one table).

The kernel returns the codes of :mod:`rattle_sweep.kernels.layout`; the rest
are decided around it (settling check, static state, the worker, the sweep).
``cases`` rows, the worker, storage and the CLI all use these names. A case
whose status is in :data:`ANALYSED` has metrics, spectra and peaks.
"""

from dataclasses import dataclass

from .kernels import layout


@dataclass(frozen=True)
class Status:
    """One way a case can end."""

    name: str
    code: int | None  # the kernel's return code, None when decided outside it
    meaning: str


STATUSES = (
    Status("ok", layout.OK, "finished; every result valid"),
    Status("film_collapse", layout.FILM_COLLAPSE,
           "a film closed (h <= 0) within a step: the time step is too large"),
    Status("no_convergence", layout.NO_CONVERGENCE,
           "the Newmark iteration of a step did not converge: reduce the time step"),
    Status("non_finite", layout.NON_FINITE, "the state became NaN or infinite"),
    Status("not_settled", None,
           "finished, but the settling transient had not died out: results kept, flagged"),
    Status("static_failed", None, "no static equilibrium at t = 0"),
    Status("error", None, "an unexpected error while computing the case (a bug)"),
    Status("worker_died", None, "the worker process died running the case"),
)
NAME_OF_CODE = {s.code: s.name for s in STATUSES if s.code is not None}
ANALYSED = ("ok", "not_settled")  # statuses whose case has metrics and spectra
