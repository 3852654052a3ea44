"""A case counts as finished only with all of its files; the film identity of §4."""

import math

import numpy as np
import pandas as pd
import pytest

from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.solve import evaluate, static_state
from rattle_sweep.storage import finished_cases
from rattle_sweep.sweep import SweepSpec, execute

FAST = Solver(duration_s=0.1)


def spec(timeseries=False):
    return SweepSpec("integrity", "pair", {"temperature_c": [20.0, 60.0]}, FAST,
                     timeseries=timeseries)


@pytest.fixture()
def swept(tmp_path):
    out = tmp_path / "out"
    assert execute(spec(), out, jobs=1).computed == 2
    return out


def test_every_result_dataset_is_written_including_peaks(swept):
    for name in ("cases", "metrics", "shafts", "spectra", "peaks"):
        assert len(list((swept / name).glob("*.parquet"))) == 2, name
    peaks = pd.read_parquet(swept / "peaks")
    assert set(peaks.label) <= {"mesh", "sideband", "order", "natural", "unexplained"}


def test_a_case_missing_a_dataset_file_is_recomputed(swept):
    victim = next((swept / "metrics").glob("*.parquet"))
    victim.unlink()
    assert victim.stem not in finished_cases(swept)
    outcome = execute(spec(), swept, jobs=1)
    assert outcome.computed == 1 and victim.exists()


def test_asking_for_time_series_later_computes_them(swept):
    assert execute(spec(), swept, jobs=1).computed == 0
    outcome = execute(spec(timeseries=True), swept, jobs=1)
    assert outcome.computed == 2
    assert len(list((swept / "timeseries").glob("*.parquet"))) == 2


def test_film_sum_follows_the_centre_distance_change():
    """h_drive + h_coast = C_b - 2 sin(alpha_n) Δa (MODEL.md §4), on the lateral model."""
    case = resolve_case("transaxle")
    p = pack(case)
    x0, _ = static_state(p)
    x = x0.copy()
    x[7:] = 0.0
    _, h0, _ = evaluate(p, x)
    k = [m.name for m in case.gearbox.meshes].index("5th")
    s2 = 7 + 2  # S2's x DOF: x points from the input axis to the shaft axis
    x[s2] = 1e-6  # the centre distance of every S2 mesh from the input grows by 1 µm
    _, h1, _ = evaluate(p, x)
    alpha_n = case.gearbox.meshes[k].geometry.normal_pressure_angle
    change = (h1[k].sum() - h0[k].sum())
    assert change == pytest.approx(2 * math.sin(alpha_n) * 1e-6, rel=1e-9)
    assert np.isclose(h0[k].sum(), case.gearbox.meshes[k].geometry.backlash, rtol=1e-12)
