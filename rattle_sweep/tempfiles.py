"""Hidden temp files beside their destination, removed on any error or interrupt.

``tempfile.mkstemp`` creates its file before its caller learns the name: a
Ctrl-C or SIGTERM handled just after the creation (Python runs signal handlers
between bytecodes, inside mkstemp too) leaves a file nobody removes. Here the
name is chosen first and the file then created exclusively, so whatever
interrupts, the name of anything created is known and removed.
"""

import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ATTEMPTS = 100  # names tried before giving up (each a 64-bit random name)


@contextmanager
def temp_beside(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A new empty file ``.<stem>.<random>.tmp`` beside ``path`` (mode 0600), as a Path.

    Removed if the block raises anything (KeyboardInterrupt included); a block
    that renames it over ``path`` leaves nothing behind.
    """
    path = Path(path)
    tmp = None  # the name of the file this call made (or is making)
    try:
        for _ in range(ATTEMPTS):
            tmp = path.parent / f".{path.stem}.{secrets.token_hex(8)}.tmp"
            try:
                os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
                break
            except FileExistsError:
                tmp = None  # another writer's file: never ours to remove
        else:
            raise FileExistsError(f"no free temporary name beside {path}")
        yield tmp
    except BaseException:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        raise
