"""Issue 13: what passes validation must run to a status row or be refused, in one line.

Each test here failed before its fix: values that passed ``gearbox check`` and
then hung, crashed or allocated without end; results reported ``ok`` that were
not; a deep TOML file; ``load()`` reading outside its result set; write
failures; misattributed messages; and the newcomer frictions of the issue.
Everything runs in-process (typer's CliRunner) on the ``pair`` unless a
signal is the point.
"""

import copy
import os
import tomllib
import warnings
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from shared import invoke

from rattle_sweep import storage
from rattle_sweep.budget import MIN_STEPS_PER_PERIOD, Budget, check_case, estimate
from rattle_sweep.compute import compute
from rattle_sweep.errors import InputError, StorageError
from rattle_sweep.kernels.layout import WHEEL_CHANNELS
from rattle_sweep.model import Solver, resolve_case
from rattle_sweep.ranges import parse_range
from rattle_sweep.solve import settled
from rattle_sweep.storage import CorruptFileWarning, finished_cases, load, locked
from rattle_sweep.sweep import Outcome, SweepSpec, execute

PAIR = tomllib.loads(resources.files("rattle_sweep.gearboxes").joinpath("pair.toml").read_text())
FAST = ["--duration-s", "0.1"]
SOLVER = Solver(duration_s=0.1)


def changed(path, value, base=PAIR):
    table = copy.deepcopy(base)
    node = table
    keys = path.split(".")
    for key in keys[:-1]:
        node = node.setdefault(key, {})
    node[keys[-1]] = value
    return table


def write(tmp_path, table, name="box.toml"):
    path = tmp_path / name
    path.write_text(tomli_w.dumps(table))
    return path


def assert_one_line(result, field, said=""):
    """Exit 2, no traceback, nothing on stdout, ``field`` named (with ``said``)."""
    assert result.exit_code == 2, result.output + repr(result.exception)
    assert isinstance(result.exception, SystemExit), repr(result.exception)
    assert "Traceback" not in result.output and result.stdout == ""
    lines = result.stderr.splitlines()
    assert lines and all(line.startswith("error: ") for line in lines), result.stderr
    named = [line for line in lines if line.startswith(f"error: {field}: ")]
    assert named, f"{field} not named:\n{result.stderr}"
    assert any(said in line for line in named), f"{said!r} not said:\n{result.stderr}"
    return lines


# ------------------------------------------- accepted, then a hang or a traceback
HUGE = [  # (dotted path, value, the field the message must name)
    ("meshes.5th.face_width_mm", 1e308, "meshes.5th.face_width_mm"),
    ("meshes.5th.face_width_mm", 400.0, "meshes.5th.face_width_mm"),  # valid, but eps > 20
    ("excitation.idle_rpm", 1e308, "excitation.idle_rpm"),
    ("journals.W5.radius_mm", 1e308, "journals.W5.radius_mm"),
    ("journals.W5.length_mm", 1e308, "journals.W5.length_mm"),
    ("excitation.orders", [1, 2, 4, 6, 1e308], "excitation.orders"),
    ("shafts.S2.centre_distance_mm", 1e308, "shafts.S2.centre_distance_mm"),
    ("lubricant.density_kg_m3", 1e308, "lubricant.density_kg_m3"),
    ("bodies.W5.inertia_kg_m2", 1e-300, "bodies.W5.inertia_kg_m2"),
    ("meshes.5th.backlash_um", 1e308, "meshes.5th.backlash_um"),
    ("meshes.5th.phase_um", 1e308, "meshes.5th.phase_um"),
    ("journals.W5.clearance_um", 1e308, "journals.W5.clearance_um"),
    ("journals.W5.extra_drag_torque_n_m", 1e308, "journals.W5.extra_drag_torque_n_m"),
    ("excitation.accel_rad_s2", [1e308] * 5, "excitation.accel_rad_s2"),
    ("model.roughness_um", 1e308, "model.roughness_um"),
    ("excitation.orders", list(range(1, 1000)), "excitation.orders"),
]


@pytest.mark.parametrize(("path", "value", "field"), HUGE,
                         ids=[f"{p}={v if not isinstance(v, list) else 'list'}"
                              for p, v, _ in HUGE])
def test_implausible_values_are_refused_by_check_naming_their_own_field(tmp_path, path, value,
                                                                         field):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning before the message
        result = invoke("gearbox", "check", write(tmp_path, changed(path, value)))
    lines = assert_one_line(result, field, "expected")
    assert len(lines) == 1, result.stderr  # blamed on its own field only


def test_a_tiny_centre_distance_is_blamed_on_the_geometry_not_the_face(tmp_path):
    table = changed("shafts.S2.centre_distance_mm", 1.0)  # valid: a 0.027 mm module
    result = invoke("gearbox", "check", write(tmp_path, table))
    assert_one_line(result, "meshes.5th.teeth_driven", "normal module")


def test_a_directory_as_the_record_file_is_said_to_be_a_directory(tmp_path):
    (tmp_path / "record").mkdir()
    table = changed("excitation", {"kind": "measured", "file": "record", "idle_rpm": 800.0})
    result = invoke("gearbox", "check", write(tmp_path, table))
    assert_one_line(result, "excitation.file", "is a directory")


def test_a_record_of_too_many_rows_is_refused_before_it_is_parsed(tmp_path):
    (tmp_path / "big.csv").write_text("time_s,accel_rad_s2\n" + "0,0\n" * 1_000_001)
    table = changed("excitation", {"kind": "measured", "file": "big.csv", "idle_rpm": 800.0})
    result = invoke("gearbox", "check", write(tmp_path, table))
    assert_one_line(result, "excitation.file", "at most 1000000")


def test_max_frequency_is_bounded(tmp_path):
    table = changed("excitation", {"kind": "measured", "file": "r.csv", "idle_rpm": 800.0,
                                   "max_frequency_hz": 1e9})
    result = invoke("gearbox", "check", write(tmp_path, table))
    assert_one_line(result, "excitation.max_frequency_hz", "(0, 20000] Hz")


def test_a_deeply_nested_file_is_one_line(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("name = 'pair'\ndescription = " + "[" * 600 + "]" * 600 + "\n")
    for args in (["gearbox", "check", deep], ["run", "--gearbox", deep, *FAST],
                 ["temperature", "40", "--gearbox", deep, *FAST]):
        result = invoke(*args)
        assert_one_line(result, "gearbox", "nested deeper")
    study = tmp_path / "study.toml"
    study.write_text("name = 's'\ngearbox = 'pair'\n[axes]\ntemperature_c = "
                     + "[" * 600 + "]" * 600 + "\n")
    assert_one_line(invoke("study", study), "study", "nested deeper")


# ------------------------------------------------------------ resource bounds
@pytest.mark.parametrize(("args", "field", "said"), [
    (["speed", "0.001"], "idle_rpm", "[100, 10000] rpm"),
    (["speed", "1"], "idle_rpm", "[100, 10000] rpm"),
    (["speed", "1e6"], "idle_rpm", "[100, 10000] rpm"),
    (["speed", "100"], "settle_s", "two engine cycles"),  # the settling test needs two
    (["speed", "10000", "--dt-us", "20"], "dt_us", f"{MIN_STEPS_PER_PERIOD} steps a period"),
    (["temperature", "40", "--dt-us", "0.01", "--duration-s", "100"], "max-steps", "1e+09"),
    (["temperature", "40", "--duration-s", "600"], "max-memory-gib", "GiB"),
    (["temperature", "40", "--max-memory-gib", "nan"], "max-memory-gib", "finite"),
])
def test_a_case_beyond_its_budget_is_refused_before_anything_runs(tmp_path, args, field, said):
    out = tmp_path / "out"
    result = invoke(*args, "--gearbox", "pair", "--out", out)
    assert_one_line(result, field, said)
    assert not out.exists()


def test_the_budget_is_an_option_and_the_estimate_is_what_the_kernel_holds():
    case = resolve_case("pair", solver=Solver(duration_s=600.0), budget=Budget(max_memory_gib=50))
    steps, gib = estimate(case)
    assert steps == (600.0 + 0.6) / 2e-6
    # 50 kHz samples of every stored wheel channel (10 since the flank loads), times the
    # measured post-processing factor.
    assert len(WHEEL_CHANNELS) == 10
    assert gib == pytest.approx(3.5 * steps / 10 * len(WHEEL_CHANNELS) * 8 / 2**30)
    with pytest.raises(InputError, match="max-memory-gib"):
        check_case(case, Budget(max_memory_gib=1.0))


def test_the_rounded_window_may_not_exceed_600_s():
    # 600 s at 107.35 rpm is 1073.5 revolutions, rounded up to 1074: 600.28 s.
    with pytest.raises(InputError, match=r"duration_s: got 600; rounded .* 600.3 s"):
        resolve_case("pair", idle_rpm=107.35, solver=Solver(duration_s=600.0, settle_s=2.3),
                     budget=Budget(max_memory_gib=1e3))


def test_settled_is_false_without_two_cycles_to_compare():
    case = resolve_case("pair", solver=SOLVER)
    wheel = np.zeros((100, 1, 8))
    assert settled(case, wheel, 10, 20e-6) == (False, "")


# -------------------------------------------------- every failure after validation is data
def test_an_exception_in_a_case_is_an_error_row(monkeypatch):
    import rattle_sweep.compute as compute_module

    def overflow(case):
        raise OverflowError("(34, 'Numerical result out of range')")

    monkeypatch.setattr(compute_module, "run", overflow)
    result = compute(resolve_case("pair", solver=SOLVER))
    assert result.status == "error"
    assert result.case["message"].startswith("OverflowError: ")
    assert result.metrics is None


def test_run_with_a_failing_case_is_one_line_and_a_row(tmp_path, monkeypatch):
    import rattle_sweep.compute as compute_module

    monkeypatch.setattr(compute_module, "run", lambda case: 1 / 0)
    out = tmp_path / "out"
    result = invoke("run", "--gearbox", "pair", *FAST, "--out", out)
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    assert "error" in result.stdout and "ZeroDivisionError" in result.stdout
    assert list(finished_cases(out).values()) == ["error"]


def test_a_sweep_whose_warm_up_fails_records_failed_cases(tmp_path, monkeypatch):
    import rattle_sweep.compute as compute_module
    import rattle_sweep.model as model_module

    def broken(case):
        raise OverflowError("math range error")

    import rattle_sweep.sweep as sweep_module

    monkeypatch.setattr(sweep_module, "kernels_cached", lambda case=None: False)  # a cold cache
    monkeypatch.setattr(model_module, "pack", broken)  # the warm-up packs a case
    monkeypatch.setattr(compute_module, "run", broken)
    spec = SweepSpec("s", "pair", {"temperature_c": [40.0]}, solver=SOLVER)  # in-process
    outcome = execute(spec, tmp_path / "out", jobs=1)
    assert outcome.computed == 1
    assert set(outcome.statuses.values()) == {"error"}


def test_modes_refuse_a_non_finite_matrix_instead_of_calling_lapack(monkeypatch, capfd):
    import rattle_sweep.modes as modes

    case = resolve_case("pair", solver=SOLVER)
    m, k, c = modes.matrices(case)
    monkeypatch.setattr(modes, "matrices", lambda case, p=None, x0=None: (m, k * np.inf, c))
    with pytest.raises(FloatingPointError, match="not finite"):
        modes.natural_modes(case)
    assert capfd.readouterr().out == ""


# ----------------------------------------------------------- locks and writes
def test_run_out_respects_a_sweep_lock(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with locked(out):
        result = invoke("run", "--gearbox", "pair", *FAST, "--out", out)
    assert_one_line(result, "out", "in use by another sweep")
    assert not (out / "cases").exists()


def test_a_write_failure_mid_sweep_is_one_line_and_keeps_finished_cases(tmp_path, monkeypatch):
    out = tmp_path / "out"
    real = storage.atomic_write
    calls = []

    def full_disk(table, path):
        calls.append(path)
        if Path(path).parent.name == "cases" and len(finished_cases(out)) == 1:
            raise OSError(28, "No space left on device")
        return real(table, path)

    monkeypatch.setattr(storage, "atomic_write", full_disk)
    result = invoke("temperature", "30,40,50", "--gearbox", "pair", *FAST, "--out", out,
                    "--jobs", "1")
    assert result.exit_code == 2 and "Traceback" not in result.output, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: out: cannot write "), result.stderr
    assert "/cases/" in lines[0] and "No space left on device" in lines[0]
    assert "1 finished cases kept" in lines[0]
    assert len(finished_cases(out)) == 1
    assert not (out / ".lock").exists()


def test_write_case_names_the_file(tmp_path, monkeypatch):
    monkeypatch.setattr(storage, "atomic_write",
                        lambda table, path: (_ for _ in ()).throw(PermissionError(13, "denied")))
    result = compute(resolve_case("pair", solver=SOLVER))
    with pytest.raises(StorageError, match=r"cannot write .*metrics/.*\.parquet: denied"):
        storage.write_case(storage.prepare_dir(tmp_path / "o"), result, {})


# ---------------------------------------------------------------------- load()
@pytest.fixture(scope="module")
def results_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("load") / "out"
    execute(SweepSpec("s", "pair", {"temperature_c": [40.0, 60.0]}, solver=SOLVER), out, jobs=1)
    return out


@pytest.mark.parametrize(("dataset", "columns", "field", "said"), [
    ("metricz", None, "dataset", "'metricz' is not a dataset"),
    ("../other/metrics", None, "dataset", "is not a dataset"),
    ("metrics", ["rr_max", "rr_maximum"], "columns", "'rr_maximum'"),
    ("cases", ["no_such"], "columns", "'no_such'"),
])
def test_load_refuses_unknown_datasets_and_columns(results_dir, dataset, columns, field, said):
    with pytest.raises(InputError, match=said) as err:
        load(results_dir, dataset, columns=columns)
    assert err.value.problems[0][0] == field


def test_load_names_a_corrupt_file_and_reads_the_rest(results_dir, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(results_dir, out)
    bad = sorted((out / "cases").glob("*.parquet"))[0]
    bad.write_bytes(b"not parquet")
    with pytest.warns(CorruptFileWarning, match=bad.name):
        metrics = load(out, "metrics")
    assert set(metrics.case_id) == {p.stem for p in (out / "cases").glob("*.parquet")} - {
        bad.stem}
    assert "peaks" in load.__doc__


# ---------------------------------------------------------- newcomer friction
def test_help_keeps_its_units():
    result = invoke("temperature", "--help")
    assert "[s]" in result.stdout and "[µs]" in result.stdout and "[GiB]" in result.stdout


def test_negative_ranges_reach_the_sweep(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with locked(out):  # the range parsed and planned: refused only for the busy directory
        result = invoke("temperature", "-30:-20:5", "--gearbox", "pair", *FAST, "--out", out)
    assert_one_line(result, "out", "in use")


@pytest.mark.parametrize("text", ["20,,30", ",20", "２０,３０", "20:٨٠:5"])
def test_malformed_lists_and_foreign_digits_are_refused(text):
    with pytest.raises(InputError):
        parse_range(text, "temperature")


def test_a_trailing_comma_is_still_a_list():
    assert parse_range("20,30,", "temperature") == [20.0, 30.0]


def test_readme_and_docs_match_the_tool():
    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    assert f"`--dt-us` ({Solver().dt_us:g} µs)" in readme
    from rattle_sweep.gearbox.format_doc import render

    page = (root / "docs" / "gearbox-format.md").read_text()
    assert render(page) == page, "docs/gearbox-format.md is stale: run make docs"
    assert resources.files("rattle_sweep.gearboxes").joinpath("pair.toml").read_text() in page


def test_no_timeseries_folder_without_timeseries(results_dir):
    assert not (results_dir / "timeseries").exists()
    assert (results_dir / "metrics").is_dir()


def test_sweep_toml_lists_each_cases_window(tmp_path):
    spec = SweepSpec("s", "pair", {"idle_rpm": [700.0]}, solver=Solver(duration_s=0.1))
    outcome = execute(spec, tmp_path / "out", jobs=1)
    table = tomllib.loads((tmp_path / "out" / "sweep.toml").read_text())
    # 0.1 s at 700 rpm is 1.17 revolutions: one revolution, 85.7 ms, is analysed.
    assert table["analysis_window_s"] == [pytest.approx(60 / 700, abs=2e-5)]
    cases = load(outcome.out_dir, "cases")
    assert cases.duration_s.iloc[0] == pytest.approx(60 / 700, abs=2e-5)


def test_an_interrupted_summary_counts_never_run_cases_apart(capsys):
    outcome = Outcome(Path("x"), ["a", "b", "c"], 1, 0, {"a": "ok"}, interrupted=True)
    assert outcome.failed == [] and outcome.not_run == ["b", "c"]
    outcome.statuses["b"] = "film_collapse"
    assert outcome.failed == ["b"]


def test_the_summary_shows_the_rounded_window(tmp_path):
    result = invoke("speed", "700", "--gearbox", "pair", "--duration-s", "0.1", "--out",
                    tmp_path / "out", "--jobs", "1")
    assert result.exit_code == 0, result.output
    assert "analysis window: 0.1 s asked, 0.0857" in result.stdout


def test_old_numba_caches_are_pruned_and_the_current_one_kept(tmp_path):
    from rattle_sweep._numba_cache import PRUNE_AFTER_S, prune

    now = 1e9
    current, recent, old = (tmp_path / f"numba-{n}" for n in ("cur", "recent", "old"))
    for path, age in ((current, 2 * PRUNE_AFTER_S), (recent, 1.0), (old, 2 * PRUNE_AFTER_S)):
        path.mkdir()
        (path / "x.nbi").write_text("")
        os.utime(path, (now - age, now - age))
    assert prune(tmp_path, current, now) == [old]
    assert current.is_dir() and recent.is_dir() and not old.exists()
    assert current.stat().st_mtime == now  # marked used
