"""One case from resolved parameters to plain result columns (worker-safe: no pandas).

The serial path, the joblib workers and the Dask workers all call
:func:`compute`, so a case gives the same numbers however it is run.
"""

import math

from . import __version__
from .metrics import peaks, shaft_metrics, spectra, timeseries, wheel_metrics
from .model import Case
from .modes import natural_modes
from .ranges import canonical
from .solve import run


def case_row(case: Case, raw):
    """The ``cases`` row: status, where and when it failed, swept values with units."""
    gb = case.gearbox
    clearances = {j.clearance for j in gb.journals.values()}
    backlashes = {m.geometry.backlash for m in gb.meshes}
    return {
        "case_id": case.case_id,
        "status": raw.status,
        "message": raw.message,
        "fail_time_s": raw.fail_time_s,
        "fail_where": raw.fail_where,
        "wall_s": raw.wall_s,
        "gearbox": gb.name,
        "temperature_c": case.temperature_c,
        "viscosity_pa_s": case.viscosity_pa_s,
        "idle_rpm": canonical(case.idle_rpm),
        # Back to the user's units, rounded so that filters match what was asked.
        "journal_clearance_um": (canonical(clearances.pop() * 1e6) if len(clearances) == 1
                                 else case.swept.get("journal_clearance_um", math.nan)),
        "backlash_um": (canonical(backlashes.pop() * 1e6) if len(backlashes) == 1
                        else case.swept.get("backlash_um", math.nan)),
        "dt_us": case.solver.dt_us,
        "settle_s": case.solver.settle_s,
        "duration_s": raw.n_window_steps * case.solver.dt_us * 1e-6,
        "evaluations_per_step": raw.evaluations_per_step,
        "version": __version__,
    }


def compute(case: Case, with_timeseries=False):
    """Run and analyse one case; a numerical failure is a status, never an exception.

    Returns
    -------
    dict
        ``case`` (one row), and column dicts ``metrics``, ``shafts``, ``spectra``
        and (if asked) ``timeseries``; empty for a failed case.
    """
    raw = run(case)
    out = {"case_id": case.case_id, "case": case_row(case, raw), "raw": None}
    if raw.status == "ok" or raw.status == "not_settled":
        out["metrics"] = wheel_metrics(case, raw)
        out["shafts"] = shaft_metrics(case, raw)
        out["spectra"] = spectra(case, raw)
        modes = natural_modes(case, x0=raw.x0)
        out["peaks"], bands = peaks(case, out["spectra"], modes)
        out["metrics"].update(bands)
        out["timeseries"] = timeseries(case, raw) if with_timeseries else None
    else:
        out["metrics"] = out["shafts"] = out["spectra"] = out["peaks"] = None
        out["timeseries"] = None
    out["raw"] = raw
    return out


def strip_raw(out):
    """Drop the raw arrays (kept only for in-process use) before sending results back."""
    out = dict(out)
    out["raw"] = None
    return out


__all__ = ["compute", "case_row", "strip_raw"]
