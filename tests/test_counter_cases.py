"""Every *test* sub-criterion has a counter-case that fails it (MODEL.md §13).

A counter-case (tests/counter_cases/<name>.toml) is a set of overrides of the
built-in gearboxes inside the calibration bounds (each wheel's inertia and
journal within ±50 % of MODEL.md §10's table, the excitation amplitudes within
±50 % of the calibrated ones); ``fails`` lists the sub-criteria it must fail.
Each file's studies run once per session at short windows (0.3 s after the
usual settling; claim 9's long window shortened too: its modes do not depend on
it), and the listed sub-criteria are asserted to fail at 1.0×.
"""

import tomllib
from pathlib import Path

import pytest

from rattle_sweep import criteria, validation
from rattle_sweep.model import Solver
from rattle_sweep.verdicts import Runner

FOLDER = Path(__file__).parent / "counter_cases"
FILES = sorted(FOLDER.glob("*.toml"))
SHORT = Solver(duration_s=0.3)


def _read(path):
    with path.open("rb") as f:
        return tomllib.load(f)


@pytest.fixture(scope="session")
def counter_outcomes(tmp_path_factory):
    """``{file stem: {claim: Outcome}}`` of every counter-case, each run once."""
    out = {}
    base = tmp_path_factory.mktemp("counter")
    for path in FILES:
        case = _read(path)
        runner = Runner(base / path.stem, SHORT, jobs=2, overrides=case["gearbox"],
                        claim9_window_s=0.3)
        claims = sorted({sid.split(".")[0] for sid in case["fails"]}, key=int)
        out[path.stem] = {c: runner.outcome(c) for c in claims}
    return out


def test_every_test_sub_criterion_has_a_counter_case():
    listed = {sid for path in FILES for sid in _read(path)["fails"]}
    tests = {s.id for s in criteria.SUBS.values() if s.kind == criteria.TEST}
    bands = set(criteria.BAND_SUBS)  # not measurable unless the band tracks its mode
    assert tests - bands <= listed, f"tests without a counter-case: {tests - bands - listed}"
    # and each test's record names a counter-case file that exists
    for sid in tests - bands:
        name = criteria.SUBS[sid].why.split("counter-case ", 1)[1].split(" ", 1)[0]
        assert (FOLDER / name).is_file(), (sid, name)
        assert sid in _read(FOLDER / name)["fails"], (sid, name)


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_counter_case_is_inside_the_calibration_bounds(path):
    assert criteria.bounds_problems(_read(path)["gearbox"]) == []


def test_the_bounds_check_refuses_what_is_outside():
    problems = criteria.bounds_problems({
        "excitation": {"scale": 1.6, "accel_rad_s2": [1.0]},
        "journals": {"W5": {"radius_mm": 9.0, "clearance_um": 20.0}},
        "bodies": {"W1": {"inertia_kg_m2": 2.0e-3}}, "model": {"far_flank": "both"}})
    fields = sorted(p[0] for p in problems)
    assert fields == ["excitation.accel_rad_s2", "excitation.scale",
                      "journals.W5.clearance_um", "journals.W5.radius_mm", "model"]


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_counter_case_fails_its_sub_criteria(counter_outcomes, path):
    outcomes = counter_outcomes[path.stem]
    for sid in _read(path)["fails"]:
        o = outcomes[sid.split(".")[0]]
        assert sid in o.checks, (sid, o.ours)
        assert not o.checks[sid], f"{path.stem} holds {sid}: {o.ours}"


def test_the_claims_record_what_the_paper_names(counter_outcomes):
    # Claim 7 reports every wheel's RR and SR and says which three the paper names.
    seven = counter_outcomes["calm-engine"]["7"]
    assert set(seven.numbers["wheels"]) == {"W1", "W2", "W3", "W4", "W5", "W6", "WR"}
    assert seven.numbers["paper_names"] == list(validation.CLAIM7_NAMED)
    assert "the paper speaks of W1, W4, W6 only" in seven.ours


def test_what_is_no_test_holds_on_every_counter_case(counter_outcomes):
    # The sub-criteria called consistency or by construction, where a counter-case runs
    # their claim, hold there: had one failed, it would be a test with a counter-case.
    for name, outcomes in counter_outcomes.items():
        for o in outcomes.values():
            for sid, ok in o.checks.items():
                if criteria.sub(sid).kind != criteria.TEST and not sid.startswith("10."):
                    assert ok, f"{name} fails {sid} ({criteria.sub(sid).kind}): {o.ours}"
