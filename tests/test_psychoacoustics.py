"""Psychoacoustic metrics on the standards' own reference signals (MoSQITo underneath)."""

import math

import numpy as np
import pytest

from rattle_sweep.psychoacoustics import (
    P_REF_PA,
    a_weighting_db,
    impulsiveness,
    laeq_db,
    loudness,
    roughness,
    sharpness,
)

FS = 48_000


def tone(freq_hz, level_db, seconds=1.0):
    t = np.arange(int(seconds * FS)) / FS
    return math.sqrt(2.0) * P_REF_PA * 10 ** (level_db / 20.0) * np.sin(2 * np.pi * freq_hz * t)


def test_a_weighting_against_iec_61672_table():
    # IEC 61672-1 Table 3 (rounded to 0.1 dB) at the exact base-10 mid-band frequencies of
    # the nominal 31.5 Hz, 100 Hz, 1 kHz, 4 kHz and 10 kHz bands.
    table = {10**1.5: -39.4, 100.0: -19.1, 1000.0: 0.0, 10**3.6: 1.0, 10000.0: -2.5}
    got = a_weighting_db(list(table))
    np.testing.assert_allclose(got, list(table.values()), atol=0.06)


def test_laeq_of_a_1_khz_tone():
    assert laeq_db(tone(1000.0, 74.0), FS) == pytest.approx(74.0, abs=0.01)
    assert laeq_db(tone(100.0, 74.0), FS) == pytest.approx(74.0 - 19.1, abs=0.06)


def test_loudness_1_khz_40_db_is_1_sone():
    # ISO 532-1: 1 sone by definition; its compliance tolerance is 5 %.
    n5, mean = loudness(tone(1000.0, 40.0, 1.0), FS)
    assert mean == pytest.approx(1.0, rel=0.05)
    assert n5 == pytest.approx(1.0, rel=0.05)


def test_sharpness_of_critical_band_noise_at_1_khz_60_db_is_1_acum():
    # DIN 45692: narrow-band noise one critical band wide (920-1080 Hz) at 1 kHz, 60 dB,
    # is 1 acum; the standard allows 5 %.
    rng = np.random.default_rng(11)
    n = FS
    spec = np.zeros(n // 2 + 1, complex)
    f = np.fft.rfftfreq(n, 1.0 / FS)
    band = (f >= 920.0) & (f <= 1080.0)
    spec[band] = np.exp(2j * np.pi * rng.random(band.sum()))
    p = np.fft.irfft(spec, n=n)
    p *= P_REF_PA * 10 ** (60.0 / 20.0) / np.sqrt(np.mean(p**2))
    assert sharpness(p, FS) == pytest.approx(1.0, rel=0.05)


def test_roughness_of_the_reference_am_tone_is_1_asper():
    # Zwicker & Fastl: a 1 kHz tone at 60 dB, fully modulated at 70 Hz, is 1 asper; they
    # ask implementations to stay within 17 %.
    t = np.arange(FS) / FS
    carrier = tone(1000.0, 60.0, 1.0)
    p = carrier * (1.0 + np.sin(2 * np.pi * 70.0 * t)) / math.sqrt(1.5)
    assert roughness(p, FS) == pytest.approx(1.0, rel=0.17)


def test_impulsiveness_of_known_signals():
    sine = impulsiveness(tone(1000.0, 60.0), FS)
    assert sine["crest_factor"] == pytest.approx(math.sqrt(2.0), rel=1e-3)
    assert sine["kurtosis"] == pytest.approx(1.5, rel=1e-3)
    assert sine["peaks_per_s"] == 0.0
    noise = impulsiveness(np.random.default_rng(2).normal(size=10 * FS), FS)
    assert noise["kurtosis"] == pytest.approx(3.0, abs=0.05)
    # Decaying bursts of a 2 kHz ring, 12 per second over weak noise: 12 impulses a second.
    t = np.arange(2 * FS) / FS
    ring = np.zeros_like(t)
    for start in np.arange(24) / 12.0 + 0.01:
        age = t - start
        on = age >= 0
        ring[on] += np.exp(-age[on] / 3e-3) * np.sin(2 * np.pi * 2000.0 * age[on])
    burst = impulsiveness(ring + 1e-3 * np.random.default_rng(5).normal(size=t.size), FS)
    assert burst["peaks_per_s"] == pytest.approx(12.0, abs=0.5)
    assert burst["crest_factor"] > 4.0 and burst["kurtosis"] > 6.0


def test_compiled_decay_equals_mosqitos_own():
    # MoSQITo's _nl_loudness against the compiled copy, on the core loudness of a
    # rattle-like signal (a decaying 2 kHz ring, 12 impacts a second, over a tone), 0.3 s.
    import sys

    from mosqito.sq_metrics import loudness_zwtv  # noqa: F401 - loads the module
    from mosqito.sq_metrics.loudness.loudness_zwst._main_loudness import _main_loudness
    from mosqito.sq_metrics.loudness.loudness_zwtv._third_octave_levels import (
        _third_octave_levels,
    )

    from rattle_sweep.loudness_decay import MODULE, install, nl_loudness

    original = install()
    assert sys.modules[MODULE]._nl_loudness is nl_loudness
    t = np.arange(int(0.3 * FS)) / FS
    p = tone(500.0, 50.0, 0.3)
    for start in np.arange(4) / 12.0 + 0.01:
        age = t - start
        on = age >= 0
        p[on] += 0.2 * np.exp(-age[on] / 3e-3) * np.sin(2 * np.pi * 2000.0 * age[on])
    core = _main_loudness(_third_octave_levels(p, FS)[0], "free")
    np.testing.assert_allclose(nl_loudness(core), original(core), rtol=1e-12, atol=1e-15)


def test_a_short_periodic_window_gives_the_metrics_of_a_long_one():
    # 0.15 s of a periodic signal (whole periods) is repeated to 1 s: the same metrics.
    from rattle_sweep.psychoacoustics import metrics

    period = tone(200.0, 60.0, 0.15) + tone(1400.0, 50.0, 0.15)
    short = metrics(period, FS)
    long = metrics(np.tile(period, 8), FS)
    for key in ("laeq_db", "loudness_n5_sone", "sharpness_acum", "crest_factor", "kurtosis"):
        assert short[key] == pytest.approx(long[key], rel=0.02), key
