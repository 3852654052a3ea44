"""Peak identification and labelling of amplitude spectra (MODEL.md §8, §11).

Every mesh harmonic is also an integer crank order, and a periodic response has
only integer orders, so a label says which *source* explains a peak, in this
precedence: ``mesh`` (n × f_mesh of the wheel's meshes), ``sideband``
(n × f_mesh ± k × f_crank, k = 1, 2: the paper's 13 Hz modulation and the
firing order's), ``order`` (k × f_crank up to twice the highest excitation
order), ``natural`` (within tolerance of a linearised mode), else
``unexplained``. Tolerance: max(1 bin, 0.5 %).
"""

import numpy as np
from scipy.signal import find_peaks

LABELS = ("mesh", "sideband", "order", "natural", "unexplained")
SIDEBAND_ORDERS = (1, 2)


def tolerance_hz(freq_hz, bin_hz):
    """Matching tolerance: max(one bin, 0.5 % of the frequency)."""
    return max(bin_hz, 0.005 * freq_hz)


def label(freq_hz, bin_hz, mesh_hz, crank_hz, max_order, natural_hz=()):
    """Source label of a peak at ``freq_hz``."""
    tol = tolerance_hz(freq_hz, bin_hz)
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
    if 1 <= k <= max_order and abs(freq_hz - k * crank_hz) <= tol:
        return "order"
    if any(abs(freq_hz - f) <= tolerance_hz(f, bin_hz) for f in natural_hz):
        return "natural"
    return "unexplained"


def strongest_peaks(freq_hz, amplitude, count=10, fmin=0.0, fmax=np.inf):
    """Indices of the ``count`` strongest local maxima in [fmin, fmax], strongest first."""
    idx, _ = find_peaks(amplitude)
    idx = idx[(freq_hz[idx] >= fmin) & (freq_hz[idx] <= fmax)]
    return idx[np.argsort(amplitude[idx])[::-1][:count]]


def labelled_peaks(freq_hz, amplitude, mesh_hz, crank_hz, max_order, natural_hz=(), count=12,
                   fmin=5.0, fmax=np.inf):
    """The strongest peaks with their labels: list of (freq_hz, amplitude, label)."""
    bin_hz = freq_hz[1] - freq_hz[0]
    return [(float(freq_hz[i]), float(amplitude[i]),
             label(freq_hz[i], bin_hz, mesh_hz, crank_hz, max_order, natural_hz))
            for i in strongest_peaks(freq_hz, amplitude, count, fmin, fmax)]


def impact_band(freq_hz, amplitude, mesh_hz, crank_hz, max_order, band=(100.0, 3000.0)):
    """The impact band: strongest unexplained peak, and the centroid of what remains.

    Returns ``(peak_hz, peak_amplitude, centroid_hz)``; the centroid is over the
    band with every mesh, sideband and order line (± tolerance) removed.
    """
    bin_hz = freq_hz[1] - freq_hz[0]
    sel = (freq_hz >= band[0]) & (freq_hz <= band[1])
    peak_hz, peak_amp = float("nan"), 0.0
    for i in strongest_peaks(freq_hz, amplitude, 200, *band):
        if label(freq_hz[i], bin_hz, mesh_hz, crank_hz, max_order) == "unexplained":
            peak_hz, peak_amp = float(freq_hz[i]), float(amplitude[i])
            break
    keep = np.array([label(f, bin_hz, mesh_hz, crank_hz, max_order) == "unexplained"
                     for f in freq_hz[sel]], dtype=bool)
    f, a = freq_hz[sel][keep], amplitude[sel][keep]
    centroid = float(np.sum(f * a) / np.sum(a)) if a.size and np.sum(a) > 0 else float("nan")
    return peak_hz, peak_amp, centroid
