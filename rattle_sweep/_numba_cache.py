"""Key Numba's on-disk cache on the kernel sources.

Numba's cache only notices changes to the file that defines a function, not to
functions it imports from other files, so a changed helper in ``kernels/``
could be served stale machine code. Every kernel source is hashed and the
cache lives in a directory named after the hash. This must run before Numba is
imported anywhere, which is why ``rattle_sweep/__init__`` imports it first.
"""

import hashlib
import os
from pathlib import Path

KERNEL_DIR = Path(__file__).resolve().parent.parent / "kernels"


def kernel_source_hash() -> str:
    """Return a short SHA-256 of every ``kernels/*.py`` file (name and bytes)."""
    digest = hashlib.sha256()
    kernel_dir = KERNEL_DIR
    if not kernel_dir.is_dir():  # installed non-editable: kernels live in the package
        kernel_dir = Path(__file__).resolve().parent / "kernels"
    for path in sorted(kernel_dir.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def configure() -> str:
    """Point ``NUMBA_CACHE_DIR`` at the hash-keyed directory unless the user set it."""
    if "NUMBA_CACHE_DIR" not in os.environ:
        base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
        os.environ["NUMBA_CACHE_DIR"] = str(base / "rattle-sweep" / f"numba-{kernel_source_hash()}")
    return os.environ["NUMBA_CACHE_DIR"]
