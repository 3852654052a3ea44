"""Peak identification, labelling and the resonance band of spectra (MODEL.md §8, §11).

Every mesh harmonic is also an integer crank order, and a periodic response has
only integer orders, so a label says which *source* explains a peak, in this
precedence: ``mesh`` (n × f_mesh of the wheel's meshes), ``sideband``
(n × f_mesh ± k × f_crank, k = 1, 2: the paper's 13 Hz modulation and the
firing order's), ``order`` (any integer crank order up to the analysis band),
``natural`` (within tolerance of a linearised mode), else ``unexplained``
(non-integer orders only: sub-harmonics, natural frequencies, variability).
Tolerance: half a bin for the lines (mesh, sideband, order: exact frequencies,
and the window holds whole revolutions); max(1 bin, 0.5 %) for a linearised
mode, which is an estimate. A relative tolerance for the lines would make
everything above ~1.3 kHz an order: 0.5 % exceeds half the order spacing there.

The resonance band (the paper's "band of frequencies related to contact
stiffness") is the hump of the smoothed spectral envelope, with the mesh lines
and their sidebands removed, over :data:`RESONANCE_BAND_HZ`. For the band the
sidebands are those of every excitation order as well as ±1, ±2: the input's
speed fluctuation at order k modulates the mesh phase, so n f_mesh ± k f_crank
is a mesh-driven line, not a resonance (docs/model-notes.md). A hump that does
not stand :data:`BAND_PROMINENCE` times above the envelope's median is no band.
"""

import math
from collections.abc import Iterable, Sequence

import numpy as np

from .spectra import BAND_HZ as ANALYSIS_BAND_HZ

LABELS = ("mesh", "sideband", "order", "natural", "unexplained")
SIDEBAND_ORDERS = (1, 2)
RESONANCE_BAND_HZ = (150.0, 3000.0)  # where the resonance band's centre is looked for
SMOOTHING_OCTAVES = 1.0 / 6.0  # width of the envelope's smoothing window
MASK_BINS = 2  # a Hann-windowed line spreads over ± 2 bins
BAND_PROMINENCE = 10 ** 0.5  # a band stands 10 dB above the envelope's median in the band


def max_order(crank_hz: float) -> int:
    """Highest integer crank order inside the analysis band (0-6 kHz)."""
    return int(math.floor(ANALYSIS_BAND_HZ / crank_hz))


def tolerance_hz(freq_hz: float, bin_hz: float) -> float:
    """Matching tolerance of a linearised mode: max(one bin, 0.5 % of the frequency)."""
    return max(bin_hz, 0.005 * freq_hz)


def line_tolerance_hz(bin_hz: float) -> float:
    """Matching tolerance of a mesh, sideband or order line: the nearest bin (half a bin)."""
    return 0.500001 * bin_hz


def label(freq_hz: float, bin_hz: float, mesh_hz: Iterable[float], crank_hz: float,
          natural_hz: Iterable[float] = ()) -> str:
    """Source label of a peak at ``freq_hz``."""
    tol = line_tolerance_hz(bin_hz)
    for f_mesh in mesh_hz:
        n = round(freq_hz / f_mesh)
        if n >= 1 and abs(freq_hz - n * f_mesh) <= tol:
            return "mesh"
    for f_mesh in mesh_hz:
        for k in SIDEBAND_ORDERS:
            for sign in (1, -1):
                n = round((freq_hz - sign * k * crank_hz) / f_mesh)
                if n >= 1 and abs(freq_hz - (n * f_mesh + sign * k * crank_hz)) <= tol:
                    return "sideband"
    k = round(freq_hz / crank_hz)
    if 1 <= k <= max_order(crank_hz) and abs(freq_hz - k * crank_hz) <= tol:
        return "order"
    if any(abs(freq_hz - f) <= tolerance_hz(f, bin_hz) for f in natural_hz):
        return "natural"
    return "unexplained"


def local_maxima(x: np.ndarray) -> np.ndarray:
    """Indices of the local maxima of ``x``, as ``scipy.signal.find_peaks(x)[0]``.

    A maximum is a sample, or the middle of a flat run of equal samples (the
    left one of two middles), with a smaller neighbour on each side; the ends
    never count. Written here so that a sweep worker does not import
    ``scipy.signal`` (~1 s of its start-up) for this alone.

    Parameters
    ----------
    x : ndarray (n,)

    Returns
    -------
    ndarray (k,) of intp, ascending
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError("`x` must be a 1-D array")
    n = x.size
    if n < 3:
        return np.zeros(0, np.intp)
    # Runs of equal samples (NaN equals nothing, as in scipy's comparisons).
    starts = np.flatnonzero(np.concatenate(([True], ~(x[1:] == x[:-1]))))
    ends = np.concatenate((starts[1:] - 1, [n - 1]))
    inner = (starts >= 1) & (ends <= n - 2)
    starts, ends = starts[inner], ends[inner]
    peak = (x[starts - 1] < x[starts]) & (x[ends + 1] < x[ends])
    return ((starts[peak] + ends[peak]) // 2).astype(np.intp)


def strongest_peaks(freq_hz: np.ndarray, amplitude: np.ndarray, count: int = 10,
                    fmin: float = 0.0, fmax: float = np.inf) -> np.ndarray:
    """Indices of the ``count`` strongest local maxima in [fmin, fmax], strongest first."""
    idx = local_maxima(amplitude)
    idx = idx[(freq_hz[idx] >= fmin) & (freq_hz[idx] <= fmax)]
    return idx[np.argsort(amplitude[idx])[::-1][:count]]


def labelled_peaks(freq_hz: np.ndarray, amplitude: np.ndarray, mesh_hz: Sequence[float],
                   crank_hz: float, natural_hz: Iterable[float] = (), count: int = 12,
                   fmin: float = 5.0, fmax: float = np.inf) -> list[tuple[float, float, str]]:
    """The strongest peaks with their labels: list of (freq_hz, amplitude, label)."""
    bin_hz = freq_hz[1] - freq_hz[0]
    return [(float(freq_hz[i]), float(amplitude[i]),
             label(freq_hz[i], bin_hz, mesh_hz, crank_hz, natural_hz))
            for i in strongest_peaks(freq_hz, amplitude, count, fmin, fmax)]


def mesh_line_mask(freq_hz: np.ndarray, mesh_hz: Iterable[float], crank_hz: float,
                   sideband_orders: Iterable[int] = SIDEBAND_ORDERS) -> np.ndarray:
    """True on the bins of every mesh harmonic and its ± ``sideband_orders`` sidebands."""
    freq_hz = np.asarray(freq_hz, float)
    bin_hz = freq_hz[1] - freq_hz[0]
    tol = MASK_BINS * bin_hz
    mask = np.zeros(freq_hz.size, dtype=bool)
    for f_mesh in mesh_hz:
        for shift in (0.0,) + tuple(s * k * crank_hz for k in sideband_orders for s in (1, -1)):
            n = np.maximum(1.0, np.round((freq_hz - shift) / f_mesh))
            mask |= np.abs(freq_hz - (n * f_mesh + shift)) <= tol
    return mask


def smoothed_envelope(freq_hz: np.ndarray, amplitude: np.ndarray, keep: np.ndarray,
                      octaves: float = SMOOTHING_OCTAVES) -> np.ndarray:
    """RMS amplitude over a window of ``octaves`` centred (geometrically) on each bin.

    Only the bins where ``keep`` is true count; a window with none gives 0.
    """
    freq_hz = np.asarray(freq_hz, float)
    power = np.where(keep, np.asarray(amplitude, float) ** 2, 0.0)
    cum_p = np.concatenate([[0.0], np.cumsum(power)])
    cum_n = np.concatenate([[0], np.cumsum(keep.astype(np.int64))])
    half = 2.0 ** (0.5 * octaves)
    lo = np.searchsorted(freq_hz, freq_hz / half, side="left")
    hi = np.searchsorted(freq_hz, freq_hz * half, side="right")
    count = cum_n[hi] - cum_n[lo]
    mean = np.divide(cum_p[hi] - cum_p[lo], count, out=np.zeros(freq_hz.size), where=count > 0)
    return np.sqrt(mean)


def band_sideband_orders(excitation_orders: Iterable[float] = ()) -> tuple[int, ...]:
    """Sideband orders masked for the band: ±1, ±2 and every integer excitation order."""
    ints = {int(round(k)) for k in excitation_orders if abs(k - round(k)) < 1e-9 and k >= 1}
    return tuple(sorted(set(SIDEBAND_ORDERS) | ints))


def resonance_band(freq_hz: np.ndarray, amplitude: np.ndarray, mesh_hz: Iterable[float],
                   crank_hz: float, sideband_orders: Iterable[int] = SIDEBAND_ORDERS,
                   band: tuple[float, float] = RESONANCE_BAND_HZ,
                   octaves: float = SMOOTHING_OCTAVES,
                   min_prominence: float = BAND_PROMINENCE) -> tuple[float, float, float]:
    """Centre [Hz], level and prominence of the resonance band (MODEL.md §8 v3).

    The envelope is the ``octaves``-wide (1/6 by default) RMS of the spectrum
    with the mesh lines and their ``sideband_orders`` sidebands removed,
    searched over ``band``; the centre is its maximum. Returns ``(centre_hz,
    level, prominence)``, the prominence being the level over the envelope's
    median in the band; the centre is nan when the prominence is below
    ``min_prominence`` (an amplitude ratio; :data:`BAND_PROMINENCE`, 10 dB, by
    default), or when the maximum is not one over ± two smoothing widths (a
    larger hump just past the band's edge): no hump in the band. The reading
    settings are parameters so that ``validate`` can vary them (MODEL.md §13).
    """
    freq_hz = np.asarray(freq_hz, float)
    keep = ~mesh_line_mask(freq_hz, mesh_hz, crank_hz, sideband_orders)
    env = smoothed_envelope(freq_hz, amplitude, keep, octaves)
    sel = np.nonzero((freq_hz >= band[0]) & (freq_hz <= band[1]))[0]
    if sel.size == 0 or not np.any(env[sel] > 0):
        return float("nan"), 0.0, 0.0
    best = sel[int(np.argmax(env[sel]))]
    median = float(np.median(env[sel]))
    prominence = float(env[best] / median) if median > 0 else float("inf")
    # A hump, not an edge: the maximum must hold over ± two smoothing widths (±1/3
    # octave), beyond the band's edges too, or a hump just below 150 Hz leaves its
    # flank as the "centre" at the edge.
    half = 2.0 ** (2.0 * octaves)
    lo = np.searchsorted(freq_hz, freq_hz[best] / half, side="left")
    hi = np.searchsorted(freq_hz, freq_hz[best] * half, side="right")
    is_hump = env[best] >= env[lo:hi].max() and prominence >= min_prominence
    centre = float(freq_hz[best]) if is_hump else float("nan")
    return centre, float(env[best]), prominence
