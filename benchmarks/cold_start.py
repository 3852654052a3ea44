"""Where a cold start's time goes: one transaxle case, phase by phase, empty Numba cache.

    python benchmarks/cold_start.py            # prints one JSON record

Runs itself in a child with a fresh ``NUMBA_CACHE_DIR`` (so the mesh-table and
filter caches beside it are empty too) and times, in that process: the imports
of the CLI and of the kernels' modules, then one default transaxle case at
39.4 °C through ``phases.breakdown`` twice. The first pass's phases include the
compilation of every kernel the phase calls first (tables: the mesh-table
builder; static state: the residual and its Jacobian; kernel: ``integrate``;
spectra: the decimation; modes: the stiffness), the second pass is the same
case warm, so *first − second* is each phase's compile (or cache write) time.
The sweep of ``make run`` compiles the same kernels in each of its workers
when their cache is empty.
"""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def child() -> dict:
    """The timings in this process (its cache directory must be empty)."""
    clock = time.perf_counter
    start = clock()
    import rattle_sweep.cli  # noqa: F401, PLC0415 (what the command imports first)

    imports_cli = clock() - start
    start = clock()
    sys.path.insert(0, str(HERE))
    import phases  # noqa: PLC0415 (imports the kernels' modules: no compile yet)

    imports_kernels = clock() - start
    cold = phases.breakdown("transaxle")
    warm = phases.breakdown("transaxle")
    compile_s = {k: cold[k] - warm[k] for k in phases.PHASES}
    return {"imports_cli_s": imports_cli, "imports_phases_s": imports_kernels, "cold": cold,
            "warm": warm, "compile_s": compile_s,
            "cache_files": sum(1 for _ in Path(os.environ["NUMBA_CACHE_DIR"]).rglob("*.nbc"))}


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="cold-start-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, __file__, "--child"], env=env,
                              capture_output=True, text=True)
        wall = time.perf_counter() - start
    if proc.returncode != 0:
        print(proc.stderr[-2000:], file=sys.stderr)
        return 1
    record = json.loads(proc.stdout.splitlines()[-1])
    record["process_s"] = wall
    print(json.dumps(record))
    return 0


if __name__ == "__main__":
    if sys.argv[1:] == ["--child"]:
        print(json.dumps(child()))
        sys.exit(0)
    sys.exit(main())
