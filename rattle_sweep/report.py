"""Readable terminal output (rich tables): one case, gearbox geometry."""

import math
import shutil

from rich.console import Console
from rich.table import Table

# Pipes and CI get 140 columns rather than rich's 80, so tables are not cut.
console = Console(width=max(100, shutil.get_terminal_size((140, 24)).columns))


def print_geometry(case):
    """Derived geometry of every mesh: radii, contact ratios, mesh frequency."""
    from .metrics import mesh_frequency_hz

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


def print_case(case, result, out_dir):
    """Status line and a per-wheel table of one simulated case."""
    row = result["case"]
    status = row["status"]
    colour = "green" if status == "ok" else "red"
    console.print(f"case {row['case_id']}  {case.gearbox.name}  T = {case.temperature_c:g} °C  "
                  f"η = {case.viscosity_pa_s:.4g} Pa s  [{colour}]{status}[/{colour}]  "
                  f"({row['wall_s']:.1f} s wall, {row['evaluations_per_step']:.2f} force "
                  f"evaluations/step)")
    if row["message"]:
        console.print(f"  {row['message']}")
    metrics = result.get("metrics")
    if metrics:
        table = Table()
        for col in ("wheel", "rattles", "RR max", "RR_kin max", "SR max", "h_drive min µm",
                    "h_drive p-p µm", "impacts/s", "drag N m"):
            table.add_column(col, justify="right")
        for k, wheel in enumerate(metrics["wheel"]):
            rattles = metrics["rattles"][k]
            table.add_row(wheel, "[red]yes[/red]" if rattles else "no",
                          f"{metrics['rr_max'][k]:.3f}", f"{metrics['rr_kin_max'][k]:.3f}",
                          f"{metrics['sr_max'][k]:.3f}", f"{metrics['h_drive_min_um'][k]:.2f}",
                          f"{metrics['h_drive_pp_um'][k]:.2f}",
                          f"{metrics['impact_rate_hz'][k]:.1f}",
                          f"{metrics['drag_torque_n_m'][k]:.4f}")
        console.print(table)
    console.print(f"datasets written to {out_dir}/")
