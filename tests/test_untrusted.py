"""Study and gearbox files are data: names from them cannot escape the output folder."""

import copy
import tomllib

import pytest
import tomli_w
from typer.testing import CliRunner

from rattle_sweep.cli import app
from rattle_sweep.errors import InputError
from rattle_sweep.gearbox import builtin_text, parse_gearbox
from rattle_sweep.study import read_study

PAIR = tomllib.loads(builtin_text("pair"))


@pytest.mark.parametrize("name", ["../escape", "/abs/path", "a/b", "..", ".hidden", "", "x" * 65,
                                  "new\nline"])
def test_study_name_cannot_be_a_path(tmp_path, name):
    study = tmp_path / "s.toml"
    study.write_text(tomli_w.dumps({"name": name, "gearbox": "pair",
                                    "axes": {"temperature_c": [20.0]}}))
    with pytest.raises(InputError) as info:
        read_study(study)
    assert info.value.problems[0][0] == "name"
    result = CliRunner().invoke(app, ["study", str(study)])
    assert result.exit_code == 2
    assert not (tmp_path.parent / "escape").exists()


@pytest.mark.parametrize("section,old,new", [("bodies", "W5", "../W5"),
                                             ("meshes", "5th", "5th/x"),
                                             ("shafts", "S2", "S 2")])
def test_gearbox_names_are_plain(section, old, new):
    table = copy.deepcopy(PAIR)
    table[section][new] = table[section].pop(old)
    with pytest.raises(InputError) as info:
        parse_gearbox(table)
    assert f"{section}.{new}" in [p for p, _ in info.value.problems]


def test_gearbox_files_are_toml_only(tmp_path):
    bad = tmp_path / "gb.toml"
    bad.write_bytes(b"\x80\x04\x95 pickle-like bytes")
    result = CliRunner().invoke(app, ["gearbox", "check", str(bad)])
    assert result.exit_code == 2
    assert "not valid TOML" in result.output
