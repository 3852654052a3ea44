"""Excitation scans behind docs/calibration.md (MODEL.md §11 v3, step 2).

The order amplitudes keep the shape 60 : 400 : 120 : 50 : 25 rad/s² (orders
1, 2, 4, 6, 8) and are scaled by one factor. For each factor this prints the
numbers the claims are judged on: the pair at 20, 39.4 and 80 °C (claims 1-3)
and the transaxle at 39.4 °C (claim 7), or at 24.2 °C (claim 8, ``--claim8``).

    python scripts/calibration_scan.py 0.25 0.3 0.35 [--claim8] [--cov 0.05]

Cases run through the sweep engine into ``results/calibration-scan`` (cached:
a rerun is instant).
"""

import argparse
from pathlib import Path

from rattle_sweep import __version__
from rattle_sweep.model import Solver
from rattle_sweep.storage import load
from rattle_sweep.sweep import SweepSpec, execute

SHAPE = [60.0, 400.0, 120.0, 50.0, 25.0]


def scan(factors, claim8=False, cov=0.0, seed=0, out=Path("results/calibration-scan"), jobs=2):
    """Run the scan; returns one printed line per factor."""
    lines = []
    for f in factors:
        exc = {"accel_rad_s2": [round(a * f, 6) for a in SHAPE]}
        if cov:
            exc |= {"cycle_cov": cov, "seed": seed}
        tag = f"f{f:g}-cov{cov:g}-s{seed}-v{__version__}"  # one code version per folder
        temps = [24.2] if claim8 else [39.4]
        tx = SweepSpec("tx", "transaxle", {"temperature_c": temps}, Solver(),
                       gearbox_overrides={"excitation": exc})
        execute(tx, out / f"tx-{temps[0]:g}-{tag}", jobs=jobs)
        m = load(out / f"tx-{temps[0]:g}-{tag}", "metrics").set_index("wheel")
        wheels = ("W1", "WR") if claim8 else ("W1", "W4", "W6")
        text = f"x{f:<5g} tx {temps[0]:g} °C: " + ", ".join(
            f"{w} RR {m.rr_max[w]:.2f} SR {m.sr_max[w]:.2f}" for w in wheels)
        if claim8:
            text += "; SR>1: " + ",".join(w for w in m.index if m.sr_max[w] > 1.0)
        else:
            pair = SweepSpec("pair", "pair", {"temperature_c": [20.0, 39.4, 80.0]}, Solver(),
                             gearbox_overrides={"excitation": exc})
            execute(pair, out / f"pair-{tag}", jobs=jobs)
            p = load(out / f"pair-{tag}", "metrics").set_index("temperature_c")
            text += (f" | pair RR {p.rr_max[20.0]:.2f}/{p.rr_max[39.4]:.2f}/{p.rr_max[80.0]:.2f}"
                     f" pp20 {p.h_drive_pp_um[20.0]:.2f} µm pp80 {p.h_drive_pp_um[80.0]:.1f} µm"
                     f" band39 {p.band_hz[39.4]:.0f} (mode {p.film_mode_hz[39.4]:.0f})"
                     f" band80 {p.band_hz[80.0]:.0f} imp80 {p.impacts_drive[80.0]}")
        print(text, flush=True)
        lines.append(text)
    return lines


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("factors", type=float, nargs="+")
    parser.add_argument("--claim8", action="store_true")
    parser.add_argument("--cov", type=float, default=0.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    scan(args.factors, args.claim8, args.cov, args.seed)
