"""Film-mode scan behind docs/calibration.md, step 1 (MODEL.md §11 v3).

The undamped film mode of the pair's W5 at the paper's three band conditions
(20 °C with C = 10 and 60 µm, 39.4 °C with C = 35 µm) for candidate journals
and inertias within ±50 % of MODEL.md §10's table, and the transaxle's W2, W4
(39.4 °C, and W4 at 24.2 °C) with the calibrated values.

    python scripts/film_mode_scan.py

The mode scales as f ∝ η^0.5 r³ l / (C √I): the static film carries the mean
Petrov drag (∝ η r³ l / C), and the film stiffness is W/h with W ∝ η u / h.
So f(10 µm)/f(60 µm) = 6.0 and f(39.4 °C)/f(20 °C) = √(η ratio) = 0.667 for
any journal, where the paper's bands imply 6.3 and about 0.60.
"""

from rattle_sweep.model import resolve_case
from rattle_sweep.modes import natural_modes

TARGETS_HZ = {(20.0, 10.0): 1565.0, (20.0, 60.0): 249.0, (39.4, 35.0): 261.0}
CANDIDATES = [  # (radius_mm, length_mm, inertia_kg_m2) of W5
    (20.0, 14.0, 1.9e-4),  # MODEL.md §10's table
    (24.0, 21.0, 1.42e-4),
    (24.0, 20.0, 1.3e-4),  # chosen: near the least-squares optimum, no bound reached
    (25.0, 19.0, 1.5e-4),
    (22.0, 21.0, 0.95e-4),
]


def own_modes(case):
    """The lowest undamped mode each body dominates [Hz]."""
    out = {}
    for m in natural_modes(case):
        out.setdefault(m.dominant, m.frequency_hz)
    return out


def pair_row(radius_mm, length_mm, inertia):
    """W5's film mode at each target condition."""
    over = {"journals": {"W5": {"radius_mm": radius_mm, "length_mm": length_mm}},
            "bodies": {"W5": {"inertia_kg_m2": inertia}}}
    return {key: own_modes(resolve_case("pair", temperature_c=t, journal_clearance_um=c,
                                        gearbox_overrides=over))["W5"]
            for key in TARGETS_HZ for t, c in [key]}


def main():
    """Print the pair table and the transaxle's calibrated modes."""
    print("r mm  l mm  I kg m2  | " + "  ".join(f"{t:g} °C {c:g} µm (paper {f:g})"
                                              for (t, c), f in TARGETS_HZ.items()))
    for r, length, inertia in CANDIDATES:
        row = pair_row(r, length, inertia)
        print(f"{r:4g}  {length:4g}  {inertia:.3g} | "
              + "  ".join(f"{row[k]:7.0f} Hz" for k in TARGETS_HZ))
    at39 = own_modes(resolve_case("transaxle", temperature_c=39.4))
    at24 = own_modes(resolve_case("transaxle", temperature_c=24.2))
    lateral = min(f for name, f in at39.items() if "." in name)
    print(f"transaxle: W2 {at39['W2']:.0f} Hz (paper 198), W4 {at39['W4']:.0f} Hz (266) -> "
          f"{at24['W4']:.0f} Hz at 24.2 °C (352), W5 {at39['W5']:.0f} Hz, lowest lateral "
          f"{lateral:.0f} Hz")


if __name__ == "__main__":
    main()
