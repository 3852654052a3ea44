"""Each fact once (issue 24 item 2): the literals of shared facts appear as numbers only in
their home module; everyone else imports them. Only code is read (number tokens), not
docstrings or comments, which may quote the value for the reader."""

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = sorted([*(ROOT / "rattle_sweep").rglob("*.py"), *(ROOT / "kernels").rglob("*.py")])

# fact -> (its literal, its home, modules not yet moved to it: a known debt, listed so that
# the test fails on any new copy)
FACTS = {
    "the paper's reference temperatures": (("39.4", "24.2"), "rattle_sweep/reference.py",
                                           set()),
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


# The claims' thresholds (issue 24 item 2): each is a named number of rattle_sweep/validation.py,
# which its judge compares against and the claim's texts are formatted from.
VALIDATION = ROOT / "rattle_sweep" / "validation.py"
CRITERIA = ROOT / "rattle_sweep" / "criteria.py"
# A number standing alone in a text (not "W1", "1st", "§13", "s2_bearing").
BARE_NUMBER = re.compile(r"(?<![\w.§/])\d+(?:\.\d+)?(?![\w.])")


def literal_parts(node):
    """The literal text of a string or an f-string (its formatted fields left out)."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return [node.value]
    if isinstance(node, ast.JoinedStr):
        return [v.value for v in node.values if isinstance(v, ast.Constant)]
    if isinstance(node, ast.BinOp):  # "a" + "b"
        return literal_parts(node.left) + literal_parts(node.right)
    return []


def bare_numbers(nodes):
    return [(n.lineno, m) for n in nodes for text in literal_parts(n)
            for m in BARE_NUMBER.findall(text)]


def claim_texts(tree):
    """The title and criterion of each claim in the table keyed "1" ... "10" (not the paper's)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict) and [getattr(k, "value", None) for k in node.keys] == [
                str(n) for n in range(1, 11)]:
            return [e for v in node.values for e in (v.elts[0], v.elts[2])]
    raise AssertionError("no table of claims 1-10 in validation.py")


def sub_names(tree):
    """The names of criteria.SUBS: element 0 of each (name, kind, why) entry."""
    kinds = {"TEST", "CONSISTENCY", "CONSTRUCTION"}
    return [node.elts[0] for node in ast.walk(tree) if isinstance(node, ast.Tuple)
            and len(node.elts) == 3 and getattr(node.elts[1], "id", None) in kinds
            and literal_parts(node.elts[0])]


def test_a_claims_text_is_formatted_from_its_numbers():
    texts = claim_texts(ast.parse(VALIDATION.read_text(encoding="utf-8")))
    names = sub_names(ast.parse(CRITERIA.read_text(encoding="utf-8")))
    assert len(texts) == 20 and len(names) >= 25  # every claim, every sub-criterion
    assert not bare_numbers(texts), f"validation.py claim texts: {bare_numbers(texts)}"
    assert not bare_numbers(names), f"criteria.py names: {bare_numbers(names)}"


def test_a_judge_compares_against_named_thresholds():
    # Every comparison of a judge with a number goes through a named threshold (0: a sign).
    found = []
    for node in ast.walk(ast.parse(VALIDATION.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Compare):
            for side in (node.left, *node.comparators):
                if isinstance(side, ast.UnaryOp):
                    side = side.operand
                if (isinstance(side, ast.Constant) and type(side.value) in (int, float)
                        and side.value != 0):
                    found.append(f"validation.py:{node.lineno} {ast.unparse(node)}")
    assert not found, found


def test_the_claim_scans_see_a_copy():
    # The scanners themselves: a written-out number is caught, a formatted one is not.
    def text(src):
        return [ast.parse(src).body[0].value]

    assert bare_numbers(text('"RR(W1) > 1; 3rd/1st in s2_bearing, §13"')) == [(1, "1")]
    assert bare_numbers(text('f"{x:g}-{y:g} µm, ±{z} %, RR({w})"')) == []
    assert bare_numbers(text('"band(80) < " + f"band({t:g}) < band(39.4)"')) == [
        (1, "80"), (1, "39.4")]
    entry = ast.parse('("RR(20 °C) < 1", TEST, "why 3")')
    assert bare_numbers(sub_names(entry)) == [(1, "20"), (1, "1")]
    rows = ", ".join(f'"{n}": ("t", "p {n}", "c")' for n in range(2, 11))
    table = ast.parse(f'C = {{"1": ("t 5", "paper 3", f"c {{x}} 7"), {rows}}}')
    assert bare_numbers(claim_texts(table)) == [(1, "5"), (1, "7")]  # not the paper's words


# The rattle criterion RR > 1 (reference.RATTLE_RR): no RR or SR value is compared with the
# literal 1 anywhere else (a copy of "1.0" cannot be grepped for: it is everywhere).
RR_VALUE = re.compile(r"(^|[^a-z])(rr|sr)(_|\b)")


def rr_literal_comparisons(tree):
    """``(line, text)`` of each comparison of an RR / SR value with a number literal."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            numbers = [s for s in sides if isinstance(s, ast.Constant)
                       and isinstance(s.value, (int, float)) and not isinstance(s.value, bool)
                       and s.value == 1]  # the criterion's value (rr > 0 is a filter)
            if numbers and any(RR_VALUE.search(ast.unparse(s)) for s in sides
                               if s not in numbers):
                found.append((node.lineno, ast.unparse(node)))
    return found


def test_the_rattle_criterion_is_written_once():
    found = []
    for path in SOURCES:
        rel = path.relative_to(ROOT).as_posix()
        if rel == "rattle_sweep/reference.py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        found += [f"{rel}:{line}: {text}" for line, text in rr_literal_comparisons(tree)]
    assert not found, f"RR compared with a number literal, not reference.RATTLE_RR: {found}"


def test_the_rattle_scan_sees_a_copy():
    assert rr_literal_comparisons(ast.parse("def f(rr):\n    return rr > 1.0\n")) == [
        (2, "rr > 1.0")]
    assert rr_literal_comparisons(ast.parse("x = m.rr_max[w] > RATTLE_RR\n")) == []
