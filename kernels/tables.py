"""Compiled builder of a mesh's line-integral table (MODEL.md §3).

The same arithmetic as ``rattle_sweep.geometry.MeshGeometry.line_integrals``
(the numpy reference), operation for operation and in the same order, the
8-point Gauss sums included (numpy's pairwise order for 8 terms), so the table
is bit-identical to the reference (tests/test_tables.py), ~40× faster.
"""

import numpy as np

from .jit import kernel
from .layout import TABLE_COLUMNS

N_COLUMNS = len(TABLE_COLUMNS)


@kernel
def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


@kernel
def _sum8(v: np.ndarray) -> float:
    """``((v0 + v1) + (v2 + v3)) + ((v4 + v5) + (v6 + v7))``: numpy's order for 8 terms."""
    return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]))


@kernel
def line_integral_table(size: int, base_pitch: float, xi_start: float, xi_end: float,
                        xi_pitch: float, loa_length: float, cos_b: float, tan_b: float,
                        face_width: float, helical: bool, j_max: int, nodes: np.ndarray,
                        weights: np.ndarray) -> np.ndarray:
    """Line integrals at ``size`` offsets ``k p_bt / size`` -> ``(size, N_COLUMNS)``.

    ``helical`` false: spur, the whole line at one ξ. ``nodes, weights``: the
    8-point Gauss-Legendre rule on [-1, 1].
    """
    out = np.zeros((size, N_COLUMNS))
    g = nodes.size
    vals = np.empty((7, g))
    step = base_pitch / size
    b = face_width
    for k in range(size):
        off = k * step
        for j in range(-j_max, j_max + 1):
            xi0 = (xi_start + off) + j * base_pitch
            for side in range(2):
                if helical:
                    z_lo = _clip((xi_start - xi0) / tan_b, 0.0, b)
                    z_hi = _clip((xi_end - xi0) / tan_b, 0.0, b)
                    z_p = _clip((xi_pitch - xi0) / tan_b, z_lo, z_hi)
                    z_a, z_b = (z_lo, z_p) if side == 0 else (z_p, z_hi)
                else:
                    inside = xi0 >= xi_start and xi0 <= xi_end
                    below = xi0 < xi_pitch
                    z_full = b if inside else 0.0
                    z_a = 0.0
                    if side == 0:
                        z_b = z_full if below else 0.0
                    else:
                        z_b = 0.0 if below else z_full
                half = 0.5 * (z_b - z_a)
                mid = (z_a + z_b) * 0.5
                for q in range(g):
                    z = mid + half * nodes[q]
                    xi = _clip(xi0 + z * tan_b, xi_start, xi_end)
                    rho_p = xi
                    rho_w = loa_length - xi
                    r_eq = rho_p * rho_w / ((rho_p + rho_w) * cos_b)
                    sq = np.sqrt(r_eq)
                    w = weights[q]
                    vals[0, q] = 1.0 * w
                    vals[1, q] = (r_eq * rho_p) * w
                    vals[2, q] = (r_eq * rho_w) * w
                    vals[3, q] = (r_eq * sq) * w
                    vals[4, q] = ((sq * rho_w) * rho_p) * w
                    vals[5, q] = (sq * (rho_w * rho_w)) * w
                    vals[6, q] = (sq * (rho_p * rho_p)) * w
                scale = half / cos_b
                for c in range(4):
                    out[k, c] += _sum8(vals[c]) * scale
                col = 4 if side == 0 else 7
                for c in range(3):
                    out[k, col + c] += _sum8(vals[4 + c]) * scale
    return out
