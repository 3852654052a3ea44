"""`validate` computes its verdicts from the Parquet results: change an input, a verdict flips."""

import pytest

from rattle_sweep.model import Solver
from rattle_sweep.validation import evaluate_claims, markdown, run_cases

SHORT = Solver(duration_s=0.15)


@pytest.fixture(scope="module")
def claim1(tmp_path_factory):
    base = tmp_path_factory.mktemp("validate")
    as_built = evaluate_claims(run_cases(base / "built", SHORT, jobs=1,
                                         only={"pair-temperature"}))
    # The same studies with a tenth of the engine's fluctuation: nothing rattles at 80 °C.
    calm = {"excitation": {"accel_rad_s2": [0.78, 5.2, 1.56, 0.65, 0.325]}}
    quiet = evaluate_claims(run_cases(base / "calm", SHORT, jobs=1,
                                      only={"pair-temperature"}, gearbox_overrides=calm))
    return {v.claim[0]: v for v in as_built}, {v.claim[0]: v for v in quiet}


def test_claim1_holds_as_built_and_flips_with_a_calmer_engine(claim1):
    as_built, calm = claim1
    assert as_built["1"].holds and as_built["1"].verdict == "holds"
    assert not calm["1"].holds and calm["1"].verdict == "differs"
    assert "RR max" in calm["1"].ours


def test_only_the_claims_whose_studies_ran_are_judged(claim1):
    as_built, _ = claim1
    assert set(as_built) == {"1", "2", "3", "4"}


def test_markdown_table(claim1):
    as_built, _ = claim1
    text = markdown(list(as_built.values()), "note")
    assert text.startswith("note\n\n| claim |")
    assert text.count("\n|") == len(as_built) + 2  # header, rule, one row per claim
