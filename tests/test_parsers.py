"""The library's parsers say what the CLI says: one ``error: <field>: <message>`` line.

Each bad text is given to its parser (rattle_sweep.parsers) and, the same text,
to the CLI in-process; the CLI's stderr must be exactly the parser's problem as
one line, with exit code 2 and no folder. No case runs: every text fails before
planning.
"""

import pytest
from shared import invoke

from rattle_sweep.errors import InputError
from rattle_sweep.parsers import (
    parse_axes,
    parse_fixed,
    parse_params,
    parse_range,
    parse_span,
    parse_wheels,
)
from rattle_sweep.request import read_request

SAMPLE = ["sample", 2, "--param", "excitation.scale~uniform(0.8,0.9)", "--gearbox", "pair"]
ONSET = ["onset", "temperature", "20:80", "--gearbox", "pair"]
CASES = [
    (lambda: parse_range("20:80:-5", "temperature"), ["temperature", "20:80:-5"]),
    (lambda: parse_range("20:x:5", "clearance"), ["clearance", "20:x:5"]),
    (lambda: parse_range("", "backlash"), ["backlash", ""]),
    (lambda: parse_axes(["temperature"]), ["grid", "temperature"]),
    (lambda: parse_axes(["temperature=20,30", "temperature=40"]),
     ["grid", "temperature=20,30", "temperature=40"]),
    (lambda: parse_axes(["nonsense=1,2"]), ["grid", "nonsense=1,2"]),
    (lambda: parse_axes(["speed=800:700:10"]), ["grid", "speed=800:700:10"]),
    (lambda: parse_fixed(["temperature=20,30"]), [*SAMPLE, "--set", "temperature=20,30"]),
    (lambda: parse_fixed(["temperature=20", "temperature_c=30"]),
     [*SAMPLE, "--set", "temperature=20", "--set", "temperature_c=30"]),
    (lambda: parse_fixed(["idle_rpm"]), [*ONSET, "--set", "idle_rpm"]),
    (lambda: parse_span("80:20"), ["onset", "temperature", "80:20"]),
    (lambda: parse_span("20:50:80"), ["onset", "temperature", "20:50:80"]),
    (lambda: parse_wheels("W5,W5"), [*ONSET, "--wheel", "W5,W5"]),
    (lambda: parse_wheels(" , "), [*ONSET, "--wheel", " , "]),
    (lambda: parse_params(["excitation.scale~weird(1,2)"]),
     ["sample", 2, "--param", "excitation.scale~weird(1,2)"]),
    (lambda: parse_params(["excitation.scale~uniform(2,1)"]),
     ["sample", 2, "--param", "excitation.scale~uniform(2,1)"]),
]


@pytest.mark.parametrize("parse,argv", CASES, ids=[" ".join(map(str, a)) for _, a in CASES])
def test_a_parser_raises_the_line_the_cli_prints(tmp_path, parse, argv):
    with pytest.raises(InputError) as err:
        parse()
    (problem,) = err.value.problems
    out = tmp_path / "never"
    result = invoke(*argv, "--out", out)
    assert result.exit_code == 2, result.output
    assert result.stderr == f"error: {problem[0]}: {problem[1]}\n"
    assert not out.exists()


@pytest.mark.parametrize("body", [
    '[onset]\naxis = "temperature"\nrange = "80:20"\n',
    '[onset]\naxis = "temperature"\nrange = "20:80"\nwheel = "W5,W5"\n',
    '[sample]\nn = 2\nparams = ["excitation.scale~weird(1,2)"]\n',
])
def test_a_study_file_gives_the_line_the_study_verb_prints(tmp_path, body):
    path = tmp_path / "s.toml"
    path.write_text('gearbox = "pair"\n' + body)
    with pytest.raises(InputError) as err:
        read_request(path)
    (problem,) = err.value.problems
    result = invoke("study", path, "--out", tmp_path / "never")
    assert result.exit_code == 2, result.output
    assert result.stderr == f"error: {problem[0]}: {problem[1]}\n"
    assert not (tmp_path / "never").exists()


def test_the_parsed_forms():
    assert parse_axes(["temperature=20:40:10", "meshes.5th.backlash_um=50,90"]) == {
        "temperature_c": [20.0, 30.0, 40.0], "meshes.5th.backlash_um": [50.0, 90.0]}
    assert parse_fixed(["speed=800", "excitation.scale=1.2"], temperature_c=30) == {
        "temperature_c": 30.0, "idle_rpm": 800.0, "excitation.scale": 1.2}
    assert parse_span("-30:-10") == (-30.0, -10.0)
    assert parse_wheels("all") is None and parse_wheels("W1, W5") == ("W1", "W5")
    (param,) = parse_params(["meshes.*.backlash_um~normal(80,5)"])
    assert (param.key, param.dist, param.a, param.b) == ("meshes.*.backlash_um", "normal",
                                                          80.0, 5.0)
