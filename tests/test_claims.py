"""MODEL.md §11: the verdicts of `rattle-sweep validate`, exactly as the docs state them.

One session run of every validation study at full windows and at 0.9×, 1.0×
and 1.1× the calibrated amplitudes (about a minute on two cores). The claims'
criteria are those of :mod:`rattle_sweep.validation`, not re-coded here; this
file pins the verdicts that README.md and docs/calibration.md report, so that
a change to the kernel, the metrics or the calibration that moves a verdict
fails here and the docs are updated with it.
"""

import pytest

from rattle_sweep.model import Solver
from rattle_sweep.validation import evaluate_claims, run_cases

# The table of README.md and docs/calibration.md (why each miss is a miss: there).
DOCUMENTED = {"1": "fragile", "2": "differs", "3": "holds", "4": "holds", "5": "holds",
              "6": "holds", "7": "fragile", "8": "fragile", "9": "differs", "10": "differs"}


@pytest.fixture(scope="session")
def verdicts(tmp_path_factory):
    dirs = run_cases(tmp_path_factory.mktemp("claims"), Solver(), jobs=2)
    return {v.claim.split()[0]: v for v in evaluate_claims(dirs)}


@pytest.mark.parametrize("claim", sorted(DOCUMENTED))
def test_verdict_is_the_documented_one(verdicts, claim):
    v = verdicts[claim]
    assert sorted(v.outcomes) == [0.9, 1.0, 1.1]
    assert v.verdict == DOCUMENTED[claim], f"{v.ours} | {v.in_the_way}"


def test_what_stands_in_the_way_of_each_miss(verdicts):
    # Fragile: the calibrated amplitude holds, with the paper's margins where they apply.
    assert verdicts["1"].outcomes[0.9].failed == ["RR(80 °C) > 1"]
    assert verdicts["7"].outcomes[0.9].failed == ["RR(W1) > 1"]
    assert verdicts["7"].outcomes[1.1].failed == ["SR(W1) < 1"]
    # Differs: the pair's cold film moves too little; WR's mesh line is resolved but
    # weak (and at 1.1× W1's falls to 12th as well); the modes all meet the paper.
    assert all(o.failed == ["2-5 µm at 20 °C"] for o in verdicts["2"].outcomes.values())
    assert verdicts["9"].nominal.failed == ["mesh line in the top 10 of every wheel (not WR)"]
    assert all(len(o.failed) == 1 and "WR" in o.failed[0]
               for o in verdicts["9"].outcomes.values())
    # Claim 10 (assumed casing, modes 1.25-3.4 kHz): the casing modes' content > 1 kHz
    # is all the 20 strongest casing peaks hold; every line below 1 kHz is missed at
    # both sensors (a grounded modal casing's accelerance falls as (f / f_r)²).
    for o in verdicts["10"].outcomes.values():
        assert not any("content > 1 kHz" in f for f in o.failed)
        assert len(o.failed) == 12 and all("not at in_bearing, s2_bearing" in f
                                           for f in o.failed)
