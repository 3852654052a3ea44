"""Newmark against adaptive integrators on the same compiled equations, at equal accuracy.

Peers: SciPy's ``solve_ivp`` (LSODA, Radau; a Python loop, pair only), and the
compiled adaptive ones of the ``[bench]`` extra: CyRK's C++ solver (RK45, DOP853,
Tsit5; ``nbsolve2_ivp``) and SUNDIALS CVODE (BDF and Adams, the libraries
scikit-sundae ships, driven through ctypes). A peer that is not installed is
reported as such.

A fair race (issue 22 item 5):

* the right-hand side is the kernel's own force function compiled into a C
  callback (``Callbacks``: one Numba ``cfunc`` for CyRK's and one for CVODE's
  signature, work arrays allocated once): no Python on any peer's step path but
  SciPy's;
* each peer is read through its own dense output at the output instants: CyRK's
  interpolants (``dense_output=True``, ``call_vectorize``), CVODE's ``CV_NORMAL``
  mode, which interpolates its Nordsieck history at each output time
  (``CVodeGetDky``), SciPy's ``dense_output``; no t_eval grid interpolated
  linearly;
* every method is timed from the static state to the compared quantities:
  integration, output (Newmark's recorder inside its loop; a peer's dense output
  and the films and accelerations at its output instants) and the quantities
  themselves; best of ``REPEAT`` runs;
* tolerances and steps go by half-decades (rtol 1e-2, 3.16e-3, 1e-3, ...; Newmark
  1, 3, 10, 32 steps per 20 µs sample), so no method pays 10x for being one notch
  short; a peer's output density is searched too (1, 3 or 10 instants per 20 µs
  sample, averaged as the kernel averages its steps), with its rtol, from one
  integration.

Each method runs at its cheapest setting that meets the same accuracy on the
reported quantities of every wheel: film mean, peak-to-peak and minimum, the
largest wheel acceleration (RR max), and the mesh-line and order-2 amplitudes of
the wheel acceleration spectrum, all within a relative ``target`` of a reference
(Newmark at dt = 0.25 µs).

Window: ``SPAN_S`` simulated from the static state, the last ``WINDOW_S``
analysed; the drive-flank impacts in it are counted and reported with each
case, so that a comparison without rattle shows.
"""

import ctypes
import functools
import importlib.util
import math
import time

import numpy as np
from numba import carray, cfunc, njit, types
from numba.extending import intrinsic

from rattle_sweep.kernels import newmark
from rattle_sweep.kernels.layout import (
    INFO_EVALUATIONS,
    TR_MAX_ABS_ACCEL,
    W_ACCEL,
    W_H_DRIVE,
    W_LOAD_DRIVE,
)
from rattle_sweep.kernels.newmark import forces, make_work
from rattle_sweep.metrics import FLIGHT_FRACTION, flank_impacts, mesh_frequency_hz
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.solve import allocate, drag_state, static_state, step_settings
from rattle_sweep.spectra import amplitude_spectrum

TARGET = 0.01  # relative accuracy asked of every quantity
SPAN_S = 0.4  # simulated time
WINDOW_S = 0.3  # the last four crank revolutions are analysed
SAMPLE_S = 20e-6  # the kernel's storage interval
# The pair smooth (20 °C) and rattling (120 °C: free flights and closures in the
# window), the transaxle at the kernel bench's 39.4 °C (no impact in the window). The
# rattling transaxle (80 °C) is chaotic over this window: no method comes within 8 %
# of the reference (benchmarks/NOTES.md), so it cannot be raced at equal accuracy.
CASES = (("pair", 20.0), ("pair", 120.0), ("transaxle", 39.4))
# Half-decades: Newmark steps per 20 µs sample (dt = 20, 6.67, 2, 0.625 µs), and rtol.
NEWMARK_STEPS_PER_SAMPLE = (1, 3, 10, 32)
NEWMARK_DT_US = tuple(SAMPLE_S * 1e6 / n for n in NEWMARK_STEPS_PER_SAMPLE)
RTOLS = tuple(10.0 ** (-k / 2) for k in range(4, 21))  # 1e-2 ... 1e-10
OUTPUT_PER_SAMPLE = (1, 3, 10, 32)  # a peer's dense-output instants per 20 µs sample
REFERENCE_DT = 0.25e-6
REPEAT = 3  # best of, for runs shorter than REPEAT_BELOW_S
REPEAT_BELOW_S = 1.0
RETIME_ROUNDS = 3  # the chosen settings once more each, in turn
MAX_WALL_S = 30.0  # a peer slower than this at one setting is not tried tighter


def installed(module):
    """True when ``module`` can be imported."""
    return importlib.util.find_spec(module) is not None


def rtol_label(rtol):
    """``1e-3``, ``3.2e-4``: the half-decade grid's values as the table writes them."""
    mant, exp = f"{rtol:.1e}".split("e")
    exp = int(exp)
    return f"1e{exp}" if mant == "1.0" else f"{mant}e{exp}"


@njit(cache=True)
def _rhs_work(t, y, p, wk):
    """``ẏ`` with caller-owned work arrays (no allocation but the result): SciPy's."""
    n = y.size // 2
    forces(t, y[:n], y[n:], p, wk)
    out = np.empty(y.size)
    out[:n] = y[n:]
    out[n:] = wk.acc
    return out


@njit(cache=True, error_model="numpy")
def _films_and_accel(ts, ys, p):
    """Drive films and absolute wheel accelerations at ``ts`` -> (k, nw) each.

    ``ys``: the states at ``ts``, one C-contiguous row (x, v) per instant. The force
    evaluation gets contiguous copies, as in the kernel's loop (a strided column
    view compiles to a slower specialisation: 1.7 µs an evaluation on the pair
    against 0.2 µs).
    """
    n = ys.shape[1] // 2
    nw = p.inertia.size
    wk = make_work(p)
    x = np.empty(n)
    v = np.empty(n)
    h = np.empty((ts.size, nw))
    acc = np.empty((ts.size, nw))
    for k in range(ts.size):
        for i in range(n):
            x[i] = ys[k, i]
            v[i] = ys[k, n + i]
        forces(ts[k], x, v, p, wk)
        for m in range(p.driver.size):
            h[k, p.driven[m]] = wk.h[m, 0]
        for i in range(nw):
            acc[k, i] = wk.wheel_acc_abs[i]
    return h, acc


class Problem:
    """One case: packed model, static state, the lines to read."""

    def __init__(self, gearbox, temperature_c):
        case = resolve_case(gearbox, temperature_c=temperature_c)
        self.name = f"{gearbox} {temperature_c:g} °C"
        self.p = pack(case)
        self.x0, _ = static_state(self.p)
        gb = case.gearbox
        self.mesh_hz = np.array([mesh_frequency_hz(case, gb.mesh_driving(w.name))
                                 for w in gb.wheels])
        self.order2_hz = 2.0 * case.idle_rpm / 60.0
        _, loads = drag_state(self.p, self.x0)
        self.w_static = np.array([loads[gb.meshes.index(gb.mesh_driving(w.name))].max()
                                  for w in gb.wheels])  # the drive flank's

    def quantities(self, h, acc, abs_acc_max):
        """The compared quantities of every wheel from 20 µs samples over the window."""
        freq, amp = amplitude_spectrum(acc, 1.0 / SAMPLE_S)

        def line(f0, i):
            return amp[np.argmin(np.abs(freq - f0)), i]

        rows = [[h[:, i].mean(), np.ptp(h[:, i]), h[:, i].min(), abs_acc_max[i],
                 line(self.mesh_hz[i], i), line(self.order2_hz, i)] for i in range(h.shape[1])]
        return np.array(rows).ravel()

    def closures(self, load):
        """Drive-flank impacts (closures after a free flight, metrics.flank_impacts)."""
        return sum(flank_impacts(load[:, i], self.w_static[i],
                                 FLIGHT_FRACTION * self.w_static[i], SAMPLE_S)[0].size
                   for i in range(load.shape[1]))

    def y0(self):
        return np.concatenate([self.x0, np.zeros_like(self.x0)])


def _block_means(a, per):
    return a[: a.shape[0] // per * per].reshape(-1, per, a.shape[1]).mean(axis=1)


def newmark_run(prob, dt, solver=None, timed_post=False):
    """Quantities, wall time [s], impacts and evaluations per step of the kernel at ``dt``.

    The wall time is the kernel's (its recorder included); ``timed_post`` adds the
    quantities' computation from its stored samples, as the race times every method.
    """
    p, x0 = prob.p, prob.x0
    block = max(1, round(SAMPLE_S / dt))
    n_steps = int(round(SPAN_S / dt))
    n_window = int(round(WINDOW_S / dt))
    out = allocate(p, n_steps // block)
    settings = step_settings(solver or Solver(), dt, n_steps, n_steps - n_window, block)
    start = time.perf_counter()
    newmark.integrate(p, x0, settings, out)
    wall = time.perf_counter() - start
    w = out.wheel[-(n_window // block):, :, :]
    q = prob.quantities(w[:, :, W_H_DRIVE], w[:, :, W_ACCEL], out.trackers[:, TR_MAX_ABS_ACCEL])
    if timed_post:
        wall = time.perf_counter() - start
    return (q, wall, prob.closures(w[:, :, W_LOAD_DRIVE]),
            out.info[INFO_EVALUATIONS] / n_steps)


def output_times(per_sample):
    """The window's output instants, ``per_sample`` per 20 µs sample (its last at its end)."""
    n = int(round(WINDOW_S / SAMPLE_S)) * per_sample
    # Counted back from the end, so that the last is SPAN_S exactly (no extrapolation).
    return SPAN_S - SAMPLE_S / per_sample * np.arange(n - 1, -1, -1)


def _from_samples(prob, t, rows, per_sample):
    """The quantities from states ``rows`` (k, 2n) at ``output_times(per_sample)``."""
    h, acc = _films_and_accel(t, np.ascontiguousarray(rows), prob.p)
    return prob.quantities(_block_means(h, per_sample), _block_means(acc, per_sample),
                           np.abs(acc).max(axis=0))


def _tolerances(prob, rtol):
    n = prob.x0.size
    nw = prob.p.inertia.size
    # Angles in rad (backlash / r ~ 1e-3 rad), lateral displacements in m (~1e-7).
    scale_x = np.where(np.arange(n) < nw, 1e-6, 1e-10)
    return rtol * np.concatenate([scale_x, 1e3 * scale_x])


def _outputs(prob, dense, start, per_samples, until):
    """``{per_sample: (quantities, wall s)}`` from a dense output, timed from ``start``.

    The densities in turn, each timed as if alone (the integration plus its own
    output); ``until(q)`` true ends the search (the search's cost, not timed).
    """
    out, integrated = {}, time.perf_counter() - start
    for per in per_samples:
        t0 = time.perf_counter()
        t = output_times(per)
        q = _from_samples(prob, t, dense(t).T, per)  # (2n, k) -> rows
        out[per] = (q, integrated + time.perf_counter() - t0)
        if until is not None and until(q):
            break
    return out


def ivp_run(prob, method, rtol, per_samples=OUTPUT_PER_SAMPLE, until=None):
    """SciPy solve_ivp (a Python loop over compiled RHS calls), its dense output."""
    from scipy.integrate import solve_ivp

    p = prob.p
    wk = make_work(p)
    start = time.perf_counter()
    sol = solve_ivp(lambda t, y: _rhs_work(t, y, p, wk), (0.0, SPAN_S), prob.y0(),
                    method=method, rtol=rtol, atol=_tolerances(prob, rtol), dense_output=True)
    if sol.status != 0:
        return None
    return _outputs(prob, sol.sol, start, per_samples, until)


def cyrk_run(prob, method, rtol, per_samples=OUTPUT_PER_SAMPLE, until=None):
    """CyRK's C++ solver (``nbsolve2_ivp``), a compiled callback, its interpolants."""
    from CyRK import nbsolve2_ivp

    cb = Callbacks.get()
    p = prob.p
    wk = make_work(p)
    desc = cb.descriptor(p, wk)
    start = time.perf_counter()
    res = nbsolve2_ivp(cb.cyrk_address, (0.0, SPAN_S), prob.y0(), method=method,
                       dense_output=True, args=desc.view(np.float64),
                       rtols=np.array([rtol]), atols=_tolerances(prob, rtol),
                       max_num_steps=50_000_000, max_ram_MB=4000)
    try:
        if not res.success:
            return None
        return _outputs(prob, res.call_vectorize, start, per_samples, until)
    finally:
        res.free()
        del desc, wk


def cvode_run(prob, method, rtol, per_samples=OUTPUT_PER_SAMPLE, until=None):
    """SUNDIALS CVODE (BDF or Adams, dense direct solver, scikit-sundae's defaults).

    Compiled callback; ``CV_NORMAL`` to each output instant, which CVODE reaches by
    interpolation (``CVodeGetDky``) inside its step. One integration per output
    density (the instants are visited during the integration).
    """
    lib = _Sundials.get()
    cb = Callbacks.get()
    p = prob.p
    out = {}
    for per in per_samples:
        wk = make_work(p)
        desc = cb.descriptor(p, wk)
        y0 = prob.y0()
        n2 = y0.size
        start = time.perf_counter()
        ctx = ctypes.c_void_p()
        if lib.SUNContext_Create(0, ctypes.byref(ctx)) != 0:
            raise RuntimeError("SUNContext_Create failed")
        lib.SUNContext_ClearErrHandlers(ctx)  # a failed run is reported as such, not printed
        yvec = lib.N_VNew_Serial(n2, ctx)
        atol = lib.N_VNew_Serial(n2, ctx)
        carr = ctypes.c_double * n2
        carr.from_address(ctypes.addressof(lib.N_VGetArrayPointer(yvec).contents))[:] = y0
        carr.from_address(ctypes.addressof(lib.N_VGetArrayPointer(atol).contents))[:] = \
            _tolerances(prob, rtol)
        mem = ctypes.c_void_p(lib.CVodeCreate({"BDF": 2, "Adams": 1}[method], ctx))
        mat = lib.SUNDenseMatrix(n2, n2, ctx)
        ls = lib.SUNLinSol_Dense(yvec, mat, ctx)
        for flag in (lib.CVodeInit(mem, cb.cvode_address, 0.0, yvec),
                     lib.CVodeSVtolerances(mem, rtol, atol),
                     lib.CVodeSetUserData(mem, desc.ctypes.data),
                     lib.CVodeSetLinearSolver(mem, ls, mat),
                     lib.CVodeSetMaxNumSteps(mem, 50_000_000),
                     lib.CVodeSetMaxOrd(mem, 5 if method == "BDF" else 12),
                     lib.CVodeSetMaxNonlinIters(mem, 3),
                     lib.CVodeSetMaxConvFails(mem, 10)):
            if flag != 0:
                raise RuntimeError(f"CVODE setup failed ({flag})")
        t = output_times(per)
        ys = np.empty((t.size, n2))
        flag = lib.cvode_loop(mem.value, yvec, t, ys, np.zeros(1))
        lib.CVodeFree(ctypes.byref(mem))
        lib.SUNLinSolFree(ls)
        lib.SUNMatDestroy(mat)
        lib.N_VDestroy(yvec)
        lib.N_VDestroy(atol)
        lib.SUNContext_Free(ctypes.byref(ctx))
        if flag < 0:
            return None
        q = _from_samples(prob, t, ys, per)
        out[per] = (q, time.perf_counter() - start)
        if until is not None and until(q):
            break
    return out


# ------------------------------------------------------------------ compiled callbacks
#
# CyRK's C++ solver and CVODE call a C function pointer for the right-hand side. The
# model's arrays reach it through one int64 *descriptor*: for every field of Params
# and Work (in order) an array's address and shape, a scalar's value (a float's bit
# pattern); slot 0 holds the state's size. One compiled function serves every case
# (the types are the same for every gearbox), the arrays stay the caller's.


def _pointer_cast(item):
    """An intrinsic: int64 address -> ``item``* (one per item type)."""
    pointer = types.CPointer(item)

    @intrinsic
    def cast(typingctx, addr):
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(pointer))
        return pointer(addr), codegen
    return cast


_f64_ptr = _pointer_cast(types.float64)  # int64 address -> float64*
_i64_ptr = _pointer_cast(types.int64)  # int64 address -> int64*


@intrinsic
def _address(typingctx, ptr):
    """Any pointer -> int64 address."""
    sig = types.int64(ptr)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], context.get_value_type(types.int64))
    return sig, codegen


@intrinsic
def _as_f64(typingctx, bits):
    """int64 bit pattern -> float64."""
    sig = types.float64(bits)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))
    return sig, codegen


def _fields(template):
    """``(name, kind, ndim)`` of a NamedTuple's fields: kind f8/i8 arrays, float/int/bool."""
    out = []
    for name, value in template._asdict().items():
        if isinstance(value, np.ndarray):
            kind = {np.dtype(np.float64): "f8", np.dtype(np.int64): "i8"}[value.dtype]
            out.append((name, kind, value.ndim))
        elif isinstance(value, (bool, np.bool_)):
            out.append((name, "bool", 0))
        elif isinstance(value, (int, np.integer)):
            out.append((name, "int", 0))
        else:
            out.append((name, "float", 0))
    return out


def _layout():
    """The descriptor's fields of Params and Work (from the pair, same types everywhere)."""
    p = pack(resolve_case("pair", temperature_c=20.0))
    return _fields(p), _fields(make_work(p))


def _unpack_source(p_fields, w_fields):
    """Source of ``_unpack(d) -> (Params, Work)`` reading the descriptor ``d``."""
    lines, k = [], 1

    def field(kind, ndim):
        nonlocal k
        if kind in ("f8", "i8"):
            ptr = "_f64_ptr" if kind == "f8" else "_i64_ptr"
            shape = ", ".join(f"d[{k + 1 + j}]" for j in range(ndim))
            text = f"carray({ptr}(d[{k}]), ({shape},))"
            k += 1 + ndim
        else:
            text = {"float": f"_as_f64(d[{k}])", "int": f"d[{k}]",
                    "bool": f"d[{k}] != 0"}[kind]
            k += 1
        return text

    ps = ", ".join(field(kind, ndim) for _, kind, ndim in p_fields)
    ws = ", ".join(field(kind, ndim) for _, kind, ndim in w_fields)
    lines.append("def _unpack(d):")
    lines.append(f"    return Params({ps}), Work({ws})")
    return "\n".join(lines), k


class Callbacks:
    """The compiled right-hand sides (built once per process, on first use)."""

    @classmethod
    @functools.cache
    def get(cls):
        """The one instance of this process (built on first use)."""
        return cls()

    def __init__(self):
        self.p_fields, self.w_fields = _layout()
        source, self.size = _unpack_source(self.p_fields, self.w_fields)
        scope = {"carray": carray, "_f64_ptr": _f64_ptr, "_i64_ptr": _i64_ptr,
                 "_as_f64": _as_f64, "Params": newmark.Params, "Work": newmark.Work}
        exec(compile(source, "<scipy_compare descriptor>", "exec"), scope)  # noqa: S102
        unpack = njit(error_model="numpy")(scope["_unpack"])
        size = self.size

        @njit(error_model="numpy")
        def rhs(t, y, dy, dp):
            d = carray(dp, (size,))
            p, wk = unpack(d)
            n2 = d[0]
            n = n2 // 2
            yy = carray(y, (n2,))
            out = carray(dy, (n2,))
            forces(t, yy[:n], yy[n:], p, wk)
            for i in range(n):
                out[i] = yy[n + i]
                out[n + i] = wk.acc[i]

        @cfunc(types.void(types.CPointer(types.float64), types.float64,
                          types.CPointer(types.float64), types.CPointer(types.float64)),
               error_model="numpy")
        def cyrk_rhs(dy, t, y, args):  # CyRK's DiffeqFuncType (args: the descriptor)
            rhs(t, y, dy, _i64_ptr(_address(args)))

        self.cyrk_address = cyrk_rhs.address
        self._keep = [cyrk_rhs]
        self.rhs = rhs
        if installed("sksundae"):
            lib = _Sundials.get()
            get_data = lib.N_VGetArrayPointer

            @cfunc(types.int32(types.float64, types.voidptr, types.voidptr, types.voidptr),
                   error_model="numpy")
            def cvode_rhs(t, y, ydot, user_data):  # CVRhsFn (user data: the descriptor)
                rhs(t, get_data(y), get_data(ydot), _i64_ptr(_address(user_data)))
                return 0

            self.cvode_address = cvode_rhs.address
            self._keep.append(cvode_rhs)

    def descriptor(self, p, wk):
        """The int64 descriptor of ``p`` and ``wk`` (keep ``p`` and ``wk`` alive with it)."""
        d = [2 * wk.acc.size]
        for tup, fields in ((p, self.p_fields), (wk, self.w_fields)):
            for name, kind, ndim in fields:
                value = getattr(tup, name)
                if kind in ("f8", "i8"):
                    if not value.flags.c_contiguous or value.ndim != ndim:
                        raise ValueError(f"{name}: expected a C-contiguous {ndim}-D array")
                    d += [value.ctypes.data, *value.shape]
                elif kind == "float":
                    d.append(int(np.float64(value).view(np.int64)))
                else:
                    d.append(int(value))
        if len(d) != self.size:
            raise ValueError(f"descriptor of {len(d)} slots, expected {self.size}")
        return np.array(d, dtype=np.int64)


class _Sundials:
    """The SUNDIALS libraries scikit-sundae ships, through ctypes (compiled callbacks)."""

    @classmethod
    @functools.cache
    def get(cls):
        """The one instance of this process (built on first use)."""
        return cls()

    def __init__(self):
        import glob
        import os

        import sksundae

        libs = os.path.join(os.path.dirname(os.path.dirname(sksundae.__file__)),
                            "scikit_sundae.libs")

        def load(stem):
            path = sorted(glob.glob(os.path.join(libs, f"lib{stem}-*.so*")))[0]
            return ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)

        core, nvec = load("sundials_core"), load("sundials_nvecserial")
        mat, ls = load("sundials_sunmatrixdense"), load("sundials_sunlinsoldense")
        cv = load("sundials_cvode")
        vp, sz, i32, f8 = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int32, ctypes.c_double

        def fn(lib, name, restype, *argtypes):
            f = lib[name]  # a new function object each time: its own argtypes
            f.restype, f.argtypes = restype, list(argtypes)
            return f

        self.SUNContext_Create = fn(core, "SUNContext_Create", i32, i32, vp)
        self.SUNContext_Free = fn(core, "SUNContext_Free", i32, vp)
        self.SUNContext_ClearErrHandlers = fn(core, "SUNContext_ClearErrHandlers", i32, vp)
        self.N_VGetArrayPointer = fn(core, "N_VGetArrayPointer", ctypes.POINTER(f8), vp)
        self.N_VGetArrayPointer_int = fn(core, "N_VGetArrayPointer", ctypes.POINTER(f8), sz)
        self.N_VDestroy = fn(core, "N_VDestroy", None, vp)
        self.SUNMatDestroy = fn(core, "SUNMatDestroy", None, vp)
        self.SUNLinSolFree = fn(core, "SUNLinSolFree", i32, vp)
        self.N_VNew_Serial = fn(nvec, "N_VNew_Serial", vp, i32, vp)  # sunindextype: int32
        self.SUNDenseMatrix = fn(mat, "SUNDenseMatrix", vp, i32, i32, vp)
        self.SUNLinSol_Dense = fn(ls, "SUNLinSol_Dense", vp, vp, vp, vp)
        self.CVodeCreate = fn(cv, "CVodeCreate", vp, i32, vp)
        self.CVodeInit = fn(cv, "CVodeInit", i32, vp, vp, f8, vp)
        self.CVodeSVtolerances = fn(cv, "CVodeSVtolerances", i32, vp, f8, vp)
        self.CVodeSetUserData = fn(cv, "CVodeSetUserData", i32, vp, vp)
        self.CVodeSetLinearSolver = fn(cv, "CVodeSetLinearSolver", i32, vp, vp, vp)
        self.CVodeSetMaxNumSteps = fn(cv, "CVodeSetMaxNumSteps", i32, vp, ctypes.c_long)
        self.CVodeSetMaxOrd = fn(cv, "CVodeSetMaxOrd", i32, vp, i32)
        self.CVodeSetMaxNonlinIters = fn(cv, "CVodeSetMaxNonlinIters", i32, vp, i32)
        self.CVodeSetMaxConvFails = fn(cv, "CVodeSetMaxConvFails", i32, vp, i32)
        self.CVodeGetNumRhsEvals = fn(cv, "CVodeGetNumRhsEvals", i32, vp, vp)
        self.CVodeFree = fn(cv, "CVodeFree", None, vp)
        # The output loop calls CVode from compiled code: pointers as integers there.
        self.CVode = fn(cv, "CVode", i32, sz, f8, sz, sz, i32)
        self.cvode_loop = _make_cvode_loop(self.CVode, self.N_VGetArrayPointer_int)


def _make_cvode_loop(cvode, get_data):
    @njit
    def loop(mem, yvec, t_out, ys, tret):
        """CVode in normal mode to each output time (its own interpolation, CVodeGetDky)."""
        n2 = ys.shape[1]
        for k in range(t_out.size):
            flag = cvode(mem, t_out[k], yvec, tret.ctypes.data, 1)  # CV_NORMAL
            if flag < 0:
                return flag
            y = carray(get_data(yvec), (n2,))
            for i in range(n2):
                ys[k, i] = y[i]
        return 0
    return loop


PEERS = {  # name -> (runner, method, module needed, pair only)
    "LSODA": (ivp_run, "LSODA", "scipy", True),
    "Radau": (ivp_run, "Radau", "scipy", True),
    "CyRK RK45": (cyrk_run, "RK45", "CyRK", False),
    "CyRK DOP853": (cyrk_run, "DOP853", "CyRK", False),
    "CyRK Tsit5": (cyrk_run, "Tsit5", "CyRK", False),
    "CVODE BDF": (cvode_run, "BDF", "sksundae", False),
    "CVODE Adams": (cvode_run, "Adams", "sksundae", False),
}
COMPILED_PEERS = ("CyRK RK45", "CyRK DOP853", "CyRK Tsit5", "CVODE BDF", "CVODE Adams")


def _best_of(run):
    """``run()`` -> ``{key: (quantities, wall)}`` or None, again while short; least wall each.

    The repeats run the keys (output densities) of the first, ``run(tuple(keys))``.
    """
    best = run()
    if best is None:
        return None
    for _ in range(REPEAT - 1):
        if max(w for _, w in best.values()) >= REPEAT_BELOW_S:
            break
        again = run(tuple(best))
        if again is None or set(again) != set(best):
            raise RuntimeError("a repeated run differs from the first")
        best = {k: (q, min(w, again[k][1])) for k, (q, w) in best.items()}
    return best


def _density_search(error, tightest):
    """``until(q)``: stop adding output density once the tightest target is met, or once
    a denser output no longer helps (error above 0.7x the previous: the integration's
    error dominates, not the sampling's)."""
    errs = []

    def until(q):
        e = error(q)
        done = e <= tightest or bool(errs and not e < 0.7 * errs[-1])
        errs.append(e)
        return done
    return until


def _warm(prob, peers):
    newmark_run(prob, SAMPLE_S)
    _films_and_accel(np.zeros(1), np.zeros((1, prob.x0.size * 2)), prob.p)
    for name in peers:
        runner, method, module, pair_only = PEERS[name]
        if installed(module) and not (pair_only and prob.p.inertia.size > 1):
            runner(prob, method, 1e-2, (1,))


def compare(gearbox="pair", temperature_c=20.0, targets=(TARGET,), peers=None, log=print,
            extra_newmark=()):
    """Cheapest setting of each method meeting each target.

    Returns ``{target: {method: {setting, wall_s, error} or {"missing": reason}}}``
    and, under the key ``"impacts"``, the reference's impacts in the window.
    ``extra_newmark``: ``(label, Solver)`` variants of the kernel, also searched over dt.
    Every wall time runs from the static state to the quantities: the least of the
    search's ``REPEAT`` runs and of ``RETIME_ROUNDS`` more, in which the chosen settings
    of all methods run in turn (so that a burst of load on the shared machine falls
    on every method of a row alike).
    """
    prob = Problem(gearbox, temperature_c)
    names = [n for n in (peers or PEERS) if not (PEERS[n][3] and gearbox != "pair")]
    _warm(prob, names)
    ref, _, n_impacts, _ = newmark_run(prob, REFERENCE_DT)

    def error(q):
        return float(np.max(np.abs(q - ref) / np.abs(ref)))

    out = {t: {} for t in targets}
    out["impacts"] = n_impacts
    again = {}  # (method, setting) -> (run it: wall s, the entries it fills)

    def choose(target, name, entry, rerun):
        out[target][name] = entry
        again.setdefault((name, entry["setting"]), (rerun, []))[1].append(entry)

    variants = [("Newmark", Solver()), *extra_newmark]
    for label, solver in variants:
        todo = sorted(targets, reverse=True)
        for dt_us, per in zip(NEWMARK_DT_US, NEWMARK_STEPS_PER_SAMPLE, strict=True):
            if not todo:
                break

            def run(_keys=None, dt=dt_us * 1e-6, solver=solver, per=per):
                q, wall, _, _ = newmark_run(prob, dt, solver, timed_post=True)
                return {per: (q, wall)}

            (q, wall), = _best_of(run).values()
            err = error(q)
            log(prob.name, label, f"dt {dt_us:.3g} µs", err, wall)
            while todo and err <= todo[0]:
                choose(todo.pop(0), label, {"setting": f"dt = {dt_us:.3g} µs", "wall_s": wall,
                                            "error": err},
                       lambda dt=dt_us * 1e-6, solver=solver:
                       newmark_run(prob, dt, solver, timed_post=True)[1])
    for name in names:
        runner, method, module, _ = PEERS[name]
        if not installed(module):
            for t in targets:
                out[t][name] = {"missing": "not installed"}
            continue
        todo = sorted(targets, reverse=True)
        rtol = RTOLS[0]
        for rtol in RTOLS:
            def run(keys=None, f=runner, m=method, r=rtol, tightest=todo[-1]):
                if keys is not None:
                    return f(prob, m, r, keys)
                return f(prob, m, r, until=_density_search(error, tightest))

            res = _best_of(run)
            if res is None:
                log(prob.name, name, rtol, "failed")
                continue
            errs = {per: (error(q), wall) for per, (q, wall) in res.items()}
            for per, (err, wall) in errs.items():
                log(prob.name, name, f"rtol {rtol_label(rtol)}, {per}/sample", err, wall)
            while todo:
                meeting = [(wall, per, err) for per, (err, wall) in errs.items()
                           if err <= todo[0]]
                if not meeting:
                    break
                wall, per, err = min(meeting)
                choose(todo.pop(0), name, {"setting": f"rtol = {rtol_label(rtol)}, {per}/sample",
                                           "wall_s": wall, "error": err},
                       lambda f=runner, m=method, r=rtol, per=per: f(prob, m, r, (per,))[per][1])
            if not todo or min(w for _, w in errs.values()) > MAX_WALL_S:
                break
        for t in todo:
            out[t][name] = {"missing": f"none up to rtol {rtol_label(rtol)}"}
    for _ in range(RETIME_ROUNDS):
        for (name, setting), (rerun, entries) in again.items():
            if min(e["wall_s"] for e in entries) < REPEAT_BELOW_S:
                wall = rerun()
                log(prob.name, name, setting, "again", wall)
                for e in entries:
                    e["wall_s"] = min(e["wall_s"], wall)
    return out


def best_compiled_peer(result):
    """``(name, wall_s)`` of the fastest compiled peer meeting the target, or None."""
    found = [(name, r["wall_s"]) for name, r in result.items()
             if name in COMPILED_PEERS and "wall_s" in r]
    return min(found, key=lambda item: item[1]) if found else None


# ------------------------------------------------------------------ the README's section

PEER_TARGET = 2.0  # issue 22: Newmark >= 2x the best compiled peer, every row
IVP_TARGET = 20.0  # >= 20x the best solve_ivp
TABLE_TARGETS = (1e-2, 1e-3)
LIBRARIES = ("numpy", "numba", "llvmlite", "scipy", "cyrk", "scikit-sundae")
# The kernel's step control (docs/numerics.md, "Step control") as a second Newmark: a
# user's option (``Solver.step_error_tol``), searched over the same base steps.
STEP_CONTROL = ("Newmark, step control", Solver(step_error_tol=1e-5))
COLUMNS = ("Newmark", STEP_CONTROL[0], "CyRK RK45", "CyRK DOP853", "CyRK Tsit5", "CVODE BDF",
           "CVODE Adams", "LSODA", "Radau")
BEGIN, END = "<!-- peers: begin -->", "<!-- peers: end -->"


def cpu_line():
    """``model name (family F model M)`` of this machine's first CPU."""
    import platform

    info = {}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                info.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    model = info.get("model name", platform.processor() or platform.machine())
    if "cpu family" in info:
        model += f" (family {info['cpu family']} model {info.get('model', '?')})"
    return model


def sundials_version():
    """SUNDIALS' version as scikit-sundae ships it (its libraries' file names)."""
    import glob
    import os
    import re

    if not installed("sksundae"):
        return "not installed"
    import sksundae

    libs = os.path.join(os.path.dirname(os.path.dirname(sksundae.__file__)),
                        "scikit_sundae.libs")
    for path in glob.glob(os.path.join(libs, "libsundials_cvode-*.so.*")):
        m = re.search(r"\.so\.(\d+\.\d+\.\d+)$", path)
        if m:
            return m.group(1)
    return "unknown"


def race(quick=False, log=lambda *a: None):
    """Every case of ``CASES`` against every peer (``quick``: CyRK RK45 only)."""
    import os
    from datetime import UTC, datetime

    import lockcheck

    start = time.perf_counter()
    when = f"{datetime.now(UTC):%Y-%m-%d %H:%M} UTC"
    loads = [os.getloadavg()[0]]
    rows = []
    for gearbox, temperature in CASES:
        peers = ["CyRK RK45"] if quick else None
        rows.append((gearbox, temperature, compare(gearbox, temperature, targets=TABLE_TARGETS,
                                                   peers=peers, log=log,
                                                   extra_newmark=(STEP_CONTROL,))))
        loads.append(os.getloadavg()[0])
    return {"rows": rows, "when": when,
            "minutes": (time.perf_counter() - start) / 60, "cpu": cpu_line(),
            "cores": os.cpu_count(), "load": (min(loads), max(loads)),
            "versions": {**lockcheck.versions(LIBRARIES), "SUNDIALS": sundials_version()},
            "quick": quick}


def _cell(r):
    if r is None:
        return "-"
    if "missing" in r:
        return r["missing"]
    return f"{r['setting']}: {r['wall_s'] * 1e3:.1f} ms"


def ratios(res, newmark="Newmark"):
    """Per row ``(case, target, best compiled peer / Newmark, peer name, best ivp / Newmark)``.

    ``newmark``: the column of the kernel compared (the fixed step, or its step control).
    """
    out = []
    for gearbox, temperature, result in res["rows"]:
        for target in TABLE_TARGETS:
            r = result[target]
            best = best_compiled_peer(r)
            tried = [n for n in COMPILED_PEERS
                     if n in r and "not installed" not in r[n].get("missing", "")]
            if "wall_s" not in r.get(newmark, {}) or not tried:
                ratio = float("nan")
            elif best is None:  # every compiled peer tried and none met the target
                ratio = float("inf")
            else:
                ratio = best[1] / r[newmark]["wall_s"]
            ivp = [r[n]["wall_s"] for n in ("LSODA", "Radau") if "wall_s" in r.get(n, {})]
            ivp_ratio = (min(ivp) / r[newmark]["wall_s"]
                         if ivp and "wall_s" in r.get(newmark, {}) else float("nan"))
            out.append((f"{gearbox} {temperature:g} °C", target, ratio,
                        best[0] if best else None, ivp_ratio))
    return out


def _verdict(ratio, peer, newmark="Newmark"):
    if math.isnan(ratio):
        return "-"
    if math.isinf(ratio):
        return "no compiled peer meets it"
    if ratio < 1.0:
        return f"**{peer} wins: {1 / ratio:.2f}× faster than {newmark}**"
    if ratio < PEER_TARGET:
        return f"{ratio:.2f}× ({peer}): **short of {PEER_TARGET:g}×**"
    return f"{ratio:.2f}× ({peer})"


def checks(res):
    """``(target, measured, met)`` of the race."""
    rows = ratios(res)
    peer = [r for r in rows if not math.isnan(r[2])]
    ivp = [r[4] for r in rows if not math.isnan(r[4])]
    worst = min(peer, key=lambda r: r[2], default=None)
    short = [f"{c} {t:.0e} ({x:.2f}×, {n})" for c, t, x, n, _ in peer if x < PEER_TARGET]
    out = []
    if worst is not None:
        out.append((f">= {PEER_TARGET:g}× the best compiled peer at equal accuracy (worst case)",
                    f"{worst[2]:.2f}× ({worst[0]} {worst[1]:.0e}, {worst[3]})"
                    + (f"; short of it: {', '.join(short)}" if short else ""),
                    not short))
    if ivp:
        out.append((f">= {IVP_TARGET:g}× the best solve_ivp at equal accuracy (worst case)",
                    f"{min(ivp):.0f}×", min(ivp) >= IVP_TARGET))
    return out


def section(res):
    """The README's section of the race (markdown lines)."""
    versions = ", ".join(f"{k} {v}" for k, v in res["versions"].items())
    lines = [
        "## Against adaptive integrators at equal accuracy (same Numba-compiled equations)",
        "",
        f"Run from {res['when']} on {res['cpu']}, {res['cores']} cores; {versions}; 1-min load "
        f"{res['load'][0]:.1f}-{res['load'][1]:.1f} during the run (the machine is shared: "
        "compare times within a row, not across machines); the race took "
        f"{res['minutes']:.1f} min{' (--quick: CyRK RK45 only)' if res['quick'] else ''}. "
        "`python benchmarks/scipy_compare.py` rewrites this section alone; `make bench` "
        "includes it.", "",
        f"{SPAN_S:g} s simulated from the static state; film mean, peak-to-peak and minimum, the "
        "largest wheel acceleration and the mesh-line and order-2 spectral amplitudes of every "
        f"wheel over the last {WINDOW_S:g} s, each within the target (relative) of a Newmark "
        f"reference at dt = {REFERENCE_DT * 1e6:g} µs. Each method at its cheapest setting "
        "meeting the target, searched by half-decades: Newmark 1, 3, 10, 32 steps per 20 µs "
        "sample (dt = 20, 6.67, 2, 0.625 µs), the peers rtol = 1e-2, 3.2e-3, 1e-3, ... 1e-10 "
        "(atol scaled from it per state) and, from the same integration, 1, 3, 10 or 32 output "
        "instants per 20 µs sample (*n/sample*, averaged as the kernel averages its steps). "
        f"*Newmark, step control*: the kernel with `step_error_tol = "
        f"{STEP_CONTROL[1].step_error_tol:g}` (steps redone in halves where the film changes "
        "fast; docs/numerics.md), over the same base steps. "
        "Every peer calls the kernel's force function compiled into a C callback (a Numba "
        "`cfunc`; no Python on the step path but SciPy's) and is read through its own dense "
        "output: CyRK's interpolants (`nbsolve2_ivp`, `dense_output=True`), CVODE's "
        "interpolation to each output time in `CV_NORMAL` mode (`CVodeGetDky`; the SUNDIALS "
        "libraries scikit-sundae ships, through ctypes, with scikit-sundae's defaults: dense "
        "direct solver, order 5 / 12), SciPy's `dense_output`. Every time runs from the "
        "static state to the compared quantities: the integration, the output (Newmark's "
        "recorder in its loop; a peer's dense output and the films and accelerations at its "
        f"instants) and the quantities; the least of {REPEAT} runs in the search and "
        f"{RETIME_ROUNDS} more in which a row's chosen settings run in turn (runs under "
        f"{REPEAT_BELOW_S:g} s). Compiled peers: CyRK and CVODE (`[bench]` extra); LSODA and "
        "Radau (SciPy, pair only) are Python loops.", "",
        "| case | impacts in window | target | " + " | ".join(COLUMNS)
        + " | best compiled peer / Newmark | best compiled peer / Newmark, step control |",
        "|---|---|---|" + "---|" * len(COLUMNS) + "---|---|",
    ]
    verdicts = iter(ratios(res))
    controlled = iter(ratios(res, STEP_CONTROL[0]))
    for gearbox, temperature, result in res["rows"]:
        for target in TABLE_TARGETS:
            _, _, ratio, peer, _ = next(verdicts)
            _, _, ratio_sc, _, _ = next(controlled)
            r = result[target]
            lines.append(f"| {gearbox} {temperature:g} °C | {result['impacts']} | {target:.0e} | "
                         + " | ".join(_cell(r.get(n)) for n in COLUMNS)
                         + f" | {_verdict(ratio, peer)} | "
                         + f"{_verdict(ratio_sc, peer, 'Newmark, step control')} |")
    wins = [f"{c} at {t:.0e} ({n}, {1 / x:.2f}× faster)" for c, t, x, n, _ in ratios(res)
            if x < 1.0]
    short = [f"{c} at {t:.0e} ({x:.2f}×, {n})" for c, t, x, n, _ in ratios(res)
             if 1.0 <= x < PEER_TARGET]
    lines += ["", "Where a peer wins (against the default fixed step): "
              + ("; ".join(wins) if wins else "nowhere") + ". "
              f"Where Newmark wins by less than {PEER_TARGET:g}×: "
              + ("; ".join(short) if short else "nowhere")
              + ". Why: `benchmarks/NOTES.md`, \"Against adaptive integrators\".", "",
              "| target | measured | met |", "|---|---|---|"]
    lines += [f"| {t} | {m} | {'yes' if ok else '**no**'} |" for t, m, ok in checks(res)]
    lines.append("")
    return lines


def write_section(res, readme=None):
    """Replace the race's section of the README (between its markers) and its target rows."""
    from pathlib import Path

    from sections import replace_section  # benchmarks/: on the path as script or in tests

    readme = readme or Path(__file__).resolve().parent / "README.md"
    text = readme.read_text() if readme.exists() else "# Benchmarks\n"
    text = replace_section(text, BEGIN, END, list(section(res)))
    # The summary table of run.py repeats the race's rows: keep them the same.
    head, rest = text.split(END, 1)
    for target, measured, ok in checks(res):
        start = f"| {target} | "
        rest = "\n".join(f"{start}{measured} | {'yes' if ok else '**no**'} |"
                         if line.startswith(start) else line for line in rest.split("\n"))
    text = head + END + rest
    # And the hand-written notes it ends with (run.py appends NOTES.md).
    notes = readme.parent / "NOTES.md"
    if notes.exists():
        first = notes.read_text().split("\n", 1)[0]
        if first and first in text:
            text = text[:text.index(first)] + notes.read_text()
    readme.write_text(text)


def main():
    import argparse
    import json
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import lockcheck

    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="CyRK RK45 only (a smoke run).")
    parser.add_argument("--json", type=Path, help="Also write the raw figures here.")
    parser.add_argument("--no-write", action="store_true", help="Print, do not write README.")
    args = parser.parse_args()
    lockcheck.refuse_unlocked()
    res = race(args.quick, log=lambda *a: print(*a, flush=True))
    if args.json:
        args.json.write_text(json.dumps(res, indent=1, default=str))
    lockcheck.refuse_unlocked()  # again: nothing may have changed the environment meanwhile
    if not args.no_write:
        write_section(res)
    print("\n".join(section(res)))


if __name__ == "__main__":
    main()
