"""One request, two front doors: ``run_study`` from Python and the CLI give the same datasets.

Each study runs once through the Python API and once through the CLI in-process
(short windows, ``--jobs 1``); every Parquet dataset must match bit for bit but
for ``wall_s``, and ``sweep.toml`` must be the same record.
"""

import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from shared import invoke

from rattle_sweep.design import Interrupted
from rattle_sweep.errors import InputError
from rattle_sweep.model import Solver
from rattle_sweep.parsers import parse_params
from rattle_sweep.request import CaseSpec, Grid, Onset, RunOptions, Sample, read_request, run_study

SOLVER = Solver(duration_s=0.1, settle_s=0.6, dt_us=1.0)
FAST = ["--duration-s", "0.1", "--settle-s", "0.6", "--dt-us", "1", "--jobs", "1"]
DATASETS = ("cases", "metrics", "shafts", "spectra", "peaks", "modes", "lines")


def datasets(out):
    """Every dataset of a folder, sorted, without the wall-clock column."""
    found = {}
    for name in DATASETS:
        if not list((Path(out) / name).glob("*.parquet")):
            continue
        frame = pd.read_parquet(Path(out) / name).drop(columns=["wall_s"], errors="ignore")
        keys = [k for k in ("case_id", "wheel", "channel", "shaft", "direction", "rank",
                            "mode", "kind", "label", "freq_hz") if k in frame.columns]
        found[name] = frame.sort_values(keys, kind="stable").reset_index(drop=True)
    return found


def assert_same_folders(a, b):
    one, two = datasets(a), datasets(b)
    assert list(one) == list(two) and "metrics" in one
    for name in one:
        pd.testing.assert_frame_equal(one[name], two[name], check_exact=True)
        for col in one[name].columns:
            if pd.api.types.is_float_dtype(one[name][col]):
                x = one[name][col].to_numpy(np.float64).view(np.uint64)
                y = two[name][col].to_numpy(np.float64).view(np.uint64)
                assert np.array_equal(x, y), f"{name}.{col} differs in its bits"
    assert tomllib.loads((Path(a) / "sweep.toml").read_text()) == \
        tomllib.loads((Path(b) / "sweep.toml").read_text())


def test_a_grid_by_the_api_and_by_the_cli(tmp_path):
    api, cli = tmp_path / "api", tmp_path / "cli"
    outcome = run_study(CaseSpec("pair", fixed={"temperature_c": 60.0}, solver=SOLVER,
                                 name="pair-clearance"),
                        Grid({"journal_clearance_um": [20.0, 40.0]}),
                        RunOptions(out=api, jobs=1))
    assert outcome.computed == 2 and outcome.failed == []
    result = invoke("clearance", "20,40", "--gearbox", "pair", "--temperature-c", 60,
                    "--out", cli, *FAST)
    assert result.exit_code == 0, result.output
    assert_same_folders(api, cli)


def test_a_sample_by_the_api_and_by_the_cli(tmp_path):
    api, cli = tmp_path / "api", tmp_path / "cli"
    spec = CaseSpec("pair", fixed={"temperature_c": 70.0}, solver=SOLVER,
                    name="pair-sample-lhs-3")
    design = Sample(parse_params(["excitation.scale~uniform(0.8,1.2)"]), 2, "lhs", 3)
    result = run_study(spec, design, RunOptions(out=api, jobs=1))
    assert result.outcome.computed == 2
    said = invoke("sample", 2, "--param", "excitation.scale~uniform(0.8,1.2)", "--method",
                  "lhs", "--seed", 3, "--set", "temperature=70", "--gearbox", "pair",
                  "--out", cli, *FAST)
    assert said.exit_code == 0, said.output
    assert_same_folders(api, cli)
    for name in ("cases", "rattle_probability", "influence"):
        pd.testing.assert_frame_equal(pd.read_parquet(api / "sample" / f"{name}.parquet"),
                                      pd.read_parquet(cli / "sample" / f"{name}.parquet"))


def test_a_study_file_read_as_a_request_names_its_folder(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "mini"\ngearbox = "pair"\n[onset]\naxis = "temperature"\n'
                    'range = "70:80"\nwheel = "W5"\ncoarse = 3\n[fixed]\nidle_rpm = 800\n')
    spec, design, options = read_request(path)
    assert design == Onset("temperature_c", 70.0, 80.0, None, 3, ("W5",))
    assert (spec.name, dict(spec.fixed), options.out) == ("mini", {"idle_rpm": 800.0},
                                                          Path("results") / "mini")


def test_the_api_refuses_a_value_swept_and_fixed_before_any_file(tmp_path):
    with pytest.raises(InputError) as err:
        run_study(CaseSpec("pair", fixed={"temperature_c": 30.0}, solver=SOLVER),
                  Grid({"temperature_c": [20.0, 40.0]}), RunOptions(out=tmp_path / "o"))
    assert err.value.problems == [("set", "temperature_c: swept and fixed at once; "
                                   "expected one")]
    with pytest.raises(InputError) as err:  # a Solver out of range, as the CLI says it
        run_study(CaseSpec("pair", solver=Solver(dt_us=50.0)), Grid({"temperature_c": [20.0]}),
                  RunOptions(out=tmp_path / "o"))
    assert [f for f, _ in err.value.problems] == ["dt_us"]
    assert not (tmp_path / "o").exists()


def test_an_interrupt_while_planning_a_grid_is_an_interrupted_outcome(tmp_path, monkeypatch):
    from rattle_sweep import sweep

    def plan(spec):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep, "plan", plan)
    with pytest.raises(Interrupted) as stop:
        run_study(CaseSpec("pair", solver=SOLVER), Grid({"temperature_c": [20.0]}),
                  RunOptions(out=tmp_path / "o"))
    assert stop.value.outcome.planning and stop.value.outcome.signal_name == "SIGINT"
    assert not (tmp_path / "o").exists()
