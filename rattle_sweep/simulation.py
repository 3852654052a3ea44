"""``simulate()``: one case in one call, results as pandas DataFrames."""

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from .compute import CaseResult, compute, strip_raw
from .model import Case, Solver, resolve_case
from .sound import with_wavs
from .storage import prepare_dir, write_case

if TYPE_CHECKING:
    from .solve import Raw


@dataclass
class Result:
    """One simulated case.

    Attributes
    ----------
    case : Case
    cases : DataFrame  one row: status, message, parameters with units
    metrics : DataFrame  one row per loose wheel (``rr_max``, ``h_drive_pp_um``, ...)
    shafts : DataFrame  one row per lateral shaft direction
    spectra : DataFrame  ``channel, freq_hz, amplitude, unit``
    peaks : DataFrame  strongest peaks of each wheel spectrum, labelled by source
    timeseries : DataFrame or None  block means over the analysis window
    raw : solve.Raw  the kernel's arrays (SI)
    output : compute.CaseResult  the same results as plain columns (what is written)
    """

    case: Case
    cases: pd.DataFrame
    metrics: pd.DataFrame
    shafts: pd.DataFrame
    spectra: pd.DataFrame
    peaks: pd.DataFrame
    timeseries: pd.DataFrame | None
    raw: "Raw | None"
    output: CaseResult  # without its raw arrays

    @property
    def ok(self) -> bool:
        """True when the case finished with status ``ok``."""
        return self.cases["status"].iloc[0] == "ok"

    @property
    def status(self) -> str:
        """The case's status string."""
        return self.cases["status"].iloc[0]

    def write(self, out_dir: str | Path) -> Path:
        """Write the case's datasets into ``out_dir``."""
        out = prepare_dir(out_dir)
        write_case(out, with_wavs(out, self.output), self.case.parameters)
        return out


def _frame(cols: dict[str, Any] | None, case_id: str) -> pd.DataFrame:
    if cols is None:
        return pd.DataFrame()
    frame = pd.DataFrame(cols)
    frame.insert(0, "case_id", case_id)
    return frame


def simulate(gearbox: "str | Path | dict[str, Any] | Case" = "pair", *, timeseries: bool = True,
             duration_s: float | None = None, settle_s: float | None = None,
             dt_us: float | None = None, solver: Solver | None = None, audio: bool = False,
             **overrides: Any) -> "Result":
    """Simulate one case.

    Parameters
    ----------
    gearbox : str, dict or Case
        Built-in name (``"pair"``, ``"transaxle"``), TOML path, a table, or a
        resolved :class:`~rattle_sweep.model.Case` (then no overrides).
    timeseries : bool
        Keep the stored time series (block means over the window).
    audio : bool
        Also the sound at a listener and its metrics (``output.sound``; MODEL.md §14).
    duration_s, settle_s, dt_us : float, optional
        Solver settings (analysis window, settling time, step).
    **overrides
        ``temperature_c``, ``viscosity_pa_s``, ``journal_clearance_um``,
        ``backlash_um``, ``idle_rpm``, ``journal``, ``mesh``, ``gearbox_overrides``.

    Returns
    -------
    Result
    """
    if isinstance(gearbox, Case):
        case = gearbox
    else:
        solver = (solver or Solver()).replaced(duration_s=duration_s, settle_s=settle_s,
                                               dt_us=dt_us)
        case = resolve_case(gearbox, solver=solver, **overrides)
    out = compute(case, with_timeseries=timeseries, audio=audio)
    cid = case.case_id
    return Result(case, pd.DataFrame([out.case]), _frame(out.metrics, cid),
                  _frame(out.shafts, cid), _frame(out.spectra, cid), _frame(out.peaks, cid),
                  _frame(out.timeseries, cid) if timeseries else None, out.raw, strip_raw(out))
