"""Issue 23: the design studies, the casing input and the CLI as a hostile user tries them.

Each test failed on the code before its fix (the defect is named in its
docstring). Everything runs in-process on the ``pair`` (the casing tests on the
transaxle's table, resolved only), with the short window of the design tests;
a test that only needs a refusal makes sure no case was planned or run.
"""

import os
import signal
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from shared import invoke

from rattle_sweep import casing as casing_module
from rattle_sweep import design, readers, storage, sweep
from rattle_sweep.budget import estimate
from rattle_sweep.errors import InputError, Terminated
from rattle_sweep.gearbox import read_gearbox_table
from rattle_sweep.model import Solver, resolve_case, steps_for
from rattle_sweep.sampling import parse_param
from rattle_sweep.sweep import SweepSpec

FAST = ["--duration-s", "0.1", "--settle-s", "0.6", "--dt-us", "1", "--jobs", "1"]
SOLVER = Solver(duration_s=0.1, settle_s=0.6, dt_us=1.0)
# Excitation 60-80x the calibrated one: the pair's Newmark iteration fails at once.
FAILING = ["--gearbox", "pair", "--temperature-c", "80", "--dt-us", "20", "--duration-s", "0.1",
           "--jobs", "1"]


def one_line(result, field, said=""):
    """Exit 2 with one ``error: field: ...`` line (containing ``said``), no traceback."""
    assert result.exit_code == 2, result.output + repr(result.exception)
    assert isinstance(result.exception, SystemExit), repr(result.exception)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}: "), result.stderr
    assert said in lines[0], result.stderr
    return lines[0]


@pytest.fixture
def no_planning(monkeypatch):
    """Fail the test if any case is planned (a refusal must come before)."""
    def plan(spec):
        raise AssertionError("cases were planned before the refusal")

    monkeypatch.setattr(sweep, "plan", plan)


# ------------------------------------------------------------- exit codes of studies
def test_sample_exits_1_when_every_case_failed(tmp_path):
    """Was exit 0 (README: 1 when some case failed); the summary says how many and where."""
    out = tmp_path / "s"
    result = invoke("sample", 2, "--param", "excitation.scale~uniform(60,80)", *FAILING,
                    "--out", out)
    assert result.exit_code == 1, result.output
    assert f"2 of 2 cases failed: their rows in {out}/cases/" in result.stderr
    statuses = pd.read_parquet(out / "cases").status
    assert len(statuses) == 2 and (statuses != "ok").all()


def test_onset_exits_1_when_its_cases_failed(tmp_path):
    """Was exit 0 with every case of the search failed."""
    out = tmp_path / "o"
    result = invoke("onset", "excitation.scale", "60:80", "--coarse", "2", *FAILING,
                    "--out", out)
    assert result.exit_code == 1, result.output
    assert f"2 of 2 cases failed: their rows in {out}/cases/" in result.stderr


# ------------------------------------------------------------------- onset and lock
def test_onset_holds_the_folder_lock_across_its_rounds(tmp_path, monkeypatch):
    """Was released between bisection rounds: a second sweep could write in between."""
    out = tmp_path / "o"
    free_between_rounds = []
    real = design.execute

    def execute(*args, **kwargs):
        outcome = real(*args, **kwargs)
        try:  # what a second sweep does first
            storage.check_unlocked(out)
            free_between_rounds.append(True)
        except InputError:
            free_between_rounds.append(False)
        return outcome

    monkeypatch.setattr(design, "execute", execute)
    spec = SweepSpec("o", "pair", {}, solver=SOLVER)
    design.run_onset(spec, "temperature_c", 70.0, 80.0, 5.0, 2, ["W5"], out, jobs=1)
    assert len(free_between_rounds) >= 2 and not any(free_between_rounds)
    assert not (out / storage.LOCK_NAME).exists()  # released at the end


def test_onset_refuses_a_wheel_given_twice(no_planning):
    """``--wheel W5,W5`` was accepted without a word."""
    one_line(invoke("onset", "temperature", "20:80", "--gearbox", "pair", "--wheel", "W5,W5"),
             "wheel", "W5 given twice")


# -------------------------------------------------------------------------- planning
def test_a_huge_grid_is_refused_before_it_is_planned(no_planning):
    """With --yes, a 10^10-case grid was planned case by case (hours) before any limit."""
    one_line(invoke("grid", "temperature=1:100000:1", "speed=1:100000:1", "--gearbox", "pair",
                    "--yes"), "cases", "at most 100000")


def test_a_large_sample_needs_yes_like_a_sweep(no_planning):
    """A sample of 100000 cases was planned with no confirmation (a sweep needs --yes)."""
    one_line(invoke("sample", 5000, "--param", "excitation.scale~uniform(0.8,0.9)",
                    "--gearbox", "pair"), "cases", "--yes")


@pytest.mark.parametrize("verb", ["grid", "sample", "onset"])
@pytest.mark.parametrize("err,code,name", [(Terminated, 143, "SIGTERM"),
                                           (KeyboardInterrupt, 130, "SIGINT")])
def test_an_interrupt_while_planning_exits_with_a_line(tmp_path, monkeypatch, verb, err, code,
                                                       name):
    """A SIGTERM during planning exited 130 without a word (or ended in a traceback)."""
    def plan(spec):
        raise err()

    monkeypatch.setattr(sweep, "plan", plan)
    out = tmp_path / "o"
    args = {"grid": ["grid", "temperature=20,30"],
            "sample": ["sample", 2, "--param", "excitation.scale~uniform(0.8,0.9)"],
            "onset": ["onset", "temperature", "20:80"]}[verb]
    result = invoke(*args, "--gearbox", "pair", "--out", out)
    assert result.exit_code == code, result.output + repr(result.exception)
    assert result.stderr == (f"interrupted ({name}) while planning the cases: none was run, "
                             f"nothing was written to {out}\n")
    assert not out.exists()


def test_a_real_sigterm_while_planning(tmp_path, monkeypatch):
    """The signal itself, through the CLI's handler, while the planner runs."""
    from rattle_sweep import cli

    real = sweep.plan

    def plan(spec):
        os.kill(os.getpid(), signal.SIGTERM)
        return real(spec)

    monkeypatch.setattr(sweep, "plan", plan)
    previous = signal.signal(signal.SIGTERM, cli._terminate)
    try:
        result = invoke("temperature", "20,30", "--gearbox", "pair", "--out", tmp_path / "o")
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert result.exit_code == 143 and "while planning" in result.stderr, result.output


# ---------------------------------------------------------------- one design, one folder
def _sample_spec(param):
    spec = SweepSpec("pair-sample-sobol-0", "pair", {}, solver=SOLVER)
    return design.plan_sample(spec, [parse_param(param)], 2, "sobol", 0)[0]


def test_two_designs_never_share_a_default_folder(tmp_path, monkeypatch):
    """Both were results/pair-sample-sobol-0: its cases/ held the cases of two designs."""
    a = design.default_out(_sample_spec("excitation.scale~uniform(0.8,0.9)"))
    b = design.default_out(_sample_spec("excitation.scale~uniform(0.5,0.6)"))
    assert a != b and a.name.startswith("pair-sample-sobol-0-") and a.parent == Path("results")
    assert design.default_out(_sample_spec("excitation.scale~uniform(0.8,0.9)")) == a
    monkeypatch.chdir(tmp_path)
    for low, high in ((0.8, 0.9), (0.5, 0.6)):
        result = invoke("sample", 1, "--param", f"excitation.scale~uniform({low},{high})",
                        "--gearbox", "pair", *FAST)
        assert result.exit_code == 0, result.output
    folders = sorted((tmp_path / "results").iterdir())
    assert len(folders) == 2
    assert all(len(list((f / "cases").glob("*.parquet"))) == 1 for f in folders)


def test_a_run_into_a_folder_of_another_design_is_refused(tmp_path):
    """The second design's cases were added to the first's folder without a word."""
    out = tmp_path / "s"
    first = invoke("sample", 1, "--param", "excitation.scale~uniform(0.8,0.9)", "--gearbox",
                   "pair", *FAST, "--out", out)
    assert first.exit_code == 0, first.output
    second = invoke("sample", 1, "--param", "excitation.scale~uniform(0.5,0.6)", "--gearbox",
                    "pair", *FAST, "--out", out)
    line = one_line(second, "out", "holds another sample study")
    assert "design.params: ['excitation.scale~uniform(0.8,0.9)'] there" in line
    assert len(list((out / "cases").glob("*.parquet"))) == 1
    onset = invoke("onset", "temperature", "70:80", "--coarse", "2", "--gearbox", "pair", *FAST,
                   "--out", out)
    one_line(onset, "out", "design.kind: 'sample' there, 'onset' asked")
    again = invoke("sample", 1, "--param", "excitation.scale~uniform(0.8,0.9)", "--gearbox",
                   "pair", *FAST, "--out", out)  # the same design resumes
    assert again.exit_code == 0, again.output
    assert tomllib.loads((out / "sweep.toml").read_text())["design"]["kind"] == "sample"


# ---------------------------------------------------------------------- paths as files
@pytest.mark.parametrize("verb,name", [("sample", "sample"), ("sample", "figures"),
                                       ("onset", "onsets"), ("onset", "figures")])
def test_a_result_folder_that_is_a_file_is_one_line(tmp_path, verb, name, no_planning):
    """A traceback (FileExistsError) after every case had run; now refused before any."""
    out = tmp_path / "o"
    out.mkdir()
    (out / name).write_text("")
    args = {"sample": ["sample", 2, "--param", "excitation.scale~uniform(0.8,0.9)"],
            "onset": ["onset", "temperature", "70:80"]}[verb]
    one_line(invoke(*args, "--gearbox", "pair", "--plots", "--out", out), "out",
             f"{out / name} is a file; expected a folder")


def test_report_figures_that_is_a_file_is_one_line(tmp_path):
    out = tmp_path / "t"
    assert invoke("temperature", "20", "--gearbox", "pair", *FAST, "--out", out).exit_code == 0
    (out / "figures").write_text("")
    one_line(invoke("report", out, "--plots"), "out", f"{out / 'figures'} is a file")


# ------------------------------------------------------------------- overlapping axes
@pytest.mark.parametrize("args,first,second", [
    (["grid", "journals.*.clearance_um=10:60:50", "journals.W5.clearance_um=20:30:10"],
     "journals.*.clearance_um", "journals.W5.clearance_um"),
    (["grid", "clearance=10,20", "journals.W5.clearance_um=20,30"],
     "journal_clearance_um", "journals.W5.clearance_um"),
    (["grid", "speed=700,800", "excitation.idle_rpm=750"], "idle_rpm", "excitation.idle_rpm"),
    (["sample", 2, "--param", "journals.*.clearance_um~uniform(10,20)", "--param",
      "journals.W5.clearance_um~uniform(10,20)"],
     "journals.*.clearance_um", "journals.W5.clearance_um"),
    (["sample", 2, "--param", "journals.W?.clearance_um~uniform(10,20)", "--set",
      "journals.W5.clearance_um=15"], "journals.W5.clearance_um", "journals.W?.clearance_um"),
    (["onset", "journals.*.clearance_um", "10:20", "--set", "journals.W5.clearance_um=15"],
     "journals.W5.clearance_um", "journals.*.clearance_um"),
])
def test_overlapping_axes_are_refused_naming_both(args, first, second, no_planning):
    """The wildcard's values never reached W5, silently (2 cases where 4 were asked)."""
    one_line(invoke(*args, "--gearbox", "pair"), second,
             f"overlaps {first}: both set journals.W5.clearance_um"
             if "clearance" in second else f"overlaps {first}: both set excitation.idle_rpm")


# ------------------------------------------------------------------------- the library
def test_load_reads_each_table_of_a_sample_and_refuses_a_missing_one(tmp_path):
    """``load(dir, "sample")`` read the three files of sample/ as one table (4 rows, 2 NaN);
    a folder without it gave an empty frame while ``load(dir)`` raised."""
    out = tmp_path / "s"
    assert invoke("sample", 2, "--param", "excitation.scale~uniform(0.8,0.9)", "--gearbox",
                  "pair", *FAST, "--out", out).exit_code == 0
    cases = storage.load(out, "sample")
    assert len(cases) == 2 and set(cases.columns) >= {"case_id", "status", "excitation.scale"}
    probability = storage.load(out, "sample_probability")
    assert list(probability.wheel) == ["W5"] and (probability.cases == 2).all()
    assert set(storage.load(out, "sample_influence").param) == {"excitation.scale"}
    for dataset in ("onsets", "sample"):
        folder = tmp_path / f"none-{dataset}"
        (folder / "cases").mkdir(parents=True)
        with pytest.raises(InputError, match=f"holds no {dataset} table"):
            storage.load(out if dataset == "onsets" else folder, dataset)
    import rattle_sweep

    assert len(rattle_sweep.load(out, "sample")) == 2


# ----------------------------------------------------------------------------- casing
def _frf_table(tmp_path, value=0.5, rows=1401, name="frf.csv"):
    freq = np.linspace(0.0, 7000.0, rows)
    pd.DataFrame({"freq_hz": freq, "s.input.x.re": np.full(rows, value),
                  "s.input.x.im": np.zeros(rows)}).to_csv(tmp_path / name, index=False)
    table, _ = read_gearbox_table("transaxle")
    return {**table, "casing": {"kind": "frf", "file": str(tmp_path / name)}}


def test_an_frf_value_that_overflows_is_refused(tmp_path):
    """1.7e308 was accepted and the case reported ok with NaN casing spectra."""
    with pytest.raises(InputError, match=r"casing.file: .*'s.input.x.re' has \|value\| up to "
                       r"1.7e\+308; expected accelerances within \+-1e\+06"):
        resolve_case(_frf_table(tmp_path, value=1.7e308))


def test_a_non_finite_casing_response_is_not_ok():
    """Belt and braces: a response that overflows anyway is an error row, not ok."""
    class Bad:
        sensors = ("s",)

        def response(self, loads, dt):
            return np.full((4, 1), np.nan)

    from types import SimpleNamespace

    case = SimpleNamespace(gearbox=SimpleNamespace(casing=Bad()))
    raw = SimpleNamespace(store_dt_s=1e-4)
    orig = casing_module.bearing_loads
    casing_module.bearing_loads = lambda case, raw: np.zeros((4, 2))
    try:
        with pytest.raises(FloatingPointError, match="not finite"):
            casing_module.sensor_accelerations(case, raw)
    finally:
        casing_module.bearing_loads = orig


def test_frf_size_and_points_are_limited(tmp_path, monkeypatch):
    """A 40 MB FRF had no limit."""
    with pytest.raises(InputError, match=f"at most {readers.MAX_FRF_POINTS}"):
        resolve_case(_frf_table(tmp_path, rows=readers.MAX_FRF_POINTS + 1))
    monkeypatch.setattr(readers, "MAX_FRF_BYTES", 2**20)
    path = tmp_path / "big.csv"
    path.write_bytes(b"freq_hz,s.input.x.re,s.input.x.im\n" + b"0,0,0\n" * 200_000)
    table = {**read_gearbox_table("transaxle")[0], "casing": {"kind": "frf", "file": str(path)}}
    with pytest.raises(InputError, match="bytes; expected an FRF file of at most 1 MiB"):
        resolve_case(table)


def test_the_casing_is_in_the_memory_estimate(tmp_path):
    """Its cost was not in the estimate: a case's accelerance table at every FFT bin."""
    table = _frf_table(tmp_path)
    with_casing = resolve_case(table, solver=Solver(duration_s=10.0))
    without = resolve_case({k: v for k, v in table.items() if k != "casing"},
                           solver=Solver(duration_s=10.0))
    _, gib_with = estimate(with_casing)
    _, gib_without = estimate(without)
    casing = with_casing.gearbox.casing
    _, n_settle, n_window, block = steps_for(with_casing.solver, with_casing.idle_rpm)
    n_store = (n_settle + n_window) // block
    assert gib_with - gib_without == pytest.approx(
        (casing.nbytes() + casing.response_bytes(n_store)) / 2**30, rel=1e-9)
    # A (nf, ns, nk, 2) complex table at every FFT bin: 10.6 s stored, 1 sensor, 5 bearings
    # (10 load columns): 125 MiB.
    assert casing.response_bytes(n_store) == 16 * (n_store // 2 + 1) * (2 * 1 * 10 + 10 + 1)
    assert gib_with - gib_without > 0.05


def test_cases_of_one_frf_file_share_one_table(tmp_path, monkeypatch):
    """Each case read, parsed and held its own copy of the FRF (and hashed the file again)."""
    table = _frf_table(tmp_path, name="shared.csv")
    reads = []
    real = readers.read_frf
    monkeypatch.setattr(readers, "read_frf", lambda *a, **k: reads.append(a) or real(*a, **k))
    a = resolve_case(table, temperature_c=30.0)
    b = resolve_case(table, temperature_c=40.0)
    assert a.case_id != b.case_id
    assert a.gearbox.casing.frf is b.gearbox.casing.frf and len(reads) == 1
    assert not a.gearbox.casing.frf.flags.writeable


def _is_shared(case):
    """In a worker: whether the case's FRF table arrived as a memory map (sent once)."""
    import numpy as np

    return isinstance(case.gearbox.casing.frf, np.memmap)


def test_a_large_frf_reaches_the_workers_once_not_in_every_case(tmp_path):
    """joblib's loky backend (what a sweep runs on) dumps an array above 1 MB once per
    sweep and sends a memory map of it: with one table shared by every case (above), no
    case carries a copy. 20001 rows x 1 sensor x 5 bearings x 2 directions: 3.2 MB."""
    from joblib import Parallel, delayed

    table = _frf_table(tmp_path, rows=20001, name="large.csv")
    cases = [resolve_case(table, temperature_c=t) for t in (30.0, 40.0)]
    assert cases[0].gearbox.casing.frf.nbytes > 2**20
    shared = Parallel(n_jobs=2, backend="loky", batch_size=1)(delayed(_is_shared)(c)
                                                              for c in cases)
    assert shared == [True, True]


# ------------------------------------------------- found by tests/test_cli_property.py
@pytest.mark.parametrize("args,field,said", [
    (["report", "a" * 300], "path", "file name too long"),
    (["gearbox", "check", "b" * 300], "path", "file name too long"),
    (["temperature", "20", "--gearbox", "pair", "--out", "c" * 300], "path",
     "file name too long"),
    (["sample", 1, "--param", "excitation.scale~uniform(0,5e-324)", "--gearbox", "pair"],
     "param", "at least 1e-300 apart"),
    (["sample", 1, "--param", "excitation.scale~normal(1,1e-300)", "--gearbox", "pair"],
     "param", "standard deviation >= 1e-09"),
    (["onset", "excitation.scale", "-1e308:1e308", "--gearbox", "pair"], "range",
     "a finite width"),
    (["backlash", "-1.0:0:5e-324", "--gearbox", "pair"], "backlash", "gives inf values"),
    (["temperature", "-1e308:1e308:1", "--gearbox", "pair"], "temperature", "inf values"),
    (["onset", "temperature", "-30:-10", "--gearbox", "pair", "--wheel", "W9"], "wheel",
     "W9: not a wheel"),  # a span starting with '-' was "No such option: -3"
])
def test_what_the_property_test_found(args, field, said, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    one_line(invoke(*args), field, said)


def test_report_refuses_a_markdown_path_that_is_a_folder_and_a_huge_fmax(tmp_path):
    out = tmp_path / "t"
    assert invoke("temperature", "20", "--gearbox", "pair", *FAST, "--out", out).exit_code == 0
    (tmp_path / "md").mkdir()
    one_line(invoke("report", out, "--markdown", tmp_path / "md"), "markdown", "is a directory")
    one_line(invoke("report", out, "--plots", "--fmax-hz", "1e308"), "fmax-hz",
             "(0, 100000] Hz")


def test_modes_without_a_static_state_is_a_failed_case_not_a_traceback():
    """``modes --temperature-c 0 --backlash-um 1``: LinAlgError (SVD did not converge)."""
    result = invoke("modes", "--gearbox", "transaxle", "--temperature-c", "0",
                    "--backlash-um", "1")
    assert result.exit_code == 1 and isinstance(result.exception, SystemExit), result.output
    assert result.stderr.startswith("static_failed: no static equilibrium at t = 0")


@pytest.mark.parametrize("args,field", [
    (["sample", 5000, "--param", "excitation.scale~uniform(0.8,0.9)"], "cases"),
    (["onset", "temperature", "20:80", "--jobs", "0"], "jobs"),
    (["grid", "temperature=20,30", "--jobs", "0"], "jobs"),
])
def test_a_refusal_while_planning_prints_no_progress_bar(no_planning, args, field):
    """sample and onset opened their progress bar before planning: a refusal found then
    printed an empty bar on stdout beside its error line (grid waited for the plan)."""
    result = invoke(*args, "--gearbox", "pair")
    one_line(result, field)
    assert result.stdout == "", result.stdout
