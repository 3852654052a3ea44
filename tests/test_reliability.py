"""Faults a sweep must survive: a worker that dies, Ctrl-C, a second sweep, failing cases.

Every sweep runs the 1-DOF ``pair`` with a short window (``--duration-s 0.1
--dt-us 2``, about 0.2 s a case). Faults come from outside the code under
test: a signal to the CLI process, the directory lock held by the test, and
the test-only hook ``RATTLE_SWEEP_TEST_KILL_CASE`` that makes the process
starting a given case SIGKILL itself (:func:`rattle_sweep.worker._test_kill_hook`).
Results are compared with one uninterrupted run, in every column but ``wall_s``.
"""

import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from procs import live_processes
from shared import invoke

from rattle_sweep import worker
from rattle_sweep.errors import InputError
from rattle_sweep.model import Solver
from rattle_sweep.ranges import parse_range
from rattle_sweep.storage import LOCK_NAME, check_unlocked, finished_cases, locked, prepare_dir
from rattle_sweep.sweep import RETRIES, SweepSpec, execute, prepare
from rattle_sweep.worker import TEST_KILL_ENV, _test_kill_hook

CLI = Path(sys.executable).with_name("rattle-sweep")
FAST = ["--gearbox", "pair", "--duration-s", "0.1", "--dt-us", "2"]
SOLVER = Solver(duration_s=0.1, dt_us=2.0)  # what FAST resolves to
LONG = "20:48:4"  # 8 cases: long enough to interrupt part-way
SHORT = "20:44:8"  # 4 of them
FEW = "20:44:12"  # 3 of them
DATASETS = ("cases", "metrics", "shafts", "spectra")
KEYS = {"cases": ["case_id"], "metrics": ["case_id", "wheel"], "shafts": ["case_id"],
        "spectra": ["case_id", "channel", "freq_hz"]}
TIMEOUT_S = 180  # a whole CLI sweep on a slow 2-core machine, never reached normally


def spec(values=LONG):
    """The spec ``rattle-sweep temperature VALUES`` + FAST builds."""
    return SweepSpec(name="pair-temperature", gearbox="pair", solver=SOLVER,
                     axes={"temperature_c": parse_range(values, "temperature")})


def sweep_cmd(out, values=LONG, *extra):
    return [str(CLI), "temperature", values, *FAST, "--out", str(out), *extra]


def read(out, name, ids=None):
    frame = pd.read_parquet(Path(out) / name)
    if ids is not None:
        frame = frame[frame.case_id.isin(ids)]
    return frame.sort_values(KEYS[name], kind="stable").reset_index(drop=True)


def assert_equal_cases(out, ref, ids):
    """The cases ``ids`` are equal in ``out`` and ``ref``, in every column but ``wall_s``."""
    for name in DATASETS:
        a, b = read(out, name, ids), read(ref, name, ids)
        if name == "cases":
            assert len(a) == len(ids)
            a, b = a.drop(columns="wall_s"), b.drop(columns="wall_s")
        pd.testing.assert_frame_equal(a, b, check_exact=True, obj=name)


def assert_same_results(out, ref, ids):
    """``out`` holds exactly the cases ``ids``, equal to those of ``ref``."""
    assert set(finished_cases(out)) == set(ids)
    assert_equal_cases(out, ref, ids)


def assert_clean(out):
    """Every result file reads; no temp file and no lock are left behind."""
    files = [p for p in Path(out).rglob("*") if p.is_file()]
    assert not [p for p in files if p.suffix == ".tmp"], "a partial file was left"
    assert not (Path(out) / LOCK_NAME).exists(), "the lock was not released"
    for path in files:
        if path.suffix == ".parquet":
            pq.read_table(path)
    tomllib.loads((Path(out) / "sweep.toml").read_text())


def wait_for_a_case(proc, out, timeout_s=TIMEOUT_S):
    """Block until the sweep ``proc`` has written its first ``cases/`` file."""
    deadline = time.monotonic() + timeout_s
    while not list((Path(out) / "cases").glob("*.parquet")):
        assert proc.poll() is None, f"the sweep ended before any case: {proc.communicate()}"
        assert time.monotonic() < deadline, "no case finished in time"
        time.sleep(0.005)


def live_processes_in_session(sid):
    """Pids of processes (zombies aside) in session ``sid``: the sweep and its workers."""
    return [pid for pid, fields in live_processes() if int(fields[3]) == sid]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The LONG sweep, uninterrupted: ``(out, {temperature_c: case_id})``.

    With two loky workers, which later in-process sweeps with ``--jobs 2`` reuse.
    """
    out = tmp_path_factory.mktemp("reference") / "out"
    outcome = execute(spec(), out, jobs=2)
    assert outcome.failed == [] and outcome.computed == 8
    ids = read(out, "cases").set_index("temperature_c").case_id.to_dict()
    return out, ids


def ids_of(reference, values):
    return [reference[1][t] for t in parse_range(values, "temperature")]


# ------------------------------------------------------------- worker death
def sweep_killing(case_id, out, values, *options, **env):
    """The sweep CLI in a subprocess (in ``out``'s parent) whose workers kill themselves
    on ``case_id``; it must exit 1 (a case not ok)."""
    env = {**os.environ, TEST_KILL_ENV: case_id, **env}
    proc = subprocess.run(sweep_cmd(out, values, *options), capture_output=True, text=True,
                          env=env, cwd=out.parent, timeout=TIMEOUT_S)
    assert proc.returncode == 1, proc.stderr[-3000:]
    return proc


def test_a_worker_that_dies_costs_only_its_case(reference, tmp_path):
    """44 °C kills its worker every time; the other cases never notice."""
    ref, ids = reference
    out = tmp_path / "out"
    proc = sweep_killing(ids[44.0], out, SHORT, "--jobs", "2")
    assert "Traceback" not in proc.stderr
    assert "4 cases (4 computed, 0 already done, 1 not ok)" in proc.stdout
    assert "worker_died" in proc.stdout

    cases = read(out, "cases").set_index("temperature_c")
    dead = cases.loc[44.0]
    assert dead.status == "worker_died"
    assert dead.message.startswith("the worker process died running this case")
    assert f"retried {RETRIES} times, alone" in dead.message
    assert math.isnan(dead.fail_time_s) and dead.wall_s > 0
    for name in ("metrics", "shafts", "spectra"):
        assert not (out / name / f"{dead.case_id}.parquet").exists()
    assert (cases.drop(index=44.0).status == "ok").all()
    survivors = [cid for cid in ids_of(reference, SHORT) if cid != dead.case_id]
    assert_equal_cases(out, ref, survivors)  # those in flight with it were rerun alone
    assert_clean(out)

    # The failed row stays on a rerun; --retry-failed computes it, now unharmed.
    result = invoke("temperature", SHORT, *FAST, "--out", out, "--jobs", "1", "--retry-failed")
    assert result.exit_code == 0, result.output
    assert "4 cases (1 computed, 3 already done, 0 not ok)" in result.stdout
    assert_same_results(out, ref, ids_of(reference, SHORT))


def test_with_one_job_a_worker_that_dies_costs_only_its_case(reference, tmp_path):
    """--jobs 1 runs its cases in one worker process, not in the sweep's own."""
    ref, ids = reference
    out = tmp_path / "out"
    proc = sweep_killing(ids[32.0], out, FEW, "--jobs", "1")
    assert "Traceback" not in proc.stderr
    assert "3 cases (3 computed, 0 already done, 1 not ok)" in proc.stdout
    cases = read(out, "cases").set_index("temperature_c")
    assert cases.loc[32.0].status == "worker_died"
    assert_equal_cases(out, ref, [cid for cid in ids_of(reference, FEW) if cid != ids[32.0]])
    assert_clean(out)


def test_a_dask_worker_that_dies_costs_only_its_case(reference, tmp_path):
    """Dask reschedules the case, then gives up on it: a row, and the sweep goes on."""
    ref, ids = reference
    out = tmp_path / "out"
    # Give up after two deaths (by default four), and one task per worker so that no
    # other case sits queued on the worker that dies.
    proc = sweep_killing(ids[44.0], out, FEW, "--dask-local", "2",
                         DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="1",
                         DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION="1.0")
    assert "3 cases (3 computed, 0 already done, 1 not ok)" in proc.stdout
    cases = read(out, "cases").set_index("temperature_c")
    assert cases.loc[44.0].status == "worker_died"
    assert "Dask gave up on this case: 2 workers died" in cases.loc[44.0].message
    assert_equal_cases(out, ref, [cid for cid in ids_of(reference, FEW) if cid != ids[44.0]])
    assert_clean(out)


def test_the_kill_hook_only_fires_for_its_case(monkeypatch):
    kills = []  # os.kill stubbed out: record what the hook would send, to which pid
    monkeypatch.setattr(worker.os, "kill", lambda pid, sig: kills.append((pid, sig)))
    monkeypatch.delenv(TEST_KILL_ENV, raising=False)
    _test_kill_hook("abc")  # unset: nothing
    assert kills == []
    monkeypatch.setenv(TEST_KILL_ENV, "other,abcd")
    _test_kill_hook("abc")  # not named (a prefix is not a match)
    _test_kill_hook("abcde")  # nor is a longer id
    _test_kill_hook("")
    assert kills == []
    _test_kill_hook("abcd")  # named: SIGKILL to this very process
    _test_kill_hook("other")  # any of the listed ids
    assert kills == [(os.getpid(), signal.SIGKILL)] * 2


# ------------------------------------------------------------- interruption
def interrupted_sweep(out, signum, while_running=lambda proc: None):
    """A LONG 2-job sweep into ``out`` sent ``signum`` once its first case is written.

    ``while_running(proc)`` runs just before the signal. Returns ``(proc, stdout,
    stderr)``; the whole session is killed if the sweep does not end by itself.
    """
    proc = subprocess.Popen(sweep_cmd(out, LONG, "--jobs", "2"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=out.parent,
                            start_new_session=True)
    try:
        wait_for_a_case(proc, out)
        while_running(proc)
        proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=TIMEOUT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc, stdout, stderr


def test_ctrl_c_stops_promptly_keeps_finished_cases_and_resumes(reference, tmp_path):
    ref, ids = reference
    out = tmp_path / "out"

    def held(proc):
        with pytest.raises(InputError, match=rf"\(pid {proc.pid}\)"):
            check_unlocked(out)  # the running sweep holds the directory

    # SIGINT to the sweep only; its workers are its business.
    proc, stdout, stderr = interrupted_sweep(out, signal.SIGINT, while_running=held)
    # Promptly: before the remaining cases finished (counted below), not within a time.
    assert proc.returncode == 130, stderr[-3000:]
    assert "Traceback" not in stderr
    assert "rerun the same command to resume" in stderr
    deadline = time.monotonic() + 30  # killed workers may take a moment to be reaped
    while live_processes_in_session(proc.pid):
        assert time.monotonic() < deadline, "worker processes outlived the sweep"
        time.sleep(0.05)

    done = finished_cases(out)
    assert 1 <= len(done) < 8, "the interrupt did not land part-way"
    assert set(done.values()) == {"ok"}
    assert_clean(out)
    assert f"interrupted (SIGINT): {len(done)} cases finished" in stderr

    result = invoke("temperature", LONG, *FAST, "--out", out, "--jobs", "2")
    assert result.exit_code == 0, result.output
    assert (f"8 cases ({8 - len(done)} computed, {len(done)} already done, 0 not ok)"
            in result.stdout)
    assert_same_results(out, ref, list(ids.values()))
    assert_clean(out)


def test_sigterm_stops_like_ctrl_c_and_releases_everything(reference, tmp_path):
    """A batch scheduler's (or ``timeout``'s) SIGTERM: exit 143, workers gone, lock gone."""
    ref, ids = reference
    out = tmp_path / "out"
    proc, stdout, stderr = interrupted_sweep(out, signal.SIGTERM)  # to the sweep only
    assert proc.returncode == 143, stderr[-3000:]
    assert "Traceback" not in stderr
    assert "interrupted (SIGTERM)" in stderr and "rerun the same command to resume" in stderr
    wait_until_gone(proc.pid)
    done = finished_cases(out)
    assert 1 <= len(done) < 8 and set(done.values()) == {"ok"}
    assert_clean(out)
    assert "not run" in stdout  # the summary does not count them as failed
    assert_equal_cases(out, ref, list(done))


def test_workers_exit_when_their_parent_is_killed(reference, tmp_path):
    """SIGKILL of the sweep alone (no cleanup can run): its loky workers notice and exit."""
    out = tmp_path / "out"
    proc = subprocess.Popen(sweep_cmd(out, LONG, "--jobs", "2"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, cwd=tmp_path, start_new_session=True)
    try:
        wait_for_a_case(proc, out)
        others = set(live_processes_in_session(proc.pid)) - {proc.pid}
        assert others, "no worker process to orphan"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        wait_until_gone(proc.pid)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert check_unlocked(out) is None  # the kernel dropped the lock with its owner


def wait_until_gone(sid, hang_s=60):
    """Block until no process of session ``sid`` is alive (``hang_s``: only a hang guard)."""
    deadline = time.monotonic() + hang_s
    while live_processes_in_session(sid):
        assert time.monotonic() < deadline, (
            f"processes outlived the sweep: {live_processes_in_session(sid)}")
        time.sleep(0.05)


# -------------------------------------------------------------- concurrency
def test_a_directory_in_use_is_refused_before_anything_is_written(reference, tmp_path):
    out = prepare_dir(tmp_path / "out")
    with locked(out):
        before = sorted(p.relative_to(out) for p in out.rglob("*"))
        result = invoke("temperature", "20,40", *FAST, "--out", out, "--jobs", "1")
        assert result.exit_code == 2, result.output
        assert result.stderr == (f"error: out: {out} is in use by another sweep (pid "
                                 f"{os.getpid()}); wait for it or choose another --out\n")
        assert "Traceback" not in result.output
        assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
        with pytest.raises(InputError, match="in use by another sweep"):
            prepare(spec("20,40"), out_dir=out)  # the early check, before any progress bar
        with pytest.raises(InputError, match="in use by another sweep"):
            execute(spec("20,40"), out, jobs=1)
        assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
    result = invoke("temperature", "20,40", *FAST, "--out", out, "--jobs", "1")
    assert result.exit_code == 0, result.output
    assert_same_results(out, reference[0], ids_of(reference, "20,40"))
    assert_clean(out)


def test_two_sweeps_into_one_directory(reference, tmp_path):
    """The second sweep is refused, naming the first; the first finishes unharmed."""
    ref, ids = reference
    out = tmp_path / "out"
    first = subprocess.Popen(sweep_cmd(out, FEW, "--jobs", "1"), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                             start_new_session=True)
    try:
        wait_for_a_case(first, out)
        os.killpg(first.pid, signal.SIGSTOP)  # hold it mid-sweep, lock and all
        try:
            second = subprocess.run([str(CLI), "clearance", "30,40", *FAST, "--out", str(out),
                                     "--jobs", "1"], capture_output=True, text=True,
                                    cwd=tmp_path, timeout=TIMEOUT_S)
        finally:
            os.killpg(first.pid, signal.SIGCONT)
        stdout, stderr = first.communicate(timeout=TIMEOUT_S)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
            first.wait()
    assert second.returncode == 2, second.stderr
    assert second.stderr == (f"error: out: {out} is in use by another sweep (pid {first.pid}); "
                             "wait for it or choose another --out\n")
    assert "cases (" not in second.stdout  # no summary: nothing ran
    assert first.returncode == 0, stderr[-3000:]
    assert tomllib.loads((out / "sweep.toml").read_text())["name"] == "pair-temperature"
    assert_same_results(out, ref, ids_of(reference, FEW))
    assert_clean(out)


def test_a_stale_lock_file_does_not_block(reference, tmp_path):
    """What a SIGKILLed sweep leaves: the file, with a dead pid, but no lock."""
    out = tmp_path / "out"
    shutil.copytree(reference[0], out)
    (out / LOCK_NAME).write_text("999999999\n")
    outcome = execute(spec(), out, jobs=1)
    assert outcome.computed == 0 and outcome.skipped == 8
    assert_clean(out)


# ------------------------------------------------------ numerical failures
FAILING_STUDY = """\
name = "pair-fails-hot"
description = "three Newmark iterations to 1e-12: enough at 20 and 40 °C, not at 120 °C"
gearbox = "pair"
[axes]
temperature_c = [20, 120, 40]
[solver]
duration_s = 0.1
dt_us = 2.0
max_iterations = 3
tolerance = 1e-12
"""


def test_failing_cases_are_rows_and_every_other_case_finishes(tmp_path):
    study = tmp_path / "fails.toml"
    study.write_text(FAILING_STUDY)
    out = tmp_path / "out"
    result = invoke("study", study, "--out", out, "--jobs", "2")
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    assert "3 cases (3 computed, 0 already done, 1 not ok)" in result.stdout
    cases = read(out, "cases").set_index("temperature_c")
    assert list(cases.status.sort_index()) == ["ok", "ok", "no_convergence"]
    bad = cases.loc[120.0]
    assert "did not converge in 3 iterations" in bad.message
    assert 0.0 < bad.fail_time_s < 0.7 and bad.fail_where == "step"
    assert f"no_convergence {bad.case_id}: {bad.message}" in " ".join(result.stdout.split())
    metrics = read(out, "metrics")
    assert set(metrics.case_id) == set(cases.case_id[cases.status == "ok"])
    assert_clean(out)


def test_ctrl_c_between_cases_stops_the_workers(tmp_path):
    """KeyboardInterrupt raised while the parent writes or reports, not inside joblib.

    Last in the file: it kills the worker pool the earlier tests share.
    """
    out = tmp_path / "out"

    def ctrl_c(done, total, result):
        raise KeyboardInterrupt

    outcome = execute(spec("20:32:4"), out, jobs=2, progress=ctrl_c)
    assert outcome.interrupted and outcome.computed == 1
    assert len(finished_cases(out)) == 1
    assert_clean(out)
