"""The paper's results (MODEL.md §11) as computed verdicts: ``rattle-sweep validate``.

Runs the cases behind each claim through the sweep engine (so they are cached
and resumable) at 0.9×, 1.0× and 1.1× the calibrated excitation amplitudes
(``excitation.scale``, every order together), reads the Parquet results back
and applies each claim's criterion at each amplitude. A claim *holds* when its
criterion holds at all three, is *fragile* when it holds at 1.0× but not at
all three, and *differs* when it fails at 1.0× (MODEL.md §11 v3, robust
verdicts). Misses are reported with the nearest result and the sub-criterion
that stands in the way, never hidden.
"""

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .peaks import labelled_peaks, line_tolerance_hz, strongest_peaks
from .study import builtin_study, read_study
from .sweep import SweepSpec, execute

PAIR_TEMPS = (20.0, 30.0, 39.4, 40.0, 50.0, 60.0, 70.0, 80.0)
SCALES = (0.9, 1.0, 1.1)  # excitation amplitude factors of a robust verdict
NOMINAL = 1.0
MARGIN_LOW, MARGIN_HIGH = 0.8, 1.2  # calibration margins of MODEL.md §11
# Claim 9 separates WR's 108.33 Hz mesh line from order 8 (106.67 Hz): 1.67 Hz
# apart. A 4.8 s window has 0.21 Hz bins, so the Hann-windowed lines (± 2 bins)
# are 8 bins apart and resolved.
CLAIM9_WINDOW_S = 4.8
CLAIM9_TOP = 10  # the mesh line must be among this many strongest peaks
BAND_TOLERANCE = 0.3  # claim 3: band centre within ±30 % of the film mode
PRESENT_DB_RATIO = 0.01  # claim 4: a line is present within 40 dB of its reference
CLAIM10_TOP = 20  # claim 10: a line is among this many strongest casing peaks
CLAIM10_TOLERANCE = 0.05  # ... within 5 % of its frequency
CLAIM10_SENSORS = ("in_bearing", "s2_bearing")  # the paper's accelerometers (1), (2)


@dataclass(frozen=True)
class Outcome:
    """One claim at one excitation amplitude: what we got, and each sub-criterion."""

    ours: str
    checks: dict  # sub-criterion (readable) -> bool

    @property
    def holds(self):
        """Every sub-criterion holds."""
        return all(self.checks.values())

    @property
    def failed(self):
        """The sub-criteria that do not hold."""
        return [name for name, ok in self.checks.items() if not ok]


@dataclass
class Verdict:
    """One claim's outcome over the amplitudes it was run at."""

    claim: str
    paper: str
    criterion: str
    outcomes: dict = field(default_factory=dict)  # scale -> Outcome

    @property
    def nominal(self):
        """The outcome at the calibrated amplitudes (1.0×), or None."""
        return self.outcomes.get(NOMINAL)

    @property
    def ours(self):
        """What we got at 1.0×."""
        return self.nominal.ours if self.nominal else "not run"

    @property
    def holds(self):
        """Holds at 0.9×, 1.0× and 1.1× (a claim run at fewer amplitudes does not hold)."""
        return (set(SCALES) <= set(self.outcomes)
                and all(o.holds for o in self.outcomes.values()))

    @property
    def verdict(self):
        """``holds`` (every amplitude), ``fragile`` (1.0× only), ``differs``, or untested."""
        if self.nominal is None:
            return "not run"
        if self.holds:
            return "holds"
        if not self.nominal.holds:
            return "differs"
        if all(o.holds for o in self.outcomes.values()):
            return "holds at 1.0× (not run at ±10 %)"
        return "fragile"

    @property
    def amplitudes(self):
        """The criterion at each amplitude, e.g. ``0.9×: holds; 1.1×: fails``."""
        return "; ".join(f"{s:.1f}×: {'holds' if o.holds else 'fails'}"
                         for s, o in sorted(self.outcomes.items()))

    @property
    def in_the_way(self):
        """For a miss: the sub-criteria that fail, and at which amplitude."""
        if self.holds:
            return ""
        parts = []
        for s, o in sorted(self.outcomes.items()):
            if not o.holds:
                text = f"{s:.1f}×: " + "; ".join(o.failed)
                if s != NOMINAL:
                    text += f" ({o.ours})"
                parts.append(text)
        return " | ".join(parts)


def _specs(solver, scale):
    from .model import Solver

    solver = solver or Solver()
    fig16 = read_study(builtin_study("fig16"))
    long = solver.replaced(duration_s=max(solver.duration_s, CLAIM9_WINDOW_S))
    specs = {
        "pair-temperature": SweepSpec("pair-temperature", "pair",
                                      {"temperature_c": list(PAIR_TEMPS)}, solver),
        "pair-backlash": SweepSpec("pair-backlash", "pair", {"temperature_c": [20.0],
                                   "backlash_um": [79.0, 150.0]}, solver),
        "pair-clearance": SweepSpec("pair-clearance", "pair", {"temperature_c": [20.0],
                                    "journal_clearance_um": [10.0, 60.0]}, solver),
        "transaxle-39.4": SweepSpec("transaxle-39.4", "transaxle", {"temperature_c": [39.4]},
                                    solver),
        "transaxle-24.2": SweepSpec("transaxle-24.2", "transaxle", {"temperature_c": [24.2]},
                                    solver, gearbox_overrides=fig16.gearbox_overrides),
        "transaxle-39.4-long": SweepSpec("transaxle-39.4-long", "transaxle",
                                         {"temperature_c": [39.4]}, long),
    }
    if scale != NOMINAL:  # 1.0× leaves the table as it is: the same cases as a plain run
        for spec in specs.values():
            spec.gearbox_overrides = _merge(spec.gearbox_overrides,
                                            {"excitation": {"scale": scale}})
    return specs


def _merge(base, extra):
    from .gearbox import deep_merge

    return deep_merge(base, extra)


def study_names():
    """Names of the validation studies."""
    return list(_specs(None, NOMINAL))


def run_cases(out_dir, solver=None, jobs=None, progress=None, only=None,
              gearbox_overrides=None, scales=SCALES):
    """Run (or reuse) the cases the claims need; returns ``{scale: {name: directory}}``.

    ``only`` restricts to some of the studies (:func:`study_names`);
    ``gearbox_overrides`` are merged into every study's gearbox (for tests that
    change an input and expect a verdict to flip); ``scales`` are the
    excitation amplitude factors.
    """
    dirs = {}
    for scale in scales:
        dirs[scale] = {}
        for name, spec in _specs(solver, scale).items():
            if only is not None and name not in only:
                continue
            if gearbox_overrides:
                spec.gearbox_overrides = _merge(spec.gearbox_overrides, gearbox_overrides)
            dirs[scale][name] = Path(out_dir) / f"scale-{scale:g}" / name
            execute(spec, dirs[scale][name], jobs=jobs, progress=progress)
    return dirs


def _load(directory, dataset, filters=()):
    """A dataset of this run's cases only: the ids ``sweep.toml`` lists.

    A study folder may also hold cases of earlier runs (another window, another
    code version); they are never judged.
    """
    from .storage import load

    toml = Path(directory) / "sweep.toml"
    ids = _run_ids(toml, toml.stat().st_mtime_ns)
    return load(directory, dataset, filters=[("case_id", "in", list(ids)), *filters])


@functools.lru_cache(maxsize=64)
def _run_ids(toml, mtime_ns):
    """The case ids a ``sweep.toml`` lists, read once per version of the file."""
    from .readers import read_toml

    return tuple(read_toml(toml, "validate").get("case_ids", []))


def _metrics(directory):
    return _load(directory, "metrics")


def _spectrum(directory, case_filter, channel):
    s = _load(directory, "spectra", filters=[("channel", "==", channel)] + case_filter)
    s = s.sort_values("freq_hz")
    return s.freq_hz.to_numpy(), s.amplitude.to_numpy()


def _pair_lines(directory):
    """W5's mesh fundamental(s) and the crank frequency [Hz], from the stored ``lines``."""
    lines = _load(directory, "lines", filters=[("wheel", "==", "W5")])
    first = lines[lines.case_id == lines.case_id.iloc[0]]
    meshes = first.freq_hz[first.kind.isin(("mesh", "driven_mesh"))]
    return list(meshes), float(first.freq_hz[first.kind == "crank"].iloc[0])


def _stored_lines(directory, kind):
    return _load(directory, "lines", filters=[("kind", "==", kind)])


def _case_filter(column, value):
    return [(column, "==", value)]


def _hz(value):
    return "none" if math.isnan(value) else f"{value:.0f} Hz"


def _rr_stats(m, key):
    """``RR max / p99 / fraction > 1`` of one metrics row, for the ours column."""
    return (f"{m.rr_max[key]:.2f} (p99 {m.rr_p99[key]:.2f}, "
            f"{m.rr_frac_above_1[key]:.1%} > 1)")


def _claims_1_2(dirs):
    from scipy.stats import spearmanr

    pt = _metrics(dirs["pair-temperature"]).set_index("temperature_c")
    rr = pt["rr_max"]
    grid = [t for t in PAIR_TEMPS if t != 39.4]
    rho = spearmanr(grid, [rr[t] for t in grid]).statistic
    one = Outcome(
        f"RR max {_rr_stats(pt, 20.0)} at 20 °C, {_rr_stats(pt, 80.0)} at 80 °C; "
        f"Spearman {rho:.2f}",
        {"RR(20 °C) < 1": bool(rr[20.0] < 1.0), "RR(80 °C) > 1": bool(rr[80.0] > 1.0),
         "Spearman >= 0.9": bool(rho >= 0.9)})  # a NaN rho (flat RR) fails
    pp20, pp80 = pt["h_drive_pp_um"][20.0], pt["h_drive_pp_um"][80.0]
    two = Outcome(f"{pp20:.2f} µm (20 °C), {pp80:.1f} µm (80 °C)",
                  {"2-5 µm at 20 °C": bool(2.0 <= pp20 <= 5.0),
                   "> 10 µm at 80 °C": bool(pp80 > 10.0)})
    return {"1": one, "2": two}


def _claim3(dirs):
    d = dirs["pair-temperature"]
    mesh, crank = _pair_lines(d)
    orders = sorted(set(_stored_lines(d, "excitation_order").order))
    f20, a20 = _spectrum(d, _case_filter("temperature_c", 20.0), "W5.accel")
    top20 = labelled_peaks(f20, a20, mesh, crank, count=1, fmin=150.0)[0]
    f39, a39 = _spectrum(d, _case_filter("temperature_c", 39.4), "W5.accel")
    top39 = labelled_peaks(f39, a39, mesh, crank, count=1)[0]
    top39_order = top39[0] / crank
    is_exc_order = top39[2] == "order" and any(
        abs(top39[0] - k * crank) <= line_tolerance_hz(f39[1] - f39[0]) for k in orders)
    m = _metrics(d).set_index("temperature_c")
    band39, mode39, band80 = m.band_hz[39.4], m.film_mode_hz[39.4], m.band_hz[80.0]
    near_mode = abs(band39 / mode39 - 1.0) <= BAND_TOLERANCE if mode39 > 0 else False
    return {"3": Outcome(
        f"20 °C: strongest > 150 Hz {top20[0]:.1f} Hz ({top20[2]}); 39.4 °C: strongest "
        f"{top39[0]:.1f} Hz ({top39[2]}, order {top39_order:.2f}), band {_hz(band39)} vs "
        f"film mode {_hz(mode39)} ({band39 / mode39 - 1.0:+.0%}); 80 °C: band {_hz(band80)}",
        {"20 °C: strongest > 150 Hz is a mesh line": top20[2] == "mesh",
         "39.4 °C: strongest peak is an excitation order": bool(is_exc_order),
         "39.4 °C: band in 150-600 Hz": bool(150.0 <= band39 <= 600.0),
         "39.4 °C: band within ±30 % of the film mode": bool(near_mode),
         "band(80 °C) < band(39.4 °C)": bool(band80 < band39)})}


def _claim4(dirs):
    d = dirs["pair-temperature"]
    mesh, crank = _pair_lines(d)
    f, a = _spectrum(d, _case_filter("temperature_c", 39.4), "W5.accel")
    strongest = a[f > 5.0].max()
    mesh_line = a[int(np.argmin(np.abs(f - mesh[0])))]

    def present(target, reference):
        # A line is present when it is a peak within 40 dB of its reference line: every
        # integer order has *some* line in a periodic response, so mere existence is no test.
        i = int(np.argmin(np.abs(f - target)))
        window = a[max(0, i - 2):i + 3]
        return bool(a[i] >= window.max() and a[i] >= PRESENT_DB_RATIO * reference)

    checks = {f"order {k} within 40 dB of the strongest line": present(k * crank, strongest)
              for k in (2, 4, 6, 8)}
    checks |= {f"sideband {s:+d} within 40 dB of the mesh line": present(mesh[0] + s * crank,
                                                                        mesh_line)
               for s in (-1, 1)}
    level = {k: a[int(np.argmin(np.abs(f - k * crank)))] / strongest for k in (2, 4, 6, 8)}
    sides = {s: a[int(np.argmin(np.abs(f - mesh[0] - s * crank)))] / mesh_line for s in (-1, 1)}
    return {"4": Outcome(
        "orders " + ", ".join(f"{k}: {20 * np.log10(v):.0f} dB" for k, v in level.items())
        + " re the strongest; sidebands " + ", ".join(f"{s:+d}: {20 * np.log10(v):.0f} dB"
                                                      for s, v in sides.items())
        + " re the mesh line", checks)}


def _claim5(dirs):
    pb = _metrics(dirs["pair-backlash"]).set_index("backlash_um")["rr_max"]
    change = abs(pb[150.0] / pb[79.0] - 1.0)
    return {"5": Outcome(f"RR max {pb[79.0]:.3f} -> {pb[150.0]:.3f} ({change:+.1%})",
                         {"|ΔRR max| <= 20 %": bool(change <= 0.2)})}


def _claim6(dirs):
    d = dirs["pair-clearance"]
    mesh, _ = _pair_lines(d)
    m = _metrics(d).set_index("journal_clearance_um")
    ratio = {}
    for c in (10.0, 60.0):
        f, a = _spectrum(d, _case_filter("journal_clearance_um", c), "W5.accel")
        ratio[c] = a[np.argmin(np.abs(f - 3 * mesh[0]))] / a[np.argmin(np.abs(f - mesh[0]))]
    return {"6": Outcome(
        f"band {_hz(m.band_hz[10.0])} -> {_hz(m.band_hz[60.0])} (film mode "
        f"{_hz(m.film_mode_hz[10.0])} -> {_hz(m.film_mode_hz[60.0])}); 3rd/1st mesh harmonic "
        f"{ratio[10.0]:.2f} -> {ratio[60.0]:.2f}",
        {"band(10 µm) > band(60 µm)": bool(m.band_hz[10.0] > m.band_hz[60.0]),
         "3rd/1st(10 µm) > 3rd/1st(60 µm)": bool(ratio[10.0] > ratio[60.0])})}


def _claims_7_8(dirs):
    m39 = _metrics(dirs["transaxle-39.4"]).set_index("wheel")
    m24 = _metrics(dirs["transaxle-24.2"]).set_index("wheel")
    three = ("W1", "W4", "W6")
    seven = Outcome(
        "RR max " + ", ".join(f"{w} {_rr_stats(m39, w)}" for w in three)
        + "; SR max " + ", ".join(f"{w} {m39.sr_max[w]:.2f}" for w in three),
        {"RR(W1) > 1": bool(m39.rr_max["W1"] > 1.0),
         "RR(W4) <= 1": bool(m39.rr_max["W4"] <= 1.0),
         "RR(W6) <= 1": bool(m39.rr_max["W6"] <= 1.0),
         **{f"SR({w}) < 1": bool(m39.sr_max[w] < 1.0) for w in three}})
    sr_above = [w for w in m24.index if m24.sr_max[w] > 1.0]
    eight = Outcome(
        f"RR max W1 {_rr_stats(m24, 'W1')}, WR {_rr_stats(m24, 'WR')}; SR max W1 "
        f"{m24.sr_max['W1']:.2f}, WR {m24.sr_max['WR']:.2f}; SR > 1: "
        f"{', '.join(sr_above) or 'none'}",
        {"RR(W1) > 1": bool(m24.rr_max["W1"] > 1.0), "RR(WR) > 1": bool(m24.rr_max["WR"] > 1.0),
         "SR > 1 exactly for WR": sr_above == ["WR"]})
    return {"7": seven, "8": eight}


def mesh_line_rank(freq_hz, amplitude, mesh_hz, crank_hz, search=50):
    """Rank (1 = strongest) of the mesh line among the spectrum's peaks; None beyond ``search``."""
    bin_hz = freq_hz[1] - freq_hz[0]
    top = labelled_peaks(freq_hz, amplitude, [mesh_hz], crank_hz, count=search)
    for rank, (f, _, _) in enumerate(top, 1):
        if abs(f - mesh_hz) <= line_tolerance_hz(bin_hz):
            return rank
    return None


def _own_modes(directory):
    """``{body: lowest undamped mode [Hz]}`` from a study's stored ``modes`` dataset."""
    out = {}
    for m in _load(directory, "modes").sort_values("mode").itertuples():
        out.setdefault(m.dominant, m.frequency_hz)
    return out


def _claim9(dirs):
    spectra = _load(dirs["transaxle-39.4-long"], "spectra")
    lines = _load(dirs["transaxle-39.4-long"], "lines")
    ranks = {}
    for wheel in dict.fromkeys(lines.wheel):
        own = lines[lines.wheel == wheel]
        crank = float(own.freq_hz[own.kind == "crank"].iloc[0])
        fm = float(own.freq_hz[own.kind == "mesh"].iloc[0])  # the mesh driving the wheel
        s = spectra[spectra.channel == f"{wheel}.accel"].sort_values("freq_hz")
        ranks[wheel] = mesh_line_rank(s.freq_hz.to_numpy(), s.amplitude.to_numpy(), fm, crank)
    missing = [w for w, r in ranks.items() if r is None or r > CLAIM9_TOP]
    modes39 = _own_modes(dirs["transaxle-39.4-long"])
    modes24 = _own_modes(dirs["transaxle-24.2"])
    lateral = min((f for name, f in modes39.items() if "." in name), default=float("nan"))
    rank_text = ", ".join(f"{w} {r if r is not None else '> 50'}" for w, r in ranks.items())
    return {"9": Outcome(
        f"mesh-line rank ({CLAIM9_WINDOW_S:g} s window): {rank_text}; W2 {modes39['W2']:.0f} "
        f"Hz, W4 {modes39['W4']:.0f} -> {modes24['W4']:.0f} Hz; lowest shaft mode "
        f"{lateral:.0f} Hz",
        {f"mesh line in the top {CLAIM9_TOP} of every wheel"
         + (f" (not {', '.join(missing)})" if missing else ""): not missing,
         "W2, W4 in 100-600 Hz": bool(100 <= modes39["W2"] <= 600 and 100 <= modes39["W4"] <= 600),
         "W2 < W4": bool(modes39["W2"] < modes39["W4"]),
         "W4 rises at 24.2 °C": bool(modes39["W4"] < modes24["W4"]),
         "lowest lateral mode > 1 kHz": bool(lateral > 1000)})}


def claim10_lines(dirs, key):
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
    out = [(f"order {k}", k * crank, f"{p} Hz") for k, p in ((2, 26), (4, 52), (6, 80))]
    if key == "39.4":
        out.append(("W4's mode", w4_hz, "240 Hz"))
        out.append(("1st mesh × 2", 2 * mesh["1st"], "≈ 347-350 Hz"))
        out.append(("5th mesh", mesh["5th"], "466 Hz"))
        out.append(("4th/6th mesh", mesh["4th"], "506 Hz"))
    else:
        out.append(("W4's mode", w4_hz, "350 Hz"))
        out.append(("1st mesh × 4", 4 * mesh["1st"], "684 Hz"))
    return out


def casing_peaks(directory, sensor):
    """``(freq, peak indices, strongest first)`` of a study's casing spectrum at ``sensor``."""
    f, a = _spectrum(directory, [], f"casing.{sensor}.accel")
    return f, strongest_peaks(f, a, f.size, fmin=5.0)


def line_rank(freq_hz, peak_idx, line_hz, tolerance=CLAIM10_TOLERANCE):
    """Rank (1 = strongest) of the first peak within ``tolerance`` of ``line_hz``, or None."""
    if not line_hz > 0:
        return None
    near = np.nonzero(np.abs(freq_hz[peak_idx] - line_hz) <= tolerance * line_hz)[0]
    return int(near[0]) + 1 if near.size else None


def _claim10(dirs):
    checks, found = {}, []
    for key, figure in (("39.4", "fig. 13"), ("24.2", "fig. 17")):
        lines = claim10_lines(dirs, key)
        d = dirs[f"transaxle-{key}"]
        every = {s: casing_peaks(d, s) for s in CLAIM10_SENSORS}
        ranks = []
        for name, hz, _ in lines:
            rank = {s: line_rank(f, idx, hz) for s, (f, idx) in every.items()}
            missing = [s for s, r in rank.items() if r is None or r > CLAIM10_TOP]
            checks[f"{key} °C: {name} ({_hz(hz)})"
                   + (f" not at {', '.join(missing)}" if missing else "")] = not missing
            ranks.append(f"{name} " + "/".join("-" if r is None else str(r)
                                               for r in rank.values()))
        high = [s for s, (f, idx) in every.items() if not np.any(f[idx[:CLAIM10_TOP]] > 1e3)]
        checks[f"{key} °C: content > 1 kHz" + (f" not at {', '.join(high)}" if high else "")
               ] = not high
        present = sum(ok for k, ok in checks.items() if k.startswith(key))
        found.append(f"{key} °C ({figure}): {present}/{len(lines) + 1} present at both sensors; "
                     "peak rank at in_bearing/s2_bearing: " + ", ".join(ranks))
    return {"10": Outcome(" | ".join(found), checks)}


# claim -> (paper, criterion); the order of the table.
CLAIM_TEXT = {
    "1": ("pair RR vs temperature", "RR < 1 at 20 °C, > 1 at 80 °C, rising",
          "RR(20) < 1 < RR(80); Spearman over 20:80:10 >= 0.9"),
    "2": ("pair film peak-to-peak", "≈ 3 µm at 20 °C, > 10 µm at 80 °C",
          "2-5 µm at 20 °C; > 10 µm at 80 °C"),
    "3": ("pair spectra vs temperature",
          "20 °C: mesh line dominates above 150 Hz; 39.4 °C: orders dominate and a band "
          "appears (≈ 261 Hz); 80 °C: the band moves lower",
          "20 °C: strongest > 150 Hz is a mesh line; 39.4 °C: strongest is an excitation "
          "order, band centre in 150-600 Hz and within ±30 % of the film mode; "
          "band(80) < band(39.4)"),
    "4": ("pair orders and sidebands", "orders 2, 4, 6, 8 (26.7-106.7 Hz); mesh ± 13.33 Hz",
          "each a peak within 40 dB of the strongest line (orders) or of the mesh line "
          "(sidebands), at 39.4 °C"),
    "5": ("pair backlash 79 -> 150 µm", "little influence on RR", "|ΔRR max| <= 20 %"),
    "6": ("pair journal clearance 10 -> 60 µm",
          "band ≈ 1565 -> 249 Hz; 3rd mesh harmonic relatively stronger at 10 µm",
          "band(10) > band(60) and 3rd/1st(10) > 3rd/1st(60)"),
    "7": ("transaxle 39.4 °C", "of W1, W4, W6 only W1 crosses RR = 1; all SR < 1",
          "RR(W1) > 1 >= RR(W4), RR(W6); SR < 1 for all three"),
    "8": ("transaxle 24.2 °C", "W1 and WR cross RR = 1; only WR has SR > 1",
          "RR(W1), RR(WR) > 1; the wheels with SR > 1 are exactly [WR]"),
    "9": ("transaxle spectra and modes",
          "mesh line in each wheel's top 10; W2, W4 modes 198, 266 Hz (39.4 °C); W4 "
          "266 -> 352 Hz at 24.2 °C; shaft modes > 1 kHz",
          f"mesh line among the {CLAIM9_TOP} strongest peaks ({CLAIM9_WINDOW_S:g} s window); "
          "W2, W4 in 100-600 Hz, W2 < W4, W4 rises; lowest lateral > 1 kHz"),
    "10": ("transaxle casing spectra (assumed casing)",
           "39.4 °C (fig. 13): orders 26, 52, 80 Hz, W4's line (240 Hz; ours: its film "
           "mode), 1st mesh × 2 (≈ 347 Hz), mesh lines 466, 506 Hz, content > 1 kHz; "
           "24.2 °C (fig. 17): orders, W4's line (350 Hz), 1st mesh × 4 (684 Hz), content > 1 kHz",
           f"each line among the {CLAIM10_TOP} strongest peaks of both sensors' casing "
           f"spectra (in_bearing, s2_bearing) within {CLAIM10_TOLERANCE:.0%}; a peak "
           "> 1 kHz among them"),
}
def _claims_3_4(dirs):
    return _claim3(dirs) | _claim4(dirs)


# the studies a group of claims needs, the function judging them at one amplitude,
# and the claims it returns (each a miss when a case of its studies failed)
CLAIMS = (
    (("pair-temperature",), _claims_1_2, ("1", "2")),
    (("pair-temperature",), _claims_3_4, ("3", "4")),
    (("pair-backlash",), _claim5, ("5",)),
    (("pair-clearance",), _claim6, ("6",)),
    (("transaxle-39.4", "transaxle-24.2"), _claims_7_8, ("7", "8")),
    (("transaxle-39.4-long", "transaxle-24.2"), _claim9, ("9",)),
    (("transaxle-39.4", "transaxle-24.2"), _claim10, ("10",)),
)
NOT_MODELLED = ()


def _not_ok(directories):
    """``case_id: status`` of every case of these studies that did not finish ok."""
    bad = {}
    for d in directories:
        cases = _load(d, "cases")
        bad |= {r.case_id: r.status for r in cases.itertuples() if r.status != "ok"}
    return bad


def _judged(judge, keys, dirs):
    """The judge's outcomes, or a miss for each of its claims if a case did not finish ok."""
    bad = _not_ok(dirs.values())
    if not bad:
        return judge(dirs)
    text = ", ".join(f"{cid} {status}" for cid, status in bad.items())
    return {k: Outcome(f"cases not ok: {text}", {"every case finished ok": False}) for k in keys}


def evaluate_claims(dirs):
    """Judge each claim whose studies ran (``dirs``: ``{scale: {name: dir}}``)."""
    verdicts = {}
    for scale, by_name in dirs.items():
        for needs, judge, keys in CLAIMS:
            if all(n in by_name for n in needs):
                for key, outcome in _judged(judge, keys, {n: by_name[n] for n in needs}).items():
                    title, paper, criterion = CLAIM_TEXT[key]
                    verdicts.setdefault(key, Verdict(f"{key} {title}", paper, criterion))
                    verdicts[key].outcomes[scale] = outcome
    return [verdicts[k] for k in CLAIM_TEXT if k in verdicts]


def markdown(verdicts, note=""):
    """The verdict table as markdown (and any claim not modelled, as not judged)."""
    lines = ["| claim | paper | ours (1.0×) | criterion | 0.9× / 1.0× / 1.1× | verdict | "
             "what stands in the way |", "|---|---|---|---|---|---|---|"]

    def cell(text):
        return text.replace("|", "\\|")

    for v in verdicts:
        lines.append(f"| {cell(v.claim)} | {cell(v.paper)} | {cell(v.ours)} | "
                     f"{cell(v.criterion)} | {cell(v.amplitudes)} | **{v.verdict}** | "
                     f"{cell(v.in_the_way)} |")
    for claim, paper, why in NOT_MODELLED:
        lines.append(f"| {cell(claim)} | {cell(paper)} | - | - | - | not judged | {cell(why)} |")
    return (note + "\n\n" if note else "") + "\n".join(lines) + "\n"
