"""Count Numba reference-count call sites in the kernels' optimised LLVM IR.

    NUMBA_CPU_NAME=znver5 NUMBA_CPU_FEATURES= NUMBA_CACHE_DIR=$(mktemp -d) \
        python scripts/nrt_sites.py          # prints one JSON record
    python scripts/nrt_sites.py --only integrate   # one kernel (the suite's host check)

Compiles (does not run: the target may not be this CPU) every kernel a case
and its analysis use, for the CPU target Numba was given, and counts the
``call ... @NRT_incref`` / ``@NRT_decref`` instructions in each entry point's
final module (``dispatcher.inspect_llvm``: the IR after Numba's module passes
and its reference-count pruning, what the machine code is made from). The
Python-boundary wrappers (``cpython.*``, ``cfunc.*``) are left out: they run
once per call from Python, not per step.

*In a loop* means: the call sits in a basic block that lies on a cycle of its
function's control-flow graph (a non-trivial strongly connected component,
from the ``; preds =`` lists LLVM prints), or in a block of a loop that calls a
function of the module which itself has such calls. For ``integrate`` that is
every call the time loop can make per step.

The kernels' argument values are built by a child process under the host
target (``pack`` runs the compiled mesh-table builder) and pickled to this one,
which only calls ``dispatcher.compile(signature)`` and ``inspect_llvm`` on the
``numba.typeof`` of them: no code of the requested target ever runs, so
``znver5`` or ``skylake-avx512`` can be counted on a CPU without AVX-512.

Run in a fresh process per target with its own cache directory: a cache hit
would return the IR of whatever target compiled it first.
"""

import json
import os
import pickle
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

NRT = re.compile(r"\bcall\b.*@NRT_(incref|decref)\b")
CALL = re.compile(r"\bcall\b[^@]*@(\"[^\"]+\"|[\w.$]+)\(")
DEFINE = re.compile(r"^define\b.*?@(\"[^\"]+\"|[\w.$]+)\(")
LABEL = re.compile(r"^(\"[^\"]+\"|[\w.$-]+):")
PREDS = re.compile(r";\s*preds\s*=\s*(.*)$")
VECTOR = re.compile(r"<(\d+) x double>")
WRAPPERS = ("cpython.", "cfunc.")


def parse_functions(ir_text):
    """``{name: [(label, preds, lines)]}`` of every function defined in ``ir_text``."""
    functions = {}
    current = None
    for line in ir_text.splitlines():
        if current is None:
            m = DEFINE.match(line)
            if m:
                current = functions.setdefault(m.group(1).strip('"'), [])
                current.append(["%entry.0", [], []])
            continue
        if line.startswith("}"):
            current = None
            continue
        m = LABEL.match(line)
        if m:
            preds = PREDS.search(line)
            names = [p.strip().lstrip("%").strip('"') for p in preds.group(1).split(",")] \
                if preds else []
            current.append([m.group(1).strip('"'), names, []])
            continue
        current[-1][2].append(line)
    # The entry block carries no label; a function's first labelled block may be it.
    for blocks in functions.values():
        if not blocks[0][2]:
            blocks.pop(0)
    return functions


def cyclic_blocks(blocks):
    """Labels of the blocks that lie on a cycle (Tarjan's SCCs, iterative)."""
    succ = {b[0]: [] for b in blocks}
    self_loop = set()
    for label, preds, _ in blocks:
        for p in preds:
            if p in succ:
                succ[p].append(label)
                if p == label:
                    self_loop.add(label)
    index, low, on_stack, stack, cyclic = {}, {}, set(), [], set()
    counter = 0
    for root in succ:
        if root in index:
            continue
        work = [(root, iter(succ[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(succ[child])))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.append(w)
                    if w == node:
                        break
                if len(component) > 1 or node in self_loop:
                    cyclic.update(component)
    return cyclic


def count_module(ir_text, entry):
    """NRT call sites of one final module: totals and those inside ``entry``'s loops."""
    functions = parse_functions(ir_text)
    kernel_fns = {n: b for n, b in functions.items()
                  if not n.startswith(WRAPPERS) and not n.startswith("NRT_")}
    own = {}
    calls = {}
    for name, blocks in kernel_fns.items():
        own[name] = sum(1 for _, _, lines in blocks for ln in lines if NRT.search(ln))
        calls[name] = {c.strip('"') for _, _, lines in blocks for ln in lines
                       for c in CALL.findall(ln)}

    def reaches_nrt(name, seen=()):
        if own.get(name, 0):
            return True
        return any(c in kernel_fns and c not in seen and reaches_nrt(c, (*seen, name))
                   for c in calls.get(name, ()))

    in_loop = 0
    for name, blocks in kernel_fns.items():
        if entry not in name:
            continue
        cyclic = cyclic_blocks(blocks)
        for label, _, lines in blocks:
            if label not in cyclic:
                continue
            for ln in lines:
                if NRT.search(ln):
                    in_loop += 1
                else:
                    in_loop += sum(1 for c in CALL.findall(ln)
                                   if c.strip('"') in kernel_fns and reaches_nrt(c.strip('"')))
    incref = sum(1 for blocks in kernel_fns.values() for _, _, lines in blocks
                 for ln in lines if NRT.search(ln) and "NRT_incref" in ln)
    decref = sum(1 for blocks in kernel_fns.values() for _, _, lines in blocks
                 for ln in lines if NRT.search(ln) and "NRT_decref" in ln)
    return {"incref": incref, "decref": decref, "in_loop": in_loop}


def _prepared_arguments():
    """``[(name, args)]`` of every kernel a case uses (the pair: the same types).

    Building them runs compiled code (``pack`` builds the mesh tables with compiled
    kernels, ``static_state`` is not needed), so this runs in a parent process under the
    host target (``prepare``); the child only compiles.
    """
    from rattle_sweep.model import pack, resolve_case
    from rattle_sweep.solve import allocate, step_settings

    case = resolve_case("pair")  # one mesh table to build: the transaxle compiles the same
    p = pack(case)
    x0 = np.zeros(p.inertia.size + 2 * p.mass.size + (1 if p.input_dof >= 0 else 0))
    settings = step_settings(case.solver, 2e-6, 20, 10, 10)
    out = allocate(p, 2)
    index = np.zeros(1, np.int64)
    series = np.zeros((8, 1))
    v = np.zeros(x0.size)
    nm = p.driver.size
    return [
        ("integrate", (p, x0, settings, out)),
        ("evaluate", (0.0, x0, v, p, v.copy(), np.zeros((nm, 2)), np.zeros((nm, 2)))),
        ("fd_jacobian", (p, x0, np.ones(x0.size), np.ones(x0.size))),
        ("gather_channels", (np.zeros((8, 1, 8)), np.zeros((8, 0, 3)), index, index,
                             np.ones(1), index[:0], index[:0], series, np.arange(8))),
        ("decimate_outputs", (series, np.ones(3), 2, 0, 1, 0)),
        ("line_integral_table", _table_args()),
    ]


def _table_args():
    """Arguments of ``line_integral_table`` as ``rattle_sweep.tables`` passes them."""
    import inspect

    from rattle_sweep.kernels import tables

    kinds = {"size": 16, "helical": True, "j_max": 1, "nodes": np.ones(8), "weights": np.ones(8)}
    names = inspect.signature(tables.line_integral_table.py_func).parameters
    return tuple(kinds.get(n, 1.0) for n in names)


def _dispatchers():
    """``{name: dispatcher}`` of the entry points ``_prepared_arguments`` names."""
    from rattle_sweep.kernels import decimate, newmark, statics, tables

    return {"integrate": newmark.integrate, "evaluate": newmark.evaluate,
            "fd_jacobian": statics.fd_jacobian, "gather_channels": decimate.gather_channels,
            "decimate_outputs": decimate.decimate_outputs,
            "line_integral_table": tables.line_integral_table}


def prepare(path):
    """Pickle the entry points' arguments to ``path`` (run under the host target)."""
    with open(path, "wb") as fh:
        pickle.dump(_prepared_arguments(), fh)


def _arguments_from_host():
    """The arguments, built by a child process under the host target and unpickled here.

    The child gets this process's environment without ``NUMBA_CPU_NAME`` /
    ``NUMBA_CPU_FEATURES`` (so a target this CPU cannot execute never runs) and the
    project's usual cache (host code, which it may reuse).
    """
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "NUMBA_CACHE_DIR")}
    with tempfile.TemporaryDirectory(prefix="nrt-args-") as tmp:
        path = Path(tmp) / "args.pickle"
        subprocess.run([sys.executable, __file__, "--prepare", str(path)], env=env,
                       check=True)
        with open(path, "rb") as fh:
            return pickle.load(fh)


def main(only=None):
    """Compile every entry point (or those named in ``only``) for this process's target.

    Prints the counts as JSON.
    """
    import llvmlite
    import numba
    from numba.core import config
    from numba.core.registry import cpu_target

    codegen = cpu_target.target_context.codegen()
    record = {"cpu_name": config.CPU_NAME or "host", "cpu_features": config.CPU_FEATURES,
              # what the code generator compiles for (the host CPU's name when unset)
              "codegen_cpu": codegen._get_host_cpu_name(),
              "host_cpu": llvmlite.binding.get_host_cpu_name(), "numba": numba.__version__,
              "llvmlite": llvmlite.__version__, "kernels": {}}
    arguments = _arguments_from_host()
    dispatchers = _dispatchers()
    start = time.perf_counter()
    for name, args in arguments:
        if only and name not in only:
            continue
        dispatcher = dispatchers[name]
        sig = tuple(numba.typeof(a) for a in args)
        dispatcher.compile(sig)  # compiles only: nothing of the target's code runs here
        ir_text = dispatcher.inspect_llvm(sig)
        record["kernels"][name] = count_module(ir_text, name)
        # The target shows in the vector types the optimiser chose (a check that the
        # code generator took NUMBA_CPU_NAME: <2 x double> for generic, wider with AVX).
        record["kernels"][name]["vector_types"] = dict(sorted(
            (f"<{w} x double>", ir_text.count(f"<{w} x double>"))
            for w in set(VECTOR.findall(ir_text))))
    record["compile_s"] = round(time.perf_counter() - start, 1)
    record["total"] = sum(k["incref"] + k["decref"] for k in record["kernels"].values())
    record["in_loop"] = sum(k["in_loop"] for k in record["kernels"].values())
    json.dump(record, sys.stdout)
    print()
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--prepare":
        prepare(sys.argv[2])
        sys.exit(0)
    if "NUMBA_CACHE_DIR" not in os.environ:  # never the shared cache: see the docstring
        import tempfile

        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="nrt-sites-")
    names = sys.argv[2].split(",") if len(sys.argv) == 3 and sys.argv[1] == "--only" else None
    sys.exit(main(names))
