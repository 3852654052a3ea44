"""The sweep report, ``rattle-sweep report DIR``: summary tables, markdown, figures.

A result directory is read back as the cases its ``sweep.toml`` plans (cases
of an earlier run left in the same folder, e.g. at another time step, have
other case ids and are left out), with every wheel's RR max and its resonance
band as the sweep stored it in ``metrics`` (``band_hz``, the centre of the
smoothed envelope with the mesh lines removed, :func:`rattle_sweep.peaks.resonance_band`;
``film_mode_hz``, the wheel's linearised film mode). The figures are drawn by
:mod:`rattle_sweep.plots` (matplotlib is imported only there, and only when
figures are asked for).
"""

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..axes import AXES
from ..errors import InputError

if TYPE_CHECKING:  # pandas is imported when a results folder is read
    import pandas as pd

    from ..model import Case

# case keyword -> (what it is, unit), for axis labels and table headers
AXIS_LABELS = {kw: (what, unit) for kw, unit, what in AXES.values()}
SHORT = {"temperature_c": "T [°C]", "journal_clearance_um": "clearance [µm]",
         "backlash_um": "backlash [µm]", "idle_rpm": "speed [rpm]",
         "viscosity_pa_s": "η [Pa s]"}  # table headers
BAND_COLUMNS = ("band_hz", "film_mode_hz")  # stored in metrics, read by the band table
SPECTRA_CHUNK = 64  # cases read per spectra query: bounded memory on big sweeps


@dataclass
class SweepResults:
    """A result directory read back for the report.

    Attributes
    ----------
    directory : Path
    name : str
        The sweep's name (``sweep.toml``) or the folder name.
    gearbox : str
        Built-in name or path the cases were resolved from.
    axes : list of str
        Swept case keywords (more than one value), in the sweep's order.
    fixed : dict
        Single-valued axes of the sweep: keyword -> value.
    cases : DataFrame
        One ``cases`` row per finished case of the sweep, sorted by the axes.
    wheels : list of str
    rr : DataFrame
        RR max, index case_id, one column per wheel (NaN for a failed case).
    bands : DataFrame
        Index (case_id, wheel); columns ``band_hz`` (resonance band centre, as
        stored in ``metrics``) and ``film_mode_hz`` (linearised film mode).
    lines, modes : DataFrame
        The ``lines`` (each wheel's expected lines) and ``modes`` datasets.
    sweep : dict
        ``sweep.toml`` as read ({} when absent).
    notes : list of str
        What was left out and why, for the reader.
    """

    directory: Path
    name: str
    gearbox: str
    axes: list[str]
    fixed: dict[str, Any]
    cases: "pd.DataFrame"
    wheels: list[str]
    rr: "pd.DataFrame"
    bands: "pd.DataFrame"
    lines: "pd.DataFrame"
    modes: "pd.DataFrame"
    sweep: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def lines_of(self, case_id: str, wheel: str) -> "pd.DataFrame":
        """The stored expected lines of one wheel in one case (empty if none)."""
        if not len(self.lines):
            return self.lines
        return self.lines[(self.lines.case_id == case_id) & (self.lines.wheel == wheel)]

    def case(self, case_id: str) -> "Case | None":
        """The resolved Case of ``case_id``, from its file's metadata (None if not)."""
        return case_from_metadata(self.directory, case_id)

    @property
    def primary(self) -> str:
        """The first swept axis (the x axis of most figures), or ``temperature_c``."""
        return self.axes[0] if self.axes else next(iter(self.fixed), "temperature_c")

    @property
    def ok_cases(self) -> "pd.DataFrame":
        """Rows of the cases that have metrics (status ok or not_settled)."""
        return self.cases[self.cases.case_id.isin(self.rr.dropna(how="all").index)]

    def slice_cases(self, keep: Iterable[str]) -> "pd.DataFrame":
        """Rows whose swept axes other than ``keep`` sit at their first value."""
        rows = self.ok_cases
        for axis in self.axes:
            if axis not in keep:
                rows = rows[rows[axis] == rows[axis].min()] if len(rows) else rows
        return rows

    def slice_note(self, keep: Iterable[str]) -> str:
        """Where the slice of :meth:`slice_cases` is taken, as text ('' if nowhere)."""
        rows = self.ok_cases
        parts = [axis_value(a, rows[a].min()) for a in self.axes if a not in keep and len(rows)]
        parts += [axis_value(a, v) for a, v in self.fixed.items()]
        return ", ".join(parts)


def axis_label(keyword: str) -> str:
    """``oil temperature [°C]`` for an axis keyword."""
    what, unit = AXIS_LABELS.get(keyword, (keyword, ""))
    return f"{what} [{unit}]" if unit else what


def axis_value(keyword: str, value: float) -> str:
    """``temperature_c = 20 °C`` style text."""
    unit = AXIS_LABELS.get(keyword, ("", ""))[1]
    return f"{AXIS_LABELS.get(keyword, (keyword,))[0]} {value:g} {unit}".rstrip()


def _read_sweep_toml(directory: str | Path) -> dict[str, Any]:
    path = Path(directory) / "sweep.toml"
    if not path.is_file():
        return {}
    from ..readers import read_toml

    return read_toml(path, "dir")


def case_from_metadata(directory: str | Path, case_id: str) -> "Case | None":
    """The :class:`~rattle_sweep.model.Case` a result file was computed for, from its metadata.

    Resolved from the parameters stored in ``cases/<case_id>.parquet`` (the
    gearbox table with its overrides, temperature, viscosity, solver), not by
    re-planning the sweep. None when they cannot be resolved any more.
    """
    from ..model import Solver, resolve_case
    from ..storage import read_metadata

    try:
        params = read_metadata(Path(directory) / "cases" / f"{case_id}.parquet")["parameters"]
        return resolve_case(params["gearbox"], temperature_c=params["temperature_c"],
                            viscosity_pa_s=params["viscosity_pa_s"],
                            solver=Solver(**params["solver"]))
    except (InputError, OSError, KeyError, TypeError, ValueError):
        return None


def collect(directory: str | Path) -> SweepResults:
    """Read ``directory`` for the report (InputError if it holds no finished case).

    The sweep's cases are the ids listed in ``sweep.toml``; a folder without
    that list (or without ``sweep.toml``) is reported whole.
    """
    import pandas as pd

    from ..storage import load

    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(("dir", f"{directory}: no such directory"))
    notes = []
    table = _read_sweep_toml(directory)
    all_cases = load(directory, "cases").drop_duplicates("case_id")
    listed = table.get("case_ids")
    if listed is not None:
        cases = all_cases[all_cases.case_id.isin(listed)]
        other = len(all_cases) - len(cases)
        if other:
            notes.append(f"{other} other case(s) in {directory}/ are not part of its "
                         "sweep.toml (an earlier run) and are left out")
        missing = len(set(listed)) - len(cases)
        if missing:
            notes.append(f"{missing} case(s) of the sweep are not finished yet")
        if cases.empty:
            raise InputError(("dir", f"{directory} holds no finished case of its sweep.toml "
                              f"({len(all_cases)} case(s) of other runs)"))
    else:
        cases = all_cases
        if table:
            notes.append("sweep.toml lists no case ids (written by an older version): every "
                         "case in the folder is reported")
    if table.get("axes"):
        axes = [k for k, v in table["axes"].items() if len(v) > 1]
        fixed = {k: v[0] for k, v in table["axes"].items() if len(v) == 1}
        gearbox = table.get("gearbox", str(cases.gearbox.iloc[0]))
    else:
        axes = [k for k in AXIS_LABELS if k in cases and cases[k].nunique() > 1]
        fixed = {}
        gearbox = str(cases.gearbox.iloc[0])
    cases = cases.sort_values([*axes, "case_id"], kind="stable").reset_index(drop=True)
    ids = list(cases.case_id)
    metrics = load(directory, "metrics", filters=[("case_id", "in", ids)])
    if len(metrics) and not set(BAND_COLUMNS) <= set(metrics.columns):
        notes.append("metrics without band_hz / film_mode_hz (results of an older version): "
                     "no resonance bands")
    metrics = metrics.reindex(columns=["case_id", "wheel", "rr_max", *BAND_COLUMNS])
    if metrics.empty:
        wheels = []
        rr = pd.DataFrame(index=pd.Index(ids, name="case_id"))
        bands = pd.DataFrame(columns=list(BAND_COLUMNS),
                             index=pd.MultiIndex.from_tuples([], names=["case_id", "wheel"]))
    else:
        wheels = list(dict.fromkeys(metrics.wheel))
        rr = metrics.pivot(index="case_id", columns="wheel", values="rr_max").reindex(
            index=ids, columns=wheels)
        full = pd.MultiIndex.from_product([ids, wheels], names=["case_id", "wheel"])
        bands = metrics.set_index(["case_id", "wheel"])[list(BAND_COLUMNS)].reindex(full)
    lines = load(directory, "lines", filters=[("case_id", "in", ids)])
    modes = load(directory, "modes", filters=[("case_id", "in", ids)])
    if lines.empty and wheels:
        notes.append("no lines/ dataset (results of an older version): no mesh or order "
                     "lines in the figures")
    return SweepResults(directory, table.get("name", directory.name), gearbox, axes, fixed,
                        cases, wheels, rr, bands, lines, modes, table, notes)


def spectral_lines(results: SweepResults, case_id: str, wheel: str) -> tuple[list[float], float]:
    """The lines that explain a wheel's spectrum, as stored in ``lines/``.

    Returns
    -------
    mesh_hz : list of float  fundamentals of the meshes the wheel is in [Hz]
    crank_hz : float         crank rotation frequency [Hz] (nan if not stored)
    """
    rows = results.lines_of(case_id, wheel)
    if not len(rows):  # results of an older version: the crank from the cases row
        rpm = results.cases.set_index("case_id").idle_rpm.get(case_id, float("nan"))
        return [], float(rpm) / 60.0
    crank = rows.freq_hz[rows.kind == "crank"]
    return (list(rows.freq_hz[rows.kind.isin(("mesh", "driven_mesh"))]),
            float(crank.iloc[0]) if len(crank) else float("nan"))


def excitation_orders(results: SweepResults, case_id: str) -> list[float]:
    """The excitation's engine orders, as stored (none for a measured record)."""
    rows = results.lines[(results.lines.case_id == case_id)
                         & (results.lines.kind == "excitation_order")] if len(
        results.lines) else results.lines
    return sorted({float(k) for k in rows.order}) if len(rows) else []


def read_spectra(results: "SweepResults", channels: Iterable[str], case_ids: Iterable[str],
                 fmax_hz: float | None = None) -> dict[tuple[str, str], tuple[Any, Any]]:
    """Spectra of ``channels`` for ``case_ids``: ``{(case_id, channel): (freq, amp)}``."""
    from ..storage import load

    out: dict[tuple[str, str], tuple[Any, Any]] = {}
    ids = list(case_ids)
    for start in range(0, len(ids), SPECTRA_CHUNK):
        filters: list[tuple[str, str, Any]] = [("case_id", "in", ids[start:start + SPECTRA_CHUNK]),
                   ("channel", "in", list(channels))]
        if fmax_hz is not None:
            filters.append(("freq_hz", "<=", float(fmax_hz)))
        frame = load(results.directory, "spectra",
                     columns=["channel", "freq_hz", "amplitude", "unit"], filters=filters)
        if frame.empty:
            continue
        for (cid, channel), group in frame.groupby(["case_id", "channel"], sort=False):
            group = group.sort_values("freq_hz")
            out[(cid, channel)] = (group.freq_hz.to_numpy(), group.amplitude.to_numpy())
    return out


# ------------------------------------------------------------------ choices (checked)
def choose_wheel(results: SweepResults, wheel: str | None = None) -> str | None:
    """The named wheel, or the one with the highest RR max in the sweep."""
    if wheel is not None:
        if wheel not in results.wheels:
            raise InputError(("wheel", f"{wheel!r} is not a wheel of this sweep; accepted: "
                              + ", ".join(results.wheels)))
        return wheel
    if not results.wheels:
        return None
    return str(results.rr.max().idxmax()) if results.rr.notna().any().any() else (
        results.wheels[0])


def choose_cases(results: SweepResults, text: str | None = None) -> list[str]:
    """Case ids for time histories: a comma list (unique prefixes), else coldest and hottest."""
    ids = list(results.cases.case_id)
    if text:
        chosen = []
        for item in (s.strip() for s in text.split(",")):
            match = [cid for cid in ids if cid.startswith(item)] if item else []
            if len(match) != 1:
                why = "matches no case" if not match else f"matches {len(match)} cases"
                raise InputError(("cases", f"{item!r} {why} of this sweep; accepted: case ids "
                                  "from the cases/ folder (a unique prefix is enough)"))
            chosen.append(match[0])
        return list(dict.fromkeys(chosen))
    rows = results.ok_cases
    if rows.empty:
        return []
    key = "temperature_c" if rows.temperature_c.nunique() > 1 else results.primary
    ordered = rows.sort_values([key, "case_id"], kind="stable")
    return list(dict.fromkeys([ordered.case_id.iloc[0], ordered.case_id.iloc[-1]]))


def check_channel(results: SweepResults, channel: str | None, wheel: str | None) -> str:
    """The overlay's channel: the named one (checked) or ``<wheel>.accel_tangential``."""
    from ..storage import load

    sample = results.ok_cases.case_id.iloc[:1].tolist()
    frame = load(results.directory, "spectra", columns=["channel"],
                 filters=[("case_id", "in", sample)]) if sample else None
    known = [] if frame is None or frame.empty else list(dict.fromkeys(frame.channel))
    if channel is None:
        channel = f"{wheel}.accel_tangential"
    if channel not in known:
        raise InputError(("channel", f"{channel!r} is not a spectra channel of this sweep; "
                          "accepted: " + (", ".join(known) or "none (no spectra)")))
    return channel
