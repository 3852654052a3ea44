"""Per-phase wall time of one case, the steps of ``compute.compute`` / ``solve.run`` in order.

Usage: python benchmarks/phases.py [gearbox] [--profile]

The phases call the same functions as a sweep worker, one after the other, so
their sum is the case's cost: ``tables`` (pack: geometry and mesh tables),
``static state`` (Newton solve and the drag film), ``kernel`` (the time loop),
``metrics`` (wheel and shaft metrics, settling check), ``spectra`` (decimation
and FFT), ``modes`` (linearised modes), ``peaks`` (labelling and resonance
band), ``writing`` (the Parquet files of the case). ``tables cold`` is the
first pack of a geometry in a fresh process with no table cache.
"""

import argparse
import tempfile
import time

from rattle_sweep import solve
from rattle_sweep.compute import CaseResult, case_row
from rattle_sweep.kernels import newmark
from rattle_sweep.metrics import (
    expected_lines,
    peaks,
    shaft_metrics,
    spectra,
    wheel_metrics,
)
from rattle_sweep.model import pack, resolve_case
from rattle_sweep.modes import modes_columns, natural_modes
from rattle_sweep.solve import (
    Raw,
    allocate,
    settled,
    static_state,
    step_settings,
    steps_of,
)
from rattle_sweep.storage import prepare_dir, write_case

PHASES = ("tables", "static state", "kernel", "metrics", "spectra", "modes", "peaks", "writing")


def breakdown(gearbox="transaxle", temperature_c=39.4):
    """Wall time [s] of each phase of one default case (warm Numba cache)."""
    case = resolve_case(gearbox, temperature_c=temperature_c)
    t = {}
    clock = time.perf_counter
    start = clock()
    p = pack(case)
    t["tables"] = clock() - start
    dt, n_settle, n_window, block = steps_of(case)
    n_steps = n_settle + n_window
    out = allocate(p, n_steps // block)
    start = clock()
    x0, _ = static_state(p)
    if hasattr(solve, "drag_state"):  # the static flank loads too (MODEL.md v4 §13)
        h_static, w_static = solve.drag_state(p, x0)
    else:  # the code before issue 21 (run.py --before)
        h_static, w_static = solve.drag_film(p, x0), None
    t["static state"] = clock() - start
    start = clock()
    code = newmark.integrate(p, x0, step_settings(case.solver, dt, n_steps, n_settle, block),
                             out)
    t["kernel"] = clock() - start
    assert code == 0, code
    start = clock()
    settled(case, out.wheel, n_settle // block, dt * block)
    raw = Raw("ok", "", float("nan"), "", out.wheel, out.shaft, out.trackers, x0, h_static,
              dt * block, n_settle // block, n_window, 1.0, 0.0)
    raw.w_static = w_static
    metrics = wheel_metrics(case, raw)
    shafts = shaft_metrics(case, raw)
    t["metrics"] = clock() - start
    start = clock()
    spectra_cols = spectra(case, raw)
    t["spectra"] = clock() - start
    start = clock()
    try:
        modes = natural_modes(case, x0=raw.x0, p=p)
    except TypeError:  # the code before issue 14 (run.py --before) packs again here
        modes = natural_modes(case, x0=raw.x0)
    t["modes"] = clock() - start
    start = clock()
    peak_cols, bands = peaks(case, spectra_cols, modes)
    metrics.update(bands)
    t["peaks"] = clock() - start
    result = CaseResult(case.case_id, case_row(case, raw), metrics, shafts, spectra_cols,
                        peak_cols, None, modes_columns(modes), expected_lines(case))
    with tempfile.TemporaryDirectory() as tmp:
        start = clock()
        write_case(prepare_dir(tmp), result, case.parameters)
        t["writing"] = clock() - start
    t["total"] = sum(t[k] for k in PHASES)
    t["overhead / kernel"] = (t["total"] - t["kernel"]) / t["kernel"]
    return t


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("gearbox", nargs="?", default="transaxle")
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--json", action="store_true", help="Best of 3, as JSON.")
    args = parser.parse_args()
    breakdown(args.gearbox)  # compile / warm
    if args.json:
        import json

        runs = [breakdown(args.gearbox) for _ in range(3)]
        print(json.dumps(min(runs, key=lambda r: r["total"])))
        return
    if args.profile:
        import cProfile
        import pstats

        prof = cProfile.Profile()
        prof.enable()
        t = breakdown(args.gearbox)
        prof.disable()
        pstats.Stats(prof).sort_stats("cumulative").print_stats(45)
    else:
        t = breakdown(args.gearbox)
    for k, v in t.items():
        print(f"{k:>20}: {v:.3f}")


if __name__ == "__main__":
    main()
