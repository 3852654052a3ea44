"""What a sweep worker runs: one case to plain columns (imports no pandas, no pyarrow).

Joblib and Dask pickle :func:`run_one` by reference, so a worker process
imports only this module and what it needs; memory is per process.
"""

import os
import signal

from .compute import compute, strip_raw

TEST_KILL_ENV = "RATTLE_SWEEP_TEST_KILL_CASE"


def run_one(case, with_timeseries):
    """Worker entry point: one case to plain columns. An unexpected error is a row."""
    _test_kill_hook(case.case_id)
    try:
        return strip_raw(compute(case, with_timeseries))
    except Exception as err:  # a bug must cost one case, not the sweep; said in the row
        return _failed_result(case, "error", f"{type(err).__name__}: {err}")


def _failed_result(case, status, message, wall_s=0.0):
    """The result of a case that produced nothing but its ``cases`` row."""
    from .compute import CaseResult, case_row
    from .solve import Raw

    raw = Raw(status, message, float("nan"), "", None, None, None, None, None, 0.0, 0, 0, 0.0,
              wall_s)
    return CaseResult(case.case_id, case_row(case, raw))


def _test_kill_hook(case_id):
    """Fault injection for the test suite: SIGKILL the process that starts a case.

    ``RATTLE_SWEEP_TEST_KILL_CASE=ID[,ID...]`` names the case ids whose process
    kills itself each time it starts them. Nothing else (option, study or
    gearbox file) sets it; unset, it costs one dictionary look-up per case.
    """
    if case_id in os.environ.get(TEST_KILL_ENV, "").split(","):
        os.kill(os.getpid(), signal.SIGKILL)


def _worker_version():
    import rattle_sweep

    return rattle_sweep.__version__
