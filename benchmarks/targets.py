"""The kernels' speed per CPU target (issue 22): one process and one Numba cache each.

    python benchmarks/targets.py [--quick]    # writes its section of benchmarks/README.md

For ``generic``, ``haswell``, the host and, where this CPU can execute them,
``skylake-avx512`` and ``znver5``, a child process with ``NUMBA_CPU_NAME`` set
(``NUMBA_CPU_FEATURES`` empty: the target's own features, not the host's) and its
own ``NUMBA_CACHE_DIR`` times the production pair and transaxle loops (39.4 °C,
dt = 2 µs, from the static state) and the naive pair kernel
(``benchmarks/naive_pair.py``) in the same process, alternating, and reports
steps/s. The targets' children run round after round (the first round of each
compiles into its empty cache), so a burst of load on the shared machine falls on
all targets alike; each figure is the min and the median over the warm rounds'
runs. ``run.py`` (``make bench``) includes the same section.
"""

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import lockcheck  # noqa: E402
from sections import replace_section  # noqa: E402

# What a target's code needs of the CPU (its defining instruction sets, /proc/cpuinfo names).
NEEDS = {
    "generic": (),
    "haswell": ("avx2", "fma", "bmi2", "movbe"),
    "skylake-avx512": ("avx512f", "avx512dq", "avx512bw", "avx512vl", "avx512cd"),
    "znver5": ("avx512f", "avx512dq", "avx512bw", "avx512vl", "avx512_vnni", "avx512_bf16",
               "avx512_vp2intersect", "avx_vnni"),
}
TARGETS = ("generic", "haswell", "host", "skylake-avx512", "znver5")
SPREAD_TARGET = 1.5  # issue 22: fastest / slowest target
RATE_TARGETS = {"pair": 5e6, "transaxle": 2e6}  # steps/s on the 2-core AMD machines
SUMMARY_FLAGS = ("sse4_2", "avx", "avx2", "fma", "bmi2", "avx512f", "avx512bw", "avx512vl",
                 "avx512_vnni", "avx512_bf16")
LIBRARIES = ("numpy", "numba", "llvmlite", "scipy", "pandas", "pyarrow", "joblib")


def cpu_info():
    """``(model name, set of flags)`` of this machine's first CPU."""
    model, flags = platform.processor() or platform.machine(), set()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and model == (platform.processor()
                                                             or platform.machine()):
                    model = value.strip()
                elif key.strip() == "flags" and not flags:
                    flags = set(value.split())
    except OSError:
        pass
    return model, flags


def runnable(target, flags):
    """``None`` when this CPU can execute ``target``'s code, else what it lacks."""
    if target == "host":
        return None
    missing = [f for f in NEEDS[target] if f not in flags]
    return ", ".join(missing) if missing else None


# ---------------------------------------------------------------- the child (one target)


def measure(n_pair, n_transaxle, repeat):
    """Steps/s of the production pair and transaxle loops and the naive pair kernel."""
    import naive_pair
    import numba
    import numpy as np
    from numba.core.registry import cpu_target

    from rattle_sweep.kernels import newmark
    from rattle_sweep.model import Solver, pack, resolve_case
    from rattle_sweep.solve import allocate, static_state, step_settings

    start = time.perf_counter()
    runs = {}
    for gearbox in ("pair", "transaxle"):
        case = resolve_case(gearbox, temperature_c=39.4)
        p = pack(case)
        x0, _ = static_state(p)
        n = n_pair if gearbox == "pair" else n_transaxle

        def production(n=n, p=p, x0=x0):
            out = allocate(p, n // 10)
            t0 = time.perf_counter()
            status = newmark.integrate(p, x0, step_settings(Solver(), 2e-6, n, 0, 10), out)
            elapsed = time.perf_counter() - t0
            assert status == 0
            return n / elapsed

        runs[gearbox] = (production, [])
        if gearbox == "pair":
            s = case.solver
            naive_pair.check_pair(p)
            h = np.zeros(n)

            def naive(n=n, p=p, x0=x0, s=s, h=h):
                t0 = time.perf_counter()
                evaluations = naive_pair.run(p, x0[0], 2e-6, n, s.beta, s.gamma, s.tolerance,
                                             s.max_iterations, h)
                elapsed = time.perf_counter() - t0
                assert evaluations >= n
                return n / elapsed

            runs["naive pair"] = (naive, [])
    for func, _ in runs.values():  # compile (or load) and warm up
        func()
    prepared_s = time.perf_counter() - start
    ratios = []
    for _ in range(repeat):  # alternating: production pair, naive pair, transaxle
        for func, rates in runs.values():
            rates.append(func())
        ratios.append(runs["pair"][1][-1] / runs["naive pair"][1][-1])
    codegen = cpu_target.target_context.codegen()
    return {"rates": {k: r for k, (_, r) in runs.items()}, "pair_over_naive": ratios,
            "codegen_cpu": codegen._get_host_cpu_name(), "numba": numba.__version__,
            "compile_or_load_s": prepared_s, "versions": lockcheck.versions(LIBRARIES)}


# ---------------------------------------------------------------- the parent


def _child_env(target, cache):
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    env["NUMBA_CACHE_DIR"] = str(cache)
    if target != "host":
        env["NUMBA_CPU_NAME"] = target
        env["NUMBA_CPU_FEATURES"] = ""  # the target's own features, not the host's
    return env


def run_targets(quick=False, rounds=None, log=print):
    """Every target's figures: ``{"cpu", "flags", "targets": {name: record}, "load"}``."""
    model, flags = cpu_info()
    rounds = rounds or (2 if quick else 4)
    n_pair, n_trans, repeat = (200_000, 60_000, 2) if quick else (1_000_000, 300_000, 3)
    work = Path(tempfile.mkdtemp(prefix="rattle-targets-"))
    records = {}
    loads = []
    try:
        todo = []
        for target in TARGETS:
            lacking = runnable(target, flags)
            if lacking:
                records[target] = {"not_runnable": f"not runnable on this host (lacks {lacking})"}
            else:
                records[target] = {"runs": []}
                todo.append(target)
        for k in range(rounds):  # round 0 compiles into each target's empty cache
            for target in todo:
                cmd = [sys.executable, __file__, "--child", str(n_pair), str(n_trans),
                       str(repeat)]
                t0 = time.perf_counter()
                proc = subprocess.run(cmd, env=_child_env(target, work / target),
                                      capture_output=True, text=True)
                if proc.returncode != 0:
                    raise RuntimeError(f"target {target}: {proc.stderr[-2000:]}")
                record = json.loads(proc.stdout.splitlines()[-1])
                record["process_s"] = time.perf_counter() - t0
                record["round"] = k
                records[target]["runs"].append(record)
                loads.append(os.getloadavg()[0])
                log(f"round {k} {target}: " + ", ".join(
                    f"{g} {max(r) / 1e6:.2f} M" for g, r in record["rates"].items()))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    for target in todo:
        runs = records[target]["runs"]
        warm = [r for r in runs if r["round"] > 0] or runs
        summary = {}
        for gearbox in ("pair", "transaxle", "naive pair"):
            rates = [x for r in warm for x in r["rates"][gearbox]]
            summary[gearbox] = {"max": max(rates), "median": statistics.median(rates),
                                "min": min(rates)}
        ratios = [x for r in warm for x in r["pair_over_naive"]]
        summary["pair_over_naive"] = {"median": statistics.median(ratios), "min": min(ratios),
                                      "max": max(ratios)}
        summary["cold_s"] = runs[0]["process_s"]
        summary["warm_s"] = statistics.median(r["process_s"] for r in warm)
        summary["codegen_cpu"] = runs[0]["codegen_cpu"]
        summary["versions"] = runs[0]["versions"]
        records[target].update(summary)
    return {"cpu": model, "flags": sorted(f for f in SUMMARY_FLAGS if f in flags),
            "targets": records, "load": (min(loads, default=float("nan")),
                                         max(loads, default=float("nan"))),
            "when": f"{datetime.now(UTC):%Y-%m-%d %H:%M} UTC", "quick": quick,
            "rounds": rounds, "repeat": repeat, "steps": (n_pair, n_trans)}


def section(res):
    """The README's section of the per-target figures (markdown lines)."""
    recs = res["targets"]
    measured = {t: r for t, r in recs.items() if "not_runnable" not in r}
    versions = next(iter(measured.values()))["versions"] if measured else {}
    lines = [
        "## Per CPU target (issue 22; `benchmarks/targets.py`)", "",
        f"Run {res['when']} on {res['cpu']} ({os.cpu_count()} cores; flags: "
        f"{', '.join(res['flags']) or 'none of the summarised'}); "
        + ", ".join(f"{k} {v}" for k, v in versions.items())
        + f"; 1-min load {res['load'][0]:.1f}-{res['load'][1]:.1f} during the run (the "
        "machine is shared: absolute rates carry that load). Each target in its own "
        f"process and Numba cache, {res['rounds']} rounds interleaved across targets "
        f"(the first compiles and is not counted), {res['repeat']} alternating runs each: "
        f"{res['steps'][0]:,} pair steps, {res['steps'][1]:,} transaxle steps, 39.4 °C, "
        "dt = 2 µs. Steps/s as max / median of the warm runs; *pair / naive* is the "
        "production pair loop against the naive one-mesh kernel (`benchmarks/naive_pair.py`) "
        "run alternately in the same process (median, min-max). *Process s*: the whole "
        "child (imports, tables, static state, the timed runs); the first one compiles "
        "every kernel into its empty cache. `make bench-targets` rewrites this section "
        "alone: the other sections keep the run and machine named at the top.", "",
        "| target | compiled for | pair steps/s | transaxle steps/s | naive pair steps/s | "
        "pair / naive | first process s (compiles) | warm process s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for target, r in recs.items():
        if "not_runnable" in r:
            lines.append(f"| {target} | {r['not_runnable']} | - | - | - | - | - | - |")
            continue
        ratio = r["pair_over_naive"]
        cells = [f"{r[g]['max'] / 1e6:.2f} M / {r[g]['median'] / 1e6:.2f} M"
                 for g in ("pair", "transaxle", "naive pair")]
        lines.append(f"| {target} | {r['codegen_cpu']} | " + " | ".join(cells)
                     + f" | {ratio['median']:.2f}× ({ratio['min']:.2f}-{ratio['max']:.2f}) | "
                     f"{r['cold_s']:.0f} | {r['warm_s']:.1f} |")
    lines += ["", "| target (issue 22) | measured | met |", "|---|---|---|"]
    for t, m, ok in checks(res):
        lines.append(f"| {t} | {m} | {'yes' if ok else '**no**'} |")
    lines.append("")
    return lines


def checks(res):
    """``(target, measured, met)`` of issue 22's speed targets on this run."""
    measured = {t: r for t, r in res["targets"].items() if "not_runnable" not in r}
    out = []
    if not measured:
        return out
    for gearbox in ("pair", "transaxle"):
        best = {t: r[gearbox]["max"] for t, r in measured.items()}
        spread = max(best.values()) / min(best.values())
        out.append((f"{gearbox}: spread across targets <= {SPREAD_TARGET}× (best runs)",
                    f"{spread:.2f}× ({min(best, key=best.get)} slowest)",
                    spread <= SPREAD_TARGET))
        worst = min(best.values())
        out.append((f"{gearbox} >= {RATE_TARGETS[gearbox] / 1e6:.0f} M steps/s on every target",
                    f"{worst / 1e6:.2f} M on the slowest ({max(best.values()) / 1e6:.2f} M "
                    "on the fastest)", worst >= RATE_TARGETS[gearbox]))
    ratio = min(r["pair_over_naive"]["median"] for r in measured.values())
    out.append(("production pair loop >= 1.0× the naive pair kernel (every target, median)",
                f"{ratio:.2f}×", ratio >= 1.0))
    return out


BEGIN, END = "<!-- targets: begin -->", "<!-- targets: end -->"


def write_section(res, readme=HERE / "README.md"):
    """Replace (or append) the per-target section of the README between its markers."""
    text = readme.read_text() if readme.exists() else "# Benchmarks\n"
    text = replace_section(text, BEGIN, END, list(section(res)))
    readme.write_text(text)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="Fewer steps and rounds.")
    parser.add_argument("--json", type=Path, help="Also write the raw figures here.")
    args = parser.parse_args()
    lockcheck.refuse_unlocked()
    res = run_targets(args.quick)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))
    lockcheck.refuse_unlocked()  # again: nothing may have changed the environment meanwhile
    write_section(res)
    for t, m, ok in checks(res):
        print(f"{'met    ' if ok else 'NOT MET'} {t}: {m}")


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "--child":
        print(json.dumps(measure(*(int(a) for a in sys.argv[2:]))))
        sys.exit(0)
    main()
