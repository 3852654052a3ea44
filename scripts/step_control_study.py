"""Convergence study of the step control (docs/numerics.md, "Step control").

    python scripts/step_control_study.py [--out docs/step-control.md]

For cases with and without flank switches, every compared quantity of
``benchmarks/scipy_compare.py`` (per wheel: film mean, peak-to-peak, minimum,
RR max, mesh line, order-2 line; 0.4 s simulated, last 0.3 s analysed) against
a fixed-step reference at dt = 0.25 µs, for the paper's fixed step and for the
step control (``Solver.step_error_tol``) at several base steps. Reports the
worst relative error, the wall time and the force evaluations per base step.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from scipy_compare import Problem, newmark_run  # noqa: E402

from rattle_sweep.model import Solver  # noqa: E402

CASES = (("pair", 80.0, "no impacts, no flank switch (v4 load rule)"),
         ("pair", 120.0, "two-sided rattle: flank switches"),
         ("transaxle", 60.0, "RR max 62 without free flights (v4 load rule), chaotic"))
FIXED_US = (20.0, 10.0, 5.0, 2.0, 1.0, 0.5)
CONTROLLED = ((20.0, 1e-3), (20.0, 1e-4), (10.0, 1e-4), (5.0, 1e-4), (5.0, 1e-5))


def point_errors(gearbox="pair", temperature_c=120.0, span_s=0.1):
    """Drive-film error at the 20 µs instants (point samples, block = 1) [nm]: mean, max.

    The stored block means are a right-endpoint quadrature of each 20 µs block,
    first order in dt whatever the integrator; point samples show the state's error.
    """
    from rattle_sweep.kernels import newmark
    from rattle_sweep.kernels.layout import INFO_EVALUATIONS, W_H_DRIVE
    from rattle_sweep.solve import allocate, step_settings

    prob = Problem(gearbox, temperature_c)

    def film(dt, tol):
        n = int(round(span_s / dt))
        out = allocate(prob.p, n)
        newmark.integrate(prob.p, prob.x0, step_settings(Solver(step_error_tol=tol), dt, n, 0, 1),
                          out)
        k = int(round(20e-6 / dt))
        return out.wheel[k - 1::k, 0, W_H_DRIVE], out.info[INFO_EVALUATIONS] / n

    ref, _ = film(0.25e-6, 0.0)
    rows = []
    for dt_us in (20.0, 10.0, 5.0, 2.0):
        for tol in (0.0, 1e-4):
            h, evals = film(dt_us * 1e-6, tol)
            # A refined step stores its sub-steps' mean, not the end point: skip those.
            err = np.abs(h - ref)
            rows.append((dt_us, tol, float(np.median(err) * 1e9), float(np.mean(err) * 1e9),
                         evals))
    return rows


def study(log=print):
    """Rows ``(case, regime, impacts, scheme, worst, median, wall s, evaluations/step)``."""
    rows = []
    for gearbox, temperature, what in CASES:
        prob = Problem(gearbox, temperature)
        newmark_run(prob, 20e-6)  # compile
        ref, _, impacts, _ = newmark_run(prob, 0.25e-6)
        settings = [(f"fixed {dt:g} µs", dt, Solver()) for dt in FIXED_US]
        settings += [(f"controlled {dt:g} µs, tol {tol:g}", dt, Solver(step_error_tol=tol))
                     for dt, tol in CONTROLLED]
        for label, dt_us, solver in settings:
            start = time.perf_counter()
            q, wall, _, evals = newmark_run(prob, dt_us * 1e-6, solver)
            err = np.abs(q - ref) / np.abs(ref)
            row = (f"{gearbox} {temperature:g} °C", what, impacts, label, float(err.max()),
                   float(np.median(err)), wall, evals)
            log(row, time.perf_counter() - start)
            rows.append(row)
    return rows


def markdown(rows, points=()):
    """The study as a markdown page."""
    lines = ["# Step control: convergence study", "",
             "Written by `scripts/step_control_study.py`. Worst and median relative error "
             "of the compared quantities (benchmarks/scipy_compare.py) against the fixed "
             "step at 0.25 µs; wall time of the kernel for 0.4 s simulated; force "
             "evaluations per base step. The machine was shared with other jobs: compare "
             "wall times within a case only.", "",
             "| case | regime | impacts in window | scheme | worst error | median error | "
             "wall ms | evaluations / step |", "|---|---|---|---|---|---|---|---|"]
    for case, what, impacts, label, worst, median, wall, evals in rows:
        lines.append(f"| {case} | {what} | {impacts} | {label} | {worst:.2e} | {median:.2e} | "
                     f"{wall * 1e3:.1f} | {evals:.2f} |")
    lines += ["", "## The state across flank switches (pair, 120 °C, 0.1 s)", "",
              "Drive film at the 20 µs instants from point samples (block = 1) against "
              "dt = 0.25 µs [nm]. A step refined by the step control stores the mean of its "
              "sub-steps instead of its end point, which the median barely sees.", "",
              "| base dt µs | step_error_tol | median error nm | mean error nm | "
              "evaluations / step |", "|---|---|---|---|---|"]
    for dt_us, tol, median, mean, evals in points:
        lines.append(f"| {dt_us:g} | {tol:g} | {median:.3f} | {mean:.3f} | {evals:.2f} |")
    return "\n".join(lines) + "\n"


def main():
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/step-control.md"))
    args = parser.parse_args()
    args.out.write_text(markdown(study(), point_errors()))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
