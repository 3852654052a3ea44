"""The lateral model, bearings, reverse mesh and linearised modes (MODEL.md §6, §8)."""

import copy
import math
import tomllib

import numpy as np
import pytest

from rattle_sweep.gearbox import builtin_text
from rattle_sweep.kernels import newmark
from rattle_sweep.kernels.bearings import bearing_force
from rattle_sweep.kernels.layout import OK
from rattle_sweep.model import Solver, kinematic_ratios, loa_vectors, pack, resolve_case
from rattle_sweep.modes import matrices, natural_modes
from rattle_sweep.solve import allocate, evaluate, static_state, step_settings

TRANSAXLE = tomllib.loads(builtin_text("transaxle"))
QUIET = {"excitation": {"accel_rad_s2": [0.0] * 5}}


def subset(wheels, lateral=True, bearing_scale=1.0):
    """The transaxle reduced to some wheels (and their meshes, journals)."""
    t = copy.deepcopy(TRANSAXLE)
    t.pop("casing", None)  # the full transaxle's assumed casing: not a subset's
    keep = set(wheels) | {"input"}
    t["bodies"] = {k: v for k, v in t["bodies"].items() if k in keep}
    t["meshes"] = {k: v for k, v in t["meshes"].items() if v["driven"] in keep}
    t["journals"] = {k: v for k, v in t["journals"].items() if k in keep}
    shafts = {t["bodies"][w]["shaft"] for w in wheels}
    t["shafts"] = {k: v for k, v in t["shafts"].items() if k in shafts}
    t["bearings"] = {k: v for k, v in t["bearings"].items() if v["shaft"] in shafts}
    for b in t["bearings"].values():
        # K = n l^(8/9): the stiffness of rollers bearing_scale times longer, made of
        # ten times the rollers beyond 20x (a roller stays below the 500 mm bound).
        rollers = 10 if bearing_scale > 20 else 1
        b["rollers"] = int(b["rollers"]) * rollers
        b["roller_length_mm"] *= bearing_scale / rollers ** (9 / 8)
    if not lateral:
        for s in t["shafts"].values():
            s["kind"] = "fixed"
            s.pop("mass_kg", None)
        t["bearings"] = {}
    return t


def run_steps(case, n_steps, block=20, x0=None):
    p = pack(case)
    if x0 is None:
        x0, ok = static_state(p)
        assert ok
    out = allocate(p, n_steps // block)
    code = newmark.integrate(p, x0, step_settings(Solver(), 2e-6, n_steps, 0, block), out)
    assert code == OK
    return out.wheel, out.shaft


# ---------------------------------------------------------------- superposition
def test_uncoupled_meshes_superpose_exactly():
    """Two meshes on rigid shafts share nothing: each wheel behaves as if alone."""
    alone = [resolve_case(subset([w], lateral=False), temperature_c=60.0) for w in ("W5", "W6")]
    states = [static_state(pack(c))[0] for c in alone]
    both = resolve_case(subset(["W5", "W6"], lateral=False), temperature_c=60.0)
    # The joint Newton solve agrees with the separate ones to its tolerance, not to the
    # bit; the time loop must then superpose exactly from the same initial state.
    x_both, ok = static_state(pack(both))
    assert ok and np.allclose(x_both, np.concatenate(states), rtol=1e-9, atol=0)
    w_both, _ = run_steps(both, 40_000, x0=np.concatenate(states))
    for k, case in enumerate(alone):
        w_alone, _ = run_steps(case, 40_000, x0=states[k])
        np.testing.assert_array_equal(w_both[:, k, :], w_alone[:, 0, :])


# ------------------------------------------------------------- action-reaction
@pytest.mark.parametrize("temperature_c", [24.2, 80.0])
def test_film_force_acts_on_both_shafts_with_opposite_signs(temperature_c):
    """Reverse mesh W1 (S1) -> WR (S2): its film force on S2 appears reversed on S1."""
    case = resolve_case(subset(["W1", "WR"]), temperature_c=temperature_c)
    p = pack(case)
    x0, ok = static_state(p)
    assert ok
    x = x0.copy()
    x[2:] = 0.0  # shafts centred: no bearing force, only the films act
    acc, h, loads = evaluate(p, x)
    frames = {s.name: s.frame for s in case.gearbox.shafts}
    force = {}
    for m in case.gearbox.meshes:
        k = [mm.name for mm in case.gearbox.meshes].index(m.name)
        cb = math.cos(m.geometry.base_helix_angle)
        force[m.name] = cb * (loads[k, 0] * p.n_drive[k] + loads[k, 1] * p.n_coast[k])
    mass = {s.name: s.mass for s in case.gearbox.shafts}
    on_s2 = mass["S2"] * acc[4:6]  # local frame of S2
    on_s1 = mass["S1"] * acc[2:4]
    np.testing.assert_allclose(on_s2, frames["S2"] @ force["R"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(on_s1, frames["S1"] @ (force["1st"] - force["R"]), rtol=1e-12,
                               atol=1e-12)
    assert np.linalg.norm(force["R"]) > 0


@pytest.mark.parametrize("mesh_name", ["5th", "R"])
def test_loa_directions_drive_the_wheel_in_its_sense(mesh_name):
    """The drive-flank force turns the driven wheel its own way, with lever r_bw."""
    case = resolve_case("transaxle")
    gb = case.gearbox
    mesh = next(m for m in gb.meshes if m.name == mesh_name)
    _, sense = kinematic_ratios(gb)
    n_d, n_c = loa_vectors(gb, mesh, sense)
    g = mesh.geometry
    e_c = gb.wheel_shaft_centre(mesh.driven) - gb.wheel_shaft_centre(mesh.driver)
    e_c /= np.linalg.norm(e_c)
    arm = -g.pitch_radius_driven * e_c  # pitch point seen from the driven wheel's centre
    torque = lambda f: arm[0] * f[1] - arm[1] * f[0]  # noqa: E731
    assert sense[mesh.driven] == -sense[mesh.driver]
    assert torque(n_d) == pytest.approx(sense[mesh.driven] * g.base_radius_driven, rel=1e-12)
    assert torque(n_c) == pytest.approx(-sense[mesh.driven] * g.base_radius_driven, rel=1e-12)
    # Both push the wheel away from its driver by sin(alpha_t).
    assert n_d @ e_c == pytest.approx(math.sin(g.transverse_pressure_angle), rel=1e-12)
    assert n_c @ e_c == pytest.approx(math.sin(g.transverse_pressure_angle), rel=1e-12)


# ------------------------------------------------------------------ bearing law
def test_bearing_law_against_hand_computed_harris_value():
    case = resolve_case("transaxle")
    bearing = next(b for b in case.gearbox.bearings if b.name == "a")
    k_mm = 8932.6 * 14.0 ** (8.0 / 9.0) * 17 * math.cos(math.radians(15.0))  # N/mm^1.11
    k_si = k_mm * 1000.0**1.11
    assert 0.2453 * 7.86e4 / 2**1.11 == pytest.approx(8932.6, abs=0.05)
    assert 1000.0**1.11 == pytest.approx(2137.96, rel=1e-6)
    assert bearing.stiffness_mm == pytest.approx(k_mm, rel=1e-5)
    assert bearing.stiffness == pytest.approx(k_si, rel=1e-5)
    d = 2e-6
    # In mm: 2e-3 mm gives K (2e-3)^1.11 N, the same as SI. 1e-5: the code keeps the
    # unrounded constant 0.2453 * 7.86e4 / 2^1.11 = 8932.58.
    assert bearing_force(d, bearing.stiffness, 0.0) == pytest.approx(k_mm * (2e-3) ** 1.11,
                                                                    rel=1e-5)
    assert bearing_force(-d, bearing.stiffness, 0.0) == pytest.approx(-k_si * d**1.11, rel=1e-5)
    assert bearing_force(d, bearing.stiffness, 1e-6) == pytest.approx(k_si * (1e-6) ** 1.11,
                                                                     rel=1e-5)
    assert bearing_force(0.5e-6, bearing.stiffness, 1e-6) == 0.0


def test_stiff_bearings_converge_to_rigid_shafts():
    wheels = ["W1", "W4", "WR"]
    rigid, _ = run_steps(resolve_case(subset(wheels, lateral=False), temperature_c=30.0), 60_000)
    diffs = []
    for scale in (1.0, 10.0, 100.0):  # K grows as scale^(8/9)
        case = resolve_case(subset(wheels, bearing_scale=scale), temperature_c=30.0)
        lateral, _ = run_steps(case, 60_000)
        diffs.append(np.max(np.abs(lateral[:, :, 0] - rigid[:, :, 0])))
    assert diffs[0] > diffs[1] > diffs[2]
    assert diffs[2] < 0.1 * diffs[0]


# ----------------------------------------------------------- linearised modes
def test_single_wheel_frequency_is_sqrt_k_over_i():
    """Pair: k from the drag balance k = r_bw cos β_b T_drag / h, then sqrt(k/I)."""
    case = resolve_case("pair", temperature_c=39.4, gearbox_overrides=QUIET)
    p = pack(case)
    x0, _ = static_state(p)
    _, h, _ = evaluate(p, x0)
    g = case.gearbox.meshes[0].geometry
    j = case.gearbox.journals["W5"]
    omega_w = case.idle_rpm * 2 * math.pi / 60 * g.base_radius_driver / g.base_radius_driven
    t_drag = math.pi * case.viscosity_pa_s * omega_w * j.radius**3 * j.length / j.clearance
    k = g.base_radius_driven * math.cos(g.base_helix_angle) * t_drag / h[0, 0]
    expected = math.sqrt(k / case.gearbox.wheels[0].inertia) / (2 * math.pi)
    (mode,) = natural_modes(case)
    # 3 %: the static state balances the t = 0 mesh phase (2.3 % off the cycle
    # average the modes use) and the friction torque (0.4 % of the drag).
    assert mode.frequency_hz == pytest.approx(expected, rel=0.03)
    assert 20.0 < mode.frequency_hz < 1000.0


def test_eigenproblem_matches_finite_difference_linearisation():
    """K from the formulas vs -d(M acc)/dx of the kernel, averaged over the mesh cycles."""
    case = resolve_case("transaxle", temperature_c=39.4, gearbox_overrides=QUIET)
    p = pack(case)
    x0, _ = static_state(p)
    mass, stiff, _ = matrices(case, p, x0)
    n = x0.size
    masses = np.diag(mass)
    revolution = 60.0 / case.idle_rpm
    times = np.arange(8 * 48) * (8 * revolution / (8 * 48))  # every mesh: whole cycles
    k_fd = np.zeros((n, n))
    for t in times:
        for j in range(n):
            step = 1e-9 if j < 7 else 1e-12
            xp, xm = x0.copy(), x0.copy()
            xp[j] += step
            xm[j] -= step
            k_fd[:, j] -= masses * (evaluate(p, xp, t)[0] - evaluate(p, xm, t)[0]) / (2 * step)
    k_fd /= times.size
    m_inv_half = np.diag(1 / np.sqrt(masses))

    def freqs(k):
        sym = m_inv_half @ k @ m_inv_half
        return np.sqrt(np.abs(np.linalg.eigvals(sym).real)) / (2 * math.pi)

    # 0.5 %: the FD also sees the friction torque's film dependence (~0.2 %).
    np.testing.assert_allclose(np.sort(freqs(k_fd)), np.sort(freqs(stiff)), rtol=5e-3)
