"""No reference counting in the time loop, on any CPU target (issue 22, benchmarks/NOTES.md).

Numba's reference-count pruning is an LLVM pass whose success depends on the
control flow the target's cost model leaves (inlining, unrolling): the same
source kept 51 ``NRT_incref`` call sites under ``skylake-avx512`` and 151 under
``znver5``, and the pair step ran 2.5x slower for it. The kernels are written
so the time loop creates, slices and returns no array and gets no tuple of
arrays; this test compiles them for several targets (each in its own process
and Numba cache, without running them) and counts the call sites in the
optimised IR (``scripts/nrt_sites.py``).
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
# Not met yet (issue 22 items 1, 2): measured with scripts/nrt_sites.py on the host
# target (Zen 1), the loop still holds 20 call sites after the tuples left it (20 before:
# all of them _store_block's array parameters), and all kernels 878 (905 before): see
# benchmarks/NOTES.md. Not strict: the three
# targets were not all measured, and an unexpected pass is reported (XPASS), not hidden.
NOT_MET = pytest.mark.xfail(strict=False, reason="issue 22: reference counts left in the "
                            "time loop (20 call sites on the host target)")
# Three cold compiles of every kernel cost 4-5 CPU-minutes each: while the target is not met
# they run under `make refcount` (RATTLE_REFCOUNT=1), not in every `make test`.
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
@NOT_MET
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
