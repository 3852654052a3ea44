"""What a sweep worker runs: one case to plain columns (imports no pandas, no pyarrow).

Joblib and Dask pickle :func:`run_one` by reference, so a worker process
imports only this module and what it needs; memory is per process.
"""

import os
import signal
import threading
import time
from typing import TYPE_CHECKING, NamedTuple

from .compute import compute, strip_raw

if TYPE_CHECKING:
    from .compute import CaseResult
    from .model import Case

TEST_KILL_ENV = "RATTLE_SWEEP_TEST_KILL_CASE"


class Outputs(NamedTuple):
    """The optional outputs a sweep asks of each case (a plain bool: time series only)."""

    timeseries: bool = False
    audio: bool = False  # the sound at a listener and its metrics (sound.py)


def run_one(case: "Case", with_timeseries: "bool | Outputs",
            parent_pid: int | None = None) -> "CaseResult":
    """Worker entry point: one case to plain columns (an unexpected error is a row).

    ``with_timeseries``: a bool, or :class:`Outputs`.

    ``parent_pid``: the sweep's process. A joblib worker whose parent it is
    watches it, and exits within :data:`WATCH_S` once it is gone (killed), so
    that no worker outlives its sweep.
    """
    _watch_parent(parent_pid)
    _test_kill_hook(case.case_id)
    outputs = with_timeseries if isinstance(with_timeseries, Outputs) else Outputs(
        bool(with_timeseries))
    return strip_raw(compute(case, outputs.timeseries, outputs.audio))


def _watch_parent(parent_pid: int | None) -> None:
    """Start, once per process, a thread that exits the process when its parent dies.

    Only in a direct child of ``parent_pid`` (a loky worker); a Dask worker's
    parent is its nanny, which already watches over it.
    """
    global _WATCHING
    if _WATCHING or parent_pid is None or os.getppid() != parent_pid:
        return
    _WATCHING = True

    def watch() -> None:
        while os.getppid() == parent_pid:  # reparented to init or a subreaper when it dies
            time.sleep(WATCH_S)
        os._exit(EXIT_ORPHANED)

    threading.Thread(target=watch, name="rattle-sweep-parent-watch", daemon=True).start()


WATCH_S = 0.5
EXIT_ORPHANED = 70  # EX_SOFTWARE: the parent sweep is gone
_WATCHING = False


def _test_kill_hook(case_id: str) -> None:
    """Fault injection for the test suite: SIGKILL the process that starts a case.

    ``RATTLE_SWEEP_TEST_KILL_CASE=ID[,ID...]`` names the case ids whose process
    kills itself each time it starts them. Nothing else (option, study or
    gearbox file) sets it; unset, it costs one dictionary look-up per case.
    """
    if case_id in os.environ.get(TEST_KILL_ENV, "").split(","):
        os.kill(os.getpid(), signal.SIGKILL)


def _worker_version() -> str:
    import rattle_sweep

    return rattle_sweep.__version__
