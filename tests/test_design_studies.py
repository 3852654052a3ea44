"""Design studies: gearbox fields as axes, the tolerance sample, the rattle onset search.

Every case runs the 1-DOF ``pair`` with the short window of test_sweep.py
(``duration_s = 0.1``, ``settle_s = 0.6``, ``dt_us = 1``), serially. The onset
search and the independent fine grid it is checked against are module fixtures.
"""

import math
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from scipy.stats import qmc
from shared import assert_bitwise_equal, invoke

from rattle_sweep.design import Interrupted, read_onsets, run_onset, run_sample
from rattle_sweep.errors import InputError
from rattle_sweep.gearbox import builtin_text
from rattle_sweep.model import Solver, resolve_case
from rattle_sweep.onset import MANY, NEVER, search
from rattle_sweep.sampling import (
    Param,
    bounded,
    first_order_indices,
    parse_param,
    sample_points,
    unit_points,
    wilson_interval,
)
from rattle_sweep.study import read_study
from rattle_sweep.sweep import SweepSpec, execute

SOLVER = Solver(duration_s=0.1, settle_s=0.6, dt_us=1.0)
FAST = ["--duration-s", "0.1", "--settle-s", "0.6", "--dt-us", "1", "--jobs", "1"]
ONSET_RANGE = (70.0, 80.0)  # the pair's W5 starts to rattle near 78 °C in this window
ONSET_TOL = 0.5
Z = 1.959963984540054


def frame(out, name, ids=None):
    data = pd.read_parquet(Path(out) / name)
    if ids is not None:
        data = data[data.case_id.isin(ids)]
    keys = [k for k in ("case_id", "wheel", "channel", "freq_hz") if k in data.columns]
    return data.sort_values(keys, kind="stable").reset_index(drop=True)


def pair_file(tmp_path, name, old, new):
    """A copy of the built-in pair gearbox with one line changed."""
    text = builtin_text("pair")
    assert old in text
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace(old, new))
    return path


# ------------------------------------------------------- dotted-path axes
def test_path_axis_equals_the_change_written_into_a_gearbox_file(tmp_path):
    """`grid meshes.5th.backlash_um=60,100` gives the cases of two edited gearbox files."""
    out = tmp_path / "axis"
    result = invoke("grid", "meshes.5th.backlash_um=60,100", "--gearbox", "pair", "--out", out,
                    *FAST)
    assert result.exit_code == 0, result.output
    by_axis = frame(out, "cases")
    assert sorted(by_axis["meshes.5th.backlash_um"]) == [60.0, 100.0]
    for value in (60, 100):
        gb = pair_file(tmp_path, f"pair{value}", "backlash_um = 79.0", f"backlash_um = {value}.0")
        ref = tmp_path / f"file{value}"
        execute(SweepSpec(name="f", gearbox=str(gb), axes={"temperature_c": [39.4]},
                          solver=SOLVER), ref, jobs=1)
        ref_cases = frame(ref, "cases")
        (cid,) = ref_cases.case_id
        row = by_axis[by_axis["meshes.5th.backlash_um"] == value]
        assert list(row.case_id) == [cid]  # the same case id: the same resolved gearbox
        for name in ("metrics", "spectra", "peaks", "modes"):
            assert_bitwise_equal(frame(out, name, [cid]), frame(ref, name))
        a = row.drop(columns=["wall_s", "meshes.5th.backlash_um"]).reset_index(drop=True)
        b = ref_cases.drop(columns="wall_s")
        assert_bitwise_equal(a[b.columns], b)


def test_wildcard_and_excitation_paths_resolve_like_the_file():
    """`journals.*.clearance_um` sets every journal; `excitation.scale` the excitation's scale."""
    case = resolve_case("transaxle", field_values={"journals.*.clearance_um": 20.0,
                                                   "excitation.scale": 1.5})
    assert {j.clearance for j in case.gearbox.journals.values()} == {20.0 * 1e-6}
    assert case.gearbox.excitation.scale == 1.5
    table = tomllib.loads(builtin_text("transaxle"))
    for entry in table["journals"].values():
        entry["clearance_um"] = 20.0
    table["excitation"]["scale"] = 1.5
    assert resolve_case(table).case_id == case.case_id
    # The named shorthand gives the same gearbox (its case id differs only by nothing).
    named = resolve_case("transaxle", journal_clearance_um=20.0)
    path = resolve_case("transaxle", field_values={"journals.*.clearance_um": 20.0})
    assert named.case_id == path.case_id


@pytest.mark.parametrize("axis, field, accepted", [
    ("meshes.9th.backlash_um=50", "meshes.9th.backlash_um", "accepted: 5th"),
    ("meshes.5th.driver=1", "meshes.5th.driver", "not a number"),
    ("meshes.5th.colour_um=1", "meshes.5th.colour_um", "accepted numeric keys"),
    ("meshes.5th.backlash_um=-5,50", "meshes.5th.backlash_um", "[1, 2000] um"),
    ("excitation.scale=50,500", "excitation.scale", "[0, 100]"),
    ("gears.5th.backlash_um=50", "gears.5th.backlash_um", "not a gearbox field path"),
])
def test_bad_path_or_value_is_one_line_and_exit_2(tmp_path, axis, field, accepted):
    out = tmp_path / "never"
    result = invoke("grid", axis, "--gearbox", "pair", "--out", out, *FAST)
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}: "), result.stderr
    assert accepted in lines[0]
    assert not out.exists()


def test_study_file_axes_by_path_quoted_or_nested(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('gearbox = "pair"\n[axes]\n"meshes.5th.backlash_um" = "50:150:50"\n'
                    "journals.W5.clearance_um = [20, 35]\n")
    spec = read_study(path)
    assert spec.axes == {"meshes.5th.backlash_um": [50.0, 100.0, 150.0],
                         "journals.W5.clearance_um": [20.0, 35.0]}
    assert spec.count() == 6


# ------------------------------------------------------------------ sampler
@pytest.mark.parametrize("method", ["sobol", "lhs", "random"])
def test_sampler_reproduces_scipy_for_the_same_seed(method):
    u = unit_points(16, 3, method, seed=7)
    ref = {"sobol": lambda: qmc.Sobol(3, scramble=True, rng=7).random(16),
           "lhs": lambda: qmc.LatinHypercube(3, rng=7).random(16),
           "random": lambda: np.random.default_rng(7).random((16, 3))}[method]()
    assert np.array_equal(u, ref)
    assert not np.array_equal(u, unit_points(16, 3, method, seed=8))


def test_sampled_values_are_the_inverse_cdf_of_the_points():
    params = [Param("a.b", "uniform", 60.0, 100.0, 0.0, None),
              Param("c.d", "normal", 35.0, 5.0, 0.0, None)]
    u = unit_points(8, 2, "sobol", seed=3)
    pts = sample_points(params, 8, "sobol", seed=3)
    np.testing.assert_allclose([p["a.b"] for p in pts], 60.0 + 40.0 * u[:, 0], rtol=1e-11)
    # The normal truncated at 0 (mass below: Φ(-7) ~ 1e-12): the plain ppf to rounding.
    np.testing.assert_allclose([p["c.d"] for p in pts], stats.norm.ppf(u[:, 1], 35.0, 5.0),
                               rtol=1e-10)


def test_moments_within_sampling_error():
    n = 4096
    params = [Param("u.x", "uniform", 60.0, 100.0), Param("n.x", "normal", 35.0, 5.0),
              Param("t.x", "normal", 1.0, 2.0, low=0.0)]  # a truncated normal
    pts = pd.DataFrame(sample_points(params, n, "random", seed=11))
    truncated = stats.truncnorm((0.0 - 1.0) / 2.0, np.inf, loc=1.0, scale=2.0)
    for col, dist in (("u.x", stats.uniform(60.0, 40.0)), ("n.x", stats.norm(35.0, 5.0)),
                      ("t.x", truncated)):
        x = pts[col].to_numpy()
        sd = dist.std()
        assert abs(x.mean() - dist.mean()) < 4.0 * sd / math.sqrt(n), col
        # The variance's standard error: sd^2 sqrt((kurtosis - 1) / n), kurtosis <= 4 here.
        assert abs(x.var(ddof=1) - dist.var()) < 4.0 * dist.var() * math.sqrt(3.0 / n), col
    assert pts["t.x"].min() > 0.0


def test_params_are_bounded_by_the_fields_range():
    table = tomllib.loads(builtin_text("pair"))
    p = bounded(parse_param("journals.W5.clearance_um~normal(2,5)"), table)
    assert (p.low, p.high) == (1.0, 2000.0)  # the schema Field's bounds
    assert min(v["journals.W5.clearance_um"] for v in sample_points([p], 256, "lhs", 1)) >= 1.0
    with pytest.raises(InputError, match="no probability inside"):
        bounded(parse_param("excitation.scale~uniform(-3,-1)"), table)
    with pytest.raises(InputError, match="expected PATH~uniform"):
        parse_param("journals.W5.clearance_um=35")
    with pytest.raises(InputError, match="continuous"):
        bounded(parse_param("meshes.5th.teeth_driver~uniform(30,40)"), table)


def test_wilson_interval_closed_forms():
    for n in (10, 32, 1000):
        lo, hi = wilson_interval(0, n)
        assert lo == pytest.approx(0.0, abs=1e-15)
        assert hi == pytest.approx(Z**2 / (n + Z**2), rel=1e-12)
        lo, hi = wilson_interval(n, n)
        assert hi == pytest.approx(1.0, abs=1e-15)
        assert lo == pytest.approx(n / (n + Z**2), rel=1e-12)
        lo, hi = wilson_interval(n // 2, n) if n % 2 == 0 else (None, None)
        if lo is not None:  # p = 1/2: 1/2 -+ z / (2 sqrt(n + z^2))
            half = Z / (2.0 * math.sqrt(n + Z**2))
            assert (lo, hi) == pytest.approx((0.5 - half, 0.5 + half), rel=1e-12)


def test_first_order_indices_of_an_additive_function():
    """S1 of y = 3 x1 + x2^2 on the unit square: 0.75 / V and (4/45) / V, V their sum."""
    pytest.importorskip("SALib")
    params = [Param("a.x", "uniform", 0.0, 1.0), Param("b.x", "uniform", 0.0, 1.0)]
    x = unit_points(512, 2, "random", seed=2)
    y = 3.0 * x[:, 0] + x[:, 1] ** 2
    indices, note = first_order_indices(params, x, y)
    assert note is None
    v = 0.75 + 4.0 / 45.0
    assert indices["a.x"][0] == pytest.approx(0.75 / v, abs=0.05)
    assert indices["b.x"][0] == pytest.approx(4.0 / 45.0 / v, abs=0.05)


def test_sample_runs_resumes_and_summarises(tmp_path):
    spec = SweepSpec(name="s", gearbox="pair", axes={}, solver=SOLVER)
    params = [parse_param("meshes.5th.backlash_um~uniform(60,100)"),
              parse_param("excitation.scale~normal(2.5,0.8)")]
    out = tmp_path / "sample"
    first = run_sample(spec, params, 6, "sobol", 5, out, jobs=1)
    again = run_sample(spec, params, 6, "sobol", 5, out, jobs=1)
    assert first.outcome.computed == 6 and again.outcome.computed == 0
    assert_bitwise_equal(first.frame, again.frame)
    expected = sample_points([bounded(p, tomllib.loads(builtin_text("pair"))) for p in params],
                             6, "sobol", 5)
    assert first.frame[["meshes.5th.backlash_um", "excitation.scale"]].to_dict("records") == \
        expected
    (prob,) = first.probabilities
    k = int((first.frame["W5"] > 1).sum())
    assert (prob["cases"], prob["rattling"]) == (6, k)
    assert (prob["p_low"], prob["p_high"]) == wilson_interval(k, 6)
    assert len(first.influence) == 2
    stored = pd.read_parquet(out / "sample" / "rattle_probability.parquet")
    assert stored.p_rattle.iloc[0] == pytest.approx(k / 6)


def test_sample_cli_and_a_bad_param(tmp_path):
    out = tmp_path / "cli"
    result = invoke("sample", 3, "--param", "excitation.scale~uniform(2,3)", "--gearbox", "pair",
                    "--method", "lhs", "--seed", 1, "--out", out, "--plots", *FAST)
    assert result.exit_code == 0, result.output
    assert "P(RR max > 1)" in result.output
    assert (out / "figures" / "rr_histogram.png").is_file()
    bad = invoke("sample", 3, "--param", "meshes.5th.backlash_um~uniform(-9,-1)", "--gearbox",
                 "pair", "--out", tmp_path / "bad", *FAST)
    assert bad.exit_code == 2 and len(bad.stderr.splitlines()) == 1, bad.output
    assert "meshes.5th.backlash_um" in bad.stderr and "[1, 2000] um" in bad.stderr


# ------------------------------------------------------------------- onset
def test_search_reports_every_crossing_and_never():
    """The search on a known function: two crossings of one wheel, none of another."""
    def rr(x):
        return {"A": 1.0 + math.sin(x), "B": 0.5, "C": 2.0}

    rows, _ = search(lambda values: {v: rr(v) for v in values}, 1.0, 9.0, 0.01, coarse=9)
    a = [r for r in rows if r["wheel"] == "A"]
    assert [r["status"] for r in a] == [MANY, MANY]
    for r, root in zip(a, (math.pi, 2 * math.pi)):
        assert r["bracket_low"] <= root <= r["bracket_high"]
        assert r["bracket_high"] - r["bracket_low"] <= 0.01
        assert abs(r["onset"] - root) < 0.01
    assert [r["direction"] for r in a] == ["rattles below", "rattles above"]
    (b,) = [r for r in rows if r["wheel"] == "B"]
    (c,) = [r for r in rows if r["wheel"] == "C"]
    assert (b["status"], b["direction"]) == (NEVER, "quiet throughout")
    assert (c["status"], c["direction"]) == (NEVER, "rattles throughout")
    assert math.isnan(b["onset"])


def onset_spec():
    return SweepSpec(name="onset", gearbox="pair", axes={}, solver=SOLVER)


@pytest.fixture(scope="module")
def onset_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("onset") / "out"
    return run_onset(onset_spec(), "temperature_c", *ONSET_RANGE, tol=ONSET_TOL, coarse=5,
                     out_dir=out, jobs=1)


@pytest.fixture(scope="module")
def fine_grid(tmp_path_factory):
    """RR max of W5 every 0.5 °C over the range, by a plain temperature sweep elsewhere."""
    out = tmp_path_factory.mktemp("fine") / "out"
    temps = [ONSET_RANGE[0] + 0.5 * k for k in range(21)]
    execute(SweepSpec(name="fine", gearbox="pair", axes={"temperature_c": temps},
                      solver=SOLVER), out, jobs=1)
    cases = pd.read_parquet(out / "cases")[["case_id", "temperature_c"]]
    metrics = pd.read_parquet(out / "metrics")[["case_id", "rr_max"]]
    grid = cases.merge(metrics).sort_values("temperature_c").reset_index(drop=True)
    grid.attrs["out"] = out
    return grid


def test_onset_matches_a_fine_grid_within_the_tolerance(onset_run, fine_grid):
    t, rr = fine_grid.temperature_c.to_numpy(), fine_grid.rr_max.to_numpy()
    rattles = rr > 1.0
    fine = [(t[i], t[i + 1]) for i in range(len(t) - 1) if rattles[i] != rattles[i + 1]]
    assert fine, "the pair should start to rattle in this range (short window)"
    rows = [r for r in onset_run.rows if r["wheel"] == "W5"]
    # Every crossing the search found lies within the tolerance of a fine-grid crossing.
    for r in rows:
        assert r["bracket_high"] - r["bracket_low"] <= ONSET_TOL
        assert any(a - ONSET_TOL <= r["onset"] <= b + ONSET_TOL for a, b in fine), (r, fine)
    if len(fine) == 1:
        assert len(rows) == 1 and rows[0]["status"] == "crosses"
    stored = read_onsets(onset_run.out_dir)
    assert list(stored.onset) == [r["onset"] for r in rows]
    table = tomllib.loads((onset_run.out_dir / "sweep.toml").read_text())
    assert len(table["case_ids"]) == len(onset_run.evaluated)


def test_onset_resumed_after_an_interruption_gives_the_same_onsets(onset_run, tmp_path):
    out = tmp_path / "resumed"
    seen = []

    def stop_after_four(done, total, result):
        seen.append(result.case_id)
        if len(seen) == 4:
            raise KeyboardInterrupt  # as Ctrl-C in the middle of the search

    with pytest.raises(Interrupted):
        run_onset(onset_spec(), "temperature_c", *ONSET_RANGE, tol=ONSET_TOL, coarse=5,
                  out_dir=out, jobs=1, progress=stop_after_four)
    assert not (out / "onsets").exists() or not list((out / "onsets").iterdir())
    resumed = run_onset(onset_spec(), "temperature_c", *ONSET_RANGE, tol=ONSET_TOL, coarse=5,
                        out_dir=out, jobs=1)
    assert resumed.rows == onset_run.rows
    assert resumed.computed == len(onset_run.evaluated) - 4  # the four finished are reused
    again = run_onset(onset_spec(), "temperature_c", *ONSET_RANGE, tol=ONSET_TOL, coarse=5,
                      out_dir=out, jobs=1)
    assert again.computed == 0 and again.rows == onset_run.rows


def test_onset_cli_with_a_path_axis_and_plots(onset_run, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(onset_run.out_dir, out)
    result = invoke("onset", "temperature", "70:80", "--gearbox", "pair", "--coarse", 5,
                    "--out", out, "--plots", *FAST)
    assert result.exit_code == 0, result.output
    assert "0 computed" in result.output  # every case found by its id in the copied folder
    assert (out / "figures" / "onsets.png").is_file()
    scale = invoke("onset", "excitation.scale", "0.5:1.5", "--gearbox", "pair", "--coarse", 3,
                   "--tol", 0.5, "--out", tmp_path / "scale", *FAST)
    assert scale.exit_code == 0, scale.output
    assert (tmp_path / "scale" / "onsets").is_dir()
    bad = invoke("onset", "temperature", "70:80", "--gearbox", "pair", "--wheel", "W9",
                 "--out", out, *FAST)
    assert bad.exit_code == 2 and "W9" in bad.stderr, bad.output


def test_report_of_a_path_grid_draws_the_rattle_map_over_the_chosen_axes(tmp_path):
    out = tmp_path / "grid"
    result = invoke("grid", "meshes.5th.backlash_um=60,100", "excitation.scale=1,3",
                    "--gearbox", "pair", "--out", out, *FAST)
    assert result.exit_code == 0, result.output
    report = invoke("report", out, "--plots", "--map", "excitation.scale,meshes.5th.backlash_um")
    assert report.exit_code == 0, report.output
    assert (out / "figures" / "rattle_map_W5_excitation.scale_meshes.5th.backlash_um.png"
            ).is_file()
    bad = invoke("report", out, "--plots", "--map", "temperature,excitation.scale")
    assert bad.exit_code == 2 and "expected two different swept axes" in bad.stderr


# ------------------------------------------------------------ study files
def study_file(tmp_path, body):
    path = tmp_path / "study.toml"
    path.write_text('gearbox = "pair"\n[solver]\nduration_s = 0.1\nsettle_s = 0.6\n'
                    'dt_us = 1.0\n' + body)
    return path


def test_sample_and_onset_study_files(tmp_path):
    spec = read_study(study_file(tmp_path, '[sample]\nn = 4\nseed = 3\nparams = '
                                 '["excitation.scale~uniform(1,3)"]\n[fixed]\n'
                                 "temperature_c = 30\n"))
    assert spec.design == {"kind": "sample", "n": 4, "method": "sobol", "seed": 3,
                           "params": ["excitation.scale~uniform(1,3)"]}
    assert spec.points == [{"temperature_c": 30.0}]
    spec = read_study(study_file(tmp_path, '[onset]\naxis = "excitation.scale"\n'
                                 'range = "0.5:2"\n'))
    assert (spec.design["axis"], spec.design["range"], spec.design["tol"]) == (
        "excitation.scale", "0.5:2", None)
    for body, field in (('[axes]\ntemperature_c = [20]\n[onset]\naxis = "temperature"\n'
                         'range = "20:80"\n', "axes"),
                        ('[sample]\nn = 0\nparams = ["excitation.scale~uniform(1,3)"]\n',
                         "sample.n"),
                        ('[axes]\ntemperature_c = [20]\n[fixed]\ntemperature_c = 30\n',
                         "fixed")):
        with pytest.raises(InputError) as err:
            read_study(study_file(tmp_path, body))
        assert [f for f, _ in err.value.problems] == [field]


def test_onset_study_resumes_the_cli_search(onset_run, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(onset_run.out_dir, out)
    study = study_file(tmp_path, '[onset]\naxis = "temperature"\nrange = "70:80"\n'
                       "coarse = 5\n")
    result = invoke("study", study, "--out", out, "--jobs", 1)
    assert result.exit_code == 0, result.output
    assert "0 computed" in result.output


def test_sobol_indices_skip_cleanly_without_salib(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "SALib", None)  # import SALib... raises ImportError
    monkeypatch.setitem(sys.modules, "SALib.analyze", None)
    params = [Param("a.x", "uniform", 0.0, 1.0)]
    x = unit_points(64, 1, "random", seed=0)
    indices, note = first_order_indices(params, x, x[:, 0])
    assert indices is None and "SALib is not installed" in note


def test_onset_reuses_the_cases_of_a_temperature_sweep_in_the_folder(onset_run, fine_grid,
                                                                      tmp_path):
    """The fine grid's folder (a plain temperature sweep) already holds the coarse points."""
    out = tmp_path / "over-sweep"
    shutil.copytree(fine_grid.attrs["out"], out)
    result = run_onset(onset_spec(), "temperature_c", *ONSET_RANGE, tol=ONSET_TOL, coarse=5,
                       out_dir=out, jobs=1)
    assert result.rows == onset_run.rows
    on_grid = [v for v in result.evaluated if (v * 2.0).is_integer()]  # on the 0.5 °C grid
    assert len(on_grid) >= 5  # at least the coarse grid 70, 72.5, ..., 80
    assert result.computed == len(result.evaluated) - len(on_grid)
