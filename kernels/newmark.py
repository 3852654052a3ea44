"""Fixed-step Newmark-beta integration of the whole gearbox (MODEL.md §4, §6-§8).

State: ``x = [q_0 .. q_{nw-1}, u_0x, u_0y, ...]``. ``q_i`` [rad] is wheel ``i``'s
deviation from its kinematic angle (``φ_i = κ_i φ_in + q_i``), which keeps the
state well conditioned over long runs; ``u`` [m] are the lateral shaft
displacements in each shaft's own frame. The whole time loop is one compiled
call writing into caller-allocated arrays; it returns a status code.
"""

import math
from typing import NamedTuple

import numpy as np

from .arith import floor_mod
from .bearings import bearing_force
from .driveline import input_shaft, main_stage, record_driveline, stage_jump
from .excitation import input_motion
from .films import flank_friction_torques, flank_loads, petrov_drag
from .jit import kernel
from .layout import (
    COAST,
    D_HYST1,
    D_HYST2,
    D_INERTIA,
    D_K1,
    D_K2,
    D_OMEGA_EPS,
    D_THETA1,
    DRIVE,
    FILM_COLLAPSE,
    INFO_EVALUATIONS,
    INFO_FAIL_INDEX,
    INFO_FAIL_ITER,
    INFO_FAIL_ON_MESH,
    INFO_FAIL_STEP,
    NO_CONVERGENCE,
    NON_FINITE,
    OK,
    S_ACCEL,
    S_BEARING_FORCE,
    S_DISP,
    T_A_HI,
    T_A_LO,
    T_B_HI,
    T_B_LO,
    T_C_HI,
    T_C_LO,
    T_LENGTH,
    T_S_R32,
    T_S_RP,
    T_S_RW,
    TR_DRAG_SUM,
    TR_EXTRA_SUM,
    TR_FRICTION_SUM,
    TR_MAX_ABS_ACCEL,
    TR_MAX_ABS_DRIVER_ACCEL,
    TR_MAX_PRESSURE,
    TR_MAX_SR,
    TR_MIN_H,
    TR_PASSED_SUM,
    TR_PETROV_SUM,
    W_ABS_ACCEL,
    W_ABS_DRIVER_ACCEL,
    W_ACCEL,
    W_H_COAST,
    W_H_DRIVE,
    W_HDOT_COAST,
    W_HDOT_DRIVE,
    W_LOAD_COAST,
    W_LOAD_DRIVE,
    W_SR,
)

# A step's damper stage change (integrate): none, locating its crossing, its two pieces.
NO_EVENT, PROBE, PIECES = 0, 1, 2
MAX_PROBES = 40  # regula falsi (Illinois) converges in far fewer
# The crossing is located in time, not only in angle: a damper creeping over θ_1 in its
# friction's stick zone (|θ̇| ~ 1e-3 rad/s) moves 1e-9 rad in a microsecond.
EVENT_TOL_RAD = 1e-15
EVENT_TOL_STEPS = 1e-9


class Params(NamedTuple):
    """Packed model for the kernel, all SI float64 (int64 for indices)."""

    # wheels (nw)
    inertia: np.ndarray
    kin_ratio: np.ndarray  # κ_i: φ_i,kin = κ_i φ_in
    petrov: np.ndarray  # r_s^3 l / C [m^3]: T = -π η petrov ω (eq. 5)
    extra_t0: np.ndarray
    extra_c1: np.ndarray
    # meshes (nm), mesh m drives wheel driven[m]
    driver: np.ndarray  # wheel index, -1 for the input
    driven: np.ndarray
    r_bp: np.ndarray
    r_bw: np.ndarray
    cos_bb: np.ndarray
    half_backlash: np.ndarray  # C_b / 2 [m]
    base_pitch: np.ndarray
    inv_base_pitch: np.ndarray  # 1 / base_pitch, for the exact floor-mod of the offsets
    phase: np.ndarray
    coast_shift: np.ndarray  # ψ_c − b tan β_b [m]
    table: np.ndarray  # (nm, N, len(TABLE_COLUMNS)) line integrals over one base pitch
    n_drive: np.ndarray  # (nm, 2) global LOA unit vectors, force on the driven wheel
    n_coast: np.ndarray
    driver_dof: np.ndarray  # first lateral DOF of the driver's shaft, -1 if none
    driven_dof: np.ndarray
    r_eq_pitch: np.ndarray
    # lateral shafts (ns): DOFs nw + 2s, nw + 2s + 1
    mass: np.ndarray
    frame: np.ndarray  # (ns, 2, 2): rows x, y of the shaft frame in global coords
    bearing_dof: np.ndarray  # (nb,) first DOF of the bearing's shaft
    bearing_k: np.ndarray  # [N/m^1.11]
    bearing_gap: np.ndarray  # radial clearance [m]
    bearing_c: np.ndarray  # viscous damping [N s/m]
    # excitation
    mean_speed: float
    exc_omega: np.ndarray
    exc_accel: np.ndarray
    exc_phase: np.ndarray
    exc_offset: float
    # lubricant and options
    eta: float
    both_flanks: bool
    signed_friction: bool
    driver_reaction: bool
    pv_coeff: float  # pressure-viscosity coefficient [1/Pa]
    # driveline (MODEL.md §2 v3): input-shaft DOF index (-1: prescribed input)
    input_dof: int
    driveline: np.ndarray  # (len(DRIVELINE_PARAMS),) damper and input shaft [SI]
    input_slot: int  # max(input_dof, 0) ...
    input_on: float  # ... and 1.0 with a damper, else 0.0: q_in = input_on x[input_slot]


class StepSettings(NamedTuple):
    """How the time loop steps (MODEL.md §7)."""

    dt: float  # [s]
    n_steps: int  # total steps
    n_settle: int  # steps before the analysis window
    block: int  # steps per stored sample (block means)
    beta: float  # Newmark β
    gamma: float  # Newmark γ
    tol: float  # relative convergence tolerance of the step iteration
    max_iter: int
    # Step control (docs/numerics.md): 0 = the paper's fixed step. > 0: a step whose
    # predictor-corrector film difference exceeds err_tol · min h is redone as 2, 4,
    # ... 2^max_halvings sub-steps (the stored samples stay on the fixed grid).
    err_tol: float = 0.0
    max_halvings: int = 0
    # Damper stage changes located inside the step (docs/numerics.md); False takes them
    # at step ends, as before (kept for the convergence study that shows the difference).
    locate_stages: bool = True


class Outputs(NamedTuple):
    """Caller-allocated outputs of the time loop (layouts: ``layout``)."""

    wheel: np.ndarray  # (n_steps // block, nw, len(WHEEL_CHANNELS)) block means
    shaft: np.ndarray  # (n_steps // block, 2 ns, len(SHAFT_CHANNELS)) block means
    trackers: np.ndarray  # (nw, len(TRACKERS)) over the window, every step
    info: np.ndarray  # (INFO_SIZE,) fail step and index, evaluations, fail iteration, on mesh
    driveline: np.ndarray  # (n_steps // block, len(DRIVELINE_CHANNELS)) block means


class Work(NamedTuple):
    """Scratch arrays for one force evaluation."""

    acc: np.ndarray  # (ndof,)
    force: np.ndarray  # (ndof,) generalised forces [N m | N]
    h: np.ndarray  # (nm, 2) drive, coast films [m]
    hdot: np.ndarray  # (nm, 2)
    w_roll: np.ndarray  # (nm, 2) [N]
    w_sq: np.ndarray  # (nm, 2) [N]
    t_fric: np.ndarray  # (nm,) friction torque on the driven wheel [N m]
    t_fric_driver: np.ndarray  # (nm,) friction torque on the driver [N m]
    t_petrov: np.ndarray  # (nw,)
    t_extra: np.ndarray  # (nw,)
    wheel_acc_abs: np.ndarray  # (nw,) absolute angular acceleration [rad/s^2]
    bearing: np.ndarray  # (ndof,) bearing force per lateral DOF [N]
    t_passed: np.ndarray  # (nw,) Σ r_bp cos β_b |W_d − W_c| over the meshes a wheel drives
    length: np.ndarray  # (nm,) contact-line length of the flank carrying the larger load [m]
    damper: np.ndarray  # (3,) damper torque [N m], wind-up θ [rad], θ̇ [rad/s]


@kernel
def make_work(p: Params) -> Work:
    """Allocate the scratch arrays for ``p``."""
    nw = p.inertia.size
    nm = p.driver.size
    ndof = nw + 2 * p.mass.size + (1 if p.input_dof >= 0 else 0)
    return Work(np.zeros(ndof), np.zeros(ndof), np.zeros((nm, 2)), np.zeros((nm, 2)),
                np.zeros((nm, 2)), np.zeros((nm, 2)), np.zeros(nm), np.zeros(nm), np.zeros(nw),
                np.zeros(nw), np.zeros(nw), np.zeros(ndof), np.zeros(nw), np.zeros(nm),
                np.zeros(3))


@kernel(inline="always")  # inside the time loop: no copies of p, wk per call
def _interp(table: np.ndarray, offset: float, pitch: float) -> tuple[int, int, float]:
    """Periodic linear interpolation of a mesh table at ``offset``: ``(i0, i1, frac)``."""
    n = table.shape[1]
    pos = offset / pitch * n
    i0 = int(math.floor(pos))
    frac = pos - i0
    # ``i0 % n`` without an integer division (~40 cycles each, twice per flank):
    # the offset is in [0, pitch], so i0 is in [0, n]; anything else takes ``%``.
    if i0 >= n or i0 < 0:
        i0 = i0 % n
    i1 = i0 + 1
    if i1 == n:
        i1 = 0
    return i0, i1, frac


@kernel(inline="always")  # inside the time loop: no copies of p, wk per call
def _col(table: np.ndarray, m: int, i0: int, i1: int, frac: float, c: int) -> float:
    return table[m, i0, c] * (1.0 - frac) + table[m, i1, c] * frac


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _global_disp(x: np.ndarray, frame: np.ndarray, nw: int, dof: int) -> tuple[float, float]:
    """Global displacement (x, y) [m] of a lateral shaft from its local DOFs."""
    if dof < 0:
        return 0.0, 0.0
    k = (dof - nw) // 2
    ux, uy = x[dof], x[dof + 1]
    return (frame[k, 0, 0] * ux + frame[k, 1, 0] * uy,
            frame[k, 0, 1] * ux + frame[k, 1, 1] * uy)


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def mesh_films(x: np.ndarray, v: np.ndarray, nw: int, input_on: float, input_slot: int,
               driver: np.ndarray, driven: np.ndarray, r_bp: np.ndarray, r_bw: np.ndarray,
               cos_bb: np.ndarray, half_backlash: np.ndarray, n_drive: np.ndarray,
               n_coast: np.ndarray, driver_dof: np.ndarray, driven_dof: np.ndarray,
               frame: np.ndarray, h: np.ndarray, hdot: np.ndarray) -> None:
    """Drive and coast film thickness and rate of every mesh (MODEL.md §4)."""
    q_in = input_on * x[input_slot]  # the input shaft's deviation (0: prescribed)
    qd_in = input_on * v[input_slot]
    for m in range(driver.size):
        d = driver[m]
        w = driven[m]
        qp = x[d] if d >= 0 else q_in
        qpd = v[d] if d >= 0 else qd_in
        tors = r_bp[m] * qp - r_bw[m] * x[w]
        tors_d = r_bp[m] * qpd - r_bw[m] * v[w]
        upx, upy = _global_disp(x, frame, nw, driver_dof[m])
        uwx, uwy = _global_disp(x, frame, nw, driven_dof[m])
        vpx, vpy = _global_disp(v, frame, nw, driver_dof[m])
        vwx, vwy = _global_disp(v, frame, nw, driven_dof[m])
        dux, duy = upx - uwx, upy - uwy
        dvx, dvy = vpx - vwx, vpy - vwy
        nd0, nd1 = n_drive[m, 0], n_drive[m, 1]
        nc0, nc1 = n_coast[m, 0], n_coast[m, 1]
        cb = cos_bb[m]
        h[m, DRIVE] = half_backlash[m] - (tors + dux * nd0 + duy * nd1) * cb
        h[m, COAST] = half_backlash[m] - (-tors + dux * nc0 + duy * nc1) * cb
        hdot[m, DRIVE] = -(tors_d + dvx * nd0 + dvy * nd1) * cb
        hdot[m, COAST] = -(-tors_d + dvx * nc0 + dvy * nc1) * cb


@kernel(inline="always")  # outside the time loop (benchmarks, tests): unpacks ``p``
def films(x: np.ndarray, v: np.ndarray, p: Params, h: np.ndarray, hdot: np.ndarray) -> None:
    """:func:`mesh_films` with the arrays of ``p``."""
    mesh_films(x, v, p.inertia.size, p.input_on, p.input_slot, p.driver, p.driven, p.r_bp,
               p.r_bw, p.cos_bb, p.half_backlash, p.n_drive, p.n_coast, p.driver_dof,
               p.driven_dof, p.frame, h, hdot)


@kernel(inline="always")  # a call per force evaluation: arrays and scalars only
def loaded_flanks(h_drive: float, h_coast: float, both_flanks: bool) -> tuple[bool, bool]:
    """Which films carry load (MODEL.md §5, eq. 3): ``(drive, coast)`` booleans.

    The paper's far-flank choice (``far_flank = "nearest"``): only the thinner
    film acts; with ``far_flank = "both"`` both act at all times.
    """
    return both_flanks or h_drive <= h_coast, both_flanks or h_coast < h_drive


@kernel(inline="always")  # a call per force evaluation: arrays and scalars only
def mesh_loads(x: np.ndarray, v: np.ndarray, phi_in: float, w_in: float, eta: float,
               both_flanks: bool, signed_friction: bool, input_on: float, input_slot: int,
               kin_ratio: np.ndarray, driver: np.ndarray, driven: np.ndarray, r_bp: np.ndarray,
               base_pitch: np.ndarray, inv_base_pitch: np.ndarray, phase: np.ndarray,
               coast_shift: np.ndarray, tab: np.ndarray, h: np.ndarray, hdot: np.ndarray,
               w_roll: np.ndarray, w_sq: np.ndarray, t_fric: np.ndarray, t_fric_driver: np.ndarray,
               length: np.ndarray) -> None:
    """Film loads and friction of every mesh's flanks.

    Per flank: rolling and squeeze load from the tabulated line integrals
    (eq. 2, MODEL.md §3, §5), friction torques (eq. 4). Fills ``w_roll, w_sq,
    t_fric`` (on the driven wheel), ``t_fric_driver`` and ``length``.
    """
    q_in = input_on * x[input_slot]  # the input shaft's deviation (0: prescribed)
    qd_in = input_on * v[input_slot]
    for m in range(driver.size):
        d = driver[m]
        w = driven[m]
        if d >= 0:
            phi_p = kin_ratio[d] * phi_in + x[d]
            om_p = kin_ratio[d] * w_in + v[d]
        else:
            phi_p = phi_in + q_in
            om_p = w_in + qd_in
        om_w = kin_ratio[w] * w_in + v[w]
        pitch = base_pitch[m]
        inv_pitch = inv_base_pitch[m]
        off_d = floor_mod(r_bp[m] * phi_p + phase[m], pitch, inv_pitch)
        off_c = floor_mod(coast_shift[m] - off_d, pitch, inv_pitch)
        load_d, load_c = loaded_flanks(h[m, DRIVE], h[m, COAST], both_flanks)
        t_w = 0.0
        t_p = 0.0
        for f in range(2):
            w_roll[m, f] = 0.0
            w_sq[m, f] = 0.0
        for f in range(2):
            if (f == DRIVE and not load_d) or (f == COAST and not load_c):
                continue
            hf = h[m, f]
            i0, i1, fr = _interp(tab, off_d if f == DRIVE else off_c, pitch)
            wr, ws = flank_loads(eta, hf, hdot[m, f], om_p, om_w,
                                 _col(tab, m, i0, i1, fr, T_S_RP),
                                 _col(tab, m, i0, i1, fr, T_S_RW),
                                 _col(tab, m, i0, i1, fr, T_S_R32))
            w_roll[m, f] = wr
            w_sq[m, f] = ws
            tw, tp = flank_friction_torques(
                eta, hf, om_p, om_w, _col(tab, m, i0, i1, fr, T_A_LO),
                _col(tab, m, i0, i1, fr, T_B_LO), _col(tab, m, i0, i1, fr, T_C_LO),
                _col(tab, m, i0, i1, fr, T_A_HI), _col(tab, m, i0, i1, fr, T_B_HI),
                _col(tab, m, i0, i1, fr, T_C_HI), signed_friction)
            t_w += tw
            t_p += tp
            if wr + ws >= w_roll[m, 1 - f] + w_sq[m, 1 - f]:  # the flank carrying most
                length[m] = _col(tab, m, i0, i1, fr, T_LENGTH)
        t_fric[m] = t_w
        t_fric_driver[m] = t_p


@kernel(inline="always")  # a call per force evaluation: arrays and scalars only
def mesh_forces(nw: int, driver_reaction: bool, driver: np.ndarray, driven: np.ndarray,
                r_bp: np.ndarray, r_bw: np.ndarray, cos_bb: np.ndarray, n_drive: np.ndarray,
                n_coast: np.ndarray, driver_dof: np.ndarray, driven_dof: np.ndarray,
                frame: np.ndarray, w_roll: np.ndarray, w_sq: np.ndarray, t_fric: np.ndarray,
                t_fric_driver: np.ndarray, force: np.ndarray, t_passed: np.ndarray) -> None:
    """The meshes' generalised forces, from :func:`mesh_loads`.

    On the wheels the net LOA load times ``r_b cos β_b`` plus friction (eqs. 1,
    6, 7), on the lateral shafts the film force along each flank's line of
    action (eqs. 8, 9). Adds to ``force`` and ``t_passed``.
    """
    for m in range(driver.size):
        d = driver[m]
        w = driven[m]
        wd = w_roll[m, DRIVE] + w_sq[m, DRIVE]
        wc = w_roll[m, COAST] + w_sq[m, COAST]
        cb = cos_bb[m]
        force[w] += r_bw[m] * cb * (wd - wc) + t_fric[m]
        if d >= 0:
            force[d] -= r_bp[m] * cb * (wd - wc)
            t_passed[d] += r_bp[m] * cb * abs(wd - wc)
            if driver_reaction:
                force[d] += t_fric_driver[m]
        fx = cb * (wd * n_drive[m, 0] + wc * n_coast[m, 0])
        fy = cb * (wd * n_drive[m, 1] + wc * n_coast[m, 1])
        for dof, sign in ((driven_dof[m], 1.0), (driver_dof[m], -1.0)):
            if dof >= 0:
                k = (dof - nw) // 2
                force[dof] += sign * (frame[k, 0, 0] * fx + frame[k, 0, 1] * fy)
                force[dof + 1] += sign * (frame[k, 1, 0] * fx + frame[k, 1, 1] * fy)


@kernel(inline="always")  # a call per force evaluation: arrays and scalars only
def wheel_drag(v: np.ndarray, w_in: float, a_in: float, eta: float, inertia: np.ndarray,
               kin_ratio: np.ndarray, petrov: np.ndarray, extra_t0: np.ndarray,
               extra_c1: np.ndarray, force: np.ndarray, acc: np.ndarray, t_petrov: np.ndarray,
               t_extra: np.ndarray, wheel_acc_abs: np.ndarray) -> None:
    """Journal drag and the wheels' accelerations.

    Petrov drag (eq. 5) with its coefficient ``r_s³ l / C``, the optional
    constant and viscous drag ``T_0 sgn ω + c_1 ω``, then
    ``q̈_i = T_i / I_i − κ_i φ̈_in`` (eqs. 1, 6, 7). Fills ``t_petrov, t_extra,
    acc[:nw], wheel_acc_abs``.
    """
    for i in range(inertia.size):
        om = kin_ratio[i] * w_in + v[i]
        tp = petrov_drag(eta, om, petrov[i])
        sense = 1.0 if om >= 0.0 else -1.0
        te = -(extra_t0[i] * sense + extra_c1[i] * om)
        t_petrov[i] = tp
        t_extra[i] = te
        force[i] += tp + te
        acc[i] = force[i] / inertia[i] - kin_ratio[i] * a_in
        wheel_acc_abs[i] = force[i] / inertia[i]


@kernel(inline="always")  # a call per force evaluation: arrays and scalars only
def shaft_forces(x: np.ndarray, v: np.ndarray, nw: int, mass: np.ndarray, bearing_dof: np.ndarray,
                 bearing_k: np.ndarray, bearing_gap: np.ndarray, bearing_c: np.ndarray,
                 force: np.ndarray, acc: np.ndarray, bearing: np.ndarray) -> None:
    """Bearing reactions (eqs. 10-15) and the lateral shafts' accelerations (eqs. 8, 9)."""
    for i in range(bearing.size):  # loops, not slices: no views in the time loop
        bearing[i] = 0.0
    for b in range(bearing_dof.size):
        dof = bearing_dof[b]
        for j in range(2):
            lam = bearing_force(x[dof + j], bearing_k[b], bearing_gap[b])
            lam += bearing_c[b] * v[dof + j]
            bearing[dof + j] += lam
            force[dof + j] -= lam
    for s in range(mass.size):
        for j in range(2):
            dof = nw + 2 * s + j
            acc[dof] = force[dof] / mass[s]


@kernel(inline="always")  # outside the time loop: the tuples' members, taken per call
def forces(t: float, x: np.ndarray, v: np.ndarray, p: Params,
           wk: Work) -> tuple[float, float, float]:
    """Evaluate every force at ``(t, x, v)``; accelerations of the DOFs into ``wk.acc``.

    The input's motion (MODEL.md §2), the films (§4), then the mesh loads,
    the wheels' drag and the shafts' bearings. Returns the input's ``(φ, φ̇, φ̈)``.
    The time loop makes the same calls on arrays it took from ``p`` and ``wk``
    once (``integrate``; a call passes at most 30 arguments: beyond, Python
    packs them into one ``*args`` tuple, which Numba cannot inline).
    """
    phi_in, w_in, a_in = input_motion(t, p.mean_speed, p.exc_omega, p.exc_accel,
                                      p.exc_phase, p.exc_offset)
    films(x, v, p, wk.h, wk.hdot)
    for i in range(wk.force.size):  # loops, not slices: no views in the time loop
        wk.force[i] = 0.0
    for i in range(wk.t_passed.size):
        wk.t_passed[i] = 0.0
    mesh_loads(x, v, phi_in, w_in, p.eta, p.both_flanks, p.signed_friction, p.input_on,
               p.input_slot, p.kin_ratio, p.driver, p.driven, p.r_bp, p.base_pitch,
               p.inv_base_pitch, p.phase, p.coast_shift, p.table, wk.h, wk.hdot, wk.w_roll,
               wk.w_sq, wk.t_fric, wk.t_fric_driver, wk.length)
    mesh_forces(p.inertia.size, p.driver_reaction, p.driver, p.driven, p.r_bp, p.r_bw,
                p.cos_bb, p.n_drive, p.n_coast, p.driver_dof, p.driven_dof, p.frame, wk.w_roll,
                wk.w_sq, wk.t_fric, wk.t_fric_driver, wk.force, wk.t_passed)
    wheel_drag(v, w_in, a_in, p.eta, p.inertia, p.kin_ratio, p.petrov, p.extra_t0, p.extra_c1,
               wk.force, wk.acc, wk.t_petrov, wk.t_extra, wk.wheel_acc_abs)
    shaft_forces(x, v, p.inertia.size, p.mass, p.bearing_dof, p.bearing_k, p.bearing_gap,
                 p.bearing_c, wk.force, wk.acc, wk.bearing)
    return phi_in, w_in, a_in


@kernel  # a call, not inlined: one compile shared by integrate's start, evaluate, fd_jacobian
def forces_call(t: float, x: np.ndarray, v: np.ndarray, p: Params,
                wk: Work) -> tuple[float, float, float]:
    """``forces(t, x, v, p, wk)`` as a compiled call (benchmarks/NOTES.md, "Compile time").

    Each inlined copy of ``forces`` costs its callers the whole force model's compile
    again (Numba's passes, in Python, over the copied IR); outside the time loop a
    call costs nothing that matters.
    """
    return forces(t, x, v, p, wk)


@kernel(inline="always")
def _input_shaft(x: np.ndarray, v: np.ndarray, w_f: float, a_f: float, p: Params, wk: Work) -> None:
    """The clutch damper's input shaft (MODEL.md §2 driveline), after ``forces()``.

    Its callers (``integrate``'s start, ``evaluate``) repeat ``forces_call(); if
    p.input_dof >= 0: _input_shaft()``: the input shaft stays out of the force model,
    as in the time loop, where one inlined helper doing both made the pair's step ~3x
    slower (200 -> 660 ns measured; reference-count pruning, as in driveline.py).
    """
    input_shaft(p.input_dof, p.driveline, x, v, w_f, a_f, p.driver, p.r_bp, p.cos_bb,
                wk.w_roll, wk.w_sq, wk.force, wk.acc, wk.damper,
                main_stage(x[p.input_dof], p.driveline[D_THETA1]))


@kernel(inline="always")  # inside the time loop: no copies of p, wk per call
def place(x: np.ndarray, v: np.ndarray, a: np.ndarray, a_new: np.ndarray, dt: float, beta: float,
          gamma: float, x_out: np.ndarray, v_out: np.ndarray) -> None:
    """Newmark update (MODEL.md §7) for a trial end-of-step acceleration ``a_new``.

    ``x_{n+1} = x + dt v + dt² [(½ − β) a + β a_new]``,
    ``v_{n+1} = v + dt [(1 − γ) a + γ a_new]``.
    """
    c1 = dt * dt * (0.5 - beta)
    c2 = dt * dt * beta
    for i in range(x.size):
        x_out[i] = x[i] + dt * v[i] + c1 * a[i] + c2 * a_new[i]
        v_out[i] = v[i] + dt * ((1.0 - gamma) * a[i] + gamma * a_new[i])


@kernel(inline="always")  # inside the time loop: no copies of p, wk per call
def _film_change(h_new: np.ndarray, h_old: np.ndarray, tol: float, both_flanks: bool) -> bool:
    """True when ``max |Δh| ≤ tol · min h`` over the loaded films (MODEL.md §7).

    The loaded films are the thinner one of each mesh, or both with
    ``far_flank = both``.
    """
    dmax, hmin = _loaded_film_change(h_new, h_old, both_flanks)
    return dmax <= tol * hmin


@kernel(inline="always")  # inside the time loop: no copies of p, wk per call
def _film_error(h_new: np.ndarray, h_old: np.ndarray, both_flanks: bool) -> float:
    """``max |Δh| / min h`` over the loaded films: the step's error estimate."""
    dmax, hmin = _loaded_film_change(h_new, h_old, both_flanks)
    return dmax / hmin


@kernel(inline="always")  # inside the time loop: no copies of p, wk per call
def _loaded_film_change(h_new: np.ndarray, h_old: np.ndarray,
                        both_flanks: bool) -> tuple[float, float]:
    """``(max |Δh|, min h)`` over the loaded films of every mesh."""
    dmax = 0.0
    hmin = 1e300
    for m in range(h_new.shape[0]):
        loaded = loaded_flanks(h_new[m, DRIVE], h_new[m, COAST], both_flanks)
        for f in range(2):
            if loaded[f]:
                dmax = max(dmax, abs(h_new[m, f] - h_old[m, f]))
                hmin = min(hmin, h_new[m, f])
    return dmax, hmin


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _clear(force: np.ndarray, t_passed: np.ndarray) -> None:
    """Zero the force sums and the torques passed on, before a force evaluation."""
    for i in range(force.size):
        force[i] = 0.0
    for i in range(t_passed.size):
        t_passed[i] = 0.0


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _keep_trial(h: np.ndarray, acc: np.ndarray, x_new: np.ndarray, h_old: np.ndarray,
                a_new: np.ndarray, u_old: np.ndarray) -> None:
    """Keep the trial state's films (as the forces saw them) and lateral positions.

    The new accelerations become the next trial's.
    """
    for m in range(h.shape[0]):
        h_old[m, DRIVE] = h[m, DRIVE]
        h_old[m, COAST] = h[m, COAST]
    for i in range(acc.size):
        a_new[i] = acc[i]
    nw = x_new.size - u_old.size  # u_old: the DOFs after the wheels'
    for j in range(u_old.size):
        u_old[j] = x_new[nw + j]


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _shafts_settled(x_new: np.ndarray, u_old: np.ndarray, tol: float) -> bool:
    """Whether every lateral DOF (and the input's) moved ≤ ``tol`` relative (MODEL.md §7)."""
    nw = x_new.size - u_old.size
    ok = True
    for j in range(u_old.size):
        if abs(x_new[nw + j] - u_old[j]) > tol * max(abs(x_new[nw + j]), 1e-9):
            ok = False
    return ok


@kernel(inline="always")  # scalars only
def _illinois(g: float, tau: float, t_lo: float, t_hi: float, g_lo: float,
              g_hi: float) -> tuple[float, float, float, float]:
    """One Illinois update of the bracket ``[t_lo, t_hi]`` on the probe ``(tau, g)``.

    The side whose sign ``g`` shares moves to ``tau``; the other end's value is halved
    (so that regula falsi does not stall on one side). Returns the new bracket.
    """
    if (g > 0.0) == (g_hi > 0.0):
        return t_lo, tau, g_lo * 0.5, g
    return tau, t_hi, g, g_hi * 0.5


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _save_state(x: np.ndarray, v: np.ndarray, a: np.ndarray, a_prev: np.ndarray,
                saved: np.ndarray) -> None:
    """Keep a step's start (its re-attempts and pieces start from it) in ``saved``."""
    for i in range(x.size):
        saved[0, i] = x[i]
        saved[1, i] = v[i]
        saved[2, i] = a[i]
        saved[3, i] = a_prev[i]


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _restore_state(saved: np.ndarray, x: np.ndarray, v: np.ndarray, a: np.ndarray,
                   a_prev: np.ndarray) -> None:
    """Back to the state :func:`_save_state` kept."""
    for i in range(x.size):
        x[i] = saved[0, i]
        v[i] = saved[1, i]
        a[i] = saved[2, i]
        a_prev[i] = saved[3, i]


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _accept(x_new: np.ndarray, v_new: np.ndarray, a_new: np.ndarray, x: np.ndarray, v: np.ndarray,
            a: np.ndarray, a_prev: np.ndarray) -> None:
    """The (sub-)step's end becomes the state; the last acceleration ``a_prev``."""
    for i in range(x.size):
        a_prev[i] = a[i]
        a[i] = a_new[i]
        x[i] = x_new[i]
        v[i] = v_new[i]


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _store_block(k: int, inv_block: float, acc_w: np.ndarray, acc_s: np.ndarray,
                 wheel_out: np.ndarray, shaft_out: np.ndarray) -> None:
    """Store block ``k``'s means (the sums times ``inv_block``) and clear the sums."""
    for i in range(acc_w.shape[0]):
        for c in range(acc_w.shape[1]):
            wheel_out[k, i, c] = acc_w[i, c] * inv_block
            acc_w[i, c] = 0.0
    for j in range(acc_s.shape[0]):
        for c in range(acc_s.shape[1]):
            shaft_out[k, j, c] = acc_s[j, c] * inv_block
            acc_s[j, c] = 0.0


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _predict(a: np.ndarray, a_prev: np.ndarray, ratio: float, hold: bool,
             a_new: np.ndarray) -> None:
    """The predictor: ``a_new`` extrapolated linearly from the last (sub-)step.

    ``ratio`` = this step / the last one; ``hold`` keeps ``a`` (after a damper stage
    change: the acceleration jumps there). One loop, the branch inside it: three
    loops under the branch kept seven reference-count sites in the time loop.
    """
    for i in range(a.size):
        if hold:
            a_new[i] = a[i]
        elif ratio == 1.0:
            a_new[i] = 2.0 * a[i] - a_prev[i]
        else:
            a_new[i] = a[i] + (a[i] - a_prev[i]) * ratio


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _flank_switched(h: np.ndarray, drive_thinner: np.ndarray) -> bool:
    """Whether a mesh's thinner flank is not the one of the last accepted step."""
    switched = False
    for m in range(h.shape[0]):
        if (h[m, DRIVE] <= h[m, COAST]) != drive_thinner[m]:
            switched = True
    return switched


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _note_thinner(h: np.ndarray, drive_thinner: np.ndarray) -> None:
    """Keep which flank of each mesh is the thinner one (:func:`_flank_switched`)."""
    for m in range(h.shape[0]):
        drive_thinner[m] = h[m, DRIVE] <= h[m, COAST]


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _monitor(h: np.ndarray, x: np.ndarray, a: np.ndarray, converged: bool) -> tuple[int, int, bool]:
    """The checks at a step's end: ``(status, where, on_mesh)``.

    ``status``: OK, FILM_COLLAPSE or NON_FINITE (the first mesh whose film is not
    positive, then the first DOF not finite), or NO_CONVERGENCE; ``where``: that mesh
    (``on_mesh``) or DOF, -1 for a step that did not converge. Scalars out, the loop
    writes ``info``; one return: an early one kept six reference-count sites in the
    loop.
    """
    status, where, on_mesh = OK, 0, False
    for m in range(h.shape[0]):
        if status == OK and not (h[m, DRIVE] > 0.0 and h[m, COAST] > 0.0):
            nan = math.isnan(h[m, DRIVE]) or math.isnan(h[m, COAST])
            status, where, on_mesh = (NON_FINITE if nan else FILM_COLLAPSE), m, True
    for i in range(x.size):
        if status == OK and not (math.isfinite(x[i]) and math.isfinite(a[i])):
            status, where = NON_FINITE, i
    if status == OK and not converged:
        status, where = NO_CONVERGENCE, -1
    return status, where, on_mesh


@kernel
def integrate(p: Params, x0: np.ndarray, settings: StepSettings, out: Outputs) -> int:
    """Run ``settings.n_steps`` Newmark steps from the static state ``x0`` at ``t = 0``.

    Parameters
    ----------
    p : Params
    x0 : ndarray (ndof,) initial deviations [rad | m]; velocities start at zero
    settings : StepSettings
    out : Outputs
        Written in place: block means, trackers and ``info``.

    Returns
    -------
    int status: OK, FILM_COLLAPSE, NO_CONVERGENCE or NON_FINITE (``layout``)
    """
    dt, n_steps, max_iter, tol = settings.dt, settings.n_steps, settings.max_iter, settings.tol
    beta, gamma = settings.beta, settings.gamma
    nw = p.inertia.size
    nm = p.driver.size
    ndof = x0.size
    wk = make_work(p)
    x = x0.copy()
    v = np.zeros(ndof)
    _, w_f, a_f = forces_call(0.0, x, v, p, wk)
    if p.input_dof >= 0:
        _input_shaft(x, v, w_f, a_f, p, wk)
    a = wk.acc.copy()
    a_prev = a.copy()
    x_new = np.empty(ndof)
    v_new = np.empty(ndof)
    a_new = np.empty(ndof)
    h_old = np.empty((nm, 2))
    acc_block_w = np.zeros((nw, out.wheel.shape[2]))
    acc_block_s = np.zeros((2 * p.mass.size, out.shaft.shape[2]))
    mesh_of = np.empty(nw, dtype=np.int64)
    for m in range(nm):
        mesh_of[p.driven[m]] = m
    u_old = np.empty(ndof - nw)  # lateral DOFs, then the input shaft's (if a DOF)
    acc_block_d = np.zeros(out.driveline.shape[1])
    saved = np.empty((4, ndof))
    # Step control: which flank of each mesh is the thinner one, at the last accepted step.
    drive_thinner = np.empty(nm, dtype=np.bool_)
    _note_thinner(wk.h, drive_thinner)
    # No reference counts in the time loop (benchmarks/NOTES.md): every array it touches
    # is one of these variables, taken once from the tuples here, and every helper it
    # calls gets arrays and scalars, never a tuple of arrays.
    info, trackers, wheel_out, shaft_out = out.info, out.trackers, out.wheel, out.shaft
    driveline_out = out.driveline
    for i in range(nw):
        for c in range(trackers.shape[1]):
            trackers[i, c] = 1e300 if c == TR_MIN_H else 0.0
    mean_speed, exc_offset, eta = p.mean_speed, p.exc_offset, p.eta
    both_flanks, signed_friction, driver_reaction = (p.both_flanks, p.signed_friction,
                                                     p.driver_reaction)
    input_on, input_slot, input_dof, pv_coeff = p.input_on, p.input_slot, p.input_dof, p.pv_coeff
    exc_omega, exc_accel, exc_phase = p.exc_omega, p.exc_accel, p.exc_phase
    inertia, kin_ratio, petrov, extra_t0, extra_c1 = (p.inertia, p.kin_ratio, p.petrov,
                                                      p.extra_t0, p.extra_c1)
    driver, driven, r_bp, r_bw, cos_bb = p.driver, p.driven, p.r_bp, p.r_bw, p.cos_bb
    half_backlash, base_pitch, inv_base_pitch = p.half_backlash, p.base_pitch, p.inv_base_pitch
    phase, coast_shift, table, n_drive, n_coast = (p.phase, p.coast_shift, p.table, p.n_drive,
                                                   p.n_coast)
    driver_dof, driven_dof, r_eq_pitch, frame = (p.driver_dof, p.driven_dof, p.r_eq_pitch,
                                                 p.frame)
    mass, bearing_dof, bearing_k, bearing_gap, bearing_c = (p.mass, p.bearing_dof, p.bearing_k,
                                                            p.bearing_gap, p.bearing_c)
    driveline = p.driveline
    acc, force, h, hdot, w_roll, w_sq = wk.acc, wk.force, wk.h, wk.hdot, wk.w_roll, wk.w_sq
    t_fric, t_fric_driver, t_petrov = wk.t_fric, wk.t_fric_driver, wk.t_petrov
    t_extra, wheel_acc_abs = wk.t_extra, wk.wheel_acc_abs
    bearing, t_passed, length, damper = wk.bearing, wk.t_passed, wk.length, wk.damper
    block, n_settle, err_tol, max_halvings = (settings.block, settings.n_settle,
                                              settings.err_tol, settings.max_halvings)
    evaluations = 0
    status = OK
    w_f = a_f = 0.0
    adaptive = err_tol > 0.0
    # Damper stage changes (docs/numerics.md): the stage held through each step, and where
    # |θ| = θ_1 located inside it.
    events = input_dof >= 0 and settings.locate_stages
    k1 = theta1 = k2 = hyst1 = hyst2 = omega_eps = inertia_in = 0.0
    if input_dof >= 0:  # the damper's parameters, as scalars for the loop
        k1, theta1, k2 = driveline[D_K1], driveline[D_THETA1], driveline[D_K2]
        hyst1, hyst2, omega_eps = driveline[D_HYST1], driveline[D_HYST2], driveline[D_OMEGA_EPS]
        inertia_in = driveline[D_INERTIA]
    stage = main_stage(x[input_dof], theta1) if events else 0.0
    tau = t_lo = t_hi = g_lo = g_hi = 0.0
    probes = 0
    h_saved = dt
    h_prev = dt  # size of the previous (sub-)step, for the predictor
    since_block = 0  # steps since the last stored block
    for n in range(n_steps):
        # Whether step n closes a block: a counter, not (n + 1) % block (an idiv a step).
        since_block += 1
        closes_block = since_block == block
        if closes_block:
            since_block = 0
        if adaptive or events:
            _save_state(x, v, a, a_prev, saved)
            h_saved = h_prev
        level = 0
        replayed = False
        event = NO_EVENT  # damper stage change in this step: PROBE, then PIECES
        flipped = False
        retry = False  # every attempt after the first starts again from the step's start
        while True:
            if retry:
                _restore_state(saved, x, v, a, a_prev)
                h_prev = h_saved
            retry = True
            n_sub = 1 << level
            hs = dt / n_sub
            if event != NO_EVENT:
                n_sub = 1 if event == PROBE else 2
            worst = 0.0
            converged = True
            for k in range(n_sub):
                if event == NO_EVENT:
                    t1 = (n + 1) * dt if n_sub == 1 else n * dt + (k + 1) * hs
                elif k == 0:  # the probe, or the piece up to the crossing
                    hs = tau
                    t1 = n * dt + tau
                else:  # the piece after it, in the other stage
                    hs = dt - tau
                    t1 = (n + 1) * dt
                    # The piece starts from the new stage's acceleration at the crossing
                    # (the old one would put half the friction's jump on the wrong side).
                    a[input_dof] += stage_jump(-x[input_dof], -v[input_dof], k1, theta1, k2,
                                               hyst1, hyst2, omega_eps, stage) / inertia_in
                    stage = 1.0 - stage
                _predict(a, a_prev, hs / h_prev, event == PIECES and k == 1, a_new)
                step_ok = False
                err = 0.0
                for it in range(max_iter):
                    place(x, v, a, a_new, hs, beta, gamma, x_new, v_new)
                    # forces(t1, x_new, v_new, p, wk) on the arrays taken above:
                    phi_f, w_f, a_f = input_motion(t1, mean_speed, exc_omega, exc_accel,
                                                   exc_phase, exc_offset)
                    mesh_films(x_new, v_new, nw, input_on, input_slot, driver, driven, r_bp,
                               r_bw, cos_bb, half_backlash, n_drive, n_coast, driver_dof,
                               driven_dof, frame, h, hdot)
                    _clear(force, t_passed)
                    mesh_loads(x_new, v_new, phi_f, w_f, eta, both_flanks, signed_friction,
                               input_on, input_slot, kin_ratio, driver, driven, r_bp, base_pitch,
                               inv_base_pitch, phase, coast_shift, table, h, hdot, w_roll, w_sq,
                               t_fric, t_fric_driver, length)
                    mesh_forces(nw, driver_reaction, driver, driven, r_bp, r_bw, cos_bb, n_drive,
                                n_coast, driver_dof, driven_dof, frame, w_roll, w_sq, t_fric,
                                t_fric_driver, force, t_passed)
                    wheel_drag(v_new, w_f, a_f, eta, inertia, kin_ratio, petrov, extra_t0,
                               extra_c1, force, acc, t_petrov, t_extra, wheel_acc_abs)
                    shaft_forces(x_new, v_new, nw, mass, bearing_dof, bearing_k, bearing_gap,
                                 bearing_c, force, acc, bearing)
                    if input_dof >= 0:  # here, not in forces(): see driveline.py
                        if not events:  # the stage of the trial state (step-end changes)
                            stage = main_stage(x_new[input_dof], theta1)
                        input_shaft(input_dof, driveline, x_new, v_new, w_f, a_f, driver, r_bp,
                                    cos_bb, w_roll, w_sq, force, acc, damper, stage)
                    evaluations += 1
                    _keep_trial(h, acc, x_new, h_old, a_new, u_old)
                    # Re-place with the new accelerations and compare films and shafts.
                    place(x, v, a, a_new, hs, beta, gamma, x_new, v_new)
                    ok_u = _shafts_settled(x_new, u_old, tol)
                    mesh_films(x_new, v_new, nw, input_on, input_slot, driver, driven, r_bp,
                               r_bw, cos_bb, half_backlash, n_drive, n_coast, driver_dof,
                               driven_dof, frame, h, hdot)
                    if adaptive and it == 0:  # predictor-corrector difference: the estimate
                        err = _film_error(h, h_old, both_flanks)
                    if ok_u and _film_change(h, h_old, tol, both_flanks):
                        step_ok = True
                        break
                # Final state of the step: forces consistent with the accepted x_new.
                _accept(x_new, v_new, a_new, x, v, a, a_prev)
                h_prev = hs
                if replayed:
                    _record(n, n_settle, input_dof, driver, kin_ratio, r_eq_pitch, pv_coeff,
                            wheel_acc_abs, w_roll, w_sq, h, hdot, t_passed, t_petrov, t_fric,
                            t_extra, length, bearing, a, mesh_of, acc_block_w, acc_block_s,
                            trackers, x, hs / dt)
                worst = max(worst, err)
                if not step_ok:
                    converged = False
                    break
                if not replayed and level < max_halvings and err > err_tol:
                    break  # rejected: no need to finish this level
            if replayed or (event == PROBE and not converged):
                break  # done, or a probe failed: the step ends as NO_CONVERGENCE below
            if events and event != PIECES and converged and level == 0 and not flipped:
                # The damper's friction jumps where |θ| crosses θ_1: a jump taken at a step
                # end is a first-order error for any step, so the crossing is located
                # (regula falsi, Illinois) and the step taken as two pieces, each in its
                # stage (docs/numerics.md, "Damper stage changes").
                g = abs(x[input_dof]) - theta1
                if event == PROBE or (g > 0.0) != (stage > 0.5):
                    if event == NO_EVENT:
                        g_lo = abs(saved[0, input_dof]) - theta1
                        if g_lo == 0.0 or (g_lo > 0.0) == (g > 0.0):
                            # On the far side at the step's start already (it turned back
                            # at θ_1): the other stage from the start, for the whole step.
                            stage = 1.0 - stage
                            flipped = True
                            continue
                        t_lo, t_hi, g_hi = 0.0, dt, g
                        event = PROBE
                        probes = 0
                    else:
                        probes += 1
                        if (abs(g) <= EVENT_TOL_RAD or t_hi - t_lo <= EVENT_TOL_STEPS * dt
                                or probes >= MAX_PROBES):
                            event = PIECES
                            replayed = True  # run the two pieces, recording each
                            continue
                        t_lo, t_hi, g_lo, g_hi = _illinois(g, tau, t_lo, t_hi, g_lo, g_hi)
                    tau = t_hi - g_hi * (t_hi - t_lo) / (g_hi - g_lo)
                    continue
            if not adaptive:
                break
            if level == 0 and converged and not both_flanks and _flank_switched(h,
                                                                              drive_thinner):
                # A flank switch inside the step (the load jumps from one film to the
                # other): first order for any fixed step, so it is located to dt / 2^max.
                converged = False
                worst = 1e300
                level = max_halvings - 1
            accept = level >= max_halvings or (converged and worst <= err_tol)
            if accept and level == 0:
                break
            if accept:  # run the accepted sub-steps again, recording each (deterministic)
                replayed = True
            else:
                level += 1
        if adaptive:
            _note_thinner(h, drive_thinner)
        # One exit, after the loop: every return inside it would release each of the
        # function's arrays there (a decref call site per array and return).
        status, where, on_mesh = _monitor(h, x, a, converged)
        if status != OK:
            info[INFO_FAIL_STEP], info[INFO_FAIL_INDEX] = n + 1, where
            if on_mesh:
                info[INFO_FAIL_ON_MESH] = 1.0
            if status == NO_CONVERGENCE:
                info[INFO_FAIL_ITER] = max_iter
            break
        if not replayed:  # a refined step was recorded sub-step by sub-step
            _record(n, n_settle, input_dof, driver, kin_ratio, r_eq_pitch, pv_coeff,
                    wheel_acc_abs, w_roll, w_sq, h, hdot, t_passed, t_petrov, t_fric, t_extra,
                    length, bearing, a, mesh_of, acc_block_w, acc_block_s, trackers, x, 1.0)
        if closes_block:
            k_out = (n + 1) // block - 1
            if k_out < wheel_out.shape[0]:  # here: the helper uses every array it takes
                _store_block(k_out, 1.0 / block, acc_block_w, acc_block_s, wheel_out,
                             shaft_out)
        if input_dof >= 0:  # at the base step's end, however it was taken
            record_driveline(n, block, input_dof, damper, a, a_f, acc_block_d, driveline_out)
    info[INFO_EVALUATIONS] = evaluations
    return status


@kernel(inline="always")  # inside the time loop: arrays and scalars only
def _record(n: int, n_settle: int, input_dof: int, driver: np.ndarray, kin_ratio: np.ndarray,
            r_eq_pitch: np.ndarray, pv_coeff: float, wheel_acc_abs: np.ndarray, w_roll: np.ndarray,
            w_sq: np.ndarray, h: np.ndarray, hdot: np.ndarray, t_passed: np.ndarray,
            t_petrov: np.ndarray, t_fric: np.ndarray, t_extra: np.ndarray, length: np.ndarray,
            bearing: np.ndarray, a: np.ndarray, mesh_of: np.ndarray, acc_w: np.ndarray,
            acc_s: np.ndarray, trackers: np.ndarray, x: np.ndarray, weight: float) -> None:
    """Accumulate block means and, inside the window, the per-step trackers.

    The stored state is the last force evaluation's (the Work arrays), one fixed-point
    iterate behind the accepted step, which is within the convergence tolerance.
    ``weight``: this (sub-)step's share of a step (1 for the fixed step). The
    time loop stores the block means. Arrays and scalars only:
    a tuple passed to an inlined helper costs a reference-count pair (atomic
    operations) per member and call unless the pruning removes them.
    """
    nw = mesh_of.size
    for i in range(nw):
        m = mesh_of[i]
        acc_abs = wheel_acc_abs[i]
        d = driver[m]
        drv_acc = abs(wheel_acc_abs[d]) if d >= 0 else abs(
            wheel_acc_abs[i] - a[i]) / kin_ratio[i]
        if d < 0 and input_dof >= 0:  # the input shaft's own acceleration
            drv_acc = abs((wheel_acc_abs[i] - a[i]) / kin_ratio[i] + a[input_dof])
        load_d = w_roll[m, DRIVE] + w_sq[m, DRIVE]
        load_c = w_roll[m, COAST] + w_sq[m, COAST]
        # Squeeze-to-roll on the flank carrying the larger load (eq. 16).
        f = DRIVE if load_d >= load_c else COAST
        sr = w_sq[m, f] / w_roll[m, f] if w_roll[m, f] > 0.0 else 0.0
        acc_w[i, W_H_DRIVE] += (h[m, DRIVE]) * weight
        acc_w[i, W_H_COAST] += (h[m, COAST]) * weight
        acc_w[i, W_HDOT_DRIVE] += (hdot[m, DRIVE]) * weight
        acc_w[i, W_HDOT_COAST] += (hdot[m, COAST]) * weight
        acc_w[i, W_ACCEL] += (acc_abs) * weight
        acc_w[i, W_ABS_ACCEL] += (abs(acc_abs)) * weight
        acc_w[i, W_SR] += (sr) * weight
        acc_w[i, W_ABS_DRIVER_ACCEL] += (drv_acc) * weight
        acc_w[i, W_LOAD_DRIVE] += (load_d) * weight
        acc_w[i, W_LOAD_COAST] += (load_c) * weight
        if n >= n_settle:
            trackers[i, TR_MAX_ABS_ACCEL] = max(trackers[i, TR_MAX_ABS_ACCEL], abs(acc_abs))
            trackers[i, TR_MAX_ABS_DRIVER_ACCEL] = max(trackers[i, TR_MAX_ABS_DRIVER_ACCEL],
                                                       drv_acc)
            trackers[i, TR_MAX_SR] = max(trackers[i, TR_MAX_SR], sr)
            trackers[i, TR_MIN_H] = min(trackers[i, TR_MIN_H], min(h[m, DRIVE], h[m, COAST]))
            passed = t_passed[i]
            trackers[i, TR_DRAG_SUM] += (abs(t_petrov[i]) + abs(t_fric[m])
                                         + abs(t_extra[i]) + passed) * weight
            wmax = max(load_d, load_c)
            hmin = min(h[m, DRIVE], h[m, COAST])
            pressure = 0.46 * wmax / length[m] / math.sqrt(r_eq_pitch[m] * hmin)
            trackers[i, TR_MAX_PRESSURE] = max(trackers[i, TR_MAX_PRESSURE], pressure * pv_coeff)
            trackers[i, TR_PETROV_SUM] += (abs(t_petrov[i])) * weight
            trackers[i, TR_FRICTION_SUM] += (abs(t_fric[m])) * weight
            trackers[i, TR_EXTRA_SUM] += (abs(t_extra[i])) * weight
            trackers[i, TR_PASSED_SUM] += (passed) * weight
    ns2 = acc_s.shape[0]
    for j in range(ns2):
        dof = nw + j
        acc_s[j, S_DISP] += (x[dof]) * weight
        acc_s[j, S_ACCEL] += (a[dof]) * weight
        acc_s[j, S_BEARING_FORCE] += (bearing[dof]) * weight


@kernel
def evaluate(t: float, x: np.ndarray, v: np.ndarray, p: Params, acc: np.ndarray, h: np.ndarray,
             loads: np.ndarray) -> None:
    """One force evaluation from Python (static state, linearisation, tests).

    Writes the DOF accelerations, the films ``h`` (nm, 2) [m] and the flank
    loads ``loads`` (nm, 2) = rolling + squeeze [N].
    """
    wk = make_work(p)
    _, w_f, a_f = forces_call(t, x, v, p, wk)
    if p.input_dof >= 0:
        _input_shaft(x, v, w_f, a_f, p, wk)
    for i in range(acc.size):  # loops, not slice assignments: those compile their
        acc[i] = wk.acc[i]       # shape-mismatch message's string code (~5 s)
    for m in range(h.shape[0]):
        for f in range(2):
            h[m, f] = wk.h[m, f]
            loads[m, f] = wk.w_roll[m, f] + wk.w_sq[m, f]
