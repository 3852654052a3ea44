"""Rolling-bearing restoring force (MODEL.md §6, eqs. 10-15)."""

from .jit import kernel

EXPONENT = 1.11


@kernel
def bearing_force(d: float, stiffness: float, clearance: float) -> float:
    """Restoring force along one direction [N] for a displacement ``d`` [m].

    ``Λ = sign(d) K (|d| − Δ)^{1.11}`` beyond the radial clearance ``Δ`` [m], else 0;
    ``K`` in N/m^1.11. It is the force the bearing takes, subtracted in eq. (8).
    """
    excess = abs(d) - clearance
    if excess <= 0.0:
        return 0.0
    f = stiffness * excess**EXPONENT
    return f if d > 0.0 else -f


@kernel
def bearing_tangent_stiffness(d: float, stiffness: float, clearance: float) -> float:
    """``dΛ/dd = 1.11 K (|d| − Δ)^{0.11}`` [N/m] (0 inside the clearance)."""
    excess = abs(d) - clearance
    if excess <= 0.0:
        return 0.0
    return EXPONENT * stiffness * excess ** (EXPONENT - 1.0)
