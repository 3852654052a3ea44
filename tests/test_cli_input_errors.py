"""Bad input to ``rattle-sweep run``: exit 2, one line naming the field, nothing written.

Every case runs the command in-process (typer's CliRunner) with ``--out`` in a
temporary directory and a short ``--duration-s 0.1``, so a missing check would
show as a simulation being run (and files written) rather than a clean
rejection. Each rejection must exit with code 2, print ``error: <field>:
<message>`` lines on stderr naming the field and what is accepted, show no
traceback, and leave no output directory behind.
"""

import copy
import tomllib
from importlib import resources

import numpy as np
import pytest
import tomli_w
from typer.testing import CliRunner

from rattle_sweep.cli import app
from rattle_sweep.errors import InputError
from rattle_sweep.model import resolve_case

PAIR = tomllib.loads(resources.files("rattle_sweep.gearboxes").joinpath("pair.toml")
                     .read_text())


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A clean working directory (so a default ``results/`` would show up too)."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def run(work, *args):
    out = work / "out"
    result = CliRunner().invoke(app, ["run", "--out", str(out), "--duration-s", "0.1", *args])
    return result, out


def assert_rejected(result, out, work, field, accepted, before=()):
    """Exit 2, every stderr line one problem, ``field`` named with ``accepted``; no files."""
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit), repr(result.exception)
    assert "Traceback" not in result.output
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert lines and all(line.startswith("error: ") for line in lines), result.stderr
    named = [line for line in lines if line.startswith(f"error: {field}: ")]
    assert named, f"{field} not named:\n{result.stderr}"
    assert any(accepted in line for line in named), f"{accepted!r} not said:\n{result.stderr}"
    assert not out.exists(), "the output directory was created"
    assert not (work / "results").exists()
    assert sorted(p.name for p in work.iterdir()) == sorted(before)


# ------------------------------------------------------------------- bad options
BAD_OPTIONS = [
    (["--journal-clearance-um", "-5"], "journal_clearance_um", "[1, 2000] um"),
    (["--journal-clearance-um", "0"], "journal_clearance_um", "[1, 2000] um"),
    (["--journal-clearance-um", "nan"], "journal_clearance_um", "finite"),
    (["--backlash-um", "-79"], "backlash_um", "[1, 2000] um"),
    (["--backlash-um", "0"], "backlash_um", "[1, 2000] um"),
    (["--temperature-c", "200"], "temperature_c", "[-40, 150]"),
    (["--temperature-c", "-60"], "temperature_c", "[-40, 150]"),
    (["--temperature-c", "nan"], "temperature_c", "finite"),
    (["--temperature-c", "inf"], "temperature_c", "finite"),
    (["--viscosity-pa-s", "0"], "viscosity_pa_s", "[0.0001, 1000] Pa s"),
    (["--idle-rpm", "-800"], "idle_rpm", "[100, 10000] rpm"),
    (["--dt-us", "50"], "dt_us", "[0.01, 20]"),
    (["--dt-us", "0"], "dt_us", "[0.01, 20]"),
    (["--dt-us", "nan"], "dt_us", "[0.01, 20]"),
    (["--settle-s", "0.1"], "settle_s", "0.6 to 60 s"),
    (["--duration-s", "0.001"], "duration_s", "0.05 to 600 s"),
    (["--journal", "W9", "--journal-clearance-um", "20"], "journal", "'W5'"),
    (["--mesh", "9th", "--backlash-um", "100"], "mesh", "'5th'"),
    (["--gearbox", "transaxle", "--journal", "W5x", "--journal-clearance-um", "20"], "journal",
     "'WR'"),
    (["--gearbox", "nosuch"], "gearbox", "pair, transaxle"),
]


@pytest.mark.parametrize(("args", "field", "accepted"), BAD_OPTIONS,
                         ids=[" ".join(a) for a, _, _ in BAD_OPTIONS])
def test_bad_option(work, args, field, accepted):
    if "--gearbox" not in args:
        args = ["--gearbox", "pair", *args]
    result, out = run(work, *args)
    assert_rejected(result, out, work, field, accepted)


def test_solver_problems_reported_together(work):
    result, out = run(work, "--gearbox", "pair", "--dt-us", "50", "--settle-s", "0.1")
    assert_rejected(result, out, work, "dt_us", "[0.01, 20]")
    assert_rejected(result, out, work, "settle_s", "0.6 to 60 s")


def test_out_is_a_file(work):
    (work / "taken").write_text("keep me\n")
    result = CliRunner().invoke(app, ["run", "--gearbox", "pair", "--duration-s", "0.1",
                                      "--out", str(work / "taken" / "sub")])
    assert_rejected(result, work / "taken" / "sub", work, "out", "expected a directory",
                    before=["taken"])
    assert (work / "taken").read_text() == "keep me\n"


@pytest.mark.parametrize(("option", "field"), [("journal", "journal"), ("mesh", "mesh")])
def test_unknown_name_without_a_value_is_rejected(option, field):
    with pytest.raises(InputError) as info:
        resolve_case("pair", **{option: "nosuch"})
    assert info.value.problems[0][0] == field


# ------------------------------------------------------------- bad gearbox files
def write_gearbox(work, table, name="gb.toml"):
    path = work / name
    path.write_text(tomli_w.dumps(table))
    return path


def test_gearbox_with_unknown_key(work):
    table = copy.deepcopy(PAIR)
    table["meshes"]["5th"]["colour"] = "red"
    path = write_gearbox(work, table)
    result, out = run(work, "--gearbox", str(path))
    assert_rejected(result, out, work, "meshes.5th.colour", "accepted keys", before=[path.name])


def test_gearbox_not_toml(work):
    path = work / "gb.toml"
    path.write_text("[meshes.5th\nteeth = 3\n")
    result, out = run(work, "--gearbox", str(path))
    assert_rejected(result, out, work, "gearbox", "not valid TOML", before=[path.name])


def measured(file, **extra):
    table = copy.deepcopy(PAIR)
    table["excitation"] = {"kind": "measured", "file": file, **extra}
    return table


def test_missing_excitation_file(work):
    path = write_gearbox(work, measured("nope.csv"))
    result, out = run(work, "--gearbox", str(path))
    assert_rejected(result, out, work, "excitation.file", "time_s", before=[path.name])
    assert "no such file" in result.stderr
    assert str(work / "nope.csv") in result.stderr  # resolved next to the gearbox file


def test_excitation_file_key_missing(work):
    table = measured("x.csv")
    del table["excitation"]["file"]
    path = write_gearbox(work, table)
    result, out = run(work, "--gearbox", str(path))
    assert_rejected(result, out, work, "excitation.file", "a string", before=[path.name])


def _rows(t, v, column="speed_rpm"):
    return f"time_s,{column}\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(t, v, strict=True))


T = np.linspace(0.0, 0.6, 200).tolist()  # four engine cycles at 800 rpm
V = (800.0 + 20.0 * np.sin(2 * np.pi * 26.67 * np.array(T))).tolist()
BAD_RECORDS = {
    "wrong-columns": ("rec.csv", "t,rpm\n0,800\n0.1,801\n", "expected time_s"),
    "two-signal-columns": ("rec.csv", "time_s,speed_rpm,speed_rad_s\n0,800,83\n",
                           "exactly one of"),
    "non-numeric": ("rec.csv", _rows(T, V[:100] + ["fast"] + V[101:]), "non-numeric"),
    "too-few-samples": ("rec.csv", _rows(T[:5], V[:5]), "at least 16"),
    "time-not-increasing": ("rec.csv", _rows(T[::-1], V), "increase strictly"),
    "nan-sample": ("rec.csv", _rows(T, V[:50] + [float("nan")] + V[51:]), "NaN or infinite"),
    "shorter-than-a-cycle": ("rec.csv", _rows(T[:40], V[:40]), "shorter than one engine cycle"),
    "empty": ("rec.csv", "", "unreadable"),
    "garbage-parquet": ("rec.parquet", "this is not parquet\n", "unreadable"),
    "negative-mean-speed": ("rec.csv", _rows(T, [-v for v in V]), "positive"),
}


@pytest.mark.parametrize("kind", list(BAD_RECORDS))
def test_malformed_excitation_record(work, kind):
    name, text, accepted = BAD_RECORDS[kind]
    (work / name).write_text(text)
    path = write_gearbox(work, measured(name))
    result, out = run(work, "--gearbox", str(path))
    assert_rejected(result, out, work, "excitation.file", accepted, before=[name, path.name])
    assert len(result.stderr.splitlines()) == 1


def test_acceleration_record_needs_idle_rpm(work):
    (work / "rec.csv").write_text(_rows(T, [50.0 * float(np.sin(i)) for i in range(200)],
                                        "accel_rad_s2"))
    path = write_gearbox(work, measured("rec.csv"))
    result, out = run(work, "--gearbox", str(path))
    assert_rejected(result, out, work, "excitation.idle_rpm", "rpm",
                    before=["rec.csv", path.name])


def test_speed_record_cannot_take_idle_rpm(work):
    (work / "rec.csv").write_text(_rows(T, V))
    path = write_gearbox(work, measured("rec.csv"))
    result, out = run(work, "--gearbox", str(path), "--idle-rpm", "900")
    assert_rejected(result, out, work, "idle_rpm", "one idle speed",
                    before=["rec.csv", path.name])
