"""``make bench``: speed and memory of rattle-sweep, written to benchmarks/README.md.

Every target is a ratio measured in this run (absolute times vary between
machines); steps per second are reported beside them with the machine.
Usage: python benchmarks/run.py [--quick] [--scale]

The per-CPU-target section (``benchmarks/targets.py``: generic, haswell, the host,
and the AVX-512 targets where this CPU runs them, each in its own process and
cache, with the naive pair kernel as baseline) can be run alone:
``make bench-targets``.

``--scale`` adds the 200-case sweep on a Dask LocalCluster of 2 workers
against joblib (long: a few minutes).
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

import before  # noqa: E402
import lockcheck  # noqa: E402
import scipy_compare  # noqa: E402
import targets  # noqa: E402
from baseline import integrate_direct, lines_of  # noqa: E402
from driveline_casing import casing_cost, driveline_cost, driveline_cost_fresh  # noqa: E402
from phases import PHASES, breakdown  # noqa: E402

from rattle_sweep.kernels import newmark  # noqa: E402
from rattle_sweep.kernels.layout import INFO_EVALUATIONS  # noqa: E402
from rattle_sweep.model import Solver, pack, resolve_case  # noqa: E402
from rattle_sweep.solve import allocate, static_state, step_settings  # noqa: E402

DT = 2e-6
# The kernel targets of issue 14, as ratios to the kernel before it measured in the
# same run: 6 M steps/s (pair) and 2 M (transaxle) against 3.07 M and 1.10 M then.
KERNEL_TARGETS = {"pair": 6.0 / 3.07, "transaxle": 2.0 / 1.10}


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


def tree_rss_kib(pid, per_process=None):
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
                        kib = int(line.split()[1])
                        total += kib
                        if per_process is not None and q != pid:
                            per_process[q] = max(per_process.get(q, 0.0), kib / 1024)
        except OSError:
            pass
        stack.extend(children.get(q, []))
    return total


def run_measured(cmd, env=None, per_process=None, also=()):
    """Run a command; return (wall s, peak process-tree RSS MiB, returncode).

    ``per_process``: a dict filled with each descendant's peak RSS [MiB] by pid.
    ``also``: more pids (not the command's descendants: a running cluster's
    workers), each polled with its descendants, into ``per_process`` and the peak.
    """
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    peak = [0]

    def poll():
        while proc.poll() is None:
            total = tree_rss_kib(proc.pid, per_process)
            for pid in also:
                kib = tree_rss_kib(pid)
                total += kib
                if per_process is not None:
                    per_process[pid] = max(per_process.get(pid, 0.0), kib / 1024)
            peak[0] = max(peak[0], total)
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


def dask_scaling(work, n_cases=200, rounds=2):
    """The same ``n_cases`` pair sweep with joblib (2 workers) and Dask (2 workers, 1 thread).

    Default pair cases (1.2 s analysed after 0.6 s settling, ~0.35 s each on one
    core): a real sweep's case. Dask twice: on a LocalCluster started before and
    running (``--scheduler``; a user starts a cluster once), and with
    ``--dask-local 2``, which starts and closes its cluster inside the command.
    Per process: the largest worker (joblib: or the parent) and each Dask worker.
    The three alternate for ``rounds`` rounds; each keeps its fastest run.
    """
    from distributed import Client, LocalCluster

    exe = str(Path(sys.executable).parent / "rattle-sweep")
    temps = ",".join(f"{20 + 60 * k / (n_cases - 1):.4f}" for k in range(n_cases))
    base = [exe, "temperature", temps, "--gearbox", "pair", "--yes"]
    out = {}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        workers = list(client.run(os.getpid).values())
        runs = (("joblib", ["--jobs", "2"], ()),
                ("dask", ["--scheduler", cluster.scheduler_address], workers),
                ("dask_local", ["--dask-local", "2"], ()))
        for k in range(rounds):
            for name, extra, also in runs:
                per_process = {}
                wall, rss, rc = run_measured([*base, *extra, "--out",
                                              str(work / f"scale-{name}-{k}")],
                                             per_process=per_process, also=also)
                if name not in out or wall < out[name]["wall_s"]:
                    out[name] = {"wall_s": wall, "tree_mib": rss, "rc": rc,
                                 "largest_child_mib": max(per_process.values(),
                                                          default=float("nan")),
                                 "worker_mib": [per_process.get(w, float("nan")) for w in also]}
    return out


def kernel_before_after(quick):
    """Steps/s of the kernel before issue 14 and now, alternating subprocesses (best of 2)."""
    tree = before.old_tree()
    out = {}
    for gearbox in ("pair", "transaxle"):
        n = (300_000 if gearbox == "pair" else 100_000) * (1 if quick else 3)
        old, new = [], []
        for _ in range(2):
            if tree is not None:
                old.append(before.kernel_rate(tree, gearbox, n))
            new.append(before.kernel_rate(None, gearbox, n))
        out[gearbox] = {"before": max(old) if old else float("nan"), "now": max(new)}
    return tree, out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="Smaller sizes (a smoke run).")
    parser.add_argument("--scale", action="store_true",
                        help="Also the 200-case sweep on a Dask LocalCluster vs joblib (long).")
    args = parser.parse_args()
    lockcheck.refuse_unlocked()
    res = {"quick": args.quick}
    steps = 200_000 if args.quick else 1_000_000
    res["kernel"] = {}
    for gearbox in ("pair", "transaxle"):
        res["kernel"][gearbox] = kernel_speed(gearbox, steps if gearbox == "pair" else steps // 3)
        print(gearbox, res["kernel"][gearbox], flush=True)
    # Per CPU target, each in its own process and cache, with the naive pair kernel.
    res["targets"] = targets.run_targets(args.quick)
    tree, res["before_after"] = kernel_before_after(args.quick)
    print("kernel before/after", res["before_after"], flush=True)
    # Per-phase breakdown of one default transaxle case, before and now.
    breakdown("transaxle")  # warm
    res["phases"] = {"now": min((breakdown("transaxle") for _ in range(3)),
                                key=lambda r: r["total"])}
    res["phases"]["before"] = before.phases(tree) if tree is not None else None
    print("phases", res["phases"], flush=True)
    # The race against the compiled peers (its own section, as scipy_compare.py writes it).
    res["peers"] = scipy_compare.race(args.quick)
    print("peers", res["peers"], flush=True)
    res["driveline"] = driveline_cost_fresh(steps // 10, rounds=20)
    res["driveline_in_process"] = driveline_cost(steps // 10, rounds=20)
    res["casing"] = casing_cost()
    print("driveline", res["driveline"], "in process", res["driveline_in_process"], "casing",
          res["casing"], flush=True)
    exe = str(Path(sys.executable).parent / "rattle-sweep")
    work = Path(tempfile.mkdtemp(prefix="rattle-bench-"))
    try:
        # Cold (empty Numba and table caches) vs warm start of `rattle-sweep run`.
        env = dict(os.environ, NUMBA_CACHE_DIR=str(work / "numba-cache"))
        run_cmd = [exe, "run", "--gearbox", "pair", "--temperature-c", "20", "--duration-s",
                   "0.1", "--out", str(work / "run")]
        res["cold"] = run_measured(run_cmd, env)
        res["warm"] = run_measured(run_cmd, env)
        # `make run`'s sweep: 13 transaxle cases, cold caches, then warm.
        make_cmd = [exe, "temperature", "20:80:5"]
        cold_env = dict(os.environ, NUMBA_CACHE_DIR=str(work / "numba-cache-make-run"))
        res["make_run_cold"] = run_measured([*make_cmd, "--out", str(work / "mr-cold")],
                                            cold_env)
        res["make_run"] = min((run_measured([*make_cmd, "--out", str(work / f"mr-{k}")])
                               for k in range(2)), key=lambda r: r[0])
        print("make run", res["make_run_cold"], res["make_run"], flush=True)
        # Memory against duration and against the number of cases.
        res["mem_duration"] = {d: run_measured([exe, "temperature", "40", "--duration-s", str(d),
                                                "--jobs", "1", "--out", str(work / f"d{d}")])[1]
                               for d in (0.3, 1.2, 4.8 if not args.quick else 2.4)}
        res["mem_cases"] = {n: run_measured([exe, "temperature",
                                             ",".join(str(20 + k) for k in range(n)),
                                             "--duration-s", "0.3", "--jobs", "2",
                                             "--out", str(work / f"n{n}")])[1]
                            for n in (2, 8)}
        n_cases, duration = (4, 1.2) if args.quick else (8, 6.0)
        res["scaling"] = sweep_scaling(work, n_cases, duration)
        res["n_cases"], res["duration"] = n_cases, duration
        print("scaling", res["scaling"], flush=True)
        if args.scale:
            res["dask"] = dask_scaling(work, 20 if args.quick else 200)
            print("dask", res["dask"], flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
        if tree is not None:
            shutil.rmtree(tree, ignore_errors=True)
    try:
        load = os.getloadavg()
    except OSError:
        load = (float("nan"),) * 3
    res["load"] = load
    lockcheck.refuse_unlocked()  # again: nothing may have changed the environment meanwhile
    write_readme(res)


def write_readme(res):
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(line.split(":", 1)[1].strip() for line in fh if "model name" in line)
    except (OSError, StopIteration):
        pass
    quick = res["quick"]
    scaling = res["scaling"]
    s1, s2 = scaling[1][0], scaling[2][0]
    load = res["load"]
    lines = [
        "# Benchmarks", "",
        f"Written by `make bench` (`python benchmarks/run.py{' --quick' if quick else ''}"
        f"{' --scale' if 'dask' in res else ''}`) on "
        f"{datetime.now(UTC):%Y-%m-%d %H:%M} UTC; machine: {cpu}, {os.cpu_count()} "
        f"cores, Python {platform.python_version()}; load average at the end "
        f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (1 / 5 / 15 min: the machine is "
        "shared, so absolute times carry that load). Targets are ratios measured in the "
        "same run; absolute figures vary between machines and runs.", "",
        "## Kernel (one core, dt = 2 µs, 39.4 °C)", "",
        "| gearbox | steps/s | before issue 14 steps/s | now / before | baseline steps/s | "
        "speed-up vs baseline | force evaluations / step | step µs |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for gearbox, r in res["kernel"].items():
        ba = res["before_after"][gearbox]
        lines.append(f"| {gearbox} | {r['steps_per_s']:,.0f} | {ba['before']:,.0f} | "
                     f"{ba['now'] / ba['before']:.2f}× | {r['baseline_steps_per_s']:,.0f} "
                     f"| {r['ratio']:.1f}× | {r['evals_per_step']:.2f} | {r['step_us']:.2f} |")
    lines += [
        "", "*Before issue 14*: the kernel of commit "
        f"`{before.BASE_REV}` (main before the performance work), run in a subprocess "
        "alternating with the current one (best of two each, `benchmarks/before.py`). The "
        "baseline (`benchmarks/baseline.py`) is the direct transcription: every force "
        "evaluation integrates each contact line with 8-point Gauss-Legendre at the true "
        "sign change of the sliding speed, per tooth pair, with the excitation's "
        "trigonometry each time; the production kernel interpolates tables of the same "
        "integrals over one base pitch. Where a step's time goes: `benchmarks/NOTES.md`.", "",
        "## One transaxle case, phase by phase (1.8 s simulated at 2 µs, warm caches)", "",
        "| phase | before issue 14 s | now s |", "|---|---|---|",
    ]
    now, old = res["phases"]["now"], res["phases"]["before"] or {}
    for phase in (*PHASES, "total"):
        lines.append(f"| {phase} | {old.get(phase, float('nan')):.3f} | {now[phase]:.3f} |")
    lines.append(f"| overhead / kernel | {old.get('overhead / kernel', float('nan')):.0%} | "
                 f"{now['overhead / kernel']:.0%} |")
    lines += [
        "", "`benchmarks/phases.py` (the steps of a sweep worker, one after the other, then "
        "the parent's writing of the case): *tables* is pack (geometry and mesh tables), "
        "*static state* the Newton solve and the drag film, *metrics* the wheel and shaft "
        "metrics with the settling check.", "",
    ]
    lines += [scipy_compare.BEGIN, *scipy_compare.section(res["peers"]), scipy_compare.END]
    driveline, in_process, casing = res["driveline"], res["driveline_in_process"], res["casing"]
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
        f"| `rattle-sweep run` (pair, 0.1 s), cold Numba and table caches | "
        f"{res['cold'][0]:.1f} | {res['cold'][1]:.0f} |",
        f"| the same, warm caches | {res['warm'][0]:.1f} | {res['warm'][1]:.0f} |",
        f"| `make run`'s sweep (13 transaxle cases, 2 workers), cold caches | "
        f"{res['make_run_cold'][0]:.1f} | {res['make_run_cold'][1]:.0f} |",
        f"| the same, warm (best of 2) | {res['make_run'][0]:.1f} | {res['make_run'][1]:.0f} |",
        f"| {res['n_cases']}-case transaxle sweep ({res['duration']:g} s windows), 1 worker | "
        f"{s1:.1f} | {scaling[1][1]:.0f} |",
        f"| the same, 2 workers | {s2:.1f} | {scaling[2][1]:.0f} |",
    ]
    if "dask" in res:
        d = res["dask"]
        n = 20 if quick else 200
        lines += [
            f"| {n}-case pair sweep (default cases: 1.2 s analysed), joblib, 2 workers "
            "(each best of 2) | "
            f"{d['joblib']['wall_s']:.1f} | {d['joblib']['tree_mib']:.0f} |",
            f"| the same on a running Dask LocalCluster of 2 workers (`--scheduler`) | "
            f"{d['dask']['wall_s']:.1f} | {d['dask']['tree_mib']:.0f} |",
            f"| the same with `--dask-local 2` (the cluster's start and close included) | "
            f"{d['dask_local']['wall_s']:.1f} | {d['dask_local']['tree_mib']:.0f} |",
        ]
    lines += [
        "", f"Sweep speed-up with 2 workers: {s1 / s2:.2f} (efficiency {s1 / s2 / 2:.0%}).", "",
        "Peak memory against the analysis window (1 case, 1 worker): "
        + ", ".join(f"{d:g} s: {m:.0f} MiB" for d, m in res["mem_duration"].items())
        + "; against the number of cases (2 workers, 0.3 s windows): "
        + ", ".join(f"{n} cases: {m:.0f} MiB" for n, m in res["mem_cases"].items()) + ".", "",
    ]
    if "dask" in res:
        d = res["dask"]
        lines += [f"Memory per worker: joblib's largest process (a worker or the parent) "
                  f"{d['joblib']['largest_child_mib']:.0f} MiB; the running cluster's Dask "
                  "workers " + ", ".join(f"{m:.0f}" for m in d["dask"]["worker_mib"])
                  + f" MiB; `--dask-local`'s largest process "
                  f"{d['dask_local']['largest_child_mib']:.0f} MiB.", ""]
    kern = res["kernel"]
    pair, trans = kern["pair"], kern["transaxle"]
    ba = res["before_after"]
    evals = max(pair["evals_per_step"], trans["evals_per_step"])
    overhead = now["overhead / kernel"]
    checks = [
        ("pair kernel >= 3× its baseline", f"{pair['ratio']:.1f}×", pair["ratio"] >= 3),
        ("transaxle kernel >= 3× its baseline", f"{trans['ratio']:.1f}×", trans["ratio"] >= 3),
        ("<= 2 force evaluations per step", f"{evals:.2f}", evals <= 2),
    ]
    for gearbox, factor in KERNEL_TARGETS.items():
        r = ba[gearbox]["now"] / ba[gearbox]["before"]
        checks.append((f"{gearbox} kernel >= {factor:.2f}× the kernel before issue 14 "
                       f"({'6' if gearbox == 'pair' else '2'} M steps/s on the machine of "
                       "the issue)", f"{r:.2f}× ({ba[gearbox]['now'] / 1e6:.2f} M steps/s)",
                       r >= factor))
    checks += [
        ("per-case overhead <= 25 % of the kernel (transaxle case)", f"{overhead:.0%}",
         overhead <= 0.25),
        ("2-worker sweep efficiency >= 90 %", f"{s1 / s2 / 2:.0%}", s1 / s2 / 2 >= 0.9),
        ("`make run` <= 10 s warm", f"{res['make_run'][0]:.1f} s (cold "
         f"{res['make_run_cold'][0]:.1f} s)", res["make_run"][0] <= 10),
        ("`make run` peak memory <= 1 GiB", f"{res['make_run'][1]:.0f} MiB",
         res["make_run"][1] <= 1024),
        ("driveline DOF <= 15 % of a transaxle step", f"{res['driveline'][2]:+.1%}",
         res["driveline"][2] <= 0.15),
        ("casing post-processing <= 10 % of a case's time", f"{res['casing'][2]:.1%}",
         res["casing"][2] <= 0.10),
    ]
    if "dask" in res:
        d = res["dask"]
        r = d["dask"]["wall_s"] / d["joblib"]["wall_s"]
        r_local = d["dask_local"]["wall_s"] / d["joblib"]["wall_s"]
        checks.append(("Dask LocalCluster (2 workers, running) within 10 % of joblib's wall "
                       f"time ({20 if quick else 200} default pair cases, best of 2)",
                       f"{r:.2f}× (`--dask-local`, its start included: {r_local:.2f}×)",
                       r <= 1.10))
    else:
        checks.append(("Dask LocalCluster (2 workers) within 10 % of joblib's wall time",
                       "not run (`--scale`)", False))
    checks += scipy_compare.checks(res["peers"])
    checks += targets.checks(res["targets"])
    lines += [targets.BEGIN, *targets.section(res["targets"]), targets.END, ""]
    lines += ["## Targets", "", "| target | measured | met |", "|---|---|---|"]
    lines += [f"| {t} | {m} | {'yes' if ok else '**no**'} |" for t, m, ok in checks]
    lines += ["", "Where a target is missed, see the notes below.", ""]
    notes = HERE / "NOTES.md"
    if notes.exists():
        lines += [notes.read_text()]
    (HERE / "README.md").write_text("\n".join(lines))
    print(f"wrote {HERE / 'README.md'}")
    for t, m, ok in checks:
        print(f"{'met    ' if ok else 'NOT MET'} {t}: {m}")


if __name__ == "__main__":
    main()
