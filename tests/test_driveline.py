"""Flywheel -> clutch damper -> input shaft (MODEL.md §2 v3) against independent references.

* a linear damper and an input shaft without meshes, driven harmonically, against
  the closed-form transmissibility ``k / (k − I ω² + i c ω)``;
* the damper's hysteresis loop: its area against ``2 T_h θ_pp`` (a Coulomb loop)
  and against the work the flywheel puts in (energy balance);
* the static wind-up angle against the gearbox's mean drag / ``k_1``;
* a very stiff damper converges to the prescribed input shaft;
* the two-stage damper's friction jump, located inside the step, against SciPy's
  DOP853 with event location on the same equations (second order, as without a
  jump; taken at step ends it is first order and ~1000x off).
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rattle_sweep.errors import InputError
from rattle_sweep.kernels import layout as L
from rattle_sweep.kernels import newmark
from rattle_sweep.kernels.driveline import damper_torque, main_stage
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.simulation import simulate
from rattle_sweep.solve import allocate, evaluate, static_state, step_settings

DAMPER = {"kind": "damper"}
I_IN = 4e-3
PER_DEG = 180.0 / math.pi


def _bare_input(k_n_m_rad, hyst_n_m, c_in, omega, accel, mean_speed=83.78):
    """Params of an input shaft on its damper with no mesh, wheel or shaft (input DOF 0)."""
    p = pack(resolve_case("pair", gearbox_overrides={"driveline": DAMPER}))
    z, zi = np.zeros(0), np.zeros(0, np.int64)
    dl = p.driveline.copy()
    dl[[L.D_INERTIA, L.D_K1, L.D_K2, L.D_HYST1, L.D_HYST2, L.D_C_IN, L.D_T0_IN]] = (
        I_IN, k_n_m_rad, k_n_m_rad, hyst_n_m, hyst_n_m, c_in, 0.0)
    return p._replace(
        inertia=z, kin_ratio=z, petrov=z, extra_t0=z, extra_c1=z, driver=zi, driven=zi,
        r_bp=z, r_bw=z, cos_bb=z, half_backlash=z, base_pitch=z, phase=z, coast_shift=z,
        table=np.zeros((0,) + p.table.shape[1:]), n_drive=np.zeros((0, 2)),
        n_coast=np.zeros((0, 2)), driver_dof=zi, driven_dof=zi, r_eq_pitch=z, mass=z,
        frame=np.zeros((0, 2, 2)), bearing_dof=zi, bearing_k=z, bearing_gap=z, bearing_c=z,
        mean_speed=mean_speed, exc_omega=np.array([omega]), exc_accel=np.array([accel]),
        exc_phase=np.zeros(1), exc_offset=0.0, input_dof=0, driveline=dl, input_slot=0,
        input_on=1.0)


def _run_bare(p, t_end_s, dt=2e-6, block=10):
    n_steps = int(round(t_end_s / dt / block)) * block
    out = allocate(p, n_steps // block)
    # Static wind-up against c_in Ω: k θ = c_in Ω (θ = −q_in).
    dl = p.driveline
    x0 = np.array([-dl[L.D_C_IN] * p.mean_speed / dl[L.D_K1]])
    code = newmark.integrate(p, x0, step_settings(Solver(), dt, n_steps, 0, block), out)
    assert code == L.OK
    t = (np.arange(n_steps // block) + 0.5) * dt * block  # block centres
    return t, out.driveline


def _harmonic(t, y, omega, periods):
    """Complex amplitude of ``y`` at ``omega`` over the last whole ``periods``."""
    n = int(round(periods * 2 * math.pi / omega / (t[1] - t[0])))
    tt, yy = t[-n:], y[-n:]
    return 2.0 * np.mean(yy * np.exp(-1j * omega * tt))


@pytest.mark.parametrize("freq_hz", [5.0, 13.0, 40.0])
def test_linear_damper_transmissibility_matches_closed_form(freq_hz):
    k = 0.5 * PER_DEG  # 0.5 N m/deg: the pre-damper, resonance 13.5 Hz with I_in
    c = 0.2  # heavy enough for the start transient to die in 1 s (ζ = 0.3)
    omega, accel = 2 * math.pi * freq_hz, 50.0
    p = _bare_input(k, 0.0, c, omega, accel)
    t, ch = _run_bare(p, 1.6)
    # Flywheel acceleration: accel sin(ω t), complex amplitude −i·accel.
    got = _harmonic(t, ch[:, L.DL_INPUT_ACCEL], omega, periods=int(freq_hz * 0.4))
    expected = -1j * accel * k / (k - I_IN * omega**2 + 1j * c * omega)
    assert abs(got / expected - 1.0) < 1e-3, (got, expected)  # seen: 3e-5 to 2.5e-4


def test_hysteresis_loop_area_and_energy_balance():
    th = 0.2
    omega, accel = 2 * math.pi * 40.0, 100.0  # above the resonance: θ ≈ −φ_f
    p = _bare_input(0.5 * PER_DEG, th, 0.0, omega, accel)
    t, ch = _run_bare(p, 1.0)
    n = int(round(10 * 2 * math.pi / omega / (t[1] - t[0])))  # the last 10 periods
    theta, torque = ch[-n:, L.DL_ANGLE], ch[-n:, L.DL_TORQUE]
    loop = float(np.sum(0.5 * (torque[1:] + torque[:-1]) * np.diff(theta)))  # ∮ T_d dθ
    pp = np.ptp(theta[-int(n / 10):])
    coulomb = 10 * 2.0 * th * pp  # 2 T_h θ_pp per period
    assert abs(loop / coulomb - 1.0) < 0.02, (loop, coulomb)
    # The flywheel's work ∮ T_d φ̇_f dt equals what the friction dissipated
    # (the spring is conservative, the input's kinetic energy periodic).
    speed_f = p.mean_speed - accel / omega * np.cos(omega * t[-n:])
    work = float(np.sum(torque * speed_f) * (t[1] - t[0]))
    work_mean = float(np.sum(torque) * (t[1] - t[0])) * p.mean_speed  # ∮ T_d Ω dt
    assert abs((work - work_mean) / loop - 1.0) < 5e-3, (work - work_mean, loop)


def test_damper_torque_is_continuous_piecewise_linear_with_stage_friction():
    dl = np.array([I_IN, 10.0, 0.05, 300.0, 0.2, 3.0, 0.0, 0.0, 0.01])

    def torque(theta, rate):
        return damper_torque(theta, rate, dl, main_stage(theta, dl[L.D_THETA1]))

    assert torque(0.03, 0.0) == pytest.approx(0.3)
    assert torque(0.05, 0.0) == pytest.approx(0.5)
    assert torque(0.05 + 1e-12, 0.0) == pytest.approx(0.5, rel=1e-9)
    assert torque(-0.07, 0.0) == pytest.approx(-(0.5 + 300.0 * 0.02))
    assert torque(0.01, 1.0) == pytest.approx(0.1 + 0.2 * math.tanh(100.0))
    assert torque(0.06, -1.0) == pytest.approx(0.5 + 3.0 - 3.0 * math.tanh(100.0))


def test_a_held_stage_extends_its_own_spring_and_friction():
    """Held through a step, each stage continues its own law past θ_1 (continuous there)."""
    dl = np.array([I_IN, 10.0, 0.05, 300.0, 0.2, 3.0, 0.0, 0.0, 0.01])
    assert damper_torque(0.06, 0.0, dl, 0.0) == pytest.approx(0.6)  # k_1 θ, pre-damper
    assert damper_torque(0.04, 0.0, dl, 1.0) == pytest.approx(0.5 - 300.0 * 0.01)
    assert damper_torque(0.05, 0.0, dl, 0.0) == pytest.approx(damper_torque(0.05, 0.0, dl, 1.0))
    assert damper_torque(0.01, 1.0, dl, 1.0) - damper_torque(0.01, 1.0, dl, 0.0) != 0.0


# The two-stage damper on the bare input shaft: static wind-up 0.168°, a 40 Hz flywheel
# swing of ±0.02° around it, so the wind-up crosses θ_1 = 0.2° into the main stage
# (friction 0.2 -> 3 N m, stiffness x30) and back four times in 50 ms. ω_ε = 0.1 rad/s
# keeps the reference non-stiff for an explicit integrator.
STAGES = dict(k1=0.5 * PER_DEG, k2=15.0 * PER_DEG, theta1=math.radians(0.2), hyst1=0.2,
              hyst2=3.0, c_in=1e-3, omega_eps=0.1, freq_hz=40.0, accel=100.0)


def _two_stage_input():
    s = STAGES
    p = _bare_input(s["k1"], s["hyst1"], s["c_in"], 2 * math.pi * s["freq_hz"], s["accel"])
    dl = p.driveline.copy()
    dl[[L.D_K2, L.D_THETA1, L.D_HYST2, L.D_OMEGA_EPS]] = (s["k2"], s["theta1"], s["hyst2"],
                                                          s["omega_eps"])
    return p._replace(driveline=dl)


def _two_stage_kernel(p, dt, t_end_s, locate):
    """Wind-up θ [rad] at every step end (block = 1) and the times [s]."""
    n = int(round(t_end_s / dt))
    out = allocate(p, n)
    x0 = np.array([-STAGES["c_in"] * p.mean_speed / STAGES["k1"]])
    settings = step_settings(Solver(tolerance=1e-10), dt, n, 0, 1)._replace(
        locate_stages=locate)
    assert newmark.integrate(p, x0, settings, out) == L.OK
    return (np.arange(n) + 1) * dt, out.driveline[:, L.DL_ANGLE]


def _two_stage_reference(p, t_eval):
    """θ(t_eval) from DOP853 (rtol 1e-12) with the stage switched at located crossings."""
    s = STAGES
    omega = 2 * math.pi * s["freq_hz"]

    def rhs(t, y, stage):
        th, th_dot = -y[0], -y[1]
        if stage == 0:
            spring, hyst = s["k1"] * th, s["hyst1"]
        else:
            spring = math.copysign(s["k1"] * s["theta1"] + s["k2"] * (abs(th) - s["theta1"]),
                                   th)
            hyst = s["hyst2"]
        torque = spring + hyst * math.tanh(th_dot / s["omega_eps"])
        w_f = p.mean_speed - s["accel"] / omega * math.cos(omega * t)
        return [y[1], (torque - s["c_in"] * (w_f + y[1])) / I_IN - s["accel"] * math.sin(omega * t)]

    y = [-s["c_in"] * p.mean_speed / s["k1"], 0.0]
    t, stage, crossings, out = 0.0, 0, 0, []
    while True:
        def leave(t, y, stage):
            return abs(y[0]) - s["theta1"]
        leave.terminal = True
        leave.direction = -1.0 if stage == 1 else 1.0  # out of the stage it is in
        sol = solve_ivp(rhs, (t, t_eval[-1]), y, method="DOP853", rtol=1e-12, atol=1e-15,
                        args=(stage,), events=leave, dense_output=True)
        here = t_eval[(t_eval > t) & (t_eval <= sol.t[-1])]
        out.append(-sol.sol(here)[0] if here.size else here)
        if sol.status != 1:
            return np.concatenate(out), crossings
        t, y, stage, crossings = sol.t[-1], sol.y[:, -1], 1 - stage, crossings + 1


def test_damper_stage_changes_located_inside_the_step_match_scipy_to_second_order():
    p = _two_stage_input()
    t2, located2 = _two_stage_kernel(p, 2e-6, 0.05, True)
    t1, located1 = _two_stage_kernel(p, 1e-6, 0.05, True)
    _, step_end2 = _two_stage_kernel(p, 2e-6, 0.05, False)
    ref, crossings = _two_stage_reference(p, t2)
    assert crossings >= 4
    err2 = np.max(np.abs(located2 - ref))
    err1 = np.max(np.abs(located1[1::2] - ref))
    err_end = np.max(np.abs(step_end2 - ref))
    # Seen: 4.6e-10 and 1.2e-10 rad (ratio 3.8), step ends 8.4e-7 rad (1800x): the
    # wind-up's swing is 3.5e-4 rad, so 1e-9 rad is 3e-6 of it.
    assert err2 < 1e-9, err2
    assert err2 / err1 > 3.0, (err2, err1)  # second order (4 for a smooth problem)
    assert err_end > 100.0 * err2, (err_end, err2)  # the jump at step ends: first order


def test_static_wind_up_is_mean_drag_over_k1():
    case = resolve_case("transaxle", temperature_c=39.4, gearbox_overrides={"driveline": DAMPER})
    p = pack(case)
    x0, ok = static_state(p)
    assert ok
    theta = -x0[p.input_dof]
    # Reference: the prescribed input's static state, its meshes' reaction on the
    # input shaft, plus c_in Ω: the mean drag of the whole gearbox at the input.
    ref = resolve_case("transaxle", temperature_c=39.4)
    pr = pack(ref)
    xr, ok_r = static_state(pr)
    assert ok_r
    _, _, loads = evaluate(pr, xr)
    inp = pr.driver < 0
    drag = float(np.sum(pr.r_bp[inp] * pr.cos_bb[inp] * (loads[inp, 0] - loads[inp, 1])))
    w0 = p.mean_speed - float(np.sum(p.exc_accel / p.exc_omega * np.cos(p.exc_phase)))
    drag += p.driveline[L.D_C_IN] * w0
    k1 = 0.5 * PER_DEG
    assert drag > 0.0 and theta < math.radians(4.0)  # on the pre-damper stage
    # Tolerance: the pinions turn by θ against the flywheel, which shifts the mesh
    # phase and with it the tabulated line integrals (the friction ripple) a little.
    assert theta == pytest.approx(drag / k1, rel=5e-3)


def _pair_metrics(overrides):
    solver = Solver(duration_s=0.15)
    res = simulate(resolve_case("pair", temperature_c=20.0, solver=solver,
                                gearbox_overrides=overrides), timeseries=False)
    return res.metrics.iloc[0]


def test_a_very_stiff_damper_converges_to_the_prescribed_input():
    ref = _pair_metrics({})
    errors = []
    for k_deg in (50.0, 5000.0):
        m = _pair_metrics({"driveline": {**DAMPER, "pre_damper_stiffness_n_m_deg": k_deg,
                                         "main_stiffness_n_m_deg": k_deg,
                                         "pre_damper_hysteresis_n_m": 0.05,
                                         "main_hysteresis_n_m": 0.05}})
        errors.append(max(abs(m.h_drive_mean_um / ref.h_drive_mean_um - 1.0),
                          abs(m.accel_rms_rad_s2 / ref.accel_rms_rad_s2 - 1.0),
                          abs(m.rr_max / ref.rr_max - 1.0)))
    assert errors[1] < 0.2 * errors[0], errors
    assert errors[1] < 0.01, errors


def test_prescribed_kind_rejects_damper_keys_and_bad_values_name_the_field():
    with pytest.raises(InputError, match="driveline.pre_damper_stiffness_n_m_deg.*kind"):
        resolve_case("pair", gearbox_overrides={"driveline": {
            "pre_damper_stiffness_n_m_deg": 1.0}})
    with pytest.raises(InputError, match=r"driveline.input_inertia_kg_m2.*\[1e-05, 1\]"):
        resolve_case("pair", gearbox_overrides={"driveline": {**DAMPER,
                                                              "input_inertia_kg_m2": -1.0}})
    with pytest.raises(InputError, match="driveline.kind"):
        resolve_case("pair", gearbox_overrides={"driveline": {"kind": "flywheel"}})


def test_an_explicit_input_kind_is_the_same_case_as_none():
    a = resolve_case("pair")
    b = resolve_case("pair", gearbox_overrides={"driveline": {"kind": "input"}})
    c = resolve_case("pair", gearbox_overrides={"driveline": DAMPER})
    assert a.case_id == b.case_id != c.case_id
    assert pack(b).input_dof == -1 and pack(c).input_dof == 2 * 0 + 1


def test_cli_run_accepts_a_transaxle_with_a_damper_and_writes_casing_channels(tmp_path):
    import pandas as pd
    from typer.testing import CliRunner

    from rattle_sweep.cli import app
    from rattle_sweep.gearbox import builtin_text

    path = tmp_path / "transaxle-damper.toml"
    path.write_text(builtin_text("transaxle").replace('name = "transaxle"',
                                                      'name = "transaxle-damper"')
                    + '\n[driveline]\nkind = "damper"\npre_damper_stiffness_n_m_deg = 0.8\n')
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["run", "--gearbox", str(path), "--duration-s", "0.1",
                                      "--out", str(out)])
    assert result.exit_code == 0, result.output
    channels = set(pd.read_parquet(out / "spectra").channel)
    assert {"casing.in_bearing.accel", "casing.s2_bearing.accel", "input.accel"} <= channels
    ts = pd.read_parquet(out / "timeseries")
    sensor = ts[ts.wheel == "casing.in_bearing"]
    assert len(sensor) > 0 and np.all(np.isfinite(sensor.accel_m_s2))
    bad = tmp_path / "bad.toml"
    bad.write_text(path.read_text().replace("= 0.8", "= -0.8"))
    result = CliRunner().invoke(app, ["run", "--gearbox", str(bad), "--duration-s", "0.1",
                                      "--out", str(tmp_path / "o2")])
    assert result.exit_code == 2 and "driveline.pre_damper_stiffness_n_m_deg" in result.output


def test_the_rattling_damper_pair_converges_in_dt_across_its_stage_changes():
    """Issue 21 item 7: RR max within 2 % across dt 2 -> 1 -> 0.5 -> 0.25 µs.

    The pair at 80 °C (W5 rattles, RR ~5.6) with its pre-damper travel cut to 0.4°:
    the wind-up (0.13-0.39° mean, 0.7-0.8° swing) crosses θ_1 on every firing, and
    the main stage's friction holds it there for long creeps. With the crossings taken
    at step ends the same runs gave RR 5.48 / 9.09 / 5.36 / 5.78 (70 % spread,
    docs/convergence-driveline.md); located, 5.66 / 5.62 / 5.59 / 5.58 (1.4 %).
    """
    rr = []
    for dt_us in (2.0, 1.0, 0.5, 0.25):
        case = resolve_case("pair", temperature_c=80.0,
                            solver=Solver(dt_us=dt_us, settle_s=0.6, duration_s=0.9),
                            gearbox_overrides={"driveline": {**DAMPER,
                                                             "pre_damper_angle_deg": 0.4}})
        res = simulate(case, timeseries=False)
        assert res.cases.iloc[0]["status"] == "ok"
        rr.append(float(res.metrics.iloc[0]["rr_max"]))
    assert max(rr) / min(rr) - 1.0 <= 0.02, rr
