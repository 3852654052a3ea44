"""MODEL.md §11 at 1.0×: each sub-criterion's outcome, exactly as docs/validation.md states it.

One session run of every validation study at full windows and the calibrated
amplitudes. The criteria are those of :mod:`rattle_sweep.validation`, not
re-coded here; this file pins the 1.0× column of the table that
docs/validation.md and docs/calibration.md report, so that a change to the
kernel, the metrics or the calibration that moves one fails here and the docs
are updated with it. The margins, variants and reading settings of the table
are too costly for the suite (`rattle-sweep validate` computes them; the search
itself is tested in test_margins.py and, on claim 7, in test_validation.py).
"""

import pytest

from rattle_sweep import criteria
from rattle_sweep.model import Solver
from rattle_sweep.validation import CLAIM_TEXT, band_tracking
from rattle_sweep.verdicts import Runner

# The sub-criteria that fail at 1.0× (docs/validation.md; why: docs/calibration.md).
FAIL_AT_ONE = {"2.1"} | {f"10.{k}" for k in (
    "39.4 order 2", "39.4 order 4", "39.4 order 6", "39.4 W4's mode", "39.4 1st mesh × 2",
    "39.4 5th mesh", "39.4 4th/6th mesh", "24.2 order 2", "24.2 order 4", "24.2 order 6",
    "24.2 W4's mode", "24.2 1st mesh × 4")}


@pytest.fixture(scope="session")
def runner(tmp_path_factory):
    return Runner(tmp_path_factory.mktemp("claims"), Solver(), jobs=2)


@pytest.fixture(scope="session")
def outcomes(runner):
    return {c: runner.outcome(c) for c in CLAIM_TEXT}


def test_every_sub_criterion_has_a_kind(outcomes):
    for o in outcomes.values():
        for sid in o.checks:
            assert criteria.sub(sid).kind in criteria.KINDS


def test_the_documented_sub_criteria_fail_at_one(outcomes):
    failed = {sid for o in outcomes.values() for sid, ok in o.checks.items() if not ok}
    assert failed == FAIL_AT_ONE, {c: o.ours for c, o in outcomes.items()}


def test_claim9_judges_w2_w4_and_reports_every_rank(outcomes):
    nine = outcomes["9"]
    assert set(nine.numbers["mesh_line_rank"]) == {"W1", "W2", "W3", "W4", "W5", "W6", "WR"}
    assert nine.numbers["judged"] == ["W2", "W4"]


def test_the_band_does_not_track_the_film_mode(runner):
    # MODEL.md §13: with the film mode moved -30 % and +30 % (journal clearance 50 and
    # 27 µm), no reading's band follows it within ±10 % both ways: claim 3's band
    # sub-criteria are not measurable (docs/validation.md).
    tracking = band_tracking(runner.dirs(("pair-tracking",)))
    assert not any(ok for ok, _, _ in tracking.values()), tracking
