"""``rattle-sweep report DIR``: the summary table, the figures and the markdown report.

Two tiny sweeps of the 1-DOF ``pair`` gearbox (``duration_s = 0.1``, the
minimum settling, ``dt_us = 1`` as in test_sweep.py) are run once for the
module: three temperatures with time series, and a 2 x 2 temperature x
clearance grid without. The figures are checked for existing, being PNG files
and not being blank; whether they are readable was judged by looking at them.
"""

import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from rattle_sweep import load
from rattle_sweep.cli import app
from rattle_sweep.model import Solver
from rattle_sweep.sweep import SweepSpec, execute

SOLVER = Solver(duration_s=0.1, settle_s=0.6, dt_us=1.0)
TEMPERATURES = [20.0, 50.0, 80.0]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def invoke(*args):
    return CliRunner().invoke(app, ["report", *[str(a) for a in args]])


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "pair-temperature"
    spec = SweepSpec("pair-temperature", "pair", {"temperature_c": TEMPERATURES}, SOLVER,
                     timeseries=True)
    outcome = execute(spec, out, jobs=3)
    assert not outcome.failed
    return out


@pytest.fixture(scope="module")
def grid_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "pair-grid"
    spec = SweepSpec("pair-grid", "pair", {"temperature_c": [20.0, 80.0],
                                           "journal_clearance_um": [10.0, 60.0]}, SOLVER)
    outcome = execute(spec, out, jobs=4)
    # A hot, tight case may not settle in 0.6 s; it still has metrics (a map cell).
    assert set(outcome.statuses.values()) <= {"ok", "not_settled"}, outcome.statuses
    return out


@pytest.fixture(scope="module")
def plotted(sweep_dir):
    """``report --plots --markdown`` run once; returns (result, markdown path)."""
    md = sweep_dir.parent / "docs" / "report.md"
    result = invoke(sweep_dir, "--plots", "--markdown", md)
    return result, md


def case_ids_by_temperature(directory):
    cases = load(directory, "cases", columns=["temperature_c"]).sort_values("temperature_c")
    return list(cases.case_id)


def assert_png(path):
    assert path.is_file(), f"{path.name} not written"
    data = path.read_bytes()
    assert data.startswith(PNG_MAGIC), f"{path.name} is not a PNG"
    from matplotlib.image import imread

    pixels = imread(path)
    assert pixels.ndim == 3 and min(pixels.shape[:2]) >= 300, f"{path.name}: {pixels.shape}"
    # Not blank: many distinct colours, not one flat background.
    colours = np.unique((pixels[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 50, f"{path.name} looks blank ({len(colours)} colours)"


def test_report_prints_the_table(sweep_dir):
    result = invoke(sweep_dir)
    assert result.exit_code == 0, result.output
    out = result.output
    assert "RR max per wheel" in out and "W5 RR max" in out
    assert "resonance band" in out
    for t in TEMPERATURES:
        assert re.search(rf"│\s+{t:g} │", out), f"row of {t:g} °C missing"
    rr = load(sweep_dir, "metrics", columns=["temperature_c", "rr_max"]).set_index(
        "temperature_c").rr_max
    for t in TEMPERATURES:
        assert f"{rr[t]:.2f}" in out
    assert any(rr[t] > 1 for t in TEMPERATURES), "the hot pair should rattle (claim 1)"
    # Columns: T, W5 RR max, rattling, status, case (first table only).
    cells = [[c.strip() for c in line.split("│")[1:-1]] for line in out.splitlines()
             if line.startswith("│") and line.count("│") == 6]
    marked = {float(c[0]): c[2] for c in cells}
    assert marked == {t: "W5" if rr[t] > 1 else "none" for t in TEMPERATURES}
    assert "wrote" not in out, "no figure without --plots"


def test_plots_are_written_and_not_blank(plotted, sweep_dir):
    result, _ = plotted
    assert result.exit_code == 0, result.output
    figures = sweep_dir / "figures"
    cold, *_, hot = case_ids_by_temperature(sweep_dir)
    expected = ["rr_max.png", "waterfall_W5.png", "campbell.png", f"history_{cold}.png",
                f"history_{hot}.png"]
    for name in expected:
        assert_png(figures / name)
        assert f"wrote {figures / name}" in result.output
    assert not list(figures.glob("rattle_map_*.png")), "a one-axis sweep has no rattle map"
    assert not list(figures.glob(".*.tmp")), "a temp file was left behind"


def test_markdown_links_the_figures(plotted, sweep_dir):
    result, md = plotted
    assert result.exit_code == 0, result.output
    text = md.read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(links) == 5, links
    for link in links:
        assert not link.startswith("/"), f"{link} is not relative"
        assert (md.parent / link).resolve() == (sweep_dir / "figures" / link.split("/")[-1]
                                                ).resolve()
        assert (md.parent / link).is_file()
    assert "| T [°C] | W5 RR max | rattling | status | case |" in text
    assert text.count("\n| 20 |") == 2  # the RR table and the impact-band table


def test_rattle_map_of_a_grid(grid_dir):
    result = invoke(grid_dir, "--plots", "--wheel", "W5")
    assert result.exit_code == 0, result.output
    assert_png(grid_dir / "figures" / "rattle_map_W5.png")
    assert "skipped: no timeseries/ file" in result.output  # the grid has no time series
    assert "clearance [µm]" in result.output


def test_measured_overlay(sweep_dir, tmp_path):
    spectra = load(sweep_dir, "spectra", filters=[("channel", "==", "W5.accel_tangential"),
                                                  ("temperature_c", "==", 50.0)])
    csv = tmp_path / "bench.csv"
    pd.DataFrame({"freq_hz": spectra.freq_hz, "amplitude": 0.5 * spectra.amplitude}).to_csv(
        csv, index=False)
    result = invoke(sweep_dir, "--measured", csv, "--channel", "W5.accel_tangential")
    assert result.exit_code == 0, result.output
    assert_png(sweep_dir / "figures" / "measured_W5.accel_tangential.png")


def test_empty_directory_exits_2(tmp_path):
    result = invoke(tmp_path)
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("error: dir: "), result.stderr
    assert "Traceback" not in result.output
    assert not (tmp_path / "figures").exists()


@pytest.mark.parametrize("content, why", [
    ("frequency,level\n1,2\n3,4\n", "columns"),
    ("freq_hz,amplitude\n10,abc\n20,1\n", "non-numeric"),
    ("freq_hz,amplitude\n10,1\n", "expected at least 2"),
])
def test_bad_measured_csv_exits_2_naming_the_file(sweep_dir, tmp_path, content, why):
    csv = tmp_path / "bad_bench.csv"
    csv.write_text(content)
    before = sorted((sweep_dir / "figures").glob("*")) if (sweep_dir / "figures").exists() else []
    result = invoke(sweep_dir, "--measured", csv)
    assert result.exit_code == 2, result.output
    line = result.stderr.strip()
    assert line.startswith("error: measured: ") and str(csv) in line and why in line, line
    assert "RR max" not in result.output, "the table was printed before the input was checked"
    after = sorted((sweep_dir / "figures").glob("*")) if (sweep_dir / "figures").exists() else []
    assert after == before


@pytest.mark.parametrize("args, field", [
    (["--wheel", "W9"], "wheel"),
    (["--cases", "zzzz"], "cases"),
    (["--measured", "no-such.csv"], "measured"),
])
def test_bad_choices_exit_2(sweep_dir, args, field):
    result = invoke(sweep_dir, *args)
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith(f"error: {field}: "), result.stderr


def test_matplotlib_is_not_imported_by_the_package():
    code = ("import sys, rattle_sweep, rattle_sweep.sweep, rattle_sweep.report.results, "
            "rattle_sweep.report.plots, rattle_sweep.report.tables, rattle_sweep.cli; "
            "assert 'matplotlib' not in sys.modules, 'matplotlib imported'")
    subprocess.run([sys.executable, "-c", code], check=True)
