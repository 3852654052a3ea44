"""``make bench``: speed and memory of rattle-sweep, written to benchmarks/README.md.

Every target is a ratio measured in this run (absolute times vary between
machines); steps per second are reported beside them with the machine.
Usage: python benchmarks/run.py [--quick]
"""

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from baseline import integrate_direct, lines_of  # noqa: E402
from driveline_casing import casing_cost, driveline_cost, driveline_cost_fresh  # noqa: E402
from scipy_compare import compare  # noqa: E402

from rattle_sweep.kernels import newmark  # noqa: E402
from rattle_sweep.kernels.layout import INFO_EVALUATIONS  # noqa: E402
from rattle_sweep.model import Solver, pack, resolve_case  # noqa: E402
from rattle_sweep.solve import allocate, static_state, step_settings  # noqa: E402

DT = 2e-6


def best_of(func, repeat=3):
    """Smallest wall time of ``repeat`` calls [s]."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)


def kernel_speed(gearbox, n_steps):
    """Production and baseline steps per second, evaluations, time per evaluation."""
    case = resolve_case(gearbox, temperature_c=39.4)
    p = pack(case)
    x0, _ = static_state(p)
    block = 10

    def production(n=n_steps):
        out = allocate(p, n // block)
        newmark.integrate(p, x0, step_settings(Solver(), DT, n, 0, block), out)
        return out.info[INFO_EVALUATIONS]

    lines = lines_of(case)

    def baseline(n=n_steps // 10):
        return integrate_direct(p, lines, x0, DT, n, 1 / 6, 0.5, 1e-6, 20)[1]

    production(100)
    baseline(10)
    t_prod = best_of(production)
    evals = production() / n_steps
    t_base = best_of(baseline) * 10
    # One force evaluation, timed through the kernel's evaluate() in a loop.
    from rattle_sweep.kernels.newmark import evaluate as kernel_eval

    acc, h, loads = np.zeros(x0.size), np.zeros((p.driver.size, 2)), np.zeros((p.driver.size, 2))
    v = np.zeros(x0.size)
    kernel_eval(0.0, x0, v, p, acc, h, loads)
    n_eval = 20000
    start = time.perf_counter()
    for k in range(n_eval):
        kernel_eval(k * DT, x0, v, p, acc, h, loads)
    t_eval = (time.perf_counter() - start) / n_eval
    return {"steps_per_s": n_steps / t_prod, "baseline_steps_per_s": n_steps / t_base,
            "ratio": t_base / t_prod, "evals_per_step": evals, "eval_us": t_eval * 1e6,
            "step_us": t_prod / n_steps * 1e6}


def tree_rss_kib(pid):
    """Resident memory of a process and all its descendants [KiB]."""
    total = 0
    children = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
                children.setdefault(ppid, []).append(int(entry))
            except OSError:
                continue
    stack = [pid]
    while stack:
        q = stack.pop()
        try:
            with open(f"/proc/{q}/status") as fh:
                for line in fh:
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1])
        except OSError:
            pass
        stack.extend(children.get(q, []))
    return total


def run_measured(cmd, env=None):
    """Run a command; return (wall s, peak process-tree RSS MiB, returncode)."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    peak = [0]

    def poll():
        while proc.poll() is None:
            peak[0] = max(peak[0], tree_rss_kib(proc.pid))
            time.sleep(0.05)

    thread = threading.Thread(target=poll)
    thread.start()
    proc.wait()
    thread.join()
    return time.perf_counter() - start, peak[0] / 1024, proc.returncode


def sweep_scaling(work, n_cases, duration_s):
    """Wall time of the same sweep with 1 and 2 workers."""
    exe = str(Path(sys.executable).parent / "rattle-sweep")
    temps = ",".join(str(20 + 5 * k) for k in range(n_cases))
    out = {}
    for jobs in (1, 2):
        target = work / f"scale-{jobs}"
        wall, rss, rc = run_measured([exe, "temperature", temps, "--gearbox", "transaxle",
                                      "--duration-s", str(duration_s), "--jobs", str(jobs),
                                      "--out", str(target)])
        out[jobs] = (wall, rss, rc)
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="Smaller sizes (a smoke run).")
    args = parser.parse_args()
    steps = 200_000 if args.quick else 1_000_000
    rows = {}
    for gearbox in ("pair", "transaxle"):
        rows[gearbox] = kernel_speed(gearbox, steps if gearbox == "pair" else steps // 3)
        print(gearbox, rows[gearbox], flush=True)
    driveline = driveline_cost_fresh(steps // 10, rounds=20)
    in_process = driveline_cost(steps // 10, rounds=20)
    casing = casing_cost()
    print("driveline", driveline, "in process", in_process, "casing", casing, flush=True)
    scipy_rows = []
    for temperature in (20.0, 80.0):
        for target in (1e-2, 1e-3):
            result = compare(temperature, target, log=lambda *a: None)
            scipy_rows.append((temperature, target, result))
            print("scipy", temperature, target, result, flush=True)
    exe = str(Path(sys.executable).parent / "rattle-sweep")
    work = Path(tempfile.mkdtemp(prefix="rattle-bench-"))
    try:
        # Cold (empty Numba cache) vs warm start of `rattle-sweep run`.
        env = dict(os.environ, NUMBA_CACHE_DIR=str(work / "numba-cache"))
        run_cmd = [exe, "run", "--gearbox", "pair", "--temperature-c", "20", "--duration-s",
                   "0.1", "--out", str(work / "run")]
        cold = run_measured(run_cmd, env)
        warm = run_measured(run_cmd, env)
        print("cold/warm", cold, warm, flush=True)
        # `make run`'s sweep: 13 transaxle cases, warm cache.
        make_run = run_measured([exe, "temperature", "20:80:5", "--out", str(work / "make-run")])
        print("make run", make_run, flush=True)
        # Memory against duration and against the number of cases.
        mem_duration = {d: run_measured([exe, "temperature", "40", "--duration-s", str(d),
                                         "--jobs", "1", "--out", str(work / f"d{d}")])[1]
                        for d in (0.3, 1.2, 4.8 if not args.quick else 2.4)}
        mem_cases = {n: run_measured([exe, "temperature", ",".join(str(20 + k) for k in range(n)),
                                      "--duration-s", "0.3", "--jobs", "2",
                                      "--out", str(work / f"n{n}")])[1]
                     for n in (2, 8)}
        print("memory", mem_duration, mem_cases, flush=True)
        n_cases, duration = (4, 1.2) if args.quick else (8, 6.0)
        scaling = sweep_scaling(work, n_cases, duration)
        print("scaling", scaling, flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    write_readme(rows, scipy_rows, cold, warm, make_run, mem_duration, mem_cases, scaling,
                 n_cases, duration, args.quick, driveline, casing, in_process)


def write_readme(rows, scipy_rows, cold, warm, make_run, mem_duration, mem_cases, scaling,
                 n_cases, duration, quick, driveline, casing, in_process):
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(line.split(":", 1)[1].strip() for line in fh if "model name" in line)
    except (OSError, StopIteration):
        pass
    s1, s2 = scaling[1][0], scaling[2][0]
    lines = [
        "# Benchmarks", "",
        f"Written by `make bench` (`python benchmarks/run.py{' --quick' if quick else ''}`) on "
        f"{datetime.now(UTC):%Y-%m-%d %H:%M} UTC; machine: {cpu}, {os.cpu_count()} "
        f"cores, Python {platform.python_version()}. Targets are ratios measured in the same "
        "run; absolute figures vary between machines and runs.", "",
        "## Kernel (one core, dt = 2 µs, 39.4 °C)", "",
        "| gearbox | steps/s | baseline steps/s | speed-up vs baseline | force evaluations / "
        "step | one force evaluation µs | step µs | step / evaluation |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for gearbox, r in rows.items():
        lines.append(f"| {gearbox} | {r['steps_per_s']:,.0f} | {r['baseline_steps_per_s']:,.0f} "
                     f"| {r['ratio']:.1f}× | {r['evals_per_step']:.2f} | {r['eval_us']:.2f} | "
                     f"{r['step_us']:.2f} | {r['step_us'] / r['eval_us']:.2f} |")
    lines += [
        "", "The baseline (`benchmarks/baseline.py`) is the direct transcription: every force "
        "evaluation integrates each contact line with 8-point Gauss-Legendre at the true "
        "sign change of the sliding speed, per tooth pair, with the excitation's "
        "trigonometry each time; the production kernel interpolates tables of the same "
        "integrals over one base pitch. The evaluation time is measured through the "
        "Python-callable `evaluate()`, so it includes a call overhead the time loop does not "
        "pay: the step/evaluation ratio is a lower bound.", "",
        "## Against SciPy's solve_ivp (pair, same Numba-compiled equations)", "",
        "0.2 s simulated from the static state; film mean, peak-to-peak and minimum, the "
        "largest wheel acceleration and the mesh-line and order-2 spectral amplitudes over "
        "the last 0.15 s, each within the target of a Newmark reference at dt = 0.25 µs. "
        "Each method at its cheapest setting meeting the target "
        "(`benchmarks/scipy_compare.py`).", "",
        "| case | target | Newmark | LSODA | Radau | LSODA / Newmark | Radau / Newmark |",
        "|---|---|---|---|---|---|---|",
    ]
    for temperature, target, r in scipy_rows:
        cells = {name: ("-" if r.get(name) is None else
                        f"{r[name]['setting']}, {r[name]['wall_s'] * 1e3:.1f} ms")
                 for name in ("Newmark", "LSODA", "Radau")}
        ratios = {name: ("-" if r.get(name) is None or "Newmark" not in r else
                         f"{r[name]['wall_s'] / r['Newmark']['wall_s']:.0f}×")
                  for name in ("LSODA", "Radau")}
        lines.append(f"| {temperature:g} °C | {target:.0e} | {cells['Newmark']} | "
                     f"{cells['LSODA']} | {cells['Radau']} | {ratios['LSODA']} | "
                     f"{ratios['Radau']} |")
    lines += [
        "", "## Driveline DOF and casing response (issue 15)", "",
        f"Transaxle kernel, one core: {driveline[0]:.2f} µs/step with the prescribed input "
        f"shaft, {driveline[1]:.2f} µs/step with the clutch damper's input-shaft DOF "
        f"(`[driveline] kind = \"damper\"`; least disturbed runs); extra cost "
        f"{driveline[2]:+.1%} (median of 20 back-to-back pairs, CPU time, in a fresh "
        f"interpreter; in this bench's own process {in_process[2]:+.1%}, see the notes). "
        "Casing "
        "post-processing "
        f"(modal response of the bearing loads, the two casing channels' decimation and "
        f"spectra): {casing[1] * 1e3:.0f} ms of a {casing[0]:.1f} s transaxle case "
        f"(default 0.6 + 1.2 s): {casing[2]:.1%}.",
        "",
        "## Sweeps and start-up", "",
        "| what | wall s | peak RSS of the process tree MiB |", "|---|---|---|",
        f"| `rattle-sweep run` (pair, 0.1 s), cold Numba cache | {cold[0]:.1f} | {cold[1]:.0f} |",
        f"| the same, warm cache | {warm[0]:.1f} | {warm[1]:.0f} |",
        f"| `make run`'s sweep (13 transaxle cases, 2 workers, warm) | {make_run[0]:.1f} | "
        f"{make_run[1]:.0f} |",
        f"| {n_cases}-case transaxle sweep ({duration:g} s windows), 1 worker | {s1:.1f} | "
        f"{scaling[1][1]:.0f} |",
        f"| the same, 2 workers | {s2:.1f} | {scaling[2][1]:.0f} |", "",
        f"Sweep speed-up with 2 workers: {s1 / s2:.2f} (efficiency {s1 / s2 / 2:.0%}).", "",
        "Peak memory against the analysis window (1 case, 1 worker): "
        + ", ".join(f"{d:g} s: {m:.0f} MiB" for d, m in mem_duration.items())
        + "; against the number of cases (2 workers, 0.3 s windows): "
        + ", ".join(f"{n} cases: {m:.0f} MiB" for n, m in mem_cases.items()) + ".", "",
    ]
    pair, trans = rows["pair"], rows["transaxle"]
    evals = max(pair["evals_per_step"], trans["evals_per_step"])
    worst_ivp = min((min(r["LSODA"]["wall_s"], r["Radau"]["wall_s"]) / r["Newmark"]["wall_s"]
                     for _, _, r in scipy_rows if {"LSODA", "Radau", "Newmark"} <= set(r)),
                    default=float("nan"))  # --quick runs no solve_ivp
    checks = [
        ("pair kernel >= 3× its baseline", f"{pair['ratio']:.1f}×", pair["ratio"] >= 3),
        ("transaxle kernel >= 3× its baseline", f"{trans['ratio']:.1f}×", trans["ratio"] >= 3),
        ("<= 2 force evaluations per step", f"{evals:.2f}", evals <= 2),
        (">= 20× the best solve_ivp at equal accuracy (worst case)", f"{worst_ivp:.0f}×",
         worst_ivp >= 20),
        ("2-worker sweep efficiency >= 90 %", f"{s1 / s2 / 2:.0%}", s1 / s2 / 2 >= 0.9),
        ("`make run` <= 30 s warm", f"{make_run[0]:.1f} s", make_run[0] <= 30),
        ("`make run` peak memory <= 1 GiB", f"{make_run[1]:.0f} MiB", make_run[1] <= 1024),
        ("driveline DOF <= 15 % of a transaxle step", f"{driveline[2]:+.1%}",
         driveline[2] <= 0.15),
        ("casing post-processing <= 10 % of a case's time", f"{casing[2]:.1%}",
         casing[2] <= 0.10),
    ]
    lines += ["## Targets", "", "| target | measured | met |", "|---|---|---|"]
    lines += [f"| {t} | {m} | {'yes' if ok else '**no**'} |" for t, m, ok in checks]
    lines += ["", "Where a target is missed, see the notes below.", ""]
    notes = HERE / "NOTES.md"
    if notes.exists():
        lines += [notes.read_text()]
    (HERE / "README.md").write_text("\n".join(lines))
    print(f"wrote {HERE / 'README.md'}")


if __name__ == "__main__":
    main()
