"""`validate` computes its verdicts from the Parquet results: change an input, a verdict flips."""

import pytest

from rattle_sweep.model import Solver
from rattle_sweep.validation import (
    NOT_MODELLED,
    Outcome,
    Verdict,
    evaluate_claims,
    markdown,
    run_cases,
)

SHORT = Solver(duration_s=0.15)


@pytest.fixture(scope="module")
def claim1(tmp_path_factory):
    base = tmp_path_factory.mktemp("validate")
    as_built = evaluate_claims(run_cases(base / "built", SHORT, jobs=1,
                                         only={"pair-temperature"}, scales=(1.0,)))
    # The same studies with a tenth of the engine's fluctuation: nothing rattles at 80 °C.
    calm = {"excitation": {"scale": 0.1}}
    quiet = evaluate_claims(run_cases(base / "calm", SHORT, jobs=1, only={"pair-temperature"},
                                      gearbox_overrides=calm, scales=(1.0,)))
    return {v.claim.split()[0]: v for v in as_built}, {v.claim.split()[0]: v for v in quiet}


def test_claim1_holds_as_built_and_flips_with_a_calmer_engine(claim1):
    as_built, calm = claim1
    assert sorted(as_built["1"].outcomes) == [1.0]
    assert as_built["1"].nominal.holds and not as_built["1"].holds  # ±10 % not run
    assert as_built["1"].verdict == "holds at 1.0× (not run at ±10 %)"
    assert not calm["1"].holds and calm["1"].verdict == "differs"
    assert "RR(80 °C) > 1" in calm["1"].in_the_way
    assert "RR max" in calm["1"].ours and "p99" in calm["1"].ours


def test_only_the_claims_whose_studies_ran_are_judged(claim1):
    as_built, _ = claim1
    assert set(as_built) == {"1", "2", "3", "4"}


def test_fragile_when_only_the_calibrated_amplitude_holds():
    ok, bad = Outcome("a", {"x": True}), Outcome("b", {"x": False, "y": True})
    v = Verdict("c", "p", "k", {0.9: bad, 1.0: ok, 1.1: ok})
    assert v.verdict == "fragile" and not v.holds
    assert v.in_the_way == "0.9×: x (b)"
    assert Verdict("c", "p", "k", {0.9: ok, 1.0: bad, 1.1: ok}).verdict == "differs"
    assert Verdict("c", "p", "k", {0.9: ok, 1.0: ok, 1.1: ok}).verdict == "holds"


def test_markdown_table(claim1):
    as_built, _ = claim1
    text = markdown(list(as_built.values()), "note")
    assert text.startswith("note\n\n| claim |")
    # header, rule, one row per claim, and the claims not judged
    assert text.count("\n|") == len(as_built) + 2 + len(NOT_MODELLED)
    assert "1.0×: holds" in text
