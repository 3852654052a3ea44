"""Anti-alias decimation and amplitude spectra (MODEL.md §8).

The kernel stores block means at >= 48 kHz; spectra are computed after a
linear-phase FIR low-pass and decimation to the analysis band (0-6 kHz, like
the paper's 12 kHz acquisition). Picking every n-th sample would fold mesh
harmonics and impacts from far above into the band.
"""

import hashlib
import math
from pathlib import Path

import numpy as np

BAND_HZ = 6000.0
MIN_DECIMATED_RATE_HZ = 12_000.0
STOPBAND_DB = 90.0
_TAPS: dict[tuple, np.ndarray] = {}  # key -> read-only taps, this process
_SOURCE = Path(__file__).resolve().read_bytes()  # the filter's design is in this file


def decimation_factor(rate_hz: float) -> int:
    """Largest integer factor keeping the decimated rate >= 12 kHz."""
    return max(1, int(math.floor(rate_hz / MIN_DECIMATED_RATE_HZ)))


def antialias_taps(rate_hz: float, factor: int) -> np.ndarray:
    """Kaiser FIR passing 0-6 kHz and stopping what would alias into it (read-only).

    Designed once per rate and factor: kept in memory per process and on disk
    beside the mesh tables (:func:`rattle_sweep.tables.cache_dir`), because
    importing ``scipy.signal`` to design it is ~1 s of every worker's start-up,
    against ~1 s for a whole case. The file's name is a hash of this module's
    source, SciPy's version and the inputs: a change to any is a new file.
    """
    import scipy  # the top-level package only (~10 ms): its version keys the file

    from . import tables

    digest = hashlib.sha256(_SOURCE)
    digest.update(f"{scipy.__version__};{float(rate_hz).hex()};{int(factor)}".encode())
    key = digest.hexdigest()[:32]
    folder = tables.cache_dir()
    return tables.cached_array(_TAPS, key, folder / f"taps-{key}.npy" if folder else None,
                               lambda: design_taps(rate_hz, factor), lambda taps: taps.ndim == 1)


def design_taps(rate_hz: float, factor: int) -> np.ndarray:
    """The FIR of :func:`antialias_taps`, designed with ``scipy.signal`` (uncached)."""
    from scipy import signal  # lazily: its import is ~1 s

    new_rate = rate_hz / factor
    stop = new_rate - BAND_HZ  # anything above folds below 6 kHz after decimation
    width = (stop - BAND_HZ) / (0.5 * rate_hz)
    numtaps, beta = signal.kaiserord(STOPBAND_DB, width)
    numtaps |= 1  # odd: integer group delay, linear phase
    cutoff = 0.5 * (BAND_HZ + stop)
    return signal.firwin(numtaps, cutoff, window=("kaiser", beta), fs=rate_hz)


def decimate(x: np.ndarray, rate_hz: float) -> tuple[np.ndarray, float]:
    """Low-pass and decimate ``x`` (samples along axis 0). Returns ``(y, new_rate_hz)``."""
    factor = decimation_factor(rate_hz)
    if factor == 1:
        return np.asarray(x, float), rate_hz
    from scipy import signal

    taps = antialias_taps(rate_hz, factor)
    y = signal.resample_poly(np.asarray(x, float), 1, factor, axis=0, window=taps,
                             padtype="line")
    return y, rate_hz / factor


def decimate_window(x: np.ndarray, rate_hz: float, start: int,
                    count: int) -> tuple[np.ndarray, float]:
    """Samples ``start .. start + count - 1`` of :func:`decimate` ``(x, rate_hz)``.

    Bit-identical to slicing the whole decimated record (compiled, only the
    outputs asked for). Returns ``(y, new_rate_hz)``.
    """
    factor = decimation_factor(rate_hz)
    x = np.ascontiguousarray(x, dtype=float)
    if factor == 1:
        return x[start:start + count].copy(), rate_hz
    from .kernels.decimate import decimate_outputs

    taps = antialias_taps(rate_hz, factor)
    # resample_poly's alignment: the filter zero-padded in front so that output
    # samples sit at its centre, and the padded filter's delay removed.
    half_len = (taps.size - 1) // 2
    n_pre_pad = factor - half_len % factor
    n_pre_remove = (half_len + n_pre_pad) // factor
    n_out = -(-x.shape[0] // factor)
    count = max(0, min(count, n_out - start))
    y = decimate_outputs(x, taps, factor, start, count, n_pre_remove * factor - n_pre_pad)
    return y, rate_hz / factor


def amplitude_spectrum(x: np.ndarray, rate_hz: float,
                       band_hz: float = BAND_HZ) -> tuple[np.ndarray, np.ndarray]:
    """Hann-windowed amplitude spectrum: a pure tone of amplitude A reads A.

    Parameters
    ----------
    x : ndarray (n,) or (n, k)
    rate_hz : float

    Returns
    -------
    freq_hz : ndarray (m,)  up to ``band_hz``
    amplitude : ndarray (m,) or (m, k), in the unit of ``x``
    """
    x = np.asarray(x, float)
    n = x.shape[0]
    window = np.hanning(n + 2)[1:-1]  # no zero end points
    shape = (n,) + (1,) * (x.ndim - 1)
    xw = (x - x.mean(axis=0)) * window.reshape(shape)
    spec = np.abs(np.fft.rfft(xw, axis=0)) * (2.0 / window.sum())
    freq = np.fft.rfftfreq(n, 1.0 / rate_hz)
    keep = freq <= band_hz
    return freq[keep], spec[keep]


def welch_psd(x: np.ndarray, rate_hz: float,
              segment_s: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """Welch power spectral density [unit^2/Hz] with Hann segments."""
    from scipy import signal

    nper = min(len(x), int(segment_s * rate_hz))
    return signal.welch(x, fs=rate_hz, window="hann", nperseg=nper, axis=0)


def to_db(amplitude: np.ndarray | float, reference: float = 1e-6) -> np.ndarray:
    """Amplitude in dB re ``reference`` (1e-6 m/s^2 by default)."""
    return 20.0 * np.log10(np.maximum(amplitude, 1e-300) / reference)
