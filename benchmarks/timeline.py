"""Timeline of one sweep: when each step of ``make run`` happens, parent and workers.

Usage: python benchmarks/timeline.py [--out DIR] [CLI ARGS...]
(default: ``temperature 20:80:5``, ``make run``'s sweep, into a temporary directory)

Runs the CLI in a child process whose sweep functions are wrapped (nothing in
the package changes): the child logs time stamps of its start, the end of its
imports, the plan, the warm-up, each result's arrival and write, and its exit;
each worker logs its process start (from ``/proc``), its first case, and each
case's start and end. Prints the merged timeline, in seconds since the launch.
"""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LOG_ENV = "RATTLE_SWEEP_TIMELINE_LOG"


def _log(event, **extra):
    with open(os.environ[LOG_ENV], "a") as fh:
        fh.write(json.dumps({"t": time.time(), "pid": os.getpid(), "event": event, **extra})
                 + "\n")


def _process_start():
    """Wall-clock start of this process [s since the epoch], from /proc."""
    ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
    boot = next(float(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                if line.startswith("btime"))
    return boot + ticks / os.sysconf("SC_CLK_TCK")


def _timed_run_one(case, with_ts, parent_pid=None):
    """``run_one`` with time stamps (pickled by value into the worker, being in __main__)."""
    from rattle_sweep.worker import run_one

    if not getattr(sys, "_timeline_started", False):  # once per worker process
        sys._timeline_started = True
        _log("worker process start", at=_process_start())
    _log("case start", case=case.case_id[:8])
    result = run_one(case, with_ts, parent_pid)
    _log("case end", case=case.case_id[:8], wall_s=result.case["wall_s"])
    return result


def child(argv):
    """The CLI with its sweep steps wrapped."""
    _log("child start", at=_process_start())
    from rattle_sweep import cli, sweep

    _log("cli imported")

    def wrap(module, name, before=None, after=None):
        original = getattr(module, name)

        def wrapped(*args, **kwargs):
            if before:
                _log(before)
            value = original(*args, **kwargs)
            if after:
                _log(after)
            return value

        setattr(module, name, wrapped)

    wrap(sweep, "prepare", after="plan done")
    wrap(sweep, "warm_up", "warm-up start", "warm-up done")
    wrap(sweep, "_dask_client", "dask client start", "dask client ready")
    wrap(sweep, "_execute", after="sweep done")
    wrap(sweep, "execute", after="execute returns (cluster closed)")
    original_write = sweep.write_case

    def write(out, result, params):
        _log("result arrives", case=result.case_id[:8])
        original_write(out, result, params)
        _log("written", case=result.case_id[:8])

    sweep.write_case = write
    sweep.run_one = _timed_run_one
    sys.argv = ["rattle-sweep", *argv]
    try:
        cli.main()
    finally:
        _log("child exit")


def main():
    args = sys.argv[1:]
    if args and args[0] == "--child":
        return child(args[1:])
    work = Path(tempfile.mkdtemp(prefix="rattle-timeline-"))
    if "--out" not in args:
        args = [*(args or ["temperature", "20:80:5"]), "--out", str(work / "out")]
    log = work / "timeline.jsonl"
    env = dict(os.environ, **{LOG_ENV: str(log)})
    launch = time.time()
    subprocess.run([sys.executable, __file__, "--child", *args], env=env, check=False,
                   stdout=subprocess.DEVNULL)
    end = time.time()
    events = [json.loads(line) for line in log.read_text().splitlines()]
    rows = []
    for e in events:
        t = e.pop("at", e["t"])  # a process start: when the process began, not its log line
        rows.append((t - launch, e["pid"], e["event"],
                     " ".join(f"{k}={v}" for k, v in e.items() if k not in ("t", "pid", "event"))))
    rows.append((end - launch, 0, "launcher sees exit", ""))
    rows.sort()
    for t, pid, event, extra in rows:
        print(f"{t:7.2f}  {pid:>7}  {event:<22} {extra}")


if __name__ == "__main__":
    main()
