"""The paper's results (MODEL.md §11) as computed sub-criteria: the judges of ``validate``.

Runs the cases behind each claim through the sweep engine (cached and
resumable: the case ids are content hashes), reads the Parquet results back and
applies each claim's sub-criteria (ids ``claim.n``, :mod:`rattle_sweep.criteria`
says what each can tell). A judge returns one :class:`Outcome` per claim; how the
outcomes are weighed (amplitude margins, the unknowns varied, the reading
settings varied) is :mod:`rattle_sweep.verdicts`.

Every spectral reading (the band's smoothing, its prominence rule, the lower
edge of the band search and of claim 3's "strongest above 150 Hz") is a
:class:`Reading`, so that the verdicts can be re-read from the stored spectra
under other settings without re-running anything (MODEL.md §13).
"""

import functools
import math
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .peaks import (
    RESONANCE_BAND_HZ,
    SMOOTHING_OCTAVES,
    band_sideband_orders,
    labelled_peaks,
    line_tolerance_hz,
    resonance_band,
    strongest_peaks,
)
from .reference import PAPER_TEMPERATURES_C, RATTLE_RR
from .request import CaseSpec, Grid, RunOptions, run_study
from .study import builtin_study, read_study

if TYPE_CHECKING:
    import pandas as pd

    from .model import Solver
    from .request import Progress

Dirs = Mapping[str, Path]  # study name -> its result folder
Filter = list[tuple[str, str, Any]]  # storage.load's filters

# Each claim's numbers, written once: its study points and the thresholds its judge
# compares against. The criterion texts (CLAIM_TEXT, criteria.SUBS' names) are formatted
# from them (tests/test_facts_once.py reads this module for literals elsewhere).
PAPER_C, PAPER_24_C = PAPER_TEMPERATURES_C  # the paper's 39.4 °C and 24.2 °C comparisons
COLD_C, HOT_C, STEP_C = 20.0, 80.0, 10.0  # claims 1-3: the pair's grid, 20:80:10 °C
PAIR_GRID_C = tuple(COLD_C + STEP_C * k for k in range(round((HOT_C - COLD_C) / STEP_C) + 1))
PAIR_TEMPS = tuple(sorted({*PAIR_GRID_C, PAPER_C}))
NOMINAL = 1.0
RATTLE = RATTLE_RR  # RR (and SR) above this: the wheel rattles (claims 1, 7, 8)
SPEARMAN_MIN = 0.9  # claim 1: RR max rises with the temperature
FILM_PP_COLD_UM = (2.0, 5.0)  # claim 2: the film's peak-to-peak at 20 °C (the paper's ≈ 3)
FILM_PP_HOT_UM = 10.0  # ... and above this at 80 °C
CLAIM3_BAND_HZ = (150.0, 600.0)  # claim 3: the band centre at 39.4 °C (the paper's ≈ 261)
BAND_TOLERANCE = 0.3  # claim 3: band centre within ±30 % of the film mode
CLAIM4_ORDERS = (2, 4, 6, 8)  # claim 4: the engine orders present
CLAIM4_SIDEBANDS = (-1, 1)  # ... and the mesh line's first sidebands (× the crank frequency)
PRESENT_DB = 40.0  # claim 4: a line is present within this many dB of its reference
PRESENT_DB_RATIO = 10 ** (-PRESENT_DB / 20)  # ... as an amplitude ratio
PEAK_BINS = 2  # claim 4: a line is a peak, the largest within ± this many bins
MIN_LINE_HZ = 5.0  # the strongest line and the casing peaks are looked for above this
BACKLASHES_UM = (79.0, 150.0)  # claim 5: the pair at 20 °C, backlash from and to
RR_CHANGE_MAX = 0.2  # claim 5: |ΔRR max| at most 20 %
CLEARANCES_UM = (10.0, 60.0)  # claim 6: the pair at 20 °C, journal clearance from and to
HARMONIC = 3  # claim 6: the mesh harmonic compared with the fundamental
CLAIM7_NAMED = ("W1", "W4", "W6")  # the wheels the paper's 39.4 °C comparison names
CLAIM8_SR_ABOVE = ("WR",)  # claim 8: exactly these wheels have SR > 1 at 24.2 °C
# Claim 9 separates WR's 108.33 Hz mesh line from order 8 (106.67 Hz): 1.67 Hz
# apart. A 4.8 s window has 0.21 Hz bins, so the Hann-windowed lines (± 2 bins)
# are 8 bins apart and resolved.
CLAIM9_WINDOW_S = 4.8
CLAIM9_TOP = 10  # the mesh line must be among this many strongest peaks
RANK_SEARCH = 50  # ... searched among this many (a rank beyond: "> 50")
CLAIM9_JUDGED = ("W2", "W4")  # the wheels whose spectra the paper shows (figs. 14-16)
MODE_RANGE_HZ = (100.0, 600.0)  # claim 9: W2's and W4's modes (the paper's 198, 266 Hz)
LATERAL_MIN_HZ = 1000.0  # claim 9: the lowest lateral (shaft) mode above this
CLAIM10_TOP = 20  # claim 10: a line is among this many strongest casing peaks
CLAIM10_TOLERANCE = 0.05  # ... within 5 % of its frequency
CLAIM10_SENSORS = ("in_bearing", "s2_bearing")  # the paper's accelerometers (1), (2)
CLAIM10_ORDERS = ((2, 26), (4, 52), (6, 80))  # claim 10: engine orders, the paper's Hz
HIGH_CONTENT_HZ = 1000.0  # claim 10: a peak above this among the strongest
# The band-tracking test (MODEL.md §13): the pair at 39.4 °C with its journal
# clearance moved so that the film mode (∝ 1/C) moves by -30 % and +30 %.
TRACKING_CLEARANCES_UM = (50.0, 35.0, 27.0)
TRACKING_TOLERANCE = 0.10  # band ratio within ±10 % of the mode ratio


@dataclass(frozen=True)
class Reading:
    """How a spectrum is read: none of these is the paper's (MODEL.md §13)."""

    octaves: float = SMOOTHING_OCTAVES  # the band envelope's smoothing width
    prominence_db: float = 10.0  # a band stands this far above the envelope's median
    lower_edge_hz: float = RESONANCE_BAND_HZ[0]  # band search and claim 3's "above 150 Hz"

    def band(self, freq_hz: np.ndarray, amplitude: np.ndarray, mesh_hz: Sequence[float],
             crank_hz: float, sidebands: Sequence[int]) -> float:
        """The resonance band's centre [Hz] under this reading (nan: no band)."""
        return resonance_band(freq_hz, amplitude, mesh_hz, crank_hz, sidebands,
                              band=(self.lower_edge_hz, RESONANCE_BAND_HZ[1]),
                              octaves=self.octaves,
                              min_prominence=10 ** (self.prominence_db / 20.0))[0]

    def text(self) -> str:
        """E.g. ``1/6 octave, 10 dB, 150 Hz``."""
        return (f"1/{1 / self.octaves:.0f} octave, {self.prominence_db:g} dB, "
                f"{self.lower_edge_hz:g} Hz")


DEFAULT_READING = Reading()
# One setting varied at a time from the default (MODEL.md §13).
READINGS = {"default": DEFAULT_READING,
            "smoothing 1/3 octave": Reading(octaves=1 / 3),
            "smoothing 1/12 octave": Reading(octaves=1 / 12),
            "prominence 6 dB": Reading(prominence_db=6.0),
            "prominence 14 dB": Reading(prominence_db=14.0),
            "lower edge 100 Hz": Reading(lower_edge_hz=100.0),
            "lower edge 200 Hz": Reading(lower_edge_hz=200.0)}


@dataclass(frozen=True)
class Outcome:
    """One claim under one setting: what we got, each sub-criterion, and the numbers."""

    ours: str
    checks: dict[str, bool]  # sub-criterion id -> bool
    numbers: dict[str, Any] = field(default_factory=dict)  # name -> value, for --json

    @property
    def holds(self) -> bool:
        """Every sub-criterion holds."""
        return all(self.checks.values())

    @property
    def failed(self) -> list[str]:
        """The ids of the sub-criteria that do not hold."""
        return [name for name, ok in self.checks.items() if not ok]


Judge = Callable[[Dirs, Reading], dict[str, Outcome]]  # a group of claims' judge
Tracking = dict[str, tuple[bool, str, dict[str, Any]]]  # band_tracking: reading -> result


def _requests(solver: "Solver | None",
              claim9_window_s: float = CLAIM9_WINDOW_S) -> dict[str, tuple[CaseSpec, Grid]]:
    """Every validation study at the calibrated amplitudes, ``{name: (CaseSpec, Grid)}``.

    Each is a request of :mod:`rattle_sweep.request` named by its study: what a
    claim holds fixed is the spec's ``fixed`` value, what it varies the grid's axis.
    """
    from .model import Solver

    solver = solver or Solver()
    fig16 = read_study(builtin_study("fig16"))
    long = solver.replaced(duration_s=max(solver.duration_s, claim9_window_s))

    def study(name: str, gearbox: str, axes: dict[str, list[float]],
              fixed: dict[str, float] | None = None, at: "Solver" = solver,
              overrides: dict[str, Any] | None = None) -> tuple[CaseSpec, Grid]:
        return (CaseSpec(gearbox, fixed=fixed or {}, solver=at,
                         gearbox_overrides=overrides or {}, name=name), Grid(axes))

    return {
        "pair-temperature": study("pair-temperature", "pair",
                                  {"temperature_c": list(PAIR_TEMPS)}),
        "pair-backlash": study("pair-backlash", "pair", {"backlash_um": list(BACKLASHES_UM)},
                               {"temperature_c": COLD_C}),
        "pair-clearance": study("pair-clearance", "pair",
                                {"journal_clearance_um": list(CLEARANCES_UM)},
                                {"temperature_c": COLD_C}),
        "pair-tracking": study("pair-tracking", "pair",
                               {"journal_clearance_um": list(TRACKING_CLEARANCES_UM)},
                               {"temperature_c": PAPER_C}),
        "transaxle-39.4": study("transaxle-39.4", "transaxle", {"temperature_c": [PAPER_C]}),
        "transaxle-24.2": study("transaxle-24.2", "transaxle", {"temperature_c": [PAPER_24_C]},
                                overrides=fig16.gearbox_overrides),
        "transaxle-39.4-long": study("transaxle-39.4-long", "transaxle",
                                     {"temperature_c": [PAPER_C]}, at=long),
    }


def _merge(base: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    from .gearbox import deep_merge

    return deep_merge(base, extra)


def study_names() -> list[str]:
    """Names of the validation studies."""
    return list(_requests(None))


def study_requests(names: Collection[str], solver: "Solver | None" = None,
                   overrides: Mapping[str, Any] | None = None, scale: float = NOMINAL,
                   claim9_window_s: float = CLAIM9_WINDOW_S) -> dict[str, tuple[CaseSpec, Grid]]:
    """The requests of the studies ``names``: ``{name: (CaseSpec, Grid)}``.

    ``overrides`` are merged into every study's gearbox (a counter-case, a
    variant of the unknowns); ``scale`` multiplies the excitation amplitudes
    (all orders together, on top of any ``excitation.scale`` of the overrides).
    At 1.0× without overrides the cases are those of a plain run.
    ``claim9_window_s``: the window of claim 9's long study (shorter for quick runs).
    """
    extra = dict(overrides or {})
    if scale != NOMINAL:
        own = extra.get("excitation", {}).get("scale", 1.0)
        extra = _merge(extra, {"excitation": {"scale": own * scale}})
    out = {}
    for name, (spec, grid) in _requests(solver, claim9_window_s).items():
        if name not in names:
            continue
        if extra:
            spec = replace(spec, gearbox_overrides=_merge(spec.gearbox_overrides, extra))
        out[name] = (spec, grid)
    return out


def run_studies(out_dir: str | Path, names: Collection[str], solver: "Solver | None" = None,
                jobs: int | None = None, progress: "Progress | None" = None,
                overrides: Mapping[str, Any] | None = None, scale: float = NOMINAL,
                claim9_window_s: float = CLAIM9_WINDOW_S) -> dict[str, Path]:
    """Run (or reuse) the studies ``names`` in ``out_dir``; returns ``{name: directory}``.

    Each study is one :func:`rattle_sweep.request.run_study` of its request
    (:func:`study_requests`, which says what ``overrides``, ``scale`` and
    ``claim9_window_s`` do) into ``out_dir/<name>``. Ctrl-C raises
    :class:`rattle_sweep.design.Interrupted`, every finished case kept (the next
    study does not start).
    """
    dirs = {}
    for name, (spec, grid) in study_requests(names, solver, overrides, scale,
                                             claim9_window_s).items():
        dirs[name] = Path(out_dir) / name
        run_study(spec, grid, RunOptions(out=dirs[name], jobs=jobs, progress=progress))
    return dirs


def run_cases(out_dir: str | Path, solver: "Solver | None" = None, jobs: int | None = None,
              progress: "Progress | None" = None, only: Collection[str] | None = None,
              gearbox_overrides: Mapping[str, Any] | None = None,
              scales: Iterable[float] = (NOMINAL,)) -> dict[float, dict[str, Path]]:
    """:func:`run_studies` at each of ``scales``: ``{scale: {name: directory}}``."""
    names = study_names() if only is None else [n for n in study_names() if n in only]
    return {s: run_studies(Path(out_dir) / f"scale-{s:g}", names, solver, jobs, progress,
                           gearbox_overrides, s) for s in scales}


def _load(directory: str | Path, dataset: str, filters: Filter | tuple[()] = ()) -> "pd.DataFrame":
    """A dataset of this run's cases only: the ids ``sweep.toml`` lists.

    A study folder may also hold cases of earlier runs (another window, another
    code version); they are never judged.
    """
    from .storage import load

    toml = Path(directory) / "sweep.toml"
    ids = _run_ids(toml, toml.stat().st_mtime_ns)
    return load(directory, dataset, filters=[("case_id", "in", list(ids)), *filters])


@functools.lru_cache(maxsize=64)
def _run_ids(toml: Path, mtime_ns: int) -> tuple[str, ...]:
    """The case ids a ``sweep.toml`` lists, read once per version of the file."""
    from .readers import read_toml

    return tuple(read_toml(toml, "validate").get("case_ids", []))


def _metrics(directory: str | Path) -> "pd.DataFrame":
    return _load(directory, "metrics")


def _spectrum(directory: str | Path, case_filter: Filter,
              channel: str) -> tuple[np.ndarray, np.ndarray]:
    s = _load(directory, "spectra", filters=[("channel", "==", channel)] + case_filter)
    s = s.sort_values("freq_hz")
    return s.freq_hz.to_numpy(), s.amplitude.to_numpy()


def _pair_lines(directory: str | Path) -> tuple[list[float], float]:
    """W5's mesh fundamental(s) and the crank frequency [Hz], from the stored ``lines``."""
    lines = _load(directory, "lines", filters=[("wheel", "==", "W5")])
    first = lines[lines.case_id == lines.case_id.iloc[0]]
    meshes = first.freq_hz[first.kind.isin(("mesh", "driven_mesh"))]
    return list(meshes), float(first.freq_hz[first.kind == "crank"].iloc[0])


def _stored_lines(directory: str | Path, kind: str) -> "pd.DataFrame":
    return _load(directory, "lines", filters=[("kind", "==", kind)])


def _case_filter(column: str, value: float) -> Filter:
    return [(column, "==", value)]


def _hz(value: float) -> str:
    return "none" if math.isnan(value) else f"{value:.0f} Hz"


def _rr_stats(m: "pd.DataFrame", key: object) -> str:
    """``RR max / p99 / fraction > 1`` of one metrics row, for the ours column."""
    return (f"{m.rr_max[key]:.2f} (p99 {m.rr_p99[key]:.2f}, "
            f"{m.rr_frac_above_1[key]:.1%} > 1)")


def _pair_band(directory: str | Path, case_filter: Filter, reading: Reading) -> float:
    """W5's resonance band under ``reading``, recomputed from the stored spectrum [Hz]."""
    mesh, crank = _pair_lines(directory)
    orders = sorted(set(_stored_lines(directory, "excitation_order").order))
    f, a = _spectrum(directory, case_filter, "W5.accel")
    return reading.band(f, a, mesh, crank, band_sideband_orders(orders))


def _f(value: Any) -> float | None:
    """A number for JSON (nan as None)."""
    value = float(value)
    return None if math.isnan(value) else value


def _claims_1_2(dirs: Dirs, reading: Reading = DEFAULT_READING) -> dict[str, Outcome]:
    from scipy.stats import spearmanr

    pt = _metrics(dirs["pair-temperature"]).set_index("temperature_c")
    rr = pt["rr_max"]
    grid = list(PAIR_GRID_C)
    rho = spearmanr(grid, [rr[t] for t in grid]).statistic
    one = Outcome(
        f"RR max {_rr_stats(pt, COLD_C)} at {COLD_C:g} °C, {_rr_stats(pt, HOT_C)} at "
        f"{HOT_C:g} °C; Spearman {rho:.2f}",
        {"1.1": bool(rr[COLD_C] < RATTLE), "1.2": bool(rr[HOT_C] > RATTLE),
         "1.3": bool(rho >= SPEARMAN_MIN)},  # a NaN rho (flat RR) fails
        {"rr_max": {f"{t:g}": _f(rr[t]) for t in PAIR_TEMPS}, "spearman": _f(rho)})
    pp20, pp80 = pt["h_drive_pp_um"][COLD_C], pt["h_drive_pp_um"][HOT_C]
    low, high = FILM_PP_COLD_UM
    two = Outcome(f"{pp20:.2f} µm ({COLD_C:g} °C), {pp80:.1f} µm ({HOT_C:g} °C)",
                  {"2.1": bool(low <= pp20 <= high), "2.2": bool(pp80 > FILM_PP_HOT_UM)},
                  {"film_pp_um_20c": _f(pp20), "film_pp_um_80c": _f(pp80)})
    return {"1": one, "2": two}


def _claim3(dirs: Dirs, reading: Reading = DEFAULT_READING,
            tracking: object = None) -> dict[str, Outcome]:
    d = dirs["pair-temperature"]
    mesh, crank = _pair_lines(d)
    orders = sorted(set(_stored_lines(d, "excitation_order").order))
    f20, a20 = _spectrum(d, _case_filter("temperature_c", COLD_C), "W5.accel")
    top20 = labelled_peaks(f20, a20, mesh, crank, count=1, fmin=reading.lower_edge_hz)[0]
    f39, a39 = _spectrum(d, _case_filter("temperature_c", PAPER_C), "W5.accel")
    top39 = labelled_peaks(f39, a39, mesh, crank, count=1)[0]
    top39_order = top39[0] / crank
    is_exc_order = top39[2] == "order" and any(
        abs(top39[0] - k * crank) <= line_tolerance_hz(f39[1] - f39[0]) for k in orders)
    m = _metrics(d).set_index("temperature_c")
    mode39 = m.film_mode_hz[PAPER_C]
    band39 = _pair_band(d, _case_filter("temperature_c", PAPER_C), reading)
    band80 = _pair_band(d, _case_filter("temperature_c", HOT_C), reading)
    near_mode = abs(band39 / mode39 - 1.0) <= BAND_TOLERANCE if mode39 > 0 else False
    low, high = CLAIM3_BAND_HZ
    return {"3": Outcome(
        f"{COLD_C:g} °C: strongest > {reading.lower_edge_hz:g} Hz {top20[0]:.1f} Hz "
        f"({top20[2]}); {PAPER_C:g} °C: strongest {top39[0]:.1f} Hz ({top39[2]}, order "
        f"{top39_order:.2f}), band {_hz(band39)} vs film mode {_hz(mode39)} "
        f"({band39 / mode39 - 1.0:+.0%}); {HOT_C:g} °C: band {_hz(band80)}",
        {"3.1": top20[2] == "mesh", "3.2": bool(is_exc_order),
         "3.3": bool(low <= band39 <= high), "3.4": bool(near_mode),
         "3.5": bool(band80 < band39)},
        {"strongest_20c_hz": top20[0], "strongest_20c_label": top20[2],
         "strongest_39c_hz": top39[0], "strongest_39c_label": top39[2],
         "band_39c_hz": _f(band39), "film_mode_39c_hz": _f(mode39), "band_80c_hz": _f(band80)})}


def _claim4(dirs: Dirs, reading: Reading = DEFAULT_READING) -> dict[str, Outcome]:
    d = dirs["pair-temperature"]
    mesh, crank = _pair_lines(d)
    f, a = _spectrum(d, _case_filter("temperature_c", PAPER_C), "W5.accel")
    strongest = a[f > MIN_LINE_HZ].max()
    mesh_line = a[int(np.argmin(np.abs(f - mesh[0])))]

    def present(target: float, reference: float) -> bool:
        # A line is present when it is a peak within PRESENT_DB of its reference line: every
        # integer order has *some* line in a periodic response, so mere existence is no test.
        i = int(np.argmin(np.abs(f - target)))
        window = a[max(0, i - PEAK_BINS):i + PEAK_BINS + 1]
        return bool(a[i] >= window.max() and a[i] >= PRESENT_DB_RATIO * reference)

    checks = {f"4.{n}": present(k * crank, strongest) for n, k in enumerate(CLAIM4_ORDERS, 1)}
    checks |= {f"4.{n}": present(mesh[0] + s * crank, mesh_line)
               for n, s in enumerate(CLAIM4_SIDEBANDS, len(CLAIM4_ORDERS) + 1)}
    level = {k: a[int(np.argmin(np.abs(f - k * crank)))] / strongest for k in CLAIM4_ORDERS}
    sides = {s: a[int(np.argmin(np.abs(f - mesh[0] - s * crank)))] / mesh_line
             for s in CLAIM4_SIDEBANDS}
    return {"4": Outcome(
        "orders " + ", ".join(f"{k}: {20 * np.log10(v):.0f} dB" for k, v in level.items())
        + " re the strongest; sidebands " + ", ".join(f"{s:+d}: {20 * np.log10(v):.0f} dB"
                                                      for s, v in sides.items())
        + " re the mesh line", checks,
        {"order_db": {str(k): _f(20 * np.log10(v)) for k, v in level.items()},
         "sideband_db": {f"{s:+d}": _f(20 * np.log10(v)) for s, v in sides.items()}})}


def _claim5(dirs: Dirs, reading: Reading = DEFAULT_READING) -> dict[str, Outcome]:
    pb = _metrics(dirs["pair-backlash"]).set_index("backlash_um")["rr_max"]
    small, large = BACKLASHES_UM
    change = abs(pb[large] / pb[small] - 1.0)
    return {"5": Outcome(f"RR max {pb[small]:.3f} -> {pb[large]:.3f} ({change:+.1%})",
                         {"5.1": bool(change <= RR_CHANGE_MAX)},
                         {f"rr_max_{small:g}um": _f(pb[small]),
                          f"rr_max_{large:g}um": _f(pb[large])})}


def _claim6(dirs: Dirs, reading: Reading = DEFAULT_READING) -> dict[str, Outcome]:
    d = dirs["pair-clearance"]
    mesh, _ = _pair_lines(d)
    m = _metrics(d).set_index("journal_clearance_um")
    ratio: dict[float, float] = {}
    band: dict[float, float] = {}
    for c in CLEARANCES_UM:
        f, a = _spectrum(d, _case_filter("journal_clearance_um", c), "W5.accel")
        ratio[c] = (a[np.argmin(np.abs(f - HARMONIC * mesh[0]))]
                    / a[np.argmin(np.abs(f - mesh[0]))])
        band[c] = _pair_band(d, _case_filter("journal_clearance_um", c), reading)
    small, large = CLEARANCES_UM

    def each(values: Mapping[float, float]) -> dict[str, float | None]:
        return {f"{c:g}": _f(values[c]) for c in CLEARANCES_UM}

    return {"6": Outcome(
        f"band {_hz(band[small])} -> {_hz(band[large])} (film mode "
        f"{_hz(m.film_mode_hz[small])} -> {_hz(m.film_mode_hz[large])}); "
        f"{ordinal(HARMONIC)}/1st mesh harmonic {ratio[small]:.2f} -> {ratio[large]:.2f}",
        {"6.1": bool(band[small] > band[large]), "6.2": bool(ratio[small] > ratio[large])},
        {"band_hz": each(band), "film_mode_hz": each(m.film_mode_hz),
         "third_over_first": each(ratio)})}


def ordinal(n: int) -> str:
    """``1st``, ``2nd``, ``3rd``, ``4th`` ... (up to 20th)."""
    return f"{n}{ {1: 'st', 2: 'nd', 3: 'rd'}.get(n, 'th')}"


def _wheel_table(m: "pd.DataFrame") -> dict[str, dict[str, float | None]]:
    return {w: {"rr_max": _f(m.rr_max[w]), "sr_max": _f(m.sr_max[w])} for w in m.index}


def _claim7(dirs: Dirs, reading: Reading = DEFAULT_READING) -> dict[str, Outcome]:
    m39 = _metrics(dirs["transaxle-39.4"]).set_index("wheel")
    rattles, *calm = CLAIM7_NAMED  # the paper: of these, only the first rattles
    every = "; every wheel RR/SR: " + ", ".join(
        f"{w} {m39.rr_max[w]:.2f}/{m39.sr_max[w]:.2f}" for w in m39.index)
    seven = Outcome(
        "RR max " + ", ".join(f"{w} {_rr_stats(m39, w)}" for w in CLAIM7_NAMED)
        + "; SR max " + ", ".join(f"{w} {m39.sr_max[w]:.2f}" for w in CLAIM7_NAMED)
        + every + f" (the paper speaks of {', '.join(CLAIM7_NAMED)} only)",
        {"7.1": bool(m39.rr_max[rattles] > RATTLE),
         **{f"7.{n}": bool(m39.rr_max[w] <= RATTLE) for n, w in enumerate(calm, 2)},
         **{f"7.{n}": bool(m39.sr_max[w] < RATTLE)
            for n, w in enumerate(CLAIM7_NAMED, len(CLAIM7_NAMED) + 1)}},
        {"wheels": _wheel_table(m39), "paper_names": list(CLAIM7_NAMED)})
    return {"7": seven}


def _claim8(dirs: Dirs, reading: Reading = DEFAULT_READING) -> dict[str, Outcome]:
    m24 = _metrics(dirs["transaxle-24.2"]).set_index("wheel")
    sr_above = [w for w in m24.index if m24.sr_max[w] > RATTLE]
    eight = Outcome(
        f"RR max W1 {_rr_stats(m24, 'W1')}, WR {_rr_stats(m24, 'WR')}; SR max W1 "
        f"{m24.sr_max['W1']:.2f}, WR {m24.sr_max['WR']:.2f}; SR > {RATTLE:g}: "
        f"{', '.join(sr_above) or 'none'}",
        {"8.1": bool(m24.rr_max["W1"] > RATTLE), "8.2": bool(m24.rr_max["WR"] > RATTLE),
         "8.3": sr_above == list(CLAIM8_SR_ABOVE)},
        {"wheels": _wheel_table(m24), "sr_above_1": sr_above})
    return {"8": eight}


def mesh_line_rank(freq_hz: np.ndarray, amplitude: np.ndarray, mesh_hz: float, crank_hz: float,
                   search: int = RANK_SEARCH) -> int | None:
    """Rank (1 = strongest) of the mesh line among the spectrum's peaks; None beyond ``search``."""
    bin_hz = freq_hz[1] - freq_hz[0]
    top = labelled_peaks(freq_hz, amplitude, [mesh_hz], crank_hz, count=search)
    for rank, (f, _, _) in enumerate(top, 1):
        if abs(f - mesh_hz) <= line_tolerance_hz(bin_hz):
            return rank
    return None


def _own_modes(directory: str | Path) -> dict[str, float]:
    """``{body: lowest undamped mode [Hz]}`` from a study's stored ``modes`` dataset."""
    out: dict[str, float] = {}
    for m in _load(directory, "modes").sort_values("mode").itertuples():
        out.setdefault(m.dominant, m.frequency_hz)
    return out


def claim10_lines(dirs: Dirs, key: str) -> list[tuple[str, float, str]]:
    """The lines claim 10 looks for in one study's casing spectra: ``[(name, Hz, paper)]``.

    ``key`` is ``"39.4"`` (the paper's fig. 13) or ``"24.2"`` (fig. 17). Engine
    orders 2, 4, 6; the 4th wheel's line: its linearised film mode (the paper
    explains its 240 Hz line by the 4th wheel's response and its 350 Hz line at
    24.2 °C by the 4th pair's natural frequency; the model's W4 mode is
    calibrated to the paper's 266 Hz, claim 9); at 39.4 °C the 1st mesh's 2nd
    harmonic and the 4th-6th mesh lines, at 24.2 °C the 1st mesh's 4th harmonic
    (the paper's 684 Hz).
    """
    d = dirs[f"transaxle-{key}"]
    lines = _load(d, "lines")
    mesh = lines[lines.kind == "mesh"].set_index("label").freq_hz
    crank = float(lines.freq_hz[lines.kind == "crank"].iloc[0])
    w4_hz = _own_modes(d).get("W4", math.nan)
    out = [(f"order {k}", k * crank, f"{p} Hz") for k, p in CLAIM10_ORDERS]
    if key == f"{PAPER_C:g}":
        out.append(("W4's mode", w4_hz, "240 Hz"))
        out.append(("1st mesh × 2", 2 * mesh["1st"], "≈ 347-350 Hz"))
        out.append(("5th mesh", mesh["5th"], "466 Hz"))
        out.append(("4th/6th mesh", mesh["4th"], "506 Hz"))
    else:
        out.append(("W4's mode", w4_hz, "350 Hz"))
        out.append(("1st mesh × 4", 4 * mesh["1st"], "684 Hz"))
    return out


def casing_peaks(directory: str | Path, sensor: str) -> tuple[np.ndarray, np.ndarray]:
    """``(freq, peak indices, strongest first)`` of a study's casing spectrum at ``sensor``."""
    f, a = _spectrum(directory, [], f"casing.{sensor}.accel")
    return f, strongest_peaks(f, a, f.size, fmin=MIN_LINE_HZ)


def line_rank(freq_hz: np.ndarray, peak_idx: np.ndarray, line_hz: float,
              tolerance: float = CLAIM10_TOLERANCE) -> int | None:
    """Rank (1 = strongest) of the first peak within ``tolerance`` of ``line_hz``, or None."""
    if not line_hz > 0:
        return None
    near = np.nonzero(np.abs(freq_hz[peak_idx] - line_hz) <= tolerance * line_hz)[0]
    return int(near[0]) + 1 if near.size else None


def _claim9(dirs: Dirs, reading: Reading = DEFAULT_READING) -> dict[str, Outcome]:
    spectra = _load(dirs["transaxle-39.4-long"], "spectra")
    lines = _load(dirs["transaxle-39.4-long"], "lines")
    ranks: dict[str, int | None] = {}
    for wheel in dict.fromkeys(lines.wheel):
        own = lines[lines.wheel == wheel]
        crank = float(own.freq_hz[own.kind == "crank"].iloc[0])
        fm = float(own.freq_hz[own.kind == "mesh"].iloc[0])  # the mesh driving the wheel
        s = spectra[spectra.channel == f"{wheel}.accel"].sort_values("freq_hz")
        ranks[wheel] = mesh_line_rank(s.freq_hz.to_numpy(), s.amplitude.to_numpy(), fm, crank)
    modes39 = _own_modes(dirs["transaxle-39.4-long"])
    modes24 = _own_modes(dirs["transaxle-24.2"])
    lateral = min((f for name, f in modes39.items() if "." in name), default=float("nan"))

    def top(wheel: str) -> bool:
        rank = ranks.get(wheel)
        return rank is not None and rank <= CLAIM9_TOP

    low, high = MODE_RANGE_HZ

    rank_text = ", ".join(f"{w} {r if r is not None else f'> {RANK_SEARCH}'}"
                          for w, r in ranks.items())
    return {"9": Outcome(
        f"mesh-line rank ({CLAIM9_WINDOW_S:g} s window; judged: "
        f"{', '.join(CLAIM9_JUDGED)}, the spectra the paper shows): {rank_text}; W2 "
        f"{modes39['W2']:.0f} Hz, W4 {modes39['W4']:.0f} -> {modes24['W4']:.0f} Hz; lowest "
        f"shaft mode {lateral:.0f} Hz",
        {"9.1": top("W2"), "9.2": top("W4"),
         "9.3": bool(low <= modes39["W2"] <= high and low <= modes39["W4"] <= high),
         "9.4": bool(modes39["W2"] < modes39["W4"]),
         "9.5": bool(modes39["W4"] < modes24["W4"]), "9.6": bool(lateral > LATERAL_MIN_HZ)},
        {"mesh_line_rank": ranks, "judged": list(CLAIM9_JUDGED),
         "mode_hz_39c": {"W2": _f(modes39["W2"]), "W4": _f(modes39["W4"])},
         "mode_hz_24c": {"W4": _f(modes24["W4"])}, "lowest_lateral_hz": _f(lateral)})}


def khz(hz: float) -> str:
    """``1 kHz``."""
    return f"{hz / 1e3:g} kHz"


def _claim10(dirs: Dirs, reading: Reading = DEFAULT_READING) -> dict[str, Outcome]:
    checks, found, numbers = {}, [], {}
    for key, figure in ((f"{PAPER_C:g}", "fig. 13"), (f"{PAPER_24_C:g}", "fig. 17")):
        lines = claim10_lines(dirs, key)
        d = dirs[f"transaxle-{key}"]
        every = {s: casing_peaks(d, s) for s in CLAIM10_SENSORS}
        ranks = []
        for name, hz, _ in lines:
            rank = {s: line_rank(f, idx, hz) for s, (f, idx) in every.items()}
            missing = [s for s, r in rank.items() if r is None or r > CLAIM10_TOP]
            checks[f"10.{key} {name}"] = not missing
            numbers[f"{key} {name}"] = {"hz": _f(hz), "rank": rank}
            ranks.append(f"{name} " + "/".join("-" if r is None else str(r)
                                               for r in rank.values()))
        high = [s for s, (f, idx) in every.items()
                if not np.any(f[idx[:CLAIM10_TOP]] > HIGH_CONTENT_HZ)]
        checks[f"10.{key} content > {khz(HIGH_CONTENT_HZ)}"] = not high
        present = sum(ok for k, ok in checks.items() if k.startswith(f"10.{key}"))
        found.append(f"{key} °C ({figure}): {present}/{len(lines) + 1} present at both sensors; "
                     "peak rank at in_bearing/s2_bearing: " + ", ".join(ranks))
    return {"10": Outcome(" | ".join(found), checks, numbers)}


def band_tracking(dirs: Dirs, readings: Mapping[str, Reading] | None = None) -> Tracking:
    """Does the band estimate follow the pair's film mode (MODEL.md §13)? Per reading.

    The ``pair-tracking`` study moves the journal clearance so that the film
    mode moves -30 % and +30 % at 39.4 °C; a reading tracks the mode when, both
    ways, the band centre's ratio to its unmoved value lies within ±10 % of the
    mode's ratio. Returns ``{reading name: (tracks, text, numbers)}``.
    """
    d = dirs["pair-tracking"]
    m = _metrics(d).set_index("journal_clearance_um")
    base = TRACKING_CLEARANCES_UM[1]
    out = {}
    for name, reading in (readings or READINGS).items():
        band = {c: _pair_band(d, _case_filter("journal_clearance_um", c), reading)
                for c in TRACKING_CLEARANCES_UM}
        rows, ok = [], True
        for c in TRACKING_CLEARANCES_UM:
            if c == base:
                continue
            mode_ratio = m.film_mode_hz[c] / m.film_mode_hz[base]
            band_ratio = band[c] / band[base]
            good = bool(abs(band_ratio / mode_ratio - 1.0) <= TRACKING_TOLERANCE)
            ok &= good
            rows.append(f"C {c:g} µm: mode ×{mode_ratio:.2f}, band ×{band_ratio:.2f}")
        numbers = {"clearance_um": list(TRACKING_CLEARANCES_UM),
                   "film_mode_hz": [_f(m.film_mode_hz[c]) for c in TRACKING_CLEARANCES_UM],
                   "band_hz": [_f(band[c]) for c in TRACKING_CLEARANCES_UM]}
        out[name] = (ok, f"band {' / '.join(_hz(band[c]) for c in TRACKING_CLEARANCES_UM)} "
                     f"at C {'/'.join(f'{c:g}' for c in TRACKING_CLEARANCES_UM)} µm; "
                     + "; ".join(rows), numbers)
    return out


def percent(fraction: float) -> str:
    """``30 %``."""
    return f"{fraction * 100:g} %"


def _claim_text() -> dict[str, tuple[str, str, str]]:
    """``{claim: (title, paper, criterion)}``: the paper's words, and ours from our numbers."""
    cold, hot, paper, paper24 = (f"{t:g}" for t in (COLD_C, HOT_C, PAPER_C, PAPER_24_C))
    rr = f"{RATTLE:g}"
    edge = f"{DEFAULT_READING.lower_edge_hz:g}"
    rattles, *calm = CLAIM7_NAMED
    nth = ordinal(HARMONIC)
    small, large = (f"{c:g}" for c in CLEARANCES_UM)
    return {
        "1": ("pair RR vs temperature", "RR < 1 at 20 °C, > 1 at 80 °C, rising",
              f"RR({cold}) < {rr} < RR({hot}); Spearman over {cold}:{hot}:{STEP_C:g} >= "
              f"{SPEARMAN_MIN:g}"),
        "2": ("pair film peak-to-peak", "≈ 3 µm at 20 °C, > 10 µm at 80 °C",
              f"{FILM_PP_COLD_UM[0]:g}-{FILM_PP_COLD_UM[1]:g} µm at {cold} °C; > "
              f"{FILM_PP_HOT_UM:g} µm at {hot} °C"),
        "3": ("pair spectra vs temperature",
              "20 °C: mesh line dominates above 150 Hz; 39.4 °C: orders dominate and a band "
              "appears (≈ 261 Hz); 80 °C: the band moves lower",
              f"{cold} °C: strongest > {edge} Hz is a mesh line; {paper} °C: strongest is an "
              f"excitation order, band centre in {CLAIM3_BAND_HZ[0]:g}-{CLAIM3_BAND_HZ[1]:g} Hz "
              f"and within ±{percent(BAND_TOLERANCE)} of the film mode; band({hot}) < "
              f"band({paper})"),
        "4": ("pair orders and sidebands", "orders 2, 4, 6, 8 (26.7-106.7 Hz); mesh ± 13.33 Hz",
              f"each a peak within {PRESENT_DB:g} dB of the strongest line (orders) or of the "
              f"mesh line (sidebands), at {paper} °C"),
        "5": (f"pair backlash {BACKLASHES_UM[0]:g} -> {BACKLASHES_UM[1]:g} µm",
              "little influence on RR", f"|ΔRR max| <= {percent(RR_CHANGE_MAX)}"),
        "6": (f"pair journal clearance {small} -> {large} µm",
              "band ≈ 1565 -> 249 Hz; 3rd mesh harmonic relatively stronger at 10 µm",
              f"band({small}) > band({large}) and {nth}/1st({small}) > "
              f"{nth}/1st({large})"),
        "7": (f"transaxle {paper} °C", "of W1, W4, W6 only W1 crosses RR = 1; all SR < 1",
              f"RR({rattles}) > {rr} >= {', '.join(f'RR({w})' for w in calm)}; SR < {rr} for "
              "all three (every wheel reported; the paper names these three)"),
        "8": (f"transaxle {paper24} °C", "W1 and WR cross RR = 1; only WR has SR > 1",
              f"RR(W1), RR(WR) > {rr}; the wheels with SR > {rr} are exactly "
              f"[{', '.join(CLAIM8_SR_ABOVE)}]"),
        "9": ("transaxle spectra and modes",
              "mesh line in the spectra of W2, W4 (figs. 14-16); W2, W4 modes 198, 266 Hz "
              "(39.4 °C); W4 266 -> 352 Hz at 24.2 °C; shaft modes > 1 kHz",
              f"W2's and W4's mesh line among their {CLAIM9_TOP} strongest peaks "
              f"({CLAIM9_WINDOW_S:g} s window; every other wheel's rank reported); "
              f"W2, W4 in {MODE_RANGE_HZ[0]:g}-{MODE_RANGE_HZ[1]:g} Hz, W2 < W4, W4 rises; "
              f"lowest lateral > {khz(LATERAL_MIN_HZ)}"),
        "10": ("transaxle casing spectra (assumed casing)",
               "39.4 °C (fig. 13): orders 26, 52, 80 Hz, W4's line (240 Hz; ours: its film "
               "mode), 1st mesh × 2 (≈ 347 Hz), mesh lines 466, 506 Hz, content > 1 kHz; "
               "24.2 °C (fig. 17): orders, W4's line (350 Hz), 1st mesh × 4 (684 Hz), content "
               "> 1 kHz",
               f"each line among the {CLAIM10_TOP} strongest peaks of both sensors' casing "
               f"spectra ({', '.join(CLAIM10_SENSORS)}) within {CLAIM10_TOLERANCE:.0%}; a "
               f"peak > {khz(HIGH_CONTENT_HZ)} among them"),
    }


# claim -> (title, paper, criterion); the order of the table.
CLAIM_TEXT = _claim_text()


def _claims_3_4(dirs: Dirs, reading: Reading = DEFAULT_READING) -> dict[str, Outcome]:
    return _claim3(dirs, reading) | _claim4(dirs, reading)


# The studies a group of claims needs, the function judging them, the claims it
# returns (each a miss when a case of its studies failed), and whether a reading
# setting can change it (the band, claim 3's lower edge).
CLAIMS = (
    (("pair-temperature",), _claims_1_2, ("1", "2"), False),
    (("pair-temperature",), _claims_3_4, ("3", "4"), True),
    (("pair-backlash",), _claim5, ("5",), False),
    (("pair-clearance",), _claim6, ("6",), True),
    (("transaxle-39.4",), _claim7, ("7",), False),
    (("transaxle-24.2",), _claim8, ("8",), False),
    (("transaxle-39.4-long", "transaxle-24.2"), _claim9, ("9",), False),
    (("transaxle-39.4", "transaxle-24.2"), _claim10, ("10",), False),
)


NOT_MODELLED: tuple[tuple[str, str, str], ...] = ()  # claims of MODEL.md §11 not judged (none)


def needs(claim: str) -> tuple[str, ...]:
    """The studies claim ``claim`` is judged on."""
    return next(n for n, _, keys, _ in CLAIMS if claim in keys)


def reading_matters(claim: str) -> bool:
    """Whether a reading setting (smoothing, prominence, lower edge) can change ``claim``."""
    return next(r for _, _, keys, r in CLAIMS if claim in keys)


def _not_ok(directories: Iterable[str | Path]) -> dict[str, str]:
    """``case_id: status`` of every case of these studies that did not finish ok."""
    bad: dict[str, str] = {}
    for d in directories:
        cases = _load(d, "cases")
        bad |= {r.case_id: r.status for r in cases.itertuples() if r.status != "ok"}
    return bad


def judge(claim: str, dirs: Dirs, reading: Reading = DEFAULT_READING) -> Outcome:
    """The outcome of ``claim`` from its studies' directories (``{name: dir}``).

    A claim any of whose cases did not finish ok is a miss of every sub-criterion
    (``"cases not ok"``), never judged on the cases that did.
    """
    studies, judge_group, keys, _ = next(c for c in CLAIMS if claim in c[2])
    sub = {n: dirs[n] for n in studies}
    bad = _not_ok(sub.values())
    if bad:
        text = ", ".join(f"{cid} {status}" for cid, status in bad.items())
        return Outcome(f"cases not ok: {text}", {"cases": False})
    key = tuple(sorted((n, str(d), (Path(d) / "sweep.toml").stat().st_mtime_ns)
                       for n, d in sub.items()))
    return _group(judge_group, key, reading)[claim]


@functools.lru_cache(maxsize=256)
def _group(judge_group: Judge, dirs_key: tuple[tuple[str, str, int], ...],
           reading: Reading) -> dict[str, Outcome]:
    """A judge's outcomes, once per version of its studies' results and reading."""
    return judge_group({n: Path(d) for n, d, _ in dirs_key}, reading)


def evaluate_claims(dirs: Dirs, reading: Reading = DEFAULT_READING) -> dict[str, Outcome]:
    """``{claim: Outcome}`` of every claim whose studies are in ``dirs`` (``{name: dir}``)."""
    return {k: judge(k, dirs, reading) for k in CLAIM_TEXT
            if all(n in dirs for n in needs(k))}
