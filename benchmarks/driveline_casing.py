"""Cost of the clutch damper's input-shaft DOF and of the casing response (issue 15).

Both as ratios measured in the same run: the transaxle kernel's time per step
with ``[driveline] kind = "damper"`` against the prescribed input shaft, and
the casing post-processing (the modal response of the bearing loads and the
two casing channels' decimation and spectra) against the whole case's time.
"""

import time

from rattle_sweep.kernels import newmark
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.solve import allocate, static_state, step_settings

DT = 2e-6
DAMPER = {"driveline": {"kind": "damper"}}


def _best(func, repeat=3):
    """Smallest CPU time of ``repeat`` calls [s] (CPU time: robust to a loaded machine)."""
    times = []
    for _ in range(repeat):
        start = time.process_time()
        func()
        times.append(time.process_time() - start)
    return min(times)


def _stepper(overrides, n_steps):
    case = resolve_case("transaxle", temperature_c=39.4, gearbox_overrides=overrides)
    p = pack(case)
    x0, _ = static_state(p)

    def go(n=n_steps):
        out = allocate(p, n // 10)
        newmark.integrate(p, x0, step_settings(Solver(), DT, n, 0, 10), out)

    go(100)
    return go


def driveline_cost(n_steps, rounds=20):
    """``(µs/step prescribed, µs/step with damper, extra fraction)``.

    Short runs alternated ``rounds`` times; the extra fraction is the median of
    the back-to-back pairs' ratios (each pair shares the machine's load of its
    moment), the times the smallest CPU time of each (the least disturbed run).
    """
    import statistics

    runs = {"prescribed": _stepper({}, n_steps), "damper": _stepper(DAMPER, n_steps)}
    best = {k: float("inf") for k in runs}
    ratios = []
    for _ in range(rounds):
        t = {name: _best(go, 1) for name, go in runs.items()}
        ratios.append(t["damper"] / t["prescribed"])
        best = {k: min(best[k], t[k]) for k in runs}
    prescribed, damper = best["prescribed"] / n_steps, best["damper"] / n_steps
    return prescribed * 1e6, damper * 1e6, statistics.median(ratios) - 1.0


def casing_cost():
    """``(case s, casing s, fraction)`` of one default transaxle case (1.8 s simulated)."""
    from rattle_sweep.casing import sensor_accelerations
    from rattle_sweep.compute import compute
    from rattle_sweep.metrics import spectra

    case = resolve_case("transaxle", temperature_c=39.4)
    start = time.perf_counter()
    result = compute(case)
    total = time.perf_counter() - start
    raw = result.raw
    acc = sensor_accelerations(case, raw)
    t_response = _best(lambda: sensor_accelerations(case, raw))
    t_with = _best(lambda: spectra(case, raw, acc))
    t_without = _best(lambda: spectra(case, raw))
    casing = t_response + max(0.0, t_with - t_without)
    return total, casing, casing / total


def driveline_cost_fresh(n_steps, rounds=20):
    """:func:`driveline_cost` in a fresh interpreter, as the CLI runs the kernel.

    In the bench's own process, after ``baseline.py`` is imported, the damper path
    reads +24-27 % instead of +1-6 % (reproducible, cause not found: the prescribed
    path and the compiled signature are the same; benchmarks/NOTES.md).
    """
    import json
    import subprocess
    import sys
    from pathlib import Path

    here = str(Path(__file__).resolve().parent)
    code = (f"import json, sys; sys.path.insert(0, {here!r}); from driveline_casing import "
            f"driveline_cost; print(json.dumps(driveline_cost({n_steps}, {rounds})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return tuple(json.loads(out.stdout.strip().splitlines()[-1]))
