"""Sweeps end to end: planning, parallel execution, resume, storage layout, CLI.

Every sweep runs the 1-DOF ``pair`` gearbox with a short analysis window
(``duration_s = 0.1``, the minimum ``settle_s = 0.6``, ``dt_us = 1`` pinned so
that a change of the default step does not change the cases), about 0.3 s a
case. The expensive sweeps are module fixtures shared by the tests that only
read them; a test that changes a result directory works on its own copy.
"""

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from procs import command_line, live_processes
from shared import assert_bitwise_equal, invoke

import rattle_sweep
from rattle_sweep import load
from rattle_sweep.errors import InputError
from rattle_sweep.model import MODEL_VERSION, Solver, resolve_case
from rattle_sweep.storage import finished_cases, read_metadata
from rattle_sweep.study import read_study
from rattle_sweep.sweep import AXES, CONFIRM_ABOVE, SweepSpec, execute, plan

CLI = Path(sys.executable).with_name("rattle-sweep")
TEMPERATURES = [20.0, 40.0, 60.0, 80.0]
TEMPERATURE_RANGE = "20:80:20"
SOLVER = Solver(duration_s=0.1, settle_s=0.6, dt_us=1.0)
FAST = ["--duration-s", "0.1", "--settle-s", "0.6", "--dt-us", "1"]
DATASETS = ("cases", "metrics", "shafts", "spectra")
SORT_KEYS = {"cases": ["case_id"], "metrics": ["case_id", "wheel"],
             "shafts": ["case_id"], "spectra": ["case_id", "channel", "freq_hz"]}


def temperature_spec():
    """The spec ``rattle-sweep temperature 20:80:20 --gearbox pair`` + FAST builds."""
    return SweepSpec(name="pair-temperature", gearbox="pair",
                     axes={"temperature_c": list(TEMPERATURES)}, solver=SOLVER)


def read(out, name):
    """A dataset folder through pandas, in a deterministic row order."""
    frame = pd.read_parquet(Path(out) / name)
    keys = [k for k in SORT_KEYS[name] if k in frame.columns]
    return frame.sort_values(keys, kind="stable").reset_index(drop=True)


def assert_same_results(out_a, out_b, datasets=DATASETS, ids=None):
    """Two result directories hold the same cases, equal in all columns but wall_s.

    ``ids`` restricts the comparison to these case ids.
    """
    for name in datasets:
        a, b = read(out_a, name), read(out_b, name)
        if ids is not None:
            a = a[a.case_id.isin(ids)].reset_index(drop=True)
            b = b[b.case_id.isin(ids)].reset_index(drop=True)
        if name == "cases":
            assert (a["wall_s"] > 0).all() and (b["wall_s"] > 0).all()
            a, b = a.drop(columns="wall_s"), b.drop(columns="wall_s")
        assert list(a.columns) == list(b.columns), name
        assert_bitwise_equal(a, b)


def parquet_files(out):
    return sorted(p for name in ("cases", "metrics", "shafts", "spectra", "timeseries")
                  for p in (Path(out) / name).glob("*.parquet"))


def snapshot(out):
    """Bytes and mtimes of every file under ``out``."""
    return {p.relative_to(out): (p.stat().st_mtime_ns, p.read_bytes())
            for p in sorted(Path(out).rglob("*")) if p.is_file()}


# ------------------------------------------------------------ shared sweeps
@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The 4-case temperature sweep with --jobs 1, through execute()."""
    out = tmp_path_factory.mktemp("serial") / "out"
    seen = []
    outcome = execute(temperature_spec(), out, jobs=1,
                      progress=lambda done, total, result: seen.append((done, total)))
    return out, outcome, seen


@pytest.fixture(scope="module")
def parallel(tmp_path_factory):
    """The same sweep with --jobs 2 (joblib's loky processes)."""
    out = tmp_path_factory.mktemp("parallel") / "out"
    return out, execute(temperature_spec(), out, jobs=2)


FAILING_STUDY = """\
name = "pair-fails-hot"
description = "three Newmark iterations to 1e-12: enough at 20 °C, not at 120 °C"
gearbox = "pair"
[axes]
temperature_c = [20, 120]
[solver]
duration_s = 0.1
settle_s = 0.6
dt_us = 1.0
max_iterations = 3
tolerance = 1e-12
"""


@pytest.fixture(scope="module")
def failing(tmp_path_factory):
    """A study of two cases where the hot one fails numerically (CLI, --jobs 1)."""
    base = tmp_path_factory.mktemp("failing")
    study = base / "fails.toml"
    study.write_text(FAILING_STUDY)
    out = base / "out"
    result = invoke("study", study, "--out", out, "--jobs", "1")
    return study, out, result


# --------------------------------------------------------------- planning
def test_plan_resolves_every_combination():
    spec = SweepSpec(name="g", gearbox="pair", solver=SOLVER,
                     axes={"temperature_c": [20.0, 60.0], "backlash_um": [79.0, 150.0, 200.0]})
    assert spec.count() == 6
    cases = plan(spec)
    assert len(cases) == 6 and len({c.case_id for c in cases}) == 6
    assert [(c.temperature_c, c.swept["backlash_um"]) for c in cases] == [
        (t, b) for t in (20.0, 60.0) for b in (79.0, 150.0, 200.0)]
    assert all(c.solver == SOLVER for c in cases)


def test_plan_validates_every_case_before_running():
    spec = SweepSpec(name="g", gearbox="pair", solver=SOLVER,
                     axes={"journal_clearance_um": [35.0, -1.0]})
    with pytest.raises(InputError) as err:
        plan(spec)
    assert err.value.problems[0][0] == "journal_clearance_um"


def test_axes_map_cli_names_to_case_keywords():
    assert {axis: kw for axis, (kw, *_) in AXES.items()} == {
        "temperature": "temperature_c", "clearance": "journal_clearance_um",
        "backlash": "backlash_um", "speed": "idle_rpm", "viscosity": "viscosity_pa_s"}


# -------------------------------------------------------------- 1. jobs 1 vs 2
def test_serial_sweep_computes_every_case(serial):
    out, outcome, seen = serial
    assert outcome.computed == 4 and outcome.skipped == 0
    assert not outcome.interrupted and outcome.failed == []
    assert set(outcome.statuses.values()) == {"ok"}
    assert seen == [(k, 4) for k in range(1, 5)]
    assert sorted(p.stem for p in (out / "cases").glob("*.parquet")) == sorted(outcome.case_ids)


def test_jobs_1_and_jobs_2_give_the_same_results(serial, parallel):
    (out1, outcome1, _), (out2, outcome2) = serial, parallel
    assert outcome2.computed == 4 and outcome2.failed == []
    assert outcome1.case_ids == outcome2.case_ids
    assert_same_results(out1, out2)
    assert sorted(read(out1, "cases").temperature_c) == TEMPERATURES


# ------------------------------------------------------------------ 2. rerun
def test_rerun_computes_nothing_and_changes_no_file(serial, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(serial[0], out)
    before = snapshot(out)
    calls = []
    outcome = execute(temperature_spec(), out, jobs=1, progress=lambda *a: calls.append(a))
    assert outcome.computed == 0 and outcome.skipped == 4
    assert outcome.failed == [] and set(outcome.statuses.values()) == {"ok"}
    assert calls == []
    after = snapshot(out)
    assert after.keys() == before.keys()
    for path, (mtime, data) in before.items():
        if path.name == "sweep.toml":  # rewritten atomically, same text
            assert after[path][1] == data
        else:
            assert after[path] == (mtime, data), path


def test_rerun_with_fresh_recomputes_the_same_numbers(serial, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(serial[0], out)
    spec = SweepSpec(name="one", gearbox="pair", axes={"temperature_c": [40.0]}, solver=SOLVER)
    outcome = execute(spec, out, jobs=1, fresh=True)
    assert outcome.computed == 1 and outcome.skipped == 0
    assert_same_results(serial[0], out)


def test_a_larger_sweep_computes_only_the_new_cases(serial, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(serial[0], out)
    spec = SweepSpec(name="pair-temperature", gearbox="pair",
                     axes={"temperature_c": [*TEMPERATURES, 30.0]}, solver=SOLVER)
    outcome = execute(spec, out, jobs=1)
    assert outcome.computed == 1 and outcome.skipped == 4
    assert len(finished_cases(out)) == 5


# ------------------------------------------------------ 3. killed part-way
def test_killed_sweep_leaves_only_complete_files_and_resumes(serial, tmp_path):
    out = tmp_path / "out"
    cmd = [str(CLI), "temperature", TEMPERATURE_RANGE, "--gearbox", "pair", "--out", str(out),
           "--jobs", "1", *FAST]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 60
    try:
        while not list((out / "cases").glob("*.parquet")):
            assert proc.poll() is None, f"the sweep ended before any case (rc {proc.returncode})"
            assert time.monotonic() < deadline, "no case finished within 60 s"
            time.sleep(0.005)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=300)
    assert proc.returncode == -signal.SIGKILL

    done = finished_cases(out)
    assert 1 <= len(done) < 4, "the kill did not land part-way"
    assert set(done.values()) == {"ok"}
    visible = parquet_files(out)
    assert len(list((out / "cases").glob("*.parquet"))) == len(done)
    for path in visible:  # every visible file is complete: as in the uninterrupted sweep
        table = pq.read_table(path)
        expected = pq.read_metadata(serial[0] / path.relative_to(out)).num_rows
        assert table.num_rows == expected, path
        assert set(table.column("case_id").to_pylist()) <= {path.stem}, path  # shafts: 0 rows
        if path.parent.name == "cases":
            assert table.num_rows == 1, path
    assert tomllib.loads((out / "sweep.toml").read_text())["name"] == "pair-temperature"
    for name in DATASETS:  # leftover temp files (if any) are not read
        files = list((out / name).glob("*.parquet"))
        if files:
            rows = sum(pq.read_metadata(p).num_rows for p in files)
            assert len(pd.read_parquet(out / name)) == rows

    outcome = execute(temperature_spec(), out, jobs=1)
    assert outcome.skipped == len(done) and outcome.computed == 4 - len(done)
    assert outcome.failed == []
    assert_same_results(serial[0], out)


def test_leftover_temp_files_are_not_picked_up(serial, tmp_path):
    """What a kill mid-write leaves: hidden ``.<id>.<random>.tmp`` files, cut short."""
    out = tmp_path / "out"
    shutil.copytree(serial[0], out)
    for name in DATASETS:
        real = next((out / name).glob("*.parquet"))
        data = real.read_bytes()
        (out / name / f".{real.stem}.abc123.tmp").write_bytes(data[: len(data) // 2])
        (out / name / f".{'f' * 16}.xyz789.tmp").write_bytes(b"")
    (out / ".sweep.toml.q1w2e3.tmp").write_text("name = ")
    for name in DATASETS:
        pd.testing.assert_frame_equal(read(out, name), read(serial[0], name))
        assert pq.read_table(out / name).num_rows == pq.read_table(serial[0] / name).num_rows
    assert finished_cases(out) == finished_cases(serial[0])
    assert len(load(out, "metrics")) == 4
    outcome = execute(temperature_spec(), out, jobs=1)
    assert outcome.computed == 0 and outcome.skipped == 4


def test_a_case_without_its_cases_file_is_recomputed(serial, tmp_path):
    """Killed between the dataset files and the ``cases`` file: not finished."""
    out = tmp_path / "out"
    shutil.copytree(serial[0], out)
    victim = sorted((out / "cases").glob("*.parquet"))[0]
    victim.unlink()
    assert victim.stem not in finished_cases(out)
    assert victim.stem not in set(load(out, "metrics").case_id)  # orphans are not joined
    outcome = execute(temperature_spec(), out, jobs=1)
    assert outcome.computed == 1 and outcome.skipped == 3
    assert_same_results(serial[0], out)


def test_ctrl_c_keeps_the_finished_cases_and_a_rerun_resumes(serial, tmp_path):
    out = tmp_path / "out"
    spec = SweepSpec(name="pair-temperature", gearbox="pair",
                     axes={"temperature_c": [20.0, 40.0]}, solver=SOLVER)

    def ctrl_c(done, total, result):
        raise KeyboardInterrupt

    outcome = execute(spec, out, jobs=1, progress=ctrl_c)
    assert outcome.interrupted and outcome.computed == 1
    assert len(finished_cases(out)) == 1 and outcome.failed == []
    assert len(outcome.not_run) == 1  # never run: not counted as failed
    outcome = execute(spec, out, jobs=1)
    assert not outcome.interrupted and outcome.computed == 1 and outcome.skipped == 1
    assert outcome.failed == []
    assert_same_results(serial[0], out, ids=outcome.case_ids)
    assert len(finished_cases(out)) == 2


# ------------------------------------------------------------ the warm-up
@pytest.mark.parametrize("cached", [True, False])
def test_the_parent_warms_up_only_for_a_cold_cache(tmp_path, monkeypatch, cached):
    import rattle_sweep.sweep as sweep_module

    calls = []
    monkeypatch.setattr(sweep_module, "kernels_cached", lambda case=None: cached)
    monkeypatch.setattr(sweep_module, "warm_up", lambda case, n_jobs=1: calls.append(case))
    spec = SweepSpec("w", "pair", {"temperature_c": [40.0]}, solver=SOLVER)  # in-process
    outcome = execute(spec, tmp_path / "out", jobs=1)
    assert outcome.failed == [] and outcome.computed == 1
    assert len(calls) == (0 if cached else 1)


@pytest.mark.parametrize("jobs, points, workers", [(2, 2, 2), (2, 1, 1), (1, 2, 1)])
def test_the_warm_up_uses_two_workers_when_the_sweep_has_them(tmp_path, monkeypatch, jobs,
                                                                points, workers):
    import rattle_sweep.sweep as sweep_module

    calls = []
    monkeypatch.setattr(sweep_module, "kernels_cached", lambda case=None: False)
    monkeypatch.setattr(sweep_module, "warm_up", lambda case, n_jobs=1: calls.append(n_jobs))
    temperatures = [40.0, 45.0][:points]
    spec = SweepSpec("w", "pair", {"temperature_c": temperatures}, solver=SOLVER)
    outcome = execute(spec, tmp_path / "out", jobs=jobs)
    assert outcome.failed == [] and outcome.computed == points
    assert calls == [workers]


def test_a_warm_up_worker_that_dies_does_not_stop_the_sweep(tmp_path, monkeypatch):
    from joblib.externals.loky.process_executor import TerminatedWorkerError

    import rattle_sweep.sweep as sweep_module

    def dies(case):
        raise TerminatedWorkerError("a warm-up worker was killed")

    monkeypatch.setattr(sweep_module, "kernels_cached", lambda case=None: False)
    monkeypatch.setattr(sweep_module, "_warm_in_workers", dies)
    spec = SweepSpec("w", "pair", {"temperature_c": [40.0, 45.0]}, solver=SOLVER)
    outcome = execute(spec, tmp_path / "out", jobs=2)
    assert outcome.failed == [] and outcome.computed == 2


def test_a_damper_case_does_not_ask_for_the_jacobian_it_never_compiles(monkeypatch):
    import rattle_sweep._numba_cache as cache_module
    from rattle_sweep.kernels import statics
    from rattle_sweep.sweep import kernels_cached

    asked = []
    monkeypatch.setattr(cache_module, "is_cached", lambda d: asked.append(d) or True)
    damper = resolve_case("pair", gearbox_overrides={"driveline": {"kind": "damper"}})
    assert kernels_cached(damper) and statics.fd_jacobian not in asked
    assert kernels_cached(resolve_case("pair")) and statics.fd_jacobian in asked


def test_the_kernels_are_cached_once_a_sweep_ran(serial):
    from rattle_sweep.sweep import kernels_cached

    assert kernels_cached()


IS_CACHED = """
import sys
sys.path.insert(0, sys.argv[1])
from rattle_sweep._numba_cache import is_cached
import cached_fn
before = is_cached(cached_fn.f)
cached_fn.f(1.0)
print(before, is_cached(cached_fn.f), is_cached(cached_fn.g), is_cached(len))
"""


def test_is_cached_reads_numbas_index_for_this_machine(tmp_path):
    (tmp_path / "cached_fn.py").write_text(
        "from numba import njit\n\n\n@njit(cache=True)\ndef f(x):\n    return x + 1.0\n"
        "\n\n@njit(cache=True)\ndef g(x):\n    return x + 2.0\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))

    def run():
        proc = subprocess.run([sys.executable, "-c", IS_CACHED, str(tmp_path)], env=env,
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        return proc.stdout.split()

    # Empty cache: compiled, then cached; g never compiled; not a dispatcher: False.
    assert run() == ["False", "True", "False", "False"]
    assert run() == ["True", "True", "False", "False"]  # a new process finds it on disk
    (tmp_path / "cached_fn.py").write_text(  # changed source: the index is stale
        (tmp_path / "cached_fn.py").read_text().replace("1.0", "3.0") + "\n")
    assert run()[0] == "False"


# ---------------------------------------------------------------- 4. Dask
def test_dask_local_cluster_gives_the_same_results(serial, tmp_path):
    out = tmp_path / "out"
    result = invoke("temperature", TEMPERATURE_RANGE, "--gearbox", "pair", "--out", out,
                    "--dask-local", "2", *FAST)
    assert result.exit_code == 0, result.output + repr(result.exception)
    assert "4 computed" in result.stdout
    assert_same_results(serial[0], out)


def test_dask_sweeps_send_every_case_in_one_graph():
    from distributed import Client, LocalCluster

    from rattle_sweep.sweep import _dask_results

    cases = plan(SweepSpec("g", "pair", {"temperature_c": [30.0, 50.0]}, solver=SOLVER))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        maps, real_map = [], client.map

        def one_map(func, *iterables, **kwargs):
            maps.append(len(iterables[0]))
            return real_map(func, *iterables, **kwargs)

        def no_submit(*args, **kwargs):
            raise AssertionError("a submit per case")

        client.map, client.submit = one_map, no_submit
        results = list(_dask_results(cases, False, client))
    assert maps == [2]
    assert sorted(r.case_id for r in results) == sorted(c.case_id for c in cases)
    assert {r.status for r in results} == {"ok"}


def test_malformed_scheduler_address_is_an_input_error(work):
    result = invoke("temperature", "20,40", "--gearbox", "pair", "--out", work / "out",
                    "--scheduler", "bogus", *FAST)
    assert result.exit_code == 2, repr(result.exception)
    assert "error: scheduler: " in result.stderr


def test_unreachable_scheduler_writes_no_files(work, monkeypatch):
    import dask.distributed

    class Refused:
        def __init__(self, *args, **kwargs):
            raise OSError("connection refused")

    monkeypatch.setattr(dask.distributed, "Client", Refused)
    result = invoke("temperature", "20,40", "--gearbox", "pair", "--out", work / "out",
                    "--scheduler", "tcp://127.0.0.1:1", *FAST)
    assert result.exit_code == 2, repr(result.exception)
    assert "error: scheduler: cannot reach tcp://127.0.0.1:1" in result.stderr
    assert list(work.iterdir()) == [], "files were written"


DASK_WITH_PORT_8787_TAKEN = """
import socket, sys, warnings
warnings.simplefilter("error", UserWarning)  # as under pytest's filterwarnings = error
taken = socket.socket()
try:
    taken.bind(("127.0.0.1", 8787))
    taken.listen()
except OSError:
    pass  # already in use: the same situation
from rattle_sweep.model import Solver
from rattle_sweep.sweep import SweepSpec, execute
spec = SweepSpec(name="d", gearbox="pair", axes={"temperature_c": [40.0]},
                 solver=Solver(duration_s=0.1, settle_s=0.6, dt_us=1.0))
outcome = execute(spec, sys.argv[1], dask_local=1)
assert outcome.computed == 1 and outcome.failed == [], outcome
"""


def test_dask_local_does_not_need_port_8787(tmp_path):
    proc = subprocess.run([sys.executable, "-c", DASK_WITH_PORT_8787_TAKEN, str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]


# -------------------------------------------------- 5. a numerical failure
def test_failing_case_is_a_status_row_and_the_others_finish(failing):
    study, out, result = failing
    assert result.exit_code == 1, result.output + repr(result.exception)
    assert "Traceback" not in result.output
    assert "no_convergence" in result.stdout
    cases = load(out, "cases").set_index("temperature_c")
    assert sorted(cases.index) == [20.0, 120.0]
    bad, good = cases.loc[120.0], cases.loc[20.0]
    assert bad.status == "no_convergence"
    assert "did not converge in 3 iterations" in bad.message
    assert math.isfinite(bad.fail_time_s) and 0.0 < bad.fail_time_s < 0.7
    assert bad.fail_where == "step"
    assert good.status == "ok" and good.message == "" and math.isnan(good.fail_time_s)
    assert good.fail_where == ""
    metrics = load(out, "metrics")
    assert list(metrics.case_id) == [good.case_id]
    assert np.isfinite(metrics.rr_max).all()
    assert set(load(out, "spectra").case_id) == {good.case_id}
    for name in ("metrics", "shafts", "spectra"):
        assert not (out / name / f"{bad.case_id}.parquet").exists()


def test_failed_case_is_kept_on_rerun_and_retried_on_request(failing, tmp_path):
    study, src, _ = failing
    out = tmp_path / "out"
    shutil.copytree(src, out)
    spec = read_study(study)
    outcome = execute(spec, out, jobs=1)
    assert outcome.computed == 0 and outcome.skipped == 2
    assert len(outcome.failed) == 1
    outcome = execute(spec, out, jobs=1, retry_failed=True)
    assert outcome.computed == 1 and outcome.skipped == 1
    assert [outcome.statuses[c] for c in outcome.failed] == ["no_convergence"]


# ------------------------------------------------------ 6. storage layout
CASE_COLUMNS = {
    "case_id": pa.string(), "status": pa.string(), "message": pa.string(),
    "fail_time_s": pa.float64(), "fail_where": pa.string(), "wall_s": pa.float64(),
    "temperature_c": pa.float64(), "viscosity_pa_s": pa.float64(),
    "journal_clearance_um": pa.float64(), "backlash_um": pa.float64(),
    "idle_rpm": pa.float64(),
}
METRIC_COLUMNS = {
    "case_id": pa.string(), "wheel": pa.string(), "rr_max": pa.float64(),
    "h_drive_pp_um": pa.float64(), "rr_p99": pa.float64(), "sr_max": pa.float64(),
    "h_min_um": pa.float64(), "rattles": pa.bool_(), "impacts_drive": pa.int64(),
    "drag_torque_n_m": pa.float64(), "mesh_frequency_hz": pa.float64(),
}
SPECTRA_COLUMNS = {"case_id": pa.string(), "channel": pa.string(), "freq_hz": pa.float64(),
                   "amplitude": pa.float64(), "unit": pa.string()}


@pytest.mark.parametrize(("name", "columns"), [("cases", CASE_COLUMNS),
                                               ("metrics", METRIC_COLUMNS),
                                               ("spectra", SPECTRA_COLUMNS)])
def test_datasets_read_back_with_their_columns_and_types(serial, name, columns):
    out = serial[0]
    table = pq.read_table(out / name)
    for col, kind in columns.items():
        assert col in table.schema.names, f"{name} lacks {col}"
        assert table.schema.field(col).type == kind, (name, col, table.schema.field(col).type)
    frame = pd.read_parquet(out / name)
    assert len(frame) == table.num_rows and set(frame.case_id) == set(serial[1].case_ids)
    for col, kind in columns.items():
        dtype = frame[col].dtype
        if kind == pa.string():
            assert pd.api.types.is_string_dtype(dtype), (col, dtype)
        elif kind == pa.float64():
            assert dtype == np.float64, (col, dtype)
        elif kind == pa.int64():
            assert dtype == np.int64, (col, dtype)
        else:
            assert dtype == np.bool_, (col, dtype)


def test_cases_rows_hold_the_swept_and_fixed_values(serial):
    cases = read(serial[0], "cases").set_index("temperature_c").sort_index()
    assert list(cases.index) == TEMPERATURES
    assert (cases.status == "ok").all() and (cases.message == "").all()
    assert cases.fail_time_s.isna().all() and (cases.fail_where == "").all()
    assert (cases.journal_clearance_um == 35.0).all() and (cases.backlash_um == 79.0).all()
    assert cases.idle_rpm.to_numpy() == pytest.approx(800.0)
    assert cases.viscosity_pa_s.is_monotonic_decreasing
    assert cases.viscosity_pa_s.loc[40.0] < 0.0512 < cases.viscosity_pa_s.loc[20.0]
    assert (cases.gearbox == "pair").all() and (cases.version == rattle_sweep.__version__).all()
    assert (cases.dt_us == 1.0).all() and (cases.settle_s == 0.6).all()
    assert cases.duration_s.to_numpy() == pytest.approx(0.075)  # one whole revolution


def test_metrics_and_spectra_rows(serial):
    metrics = read(serial[0], "metrics")
    assert len(metrics) == 4 and set(metrics.wheel) == {"W5"} and set(metrics.mesh) == {"5th"}
    assert (metrics.rr_max > 0).all() and (metrics.h_drive_pp_um > 0).all()
    spectra = read(serial[0], "spectra")
    assert set(spectra.channel) == {"W5.accel", "W5.accel_tangential"}
    assert dict(spectra.groupby("channel").unit.first()) == {"W5.accel": "rad/s^2",
                                                             "W5.accel_tangential": "m/s^2"}
    assert (spectra.freq_hz >= 0).all() and (spectra.amplitude >= 0).all()
    per_case = spectra.groupby(["case_id", "channel"]).size()
    assert per_case.nunique() == 1 and per_case.iloc[0] > 10
    shafts = read(serial[0], "shafts")  # the pair has no lateral shaft
    assert len(shafts) == 0


def test_every_file_holds_the_parameters_and_version(serial):
    out, outcome, _ = serial
    params = {c.case_id: c.parameters for c in plan(temperature_spec())}
    files = parquet_files(out)
    assert len(files) == 4 * 4  # cases, metrics, shafts, spectra
    for path in files:
        meta = read_metadata(path)
        assert meta["version"] == rattle_sweep.__version__
        assert meta["model_version"] == MODEL_VERSION
        assert meta["parameters"] == json.loads(json.dumps(params[path.stem])), path
        assert meta["parameters"]["solver"]["duration_s"] == 0.1
        assert meta["parameters"]["gearbox"]["name"] == "pair"
    temps = {read_metadata(out / "cases" / f"{cid}.parquet")["parameters"]["temperature_c"]
             for cid in outcome.case_ids}
    assert temps == set(TEMPERATURES)


def test_sweep_toml_is_the_resolved_definition(serial):
    table = tomllib.loads((serial[0] / "sweep.toml").read_text())
    assert table["name"] == "pair-temperature" and table["gearbox"] == "pair"
    assert table["axes"] == {"temperature_c": TEMPERATURES}
    assert table["solver"] == SOLVER.__dict__
    assert table["outputs"] == {"timeseries": False}
    assert not list((serial[0] / "timeseries").glob("*.parquet"))


def test_result_files_have_the_usual_permissions(serial):
    umask = os.umask(0)
    os.umask(umask)
    expected = 0o666 & ~umask
    for path in [*parquet_files(serial[0]), serial[0] / "sweep.toml"]:
        assert path.stat().st_mode & 0o777 == expected, f"{path}: {path.stat().st_mode:o}"


# ------------------------------------------------------------------ 7. load
def test_load_reads_only_the_rows_and_columns_asked(serial):
    out = serial[0]
    frame = load(out, "metrics", columns=["rr_max"], filters=[("temperature_c", ">=", 40)])
    assert sorted(frame.columns) == ["case_id", "rr_max"]
    cases = read(out, "cases")
    hot = set(cases.case_id[cases.temperature_c >= 40])
    assert len(frame) == 3 and set(frame.case_id) == hot
    everything = read(out, "metrics").set_index("case_id")
    assert (frame.set_index("case_id").rr_max == everything.rr_max.loc[list(frame.case_id)]
            ).all()

    frame = load(out, "metrics", columns=["rr_max", "temperature_c"],
                 filters=[("temperature_c", ">=", 40), ("temperature_c", "<", 80)])
    assert sorted(frame.columns) == ["case_id", "rr_max", "temperature_c"]
    assert sorted(frame.temperature_c) == [40.0, 60.0]


def test_load_with_a_filter_matching_no_case_returns_no_rows(serial):
    frame = load(serial[0], "metrics", columns=["rr_max"],
                 filters=[("temperature_c", ">", 1000)])
    assert len(frame) == 0
    frame = load(serial[0], "spectra", filters=[("channel", "==", "W5.nothing")])
    assert len(frame) == 0


def test_load_with_no_match_has_the_columns_of_a_match(serial):
    asked = dict(dataset="metrics", columns=["rr_max", "temperature_c"])
    some = load(serial[0], **asked, filters=[("temperature_c", ">=", 40)])
    none = load(serial[0], **asked, filters=[("temperature_c", ">", 1000)])
    assert len(some) == 3 and len(none) == 0
    assert list(none.columns) == list(some.columns)


def test_load_filters_on_a_dataset_column(serial):
    out = serial[0]
    spectra = load(out, "spectra", filters=[("channel", "==", "W5.accel")])
    assert set(spectra.channel) == {"W5.accel"} and set(spectra.unit) == {"rad/s^2"}
    full = read(out, "spectra")
    assert len(spectra) == (full.channel == "W5.accel").sum()
    assert {"temperature_c", "status"} <= set(spectra.columns)  # joined to its cases rows

    both = load(out, "spectra", columns=["amplitude"],
                filters=[("channel", "==", "W5.accel"), ("temperature_c", "==", 60)])
    assert sorted(both.columns) == ["amplitude", "case_id"]
    assert len(both) == len(spectra) // 4


def test_load_cases_and_errors(serial, tmp_path):
    cases = load(serial[0], "cases", columns=["temperature_c"])
    assert list(cases.columns) == ["case_id", "temperature_c"]
    assert sorted(cases.temperature_c) == TEMPERATURES
    with pytest.raises(InputError) as err:
        load(tmp_path, "metrics")
    assert err.value.problems[0][0] == "dir"


# ------------------------------------------------------------------- 8. CLI
@pytest.fixture
def work(tmp_path, monkeypatch):
    """An empty working directory, so a default ``results/`` would show up."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def assert_input_error(result, work, field, said=""):
    """Exit 2, a clean ``error: field: ...`` line, nothing written."""
    assert result.exit_code == 2, result.output + repr(result.exception)
    assert isinstance(result.exception, SystemExit), repr(result.exception)
    assert "Traceback" not in result.output
    lines = result.stderr.splitlines()
    assert lines and all(line.startswith("error: ") for line in lines), result.stderr
    named = [line for line in lines if line.startswith(f"error: {field}: ")]
    assert named and any(said in line for line in named), result.stderr
    assert list(work.iterdir()) == [], "files were written"


def test_more_than_1000_cases_needs_yes(work, monkeypatch):
    import rattle_sweep.sweep as sweep

    monkeypatch.setattr(sweep, "plan", lambda spec: pytest.fail("planned without --yes"))
    result = invoke("grid", "temperature=20:80:0.05", "clearance=10:60:1", "--gearbox", "pair",
                    "--out", work / "out", "--jobs", "1", *FAST)
    assert_input_error(result, work, "cases", "--yes")
    assert "61251" in result.stderr and str(CONFIRM_ABOVE) in result.stderr


@pytest.mark.parametrize("jobs", ["0", "-1"])
def test_jobs_below_one_is_rejected(work, jobs):
    result = invoke("temperature", "20,40", "--gearbox", "pair", "--out", work / "out",
                    "--jobs", jobs, *FAST)
    assert_input_error(result, work, "jobs", ">= 1")


@pytest.mark.parametrize("item", ["pressure=1:2:1", "temperature", "Temperature=20:40:20",
                                  "=20:40:20"])
def test_grid_with_an_unknown_axis_is_rejected(work, item):
    result = invoke("grid", item, "--gearbox", "pair", "--out", work / "out", *FAST)
    assert_input_error(result, work, "grid", "temperature, clearance, backlash, speed")


def test_grid_with_an_axis_twice_is_rejected(work):
    result = invoke("grid", "temperature=20", "temperature=40", "--gearbox", "pair",
                    "--out", work / "out", *FAST)
    assert_input_error(result, work, "grid", "given twice")


def test_grid_with_a_bad_range_names_the_axis(work):
    result = invoke("grid", "temperature=20:80:0", "--gearbox", "pair", "--out", work / "out")
    assert_input_error(result, work, "temperature", "step must be positive")


def test_axis_command_with_a_bad_range_names_the_axis(work):
    result = invoke("clearance", "60:10:5", "--gearbox", "pair", "--out", work / "out")
    assert_input_error(result, work, "clearance", "below start")


STUDY_HEAD = 'name = "s"\ngearbox = "pair"\n'


@pytest.mark.parametrize(("body", "field"), [
    ('colour = "red"\n[axes]\ntemperature_c = [40]\n', "colour"),
    ("[axes]\ntemperature_c = [40]\npressure_bar = [1]\n", "axes.pressure_bar"),
    ("[axes]\ntemperature_c = [40]\n[solver]\ndt = 2.0\n", "solver.dt"),
    ("[axes]\ntemperature_c = [40]\n[outputs]\nspectra = true\n", "outputs.spectra"),
])
def test_study_with_an_unknown_key_is_rejected_naming_it(work, body, field):
    study = work / "s.toml"
    study.write_text(STUDY_HEAD + body)
    result = invoke("study", study, "--out", work / "out", "--jobs", "1")
    assert result.exit_code == 2, result.output
    assert f"error: {field}: unknown" in result.stderr
    assert sorted(p.name for p in work.iterdir()) == ["s.toml"]


def test_study_override_with_an_unknown_key_is_rejected_naming_it(work):
    study = work / "s.toml"
    study.write_text('name = "s"\n[axes]\ntemperature_c = [40]\n'
                     '[gearbox]\nbase = "pair"\n[gearbox.excitation]\naccel = [1.0]\n')
    result = invoke("study", study, "--out", work / "out", "--jobs", "1")
    assert result.exit_code == 2, result.output
    assert "error: excitation.accel: unknown key" in result.stderr
    assert sorted(p.name for p in work.iterdir()) == ["s.toml"]


def test_study_with_a_bad_solver_value_is_rejected(work):
    study = work / "s.toml"
    study.write_text(STUDY_HEAD + "[axes]\ntemperature_c = [40]\n[solver]\ndt_us = 50.0\n")
    result = invoke("study", study, "--out", work / "out", "--jobs", "1")
    assert result.exit_code == 2, result.output
    assert "error: solver.dt_us: " in result.stderr
    assert sorted(p.name for p in work.iterdir()) == ["s.toml"]


def test_rejected_sweep_prints_nothing_on_stdout(work):
    result = invoke("temperature", "20,40", "--gearbox", "pair", "--out", work / "out",
                    "--jobs", "0", *FAST)
    assert result.exit_code == 2
    assert result.stdout == ""


VALID_STUDY = """\
name = "mini-study"
description = "two temperatures, the second engine order doubled"
[axes]
temperature_c = [40, 80]
[solver]
duration_s = 0.1
settle_s = 0.6
dt_us = 1.0
[outputs]
timeseries = true
[gearbox]
base = "pair"
[gearbox.excitation]
accel_rad_s2 = [7.2, 96.0, 14.4, 6.0, 3.0]
"""


def test_valid_study_runs_with_its_overrides(serial, work):
    study = work / "mini.toml"
    study.write_text(VALID_STUDY)
    out = work / "out"
    result = invoke("study", study, "--out", out, "--jobs", "1")
    assert result.exit_code == 0, result.output + repr(result.exception)
    assert not (work / "results").exists()
    table = tomllib.loads((out / "sweep.toml").read_text())
    assert table["name"] == "mini-study" and table["gearbox"] == "pair"
    assert table["gearbox_overrides"] == {"excitation": {"accel_rad_s2": [7.2, 96.0, 14.4, 6.0,
                                                                          3.0]}}
    assert table["solver"]["duration_s"] == 0.1
    cases = load(out, "cases")
    assert sorted(cases.temperature_c) == [40.0, 80.0] and (cases.status == "ok").all()
    for cid in cases.case_id:
        exc = read_metadata(out / "cases" / f"{cid}.parquet")["parameters"]["gearbox"][
            "excitation"]
        assert exc["accel_rad_s2"] == [7.2, 96.0, 14.4, 6.0, 3.0]
    # the override is part of the case: new ids, other numbers than the plain pair
    base = load(serial[0], "metrics", columns=["rr_max", "temperature_c"]).set_index(
        "temperature_c")
    mine = load(out, "metrics", columns=["rr_max", "temperature_c"]).set_index("temperature_c")
    assert not set(cases.case_id) & set(serial[1].case_ids)
    for t in (40.0, 80.0):
        assert mine.rr_max.loc[t] != base.rr_max.loc[t]
    # [outputs] timeseries = true: one row per stored sample of the window
    assert table["outputs"] == {"timeseries": True}
    series = load(out, "timeseries", columns=["time_s", "wheel", "h_drive_um", "rr"])
    assert sorted(series.columns) == ["case_id", "h_drive_um", "rr", "time_s", "wheel"]
    assert series.groupby("case_id").size().tolist() == [3750, 3750]  # 0.075 s at 20 µs
    assert set(series.wheel) == {"W5"} and series.time_s.between(0.6, 0.675).all()


def test_study_name_gives_the_default_out_dir(tmp_path):
    named = tmp_path / "anything.toml"
    named.write_text(VALID_STUDY)
    assert read_study(named).name == "mini-study"
    unnamed = tmp_path / "fig09-backlash.toml"
    unnamed.write_text(VALID_STUDY.replace('name = "mini-study"\n', ""))
    spec = read_study(unnamed)
    assert spec.name == "fig09-backlash"
    assert spec.gearbox == "pair" and spec.axes == {"temperature_c": [40.0, 80.0]}
    assert spec.solver == SOLVER
    assert spec.gearbox_overrides == {"excitation": {"accel_rad_s2": [7.2, 96.0, 14.4, 6.0,
                                                                      3.0]}}


def test_study_axes_accept_lists_and_range_strings(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text('gearbox = "pair"\n[axes]\ntemperature_c = "20:80:30"\n'
                     "backlash_um = [79, 150, 79.0]\nidle_rpm = 800\n")
    spec = read_study(study)
    assert spec.axes == {"temperature_c": [20.0, 50.0, 80.0], "backlash_um": [79.0, 150.0],
                         "idle_rpm": [800.0]}
    assert spec.count() == 6


def running_loky_workers():
    """Pids of this process's loky workers still running (zombies aside)."""
    return [pid for pid, fields in live_processes()
            if int(fields[1]) == os.getpid() and b"popen_loky_posix" in command_line(pid)]


def workers_left_after(timeout_s):
    """Wait up to ``timeout_s`` s for this process's loky workers to end; the pids left."""
    deadline = time.monotonic() + timeout_s
    while (left := running_loky_workers()) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


def test_release_workers_stops_the_idle_workers_and_a_next_sweep_starts_new_ones(tmp_path):

    from rattle_sweep.sweep import release_workers

    spec = SweepSpec("r", "pair", {"temperature_c": [30.0, 50.0]}, solver=SOLVER)
    assert execute(spec, tmp_path / "a", jobs=2).failed == []
    assert len(running_loky_workers()) >= 2  # the sweep's workers, idle
    release_workers()
    assert workers_left_after(60) == []  # killed: gone at once; the timeout only guards a hang
    release_workers()  # nothing left to stop: a no-op
    outcome = execute(spec, tmp_path / "b", jobs=2)
    assert outcome.failed == [] and outcome.computed == 2
    assert_same_results(tmp_path / "a", tmp_path / "b")


def test_the_cli_releases_its_workers_when_the_command_ends(tmp_path, monkeypatch):

    from rattle_sweep import cli

    monkeypatch.setattr(sys, "argv", ["rattle-sweep", "temperature", "30,50", "--gearbox",
                                      "pair", *FAST, "--jobs", "2", "--out", str(tmp_path / "o")])
    handler = signal.getsignal(signal.SIGTERM)
    try:
        with pytest.raises(SystemExit) as stop:
            cli.main()
    finally:
        signal.signal(signal.SIGTERM, handler)
    assert stop.value.code == 0
    assert workers_left_after(60) == []  # without the release they idle on for 300 s
    assert len(finished_cases(tmp_path / "o")) == 2
