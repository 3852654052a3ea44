"""Psychoacoustic and impulsiveness metrics of a sound pressure signal [Pa] (MODEL.md §14).

Loudness (ISO 532-1, Zwicker, time-varying), sharpness (DIN 45692) and
roughness (Daniel & Weber) come from MoSQITo, never re-derived here. The
A-weighted level uses the IEC 61672-1 weighting (its analytic pole formula,
applied in the frequency domain: the analysed window is periodic). Crest
factor, kurtosis and the rate of envelope peaks are the impulsiveness measures
of rattle studies.

Free field throughout (a listener at a distance from the radiator).
"""

import math

import numpy as np

P_REF_PA = 2e-5
FIELD = "free"
# An envelope peak counts as an impulse when it stands this far above its
# surroundings (scipy's prominence) in units of the signal's RMS, at least
# PEAK_SPACING_S apart (a rattle impact rings ~5-10 ms in 2 %-damped casing modes).
# The envelope is smoothed over longer than one mesh period at idle (35 teeth at
# 13.3 Hz: 2.1 ms), so that a steady mesh whine, whose envelope beats at the mesh
# frequency, counts no impulse.
PEAK_PROMINENCE_RMS = 2.0
PEAK_SPACING_S = 5e-3
ENVELOPE_SMOOTH_S = 2.5e-3
# The time-varying loudness settles in ~0.1 s (its temporal masking); N5 and
# the mean leave that start out.
LOUDNESS_SETTLE_S = 0.2
# The metrics need some length (roughness: 200 ms frames; loudness: its settling).
# A shorter analysis window is repeated whole up to this length: the window is a
# whole number of crank revolutions of a periodic response (with cycle-to-cycle
# variability it is not periodic, and a repeat clicks once per window: use
# windows of at least this length there).
MIN_METRIC_S = 1.0
METRIC_COLUMNS = ("laeq_db", "loudness_n5_sone", "loudness_mean_sone", "sharpness_acum",
                  "roughness_asper", "crest_factor", "kurtosis", "peaks_per_s")


def a_weighting_db(freq_hz: np.ndarray) -> np.ndarray:
    """A-weighting [dB] at ``freq_hz`` (IEC 61672-1 eq. E.6, normalised to 0 dB at 1 kHz)."""
    f2 = np.asarray(freq_hz, float) ** 2
    f1, f2p, f3, f4 = 20.598997, 107.65265, 737.86223, 12194.217
    with np.errstate(divide="ignore"):
        ra = (f4**2 * f2**2) / ((f2 + f1**2) * np.sqrt((f2 + f2p**2) * (f2 + f3**2))
                                * (f2 + f4**2))
        return 20.0 * np.log10(ra) + 2.0


def laeq_db(p_pa: np.ndarray, fs_hz: float) -> float:
    """A-weighted equivalent continuous level [dB re 20 µPa] of ``p_pa`` (n,)."""
    p = np.asarray(p_pa, float)
    spec = np.fft.rfft(p - p.mean())
    gain = 10.0 ** (a_weighting_db(np.fft.rfftfreq(p.size, 1.0 / fs_hz)) / 20.0)
    gain[0] = 0.0
    weighted = np.fft.irfft(spec * gain, n=p.size)
    ms = float(np.mean(weighted**2))
    return 10.0 * math.log10(ms / P_REF_PA**2) if ms > 0.0 else -math.inf


def impulsiveness(p_pa: np.ndarray, fs_hz: float) -> dict[str, float]:
    """Crest factor, kurtosis (Pearson: 3 for Gaussian noise) and envelope peaks per second."""
    from scipy.signal import find_peaks, hilbert
    from scipy.stats import kurtosis

    p = np.asarray(p_pa, float)
    p = p - p.mean()
    rms = float(np.sqrt(np.mean(p**2)))
    if rms == 0.0:
        return {"crest_factor": math.nan, "kurtosis": math.nan, "peaks_per_s": 0.0}
    envelope = np.abs(hilbert(p))
    width = max(1, int(round(ENVELOPE_SMOOTH_S * fs_hz)))
    envelope = np.convolve(envelope, np.ones(width) / width, mode="same")
    found, _ = find_peaks(envelope, prominence=PEAK_PROMINENCE_RMS * rms,
                          distance=max(1, int(PEAK_SPACING_S * fs_hz)))
    return {"crest_factor": float(np.abs(p).max() / rms),
            "kurtosis": float(kurtosis(p, fisher=False)),
            "peaks_per_s": found.size * fs_hz / p.size}


def loudness(p_pa: np.ndarray, fs_hz: float) -> tuple[float, float]:
    """ISO 532-1 time-varying loudness: ``(N5, mean)`` [sone] after the first 0.2 s.

    MoSQITo's, with its nonlinear decay compiled (:mod:`rattle_sweep.loudness_decay`).
    """
    from mosqito.sq_metrics import loudness_zwtv

    from .loudness_decay import install

    install()
    n_t, _, _, t = loudness_zwtv(np.asarray(p_pa, float), fs_hz, field_type=FIELD)
    keep = n_t[np.asarray(t) >= min(LOUDNESS_SETTLE_S, 0.5 * t[-1])]
    return float(np.percentile(keep, 95)), float(np.mean(keep))


def sharpness(p_pa: np.ndarray, fs_hz: float) -> float:
    """DIN 45692 sharpness [acum] (stationary, from ISO 532-1 loudness)."""
    from mosqito.sq_metrics import sharpness_din_st

    return float(sharpness_din_st(np.asarray(p_pa, float), fs_hz, weighting="din",
                                  field_type=FIELD))


def roughness(p_pa: np.ndarray, fs_hz: float) -> float:
    """Daniel & Weber roughness [asper], the mean over its 200 ms frames."""
    from mosqito.sq_metrics import roughness_dw

    r, _, _, _ = roughness_dw(np.asarray(p_pa, float), fs_hz, overlap=0.0)
    return float(np.mean(r))


def repeated(p_pa: np.ndarray, fs_hz: float, min_s: float = MIN_METRIC_S) -> np.ndarray:
    """``p_pa`` repeated whole until it lasts at least ``min_s`` (itself if it does)."""
    p = np.asarray(p_pa, float)
    need = int(math.ceil(min_s * fs_hz / max(p.size, 1)))
    return np.tile(p, need) if need > 1 else p


def metrics(p_pa: np.ndarray, fs_hz: float) -> dict[str, float]:
    """Every :data:`METRIC_COLUMNS` value of one pressure signal ``p_pa`` (n,) [Pa].

    A signal shorter than :data:`MIN_METRIC_S` is first :func:`repeated`.
    """
    p_pa = repeated(p_pa, fs_hz)
    n5, mean = loudness(p_pa, fs_hz)
    return {"laeq_db": laeq_db(p_pa, fs_hz), "loudness_n5_sone": n5,
            "loudness_mean_sone": mean, "sharpness_acum": sharpness(p_pa, fs_hz),
            "roughness_asper": roughness(p_pa, fs_hz), **impulsiveness(p_pa, fs_hz)}


__all__ = ["METRIC_COLUMNS", "a_weighting_db", "laeq_db", "impulsiveness", "loudness",
           "sharpness", "roughness", "metrics"]
