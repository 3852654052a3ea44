"""What each sub-criterion of MODEL.md §11 can tell (MODEL.md §13): its kind, and why.

*test*: some gearbox inside the calibration bounds fails it; the suite keeps
that gearbox as a *counter-case* (``tests/counter_cases/<name>.toml``) and
asserts the failure. *consistency*: it checks the code, but the model's
construction decides it. *by construction*: an input or an assumption decides
it. Only *test* sub-criteria count in the headline "k of n tests hold".

The calibration bounds (MODEL.md §11, docs/calibration.md): each wheel's
inertia, journal radius and journal length within ±50 % of MODEL.md §10's
table, and the excitation amplitudes (all orders together, ``excitation.scale``)
within ±50 % of the calibrated ones (the paper's measured input is unknown).
A counter-case is a file of overrides of the built-in gearboxes inside these
bounds (:func:`bounds_problems` checks it), merged into every study's gearbox.
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import validation as v

TEST, CONSISTENCY, CONSTRUCTION = "test", "consistency", "by construction"
KINDS = (TEST, CONSISTENCY, CONSTRUCTION)

# MODEL.md §10's table: wheel -> (inertia kg m², journal radius mm, journal length mm).
TABLE = {"W1": (1.5e-3, 24.0, 18.0), "W2": (6.6e-4, 24.0, 17.0), "W3": (3.6e-4, 22.0, 16.0),
         "W4": (2.2e-4, 20.0, 15.0), "W5": (1.9e-4, 20.0, 14.0), "W6": (1.5e-4, 18.0, 14.0),
         "WR": (4.0e-4, 20.0, 14.0)}
BOUND = 0.5  # ±50 %


@dataclass(frozen=True)
class Sub:
    """One sub-criterion: its id (``claim.n``), readable name, kind and the reason for it."""

    id: str
    name: str
    kind: str
    why: str


def _subs(claim: str, *entries: tuple[str, str, str]) -> list[Sub]:
    return [Sub(f"{claim}.{i}", name, kind, why) for i, (name, kind, why) in
            enumerate(entries, 1)]


_COUNTER = "counter-case {}.toml fails it"
# The names are formatted from the judges' own numbers (rattle_sweep.validation).
_COLD, _HOT, _PAPER, _PAPER24, _RR = (f"{x:g}" for x in (v.COLD_C, v.HOT_C, v.PAPER_C,
                                                           v.PAPER_24_C, v.RATTLE))
_SMALL, _LARGE = (f"{c:g}" for c in v.CLEARANCES_UM)
_W_RATTLES, *_W_CALM = v.CLAIM7_NAMED
_NTH = v.ordinal(v.HARMONIC)
SUBS = {s.id: s for s in [
    *_subs("1",
           (f"RR({_COLD} °C) < {_RR}", TEST, _COUNTER.format("small-w5-journal")
            + ": W5 on an 18 × 10 mm journal, +50 % inertia, 1.5× the amplitudes"),
           (f"RR({_HOT} °C) > {_RR}", TEST, _COUNTER.format("calm-engine")
            + ": 0.6× the calibrated amplitudes"),
           (f"Spearman >= {v.SPEARMAN_MIN:g}", CONSISTENCY,
            "the wheel's drag is its film's, proportional to η(T), which the lubricant law "
            "makes fall monotonically with T, so RR max (inertia over drag) rises with T; "
            "it holds on the counter-cases that run claim 1 (asserted in the suite): no "
            "counter-case found")),
    *_subs("2",
           (f"{v.FILM_PP_COLD_UM[0]:g}-{v.FILM_PP_COLD_UM[1]:g} µm at {_COLD} °C", TEST,
            _COUNTER.format("calm-engine")
            + " (1.0× fails it too)"),
           (f"> {v.FILM_PP_HOT_UM:g} µm at {_HOT} °C", TEST, _COUNTER.format("calm-engine"))),
    *_subs("3",
           (f"{_COLD} °C: strongest > {v.DEFAULT_READING.lower_edge_hz:g} Hz is a mesh line",
            CONSISTENCY,
            "at 20 °C the film is stiff and the wheel follows the mesh: the model's meshing "
            "period drives every flank force, and no gearbox inside the bounds makes "
            "another line above 150 Hz stronger (issue 21)"),
           (f"{_PAPER} °C: strongest peak is an excitation order", CONSTRUCTION,
            "the input's order 2 (129.6 of 212 rad/s² summed) dominates and a wheel on its "
            "film follows the input below its film mode: the input decides it (issue 21)"),
           (f"{_PAPER} °C: band in {v.CLAIM3_BAND_HZ[0]:g}-{v.CLAIM3_BAND_HZ[1]:g} Hz", TEST,
            "band estimate; judged only if the estimate tracks the film mode "
            "(band_tracking), else not measurable"),
           (f"{_PAPER} °C: band within ±{v.percent(v.BAND_TOLERANCE)} of the film mode",
            TEST,
            "band estimate; judged only if the estimate tracks the film mode "
            "(band_tracking), else not measurable"),
           (f"band({_HOT} °C) < band({_PAPER} °C)", TEST,
            "band estimate; judged only if the estimate tracks the film mode "
            "(band_tracking), else not measurable")),
    *_subs("4", *[(f"order {k} present", CONSTRUCTION,
                   "the input holds orders 1, 2, 4, 6, 8: any wheel it drives shows them "
                   "(issue 21)") for k in v.CLAIM4_ORDERS],
           *[(f"sideband {s:+d} present", CONSTRUCTION,
              "the input's order-1 speed fluctuation modulates the mesh phase: the mesh ± "
              "13.33 Hz lines follow from the input (issue 21)") for s in v.CLAIM4_SIDEBANDS]),
    *_subs("5",
           (f"|ΔRR max| <= {v.percent(v.RR_CHANGE_MAX)}", CONSISTENCY,
            "at 20 °C the wheel never reaches the far flank, and RR (inertia over drag) does "
            "not depend on the backlash until it does; the small-W5-journal counter-case "
            "(RR max > 1 at 20 °C) still holds it (issue 21)")),
    *_subs("6",
           (f"band({_SMALL} µm) > band({_LARGE} µm)", TEST, _COUNTER.format("table-w5")
            + " (no band at 10 µm, 450 Hz at 60 µm); the estimate at 10 µm is 1.9× the "
            "film mode as built (it does not track it)"),
           (f"{_NTH}/1st({_SMALL} µm) > {_NTH}/1st({_LARGE} µm)", TEST, _COUNTER.format("table-w5")
            + ": MODEL.md's own W5 (20 × 14 mm, 1.9e-4 kg m²) puts the 10 µm film mode "
            "at the mesh fundamental instead of its 3rd harmonic")),
    *_subs("7",
           (f"RR({_W_RATTLES}) > {_RR}", TEST, _COUNTER.format("calm-engine")),
           (f"RR({_W_CALM[0]}) <= {_RR}", TEST, _COUNTER.format("small-w4-w6-journals")),
           (f"RR({_W_CALM[1]}) <= {_RR}", TEST, _COUNTER.format("small-w4-w6-journals")),
           (f"SR({_W_RATTLES}) < {_RR}", TEST, _COUNTER.format("loud-engine")
            + ": 1.4× the calibrated amplitudes"),
           (f"SR({_W_CALM[0]}) < {_RR}", CONSISTENCY,
            "no counter-case found, so not counted as a test: W4 rattling at RR max 2.6 "
            "(W4 12 × 10 mm journal, 1.5× the amplitudes: loud-small-w4-w6) keeps SR 0.52; "
            "its squeeze film stays below its rolling film inside the bounds we ran"),
           (f"SR({_W_CALM[1]}) < {_RR}", TEST, _COUNTER.format("loud-small-w4-w6"))),
    *_subs("8",
           (f"RR(W1) > {_RR}", TEST, _COUNTER.format("calm-engine")),
           (f"RR(WR) > {_RR}", TEST, _COUNTER.format("calm-engine")),
           (f"SR > {_RR} exactly for {', '.join(v.CLAIM8_SR_ABOVE)}", TEST,
            _COUNTER.format("loud-engine")
            + " (W1 too)")),
    *_subs("9",
           (f"W2: mesh line in the top {v.CLAIM9_TOP}", CONSISTENCY,
            "the meshing period drives the film force: the mesh line ranks 2nd for W2 "
            "and holds on small-w4-w6-journals (asserted in the suite); no counter-case "
            "found (W2's journal was not varied)"),
           (f"W4: mesh line in the top {v.CLAIM9_TOP}", TEST,
            _COUNTER.format("small-w4-w6-journals")
            + ": W4 rattling on a 12 × 10 mm journal (RR 1.9) puts its mesh line 35th"),
           (f"W2, W4 in {v.MODE_RANGE_HZ[0]:g}-{v.MODE_RANGE_HZ[1]:g} Hz", TEST,
            _COUNTER.format("small-w4-w6-journals")
            + "; the journals were calibrated to the paper's modes (docs/calibration.md "
            "step 1), so it holds by that fit"),
           ("W2 < W4", TEST, _COUNTER.format("small-w4-w6-journals")
            + "; calibrated, as the row above"),
           (f"W4 rises at {_PAPER24} °C", CONSISTENCY,
            "the film mode scales as √η (docs/calibration.md), and η(24.2) > η(39.4): the "
            "model's construction decides it"),
           (f"lowest lateral mode > {v.khz(v.LATERAL_MIN_HZ)}", CONSTRUCTION,
            "the shafts' masses and bearings are assumed (MODEL.md §10) and outside the "
            "calibration bounds: the assumption decides it")),
]}
# Claim 10's lines are judged one by one; all are decided by the assumed casing.
CLAIM10_WHY = ("the assumed casing (modes 1.25-3.4 kHz, MODEL.md §12) decides which lines "
               f"rank among the {v.CLAIM10_TOP} strongest: it says nothing about the gears "
               "(issue 21)")
# The band sub-criteria gated by the band-tracking test (MODEL.md §13).
BAND_SUBS = ("3.3", "3.4", "3.5")


def sub(sid: str) -> Sub:
    """The sub-criterion ``sid``; claim 10's lines are made on the fly (by construction)."""
    if sid in SUBS:
        return SUBS[sid]
    key, _, line = sid.partition(" ")
    return Sub(sid, f"{key[3:]} °C: {line}", CONSTRUCTION, CLAIM10_WHY)


def counter_case_dir() -> Path:
    """Where the suite keeps the counter-cases (a source checkout's tests/counter_cases)."""
    return Path(__file__).resolve().parent.parent / "tests" / "counter_cases"


def bounds_problems(overrides: dict[str, Any], table: dict[str, tuple[float, float, float]] = TABLE,
                   bound: float = BOUND) -> list[tuple[str, str]]:
    """``(field, why)`` for every override outside the calibration bounds (empty: inside)."""
    problems = []
    allowed = {"bodies": {"inertia_kg_m2": 0}, "journals": {"radius_mm": 1, "length_mm": 2}}
    for section, entries in overrides.items():
        if section == "excitation":
            for key, value in entries.items():
                if key != "scale":
                    problems.append((f"excitation.{key}", "only scale may change"))
                elif not 1 - bound <= value <= 1 + bound:
                    problems.append(("excitation.scale", f"{value:g} outside "
                                     f"[{1 - bound:g}, {1 + bound:g}]"))
            continue
        if section not in allowed:
            problems.append((section, "not a calibrated section"))
            continue
        for wheel, fields in entries.items():
            for key, value in fields.items():
                path = f"{section}.{wheel}.{key}"
                if wheel not in table or key not in allowed[section]:
                    problems.append((path, "not a calibrated field"))
                    continue
                ref = table[wheel][allowed[section][key]]
                if not (1 - bound) * ref <= value <= (1 + bound) * ref:
                    problems.append((path, f"{value:g} outside ±{bound:.0%} of the table's "
                                     f"{ref:g}"))
    return problems
