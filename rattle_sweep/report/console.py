"""Readable terminal output (rich tables): one case, gearbox geometry."""

import math
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from rich.console import Console
from rich.markup import escape
from rich.table import Table

if TYPE_CHECKING:
    from ..design import OnsetResult, SampleResult
    from ..model import Case
    from ..modes import Mode
    from ..sweep import Outcome, SweepSpec

# At least 140 columns (the geometry table's width): a narrow terminal wraps
# lines rather than losing digits to rich's truncation.
console = Console(width=max(140, shutil.get_terminal_size((140, 24)).columns))


def print_geometry(case: "Case") -> None:
    """Derived geometry of every mesh: radii, contact ratios, mesh frequency."""
    from ..metrics import mesh_frequency_hz

    gb = case.gearbox
    table = Table(title=f"{gb.name}: {gb.description}  (at {case.idle_rpm:g} rpm)")
    for col in ("mesh", "driver→driven", "z", "m_n mm", "a mm", "r_p/r_w mm", "r_bp/r_bw mm",
                "β_b °", "ε_α", "ε_β", "p_bt mm", "C_b µm", "f_mesh Hz"):
        table.add_column(col, justify="right")
    for m in gb.meshes:
        g = m.geometry
        table.add_row(
            m.name, f"{m.driver}→{m.driven}", f"{g.teeth_driver}/{g.teeth_driven}",
            f"{g.normal_module * 1e3:.4f}", f"{g.centre_distance * 1e3:.3f}",
            f"{g.pitch_radius_driver * 1e3:.2f}/{g.pitch_radius_driven * 1e3:.2f}",
            f"{g.base_radius_driver * 1e3:.2f}/{g.base_radius_driven * 1e3:.2f}",
            f"{math.degrees(g.base_helix_angle):.2f}", f"{g.transverse_contact_ratio:.3f}",
            f"{g.overlap_ratio:.3f}", f"{g.base_pitch * 1e3:.3f}", f"{g.backlash * 1e6:.0f}",
            f"{mesh_frequency_hz(case, m):.2f}")
    console.print(table)
    console.print(f"lubricant: {gb.lubricant.law}, η({case.temperature_c:g} °C) = "
                  f"{case.viscosity_pa_s:.5g} Pa s")


def print_case(case: "Case", result: Any, out_dir: Path) -> None:
    """Status line and a per-wheel table of one simulated case."""
    row = result.case
    status = row["status"]
    colour = "green" if status == "ok" else "red"
    console.print(f"case {row['case_id']}  {case.gearbox.name}  T = {case.temperature_c:g} °C  "
                  f"η = {case.viscosity_pa_s:.4g} Pa s  [{colour}]{status}[/{colour}]  "
                  f"({row['wall_s']:.1f} s wall, {row['evaluations_per_step']:.2f} force "
                  f"evaluations/step)")
    if row["message"]:
        console.print(f"  {escape(str(row['message']))}")
    if row["duration_s"] > 0 and abs(row["duration_s"] - case.solver.duration_s) > 1e-9:
        console.print(f"  analysis window {row['duration_s']:.6g} s ({case.solver.duration_s:g} s "
                      f"asked, rounded to whole crank revolutions at {case.idle_rpm:g} rpm)")
    metrics = result.metrics
    if metrics:
        table = Table()
        for col in ("wheel", "rattles", "RR max", "RR_kin max", "SR max", "h_drive min µm",
                    "h_drive p-p µm", "impacts/s", "impact µJ/cycle", "drag N m"):
            table.add_column(col, justify="right")
        for k, wheel in enumerate(metrics["wheel"]):
            rattles = metrics["rattles"][k]
            table.add_row(wheel, "[red]yes[/red]" if rattles else "no",
                          f"{metrics['rr_max'][k]:.3f}", f"{metrics['rr_kin_max'][k]:.3f}",
                          f"{metrics['sr_max'][k]:.3f}", f"{metrics['h_drive_min_um'][k]:.2f}",
                          f"{metrics['h_drive_pp_um'][k]:.2f}",
                          f"{metrics['impact_rate_hz'][k]:.1f}",
                          f"{metrics['impact_energy_per_cycle_uj'][k]:.3g}",
                          f"{metrics['drag_torque_n_m'][k]:.4f}")
        console.print(table)
    console.print(f"datasets written to {out_dir}/")


class sweep_progress:  # noqa: N801 - used as a context manager like rich's own
    """A rich progress bar with ETA; the context value is the per-case callback."""

    def __init__(self, total: int) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.progress = Progress(TextColumn("[bold]cases"), BarColumn(), MofNCompleteColumn(),
                                 TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                                 console=console, transient=False)
        self.total = total
        self.task: Any = None

    def __enter__(self) -> Callable[[int, int, Any], None]:
        self.progress.start()
        self.task = self.progress.add_task("sweep", total=None)

        def advance(done: int, todo: int, result: Any) -> None:
            self.progress.update(self.task, completed=done, total=todo)

        return advance

    def __exit__(self, *exc: object) -> Literal[False]:
        self.progress.stop()
        return False


def print_sweep(spec: "SweepSpec", outcome: "Outcome") -> None:
    """The summary table: one row per case, swept values, RR max per wheel."""
    from ..storage import load
    from .tables import rr_table

    out = outcome.out_dir
    try:
        cases = load(out, "cases")
    except Exception:  # nothing finished yet
        console.print(f"no finished case in {out}")
        return
    cases = cases[cases.case_id.isin(outcome.case_ids)]
    swept = list(spec.axes)
    try:
        metrics = load(out, "metrics", columns=["wheel", "rr_max"],
                       filters=[("case_id", "in", list(cases.case_id))])
    except Exception:
        metrics = None
    wheels = [] if metrics is None or metrics.empty else list(dict.fromkeys(metrics.wheel))
    rr = {} if metrics is None else {(r.case_id, r.wheel): r.rr_max
                                     for r in metrics.itertuples()}
    table = rr_table(f"{spec.name}: RR max per wheel (bold red: rattles, RR > 1)",
                     cases.sort_values(swept), swept, wheels, rr, case_column=False)
    console.print(table.rich())
    failed, not_run = len(outcome.failed), len(outcome.not_run)
    never = f", {not_run} not run" if not_run else ""
    console.print(f"{len(set(outcome.case_ids))} cases ({outcome.computed} computed, "
                  f"{outcome.skipped} already done, {failed} not ok{never}) in {out}/")
    asked = spec.solver.duration_s
    used = sorted(set(cases.duration_s[cases.duration_s > 0].round(9)))
    if used and (len(used) > 1 or abs(used[0] - asked) > 1e-9):
        console.print(f"analysis window: {asked:g} s asked, {', '.join(f'{u:.6g}' for u in used)}"
                      " s used (whole crank revolutions at each case's speed)")
    for row in cases[cases.status != "ok"].itertuples():
        console.print(f"  [red]{row.status}[/red] {row.case_id}: {escape(str(row.message))}")


def print_modes(case: "Case", modes: Sequence["Mode"]) -> None:
    """One row per linearised mode: frequencies, damping ratio, dominant body."""
    table = Table(title=f"{case.gearbox.name}: linearised modes at {case.temperature_c:g} °C "
                  f"(η = {case.viscosity_pa_s:.4g} Pa s, {case.idle_rpm:g} rpm)")
    for col in ("mode", "undamped Hz", "damped Hz", "damping ratio", "dominant body"):
        table.add_column(col, justify="right")
    for k, mode in enumerate(modes, 1):
        damped = "overdamped" if math.isnan(mode.damped_frequency_hz) else (
            f"{mode.damped_frequency_hz:.1f}")
        zeta = "-" if math.isinf(mode.damping_ratio) else f"{mode.damping_ratio:.3f}"
        table.add_row(str(k), f"{mode.frequency_hz:.1f}", damped, zeta, mode.dominant)
    console.print(table)


def print_sample(result: "SampleResult") -> None:
    """P(RR max > 1) per wheel with its 95 % Wilson interval, and the parameter ranking."""
    from .tables import influence_table, probability_table

    console.print(probability_table(result).rich())
    console.print(influence_table(result).rich())
    for note in result.notes:
        console.print(f"note: {note}")
    console.print(f"{len(result.frame)} cases in {result.out_dir}/ (summary in "
                  f"{result.out_dir}/sample/)")


def print_onsets(result: "OnsetResult") -> None:
    """The onsets table: one row per crossing of RR max = 1 (or per wheel that never crosses)."""
    from .tables import onset_table

    console.print(onset_table(result.rows, result.key).rich())
    console.print(f"{len(result.evaluated)} cases of the search ({result.computed} computed, "
                  f"{result.skipped} already in the directory) in {result.out_dir}/; onsets in "
                  f"{result.out_dir}/onsets/{result.search_id}.parquet")
