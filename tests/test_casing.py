"""The casing response (MODEL.md §12) against independent references.

* one mode driven by a harmonic force: the closed-form steady state;
* one mode driven by a pulse: SciPy's integrator on the modal equation;
* a measured FRF (CSV) equal to the modal casing gives the same spectra;
* zero (or constant) bearing force gives zero acceleration;
* the built-in transaxle's casing channels in ``spectra`` and ``timeseries``.
"""

import math

import numpy as np
import pandas as pd
import pytest

from rattle_sweep.casing import (
    DIRECTIONS,
    Casing,
    bearing_loads,
    check_casing_table,
    sensor_accelerations,
)
from rattle_sweep.errors import InputError
from rattle_sweep.gearbox import read_gearbox_table
from rattle_sweep.metrics import spectra
from rattle_sweep.model import Solver, resolve_case
from rattle_sweep.solve import run

BEARINGS = ("a", "b")
DT = 20e-6  # the stored sampling interval


def _one_mode(f_r=1500.0, zeta=0.02, psi_load=0.7, psi_sensor=1.3):
    psi = np.zeros((1, 3, 2))
    psi[0, 0, 0] = psi_load  # bearing a, x
    return Casing("modal", ("s",), (*BEARINGS, "input"), mode_hz=np.array([f_r]),
                  damping=np.array([zeta]), psi_load=psi, psi_sensor=np.array([[psi_sensor]]))


def _loads(n, column, values):
    loads = np.zeros((n, 6))
    loads[:, column] = values
    return loads


def test_one_mode_harmonic_force_matches_the_closed_form():
    casing = _one_mode()
    n = 50_000  # 1 s: a 1234 Hz force is a whole number of periods
    t = np.arange(n) * DT
    f, f0 = 1234.0, 3.0
    w, wr, zeta = 2 * math.pi * f, 2 * math.pi * 1500.0, 0.02
    acc = casing.response(_loads(n, 0, f0 * np.sin(w * t)), DT)[:, 0]
    h = -w**2 / (wr**2 - w**2 + 2j * zeta * wr * w)  # q̈/Q, unit modal mass
    expected = (0.7 * 1.3 * f0 * h * np.exp(1j * (w * t - math.pi / 2))).real
    assert np.max(np.abs(acc - expected)) < 1e-9 * np.max(np.abs(expected))
    # and the amplitude in closed form
    amp = 0.7 * 1.3 * f0 * w**2 / math.sqrt((wr**2 - w**2) ** 2 + (2 * zeta * wr * w) ** 2)
    assert np.max(np.abs(acc)) == pytest.approx(amp, rel=1e-6)


def test_one_mode_pulse_matches_scipy_on_the_modal_equation():
    from scipy.integrate import solve_ivp

    casing = _one_mode(f_r=1100.0, zeta=0.05)
    n = 20_000  # 0.4 s; the response decays in ~3 ms, so the FFT's wrap is nil
    t = np.arange(n) * DT
    centre, width = 0.05, 2e-4

    def force(tt):
        return 5.0 * np.exp(-0.5 * ((tt - centre) / width) ** 2)

    acc = casing.response(_loads(n, 0, force(t)), DT)[:, 0]
    wr, zeta, psi_k, psi_s = 2 * math.pi * 1100.0, 0.05, 0.7, 1.3

    def rhs(tt, y):
        return [y[1], psi_k * force(tt) - 2 * zeta * wr * y[1] - wr**2 * y[0]]

    sol = solve_ivp(rhs, (0.0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-16,
                    max_step=width / 4, method="DOP853")
    q, qd = sol.y
    ref = psi_s * (psi_k * force(t) - 2 * zeta * wr * qd - wr**2 * q)
    assert np.max(np.abs(acc - ref)) < 1e-4 * np.max(np.abs(ref))


def test_zero_or_constant_bearing_force_gives_zero_acceleration():
    casing = _one_mode()
    assert np.all(casing.response(np.zeros((4096, 6)), DT) == 0.0)
    acc = casing.response(np.full((4096, 6), 250.0), DT)  # static loads: no acceleration
    assert np.max(np.abs(acc)) < 1e-9


@pytest.fixture(scope="module")
def transaxle_run():
    case = resolve_case("transaxle", temperature_c=39.4, solver=Solver(duration_s=0.1))
    return case, run(case)


def _frf_csv(casing, path, step_hz=0.5, top_hz=25_000.0):
    freq = np.arange(0.0, top_hz + step_hz, step_hz)
    acc = casing.accelerance(freq)
    cols = {"freq_hz": freq}
    for s, sensor in enumerate(casing.sensors):
        for k, bearing in enumerate(casing.bearings):
            for d, axis in enumerate(DIRECTIONS):
                cols[f"{sensor}.{bearing}.{axis}.re"] = acc[:, s, k, d].real
                cols[f"{sensor}.{bearing}.{axis}.im"] = acc[:, s, k, d].imag
    pd.DataFrame(cols).to_csv(path, index=False)


def test_an_frf_csv_equal_to_the_modal_casing_gives_the_same_spectra(transaxle_run, tmp_path):
    case, raw = transaxle_run
    modal = case.gearbox.casing
    _frf_csv(modal, tmp_path / "frf.csv")
    table, _ = read_gearbox_table("transaxle")
    problems = []
    frf, resolved = check_casing_table({"kind": "frf", "file": "frf.csv"},
                                       [b.name for b in case.gearbox.bearings], tmp_path,
                                       problems)
    assert not problems and frf.sensors == modal.sensors and resolved["kind"] == "frf"
    a = spectra(case, raw, sensor_accelerations(case, raw))
    b = spectra(case, raw, (frf.sensors, frf.response(bearing_loads(case, raw),
                                                      raw.store_dt_s)))
    for sensor in modal.sensors:
        sel = np.asarray(a["channel"]) == f"casing.{sensor}.accel"
        amp_a, amp_b = np.asarray(a["amplitude"])[sel], np.asarray(b["amplitude"])[sel]
        assert amp_a.max() > 0.0
        # Linear interpolation of a 0.5 Hz grid across a 2 % resonance (50-136 Hz wide):
        # relative error ~ (0.5 / 50)² / 8.
        assert np.max(np.abs(amp_a - amp_b)) < 1e-4 * amp_a.max()


def test_the_transaxle_has_casing_channels_and_the_bearing_loads_split_by_stiffness(
        transaxle_run):
    case, raw = transaxle_run
    sensors, acc = sensor_accelerations(case, raw)
    assert sensors == ("in_bearing", "s2_bearing")
    assert acc.shape == (raw.wheel.shape[0], 2) and np.all(np.isfinite(acc))
    cols = spectra(case, raw, (sensors, acc))
    assert {"casing.in_bearing.accel", "casing.s2_bearing.accel"} <= set(cols["channel"])
    assert np.abs(bearing_loads(case, raw)[raw.window:, -2:]).mean() > 1.0
    # Λ of each bearing (block means) sums to the shaft's stored bearing force.
    from rattle_sweep.kernels import layout as L

    loads = bearing_loads(case, raw)
    nb = len(case.gearbox.bearings)
    shaft_of = [b.shaft for b in case.gearbox.bearings]
    lateral = [s.name for s in case.gearbox.shafts if s.lateral]
    for j, name in enumerate(lateral):
        for d in range(2):
            total = sum(loads[:, 2 * b + d] for b in range(nb) if shaft_of[b] == name)
            stored = raw.shaft[:, 2 * j + d, L.S_BEARING_FORCE]
            assert np.allclose(total, stored, rtol=1e-12, atol=1e-12 * np.abs(stored).max())


def test_the_input_bearings_carry_minus_the_sum_of_the_input_meshes_forces():
    """``F_in`` from the shafts' balance equals ``−Σ F_m`` of the input's meshes, at any state."""
    from types import SimpleNamespace

    from rattle_sweep.kernels import layout as L
    from rattle_sweep.kernels.bearings import bearing_force
    from rattle_sweep.model import pack
    from rattle_sweep.solve import evaluate, static_state

    case = resolve_case("transaxle", temperature_c=39.4)
    p = pack(case)
    x0, ok = static_state(p)
    assert ok
    rng = np.random.default_rng(3)
    nw, ns = p.inertia.size, p.mass.size
    for x in (x0, x0 + np.concatenate([np.zeros(nw), rng.normal(0, 2e-9, 2 * ns)])):
        v = np.concatenate([np.zeros(nw), rng.normal(0, 1e-5, 2 * ns)])
        acc, _, loads = evaluate(p, x, v=v)
        shaft = np.zeros((1, 2 * ns, len(L.SHAFT_CHANNELS)))
        shaft[0, :, L.S_ACCEL] = acc[nw:]
        for b in range(p.bearing_dof.size):
            dof = p.bearing_dof[b]
            for d in range(2):
                shaft[0, dof - nw + d, L.S_BEARING_FORCE] += (
                    bearing_force(x[dof + d], p.bearing_k[b], p.bearing_gap[b])
                    + p.bearing_c[b] * v[dof + d])
        f_in = bearing_loads(case, SimpleNamespace(shaft=shaft))[0, -2:]
        inp = p.driver < 0
        direct = -np.sum(p.cos_bb[inp, None] * (loads[inp, 0, None] * p.n_drive[inp]
                                                + loads[inp, 1, None] * p.n_coast[inp]), axis=0)
        assert np.abs(direct).max() > 10.0  # the drag's mesh forces, tens of newtons
        assert np.allclose(f_in, direct, rtol=1e-9, atol=1e-9 * np.abs(direct).max())


def test_casing_input_errors_name_the_field(tmp_path):
    def problems_of(table):
        problems = []
        check_casing_table(table, ["a", "b"], tmp_path, problems)
        return problems

    assert problems_of({"kind": "modal"})[0][0] == "casing.modes"
    p = problems_of({"kind": "modal", "modes": [{"freq_hz": -5.0, "sensors": {"s": 1.0}}]})
    assert p[0][0] == "casing.modes[0].freq_hz" and "(0, 20000] Hz" in p[0][1]
    p = problems_of({"kind": "modal", "modes": [{"freq_hz": 1e3, "sensors": {"s": 1.0},
                                                 "bearings": {"zz": [1.0, 0.0]}}]})
    assert p[0][0] == "casing.modes[0].bearings.zz" and "a, b, input" in p[0][1]
    p = problems_of({"kind": "frf"})
    assert p[0][0] == "casing.file"
    (tmp_path / "short.csv").write_text("freq_hz,s.a.x.re,s.a.x.im\n0,0,0\n100,1,1\n")
    p = problems_of({"kind": "frf", "file": "short.csv"})
    assert p[0][0] == "casing.file" and "6000" in p[0][1]
    with pytest.raises(InputError, match="casing.kind"):
        resolve_case("pair", gearbox_overrides={"casing": {"kind": "fem"}})


def test_a_casing_needs_every_wheel_on_a_lateral_shaft():
    casing = {"kind": "modal", "modes": [{"freq_hz": 1500.0, "sensors": {"s": 1.0}}]}
    with pytest.raises(InputError, match="casing.*lateral shaft.*fixed: S2"):
        resolve_case("pair", gearbox_overrides={"casing": casing})


def test_an_frf_file_s_content_is_part_of_the_case_id(tmp_path):
    table, _ = read_gearbox_table("transaxle")
    modal = resolve_case("transaxle").gearbox.casing
    _frf_csv(modal, tmp_path / "frf.csv", step_hz=5.0, top_hz=7000.0)
    table = {**table, "casing": {"kind": "frf", "file": str(tmp_path / "frf.csv")}}
    first = resolve_case(table).case_id
    frame = pd.read_csv(tmp_path / "frf.csv")
    frame.iloc[:, 1] *= 2.0
    frame.to_csv(tmp_path / "frf.csv", index=False)
    assert resolve_case(table).case_id != first
