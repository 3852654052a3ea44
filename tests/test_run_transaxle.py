"""`run` end to end on the built-in transaxle (its claims: tests/test_claims.py)."""

import pandas as pd
from typer.testing import CliRunner

from rattle_sweep.cli import app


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
