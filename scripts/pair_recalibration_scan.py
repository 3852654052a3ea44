"""Whether the pair's W5 can be recalibrated to claims 2 and 1 inside the bounds (issue 21 item 8).

    python scripts/pair_recalibration_scan.py

Two scans of the built-in pair (0.6 s settling, 0.3 s window, dt 2 µs), printed
as markdown tables (docs/calibration.md, step 4):

* ``free``: W5's inertia, journal radius and length over their ±50 % bounds
  (docs/calibration.md), film peak-to-peak and RR max at 20, 39.4 and 80 °C and
  the film mode (``modes.natural_modes``, the W5 mode) at each;
* ``at the paper's mode``: the inertia over its bound with the journal radius set
  so that ``r³ l / √I`` (the film mode's stiffness over inertia) stays the
  calibrated one: the film mode stays 277 Hz at 39.4 °C.
"""

import itertools

from rattle_sweep.compute import compute
from rattle_sweep.model import Solver, resolve_case
from rattle_sweep.modes import natural_modes

TEMPERATURES_C = (20.0, 39.4, 80.0)
CALIBRATED = (1.3e-4, 24.0, 20.0)  # W5 inertia [kg m²], journal radius, length [mm]


def row(inertia, radius_mm, length_mm):
    """``[(pp µm, RR max, mode Hz)]`` at each of TEMPERATURES_C (None if not solved)."""
    overrides = {"bodies": {"W5": {"inertia_kg_m2": inertia}},
                 "journals": {"W5": {"radius_mm": radius_mm, "length_mm": length_mm}}}
    out = []
    for t in TEMPERATURES_C:
        case = resolve_case("pair", temperature_c=t,
                            solver=Solver(settle_s=0.6, duration_s=0.9),
                            gearbox_overrides=overrides)
        m = compute(case).metrics
        if m is None:
            return None
        mode = next(md for md in natural_modes(case) if md.dominant == "W5").frequency_hz
        out.append((float(m["h_drive_pp_um"][0]), float(m["rr_max"][0]), mode))
    return out


def print_table(title, points):
    """One markdown table of ``points`` (inertia, radius, length)."""
    print(f"\n### {title}\n")
    print("| I [kg m²] | r [mm] | l [mm] | " + " | ".join(
        f"{t:g} °C: pp µm / RR / mode Hz" for t in TEMPERATURES_C) + " |")
    print("|---" * (3 + len(TEMPERATURES_C)) + "|")
    for inertia, radius, length in points:
        cells = row(inertia, radius, length)
        text = (" | ".join(f"{pp:.2f} / {rr:.2f} / {f:.0f}" for pp, rr, f in cells)
                if cells else "static state not found")
        print(f"| {inertia:.3g} | {radius:.2f} | {length:.1f} | {text} |", flush=True)


def main():
    """Both scans."""
    print_table("free", itertools.product((0.95e-4, 1.3e-4, 1.9e-4, 2.85e-4),
                                          (17.0, 24.0, 30.0), (7.0, 14.0, 21.0)))
    i0, r0, l0 = CALIBRATED
    print_table("at the paper's mode", [
        (i, r0 * (i / i0) ** (1 / 6), l0) for i in (0.95e-4, 1.3e-4, 1.9e-4, 2.85e-4)]
        + [(1.9e-4, (r0**3 * l0 * (1.9e-4 / i0) ** 0.5 / 14.0) ** (1 / 3), 14.0)])


if __name__ == "__main__":
    main()
