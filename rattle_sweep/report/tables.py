"""One table model, drawn as rich on the terminal and as markdown in a report.

A :class:`TableModel` holds plain cells and which of them to emphasise (a
wheel that rattles, a case that did not finish ok); :meth:`TableModel.rich`
and :meth:`TableModel.markdown` draw it. The RR table of a sweep (printed at
the end of every sweep and by ``report``), the resonance-band table and the
markdown report are all built from it.
"""

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..reference import RATTLE_RR
from .results import SHORT, axis_value

if TYPE_CHECKING:
    import pandas as pd
    from rich.table import Table

    from ..design import SampleResult
    from .results import SweepResults

BAND_CAPTION = ("band: centre of the 1/6-octave smoothed spectrum over 150-3000 Hz with the "
                "mesh lines and their sidebands removed; mode: the wheel's linearised film mode")
RATTLES = "rattles"  # emphasis of an RR > 1 cell
NOT_OK = "not_ok"  # emphasis of a status other than ok


@dataclass
class TableModel:
    """A table of text cells; ``emphasis[(row, col)]`` marks cells to highlight."""

    title: str
    header: list[str]
    rows: list[list[str]]
    emphasis: dict[tuple[int, int], str] = field(default_factory=dict)
    left: int = 0  # the last ``left`` columns are left-aligned and not wrapped

    def rich(self, styles: Mapping[str | None, str] | None = None) -> "Table":
        """A ``rich.table.Table`` (bold red: rattles; red: a status not ok)."""
        from rich.table import Table

        styles = styles or {RATTLES: "bold red", NOT_OK: "red"}
        table = Table(title=self.title)
        n = len(self.header)
        for k, col in enumerate(self.header):
            left = k >= n - self.left
            table.add_column(col, justify="left" if left else "right", no_wrap=left)
        for r, cells in enumerate(self.rows):
            table.add_row(*[_styled(c, styles.get(self.emphasis.get((r, k)))) for k, c in
                            enumerate(cells)])
        return table

    def markdown(self) -> str:
        """The table as markdown (bold for any emphasis), pipes escaped."""
        lines = ["| " + " | ".join(self.header) + " |", "|" + "---|" * len(self.header)]
        for r, cells in enumerate(self.rows):
            shown = [f"**{c}**" if (r, k) in self.emphasis else c for k, c in enumerate(cells)]
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in shown) + " |")
        return "\n".join(lines)


def _styled(text: str, style: str | None) -> str:
    return f"[{style}]{text}[/{style}]" if style else text


def _fmt_rr(value: float | None) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.2f}"


def rr_table(title: str, cases: "pd.DataFrame", axes: Sequence[str], wheels: Sequence[str],
             rr: Mapping[tuple[str, str], float], case_column: bool = True) -> TableModel:
    """RR max per wheel, one row per case: swept values, rattling wheels, status.

    ``rr`` maps ``(case_id, wheel)`` to RR max (absent: no metrics).
    """
    header = [SHORT.get(c, c) for c in axes] + [f"{w} RR max" for w in wheels] + [
        "rattling", "status"] + (["case"] if case_column else [])
    rows, emphasis = [], {}
    # By column, not itertuples: a gearbox path (meshes.5th.backlash_um) is no attribute name.
    values = {c: cases[c].tolist() for c in axes}
    for r, row in enumerate(cases.itertuples()):
        cells = [f"{values[c][r]:g}" for c in axes]
        for w in wheels:
            rr_value = rr.get((row.case_id, w))
            if rr_value is not None and rr_value > RATTLE_RR:
                emphasis[(r, len(cells))] = RATTLES
            cells.append(_fmt_rr(rr_value))
        rattling = [w for w in wheels if (rr.get((row.case_id, w)) or 0.0) > RATTLE_RR]
        if row.status != "ok":
            emphasis[(r, len(cells) + 1)] = NOT_OK
        cells += [", ".join(rattling) or "none", row.status]
        rows.append(cells + ([row.case_id] if case_column else []))
    return TableModel(title, header, rows, emphasis, left=3 if case_column else 2)


def results_rr_table(results: "SweepResults") -> TableModel:
    """The RR table of a collected sweep (:class:`~rattle_sweep.report.results.SweepResults`)."""
    rr = {(cid, w): float(v) for cid, row in results.rr.iterrows() for w, v in row.items()
          if not math.isnan(v)} if results.wheels else {}
    return rr_table(f"{results.name}: RR max per wheel (bold red: rattles, RR > 1)",
                    results.cases, [*results.axes] or [results.primary], results.wheels, rr)


def _fmt_band(centre: float, mode: float) -> str:
    fmt = ["-" if math.isnan(v) else f"{v:.0f}" for v in (centre, mode)]
    return "-" if fmt == ["-", "-"] else f"{fmt[0]} / {fmt[1]}"


def band_table(results: "SweepResults") -> TableModel:
    """The resonance-band table: swept values, ``band / film mode`` Hz per wheel."""
    cols = [*results.axes] or [results.primary]
    rows = []
    values = {c: results.cases[c].tolist() for c in cols}
    for r, row in enumerate(results.cases.itertuples()):
        cells = [f"{values[c][r]:g}" for c in cols]
        for wheel in results.wheels:
            band = results.bands.loc[(row.case_id, wheel)]
            cells.append(_fmt_band(float(band.band_hz), float(band.film_mode_hz)))
        rows.append(cells)
    return TableModel("resonance band [Hz]", [SHORT.get(c, c) for c in cols]
                      + list(results.wheels), rows)


def settings_line(results: "SweepResults") -> str:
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


def print_report(results: "SweepResults") -> None:
    """The summary and resonance-band tables on the terminal (rich)."""
    from .console import console

    console.print(results_rr_table(results).rich())
    console.print(band_table(results).rich())
    console.print(f"resonance band cells: band / mode [Hz]; {BAND_CAPTION}")
    console.print(settings_line(results) + f"; results in {results.directory}/")
    for note in results.notes:
        console.print(f"note: {note}")


def markdown(results: "SweepResults", figures: Iterable[tuple[str, Path]] = (),
             base_dir: Path | None = None, figure_notes: Iterable[str] = ()) -> str:
    """The report as markdown.

    ``figures`` are ``(caption, path)`` pairs, linked relative to ``base_dir``
    (the markdown file's folder); ``figure_notes`` say which figures were skipped.
    """
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    parts = [f"# {results.name}: rattle report", "", settings_line(results)
             + f"; results in `{results.directory}`.", "",
             "## RR max per wheel", "", "Bold: the wheel rattles (RR max > 1).", "",
             results_rr_table(results).markdown(), "",
             "## Resonance band [Hz]: band / film mode", "",
             BAND_CAPTION[0].upper() + BAND_CAPTION[1:] + ".", "",
             band_table(results).markdown(), ""]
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


def _g(value: Any, fmt: str = "{:.3g}") -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else (
        fmt.format(value))


def probability_table(result: "SampleResult") -> TableModel:
    """Per wheel: rattling cases, P(RR max > 1) and its 95 % Wilson interval."""
    rows, emphasis = [], {}
    for r, p in enumerate(result.probabilities):
        if p["rattling"]:
            emphasis[(r, 2)] = RATTLES
        rows.append([p["wheel"], str(p["cases"]), str(p["rattling"]), _g(p["p_rattle"]),
                     f"{_g(p['p_low'])} - {_g(p['p_high'])}"])
    return TableModel("P(RR max > 1) per wheel (95 % Wilson interval)",
                      ["wheel", "cases", "rattling", "P(rattle)", "95 % interval"], rows, emphasis)


def influence_table(result: "SampleResult") -> TableModel:
    """Per wheel, the parameters by |Spearman rank correlation| of RR max, with Sobol' S1."""
    rows = []
    for wheel in result.wheels:
        mine = [i for i in result.influence if i["wheel"] == wheel]
        mine.sort(key=lambda i: -abs(i["spearman"]) if not math.isnan(i["spearman"]) else 0.0)
        for rank, i in enumerate(mine, 1):
            s1 = "-" if math.isnan(i["sobol_s1"]) else (
                f"{i['sobol_s1']:.2f} ± {i['sobol_s1_conf']:.2f}")
            rows.append([wheel, str(rank), i["param"], _g(i["spearman"], "{:+.2f}"),
                         _g(i["p_value"], "{:.2g}"), s1])
    return TableModel("influence on RR max: Spearman rank correlation; first-order Sobol' "
                      "index (RBD-FAST)", ["wheel", "rank", "parameter", "Spearman ρ", "p",
                                           "Sobol' S1"], rows, left=0)


def onset_table(rows: Sequence[Mapping[str, Any]], key: str) -> TableModel:
    """The onsets: wheel, onset value, its bracket, status and direction."""
    from ..onset import CROSSES

    label = SHORT.get(key, key)
    cells, emphasis = [], {}
    for r, row in enumerate(rows):
        if row["status"] != CROSSES:
            emphasis[(r, 3)] = NOT_OK
        crossing = (f"{row['crossing']} of {row['crossings']}" if row["crossings"] else "-")
        cells.append([row["wheel"], _g(row["onset"], "{:.4g}"),
                      f"{row['bracket_low']:.4g} - {row['bracket_high']:.4g}", row["status"],
                      crossing, row["direction"], row.get("note", "")])
    return TableModel(f"rattle onset along {label}: RR max = 1",
                      ["wheel", f"onset {label}", "bracket", "status", "crossing", "direction",
                       "note"], cells, emphasis, left=2)
