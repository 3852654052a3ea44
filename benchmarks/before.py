"""The code before issue 14, measured beside the current code in the same ``make bench`` run.

``old_tree()`` extracts the package at :data:`BASE_REV` (``git archive``) into a
temporary folder; a subprocess with that folder first on ``PYTHONPATH`` runs the
old code (its own Numba cache, keyed on its kernel sources). ``kernel_rate``
and ``phases`` run the same measurement on either tree, alternately, so both
see the same machine load.
"""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

BASE_REV = "07ddd83"  # main before issue 14 (Performance)
HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

KERNEL_SNIPPET = r"""
import json, sys, time
from rattle_sweep.kernels import newmark
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.solve import allocate, static_state, step_settings
gearbox, n = sys.argv[1], int(sys.argv[2])
p = pack(resolve_case(gearbox, temperature_c=39.4))
x0, _ = static_state(p)
settings = step_settings(Solver(), 2e-6, n, 0, 10)
out = allocate(p, n // 10)
newmark.integrate(p, x0, settings, out)
best = min(
    (lambda t0: (newmark.integrate(p, x0, settings, out), time.perf_counter() - t0)[1])(
        time.perf_counter()) for _ in range(5))
print(json.dumps(n / best))
"""


def old_tree():
    """Folder holding the package at BASE_REV, or None (not a git checkout)."""
    target = Path(tempfile.mkdtemp(prefix="rattle-before-"))
    try:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", BASE_REV, "rattle_sweep",
                                  "kernels"], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", str(target)], input=archive.stdout, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    (target / "rattle_sweep" / "kernels").symlink_to("../kernels")
    return target


def _run(tree, args):
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
        env.pop("NUMBA_CACHE_DIR", None)  # the old code keys its own cache
    out = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True,
                         cwd=tempfile.gettempdir(), check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def kernel_rate(tree, gearbox, n_steps):
    """Steps per second of ``tree``'s kernel (None: the current code), best of 5."""
    return _run(tree, ["-c", KERNEL_SNIPPET, gearbox, str(n_steps)])


def phases(tree, gearbox="transaxle"):
    """Per-phase breakdown (benchmarks/phases.py, current version) on ``tree``'s code."""
    return _run(tree, [str(HERE / "phases.py"), gearbox, "--json"])
