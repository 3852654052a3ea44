"""MODEL.md §11 claims 7 and 8 on the built-in transaxle, and `run` end to end."""

import pandas as pd
import pytest
from typer.testing import CliRunner

from rattle_sweep import simulate
from rattle_sweep.cli import app
from rattle_sweep.study import read_study
from rattle_sweep.validation import STUDIES_DIR


@pytest.fixture(scope="module")
def at_39():
    return simulate("transaxle", temperature_c=39.4, timeseries=False).metrics.set_index("wheel")


@pytest.fixture(scope="module")
def at_24():
    overrides = read_study(STUDIES_DIR / "fig16.toml").gearbox_overrides
    return simulate("transaxle", temperature_c=24.2, timeseries=False,
                    gearbox_overrides=overrides).metrics.set_index("wheel")


def test_claim7_only_first_wheel_rattles_at_39_4(at_39):
    rr, sr = at_39.rr_max, at_39.sr_max
    assert rr["W1"] > 1.0 and rr["W4"] < 1.0 and rr["W6"] < 1.0
    assert all(sr[w] < 1.0 for w in ("W1", "W4", "W6"))
    assert rr["W1"] >= 1.2 and rr["W4"] <= 0.8 and rr["W6"] <= 0.8  # calibration margins


def test_claim8_first_and_reverse_rattle_at_24_2(at_24):
    rr, sr = at_24.rr_max, at_24.sr_max
    assert rr["W1"] > 1.0 and rr["WR"] > 1.0
    assert [w for w in sr.index if sr[w] > 1.0] == ["WR"]


@pytest.mark.xfail(strict=True, reason="claim 8 holds only inside the calibration margin: at "
                   "24.2 °C W1 reaches SR = 1 together with RR = 1 in this model, so no "
                   "excitation gives RR(W1) >= 1.2 with SR(W1) < 1 (docs/calibration.md)")
def test_claim8_margin(at_24):
    assert at_24.rr_max["W1"] >= 1.2 and at_24.sr_max["W1"] < 1.0


def test_run_transaxle_writes_the_datasets(tmp_path):
    out = tmp_path / "run"
    result = CliRunner().invoke(app, ["run", "--gearbox", "transaxle", "--temperature-c", "39.4",
                                      "--duration-s", "0.1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("cases", "metrics", "shafts", "spectra", "timeseries"):
        assert list((out / name).glob("*.parquet")), name
    shafts = pd.read_parquet(out / "shafts")
    assert sorted(zip(shafts.shaft, shafts.direction)) == [("S1", "x"), ("S1", "y"),
                                                           ("S2", "x"), ("S2", "y")]
    assert (shafts.accel_rms_m_s2 > 0).all() and (shafts.bearing_force_max_n > 0).all()
    spectra = pd.read_parquet(out / "spectra")
    assert {"S1.x.accel", "W1.accel", "WR.accel_tangential"} <= set(spectra.channel)
    assert "W1" in result.output and "rattles" in result.output
