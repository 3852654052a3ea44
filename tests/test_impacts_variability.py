"""Impacts on the pair (MODEL.md §13, v4: from the load), cycle-to-cycle variability (§2)."""

import math

import numpy as np
import pytest

from rattle_sweep import simulate
from rattle_sweep.excitation import (
    ENGINE_CYCLE_REVS,
    build_series,
    series_from_orders,
    with_cycle_variability,
)
from rattle_sweep.model import Solver
from rattle_sweep.sweep import SweepSpec, execute

# ------------------------------------------------------------------ impacts
# The rule itself (MODEL.md v4 §13, from the load) is tested in test_impacts_load.py.


def test_pair_impacts_zero_when_stiff():
    # 20 °C with C = 10 µm: a 2 µm film with mesh ripple (272 impacts under the v2 5 µm rule).
    stiff = simulate("pair", temperature_c=20.0, journal_clearance_um=10.0, duration_s=0.3,
                     timeseries=False).metrics.iloc[0]
    assert stiff.impacts_drive == 0 and stiff.impacts_coast == 0
    assert stiff.impact_sides == "none" and stiff.impact_rate_hz == 0.0


# ------------------------------------------------------------------ variability
ORDERS = {"kind": "orders", "idle_rpm": 800.0, "orders": [1, 2, 4, 6, 8],
          "accel_rad_s2": [7.8, 52.0, 15.6, 6.5, 3.25]}
SPAN_S = 1.8  # 12 engine cycles at 800 rpm


def test_varied_series_is_an_exact_fourier_series_without_repeats():
    base = series_from_orders(ORDERS)
    varied = with_cycle_variability(base, 0.05, seed=7, span_s=SPAN_S)
    cycle_s = ENGINE_CYCLE_REVS * 2 * math.pi / base.mean_speed
    omega0 = 2 * math.pi / (12 * cycle_s)
    n = varied.omega / omega0
    assert np.allclose(n, np.round(n), atol=1e-9) and np.all(varied.omega > 0)
    # φ̇ is the exact integral of φ̈ (central differences to O(dt²)), φ of φ̇.
    t = np.linspace(0.0, SPAN_S, 20_001)
    dt = t[1] - t[0]
    ang, vel, acc = varied.evaluate(t)
    assert np.allclose(np.gradient(vel, dt)[1:-1], acc[1:-1], atol=1e-3 * np.abs(acc).max())
    assert np.allclose(np.gradient(ang, dt)[1:-1], vel[1:-1], rtol=1e-6)  # dt²·jerk/6 ~ 2e-5
    # Period = the whole span: the second half differs from the first.
    half = t.size // 2
    assert np.abs(acc[:half] - acc[half:2 * half]).max() > 0.01 * np.abs(acc).max()


def test_each_cycle_carries_its_seeded_factor():
    # Phases of 90°: the base signal is at its largest (Σ a_k) at every cycle centre.
    base = series_from_orders({**ORDERS, "phases_deg": [90.0] * 5})
    cov, seed = 0.08, 11
    varied = with_cycle_variability(base, cov, seed, SPAN_S)
    eps = np.random.default_rng(seed).standard_normal(12)
    cycle_s = SPAN_S / 12
    # At each cycle centre the modulated signal equals (1 + cov ε_k) × the base signal.
    for k in range(12):
        t = np.array([(k + 0.5) * cycle_s])
        ratio = varied.evaluate(t)[2] / base.evaluate(t)[2]
        assert ratio[0] == pytest.approx(1 + cov * eps[k], abs=1e-9)


def test_zero_cov_is_no_variability_bit_for_bit():
    plain = simulate("pair", temperature_c=39.4, duration_s=0.15, timeseries=False)
    zero = simulate("pair", temperature_c=39.4, duration_s=0.15, timeseries=False,
                    gearbox_overrides={"excitation": {"cycle_cov": 0.0, "seed": 5}})
    assert zero.metrics.drop(columns="case_id").equals(plain.metrics.drop(columns="case_id"))
    assert np.array_equal(zero.spectra.amplitude.to_numpy(), plain.spectra.amplitude.to_numpy())
    a, b = build_series({**ORDERS, "cycle_cov": 0.0}, None, SPAN_S), build_series(ORDERS)
    assert all(np.array_equal(x, y) for x, y in zip(a.__dict__.values(), b.__dict__.values()))


def _between_orders_energy(result, crank_hz):
    s = result.spectra[result.spectra.channel == "W5.accel"]
    f, a = s.freq_hz.to_numpy(), s.amplitude.to_numpy()
    order = f / crank_hz
    off = np.abs(order - np.round(order)) > 0.2  # bins away from every integer order
    sel = off & (f > 10) & (f < 3000)
    return float(np.sum(a[sel] ** 2) / np.sum(a[(f > 10) & (f < 3000)] ** 2))


@pytest.fixture(scope="module")
def pair_by_cov():
    return {cov: simulate("pair", temperature_c=39.4, duration_s=0.6, timeseries=False,
                          gearbox_overrides={"excitation": {"cycle_cov": cov, "seed": 3}})
            for cov in (0.0, 0.03, 0.1)}


def test_energy_between_order_lines_grows_with_cov(pair_by_cov):
    crank = 800.0 / 60.0
    share = [_between_orders_energy(pair_by_cov[c], crank) for c in (0.0, 0.03, 0.1)]
    assert share[0] < share[1] < share[2]
    assert share[2] > 10 * share[0]


def test_one_seed_same_bits_rerun_serial_and_parallel(pair_by_cov, tmp_path):
    again = simulate("pair", temperature_c=39.4, duration_s=0.6, timeseries=False,
                     gearbox_overrides={"excitation": {"cycle_cov": 0.03, "seed": 3}})
    first = pair_by_cov[0.03]
    assert again.metrics.drop(columns=[]).equals(first.metrics)
    assert np.array_equal(again.spectra.amplitude.to_numpy(), first.spectra.amplitude.to_numpy())
    other = simulate("pair", temperature_c=39.4, duration_s=0.6, timeseries=False,
                     gearbox_overrides={"excitation": {"cycle_cov": 0.03, "seed": 4}})
    assert other.case.case_id != first.case.case_id  # the seed is part of the case id
    assert not np.array_equal(other.spectra.amplitude.to_numpy(),
                              first.spectra.amplitude.to_numpy())
    # The same case inside a two-process sweep gives the same bits.
    import pandas as pd

    spec = SweepSpec("seeds", "pair", {"temperature_c": [39.4, 80.0]},
                     Solver(duration_s=0.6),
                     gearbox_overrides={"excitation": {"cycle_cov": 0.03, "seed": 3}})
    execute(spec, tmp_path / "par", jobs=2)
    metrics = pd.read_parquet(tmp_path / "par" / "metrics")
    row = metrics[metrics.case_id == first.case.case_id]
    assert len(row) == 1
    assert row.rr_max.iloc[0] == first.metrics.rr_max.iloc[0]
    assert row.band_hz.iloc[0] == first.metrics.band_hz.iloc[0]
    assert row.h_drive_pp_um.iloc[0] == first.metrics.h_drive_pp_um.iloc[0]
