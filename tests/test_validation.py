"""`validate` computes its verdicts from the Parquet results (MODEL.md §11, §13).

Change an input, a sub-criterion flips; the band re-read from the stored spectra
under the default reading is the stored band; the margin search on one real
claim (7, at short windows) brackets its edges; ``--json`` has every field.
"""

import json
import math

import pytest

from rattle_sweep import criteria, validation
from rattle_sweep.lubricant import lubricant_from_table, vogel_through
from rattle_sweep.margins import memoised
from rattle_sweep.model import Solver
from rattle_sweep.verdicts import Runner, headline, judge_claim, markdown, unknown_variants
from tests.shared import invoke

SHORT = Solver(duration_s=0.15)


@pytest.fixture(scope="module")
def pair_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("validate")
    built = Runner(base / "built", SHORT, jobs=2)
    # The same studies with a tenth of the engine's fluctuation: nothing rattles at 80 °C.
    calm = Runner(base / "calm", SHORT, jobs=2, overrides={"excitation": {"scale": 0.1}})
    return built, calm


def test_claim1_flips_with_a_calmer_engine(pair_runs):
    built, calm = pair_runs
    as_built, quiet = built.outcome("1"), calm.outcome("1")
    assert as_built.checks["1.1"] and not quiet.checks["1.2"]
    assert "RR max" in quiet.ours and "p99" in quiet.ours
    assert quiet.numbers["rr_max"]["80"] < 1.0


def test_the_default_reading_rereads_the_stored_band(pair_runs):
    built, _ = pair_runs
    d = built.dirs(("pair-temperature",))["pair-temperature"]
    stored = validation._metrics(d).set_index("temperature_c").band_hz
    for t in validation.PAIR_TEMPS:
        again = validation._pair_band(d, validation._case_filter("temperature_c", t),
                                      validation.DEFAULT_READING)
        assert (math.isnan(again) and math.isnan(stored[t])) or again == stored[t], t
    # an impossible prominence leaves no band: the reading reaches the estimate
    none = validation._pair_band(d, validation._case_filter("temperature_c", 39.4),
                                 validation.Reading(prominence_db=200.0))
    assert math.isnan(none)


def test_claim7_margin_brackets_its_edges(tmp_path):
    runner = Runner(tmp_path, Solver(duration_s=0.3), jobs=2)
    holds = memoised(lambda s: runner.outcome("7", scale=s).checks["7.1"])
    from rattle_sweep.margins import margin

    m = margin(holds)
    assert m.low is not None and holds(m.low) and holds(m.high)
    below = [s for s, ok in holds.seen.items() if s < m.low]
    assert below and not holds(max(below)) and m.low / max(below) <= 1.0101
    if not m.high_open:
        above = [s for s, ok in holds.seen.items() if s > m.high]
        assert not holds(min(above)) and min(above) / m.high <= 1.0101
    # W1's RR rises with the amplitude: the sub-criterion holds from its low edge up
    assert m.high_open


def test_eleven_variants_of_the_unknowns():
    v = unknown_variants()
    assert len(v) == 11
    phases = [x["excitation"]["phases_deg"] for k, x in v.items() if k.startswith("phases")]
    assert len(phases) == 8 and len({tuple(p) for p in phases}) == 8
    assert all(len(p) == 5 and all(0 <= a < 360 for a in p) for p in phases)
    assert v["viscosity ×0.9"]["lubricant"]["viscosities_pa_s"] == pytest.approx(
        [0.0951 * 0.9, 0.0512 * 0.9])


def test_vogel_through_two_points_meets_them_and_its_c():
    (a, b, c), temps, etas = vogel_through([24.2, 39.4], [0.0951, 0.0512], c_c=95.0)
    for t, e in ((24.2, 0.0951), (39.4, 0.0512)):
        assert a * math.exp(b / (t + c)) == pytest.approx(e, rel=1e-12)
    # analytically: ln(η1/η2) = b (1/(T1+c) - 1/(T2+c))
    assert b == pytest.approx(math.log(0.0951 / 0.0512) / (1 / 119.2 - 1 / 134.4), rel=1e-12)
    lub = lubricant_from_table({"law": "vogel", "temperatures_c": temps,
                                "viscosities_pa_s": etas})
    assert lub.coefficients[2] == pytest.approx(95.0, rel=1e-9)
    assert lub.viscosity_pa_s(80.0) == pytest.approx(a * math.exp(b / 175.0), rel=1e-9)


def test_records_of_a_claim_have_every_field(tmp_path):
    runner = Runner(tmp_path, SHORT, jobs=2)
    recs = judge_claim(runner, "5", margins=False, variants=False, settings=True)
    assert [r.level for r in recs] == ["claim", "sub-criterion"]
    head, sub = recs
    assert sub.kind == criteria.CONSISTENCY and "far flank" in sub.why_kind
    assert head.margin_text == "margins not run" and head.variants_total == 0
    assert set(sub.settings) == {"window ½×"}  # no reading setting reaches claim 5
    text = markdown({"headline": headline(recs), "records": [r.as_dict() for r in recs]})
    assert "0 of 0 tests hold" in text and "| 5.1 |" in text


def test_validate_json_on_the_cli(tmp_path):
    result = invoke("validate", "--out", tmp_path / "v", "--claims", "5", "--quick",
                    "--no-variants", "--jobs", "2", "--json", "-")
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    fields = {"level", "id", "kind", "verdict", "margin", "variants_held",
              "settings_dependent", "numbers", "in_the_way"}
    assert all(fields <= set(r) for r in data["records"])
    head = data["records"][0]
    assert head["id"] == "5" and head["margin"][0] <= 0.9 and head["verdict"] in (
        "holds", "fragile", "settings-dependent", "fails")
    assert "tests hold" in data["headline"]


def test_validate_refuses_an_unknown_claim(tmp_path):
    result = invoke("validate", "--out", tmp_path, "--claims", "5,11")
    assert result.exit_code == 2 and "claims" in result.output


def _interrupt_after_one(*args):
    raise KeyboardInterrupt


def test_ctrl_c_stops_validate_at_the_study_it_lands_in(tmp_path):
    # A Ctrl-C in a study's run keeps its finished case and starts no other study.
    from rattle_sweep.design import Interrupted

    runner = Runner(tmp_path, SHORT, jobs=1, progress=_interrupt_after_one)
    with pytest.raises(Interrupted) as stop:
        runner.dirs(("pair-backlash", "pair-clearance"))
    assert stop.value.outcome.computed == 1
    base = tmp_path / "base" / "scale-1"
    assert (base / "pair-backlash").is_dir() and not (base / "pair-clearance").exists()


def test_ctrl_c_in_validate_on_the_cli_exits_130(tmp_path, monkeypatch):
    import contextlib

    from rattle_sweep.report import console

    @contextlib.contextmanager
    def bar(total):
        yield _interrupt_after_one

    monkeypatch.setattr(console, "sweep_progress", bar)
    result = invoke("validate", "--out", tmp_path / "v", "--claims", "5", "--quick",
                    "--no-margins", "--no-variants", "--no-settings", "--jobs", "1")
    assert result.exit_code == 130, result.output
    assert "interrupted (SIGINT): 1 cases finished and kept in" in result.output
    assert "pair-backlash" in result.output
