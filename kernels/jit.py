"""The single decorator policy for every kernel.

``cache=True`` so a sweep's workers load machine code from disk instead of
compiling; ``fastmath=False`` because the kernels test for NaN and rely on IEEE
semantics; ``error_model="numpy"`` so a division by zero gives inf/NaN (caught
by the status checks) instead of a Python exception inside a compiled loop.
"""

from typing import Any

from numba import njit


def kernel(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit`` with the project's policy (see the module docstring)."""
    options: dict[str, Any] = {"cache": True, "fastmath": False, "error_model": "numpy",
                               "nogil": True}
    options.update(kwargs)
    if args and callable(args[0]):
        return njit(**options)(args[0])
    return njit(*args, **options)
