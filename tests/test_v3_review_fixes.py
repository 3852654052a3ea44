"""Defects an independent review found in the v3 metrics, validation and report, each pinned."""

import shutil

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from rattle_sweep.cli import app
from rattle_sweep.gearbox import deep_merge, read_gearbox_table
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.peaks import resonance_band
from rattle_sweep.solve import drag_film, evaluate, static_state
from rattle_sweep.spectra import amplitude_spectrum
from rattle_sweep.sweep import SweepSpec, execute
from rattle_sweep.validation import _claim5

SHORT = Solver(duration_s=0.1)


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("v3") / "pair"
    execute(SweepSpec("pair-t", "pair", {"temperature_c": [40.0, 80.0]}, SHORT), out, jobs=1)
    return out


def test_report_of_a_directory_of_an_older_version_still_draws(small_sweep, tmp_path):
    # No lines/ or modes/ datasets, no band columns in metrics: notes, not a traceback.
    old = tmp_path / "old"
    shutil.copytree(small_sweep, old)
    shutil.rmtree(old / "lines")
    shutil.rmtree(old / "modes")
    for path in (old / "metrics").glob("*.parquet"):
        pd.read_parquet(path).drop(columns=["band_hz", "film_mode_hz"]).to_parquet(path)
    result = CliRunner().invoke(app, ["report", str(old), "--plots"])
    assert result.exit_code == 0, result.output
    assert "no resonance bands" in result.output and "no lines/ dataset" in result.output
    assert (old / "figures" / "waterfall_W5.png").is_file()


def test_validate_judges_only_the_cases_of_its_own_run(tmp_path):
    # Two runs of the same study at two windows into one folder: the second is judged.
    spec = SweepSpec("pair-backlash", "pair", {"temperature_c": [20.0],
                                               "backlash_um": [79.0, 150.0]}, SHORT)
    execute(spec, tmp_path / "pair-backlash", jobs=1)
    spec.solver = Solver(duration_s=0.15)
    execute(spec, tmp_path / "pair-backlash", jobs=1)
    outcome = _claim5({"pair-backlash": tmp_path / "pair-backlash"})["5"]
    assert outcome.holds and "RR max" in outcome.ours


def test_the_impact_reference_film_does_not_depend_on_the_excitation_phase():
    table, _ = read_gearbox_table("pair")
    films, start_films = [], []
    for phase in (0.0, 90.0, 45.0):
        t = deep_merge(table, {"excitation": {"phases_deg": [phase] * 5}})
        p = pack(resolve_case(t, temperature_c=80.0))
        x0, ok = static_state(p)
        assert ok
        films.append(drag_film(p, x0)[0].min())
        start_films.append(evaluate(p, x0)[1][0].min())
    # Only the mesh phase at t = 0 still moves it (the phases shift the pinion's angle
    # there: up to 2.5 %); the state the run starts from, which balances I κ φ̈_in(0)
    # too, moves by a factor of 1.9 (and at -90° has no static solution at all).
    assert films[1] == pytest.approx(films[0], rel=0.05)
    assert films[2] == pytest.approx(films[0], rel=0.05)
    assert max(start_films) / min(start_films) > 1.5


def test_a_hump_just_below_the_band_is_no_band_at_its_edge():
    rate, n = 12_000.0, 14_400
    t = np.arange(n) / rate
    crank = 800.0 / 60.0
    orders = np.arange(1, 200)
    hump = 1.0 / np.sqrt(1.0 + ((orders * crank - 127.0) / 15.0) ** 2)  # centred at 127 Hz
    x = (hump[:, None] * np.sin(2 * np.pi * orders[:, None] * crank * t)).sum(0)
    f, a = amplitude_spectrum(x, rate)
    centre, level, prominence = resonance_band(f, a, [466.667], crank)
    assert np.isnan(centre) and prominence > 3  # prominent, but its maximum is the edge


def test_a_speed_record_refuses_an_idle_rpm_it_would_ignore(tmp_path):
    from rattle_sweep.errors import InputError
    from rattle_sweep.excitation import series_from_record

    t = np.arange(0.0, 0.6, 1e-4)
    path = tmp_path / "speed.csv"
    pd.DataFrame({"time_s": t, "speed_rpm": 800.0 + 3.0 * np.sin(2 * np.pi * 26.67 * t)}
                 ).to_csv(path, index=False)
    with pytest.raises(InputError) as err:
        series_from_record({"file": str(path), "idle_rpm": 900.0})
    assert err.value.problems[0][0] == "excitation.idle_rpm"
    # A measured record cannot be swept in speed at all (MODEL.md §2).
    table, _ = read_gearbox_table("pair")
    table["excitation"] = {"kind": "measured", "file": str(path)}
    with pytest.raises(InputError, match="idle speed"):
        resolve_case(table, idle_rpm=900.0)
