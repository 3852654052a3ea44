"""Compiled polyphase FIR decimation of a window of samples (used by ``rattle_sweep.spectra``).

The same sums as ``scipy.signal.resample_poly(x, 1, down, axis=0, window=taps,
padtype="line")`` (scipy's ``upfirdn``: each output a sequential sum over the
taps in ascending input order; beyond the record's ends the line through its
first and last samples), but only for the outputs asked for and with the
channels side by side in the inner loop: bit-identical to scipy's outputs
(tests/test_spectra.py) at a fraction of the cost, since the analysis window
is two thirds of the record.
"""

import numpy as np

from .jit import kernel


@kernel
def _extended(x: np.ndarray, j: int, c: int, slope: np.ndarray) -> float:
    """Sample ``j`` of channel ``c``, extended beyond the ends along the end-to-end line."""
    n = x.shape[0]
    if j < 0:
        return x[0, c] + j * slope[c]
    if j >= n:
        return x[n - 1, c] + (j - n + 1) * slope[c]
    return x[j, c]


@kernel
def decimate_outputs(x: np.ndarray, taps: np.ndarray, down: int, first: int, count: int,
                     offset: int) -> np.ndarray:
    """Outputs ``first .. first + count - 1`` of the decimated ``x`` (n, k).

    Output ``i`` is ``Σ_m x[(i + offset) down − m] taps[m]`` summed from the
    largest ``m`` down (ascending input index), starting from zero. ``offset``:
    the filter's delay compensation in output samples, in input samples shifted
    by the zero padding (see ``spectra.decimate_window``).
    """
    n, k = x.shape
    nt = taps.size
    out = np.zeros((count, k))
    slope = np.empty(k)
    for c in range(k):
        slope[c] = (x[n - 1, c] - x[0, c]) / (n - 1)
    acc = np.empty(k)
    for i in range(count):
        base = (first + i) * down + offset
        lo = base - (nt - 1)
        for c in range(k):
            acc[c] = 0.0
        if lo >= 0 and base < n:  # inside the record: no extension
            for jj in range(lo, base + 1):
                h = taps[base - jj]
                for c in range(k):
                    acc[c] = acc[c] + x[jj, c] * h
        else:
            for jj in range(lo, base + 1):
                h = taps[base - jj]
                for c in range(k):
                    acc[c] = acc[c] + _extended(x, jj, c, slope) * h
        for c in range(k):
            out[i, c] = acc[c]
    return out


@kernel
def gather_channels(wheel: np.ndarray, shaft: np.ndarray, wheel_idx: np.ndarray,
                    wheel_ch: np.ndarray, wheel_scale: np.ndarray, shaft_idx: np.ndarray,
                    shaft_ch: np.ndarray, extra: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The series to decimate, ``(len(rows), k)``: wheel, shaft, then ``extra`` channels.

    Wheel channels are scaled; ``extra`` (``(n, e)``) holds the input shaft's
    and the casing's, appended as they are.

    ``rows``: the record's sample indices to copy (the window with the filter's
    reach, and the first sample, which the end-to-end line needs). A scale of
    1.0 copies the sample exactly; others multiply it as numpy would.
    """
    kw = wheel_idx.size
    ks = kw + shaft_idx.size
    out = np.empty((rows.size, ks + extra.shape[1]))
    for r in range(rows.size):
        j = rows[r]
        for c in range(kw):
            out[r, c] = wheel[j, wheel_idx[c], wheel_ch[c]] * wheel_scale[c]
        for c in range(shaft_idx.size):
            out[r, kw + c] = shaft[j, shaft_idx[c], shaft_ch[c]]
        for c in range(extra.shape[1]):
            out[r, ks + c] = extra[j, c]
    return out
