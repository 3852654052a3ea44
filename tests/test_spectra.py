"""Spectra: amplitude scaling, anti-alias decimation, PSD, peak labels (MODEL.md §8)."""

import os
import subprocess
import sys

import numpy as np
import pytest

from rattle_sweep.peaks import (
    SMOOTHING_OCTAVES,
    band_sideband_orders,
    label,
    labelled_peaks,
    max_order,
    mesh_line_mask,
    resonance_band,
)
from rattle_sweep.spectra import amplitude_spectrum, decimate, to_db, welch_psd

RATE = 50_000.0  # the kernel's storage rate
N = 60_000  # 1.2 s


def tone(freq, amp=1.0, n=N, rate=RATE, phase=0.3):
    t = np.arange(n) / rate
    return amp * np.sin(2 * np.pi * freq * t + phase)


def test_tone_on_a_bin_reads_its_amplitude():
    f, a = amplitude_spectrum(tone(466.6666666666667, 2.5), RATE)
    k = np.argmax(a)
    assert f[k] == pytest.approx(466.6666666666667)
    assert a[k] == pytest.approx(2.5, rel=1e-3)  # Hann: exact on a bin up to end effects


@pytest.mark.parametrize("freq", [261.3, 1565.4, 26.9])
def test_tone_between_bins_within_one_bin_and_scalloping(freq):
    f, a = amplitude_spectrum(tone(freq, 1.7), RATE)
    k = np.argmax(a)
    assert abs(f[k] - freq) <= f[1] - f[0]
    assert 1.7 * 10 ** (-1.43 / 20) <= a[k] <= 1.7 * 1.001  # Hann scalloping <= 1.42 dB


def test_decimation_keeps_the_band_and_stops_aliases():
    x = tone(5500.0, 1.0) + tone(9000.0, 1.0) + tone(7000.0, 1.0)
    y, rate = decimate(x, RATE)
    assert rate == 12_500.0
    f, a = amplitude_spectrum(y[500:-500], rate)
    in_band = a[np.argmin(np.abs(f - 5500.0))]
    assert in_band == pytest.approx(1.0, rel=0.05)
    # 9 kHz would fold to 3.5 kHz and 7 kHz to 5.5 kHz: both must be gone (> 80 dB).
    alias = a[np.argmin(np.abs(f - 3500.0))]
    assert alias < 1e-4
    assert f.max() <= 6000.0


def test_picking_every_nth_sample_would_alias():
    x = tone(9000.0, 1.0)
    f, a = amplitude_spectrum(x[::4], RATE / 4)
    assert a[np.argmin(np.abs(f - 3500.0))] > 0.5  # what decimation prevents


def test_welch_psd_integrates_to_the_variance():
    rng = np.random.default_rng(1)
    x = rng.normal(size=N) + tone(300.0, 2.0)
    f, psd = welch_psd(x, RATE)
    assert np.trapezoid(psd, f) == pytest.approx(np.var(x), rel=0.03)


def test_db_reference():
    assert to_db(np.array([1e-6, 1e-3]))[0] == pytest.approx(0.0)
    assert to_db(np.array([1e-3]))[0] == pytest.approx(60.0)


MESH, CRANK = 466.667, 13.3333


@pytest.mark.parametrize(("freq", "expected"), [
    (466.667, "mesh"), (933.33, "mesh"), (480.0, "sideband"), (440.0, "sideband"),
    (26.667, "order"), (213.33, "order"), (261.0, "unexplained"), (1566.5, "unexplained"),
    (1560.0, "order"),  # order 117
    (240.0, "order"),  # order 18: a line at an integer order is an order, never unexplained
    (266.67, "order"), (5986.67, "order"),  # order 20; order 449, inside the 6 kHz band
    (6013.33, "unexplained"),  # order 451: above the analysis band
    (3006.67, "unexplained"),  # order 225.5: half-way between orders, even at 3 kHz
])
def test_labels_by_source(freq, expected):
    assert label(freq, 0.833, [MESH], CRANK) == expected


def test_max_order_is_the_analysis_band():
    assert max_order(CRANK) == 450  # 450 × 13.3333 Hz = 5999.99 Hz <= 6 kHz


def test_natural_label_when_no_other_source():
    assert label(261.0, 0.833, [MESH], CRANK, natural_hz=[262.0]) == "natural"
    assert label(466.667, 0.833, [MESH], CRANK, natural_hz=[466.0]) == "mesh"


def test_labelled_peaks_of_a_synthetic_spectrum():
    x = tone(26.6667, 5.0) + tone(MESH, 2.0) + tone(MESH + CRANK, 0.5) + tone(261.3, 0.8)
    y, rate = decimate(x, RATE)
    f, a = amplitude_spectrum(y, rate)
    peaks = labelled_peaks(f, a, [MESH], CRANK, count=4)
    assert [p[2] for p in peaks] == ["order", "mesh", "unexplained", "sideband"]


def _hump_spectrum(centre_hz, width_hz, n=N, rate=RATE, seed=1):
    """Order lines whose amplitudes follow a resonance hump, plus strong mesh lines."""
    orders = np.arange(1, 200)
    f_order = orders * CRANK
    hump = 1.0 / np.sqrt(1.0 + ((f_order - centre_hz) / width_hz) ** 2)
    t = np.arange(n) / rate
    phases = np.random.default_rng(seed).uniform(0, 2 * np.pi, orders.size)
    x = (hump[:, None] * np.sin(2 * np.pi * f_order[:, None] * t + phases[:, None])).sum(0)
    for k in (1, 2, 3):  # mesh lines and sidebands 20 times stronger than the hump
        x += 20.0 * np.sin(2 * np.pi * k * MESH * t)
        x += 5.0 * np.sin(2 * np.pi * (k * MESH + CRANK) * t)
    return amplitude_spectrum(x, rate)


@pytest.mark.parametrize("centre_hz", [261.0, 800.0, 1565.0])
def test_resonance_band_centre_of_a_known_hump(centre_hz):
    f, a = _hump_spectrum(centre_hz, 0.1 * centre_hz)
    found, level, prominence = resonance_band(f, a, [MESH], CRANK)
    assert prominence > 10 ** 0.5
    smoothing_width = centre_hz * (2.0 ** SMOOTHING_OCTAVES - 1.0)
    assert abs(found - centre_hz) <= smoothing_width
    assert level > 0


def test_resonance_band_ignores_the_mesh_lines():
    # Without the mask the 466.7 Hz mesh line (20 × the hump) would be the maximum.
    f, a = _hump_spectrum(1200.0, 120.0)
    assert mesh_line_mask(f, [MESH], CRANK)[np.argmin(np.abs(f - MESH))]
    assert abs(resonance_band(f, a, [MESH], CRANK)[0] - 1200.0) < 1200.0 * 0.12


def test_resonance_band_of_an_empty_band_is_nan():
    f = np.linspace(0, 100, 121)
    centre, level, _ = resonance_band(f, np.ones_like(f), [MESH], CRANK)
    assert np.isnan(centre) and level == 0.0


def test_a_flat_spectrum_has_no_band():
    f = np.linspace(0, 6000, 7201)
    centre, level, prominence = resonance_band(f, np.ones_like(f), [MESH], CRANK)
    assert np.isnan(centre) and level > 0 and prominence == pytest.approx(1.0)


def test_band_masks_the_sidebands_of_every_excitation_order():
    # A mesh line modulated at order 4 (sidebands ±4 orders, stronger than the hump)
    # must not pull the band to the mesh line once order 4 is masked.
    f, a = _hump_spectrum(1000.0, 100.0)
    t = np.arange(N) / RATE
    x = 30.0 * np.sin(2 * np.pi * (MESH - 4 * CRANK) * t)
    _, side = amplitude_spectrum(x, RATE)
    a = a + side
    assert abs(resonance_band(f, a, [MESH], CRANK)[0] - (MESH - 4 * CRANK)) < 30
    orders = band_sideband_orders([1, 2, 4, 6, 8])
    assert orders == (1, 2, 4, 6, 8)
    assert abs(resonance_band(f, a, [MESH], CRANK, orders)[0] - 1000.0) < 100


@pytest.mark.parametrize("rate", [RATE, 100_000.0, 25_000.0])
@pytest.mark.parametrize("n", [9_000, 9_001])
def test_decimated_window_is_bit_identical_to_the_sliced_record(rate, n):
    """The compiled window decimation reproduces resample_poly's sums exactly, edges included."""
    from rattle_sweep.spectra import decimate_window

    rng = np.random.default_rng(7)
    x = rng.standard_normal((n, 3)).cumsum(axis=0) + 5.0  # a trend: the line extension matters
    full, new_rate = decimate(x, rate)
    for start in (0, 1, full.shape[0] // 3, full.shape[0] - 3):
        count = full.shape[0] - start
        part, part_rate = decimate_window(x, rate, start, count)
        assert part_rate == new_rate
        assert np.array_equal(part.view(np.uint64), full[start:].view(np.uint64)), start
    part, _ = decimate_window(x, rate, 10, 20)  # a window short of the end
    assert np.array_equal(part, full[10:30])


# ------------------------------------------- what a worker needs without scipy.signal
def test_local_maxima_are_scipys_find_peaks():
    from scipy.signal import find_peaks

    from rattle_sweep.peaks import local_maxima

    rng = np.random.default_rng(7)
    arrays = [np.zeros(0), np.ones(1), np.array([0.0, 1.0]), np.array([0.0, 1.0, 0.0]),
              np.array([0.0, 2.0, 2.0, 0.0]), np.array([0.0, 2.0, 2.0, 2.0, 0.0]),
              np.array([1.0, 1.0, 0.0]), np.array([0.0, 1.0, 1.0]),
              np.array([0.0, np.nan, 0.0]), np.array([0.0, np.inf, np.inf, 1.0]),
              np.array([0.0, 1.0, np.nan, 1.0, 0.0]), np.array([-np.inf, 0.0, -np.inf])]
    # Small integers: many flat runs of every length; some NaN; and a real spectrum's shape.
    arrays += [rng.integers(0, 4, n).astype(float) for n in range(3, 60) for _ in range(20)]
    arrays += [np.where(rng.random(50) < 0.1, np.nan, rng.integers(0, 3, 50).astype(float))
               for _ in range(200)]
    arrays += [np.abs(np.fft.rfft(rng.standard_normal(4096)))]
    for x in arrays:
        got = local_maxima(x)
        assert got.dtype == np.intp
        np.testing.assert_array_equal(got, find_peaks(x)[0], err_msg=repr(x))


TAPS_IN_A_FRESH_PROCESS = """
import sys
import numpy as np
from rattle_sweep.spectra import antialias_taps
taps = antialias_taps(50_000.0, 4)
np.save(sys.argv[1], taps)
print("scipy.signal" in sys.modules)
"""


def test_antialias_taps_are_designed_once_then_read_without_scipy_signal(tmp_path):
    from rattle_sweep.spectra import design_taps

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def fresh(name):
        proc = subprocess.run([sys.executable, "-c", TAPS_IN_A_FRESH_PROCESS,
                               str(tmp_path / name)], env=env, capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        return proc.stdout.strip(), np.load(tmp_path / name)

    expected = design_taps(50_000.0, 4)
    imported, first = fresh("first.npy")  # empty cache: designed with scipy.signal, stored
    assert imported == "True"
    (stored,) = (tmp_path / "cache" / "tables").glob("taps-*.npy")
    imported, second = fresh("second.npy")  # read back: no scipy.signal in this process
    assert imported == "False"
    for taps in (first, second):
        assert taps.view(np.uint64).tolist() == expected.view(np.uint64).tolist()
    stored.write_bytes(b"not a numpy file")  # an unreadable file is designed again
    imported, third = fresh("third.npy")
    assert imported == "True" and np.array_equal(third, expected)


def test_antialias_taps_are_read_only_and_shared(tmp_path, monkeypatch):
    from rattle_sweep import spectra

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(spectra, "_TAPS", {})
    taps = spectra.antialias_taps(50_000.0, 4)
    assert spectra.antialias_taps(50_000.0, 4) is taps
    assert not taps.flags.writeable
    assert spectra.antialias_taps(40_000.0, 3).size != taps.size  # keyed by the inputs
