"""RR max of a rattling damper pair across dt, stage changes located or at step ends.

    python scripts/damper_events_study.py [--travels 0.3,0.4,0.45,0.6] [--temperature-c 80]

The built-in pair with ``[driveline] kind = "damper"`` and its pre-damper travel
cut (``pre_damper_angle_deg``) so that the wind-up crosses θ_1 on every firing;
for dt 2, 1, 0.5, 0.25 µs (0.6 s settling, 0.3 s window), once with the stage
changes located inside the step (the kernel's default) and once taken at step ends
(``StepSettings.locate_stages = False``). Prints one markdown row per variant:
the table of docs/convergence-driveline.md.
"""

import argparse

from rattle_sweep import solve
from rattle_sweep.compute import compute
from rattle_sweep.model import Solver, resolve_case

DTS_US = (2.0, 1.0, 0.5, 0.25)


def rr_max_across_dt(temperature_c, travel_deg, locate):
    """RR max of the pair's wheel at each of ``DTS_US``."""
    plain = solve.step_settings
    solve.step_settings = lambda *a, **k: plain(*a, **k)._replace(locate_stages=locate)
    try:
        rr = []
        for dt_us in DTS_US:
            case = resolve_case("pair", temperature_c=temperature_c,
                                solver=Solver(dt_us=dt_us, settle_s=0.6, duration_s=0.9),
                                gearbox_overrides={"driveline": {
                                    "kind": "damper", "pre_damper_angle_deg": travel_deg}})
            rr.append(float(compute(case).metrics["rr_max"][0]))
        return rr
    finally:
        solve.step_settings = plain


def main():
    """Print the table's rows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--travels", default="0.3,0.4,0.45,0.6",
                        help="pre-damper travels [deg], comma-separated")
    parser.add_argument("--temperature-c", type=float, default=80.0)
    args = parser.parse_args()
    print("| pre-damper travel | stage changes | "
          + " | ".join(f"dt {dt:g} µs" for dt in DTS_US) + " | spread |")
    print("|---" * (len(DTS_US) + 3) + "|")
    for travel in (float(t) for t in args.travels.split(",")):
        for locate in (False, True):
            rr = rr_max_across_dt(args.temperature_c, travel, locate)
            spread = 100.0 * (max(rr) / min(rr) - 1.0)
            print(f"| {travel:g}° | {'located' if locate else 'at step ends'} | "
                  + " | ".join(f"{r:.4f}" for r in rr) + f" | {spread:.2g} % |", flush=True)


if __name__ == "__main__":
    main()
