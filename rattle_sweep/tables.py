"""Mesh tables built once per geometry: in memory per process, on disk across runs.

A table (MODEL.md §3) depends only on the tooth geometry that shapes the
contact lines (teeth, module, angles, face width, addendum, shifts), not on
backlash, phase, lubricant or speed, so every case of a sweep over those
shares it. The disk cache sits beside Numba's (inside ``NUMBA_CACHE_DIR``,
which is keyed on the kernel sources, the compiled builder among them); each
file is named by a SHA-256 of the geometry module's source, the table size and
the exact inputs, so a change to either is a new file, never a stale one.
Files are written to a temp name and renamed (atomic): concurrent workers
building the same table both write whole files and one wins; a reader never
sees a partial one. An unreadable or unwritable cache is skipped, not an error.
"""

import hashlib
import os
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .kernels.tables import line_integral_table
from .tempfiles import temp_beside

if TYPE_CHECKING:
    from .geometry import MeshGeometry

_MEMORY: dict[str, np.ndarray] = {}  # key -> read-only table, this process
_GEOMETRY_SOURCE = (Path(__file__).resolve().parent / "geometry.py").read_bytes()
_SHAPE_FIELDS = ("teeth_driver", "teeth_driven", "normal_module", "normal_pressure_angle",
                 "helix_angle", "face_width", "addendum_coefficient", "shift_driver",
                 "shift_driven")


def cache_dir() -> Path | None:
    """Folder of the on-disk tables (None when Numba has no cache folder)."""
    base = os.environ.get("NUMBA_CACHE_DIR")
    return Path(base) / "tables" if base else None


def table_key(geom: "MeshGeometry", size: int) -> str:
    """SHA-256 of the geometry code, the size and the shape inputs of ``geom``."""
    digest = hashlib.sha256(_GEOMETRY_SOURCE)
    digest.update(str(int(size)).encode())
    for name in _SHAPE_FIELDS:
        value = getattr(geom, name)
        digest.update(f"{name}={float(value).hex()};".encode())
    return digest.hexdigest()[:32]


def build(geom: "MeshGeometry", size: int) -> np.ndarray:
    """The table of ``geom`` in compiled code (bit-identical to ``geom.line_integrals``)."""
    from .geometry import GAUSS_POINTS

    nodes, weights = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    assert nodes.size == 8  # the builder's Gauss sum is written for 8 points
    lead = geom.lead
    t = float(np.tan(geom.base_helix_angle))
    cos_b = float(np.cos(geom.base_helix_angle))
    j_max = int(np.ceil((geom.xi_end - geom.xi_start + lead) / geom.base_pitch)) + 1
    return line_integral_table(int(size), float(geom.base_pitch), float(geom.xi_start),
                               float(geom.xi_end), float(geom.xi_pitch), float(geom.loa_length),
                               cos_b, t, float(geom.face_width),
                               bool(lead > 1e-9 * geom.base_pitch), j_max, nodes, weights)


def load_array(path: Path) -> np.ndarray | None:
    """A float64 array saved by :func:`save_array`, or None if missing or unreadable."""
    try:
        array = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):
        return None
    return array if array.dtype == np.float64 else None


def save_array(path: Path, table: np.ndarray) -> None:
    """Store ``table`` at ``path`` atomically (a temp file, renamed); any OSError: skipped."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with temp_beside(path) as tmp:
            with open(tmp, "wb") as fh:  # a file object: np.save would append ".npy" to a name
                np.save(fh, table, allow_pickle=False)
            os.replace(tmp, path)
    except OSError:
        return


def cached_array(memory: dict[Any, np.ndarray], key: Hashable, path: Path | None,
                 build: Callable[[], np.ndarray],
                 usable: Callable[[np.ndarray], bool]) -> np.ndarray:
    """``memory[key]``, else the file ``path`` if ``usable``, else ``build()`` stored there.

    The array is read-only and kept in ``memory`` (this process); ``path`` None
    (no cache folder) builds without storing.
    """
    array = memory.get(key)
    if array is not None:
        return array
    array = load_array(path) if path is not None and path.exists() else None
    if array is None or not usable(array):
        array = build()
        if path is not None:
            save_array(path, array)
    array.flags.writeable = False
    memory[key] = array
    return array


def mesh_table(geom: "MeshGeometry", size: int) -> np.ndarray:
    """The (read-only) table of ``geom``: from memory, else disk, else built and stored."""
    key = table_key(geom, size)
    folder = cache_dir()
    return cached_array(_MEMORY, key, folder / f"{key}.npy" if folder else None,
                        lambda: build(geom, size), lambda table: table.shape[0] == size)
