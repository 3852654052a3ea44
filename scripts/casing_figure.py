"""Claim 10's figure: the transaxle's casing spectra at the paper's two accelerometers.

    python scripts/casing_figure.py [--out docs/figures/claim10-casing.png]

Runs the transaxle at 39.4 °C (the paper's fig. 13) and 24.2 °C (fig. 17, its
own excitation: studies/fig16's) as ``validate`` does at 1.0×, with the built-in
transaxle's assumed casing, and draws each sensor's acceleration spectrum
annotated with the lines the paper names (grey, dashed) and our 20 strongest
peaks (dots: claim 10's criterion). It also prints the 20 strongest lines of
the input shaft's bearing load itself (a flat-casing view): whether a line the
casing misses is in the forces at all.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

PAPER_LINES_HZ = {
    "39.4": [(26, "order 2"), (52, "order 4"), (80, "order 6"), (240, "W4 (240)"),
             (350, "1st mesh ×2"), (466, "5th mesh"), (506, "4th/6th mesh")],
    "24.2": [(26, "order 2"), (52, "order 4"), (80, "order 6"), (233, "W1/W2 modes"),
             (350, "W4 mode"), (565, "W6 mode"), (684, "1st mesh ×4")],
}
FIGURE = Path(__file__).resolve().parent.parent / "docs" / "figures" / "claim10-casing.png"


def _cases():
    from rattle_sweep.model import resolve_case
    from rattle_sweep.study import builtin_study, read_study

    fig16 = read_study(builtin_study("fig16"))
    return {"39.4": resolve_case("transaxle", temperature_c=39.4),
            "24.2": resolve_case("transaxle", temperature_c=24.2,
                                 gearbox_overrides=fig16.gearbox_overrides)}


def main():
    """Run both cases, draw the figure, print the flat-casing diagnostic."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=FIGURE)
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rattle_sweep.casing import bearing_loads
    from rattle_sweep.compute import compute
    from rattle_sweep.peaks import strongest_peaks
    from rattle_sweep.spectra import amplitude_spectrum, decimate, to_db
    from rattle_sweep.storage import atomic_file
    from rattle_sweep.validation import CLAIM10_SENSORS, CLAIM10_TOP

    fig, axes = plt.subplots(2, 2, figsize=(14, 8), sharex=True)
    for row, (key, case) in enumerate(_cases().items()):
        res = compute(case)
        channel = np.asarray(res.spectra["channel"])
        for col, sensor in enumerate(CLAIM10_SENSORS):
            sel = channel == f"casing.{sensor}.accel"
            f = np.asarray(res.spectra["freq_hz"])[sel]
            a = np.asarray(res.spectra["amplitude"])[sel]
            ax = axes[row, col]
            ax.plot(f[1:], to_db(a[1:]), lw=0.6, color="C0")
            top = strongest_peaks(f, a, CLAIM10_TOP, fmin=5.0)
            ax.plot(f[top], to_db(a[top]), "o", color="C3", ms=3,
                    label=f"our {CLAIM10_TOP} strongest peaks")
            for hz, name in PAPER_LINES_HZ[key]:
                ax.axvline(hz, color="grey", ls="--", lw=0.7)
                ax.text(hz, ax.get_ylim()[1], f" {name}", rotation=90, va="top", fontsize=7,
                        color="dimgrey")
            ax.axvspan(1000, 4000, color="C2", alpha=0.06, lw=0)
            ax.set_xscale("log")
            ax.set_xlim(10, 5000)
            ax.set_title(f"{key} °C (paper fig. {13 if key == '39.4' else 17}), {sensor}",
                         fontsize=10)
            ax.set_ylabel("acceleration dB re 1e-6 m/s²")
            ax.grid(alpha=0.3, which="both")
        axes[row, 0].legend(fontsize=8, loc="lower left")
        # Flat-casing view: the input shaft's bearing load (global x) itself.
        raw = res.raw
        low, rate = decimate(bearing_loads(case, raw)[:, -2:], 1.0 / raw.store_dt_s)
        start = int(np.ceil(raw.window / (1.0 / raw.store_dt_s / rate)))
        freq, amp = amplitude_spectrum(low[start:], rate)
        mag = np.hypot(amp[:, 0], amp[:, 1])
        idx = strongest_peaks(freq, mag, CLAIM10_TOP, fmin=5.0)
        print(f"{key} °C input-bearing load, {CLAIM10_TOP} strongest lines [Hz]: "
              + ", ".join(f"{freq[i]:.0f}" for i in idx))
    for ax in axes[1]:
        ax.set_xlabel("frequency [Hz] (green: the assumed casing's modes, 1-4 kHz)")
    fig.suptitle("Casing acceleration at the paper's accelerometers (assumed modal casing, "
                 "MODEL.md §12): the paper's lines (dashed) and claim 10's peaks (dots)")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_file(args.out, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
