"""The forces the casing takes at the bearings, stored for the casing response (MODEL.md §12).

Per output-shaft bearing ``k`` its restoring force ``Λ_k`` (eq. 15) in the
shaft's frame (x, y), then the input shaft's bearing reaction
``F_in = −Σ_{m driven by the input} F_m`` in the global frame (x, y): the
columns of ``Outputs.casing``. Block means, like every stored channel.
"""

from .jit import kernel


@kernel
def record_casing_loads(n, block, wk, acc, out):
    """Accumulate step ``n``'s bearing forces; store their block mean when a block is done."""
    nb = wk.bearing_each.shape[0]
    for b in range(nb):
        acc[2 * b] += wk.bearing_each[b, 0]
        acc[2 * b + 1] += wk.bearing_each[b, 1]
    acc[2 * nb] += wk.input_reaction[0]
    acc[2 * nb + 1] += wk.input_reaction[1]
    if (n + 1) % block == 0:
        j = (n + 1) // block - 1
        if j < out.shape[0]:
            for c in range(acc.size):
                out[j, c] = acc[c] / block
                acc[c] = 0.0
