"""One case from resolved parameters to plain result columns (worker-safe: no pandas).

The serial path, the joblib workers and the Dask workers all call
:func:`compute`, so a case gives the same numbers however it is run.
"""

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from . import __version__
from .casing import sensor_accelerations
from .metrics import expected_lines, peaks, shaft_metrics, spectra, timeseries, wheel_metrics
from .model import Case
from .modes import modes_columns, natural_modes
from .ranges import canonical
from .solve import Raw, run
from .status import ANALYSED


@dataclass(frozen=True)
class CaseResult:
    """One computed case, as plain columns (picklable; no pandas).

    Attributes
    ----------
    case_id : str
    case : dict  the ``cases`` row: status, message, where and when it failed, swept
        values with units, wall time
    metrics, shafts, spectra, peaks, modes, lines, timeseries : dict of columns, or None
        The datasets' columns; None for a case that produced none (or no time series).
        ``modes``: the linearised modes; ``lines``: each wheel's expected lines
        (what the report, the Campbell plot and claim 9 read).
    raw : solve.Raw or None  the kernel's arrays, kept only in the computing process
    """

    case_id: str
    case: dict[str, Any]
    metrics: dict[str, Any] | None = None
    shafts: dict[str, Any] | None = None
    spectra: dict[str, Any] | None = None
    peaks: dict[str, Any] | None = None
    timeseries: dict[str, Any] | None = None
    modes: dict[str, Any] | None = None
    lines: dict[str, Any] | None = None
    raw: Raw | None = None
    sound: dict[str, Any] | None = None  # with --audio: one row per listener channel (sound.py)
    audio: np.ndarray | None = None  # with --audio: the pressure (n, nc) [Pa], written as WAV

    @property
    def status(self) -> str:
        """The case's status name (:mod:`rattle_sweep.status`)."""
        return self.case["status"]

    def dataset(self, name: str) -> dict[str, Any] | None:
        """Columns of dataset ``name`` (``metrics``, ``shafts``, ...), or None."""
        return getattr(self, name)


def case_row(case: Case, raw: Raw) -> dict[str, Any]:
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
        # Gearbox fields swept by dotted path, named by their path (fields.py).
        **{k: float(v) for k, v in case.swept.items() if "." in k},
    }


def compute(case: Case, with_timeseries: bool = False, audio: bool = False) -> CaseResult:
    """Run and analyse one case; any failure is a status, never an exception.

    A numerical failure has its own status; anything else raised while computing
    (a bug, or a value no check foresaw) is an ``error`` row with the exception's
    type and text, so that a sweep loses that case only.

    Returns
    -------
    CaseResult
        With the raw arrays; :func:`strip_raw` before sending it to another process.
    """
    start = time.perf_counter()
    try:
        with np.errstate(all="ignore"):  # overflow is caught as data, not printed
            return _compute(case, with_timeseries, audio)
    except Exception as err:  # noqa: BLE001 - said in the row, the sweep goes on
        text = str(err).splitlines()[0] if str(err) else ""
        return failed_result(case, "error", f"{type(err).__name__}: {text}",
                             time.perf_counter() - start)


def failed_result(case: Case, status: str, message: str, wall_s: float = 0.0) -> CaseResult:
    """The result of a case that produced nothing but its ``cases`` row."""
    # No arrays in a failed case: solve.Raw's array fields are None here (its annotations
    # say arrays, which every run's Raw has; only this row-only record lacks them).
    raw = Raw(status, message, math.nan, "", None, None, None, None, None,  # type: ignore[arg-type]
              0.0, 0, 0, 0.0, wall_s)
    return CaseResult(case.case_id, case_row(case, raw))


def _compute(case: Case, with_timeseries: bool, audio: bool = False) -> CaseResult:
    raw = run(case)
    row = case_row(case, raw)
    if raw.status not in ANALYSED:
        return CaseResult(case.case_id, row, raw=raw)
    metrics = wheel_metrics(case, raw)
    casing = sensor_accelerations(case, raw)  # MODEL.md §12, after the time loop
    spectra_cols = spectra(case, raw, casing)
    modes = natural_modes(case, x0=raw.x0, p=raw.params)
    peak_cols, bands = peaks(case, spectra_cols, modes)
    metrics.update(bands)
    sound = pressure = None
    if audio:  # MODEL.md §14: the sound at a listener, its metrics (sound.py)
        from .sound import case_audio

        sound, audio_row, snd = case_audio(case, raw, casing)
        row.update(audio_row)
        pressure = snd.pressure_pa
    return CaseResult(case.case_id, row, metrics, shaft_metrics(case, raw), spectra_cols,
                      peak_cols, timeseries(case, raw, casing) if with_timeseries else None,
                      modes_columns(modes), expected_lines(case), raw, sound, pressure)


def strip_raw(result: CaseResult) -> CaseResult:
    """Drop the raw arrays (kept only for in-process use) before sending results back."""
    return replace(result, raw=None)


__all__ = ["CaseResult", "compute", "case_row", "failed_result", "strip_raw"]
