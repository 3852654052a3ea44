"""Eq. (2) and eq. (4) (MODEL.md §5) against independent solutions of the Reynolds equation.

Rigid, iso-viscous cylinder of radius ``R`` near a plane, with the *exact parabolic* film
``h(x) = h0 + x²/(2R)`` (the standard line-contact film, for which the coefficients 4, 3√2π and
π/√2 are exact; the exact circle would only reach them as ``h0/R → 0``). The 1-D Reynolds equation
with ``u`` the mean surface speed ``(u1 + u2)/2`` is

    d/dx(h³ dp/dx) = 12 η u dh/dx + 12 η ∂h/∂t.

Non-dimensional form: ``x = b X`` with ``b = sqrt(2 R h0)``, ``h = h0 H``, ``H = 1 + X²``.

* Rolling: ``p = (12 η u b / h0²) P`` and ``d/dX(H³ P') = H'``, so the load per length is
  ``w = 12 η u b²/h0² ∫P dX = 24 η u R/h0 · I_roll`` (eq. 2 needs ``24 I_roll = 4``).
* Squeeze (``ḣ = -V``): ``p = (12 η V b²/h0³) P`` and ``d/dX(H³ P') = -1``, so
  ``w = 12 η V (2R/h0)^{3/2} I_sq`` (eq. 2 needs ``24√2 I_sq = 3√2π``).
* Couette shear over the inlet: ``f = η u_s b/h0 ∫_{-∞}^0 dX/H`` (eq. 4 needs ``√2 ∫ = π/√2``).

Two independent numerical routes are used for the loads:

``quad``  the once-integrated equation ``H³ P' = H − H_m`` (rolling) or ``H³ P' = −X``
          (squeeze), with ``H_m`` fixed numerically by ``P(−∞) = P(+∞) = 0``, and the load
          by parts, ``∫P dX = −∫X P' dX``; every integral is ``scipy.integrate.quad`` over the
          infinite range (smooth rational integrands, QAGI error ~1e-15), so the tolerance is
          ``QUAD_RTOL = 1e-9``.
``fd``    a conservative finite-volume solution of the second-order equation itself on
          ``X ∈ [−L, L]``, ``L = 1e4``, with ``p = 0`` at both ends, on a sinh-stretched grid
          (uniform in ``s``, ``X = L sinh(c s)/sinh(c)``, ``c = asinh L``; ``ΔX ≈ 0.01`` at
          the contact for ``n = 2000``, coarse far out), then Richardson extrapolation of the
          ``O(Δs²)`` trapezoid load from ``n`` and ``2n`` cells (measured residual 2e-10).
          Truncating the domain costs ``≈ 3/L² = 3e-8`` relative on the rolling load
          (``P ~ 1/(3|X|³)`` is cut at ``|X| = L``; the measured error is exactly this) and
          ``~L⁻³`` on the squeeze load. Hence ``FD_RTOL = 1e-6``: 30x above the error budget,
          and five orders of magnitude below any plausible coefficient error (4.9 vs 4 is 22 %).

Half-Sommerfeld: the full-Sommerfeld (antisymmetric) solution with negative pressures set to zero;
the positive part is the inlet half ``X < 0`` (checked), the same half eq. (4) integrates over.

For information (not asserted: no films.py coefficient depends on it), Swift-Stieber/Reynolds
cavitation (``P = P' = 0`` at the film rupture ``X_c``, solved with brentq on the same ``quad``
pressure) gives ``X_c = 0.475130``, ``H_m = H(X_c) = 1.225748`` and a rolling coefficient
``24 I_roll = 4.894968`` (Martin's 2.4474 per ``u1 + u2``), i.e. the "4.9" of MODEL.md §5,
against ``4.000000`` for half-Sommerfeld.
"""

import functools
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import solve_banded

from rattle_sweep.kernels import films

QUAD_RTOL = 1e-9
FD_RTOL = 1e-6
FD_HALF_LENGTH = 1e4
FD_CELLS = 2000

INF = np.inf
QUAD_OPTS = {"epsabs": 0.0, "epsrel": 1e-12, "limit": 200}

ETA = 0.04  # Pa s, a gear oil warm
# (R [m], h0 [m]) spanning R/h0 = 40 ... 1.25e5, so a wrong power of R/h0 also fails.
GEOMETRIES = [(2e-3, 5e-5), (8e-3, 1e-6), (2.5e-2, 2e-7)]


def _film(x):
    return 1.0 + x * x


def _quad(f, a, b):
    value, abserr = quad(f, a, b, **QUAD_OPTS)
    assert abserr <= 1e-3 * QUAD_RTOL * abs(value)
    return value


# ---------------------------------------------------------------- route 1: quadrature


@functools.cache
def _quad_rolling_integral():
    """``I_roll = ∫_{-∞}^0 P dX`` of the half-Sommerfeld rolling solution."""
    # H³ P' = H − H_m; P(−∞) = P(+∞) = 0 fixes H_m = ∫H⁻² / ∫H⁻³ (4/3 analytically).
    h_m = _quad(lambda x: _film(x) ** -2, -INF, INF) / _quad(lambda x: _film(x) ** -3, -INF, INF)
    # P(0) = 0 by antisymmetry and X P → 0 at −∞, so ∫_{-∞}^0 P = −∫_{-∞}^0 X P'.
    return -_quad(lambda x: x * (_film(x) - h_m) / _film(x) ** 3, -INF, 0.0)


@functools.cache
def _quad_squeeze_integral():
    """``I_sq = ∫ P dX`` of the full-film squeeze solution (H³ P' = −X, P(±∞) = 0)."""
    return _quad(lambda x: x * x / _film(x) ** 3, -INF, INF)


# ---------------------------------------------------------------- route 2: finite volumes


def _fd_pressure(n, kind):
    """Nodes ``X`` and the weights ``dX/ds`` of the sinh grid, and ``P`` from d/dX(H³P') = rhs."""
    c = math.asinh(FD_HALF_LENGTH)
    scale = FD_HALF_LENGTH / math.sinh(c)
    s = np.linspace(-1.0, 1.0, n + 1)
    ds = s[1] - s[0]
    x = scale * np.sinh(c * s)
    jac = scale * c * np.cosh(c * s)
    s_mid = 0.5 * (s[1:] + s[:-1])
    x_mid = scale * np.sinh(c * s_mid)
    # d/ds(H³/X' dP/ds) = dH/ds (rolling) or −dX/ds (squeeze), integrated over each cell.
    conductance = _film(x_mid) ** 3 / (scale * c * np.cosh(c * s_mid)) / ds
    rhs = np.diff(_film(x_mid)) if kind == "roll" else -np.diff(x_mid)
    bands = np.zeros((3, n - 1))
    bands[0, 1:] = conductance[1:-1]
    bands[1, :] = -(conductance[:-1] + conductance[1:])
    bands[2, :-1] = conductance[1:-1]
    p = np.zeros(n + 1)
    p[1:-1] = solve_banded((1, 1), bands, rhs)
    return x, jac, s, p


def _fd_load(n, kind):
    x, jac, s, p = _fd_pressure(n, kind)
    if kind == "roll":
        # Half-Sommerfeld, and the pressurised half must be the inlet (X < 0).
        inner = slice(1, -1)  # p = 0 is imposed at X = ±L
        assert np.all(p[inner][x[inner] < 0.0] > 0.0)
        assert np.all(p[inner][x[inner] > 0.0] < 1e-12 * p.max())
        p = np.maximum(p, 0.0)
    return np.trapezoid(p * jac, s)


@functools.cache
def _fd_integral(kind):
    coarse, fine = _fd_load(FD_CELLS, kind), _fd_load(2 * FD_CELLS, kind)
    return (4.0 * fine - coarse) / 3.0


ROUTES = {
    "quad": (_quad_rolling_integral, _quad_squeeze_integral, QUAD_RTOL),
    "fd": (lambda: _fd_integral("roll"), lambda: _fd_integral("squeeze"), FD_RTOL),
}


# ---------------------------------------------------------------- the tests


@pytest.mark.parametrize("route", ROUTES)
@pytest.mark.parametrize(("r_eq", "h0"), GEOMETRIES)
def test_rolling_half_sommerfeld_load(route, r_eq, h0):
    rolling_integral, _, rtol = ROUTES[route]
    u = 3.0  # mean surface speed; both surfaces at u is pure rolling
    b = math.sqrt(2.0 * r_eq * h0)
    w_numeric = 12.0 * ETA * u * b / h0**2 * b * rolling_integral()
    assert 24.0 * rolling_integral() == pytest.approx(4.0, rel=rtol)  # measured 4.000000
    assert films.rolling_load_per_length(ETA, u, r_eq, h0) == pytest.approx(w_numeric, rel=rtol)


@pytest.mark.parametrize("route", ROUTES)
@pytest.mark.parametrize(("r_eq", "h0"), GEOMETRIES)
def test_squeeze_full_film_load(route, r_eq, h0):
    _, squeeze_integral, rtol = ROUTES[route]
    v = 1.5e-3  # approach speed, ḣ = −V
    b = math.sqrt(2.0 * r_eq * h0)
    w_numeric = 12.0 * ETA * v * b**2 / h0**3 * b * squeeze_integral()
    coefficient = 24.0 * math.sqrt(2.0) * squeeze_integral()
    assert coefficient == pytest.approx(3.0 * math.sqrt(2.0) * math.pi, rel=rtol)  # 13.328649
    assert films.squeeze_load_per_length(ETA, r_eq, h0, -v) == pytest.approx(w_numeric, rel=rtol)


@pytest.mark.parametrize(("r_eq", "h0"), GEOMETRIES)
def test_squeeze_acts_only_while_closing(r_eq, h0):
    assert films.squeeze_load_per_length(ETA, r_eq, h0, 1.5e-3) == 0.0
    assert films.squeeze_load_per_length(ETA, r_eq, h0, 0.0) == 0.0
    assert films.squeeze_load_per_length(ETA, r_eq, h0, -1.5e-3) > 0.0


@pytest.mark.parametrize("u_s", [2.0, -0.7])
@pytest.mark.parametrize(("r_eq", "h0"), GEOMETRIES)
def test_couette_friction_over_inlet_half(u_s, r_eq, h0):
    inlet = _quad(lambda x: 1.0 / _film(x), -INF, 0.0)
    coefficient = math.sqrt(2.0) * inlet
    assert coefficient == pytest.approx(math.pi / math.sqrt(2.0), rel=QUAD_RTOL)  # 2.221441
    f_numeric = ETA * abs(u_s) * math.sqrt(2.0 * r_eq * h0) / h0 * inlet
    assert films.friction_per_length(ETA, u_s, r_eq, h0) == pytest.approx(f_numeric, rel=QUAD_RTOL)


@pytest.mark.parametrize(
    ("eta", "u", "r_eq", "h", "hdot"),
    [
        (0.04, 3.0, 8e-3, 1e-6, -1.5e-3),
        (0.011, 0.37, 2.3e-3, 3.7e-7, -2e-2),
        (0.2, 7.1, 0.03, 4e-5, 0.1),
    ],
)
def test_jit_matches_py_func(eta, u, r_eq, h, hdot):
    for fn, args in [
        (films.rolling_load_per_length, (eta, u, r_eq, h)),
        (films.squeeze_load_per_length, (eta, r_eq, h, hdot)),
        (films.friction_per_length, (eta, -u, r_eq, h)),
        (films.flank_loads, (eta, h, hdot, 150.0, 41.0, 2.1e-9, 3.3e-9, 1.7e-6)),
    ]:
        assert fn(*args) == fn.py_func(*args)


@pytest.mark.parametrize("hdot", [-2e-3, 0.0, 4e-3])
def test_flank_loads_constant_req_line(hdot):
    """``flank_loads`` from the mesh integrals equals the per-length loads integrated on a line.

    A contact line of length ``length`` with constant ``r_eq`` and radii of curvature varying
    linearly along it (consistency of the helper, not physics); the integrals ``Σ∫ r_eq ρ dl``
    and ``Σ∫ r_eq^{3/2} dl`` and the per-length loads use the same Gauss-Legendre rule.
    """
    eta, h, r_eq, length = 0.04, 1.2e-6, 6e-3, 0.018
    omega_p, omega_w = 160.0, 47.0
    nodes, weights = np.polynomial.legendre.leggauss(8)
    l_pos = 0.5 * length * (nodes + 1.0)
    dl = 0.5 * length * weights
    rho_p = 4e-3 + 0.6 * l_pos
    rho_w = 2.4e-2 - 0.4 * l_pos
    s_rp = float(np.sum(r_eq * rho_p * dl))
    s_rw = float(np.sum(r_eq * rho_w * dl))
    s_r32 = float(np.sum(r_eq**1.5 * np.ones_like(l_pos) * dl))
    w_roll, w_sq = films.flank_loads(eta, h, hdot, omega_p, omega_w, s_rp, s_rw, s_r32)

    u = 0.5 * (omega_p * rho_p + omega_w * rho_w)  # MODEL.md §3 entraining speed
    roll_expected = sum(
        films.rolling_load_per_length(eta, ui, r_eq, h) * wi for ui, wi in zip(u, dl, strict=True)
    )
    sq_expected = films.squeeze_load_per_length(eta, r_eq, h, hdot) * length
    assert w_roll == pytest.approx(roll_expected, rel=1e-12)
    assert w_sq == pytest.approx(sq_expected, rel=1e-12, abs=0.0)
    if hdot >= 0.0:
        assert w_sq == 0.0
