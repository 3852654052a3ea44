"""Each fact once (issue 24 item 2): the literals of shared facts appear as numbers only in
their home module; everyone else imports them. Only code is read (number tokens), not
docstrings or comments, which may quote the value for the reader."""

import io
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = sorted([*(ROOT / "rattle_sweep").rglob("*.py"), *(ROOT / "kernels").rglob("*.py")])

# fact -> (its literal, its home, modules not yet moved to it: a known debt, listed so that
# the test fails on any new copy)
FACTS = {
    "the paper's reference temperatures": (("39.4", "24.2"), "rattle_sweep/reference.py",
                                           {"rattle_sweep/validation.py",
                                            "rattle_sweep/verdicts.py",
                                            "rattle_sweep/criteria.py"}),
    "the bearing exponent": (("1.11",), "kernels/bearings.py", set()),
    "the analysis band": (("6000.0", "6000", "6e3", "6_000", "6_000.0"), "rattle_sweep/spectra.py",
                          set()),
}


def number_tokens(path):
    text = path.read_text(encoding="utf-8")
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.NUMBER:
            yield tok.string, tok.start[0]


@pytest.mark.parametrize("fact", sorted(FACTS))
def test_a_fact_is_written_as_a_number_only_in_its_home(fact):
    literals, home, debt = FACTS[fact]
    found = []
    for path in SOURCES:
        rel = path.relative_to(ROOT).as_posix()
        if rel == home or rel in debt:
            continue
        found += [f"{rel}:{line}" for value, line in number_tokens(path) if value in literals]
    assert not found, f"{fact} written outside {home}: {found}"


def test_the_scan_sees_a_copy():
    # The scanner itself: a module that writes the value is caught, a docstring is not.
    src = '"""39.4 in a docstring"""\nX = 39.4  # 39.4\n'
    toks = [t.string for t in tokenize.generate_tokens(io.StringIO(src).readline)
            if t.type == tokenize.NUMBER]
    assert toks == ["39.4"]
