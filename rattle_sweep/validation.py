"""The paper's results (MODEL.md §11) as computed verdicts: ``rattle-sweep validate``.

Runs the cases behind each claim through the sweep engine (so they are cached
and resumable), reads the Parquet results back and applies each claim's
criterion. Misses are reported with the nearest result, never hidden.
"""

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .peaks import impact_band, labelled_peaks
from .study import read_study
from .sweep import SweepSpec, execute

STUDIES_DIR = Path(__file__).resolve().parent.parent / "studies"
PAIR_TEMPS = (20.0, 30.0, 39.4, 40.0, 50.0, 60.0, 70.0, 80.0)
MARGIN_LOW, MARGIN_HIGH = 0.8, 1.2  # calibration margins of MODEL.md §11


@dataclass
class Verdict:
    """One claim's outcome."""

    claim: str
    paper: str
    ours: str
    criterion: str
    holds: bool
    margin: bool | None = None  # calibration margins met (RR <= 0.8 / >= 1.2), if relevant

    @property
    def verdict(self):
        """``holds``, ``holds (inside margin)`` or ``differs``."""
        if not self.holds:
            return "differs"
        return "holds" if self.margin in (None, True) else "holds (inside margin)"


def _specs(solver):
    from .model import Solver

    solver = solver or Solver()
    fig16 = read_study(STUDIES_DIR / "fig16.toml")
    return {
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
    }


def run_cases(out_dir, solver=None, jobs=None, progress=None, only=None,
              gearbox_overrides=None):
    """Run (or reuse) the cases the claims need; returns ``{name: directory}``.

    ``only`` restricts to some of the studies (names of :func:`_specs`);
    ``gearbox_overrides`` are merged into every study's gearbox (for tests that
    change an input and expect a verdict to flip).
    """
    dirs = {}
    for name, spec in _specs(solver).items():
        if only is not None and name not in only:
            continue
        if gearbox_overrides:
            spec.gearbox_overrides = {**spec.gearbox_overrides, **gearbox_overrides}
        dirs[name] = Path(out_dir) / name
        execute(spec, dirs[name], jobs=jobs, progress=progress)
    return dirs


def _metrics(directory):
    from .storage import load

    return load(directory, "metrics")


def _spectrum(directory, case_filter, channel):
    from .storage import load

    s = load(directory, "spectra", filters=[("channel", "==", channel)] + case_filter)
    s = s.sort_values("freq_hz")
    return s.freq_hz.to_numpy(), s.amplitude.to_numpy()


def _pair_lines(directory):
    from .metrics import mesh_frequency_hz
    from .model import resolve_case

    case = resolve_case("pair")
    mesh = case.gearbox.meshes[0]
    orders = case.gearbox.excitation["orders"]
    return [mesh_frequency_hz(case, mesh)], case.idle_rpm / 60.0, int(2 * max(orders))


def evaluate_claims(dirs):
    """Apply each claim's criterion to the results in ``dirs`` (claims whose studies ran)."""
    verdicts = []
    for needs, claims in CLAIMS:
        if all(n in dirs for n in needs):
            verdicts += claims(dirs)
    return verdicts


def _claims_1_2(dirs):
    from scipy.stats import spearmanr

    verdicts = []
    pt = _metrics(dirs["pair-temperature"]).set_index("temperature_c")
    rr = pt["rr_max"]
    grid = [t for t in PAIR_TEMPS if t != 39.4]
    rho = spearmanr(grid, [rr[t] for t in grid]).statistic
    ok1 = bool(rr[20.0] < 1.0 < rr[80.0] and rho >= 0.9)  # a NaN rho (flat RR) fails
    verdicts.append(Verdict(
        "1 pair RR vs temperature", "RR < 1 at 20 °C, > 1 at 80 °C, rising",
        f"RR max {rr[20.0]:.2f} (20 °C), {rr[80.0]:.2f} (80 °C); Spearman {rho:.2f}",
        "RR(20) < 1 < RR(80); Spearman over 20:80:10 >= 0.9", ok1,
        rr[20.0] <= MARGIN_LOW and rr[80.0] >= MARGIN_HIGH))
    pp20, pp80 = pt["h_drive_pp_um"][20.0], pt["h_drive_pp_um"][80.0]
    verdicts.append(Verdict(
        "2 pair film peak-to-peak", "≈ 3 µm at 20 °C, > 10 µm at 80 °C",
        f"{pp20:.2f} µm (20 °C), {pp80:.1f} µm (80 °C)", "2-5 µm at 20 °C; > 10 µm at 80 °C",
        2.0 <= pp20 <= 5.0 and pp80 > 10.0))
    return verdicts


def _claim5(dirs):
    pb = _metrics(dirs["pair-backlash"]).set_index("backlash_um")["rr_max"]
    change = abs(pb[150.0] / pb[79.0] - 1.0)
    return [Verdict(
        "5 pair backlash 79 -> 150 µm", "little influence on RR", f"RR max {pb[79.0]:.3f} -> "
        f"{pb[150.0]:.3f} ({change:+.1%})", "|ΔRR max| <= 20 %", change <= 0.2)]


def _case_filter(column, value):
    return [(column, "==", value)]


def _claim3(dirs):
    d = dirs["pair-temperature"]
    mesh, crank, max_order = _pair_lines(d)
    f20, a20 = _spectrum(d, _case_filter("temperature_c", 20.0), "W5.accel")
    top20 = labelled_peaks(f20, a20, mesh, crank, max_order, count=1, fmin=150.0)[0]
    f39, a39 = _spectrum(d, _case_filter("temperature_c", 39.4), "W5.accel")
    top39 = labelled_peaks(f39, a39, mesh, crank, max_order, count=1)[0]
    mesh_amp = a39[np.argmin(np.abs(f39 - mesh[0]))]
    band39, amp39, _ = impact_band(f39, a39, mesh, crank, max_order, band=(150.0, 600.0))
    f80, a80 = _spectrum(d, _case_filter("temperature_c", 80.0), "W5.accel")
    band80, _, _ = impact_band(f80, a80, mesh, crank, max_order, band=(100.0, 3000.0))
    band39_wide, _, _ = impact_band(f39, a39, mesh, crank, max_order, band=(100.0, 3000.0))
    ok = (top20[2] == "mesh" and top39[2] == "order" and not math.isnan(band39)
          and amp39 >= 0.1 * mesh_amp and band80 < band39_wide)
    return Verdict(
        "3 pair spectra vs temperature",
        "20 °C: mesh line dominates above 150 Hz; 39.4 °C: orders dominate and an impact "
        "band appears (≈ 261 Hz); 80 °C: the band moves lower",
        f"20 °C: strongest > 150 Hz at {top20[0]:.1f} Hz ({top20[2]}); 39.4 °C: strongest "
        f"{top39[0]:.1f} Hz ({top39[2]}), unexplained 150-600 Hz peak "
        f"{_hz(band39)} at {amp39 / mesh_amp:.0%} of the mesh line; impact band "
        f"{_hz(band39_wide)} (39.4 °C) vs {_hz(band80)} (80 °C)",
        "labels by source; unexplained peak >= 10 % of the mesh line; band(80) < band(39.4)",
        bool(ok))


def _hz(value):
    return "none" if math.isnan(value) else f"{value:.0f} Hz"


def _claim4(dirs):
    d = dirs["pair-temperature"]
    mesh, crank, _ = _pair_lines(d)
    f, a = _spectrum(d, _case_filter("temperature_c", 39.4), "W5.accel")
    floor = np.median(a[(f > 10) & (f < 3000)])

    def present(target):
        i = int(np.argmin(np.abs(f - target)))
        window = a[max(0, i - 2):i + 3]
        return a[i] >= window.max() and a[i] > 10 * floor

    orders = {k: present(k * crank) for k in (2, 4, 6, 8)}
    sidebands = {s: present(mesh[0] + s * crank) for s in (-1, 1)}
    ok = all(orders.values()) and all(sidebands.values())
    return Verdict(
        "4 pair orders and sidebands", "orders 2, 4, 6, 8 (26.7-106.7 Hz); mesh ± 13.33 Hz",
        "orders " + ", ".join(f"{k}: {'yes' if v else 'no'}" for k, v in orders.items())
        + "; sidebands " + ", ".join(f"{s:+d}: {'yes' if v else 'no'}"
                                     for s, v in sidebands.items()),
        "a local maximum > 10 × the median level at each line (39.4 °C)", bool(ok))


def _claim6(dirs):
    d = dirs["pair-clearance"]
    mesh, crank, max_order = _pair_lines(d)
    out = {}
    for c in (10.0, 60.0):
        f, a = _spectrum(d, _case_filter("journal_clearance_um", c), "W5.accel")
        peak, _, centroid = impact_band(f, a, mesh, crank, max_order)
        fund = a[np.argmin(np.abs(f - mesh[0]))]
        third = a[np.argmin(np.abs(f - 3 * mesh[0]))]
        out[c] = (peak, centroid, third / fund)
    ok = out[10.0][1] > out[60.0][1] and out[10.0][2] > out[60.0][2]
    return Verdict(
        "6 pair journal clearance 10 -> 60 µm", "impact band ≈ 1565 -> 249 Hz; 3rd mesh "
        "harmonic relatively stronger at 10 µm",
        f"band centroid {out[10.0][1]:.0f} -> {out[60.0][1]:.0f} Hz (strongest unexplained "
        f"{_hz(out[10.0][0])} -> {_hz(out[60.0][0])}); 3rd/1st mesh harmonic "
        f"{out[10.0][2]:.2f} -> {out[60.0][2]:.2f}",
        "centroid(10) > centroid(60) and ratio(10) > ratio(60)", bool(ok))


def _claims_transaxle(dirs):
    from .metrics import mesh_frequency_hz
    from .model import resolve_case
    from .modes import natural_modes

    m39 = _metrics(dirs["transaxle-39.4"]).set_index("wheel")
    m24 = _metrics(dirs["transaxle-24.2"]).set_index("wheel")
    out = []
    cross = {w: m39.rr_max[w] > 1.0 for w in ("W1", "W4", "W6")}
    sr_ok = all(m39.sr_max[w] < 1.0 for w in ("W1", "W4", "W6"))
    margin = m39.rr_max["W1"] >= MARGIN_HIGH and all(m39.rr_max[w] <= MARGIN_LOW
                                                     for w in ("W4", "W6"))
    out.append(Verdict(
        "7 transaxle 39.4 °C", "of W1, W4, W6 only W1 crosses RR = 1; all SR < 1",
        "RR max " + ", ".join(f"{w} {m39.rr_max[w]:.2f}" for w in ("W1", "W4", "W6"))
        + "; SR max " + ", ".join(f"{w} {m39.sr_max[w]:.2f}" for w in ("W1", "W4", "W6")),
        "RR(W1) > 1 >= RR(W4), RR(W6); SR < 1 for all three",
        cross == {"W1": True, "W4": False, "W6": False} and sr_ok, margin))
    sr_above = [w for w in m24.index if m24.sr_max[w] > 1.0]
    ok8 = m24.rr_max["W1"] > 1.0 and m24.rr_max["WR"] > 1.0 and sr_above == ["WR"]
    out.append(Verdict(
        "8 transaxle 24.2 °C", "W1 and WR cross RR = 1; only WR has SR > 1",
        f"RR max W1 {m24.rr_max['W1']:.2f}, WR {m24.rr_max['WR']:.2f}; SR max W1 "
        f"{m24.sr_max['W1']:.2f}, WR {m24.sr_max['WR']:.2f}; SR > 1: {sr_above or 'none'}",
        "RR(W1), RR(WR) > 1; the wheels with SR > 1 are exactly [WR]", ok8,
        m24.rr_max["W1"] >= MARGIN_HIGH and m24.rr_max["WR"] >= MARGIN_HIGH))
    case = resolve_case("transaxle", temperature_c=39.4)
    from .storage import load

    spectra = load(dirs["transaxle-39.4"], "spectra")
    missing = []
    crank = case.idle_rpm / 60.0
    for wheel in case.gearbox.wheels:
        s = spectra[spectra.channel == f"{wheel.name}.accel"].sort_values("freq_hz")
        f, a = s.freq_hz.to_numpy(), s.amplitude.to_numpy()
        fm = mesh_frequency_hz(case, case.gearbox.mesh_driving(wheel.name))
        top = labelled_peaks(f, a, [fm], crank, 16, count=10)
        if not any(abs(p[0] - fm) <= max(f[1] - f[0], 0.005 * fm) for p in top):
            missing.append(wheel.name)
    modes39 = {m.dominant: m.frequency_hz for m in natural_modes(case)}
    modes24 = {m.dominant: m.frequency_hz for m in natural_modes(
        resolve_case("transaxle", temperature_c=24.2))}
    lateral = min(f for name, f in modes39.items() if "." in name)
    ok9 = (not missing and 100 <= modes39["W2"] <= 600 and 100 <= modes39["W4"] <= 600
           and modes39["W2"] < modes39["W4"] < modes24["W4"] and lateral > 1000)
    out.append(Verdict(
        "9 transaxle spectra and modes", "mesh line in each wheel's top 10; W2, W4 modes "
        "198, 266 Hz (39.4 °C); W4 266 -> 352 Hz at 24.2 °C; shaft modes > 1 kHz",
        f"mesh line missing from top 10: {missing or 'none'}; W2 {modes39['W2']:.0f} Hz, W4 "
        f"{modes39['W4']:.0f} -> {modes24['W4']:.0f} Hz; lowest shaft mode {lateral:.0f} Hz",
        "all wheels; 100-600 Hz, W2 < W4, W4 rises; lowest lateral > 1 kHz", bool(ok9)))
    return out


CLAIMS = (
    (("pair-temperature",), _claims_1_2),
    (("pair-temperature",), lambda d: [_claim3(d), _claim4(d)]),
    (("pair-backlash",), _claim5),
    (("pair-clearance",), lambda d: [_claim6(d)]),
    (("transaxle-39.4", "transaxle-24.2"), _claims_transaxle),
)


def markdown(verdicts, note=""):
    """The verdict table as markdown."""
    lines = ["| claim | paper | ours | criterion | verdict |", "|---|---|---|---|---|"]
    def cell(text):
        return text.replace("|", "\\|")

    for v in verdicts:
        lines.append(f"| {cell(v.claim)} | {cell(v.paper)} | {cell(v.ours)} | "
                     f"{cell(v.criterion)} | {v.verdict} |")
    return (note + "\n\n" if note else "") + "\n".join(lines) + "\n"
