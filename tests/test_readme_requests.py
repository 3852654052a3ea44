"""The README's Python forms are the requests its CLI lines make.

Each ``# rattle-sweep ARGS`` line of the README's "The same from Python" block
is run through the CLI in-process and the statement under it through Python,
both with ``run_study`` replaced by a recorder: the two requests (the sweep
engine's record of spec and design, and the run options) must be equal. No
case runs.
"""

import shlex
from dataclasses import replace
from pathlib import Path

import pytest
from shared import invoke

import rattle_sweep.request as request

ROOT = Path(__file__).resolve().parents[1]


class Recorded(Exception):  # noqa: N818 - the recorder's way out, not an error
    pass


def python_block():
    text = (ROOT / "README.md").read_text()
    section = text.split("### The same from Python", 1)[1]
    return section.split("```python\n", 1)[1].split("```", 1)[0]


def examples():
    """``(imports, [(cli args, python statement)])`` of the README block."""
    imports, pairs = [], []
    args: list[str] | None = None
    body: list[str] | None = []
    for line in python_block().splitlines():
        if line.startswith("# rattle-sweep "):
            if args is not None:
                pairs.append((args, "\n".join(body)))
            args, body = shlex.split(line[len("# rattle-sweep "):].split("  #")[0]), []
        elif line.startswith("#"):  # another comment ends the pair (the one-case form)
            if args is not None:
                pairs.append((args, "\n".join(body)))
            args, body = None, None
        elif args is None and body is None:
            continue
        elif args is None:
            imports.append(line)
        else:
            body.append(line)
    if args is not None:
        pairs.append((args, "\n".join(body)))
    return "\n".join(imports), pairs


IMPORTS, PAIRS = examples()


@pytest.mark.parametrize("args,statement", PAIRS, ids=[" ".join(a) for a, _ in PAIRS])
def test_the_python_form_is_the_cli_request(monkeypatch, args, statement):
    monkeypatch.chdir(ROOT)  # studies/fig10.toml
    seen = []

    def record(spec, design, options=None):
        options = replace(options or request.RunOptions(), progress=None, on_planned=None)
        seen.append((request.sweep_spec(spec, design), design, options))
        raise Recorded

    monkeypatch.setattr(request, "run_study", record)
    result = invoke(*args)
    assert isinstance(result.exception, Recorded), result.output
    namespace = {}
    exec(IMPORTS, namespace)  # noqa: S102 - the README's own lines
    namespace["run_study"] = record
    with pytest.raises(Recorded):
        exec(statement, namespace)  # noqa: S102
    cli, python = seen
    assert cli == python


def test_the_block_has_a_python_form_for_each_sweep_verb():
    verbs = {args[0] for args, _ in PAIRS}
    assert verbs == {"temperature", "clearance", "backlash", "speed", "grid", "sample", "onset",
                     "study"}
