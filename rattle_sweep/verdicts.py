"""Verdicts that can fail (MODEL.md §13): every sub-criterion weighed by what could fail it.

For each claim of MODEL.md §11 and each of its sub-criteria (ids ``claim.n``):

* its **kind** (:mod:`rattle_sweep.criteria`: test / consistency / by construction);
* its **margin**: the amplitude-scale interval around 1.0× over which it holds
  (:mod:`rattle_sweep.margins`, 0.5×–2×, bisection to 1 %); *holds* needs the
  interval to contain 0.9×–1.1×;
* the **unknowns varied**: 8 seeded phase sets of the excitation orders,
  viscosity ×0.9 and ×1.1 at the paper's two points, and a Vogel law through the
  same two points instead of Walther: "holds in k of 11" (at 1.0×);
* the **reading settings varied** from the stored spectra (no re-run):
  smoothing 1/3, 1/6, 1/12 octave; prominence 6, 10, 14 dB; lower edge 100,
  150, 200 Hz, one at a time; and the analysis window ½× (the same runs with half
  the window: the first half of the 1× window, the integration being
  deterministic). A verdict that changes across them is *settings-dependent*;
* claim 3's band sub-criteria count only if the band estimate tracks the film
  mode (:func:`rattle_sweep.validation.band_tracking`); otherwise *not measurable*.

Only the studies a claim needs are run, once per (variant, scale): the cases are
content-hashed, so a rerun in the same folder is free.
"""

import json
import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import criteria, validation
from .margins import REL_TOL, Margin, margin, memoised
from .model import Solver

if TYPE_CHECKING:
    from .request import Progress

PHASE_SEEDS = tuple(range(1, 9))
HOLDS, FAILS, FRAGILE, DEPENDENT, UNMEASURABLE = (
    "holds", "fails", "fragile", "settings-dependent", "not measurable")
HALF_WINDOW = "window ½×"


def unknown_variants(gearbox: str = "pair") -> dict[str, dict[str, Any]]:
    """The 11 variants of the unknowns: ``{name: gearbox overrides}`` (MODEL.md §13)."""
    from .gearbox import read_gearbox_table
    from .lubricant import VOGEL_C_DEFAULT, vogel_through

    table, _ = read_gearbox_table(gearbox)
    lub, exc = table["lubricant"], table["excitation"]
    out: dict[str, dict[str, Any]] = {}
    for seed in PHASE_SEEDS:
        phases = np.random.default_rng(seed).uniform(0.0, 360.0, len(exc["orders"]))
        out[f"phases seed {seed}"] = {"excitation": {
            "phases_deg": [round(float(p), 3) for p in phases]}}
    for factor in (0.9, 1.1):
        out[f"viscosity ×{factor:g}"] = {"lubricant": {
            "viscosities_pa_s": [v * factor for v in lub["viscosities_pa_s"]]}}
    _, temps, etas = vogel_through(lub["temperatures_c"], lub["viscosities_pa_s"])
    out[f"Vogel (c = {VOGEL_C_DEFAULT:g} °C)"] = {"lubricant": {
        "law": "vogel", "temperatures_c": temps, "viscosities_pa_s": etas}}
    return out


@dataclass
class Runner:
    """Runs and judges the claims' studies, each (variant, scale) once.

    ``out``/<variant>/scale-<s>/<study>; ``overrides`` (a counter-case) are merged
    into every study's gearbox before a variant's.
    """

    out: Path
    solver: Solver = field(default_factory=Solver)
    jobs: int | None = None
    progress: "Progress | None" = None
    overrides: dict[str, Any] = field(default_factory=dict)
    claim9_window_s: float = validation.CLAIM9_WINDOW_S
    runs: int = 0  # study runs asked for (reruns of finished cases are free)

    def __post_init__(self) -> None:
        self.solver = self.solver or Solver()  # None: the defaults
        self._variants: dict[str, dict[str, Any]] = {"base": {}, **unknown_variants()}
        self._dirs: dict[tuple[str, float], dict[str, Path]] = {}

    def dirs(self, names: Sequence[str], variant: str = "base",
             scale: float = 1.0) -> dict[str, Path]:
        """``{study: directory}`` of ``names`` under ``variant`` at ``scale`` (run if new)."""
        from .gearbox import deep_merge

        solver = self.solver
        if variant == HALF_WINDOW:
            solver = solver.replaced(duration_s=solver.duration_s / 2.0)
            extra = {}
        else:
            extra = self._variants[variant]
        overrides = deep_merge(self.overrides, extra)
        key = (variant, round(scale, 9))
        have = self._dirs.setdefault(key, {})
        missing = [n for n in names if n not in have]
        if missing:
            self.runs += len(missing)
            folder = Path(self.out) / variant.replace(" ", "_") / f"scale-{scale:.6g}"
            have |= validation.run_studies(folder, missing, solver, self.jobs, self.progress,
                                           overrides, scale, self.claim9_window_s)
        return {n: have[n] for n in names}

    def outcome(self, claim: str, variant: str = "base", scale: float = 1.0,
                reading: validation.Reading = validation.DEFAULT_READING) -> validation.Outcome:
        """The claim's :class:`~rattle_sweep.validation.Outcome` under these settings."""
        return validation.judge(claim, self.dirs(validation.needs(claim), variant, scale),
                                reading)


@dataclass
class Record:
    """One claim or sub-criterion, as ``validate --json`` writes it."""

    level: str  # "claim" or "sub-criterion"
    id: str
    name: str
    kind: str
    verdict: str
    margin: list[float | None] | None
    margin_text: str
    variants_held: int
    variants_total: int
    settings_dependent: bool
    in_the_way: str
    why_kind: str = ""
    counter_case: str = ""
    paper: str = ""
    criterion: str = ""
    ours: str = ""
    numbers: dict[str, Any] = field(default_factory=dict)
    variants: dict[str, bool] = field(default_factory=dict)  # variant -> holds at 1.0×
    settings: dict[str, bool] = field(default_factory=dict)  # reading -> holds at 1.0×

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return dict(self.__dict__)


def _verdict(nominal: bool, dependent: bool, robust: bool, measurable: bool = True) -> str:
    if not measurable:
        return UNMEASURABLE
    if not nominal:
        return FAILS
    if dependent:
        return DEPENDENT
    return HOLDS if robust else FRAGILE


def judge_claim(runner: Runner, claim: str, margins: bool = True, variants: bool = True,
                settings: bool = True, tracking: "validation.Tracking | None" = None,
                rel_tol: float = REL_TOL) -> list[Record]:
    """Records of ``claim`` and each of its sub-criteria (the claim's record first)."""
    nominal = runner.outcome(claim)
    sids = list(nominal.checks)
    unmeasurable: set[str] = set()
    if claim == "3" and tracking is not None and not any(ok for ok, _, _ in tracking.values()):
        unmeasurable = set(criteria.BAND_SUBS)
    judged = [s for s in sids if s not in unmeasurable]

    def holds(sid_set: Collection[str], **kw: Any) -> bool:
        o = runner.outcome(claim, **kw)
        return all(o.checks.get(s, False) for s in sid_set)

    def margin_of(sid_set: Collection[str]) -> Margin | None:
        if not margins:
            return None
        return margin(memoised(lambda s: holds(sid_set, scale=s)), rel_tol)

    var_names = list(runner._variants)[1:] if variants else []
    var_out = {v: runner.outcome(claim, variant=v) for v in var_names}
    readings = validation.READINGS if settings and validation.reading_matters(claim) else {}
    set_out = {name: runner.outcome(claim, reading=r) for name, r in readings.items()}
    if settings:
        set_out[HALF_WINDOW] = runner.outcome(claim, variant=HALF_WINDOW)

    def record(level: str, sid: str, name: str, sid_set: Collection[str], kind: str,
               why: str = "", counter: str = "") -> Record:
        # A sub-criterion that is no test gets no margin of its own (the claim's covers
        # it): each search costs runs, and its edges tell nothing about the gears.
        search = level == "claim" or kind == criteria.TEST
        m = margin_of(sid_set) if search and sid_set else None
        held = {v: all(o.checks.get(s, False) for s in sid_set) for v, o in var_out.items()}
        seen = {k: all(o.checks.get(s, False) for s in sid_set) for k, o in set_out.items()}
        at_one = all(nominal.checks.get(s, False) for s in sid_set)
        dependent = any(v != at_one for v in seen.values())
        measurable = bool(sid_set)
        verdict = _verdict(at_one, dependent, m.holds if m else True, measurable)
        if level == "sub-criterion" and sid in unmeasurable:
            verdict = UNMEASURABLE
        way = _in_the_way(nominal, sid_set, m, seen, at_one, dependent)
        if verdict == UNMEASURABLE:
            way = "the band estimate does not track the film mode: " + "; ".join(
                f"{k}: {t}" for k, (_, t, _) in (tracking or {}).items() if k == "default")
        searched = "not searched" if margins else "margins not run"
        if margins and not search:
            searched = f"not searched ({kind})"
        return Record(level, sid, name, kind, verdict, m.as_list() if m else None,
                      m.text() if m else searched, sum(held.values()), len(held),
                      dependent, way, why, counter, numbers={}, variants=held, settings=seen)

    title, paper, crit = validation.CLAIM_TEXT[claim]
    kinds = [criteria.sub(s).kind for s in judged]  # a sub not measurable tells nothing
    claim_kind = criteria.TEST if criteria.TEST in kinds else (
        criteria.CONSISTENCY if criteria.CONSISTENCY in kinds else criteria.CONSTRUCTION)
    head = record("claim", claim, f"{claim} {title}", judged, claim_kind)
    head.paper, head.criterion, head.ours, head.numbers = paper, crit, nominal.ours, \
        nominal.numbers
    if unmeasurable:
        head.in_the_way = "; ".join(filter(None, (head.in_the_way, ", ".join(
            sorted(unmeasurable)) + " not measurable (the band does not track the mode)")))
    out = [head]
    for sid in sids:
        s = criteria.sub(sid)
        counter = _counter_of(s)
        r = record("sub-criterion", sid, s.name, [] if sid in unmeasurable else [sid],
                   s.kind, s.why, counter)
        out.append(r)
    return out


def _counter_of(s: criteria.Sub) -> str:
    if s.kind != criteria.TEST or "counter-case " not in s.why:
        return ""
    return s.why.split("counter-case ", 1)[1].split(" ", 1)[0]


def _in_the_way(nominal: validation.Outcome, sid_set: Collection[str], m: Margin | None,
                seen: dict[str, bool], at_one: bool, dependent: bool) -> str:
    parts = []
    failed = [s for s in sid_set if not nominal.checks.get(s, False)]
    if failed:
        parts.append("fails at 1.0×: " + ", ".join(f"{s} {criteria.sub(s).name}"
                                                   for s in failed))
    elif m is not None and not m.holds:
        parts.append(f"holds over {m.text()} only, not all of 0.9×–1.1×")
    if dependent:
        parts.append("changes with the reading: " + ", ".join(
            k for k, v in seen.items() if v != at_one))
    return "; ".join(parts)


def validate(runner: Runner, claims: Sequence[str] | None = None, margins: bool = True,
             variants: bool = True, settings: bool = True, rel_tol: float = REL_TOL,
             light: Collection[str] = ()) -> dict[str, Any]:
    """Every claim's records, the band-tracking result and the headline, as a dict.

    ``light``: claims judged without margin searches (their records say
    "margins not run"), for a run whose compute is short.
    """
    claims = claims or list(validation.CLAIM_TEXT)
    tracking = None
    if "3" in claims:
        tracking = validation.band_tracking(runner.dirs(("pair-tracking",)),
                                            validation.READINGS if settings else None)
    records = []
    for c in claims:
        full = c not in light
        records += judge_claim(runner, c, margins and full, variants, settings, tracking,
                               rel_tol)
    return {"headline": headline(records), "records": [r.as_dict() for r in records],
            "band_tracking": {k: {"tracks": ok, "text": t, **n}
                              for k, (ok, t, n) in (tracking or {}).items()}}


def headline(records: Sequence[Record]) -> str:
    """``k of n tests hold`` (sub-criteria of kind test), the rest counted apart."""
    subs = [r for r in records if r.level == "sub-criterion"]
    tests = [r for r in subs if r.kind == criteria.TEST and r.verdict != UNMEASURABLE]
    held = sum(r.verdict == HOLDS for r in tests)
    unmeasured = sum(r.kind == criteria.TEST and r.verdict == UNMEASURABLE for r in subs)
    others = {k: sum(r.kind == k for r in subs) for k in (criteria.CONSISTENCY,
                                                           criteria.CONSTRUCTION)}
    text = f"{held} of {len(tests)} tests hold"
    if unmeasured:
        text += f" ({unmeasured} more not measurable)"
    text += (f"; apart: {others[criteria.CONSISTENCY]} consistency and "
             f"{others[criteria.CONSTRUCTION]} by-construction sub-criteria")
    return text


COLUMNS = ("id", "criterion", "kind", "verdict", "margin", "variants held",
           "settings-dependent", "ours / numbers", "what stands in the way")


def markdown(result: dict[str, Any], note: str = "") -> str:
    """The table of ``validate``: one row per claim and sub-criterion, the JSON's columns."""
    def cell(text: object) -> str:
        return str(text).replace("|", "\\|").replace("\n", " ")

    lines = [f"**{result['headline']}**", "", "| " + " | ".join(COLUMNS) + " |",
             "|" + "---|" * len(COLUMNS)]
    for r in result["records"]:
        claim = r["level"] == "claim"
        name = f"**{r['name']}**" if claim else r["name"]
        ours = r["ours"] if claim else ""
        verdict = f"**{r['verdict']}**" if claim else r["verdict"]
        lines.append("| " + " | ".join(cell(x) for x in (
            r["id"], name, r["kind"], verdict, r["margin_text"],
            f"{r['variants_held']} of {r['variants_total']}",
            "yes" if r["settings_dependent"] else "no", ours, r["in_the_way"])) + " |")
    text = (note + "\n\n" if note else "") + "\n".join(lines) + "\n"
    if result.get("band_tracking"):
        text += "\nBand tracking (claim 3's band sub-criteria, MODEL.md §13):\n\n"
        for k, v in result["band_tracking"].items():
            text += f"* {k}: {'tracks' if v['tracks'] else 'does not track'} ({v['text']})\n"
    return text


def to_json(result: dict[str, Any]) -> str:
    """``validate --json``: the records as JSON (NaN as null)."""
    def clean(x: Any) -> Any:
        if isinstance(x, float) and math.isnan(x):
            return None
        if isinstance(x, dict):
            return {str(k): clean(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [clean(v) for v in x]
        if isinstance(x, np.generic):
            return clean(x.item())
        return x

    return json.dumps(clean(result), indent=1, ensure_ascii=False)
