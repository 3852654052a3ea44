"""Flywheel -> clutch damper -> input shaft (MODEL.md §2 v3) against independent references.

* a linear damper and an input shaft without meshes, driven harmonically, against
  the closed-form transmissibility ``k / (k − I ω² + i c ω)``;
* the damper's hysteresis loop: its area against ``2 T_h θ_pp`` (a Coulomb loop)
  and against the work the flywheel puts in (energy balance);
* the static wind-up angle against the gearbox's mean drag / ``k_1``;
* a very stiff damper converges to the prescribed input shaft.
"""

import math

import numpy as np
import pytest

from rattle_sweep.errors import InputError
from rattle_sweep.kernels import layout as L
from rattle_sweep.kernels import newmark
from rattle_sweep.kernels.driveline import damper_torque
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
    assert damper_torque(0.03, 0.0, dl) == pytest.approx(0.3)
    assert damper_torque(0.05, 0.0, dl) == pytest.approx(0.5)
    assert damper_torque(0.05 + 1e-12, 0.0, dl) == pytest.approx(0.5, rel=1e-9)
    assert damper_torque(-0.07, 0.0, dl) == pytest.approx(-(0.5 + 300.0 * 0.02))
    assert damper_torque(0.01, 1.0, dl) == pytest.approx(0.1 + 0.2 * math.tanh(100.0))
    assert damper_torque(0.06, -1.0, dl) == pytest.approx(0.5 + 3.0 - 3.0 * math.tanh(100.0))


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
