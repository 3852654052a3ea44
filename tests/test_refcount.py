"""No reference counting in the time loop, on any CPU target (issue 22, benchmarks/NOTES.md).

Numba's reference-count pruning is an LLVM pass whose success depends on the
control flow the target's cost model leaves (inlining, unrolling): the same
source kept 51 ``NRT_incref`` call sites under ``skylake-avx512`` and 151 under
``znver5``, and the pair step ran 2.5x slower for it. The kernels are written
so the time loop creates, slices and returns no array and gets no tuple of
arrays; this test compiles them for several targets (each in its own process
and Numba cache, without running them: the arguments are built under the host
target by a child process and only their types reach the compiler) and counts
the call sites in the optimised IR (``scripts/nrt_sites.py``).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

from nrt_sites import count_module  # noqa: E402

TARGETS = ("generic", "skylake-avx512", "znver5")
MAX_SITES = 20  # NRT_incref + NRT_decref over every kernel a case uses (issue 22 item 2)
# The time loop (issue 22 item 1) is met: 0 call sites on its cycles under generic,
# skylake-avx512 and znver5 since the loop has one exit and every helper it calls uses
# every array it takes on every path and returns once (the block store's 20 sites came
# from its `k < n_blocks` test inside the helper; benchmarks/NOTES.md, "integrate in named
# parts"). The totals (item 2) are not: 655 call sites over all kernels on the Zen 3 host
# of 2026-12-22 (integrate 39 increfs + 203 decrefs, evaluate 41 + 160, fd_jacobian
# 35 + 121: the arrays each kernel allocates or takes from its tuples, released at its
# exit), 718 on every target before forces_call.
# Not strict: an unexpected pass shows as XPASS.
NOT_MET = pytest.mark.xfail(strict=False, reason="issue 22 item 2: 655 reference-count call "
                            "sites over all kernels measured (target <= 20)")
# One cold compile of every kernel takes 1.5 CPU-minutes (znver5 alone: 91 s) to 3 minutes
# of wall time when two run side by side on the shared 2-core machine; the three targets
# take ~6 minutes, so they run under `make refcount` (RATTLE_REFCOUNT=1), not `make test`.
TARGETS_COMPILED = pytest.mark.skipif(os.environ.get("RATTLE_REFCOUNT") != "1",
                                      reason="make refcount compiles the three targets")


@pytest.fixture(scope="module")
def counts(tmp_path_factory):
    """``{target: nrt_sites record}``, the targets compiled two at a time."""
    procs = {}
    results = {}
    pending = list(TARGETS)
    while pending or procs:
        while pending and len(procs) < 2:
            target = pending.pop(0)
            env = dict(os.environ, NUMBA_CPU_NAME=target, NUMBA_CPU_FEATURES="",
                       NUMBA_CACHE_DIR=str(tmp_path_factory.mktemp(f"numba-{target}")))
            procs[target] = subprocess.Popen(
                [sys.executable, str(ROOT / "scripts" / "nrt_sites.py")], env=env,
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        target, proc = next(iter(procs.items()))
        out, err = proc.communicate(timeout=1800)
        del procs[target]
        assert proc.returncode == 0, err[-2000:]
        results[target] = json.loads(out)
    return results


@pytest.mark.slow
@TARGETS_COMPILED
@pytest.mark.parametrize("target", TARGETS)
def test_each_target_is_compiled_for_itself_without_running(counts, target):
    # The code generator took the target (its CPU name; the vector types differ), and
    # the counting process never ran that code: znver5 and skylake-avx512 would die of
    # SIGILL on a host without AVX-512 (returncode checked in the fixture).
    record = counts[target]
    assert record["codegen_cpu"] == target
    assert set(record["kernels"]) == {"integrate", "evaluate", "fd_jacobian",
                                      "gather_channels", "decimate_outputs",
                                      "line_integral_table"}


@pytest.mark.slow
@TARGETS_COMPILED
@pytest.mark.parametrize("target", TARGETS)
def test_time_loop_has_no_reference_counts(counts, target):
    record = counts[target]
    assert record["cpu_name"] == target
    loops = {name: k["in_loop"] for name, k in record["kernels"].items()}
    assert loops["integrate"] == 0, record
    assert loops["evaluate"] == 0, record


@pytest.mark.slow
@TARGETS_COMPILED
@NOT_MET
@pytest.mark.parametrize("target", TARGETS)
def test_all_kernels_have_few_reference_count_sites(counts, target):
    assert counts[target]["total"] <= MAX_SITES, counts[target]


IR_WITH_LOOP = """
define i32 @"integrate_1"(i8* %a) {
entry:
  call void @NRT_incref(i8* %a)
  br label %head
head:                                             ; preds = %entry, %body
  br i1 true, label %body, label %exit
body:                                             ; preds = %head
  call void @NRT_decref(i8* %a)
  call void @"helper"(i8* %a)
  br label %head
exit:                                             ; preds = %head
  call void @NRT_decref(i8* %a)
  ret i32 0
}
define void @"helper"(i8* %a) {
entry:
  call void @NRT_incref(i8* %a)
  ret void
}
define i32 @"cpython.integrate_1"(i8* %a) {
entry:
  call void @NRT_incref(i8* %a)
  ret i32 0
}
"""


def test_counter_finds_calls_in_loops_and_in_callees():
    # The loop holds one decref and a call of a function that increfs: 2 in the loop;
    # the wrapper is not counted; 2 increfs (entry, helper) and 2 decrefs in all.
    assert count_module(IR_WITH_LOOP, "integrate") == {"incref": 2, "decref": 2, "in_loop": 2}


@pytest.mark.slow
def test_the_time_loop_keeps_no_reference_counts_on_the_host_target(tmp_path):
    """In every ``make test`` (the three targets above need ``make refcount``).

    ``integrate`` alone, compiled for this machine in a fresh process and cache (about a
    minute of compile): no NRT_incref / NRT_decref call on the time loop's cycles, nor a
    call of a function that makes one. It failed on the loop whose block-store helper
    tested ``k < n_blocks`` inside itself (20 call sites, benchmarks/NOTES.md).
    """
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_NAME",
                                                            "NUMBA_CPU_FEATURES")}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "nrt_sites.py"), "--only",
                           "integrate"], env=env, capture_output=True, text=True,
                          timeout=1800)
    assert proc.returncode == 0, proc.stderr[-2000:]
    record = json.loads(proc.stdout)
    assert list(record["kernels"]) == ["integrate"]
    assert record["kernels"]["integrate"]["in_loop"] == 0, record
