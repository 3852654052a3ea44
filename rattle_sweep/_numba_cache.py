"""Key Numba's on-disk cache on the kernel sources.

Numba's cache only notices changes to the file that defines a function, not to
functions it imports from other files, so a changed helper in ``kernels/``
could be served stale machine code. Every kernel source is hashed and the
cache lives in a directory named after the hash. This must run before Numba is
imported anywhere, which is why ``rattle_sweep/__init__`` imports it first.
"""

import hashlib
import os
import shutil
import time
from pathlib import Path
from typing import Any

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


PRUNE_AFTER_S = 30 * 86400.0  # a cache of other kernel sources unused this long goes


def configure() -> str:
    """Point ``NUMBA_CACHE_DIR`` at the hash-keyed directory unless the user set it.

    The directory's time stamp is its last use; caches of other kernel sources
    (older versions, other checkouts) unused for :data:`PRUNE_AFTER_S` are removed.
    """
    if "NUMBA_CACHE_DIR" not in os.environ:
        root = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "rattle-sweep"
        current = root / f"numba-{kernel_source_hash()}"
        os.environ["NUMBA_CACHE_DIR"] = str(current)
        prune(root, current)
    return os.environ["NUMBA_CACHE_DIR"]


def prune(root: Path, current: Path, now: float | None = None) -> list[Path]:
    """Mark ``current`` used now; remove the other ``numba-*`` caches unused for long."""
    now = time.time() if now is None else now
    try:
        if current.is_dir():
            os.utime(current, (now, now))
        stale = [p for p in root.glob("numba-*")
                 if p != current and p.is_dir() and now - p.stat().st_mtime > PRUNE_AFTER_S]
    except OSError:  # a read-only or vanished cache root: nothing to tidy
        return []
    for path in stale:
        shutil.rmtree(path, ignore_errors=True)  # another process may be removing it too
    return stale


def is_cached(dispatcher: Any) -> bool:
    """Whether Numba's on-disk cache holds machine code of ``dispatcher`` for this machine.

    The same test Numba makes before it loads: the function's cache index is
    fresh (its source stamp and Numba's version match) and has an entry for
    this CPU target and this bytecode. Loads nothing and compiles nothing
    (~1 ms). Anything unexpected (no cache, another Numba's layout) reads as
    not cached, which only costs a compilation.
    """
    try:
        cache = dispatcher._cache
        index = cache._cache_file._load_index()
        code = hashlib.sha256(dispatcher.py_func.__code__.co_code).hexdigest()
        magic = dispatcher.targetctx.codegen().magic_tuple()
        return any(key[1] == magic and key[2][0] == code for key in index)
    except Exception:  # noqa: BLE001 - a private interface: when in doubt, compile
        return False
