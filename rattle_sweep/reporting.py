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

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError

# case keyword -> (what it is, unit), for axis labels and table headers
AXIS_LABELS = {
    "temperature_c": ("oil temperature", "°C"),
    "journal_clearance_um": ("journal clearance", "µm"),
    "backlash_um": ("backlash", "µm"),
    "idle_rpm": ("idle speed", "rpm"),
    "viscosity_pa_s": ("viscosity", "Pa s"),
}
SHORT = {"temperature_c": "T [°C]", "journal_clearance_um": "clearance [µm]",
         "backlash_um": "backlash [µm]", "idle_rpm": "speed [rpm]",
         "viscosity_pa_s": "η [Pa s]"}  # table headers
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
    resolved : dict
        case_id -> :class:`rattle_sweep.model.Case` (absent if not resolvable).
    wheels : list of str
    rr : DataFrame
        RR max, index case_id, one column per wheel (NaN for a failed case).
    bands : DataFrame
        Index (case_id, wheel); columns ``band_hz`` (resonance band centre, as
        stored in ``metrics``) and ``film_mode_hz`` (linearised film mode).
    sweep : dict
        ``sweep.toml`` as read ({} when absent).
    notes : list of str
        What was left out and why, for the reader.
    """

    directory: Path
    name: str
    gearbox: str
    axes: list
    fixed: dict
    cases: object
    resolved: dict
    wheels: list
    rr: object
    bands: object
    sweep: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    @property
    def primary(self):
        """The first swept axis (the x axis of most figures), or ``temperature_c``."""
        return self.axes[0] if self.axes else next(iter(self.fixed), "temperature_c")

    @property
    def ok_cases(self):
        """Rows of the cases that have metrics (status ok or not_settled)."""
        return self.cases[self.cases.case_id.isin(self.rr.dropna(how="all").index)]

    def slice_cases(self, keep):
        """Rows whose swept axes other than ``keep`` sit at their first value."""
        rows = self.ok_cases
        for axis in self.axes:
            if axis not in keep:
                rows = rows[rows[axis] == rows[axis].min()] if len(rows) else rows
        return rows

    def slice_note(self, keep):
        """Where the slice of :meth:`slice_cases` is taken, as text ('' if nowhere)."""
        rows = self.ok_cases
        parts = [axis_value(a, rows[a].min()) for a in self.axes if a not in keep and len(rows)]
        parts += [axis_value(a, v) for a, v in self.fixed.items()]
        return ", ".join(parts)


def axis_label(keyword):
    """``oil temperature [°C]`` for an axis keyword."""
    what, unit = AXIS_LABELS.get(keyword, (keyword, ""))
    return f"{what} [{unit}]" if unit else what


def axis_value(keyword, value):
    """``temperature_c = 20 °C`` style text."""
    unit = AXIS_LABELS.get(keyword, ("", ""))[1]
    return f"{AXIS_LABELS.get(keyword, (keyword,))[0]} {value:g} {unit}".rstrip()


def _read_sweep_toml(directory):
    path = Path(directory) / "sweep.toml"
    if not path.is_file():
        return {}
    from .readers import read_toml

    return read_toml(path, "dir")


def _spec_from_table(table):
    from dataclasses import fields

    from .model import Solver
    from .sweep import SweepSpec

    known = {f.name for f in fields(Solver)}
    solver = Solver(**{k: v for k, v in table.get("solver", {}).items() if k in known})
    return SweepSpec(name=table.get("name", ""), gearbox=table["gearbox"],
                     axes={k: list(v) for k, v in table["axes"].items()}, solver=solver,
                     timeseries=table.get("outputs", {}).get("timeseries", False),
                     journal=table.get("journal"), mesh=table.get("mesh"),
                     gearbox_overrides=table.get("gearbox_overrides", {}))


def _planned(table, notes):
    """``{case_id: Case}`` of the sweep in ``sweep.toml``; None if it cannot be planned."""
    from .sweep import plan

    try:
        return {c.case_id: c for c in plan(_spec_from_table(table))}
    except (InputError, KeyError, TypeError) as err:
        problem = "; ".join(f"{f}: {m}" for f, m in err.problems) if isinstance(
            err, InputError) else f"missing or bad {err}"
        notes.append(f"sweep.toml could not be planned ({problem}): every case in the folder "
                     "is reported and the gearbox is re-read from the cases")
        return None


def _resolve_row(gearbox, row, axes):
    """A Case for a cases row when ``sweep.toml`` is missing (lines, modes); None if not."""
    from .model import resolve_case

    kwargs = {}
    for key in ("temperature_c", *axes):
        value = getattr(row, key, None)
        if value is not None and not (isinstance(value, float) and math.isnan(value)):
            kwargs[key] = float(value)
    try:
        return resolve_case(gearbox, **kwargs)
    except InputError:
        return None


def collect(directory):
    """Read ``directory`` for the report (InputError if it holds no finished case)."""
    import pandas as pd

    from .storage import load

    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(("dir", f"{directory}: no such directory"))
    notes = []
    table = _read_sweep_toml(directory)
    all_cases = load(directory, "cases")
    planned = _planned(table, notes) if table else None
    if planned is not None:
        cases = all_cases[all_cases.case_id.isin(planned)]
        other = len(all_cases) - len(cases)
        if other:
            notes.append(f"{other} other case(s) in {directory}/ are not part of its "
                         "sweep.toml (an earlier run) and are left out")
        missing = len(set(planned)) - len(cases)
        if missing:
            notes.append(f"{missing} case(s) of the sweep are not finished yet")
        if cases.empty:
            raise InputError(("dir", f"{directory} holds no finished case of its sweep.toml "
                              f"({len(all_cases)} case(s) of other runs)"))
        axes_table = table["axes"]
        axes = [k for k, v in axes_table.items() if len(v) > 1]
        fixed = {k: v[0] for k, v in axes_table.items() if len(v) == 1}
        gearbox = table["gearbox"]
        resolved = {cid: planned[cid] for cid in cases.case_id}
    else:
        cases = all_cases.drop_duplicates("case_id")
        axes = [k for k in AXIS_LABELS if k in cases and cases[k].nunique() > 1]
        fixed = {}
        gearbox = str(cases.gearbox.iloc[0])
        resolved = {}
        for row in cases.itertuples():
            case = _resolve_row(row.gearbox, row, axes)
            if case is not None:
                resolved[row.case_id] = case
        if len(resolved) < len(cases):
            notes.append(f"gearbox {gearbox!r} could not be re-read: no mesh lines, orders "
                         "or modes for some cases")
    cases = cases.sort_values([*axes, "case_id"], kind="stable").reset_index(drop=True)
    ids = list(cases.case_id)
    metrics = load(directory, "metrics", columns=["wheel", "rr_max", *BAND_COLUMNS],
                   filters=[("case_id", "in", ids)])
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
    return SweepResults(directory, table.get("name", directory.name), gearbox, axes, fixed,
                        cases, resolved, wheels, rr, bands, table, notes)


def spectral_lines(case, wheel):
    """The lines that explain a wheel's spectrum.

    Returns
    -------
    mesh_hz : list of float  fundamentals of the meshes the wheel is in [Hz]
    crank_hz : float         crank rotation frequency [Hz]
    """
    from .metrics import wheel_mesh_frequencies_hz

    return wheel_mesh_frequencies_hz(case, wheel), case.idle_rpm / 60.0


def excitation_orders(case):
    """The excitation's engine orders (none listed for a measured record)."""
    exc = case.gearbox.excitation
    return [] if exc.get("kind") == "measured" else [float(k) for k in exc["orders"]]


def read_spectra(results, channels, case_ids, fmax_hz=None):
    """Spectra of ``channels`` for ``case_ids``: ``{(case_id, channel): (freq, amp)}``."""
    from .storage import load

    out = {}
    ids = list(case_ids)
    for start in range(0, len(ids), SPECTRA_CHUNK):
        filters = [("case_id", "in", ids[start:start + SPECTRA_CHUNK]),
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
def choose_wheel(results, wheel=None):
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


def choose_cases(results, text=None):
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


def check_channel(results, channel, wheel):
    """The overlay's channel: the named one (checked) or ``<wheel>.accel_tangential``."""
    from .storage import load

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


# ----------------------------------------------------------------------------- tables
def _fmt_rr(value, markup):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    text = f"{value:.2f}"
    if value > 1.0:
        return markup.format(text)
    return text


def _fmt_band(centre, mode):
    fmt = ["-" if math.isnan(v) else f"{v:.0f}" for v in (centre, mode)]
    return "-" if fmt == ["-", "-"] else f"{fmt[0]} / {fmt[1]}"


def table_rows(results, markup="{}"):
    """Rows of the summary: swept values, RR max per wheel, rattling wheels, status."""
    cols = [*results.axes] or [results.primary]
    rows = []
    for row in results.cases.itertuples():
        rr = results.rr.loc[row.case_id] if results.wheels else {}
        cells = [f"{getattr(row, c):g}" for c in cols]
        cells += [_fmt_rr(rr[w], markup) for w in results.wheels]
        rattling = [w for w in results.wheels if rr[w] > 1.0]
        cells += [", ".join(rattling) or "none", row.status, row.case_id]
        rows.append(cells)
    header = [SHORT.get(c, c) for c in cols] + [f"{w} RR max" for w in results.wheels] + [
        "rattling", "status", "case"]
    return header, rows


def band_rows(results):
    """Rows of the resonance-band table: swept values, ``band / film mode`` Hz per wheel."""
    cols = [*results.axes] or [results.primary]
    rows = []
    for row in results.cases.itertuples():
        cells = [f"{getattr(row, c):g}" for c in cols]
        for wheel in results.wheels:
            band = results.bands.loc[(row.case_id, wheel)]
            cells.append(_fmt_band(float(band.band_hz), float(band.film_mode_hz)))
        rows.append(cells)
    return [SHORT.get(c, c) for c in cols] + list(results.wheels), rows


def settings_line(results):
    """Gearbox, fixed values and solver settings in one line."""
    parts = [f"gearbox {results.gearbox}"]
    parts += [axis_value(k, v) for k, v in results.fixed.items()]
    solver = results.sweep.get("solver", {})
    if solver:
        parts.append(f"analysis window {solver.get('duration_s', math.nan):g} s after "
                     f"{solver.get('settle_s', math.nan):g} s settling, dt = "
                     f"{solver.get('dt_us', math.nan):g} µs")
    parts.append(f"{len(results.cases)} cases")
    return "; ".join(parts)


BAND_COLUMNS = ("band_hz", "film_mode_hz")
BAND_CAPTION = ("band: centre of the 1/6-octave smoothed spectrum over 150-3000 Hz with the "
                "mesh lines and their sidebands removed; mode: the wheel's linearised film mode")


def print_report(results):
    """The summary and impact-band tables on the terminal (rich)."""
    from rich.table import Table

    from .report import console

    header, rows = table_rows(results, "[bold red]{}[/bold red]")
    table = Table(title=f"{results.name}: RR max per wheel (bold red: rattles, RR > 1)")
    for k, col in enumerate(header):
        table.add_column(col, justify="left" if k >= len(header) - 3 else "right",
                         no_wrap=k >= len(header) - 2)  # status and the 16-digit case id
    for cells in rows:
        status = cells[-2]
        cells = [*cells[:-2], status if status == "ok" else f"[red]{status}[/red]", cells[-1]]
        table.add_row(*cells)
    console.print(table)
    header, rows = band_rows(results)
    bands = Table(title="resonance band [Hz]")
    for col in header:
        bands.add_column(col, justify="right")
    for cells in rows:
        bands.add_row(*cells)
    console.print(bands)
    console.print(f"resonance band cells: band / mode [Hz]; {BAND_CAPTION}")
    console.print(settings_line(results) + f"; results in {results.directory}/")
    for note in results.notes:
        console.print(f"note: {note}")


def _md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cells) + " |" for cells in rows]
    return "\n".join(lines)


def markdown(results, figures=(), base_dir=None, figure_notes=()):
    """The report as markdown.

    ``figures`` are ``(caption, path)`` pairs, linked relative to ``base_dir``
    (the markdown file's folder); ``figure_notes`` say which figures were skipped.
    """
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    header, rows = table_rows(results, "**{}**")
    parts = [f"# {results.name}: rattle report", "", settings_line(results)
             + f"; results in `{results.directory}`.", "",
             "## RR max per wheel", "", "Bold: the wheel rattles (RR max > 1).", "",
             _md_table(header, rows), "", "## Resonance band [Hz]: band / film mode", "",
             BAND_CAPTION[0].upper() + BAND_CAPTION[1:] + ".", ""]
    header, rows = band_rows(results)
    parts += [_md_table(header, rows), ""]
    if figures:
        parts += ["## Figures", ""]
        for caption, path in figures:
            rel = Path(os.path.relpath(Path(path).resolve(), base.resolve())).as_posix()
            parts += [f"### {caption}", "", f"![{caption}]({rel})", ""]
    else:
        parts += ["No figures: run `rattle-sweep report DIR --plots` to draw them.", ""]
    notes = [*results.notes, *figure_notes]
    if notes:
        parts += ["## Notes", ""] + [f"* {n}" for n in notes] + [""]
    return "\n".join(parts)
