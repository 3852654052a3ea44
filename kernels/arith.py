"""Exact floating-point helpers that spare the time loop a library call."""

from typing import Any

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .jit import kernel

_EXACT_QUOTIENT = 2.0**52  # below it, trunc(a / b) is the true quotient or one too far


@intrinsic
def fma(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
    """``a * b + c`` rounded once (LLVM's ``llvm.fma``: one instruction on FMA hardware)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        double = ir.DoubleType()
        fnty = ir.FunctionType(double, [double, double, double])
        return builder.call(cgutils.get_or_insert_function(builder.module, fnty, "llvm.fma.f64"),
                            args)

    return sig, codegen


@kernel(inline="always")
def floor_mod(a: float, b: float, inv_b: float) -> float:
    """``a % b`` for ``b > 0`` with ``inv_b = 1 / b``, bit for bit as Python's ``%``.

    Numba lowers ``%`` to ``fmod`` (a call into its helper library, ~11 % of a
    transaxle step for the 14 mesh offsets) and Python's sign fix-up; this is
    the same result without the call. ``t = trunc(a · inv_b)`` is the true
    quotient or, next to an integer, one off either way, and ``r = a − t b`` by
    one FMA is then exact: ``a`` and ``t b`` are multiples of ``ulp(b)`` (or
    Sterbenz's lemma holds, for ``|a| < b``), and ``|r| < 2b``.
    * One too near zero: ``|r| ≥ b``, redone with the next quotient.
    * One too far: ``r`` is the remainder minus ``b`` (for ``a > 0``), which the
      fix-up below turns back exactly; for ``a < 0`` it is already Python's
      ``fmod + b``, exactly representable, so Python's rounded sum is the same.
    The fix-up is Python's: a remainder of the wrong sign gets ``b`` added, a zero
    one is ``+0.0``. Quotients beyond 2^52 and NaN or infinite operands take the
    library's path.
    """
    t = np.trunc(a * inv_b)
    if not abs(t) < _EXACT_QUOTIENT:
        return a % b
    r: float = fma(-t, b, a)  # type: ignore[call-arg]  # Numba's intrinsic: its stub counts typingctx
    if abs(r) >= b:
        t += 1.0 if a > 0.0 else -1.0
        r = fma(-t, b, a)
    if r == 0.0:
        return 0.0
    if r < 0.0:
        r += b
    return r
