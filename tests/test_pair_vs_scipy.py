"""The Newmark kernel against an independent SciPy solution of the ``pair`` gearbox.

``tests/reference_pair.py`` re-derives the pair model from MODEL.md §2-§6 (geometry
from the primary gear data, contact lines integrated at the exact mesh phase with the
friction split at the true ``u_s = 0`` point, Petrov drag, prescribed input) and
integrates it with ``solve_ivp`` (LSODA, rtol 1e-12, event at every flank switch).
The project kernel ``newmark.integrate`` runs the same case from the same static state
at dt = 1 µs, block 20, β = 1/6, γ = 1/2, tol 1e-6. The block means of ``h_drive`` are
compared with the reference sampled at the kernel's step times and averaged over the
same blocks (sample k = mean over steps k·20+1 .. (k+1)·20).

Measured (0.1 s window, converged reference: LSODA and Radau at rtol 1e-12 agree to
0.14 pm):

* 20 °C, no flank switch: max |Δh_drive| = 1.0 pm = 1.3e-8 C_b.
* 80 °C, four flank switches (h_drive 5-46 µm): before the first switch (0.030 s)
  0.9 pm = 1.1e-8 C_b; over the window 3.2 nm = 4.0e-5 C_b.
* the static state: 3e-21 m.

Tolerances:

``SMOOTH_TOL = 1e-6 C_b`` (79 pm) wherever no flank switch has happened. What is known
to differ there: (i) the kernel's table interpolation (linear, 8192 nodes per base
pitch; the figures were measured at 2048 nodes, an upper bound) is 3e-8 relative on
smooth parts but up to 1.7e-4 relative in the 0.24 % of cells that contain a kink of
the line integrals (a line end crossing a corner of the active zone), (ii) the kernel
splits friction at the fixed pitch point, an error second order in the wheel's speed
deviation, (iii) Newmark's O(dt²). Together they give the measured 1 pm; the bound
leaves 80x for legitimate changes (table size, iteration scheme) and still catches a 1
% error in the friction (0.95 nm) or in the squeeze term (8 nm), let alone a factor 2
(82 nm, 540 nm) or Petrov x2 (9.5 µm).

``SWITCH_TOL = 2e-4 C_b`` (16 nm) over a window with flank switches. With ``far_flank
= "nearest"`` the load jumps at ``h_drive = h_coast``; a fixed step steps over the
jump, an O(dt) error in the velocity that then drifts through the lightly loaded wide
films. Measured at 80 °C: 13.7, 3.2, 1.3, 0.83 nm for dt = 2, 1, 0.5, 0.25 µs (first
order, erratic with where each switch falls inside a step), and the deviation appears
exactly at the first switch. 5x the measured 3.2 nm; a factor-2 error gives 170 nm
(friction), 4.3 µm (squeeze), 31 µm (Petrov).

The excitation, W5's journal and its inertia are pinned here (the values of
``pair.toml`` when this test was written, before the v3 calibration): this test checks
the equations and the integrator, not the calibration, and it needs 20 °C without and
80 °C with flank switches but no chaos over 0.1 s (the reference at rtol 1e-8..1e-12
and three methods agrees to < 0.4 nm there). Everything else comes from the built-in
``pair`` gearbox.
"""

import functools
import math
import time

import numpy as np
import pytest
from reference_pair import PairReference, sample

from rattle_sweep import solve
from rattle_sweep.excitation import build_series
from rattle_sweep.gearbox import deep_merge, read_gearbox_table
from rattle_sweep.kernels import newmark
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.status import NAME_OF_CODE

PINNED_EXCITATION = {"kind": "orders", "idle_rpm": 800.0, "orders": [1, 2, 4, 6, 8],
                     "accel_rad_s2": [7.2, 48.0, 14.4, 6.0, 3.0]}
# W5 as MODEL.md §10's table, before the v3 calibration of its journal and inertia.
PINNED_WHEEL = {"journals": {"W5": {"radius_mm": 20.0, "length_mm": 14.0}},
                "bodies": {"W5": {"inertia_kg_m2": 1.9e-4}}}
DT, BLOCK = 1e-6, 20
WINDOW_S = 0.1
SMOOTH_TOL = 1e-6  # × C_b, where no flank has switched
SWITCH_TOL = 2e-4  # × C_b, over a window with flank switches
STATIC_TOL = 1e-9  # × C_b


def pair_case(temperature_c):
    table, _ = read_gearbox_table("pair")
    table = deep_merge(table, {"excitation": dict(PINNED_EXCITATION), **PINNED_WHEEL})
    return resolve_case(table, temperature_c=temperature_c)


def reference_of(case, **scales):
    return PairReference.from_case(case, build_series(case.gearbox.excitation), **scales)


def run_kernel(p, x0, n_steps):
    out = solve.allocate(p, n_steps // BLOCK)
    code = newmark.integrate(p, x0, solve.step_settings(Solver(), DT, n_steps, 0, BLOCK), out)
    assert NAME_OF_CODE[code] == "ok", (NAME_OF_CODE[code], out.info)
    return out.wheel[:, 0, :]


def reference_h_drive(ref, e0, n_steps):
    """Block means of the reference's ``h_drive`` and its flank-switch times."""
    segments = ref.simulate(e0, n_steps * DT)
    times = np.arange(1, n_steps + 1) * DT
    h = 0.5 * ref.backlash + sample(segments, times)
    return h.reshape(-1, BLOCK).mean(axis=1), [s[1] for s in segments[:-1]]


@functools.cache
def comparison(temperature_c):
    case = pair_case(temperature_c)
    p = pack(case)
    x0, ok = solve.static_state(p)
    assert ok
    n_steps = int(round(WINDOW_S / DT))
    start = time.perf_counter()
    wheel = run_kernel(p, x0, n_steps)
    ref = reference_of(case)
    h_ref, switches = reference_h_drive(ref, x0[0] * ref.scale, n_steps)
    return dict(case=case, p=p, x0=x0, ref=ref, wheel=wheel, h_ref=h_ref,
                switches=switches, wall=time.perf_counter() - start)


def test_reference_geometry_and_line_integrals_agree_with_the_project():
    """Same §3 geometry; direct Gauss integration equals the project's line integrals."""
    case = pair_case(20.0)
    g = case.gearbox.meshes[0].geometry
    ref = reference_of(case)
    for mine, theirs in ((ref.r_bp, g.base_radius_driver), (ref.r_bw, g.base_radius_driven),
                         (ref.p_bt, g.base_pitch), (ref.xi_s, g.xi_start),
                         (ref.xi_e, g.xi_end), (ref.xi_pitch, g.xi_pitch),
                         (ref.psi_c - ref.lead, g.coast_phase - g.lead)):
        assert mine == pytest.approx(theirs, rel=1e-13, abs=1e-15)
    # At kinematic speeds u_s changes sign at the pitch point, so the tabulated
    # moments (MODEL.md §3) must reproduce the point formulas exactly.
    om_p = 83.0
    om_w = ref.kappa * om_p
    h, hdot, eta = 17e-6, -2e-3, ref.eta
    offsets = np.linspace(0.0, ref.p_bt, 37, endpoint=False)
    cols = g.line_integrals(offsets)
    for off, c in zip(offsets, cols, strict=True):
        load, torque = ref.flank(off, h, hdot, om_p, om_w)
        w_tab = (2 * eta / h * (om_p * c[1] + om_w * c[2])
                 + 3 * math.sqrt(2) * math.pi * eta * -hdot * c[3] / h**1.5)
        t_tab = -math.pi / math.sqrt(2) * eta / math.sqrt(h) * (
            (om_w * c[5] - om_p * c[4]) + (om_p * c[7] - om_w * c[8]))
        assert load == pytest.approx(w_tab, rel=1e-12)
        assert torque == pytest.approx(t_tab, rel=1e-12)


@pytest.mark.parametrize("temperature_c", [20.0, 80.0])
def test_static_state_matches_reference(temperature_c):
    case = pair_case(temperature_c)
    p = pack(case)
    x0, ok = solve.static_state(p)
    ref = reference_of(case)
    assert ok
    e_ref = ref.static_e()
    assert abs(x0[0] * ref.scale - e_ref) <= STATIC_TOL * ref.backlash, (x0[0] * ref.scale, e_ref)


@pytest.mark.parametrize("temperature_c, expect_switches", [(20.0, False), (80.0, True)])
def test_h_drive_matches_scipy_reference(temperature_c, expect_switches):
    r = comparison(temperature_c)
    cb = r["ref"].backlash
    h_k = r["wheel"][:, 0]
    dev = np.abs(h_k - r["h_ref"])
    switches = r["switches"]
    # The regime this test claims to cover.
    assert bool(switches) == expect_switches, switches
    # Rigid shafts: the two films always add up to the backlash (MODEL.md §4).
    assert np.max(np.abs(h_k + r["wheel"][:, 1] - cb)) <= 1e-9 * cb
    # Before any flank switch: the smooth tier.
    first = switches[0] if switches else math.inf
    smooth = (np.arange(1, dev.size + 1) * BLOCK * DT) < first
    worst = dev[smooth].max()
    assert worst <= SMOOTH_TOL * cb, (
        f"{temperature_c} °C: h_drive off by {worst * 1e9:.4g} nm = {worst / cb:.3g} C_b "
        f"before the first flank switch (t < {first:.4g} s); tolerance {SMOOTH_TOL:g} C_b")
    # The whole window, flank switches included.
    tol = SWITCH_TOL if switches else SMOOTH_TOL
    k = int(np.argmax(dev))
    assert dev[k] <= tol * cb, (
        f"{temperature_c} °C: h_drive off by {dev[k] * 1e9:.4g} nm = {dev[k] / cb:.3g} C_b at "
        f"t = {(k + 1) * BLOCK * DT:.4g} s (switches at {switches}); tolerance {tol:g} C_b")
    # Non-trivial motion: the film moves by far more than the tolerance.
    assert np.ptp(r["h_ref"]) > 1e-2 * cb


@pytest.mark.parametrize("scale", [{"squeeze_scale": 2.0}, {"petrov_scale": 2.0},
                                   {"friction_scale": 2.0}, {"squeeze_scale": 1.05}])
def test_comparison_detects_a_wrong_term(scale):
    """A reference with one term off must fail the 20 °C comparison, by a wide margin."""
    r = comparison(20.0)
    n_steps = 20_000  # the first 0.02 s of the same kernel run
    ref = reference_of(r["case"], **scale)
    h_bad, _ = reference_h_drive(ref, r["x0"][0] * ref.scale, n_steps)
    dev = np.abs(r["wheel"][: n_steps // BLOCK, 0] - h_bad).max()
    assert dev > 10 * SMOOTH_TOL * ref.backlash, (scale, dev)
