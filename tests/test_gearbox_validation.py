"""Gearbox files: every kind of bad file is rejected with its dotted path (MODEL.md §1, §3).

Each bad file is a built-in (``pair`` or ``transaxle``) loaded with tomllib, changed
in one place, written back with tomli_w and checked with ``rattle-sweep gearbox
check FILE`` in-process. A rejection must exit with code 2, print one line per
problem on stderr (``error: <dotted.path>: <message>``), name the expected path,
and show no traceback. The same table through ``parse_gearbox`` must raise an
``InputError`` whose ``.problems`` hold the same paths.
"""

import copy
import importlib
import math
import tomllib
from importlib import resources

import pytest
import tomli_w
from typer.testing import CliRunner

from rattle_sweep.cli import app
from rattle_sweep.errors import InputError
from rattle_sweep.gearbox import parse_gearbox
from rattle_sweep.report import console as report_console

TABLE_1_HZ = ("173.33", "293.33", "386.67", "506.67", "466.67", "108.33")


def builtin(name):
    text = resources.files("rattle_sweep.gearboxes").joinpath(f"{name}.toml").read_text()
    return tomllib.loads(text)


PAIR = builtin("pair")
TRANSAXLE = builtin("transaxle")


@pytest.fixture
def runner(monkeypatch):
    # A wide console, so the geometry table never depends on the terminal running pytest.
    monkeypatch.setattr(report_console.console, "width", 200)
    return CliRunner()


def write(tmp_path, table, name="bad.toml"):
    path = tmp_path / name
    path.write_text(tomli_w.dumps(table))
    return path


def problem_paths(stderr):
    """The dotted path of each ``error: path: message`` line."""
    lines = stderr.splitlines()
    assert lines, "no error printed"
    for line in lines:
        assert line.startswith("error: "), f"not a one-line problem: {line!r}"
    return [line[len("error: "):].split(": ", 1)[0] for line in lines]


def assert_rejected(result, paths):
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit), result.exception
    assert "Traceback" not in result.output
    assert result.stdout == ""
    got = problem_paths(result.stderr)
    for path in paths:
        assert path in got, f"{path} not reported; got:\n{result.stderr}"
    for line in result.stderr.splitlines():
        message = line.split(": ", 2)[-1]
        assert message.strip(), f"empty message: {line!r}"
    return got


# ------------------------------------------------------------------- the bad files
def _set(path, value):
    """A change setting ``a.b.c = value`` (a key ``None`` value deletes it)."""
    keys = path.split(".")

    def change(t):
        node = t
        for k in keys[:-1]:
            node = node[k]
        if value is None:
            del node[keys[-1]]
        else:
            node[keys[-1]] = value

    return change


def _all(*changes):
    def change(t):
        for c in changes:
            c(t)

    return change


def _add(section, name, entry):
    def change(t):
        t.setdefault(section, {})[name] = copy.deepcopy(entry)

    return change


BEARING = {"shaft": "S2", "roller_length_mm": 12.0, "rollers": 16, "contact_angle_deg": 15.0}

# (id, base gearbox, change, dotted paths that must be reported)
BAD = [
    ("unknown-top-key", PAIR, _set("colour", "red"), ["colour"]),
    ("unknown-mesh-key", PAIR, _set("meshes.5th.colour", "red"), ["meshes.5th.colour"]),
    ("unknown-lubricant-key", PAIR, _set("lubricant.colour", "red"), ["lubricant.colour"]),
    ("unknown-model-key", PAIR, _set("model.colour", "red"), ["model.colour"]),
    ("bad-choice", PAIR, _set("model.far_flank", "all"), ["model.far_flank"]),
    ("string-for-number", PAIR, _set("meshes.5th.face_width_mm", "14"),
     ["meshes.5th.face_width_mm"]),
    ("bool-for-number", PAIR, _set("journals.W5.length_mm", True), ["journals.W5.length_mm"]),
    ("float-for-teeth", PAIR, _set("meshes.5th.teeth_driver", 35.0),
     ["meshes.5th.teeth_driver"]),
    ("missing-backlash", PAIR, _set("meshes.5th.backlash_um", None),
     ["meshes.5th.backlash_um"]),
    ("missing-journal-radius", PAIR, _set("journals.W5.radius_mm", None),
     ["journals.W5.radius_mm"]),
    ("missing-shaft-angle", PAIR, _set("shafts.S2.angle_deg", None), ["shafts.S2.angle_deg"]),
    ("missing-journal", PAIR, _set("journals.W5", None), ["journals.W5"]),
    ("missing-excitation", PAIR, _set("excitation", None), ["excitation"]),
    ("no-input-body", PAIR, _set("bodies.input", None), ["bodies"]),
    ("wheel-without-inertia", PAIR, _set("bodies.W5.inertia_kg_m2", None),
     ["bodies.W5.inertia_kg_m2"]),
    ("driver-not-a-body", PAIR, _set("meshes.5th.driver", "W9"), ["meshes.5th.driver"]),
    ("driven-not-a-body", PAIR, _set("meshes.5th.driven", "W9"), ["meshes.5th.driven"]),
    ("wheel-on-unknown-shaft", PAIR, _set("bodies.W5.shaft", "S9"), ["bodies.W5.shaft"]),
    ("journal-for-unknown-wheel", PAIR, _add("journals", "W9", PAIR["journals"]["W5"]),
     ["journals.W9"]),
    ("bearing-on-unknown-shaft", TRANSAXLE, _set("bearings.a.shaft", "S9"),
     ["bearings.a.shaft"]),
    ("bearing-on-fixed-shaft", PAIR, _add("bearings", "a", BEARING), ["bearings.a.shaft"]),
    ("wheel-driven-by-two-meshes", PAIR, _add("meshes", "5b", PAIR["meshes"]["5th"]),
     ["bodies.W5"]),
    ("wheel-driven-by-none", TRANSAXLE, _set("meshes.R", None), ["bodies.WR"]),
    ("wheel-drives-itself", TRANSAXLE, _set("meshes.R.driver", "WR"), ["meshes.R.driven"]),
    # W1 drives WR (reverse) and WR drives W1: a cycle not rooted at the input.
    ("driver-cycle", TRANSAXLE, _set("meshes.1st.driver", "WR"), ["meshes"]),
    ("same-axis", TRANSAXLE, _all(_set("bodies.WR.shaft", "S1"), _set("meshes.R.driver", "W2")),
     ["meshes.R.driven"]),
    ("face-width-zero", PAIR, _set("meshes.5th.face_width_mm", 0.0),
     ["meshes.5th.face_width_mm"]),
    ("negative-backlash", TRANSAXLE, _set("meshes.5th.backlash_um", -80.0),
     ["meshes.5th.backlash_um"]),
    ("negative-clearance", PAIR, _set("journals.W5.clearance_um", -35.0),
     ["journals.W5.clearance_um"]),
    ("zero-inertia", PAIR, _set("bodies.W5.inertia_kg_m2", 0.0), ["bodies.W5.inertia_kg_m2"]),
    ("negative-shaft-mass", TRANSAXLE, _set("shafts.S1.mass_kg", -5.0), ["shafts.S1.mass_kg"]),
    ("nan-face-width", PAIR, _set("meshes.5th.face_width_mm", math.nan),
     ["meshes.5th.face_width_mm"]),
    ("inf-backlash", PAIR, _set("meshes.5th.backlash_um", math.inf), ["meshes.5th.backlash_um"]),
    ("minus-inf-phase", PAIR, _set("meshes.5th.phase_um", -math.inf), ["meshes.5th.phase_um"]),
    ("nan-viscosity", PAIR, _set("lubricant.viscosities_pa_s", [math.nan, 0.0512]),
     ["lubricant.viscosities_pa_s[0]"]),
    ("inf-order-amplitude", PAIR, _set("excitation.accel_rad_s2", [7.2, math.inf, 14.4, 6, 3]),
     ["excitation.accel_rad_s2"]),
    ("backlash-above-half-pitch", PAIR, _set("meshes.5th.backlash_um", 3000.0),
     ["meshes.5th.backlash_um"]),
    # 13 teeth need x >= -0.195 (5/6 of z_min = 13.05); -0.4 cuts the roots away.
    ("undercut", TRANSAXLE, _all(_set("meshes.1st.profile_shift_driver", -0.4),
                                 _set("meshes.1st.profile_shift_driven", 0.4)),
     ["meshes.1st.profile_shift_driver"]),
    # h_a* = 1.5 (so 13 teeth need x_p >= 0.305 against undercut) with x_p = 0.31,
    # x_w = -0.31: the 48-tooth wheel's tip circle reaches past T1 (xi_s = -0.37 mm),
    # i.e. into the pinion below its base circle.
    ("tip-interference", TRANSAXLE, _all(_set("meshes.1st.addendum_coefficient", 1.5),
                                         _set("meshes.1st.profile_shift_driver", 0.31),
                                         _set("meshes.1st.profile_shift_driven", -0.31)),
     ["meshes.1st.addendum_coefficient"]),
    # Spur, stub teeth h_a* = 0.5: eps_alpha = 0.90 and eps_beta = 0.
    ("contact-ratio-spur-stub", PAIR, _all(_set("meshes.5th.helix_angle_deg", 0.0),
                                           _set("meshes.5th.addendum_coefficient", 0.5)),
     ["meshes.5th.face_width_mm"]),
    # Helical 25°, stub teeth on a 1 mm face: 0.776 + 0.078 = 0.854.
    ("contact-ratio-helical-narrow", PAIR, _all(_set("meshes.5th.face_width_mm", 1.0),
                                                _set("meshes.5th.addendum_coefficient", 0.5)),
     ["meshes.5th.face_width_mm"]),
    ("profile-shifts-not-summing-to-zero", PAIR, _set("meshes.5th.profile_shift_driver", 0.2),
     ["meshes.5th.profile_shift_driven"]),
    ("lateral-shaft-without-mass", TRANSAXLE, _set("shafts.S2.mass_kg", None),
     ["shafts.S2.mass_kg"]),
    ("lateral-shaft-without-bearings", TRANSAXLE, _all(_set("bearings.c", None),
                                                       _set("bearings.d", None)),
     ["shafts.S2"]),
    ("lateral-pair-shaft-without-bearings", PAIR, _all(_set("shafts.S2.kind", "lateral"),
                                                       _set("shafts.S2.mass_kg", 4.0)),
     ["shafts.S2"]),
    ("centre-distance-inconsistent", PAIR, _set("meshes.5th.centre_distance_mm", 66.0),
     ["meshes.5th.centre_distance_mm"]),
    ("module-inconsistent", TRANSAXLE, _set("meshes.R.normal_module_mm", 2.0),
     ["meshes.R.normal_module_mm"]),
    ("viscosity-rising-with-temperature", PAIR,
     _set("lubricant.viscosities_pa_s", [0.0512, 0.0951]), ["lubricant.viscosities_pa_s"]),
    ("repeated-temperature", PAIR, _set("lubricant.temperatures_c", [39.4, 39.4]),
     ["lubricant.temperatures_c"]),
    ("validity-range-out-of-order", PAIR, _all(_set("lubricant.min_temperature_c", 100.0),
                                               _set("lubricant.max_temperature_c", 50.0)),
     ["lubricant.min_temperature_c"]),
    ("lubricant-unknown-law", PAIR, _set("lubricant.law", "magic"), ["lubricant.law"]),
    ("excitation-lengths-mismatch", PAIR, _set("excitation.accel_rad_s2", [7.2, 48.0, 14.4, 6.0]),
     ["excitation.accel_rad_s2"]),
    ("excitation-phases-mismatch", TRANSAXLE, _set("excitation.phases_deg", [0.0, 90.0]),
     ["excitation.phases_deg"]),
    ("excitation-two-amplitude-forms", PAIR,
     _set("excitation.speed_fluctuation_rpm", [1.0, 2.0, 0.5, 0.2, 0.1]), ["excitation"]),
    ("excitation-zero-rpm", PAIR, _set("excitation.idle_rpm", 0.0), ["excitation.idle_rpm"]),
]


@pytest.mark.parametrize(("base", "change", "paths"), [b[1:] for b in BAD],
                         ids=[b[0] for b in BAD])
def test_bad_gearbox_file_rejected(tmp_path, runner, base, change, paths):
    table = copy.deepcopy(base)
    change(table)
    path = write(tmp_path, table)
    result = runner.invoke(app, ["gearbox", "check", str(path)])
    assert_rejected(result, paths)
    # The library says the same through its own API.
    with pytest.raises(InputError) as info:
        parse_gearbox(tomllib.loads(path.read_text()), tmp_path)
    api_paths = [p for p, _ in info.value.problems]
    assert all(p in api_paths for p in paths), api_paths
    assert str(info.value).splitlines() == [f"{p}: {m}" for p, m in info.value.problems]


CASCADE_REASON = ("one bad value is reported once, then again as its consequences: a rejected "
                  "mesh makes its wheel 'driven by 0 (none)', a rejected shaft makes every "
                  "wheel/mesh/journal/bearing on it 'not defined', a given-but-invalid "
                  "inertia or mass is also called 'required', a bad amplitude list adds "
                  "'give exactly one of'")
SINGLE_FAULTS = [
    pytest.param(name, base, change, paths, id=name)
    for name, base, change, paths in BAD
    if name in ("face-width-zero", "zero-inertia", "negative-shaft-mass", "inf-order-amplitude",
                "missing-shaft-angle")
]


@pytest.mark.parametrize(("name", "base", "change", "paths"), SINGLE_FAULTS)
def test_single_fault_reported_once(tmp_path, runner, name, base, change, paths):
    """One bad value, one line: follow-on messages blame things the user got right."""
    table = copy.deepcopy(base)
    change(table)
    result = runner.invoke(app, ["gearbox", "check", str(write(tmp_path, table))])
    assert problem_paths(result.stderr) == paths, result.stderr


def test_bad_file_count():
    assert len(BAD) >= 20


def test_messages_say_what_is_accepted(tmp_path, runner):
    table = copy.deepcopy(PAIR)
    table["meshes"]["5th"]["backlash_um"] = -80.0
    table["meshes"]["5th"]["teeth_driver"] = 35.5
    table["model"]["friction"] = "wet"
    result = runner.invoke(app, ["gearbox", "check", str(write(tmp_path, table))])
    assert_rejected(result, ["meshes.5th.backlash_um", "meshes.5th.teeth_driver",
                             "model.friction"])
    lines = {p: line for p, line in zip(problem_paths(result.stderr),
                                        result.stderr.splitlines(), strict=True)}
    assert "-80" in lines["meshes.5th.backlash_um"]
    assert "[1, 2000] um" in lines["meshes.5th.backlash_um"]
    assert "an integer in [5, 500]" in lines["meshes.5th.teeth_driver"]
    assert "'paper'" in lines["model.friction"] and "'signed'" in lines["model.friction"]


def test_several_problems_reported_at_once(tmp_path, runner):
    table = copy.deepcopy(TRANSAXLE)
    table["colour"] = "red"
    table["meshes"]["2nd"]["face_width_mm"] = 0.0
    table["meshes"]["4th"]["backlash_um"] = -1.0
    table["meshes"]["6th"]["teeth_driven"] = 29.0
    table["journals"]["W3"]["clearance_um"] = math.nan
    table["bearings"]["b"]["shaft"] = "S9"
    table["lubricant"]["viscosities_pa_s"] = [0.0512, 0.0951]
    table["excitation"]["accel_rad_s2"] = [60.0, 400.0]
    expected = ["colour", "meshes.2nd.face_width_mm", "meshes.4th.backlash_um",
                "meshes.6th.teeth_driven", "journals.W3.clearance_um", "bearings.b.shaft",
                "lubricant.viscosities_pa_s", "excitation.accel_rad_s2"]
    result = runner.invoke(app, ["gearbox", "check", str(write(tmp_path, table))])
    got = assert_rejected(result, expected)
    assert len(got) == len(set(got)) >= len(expected)


def test_not_toml(tmp_path, runner):
    path = tmp_path / "broken.toml"
    path.write_text('name = "x"\nname = "y"\n[meshes\n')
    result = runner.invoke(app, ["gearbox", "check", str(path)])
    assert_rejected(result, ["gearbox"])
    assert "not valid TOML" in result.stderr


def test_not_a_file(tmp_path, runner):
    result = runner.invoke(app, ["gearbox", "check", str(tmp_path / "nope.toml")])
    assert_rejected(result, ["gearbox"])
    assert "pair" in result.stderr and "transaxle" in result.stderr


def test_debug_shows_the_exception(tmp_path, runner):
    table = copy.deepcopy(PAIR)
    table["colour"] = "red"
    result = runner.invoke(app, ["gearbox", "check", "--debug", str(write(tmp_path, table))])
    assert isinstance(result.exception, InputError)
    assert result.exception.problems[0][0] == "colour"


# ---------------------------------------------------------------- the good ones
def test_check_pair(runner):
    result = runner.invoke(app, ["gearbox", "check", "pair"])
    assert result.exit_code == 0, result.output
    assert result.stderr == ""
    assert "5th" in result.stdout and "466.67" in result.stdout
    assert "800 rpm" in result.stdout


def test_check_transaxle(runner):
    result = runner.invoke(app, ["gearbox", "check", "transaxle"])
    assert result.exit_code == 0, result.output
    assert result.stderr == ""
    for hz in TABLE_1_HZ:
        assert hz in result.stdout, hz
    for mesh in ("1st", "2nd", "3rd", "4th", "5th", "6th", "R"):
        assert mesh in result.stdout
    assert "W1→WR" in result.stdout


def test_check_a_written_copy_of_a_builtin(tmp_path, runner):
    result = runner.invoke(app, ["gearbox", "check", str(write(tmp_path, TRANSAXLE, "t.toml")),
                                 "--idle-rpm", "900"])
    assert result.exit_code == 0, result.output
    assert "195.00" in result.stdout  # 13 teeth x 15 Hz


def test_check_prints_frequencies_on_a_narrow_terminal(monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")  # what shutil.get_terminal_size reports first
    importlib.reload(report_console)  # the console's width is fixed when the module is imported
    try:
        result = CliRunner().invoke(app, ["gearbox", "check", "transaxle"])
    finally:
        monkeypatch.undo()
        importlib.reload(report_console)
    assert result.exit_code == 0
    for hz in TABLE_1_HZ:
        assert hz in result.stdout, hz


def test_list(runner):
    result = runner.invoke(app, ["gearbox", "list"])
    assert result.exit_code == 0, result.output
    names = [line.split()[0] for line in result.stdout.splitlines() if line.strip()]
    assert names == ["pair", "transaxle"]


@pytest.mark.parametrize("name", ["pair", "transaxle"])
def test_show_builtin(runner, name):
    result = runner.invoke(app, ["gearbox", "show", name])
    assert result.exit_code == 0, result.output
    assert tomllib.loads(result.stdout) == builtin(name)
    on_disk = resources.files("rattle_sweep.gearboxes").joinpath(f"{name}.toml").read_text()
    assert result.stdout == on_disk  # comments (the assumptions) included


def test_show_unknown(runner):
    result = runner.invoke(app, ["gearbox", "show", "nosuch"])
    assert_rejected(result, ["name"])
    assert "pair" in result.stderr and "transaxle" in result.stderr
