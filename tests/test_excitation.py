"""The prescribed input-shaft motion (MODEL.md section 2).

Engine orders and measured records both end as one harmonic series of angular
acceleration about a mean speed; these tests check that the series' angle,
speed and acceleration are exact integrals/derivatives of each other, that the
compiled kernel agrees with the numpy reference, that a measured record is
recovered (near-exactly, once cut to whole engine cycles), and that bad input
is reported with the field it came from.
"""

import math

import numpy as np
import pandas as pd
import pytest

from rattle_sweep.errors import InputError
from rattle_sweep.excitation import (
    HarmonicSeries,
    check_excitation_table,
    series_from_orders,
    series_from_record,
)
from rattle_sweep.kernels.excitation import input_motion

RPM = 800.0
OMEGA = 2.0 * math.pi * RPM / 60.0  # mean crank speed [rad/s], 83.78 at 800 rpm
RPM_TO_RAD_S = 2.0 * math.pi / 60.0
EPS = np.finfo(float).eps

# A made-up idle signal with non-trivial phases (orders, rad/s^2, degrees).
ORDERS = [1.0, 2.0, 4.0, 6.0, 8.0]
ACCEL = [40.0, 250.0, 90.0, 30.0, 12.0]
PHASES_DEG = [30.0, -70.0, 145.0, 0.0, 260.0]


def orders_table(**changes):
    table = {"kind": "orders", "idle_rpm": RPM, "orders": list(ORDERS),
             "accel_rad_s2": list(ACCEL), "phases_deg": list(PHASES_DEG)}
    for key, value in changes.items():
        if value is None:
            table.pop(key, None)
        else:
            table[key] = value
    return table


def truth(t, orders, accel, phases_deg, rpm=RPM):
    """Exact (phi, phi_dot, phi_ddot), written out independently of the module."""
    t = np.asarray(t, dtype=float)
    om = 2.0 * math.pi * rpm / 60.0
    ang = om * t
    vel = np.full_like(t, om)
    acc = np.zeros_like(t)
    for k, a, p in zip(orders, accel, phases_deg, strict=True):
        w = k * om
        th = math.radians(p)
        acc += a * np.sin(w * t + th)
        vel -= a / w * np.cos(w * t + th)
        ang -= a / w**2 * (np.sin(w * t + th) - math.sin(th))
    return ang, vel, acc


# ---------------------------------------------------------------------------
# 1. Engine orders
# ---------------------------------------------------------------------------


def test_orders_series_parameters_from_accel_amplitudes():
    s = series_from_orders(orders_table())
    assert s.mean_speed == pytest.approx(OMEGA, rel=1e-15)
    np.testing.assert_allclose(s.omega, np.array(ORDERS) * OMEGA, rtol=1e-15)
    np.testing.assert_allclose(s.accel, ACCEL, rtol=1e-15)
    np.testing.assert_allclose(s.phase, np.radians(PHASES_DEG), rtol=1e-15)


def test_orders_default_phases_are_zero():
    s = series_from_orders(orders_table(phases_deg=None))
    np.testing.assert_array_equal(s.phase, np.zeros(len(ORDERS)))


def test_orders_idle_rpm_override_scales_frequencies():
    s = series_from_orders(orders_table(), idle_rpm=1000.0)
    om = 2.0 * math.pi * 1000.0 / 60.0
    assert s.mean_speed == pytest.approx(om, rel=1e-15)
    np.testing.assert_allclose(s.omega, np.array(ORDERS) * om, rtol=1e-15)


def test_orders_speed_fluctuation_rpm_gives_k_omega_delta_omega():
    dw_rpm = [5.0, 12.0, 3.0, 1.0, 0.5]
    s = series_from_orders(orders_table(accel_rad_s2=None, speed_fluctuation_rpm=dw_rpm))
    k = np.array(ORDERS)
    dw = np.array(dw_rpm) * RPM_TO_RAD_S  # rpm -> rad/s
    np.testing.assert_allclose(s.accel, k * OMEGA * dw, rtol=1e-14)
    # A single order's speed then swings by exactly +-dw around the mean.
    one = series_from_orders({"idle_rpm": RPM, "orders": [2.0],
                              "speed_fluctuation_rpm": [12.0]})
    t = np.linspace(0.0, 60.0 / RPM, 4001)  # one crank revolution = two periods of order 2
    _, vel, _ = one.evaluate(t)
    assert (vel.max() - OMEGA) / RPM_TO_RAD_S == pytest.approx(12.0, rel=1e-6)
    assert (OMEGA - vel.min()) / RPM_TO_RAD_S == pytest.approx(12.0, rel=1e-6)


@pytest.mark.parametrize("amplitudes", ["accel", "speed"])
def test_orders_motion_is_consistent_with_numerical_derivatives(amplitudes):
    if amplitudes == "accel":
        s = series_from_orders(orders_table())
    else:
        s = series_from_orders(orders_table(accel_rad_s2=None,
                                            speed_fluctuation_rpm=[5.0, 12.0, 3.0, 1.0, 0.5]))
    h = 1e-5  # s
    t = np.linspace(0.0, 2 * 60.0 / RPM, 3001)[1:-1]  # two crank revolutions
    ang, vel, acc = s.evaluate(t)
    ang_p, vel_p, _ = s.evaluate(t + h)
    ang_m, vel_m, _ = s.evaluate(t - h)
    # Central differences: truncation <= h^2/6 max|f'''| with |phi'''| <= sum A w and
    # |phi''''| <= sum A w^2; rounding of the differenced values ~ eps |f| / h.
    a, w = s.accel, s.omega
    tol_vel = h**2 / 6.0 * np.sum(a * w) + 8 * EPS * np.abs(ang).max() / h
    tol_acc = h**2 / 6.0 * np.sum(a * w**2) + 8 * EPS * np.abs(vel).max() / h
    assert tol_vel < 1e-4 * np.sum(a / w)  # the check is much tighter than the fluctuation
    assert tol_acc < 1e-4 * np.sum(a)
    assert np.abs((ang_p - ang_m) / (2 * h) - vel).max() <= tol_vel
    assert np.abs((vel_p - vel_m) / (2 * h) - acc).max() <= tol_acc


def test_orders_angle_starts_at_zero_and_mean_speed_is_omega():
    s = series_from_orders(orders_table())
    ang0, vel0, acc0 = s.evaluate(0.0)
    assert abs(float(ang0)) <= 1e-15
    ref = truth(np.array([0.0, 0.0123]), ORDERS, ACCEL, PHASES_DEG)
    got = s.evaluate(np.array([0.0, 0.0123]))
    for g, r in zip(got, ref, strict=True):
        np.testing.assert_allclose(g, r, rtol=1e-13, atol=1e-12)
    # Over whole crank revolutions every integer order averages out: the mean of
    # phi_dot (uniform rectangle rule on a periodic function: exact for these
    # harmonics) and the angle gained per revolution both give Omega.
    for revs in (1, 3, 7):
        period = revs * 60.0 / RPM
        t = np.arange(4096) * (period / 4096)
        _, vel, _ = s.evaluate(t)
        assert vel.mean() == pytest.approx(OMEGA, rel=1e-12)
        ang_end, _, _ = s.evaluate(period)
        assert float(ang_end) / period == pytest.approx(OMEGA, rel=1e-12)
    # ... while over a fraction of a revolution it does not (the check can fail).
    t = np.arange(4096) * (0.37 * 60.0 / RPM / 4096)
    assert abs(s.evaluate(t)[1].mean() - OMEGA) > 1e-3


def test_compiled_input_motion_matches_numpy_reference():
    s = series_from_orders(orders_table())
    t = np.concatenate([[0.0], np.linspace(1e-4, 0.2, 97), np.linspace(9.0, 10.0, 53)])
    ang, vel, acc = s.evaluate(t)
    got = np.array([input_motion(float(x), s.mean_speed, s.omega, s.accel, s.phase,
                                 s.phi_offset) for x in t])
    # Same sums in a different order: agreement to a few ulp of each quantity's scale.
    a, w = s.accel, s.omega
    scale_ang = s.mean_speed * t + np.sum(a / w**2) + abs(s.phi_offset)
    scale_vel = s.mean_speed + np.sum(a / w)
    scale_acc = np.sum(a)
    assert np.all(np.abs(got[:, 0] - ang) <= 1e-12 * scale_ang)
    assert np.all(np.abs(got[:, 1] - vel) <= 1e-12 * scale_vel)
    assert np.all(np.abs(got[:, 2] - acc) <= 1e-12 * scale_acc)
    assert got[0, 0] == pytest.approx(0.0, abs=1e-15)


# ---------------------------------------------------------------------------
# 2. Measured records
# ---------------------------------------------------------------------------

REC_ORDERS = [1.0, 2.0, 4.0]
REC_ACCEL = [40.0, 250.0, 90.0]  # rad/s^2
REC_PHASES_DEG = [30.0, -70.0, 145.0]
FS = 20_000.0  # Hz
N_SAMPLES = 10_000  # 0.49995 s = 3.33 engine cycles (0.15 s each at 800 rpm): cut to 3
# Tolerance of the recovered time histories, relative to each quantity's fluctuation.
# Why it can be this tight: cut to whole engine cycles, every order falls on a Fourier
# bin (spacing 1/0.45 s = half an order), so there is no leakage; what remains is the
# linear resampling of the 50 us record, which attenuates a harmonic by ~(w h)^2/12
# = 2.3e-5 for order 4 (53 Hz). An uncut record leaks at the 1e-2 level.
REC_RTOL = 1e-4


def record_times(t0=0.0):
    return t0 + np.arange(N_SAMPLES) / FS


def write_record(path, column, values, t):
    frame = pd.DataFrame({"time_s": t, column: values})
    if path.suffix == ".parquet":
        frame.to_parquet(path, index=False)
    else:
        frame.to_csv(path, index=False, float_format="%.17g")
    return path


def assert_reproduces(series, t_eval, ref):
    ang, vel, acc = series.evaluate(t_eval)
    ang_r, vel_r, acc_r = ref
    assert np.abs(acc - acc_r).max() <= REC_RTOL * np.abs(acc_r).max()
    fluct = vel_r - OMEGA
    assert np.abs(vel - vel_r).max() <= REC_RTOL * np.abs(fluct).max()
    fluct_ang = ang_r - OMEGA * (t_eval - t_eval[0])
    assert np.abs(ang - ang_r).max() <= REC_RTOL * np.abs(fluct_ang).max()


def assert_orders_recovered(series):
    """The three strongest harmonics sit at the orders with their amplitudes and phases."""
    top = np.argsort(series.accel)[::-1][:3]
    top = top[np.argsort(series.omega[top])]
    np.testing.assert_allclose(series.omega[top] / OMEGA, REC_ORDERS, rtol=1e-9)
    np.testing.assert_allclose(series.accel[top], REC_ACCEL, rtol=REC_RTOL)
    dphase = np.angle(np.exp(1j * (series.phase[top] - np.radians(REC_PHASES_DEG))))
    np.testing.assert_allclose(dphase, 0.0, atol=REC_RTOL)
    rest = np.delete(series.accel, top)
    assert rest.max() <= REC_RTOL * max(REC_ACCEL)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_acceleration_record_is_recovered(tmp_path, suffix):
    t = record_times()
    ref = truth(t, REC_ORDERS, REC_ACCEL, REC_PHASES_DEG)
    path = write_record(tmp_path / f"accel{suffix}", "accel_rad_s2", ref[2], t)
    s = series_from_record({"file": str(path), "idle_rpm": RPM, "max_frequency_hz": 1000.0})
    assert isinstance(s, HarmonicSeries)
    assert s.mean_speed == pytest.approx(OMEGA, rel=1e-15)
    assert s.omega.max() <= 2.0 * math.pi * 1000.0
    assert float(s.evaluate(0.0)[0]) == pytest.approx(0.0, abs=1e-15)
    assert_orders_recovered(s)
    # The whole record, including the 0.05 s beyond the cut, is reproduced.
    assert_reproduces(s, t, ref)


def test_acceleration_record_idle_rpm_may_come_from_the_caller(tmp_path):
    t = record_times()
    ref = truth(t, REC_ORDERS, REC_ACCEL, REC_PHASES_DEG)
    path = write_record(tmp_path / "accel.csv", "accel_rad_s2", ref[2], t)
    s = series_from_record({"file": str(path), "max_frequency_hz": 1000.0}, idle_rpm=RPM)
    assert s.mean_speed == pytest.approx(OMEGA, rel=1e-15)
    assert_reproduces(s, t, ref)


@pytest.mark.parametrize(("column", "suffix"), [("speed_rpm", ".csv"), ("speed_rad_s", ".csv"),
                                                ("speed_rpm", ".parquet")])
def test_speed_record_is_recovered_with_its_mean_speed(tmp_path, column, suffix):
    t = record_times()
    ref = truth(t, REC_ORDERS, REC_ACCEL, REC_PHASES_DEG)
    values = ref[1] / RPM_TO_RAD_S if column == "speed_rpm" else ref[1]
    path = write_record(tmp_path / f"speed{suffix}", column, values, t)
    s = series_from_record({"file": str(path), "max_frequency_hz": 1000.0})
    # The mean of whole engine cycles is the idle speed (the record's own mean over
    # 3.33 cycles is not: it is off by ~1.5e-4 here). Resampling error on a mean: < 1e-8.
    assert s.mean_speed == pytest.approx(OMEGA, rel=1e-8)
    assert_orders_recovered(s)
    assert_reproduces(s, t, ref)


def test_record_time_origin_is_the_start_of_the_record(tmp_path):
    # The series' t = 0 is the record's first sample (the simulation starts there).
    t0 = 2.5
    t = record_times(t0)
    ref = truth(t - t0, REC_ORDERS, REC_ACCEL, REC_PHASES_DEG)
    path = write_record(tmp_path / "accel.csv", "accel_rad_s2", ref[2], t)
    s = series_from_record({"file": str(path), "idle_rpm": RPM, "max_frequency_hz": 1000.0})
    assert_orders_recovered(s)
    assert_reproduces(s, t - t0, ref)


def test_record_series_stops_at_max_frequency(tmp_path):
    t = record_times()
    ref = truth(t, REC_ORDERS, REC_ACCEL, REC_PHASES_DEG)
    path = write_record(tmp_path / "accel.csv", "accel_rad_s2", ref[2], t)
    s = series_from_record({"file": str(path), "idle_rpm": RPM, "max_frequency_hz": 30.0})
    assert s.omega.max() <= 2.0 * math.pi * 30.0  # keeps orders 1, 2 (13.3, 26.7 Hz) only
    top = np.argsort(s.accel)[::-1][:2]
    np.testing.assert_allclose(np.sort(s.omega[top]) / OMEGA, [1.0, 2.0], rtol=1e-9)
    assert s.accel.max() == pytest.approx(250.0, rel=REC_RTOL)


# ---------------------------------------------------------------------------
# 3. Bad records
# ---------------------------------------------------------------------------


def good_frame(n=N_SAMPLES):
    t = np.arange(n) / FS
    return pd.DataFrame({"time_s": t,
                         "accel_rad_s2": truth(t, REC_ORDERS, REC_ACCEL, REC_PHASES_DEG)[2]})


def raises_for(path, *words, table=None, idle_rpm=None, field="excitation.file"):
    table = {"file": str(path), "idle_rpm": RPM, "max_frequency_hz": 1000.0} if table is None \
        else table
    with pytest.raises(InputError) as info:
        series_from_record(table, idle_rpm=idle_rpm)
    msg = str(info.value)
    assert msg.startswith(field + ":"), msg
    assert any(p[0] == field for p in info.value.problems)
    for word in words:
        assert word.lower() in msg.lower(), msg
    return msg


def test_bad_record_missing_file(tmp_path):
    raises_for(tmp_path / "nope.csv", "no such file")


def test_bad_record_empty_file(tmp_path):
    path = tmp_path / "empty.csv"
    path.write_bytes(b"")
    raises_for(path, "unreadable")


def test_bad_record_header_only(tmp_path):
    path = tmp_path / "header.csv"
    path.write_text("time_s,accel_rad_s2\n")
    raises_for(path, "0 samples")


def test_bad_record_non_monotonic_time(tmp_path):
    frame = good_frame()
    frame.loc[500, "time_s"] = frame.loc[498, "time_s"]
    path = tmp_path / "backwards.csv"
    frame.to_csv(path, index=False)
    raises_for(path, "time_s must increase")


@pytest.mark.parametrize("column", ["time_s", "accel_rad_s2"])
def test_bad_record_nan_samples(tmp_path, column):
    frame = good_frame()
    frame.loc[1234, column] = np.nan
    path = tmp_path / "nan.csv"
    frame.to_csv(path, index=False)
    raises_for(path, "nan")


def test_bad_record_non_numeric_samples(tmp_path):
    frame = good_frame().astype({"accel_rad_s2": object})
    frame.loc[10, "accel_rad_s2"] = "oops"
    path = tmp_path / "text.csv"
    frame.to_csv(path, index=False)
    raises_for(path, "non-numeric")


def test_bad_record_without_time_column(tmp_path):
    frame = good_frame().rename(columns={"time_s": "t"})
    path = tmp_path / "notime.csv"
    frame.to_csv(path, index=False)
    raises_for(path, "columns", "time_s")


def test_bad_record_with_two_value_columns(tmp_path):
    frame = good_frame()
    frame["speed_rpm"] = RPM
    path = tmp_path / "two.csv"
    frame.to_csv(path, index=False)
    raises_for(path, "columns", "exactly one of")


def test_bad_record_with_no_value_column(tmp_path):
    frame = good_frame().rename(columns={"accel_rad_s2": "torque_nm"})
    path = tmp_path / "none.parquet"
    frame.to_parquet(path, index=False)
    raises_for(path, "columns", "exactly one of")


def test_bad_record_shorter_than_one_engine_cycle(tmp_path):
    path = tmp_path / "short.csv"
    good_frame(n=2000).to_csv(path, index=False)  # 0.1 s < 0.15 s
    raises_for(path, "shorter than one engine cycle")


def test_bad_record_too_few_samples(tmp_path):
    path = tmp_path / "few.csv"
    good_frame(n=5).to_csv(path, index=False)
    raises_for(path, "samples")


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_bad_record_garbage_bytes(tmp_path, suffix):
    path = tmp_path / f"garbage{suffix}"
    path.write_bytes(bytes(np.random.default_rng(7).integers(0, 256, 4000, dtype=np.uint8))
                     + b"\x00\xff\xfe")
    msg = raises_for(path)
    assert "unreadable" in msg or "columns" in msg, msg
    assert "\n" not in msg  # one line, not a traceback


def test_acceleration_record_needs_idle_rpm(tmp_path):
    path = tmp_path / "accel.csv"
    good_frame().to_csv(path, index=False)
    raises_for(path, "required", table={"file": str(path), "max_frequency_hz": 1000.0},
               field="excitation.idle_rpm")


@pytest.mark.parametrize("column", ["speed_rpm", "speed_rad_s"])
def test_speed_record_rejects_idle_rpm_override(tmp_path, column):
    t = record_times()
    ref = truth(t, REC_ORDERS, REC_ACCEL, REC_PHASES_DEG)
    path = write_record(tmp_path / "speed.csv", column, ref[1], t)
    with pytest.raises(InputError) as info:
        series_from_record({"file": str(path), "max_frequency_hz": 1000.0}, idle_rpm=900.0)
    assert "idle_rpm" in str(info.value)
    assert any("idle_rpm" in p[0] for p in info.value.problems)


# ---------------------------------------------------------------------------
# 4. check_excitation_table
# ---------------------------------------------------------------------------


def check(table):
    problems = []
    out = check_excitation_table(table, "excitation", problems)
    return out, problems


def fields_of(problems):
    return [p[0] for p in problems]


def test_check_valid_tables_have_no_problems():
    out, problems = check(orders_table())
    assert problems == []
    assert out["orders"] == ORDERS and out["accel_rad_s2"] == ACCEL
    _, problems = check(orders_table(accel_rad_s2=None, speed_fluctuation_rpm=[1.0] * 5,
                                     phases_deg=None))
    assert problems == []
    _, problems = check({"kind": "measured", "file": "idle.csv", "idle_rpm": 800.0})
    assert problems == []


def test_check_measured_relative_file_resolved_against_base_dir(tmp_path):
    problems = []
    out = check_excitation_table({"kind": "measured", "file": "rec/idle.csv"}, "excitation",
                                 problems, base_dir=tmp_path)
    assert problems == []
    assert out["file"] == str(tmp_path / "rec" / "idle.csv")
    assert out["max_frequency_hz"] == 1000.0


def test_check_missing_orders():
    _, problems = check(orders_table(orders=None))
    assert "excitation.orders" in fields_of(problems)


def test_check_empty_orders():
    _, problems = check(orders_table(orders=[], accel_rad_s2=[], phases_deg=[]))
    assert "excitation.orders" in fields_of(problems)


@pytest.mark.parametrize("key", ["accel_rad_s2", "phases_deg"])
def test_check_length_mismatch(key):
    table = orders_table()
    table[key] = table[key][:-1]
    _, problems = check(table)
    assert fields_of(problems) == [f"excitation.{key}"]
    assert f"expected {len(ORDERS)} values" in problems[0][1]


def test_check_speed_fluctuation_length_mismatch():
    _, problems = check(orders_table(accel_rad_s2=None, speed_fluctuation_rpm=[1.0, 2.0]))
    assert fields_of(problems) == ["excitation.speed_fluctuation_rpm"]


def test_check_both_amplitude_forms():
    _, problems = check(orders_table(speed_fluctuation_rpm=[1.0] * 5))
    assert fields_of(problems) == ["excitation"]
    assert "exactly one of accel_rad_s2, speed_fluctuation_rpm" in problems[0][1]


def test_check_no_amplitude_form():
    _, problems = check(orders_table(accel_rad_s2=None))
    assert fields_of(problems) == ["excitation"]
    assert "exactly one of" in problems[0][1]


def test_check_unknown_key():
    _, problems = check(orders_table(accel_rad_s=[1.0] * 5))
    assert "excitation.accel_rad_s" in fields_of(problems)
    msg = dict(problems)["excitation.accel_rad_s"]
    assert "unknown key" in msg and "accel_rad_s2" in msg


@pytest.mark.parametrize("key", ["accel_rad_s2", "speed_fluctuation_rpm"])
def test_check_negative_amplitude(key):
    table = orders_table(accel_rad_s2=None)
    table[key] = [40.0, -1.0, 90.0, 30.0, 12.0]
    _, problems = check(table)
    assert f"excitation.{key}" in fields_of(problems)


@pytest.mark.parametrize("rpm", [0.0, -800.0])
def test_check_non_positive_idle_rpm(rpm):
    _, problems = check(orders_table(idle_rpm=rpm))
    assert fields_of(problems) == ["excitation.idle_rpm"]


def test_check_non_positive_order():
    _, problems = check(orders_table(orders=[0.0, 2.0, 4.0, 6.0, 8.0]))
    assert fields_of(problems) == ["excitation.orders"]


def test_check_not_a_table():
    _, problems = check(None)
    assert fields_of(problems) == ["excitation"]
