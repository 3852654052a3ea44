"""Lubricant viscosity-temperature laws (MODEL.md section 9).

Four laws are available:

============= =====================================================================
law           form (coefficients in ``Lubricant.coefficients``)
============= =====================================================================
walther       ``log10 log10(nu + 0.7) = A - B log10 T``; nu in cSt, T in K
              (ASTM D341, a law for *kinematic* viscosity); ``(A, B)``
vogel         ``eta = a exp(b / (T + c))``; eta in Pa s, T in degC; ``(a, b, c)``
exponential   ``eta = eta0 exp(-beta (T - T0))`` (Reynolds); ``(eta0, beta, T0)``
constant      ``eta = eta0`` at every temperature; ``(eta0,)``
============= =====================================================================

Density follows ``rho(T) = rho_ref [1 - alpha (T - T_ref)]``; it converts between dynamic
and kinematic viscosity. Temperatures outside the declared validity range are an error,
never an extrapolation.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .errors import InputError

__all__ = ["Lubricant", "lubricant_from_table", "DEFAULT_LUBRICANT_TABLE", "LAWS"]

LAWS = ("walther", "vogel", "exponential", "constant")

#: Number of fitted points each law needs (constant takes ``viscosity_pa_s`` instead).
_POINTS_NEEDED = {"walther": 2, "vogel": 3, "exponential": 2}

#: Number of entries of ``Lubricant.coefficients`` per law.
_N_COEFFICIENTS = {"walther": 2, "vogel": 3, "exponential": 3, "constant": 1}

_KELVIN = 273.15  # K at 0 degC
_WALTHER_SHIFT = 0.7  # cSt, the ASTM D341 constant
_CST = 1.0e6  # cSt per m^2/s

#: Relative mismatch allowed when checking that a fit passes through its points.
_FIT_RTOL = 1e-9

DEFAULT_LUBRICANT_TABLE: dict = {
    "law": "walther",
    "temperatures_c": [39.4, 24.2],
    "viscosities_pa_s": [0.0512, 0.0951],
    "density_kg_m3": 870.0,
    "density_reference_c": 15.0,
    "expansion_per_k": 6.5e-4,
    "min_temperature_c": -40.0,
    "max_temperature_c": 150.0,
}
"""The default fluid as a TOML-style ``[lubricant]`` table.

A Walther fit through the paper's two points, eta = 0.0512 Pa s at 39.4 degC and
0.0951 Pa s at 24.2 degC, with rho(T) = 870 [1 - 6.5e-4 (T - 15)] kg/m^3, valid from
-40 degC to 150 degC. It gives KV40 = 58.5 cSt, KV100 = 11.7 cSt. Copy before editing:
this dict is shared.
"""

_KEYS = (
    "law",
    "temperatures_c",
    "viscosities_pa_s",
    "kinematic_viscosities_cst",
    "viscosity_pa_s",
    "density_kg_m3",
    "density_reference_c",
    "expansion_per_k",
    "min_temperature_c",
    "max_temperature_c",
)


def _is_real(value) -> bool:
    # bool is an int subclass; True as a viscosity is a typo, not a number.
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _fmt(value: float) -> str:
    return f"{value:g}"


@dataclass(frozen=True)
class Lubricant:
    """A lubricant: viscosity-temperature law, density law and validity range.

    Build one with :func:`lubricant_from_table`; the constructor only checks shapes.

    Parameters
    ----------
    law : str
        ``"walther"``, ``"vogel"``, ``"exponential"`` or ``"constant"``.
    coefficients : tuple of float
        Law parameters:

        - walther: ``(A, B)``, dimensionless, for
          ``log10 log10(nu + 0.7) = A - B log10 T`` with nu in cSt and T in K.
        - vogel: ``(a, b, c)`` with a in Pa s, b in degC, c in degC, for
          ``eta = a exp(b / (T + c))`` with T in degC.
        - exponential: ``(eta0, beta, T0)`` with eta0 in Pa s, beta in 1/K, T0 in degC,
          for ``eta = eta0 exp(-beta (T - T0))``.
        - constant: ``(eta0,)`` with eta0 in Pa s.
    density_kg_m3 : float
        Density at ``density_reference_c``, kg/m^3.
    density_reference_c : float
        Reference temperature of the density, degC.
    expansion_per_k : float
        Volumetric expansion coefficient alpha, 1/K:
        ``rho(T) = rho_ref [1 - alpha (T - T_ref)]``.
    min_temperature_c, max_temperature_c : float
        Validity range of the law, degC (inclusive).
    """

    law: str
    coefficients: tuple
    density_kg_m3: float
    density_reference_c: float
    expansion_per_k: float
    min_temperature_c: float
    max_temperature_c: float

    def __post_init__(self):
        problems = []
        if self.law not in LAWS:
            problems.append(("law", f"must be one of {', '.join(LAWS)} (got {self.law!r})"))
        else:
            coefficients = tuple(float(c) for c in self.coefficients)
            object.__setattr__(self, "coefficients", coefficients)
            n = _N_COEFFICIENTS[self.law]
            if len(coefficients) != n or not all(math.isfinite(c) for c in coefficients):
                problems.append(
                    ("coefficients", f"law {self.law!r} needs {n} finite coefficients "
                                     f"(got {self.coefficients!r})")
                )
        if not (self.min_temperature_c < self.max_temperature_c):
            problems.append(("min_temperature_c", "must be < max_temperature_c"))
        if problems:
            raise InputError(problems)

    def check_temperature(self, temperature_c, field: str = "temperature_c") -> None:
        """Raise unless ``temperature_c`` is a finite number inside the validity range.

        Parameters
        ----------
        temperature_c : float
            Oil temperature, degC.
        field : str, optional
            Name of the input to blame in the error (a dotted path).

        Raises
        ------
        InputError
            Naming ``field``, if the value is not a number, is NaN or infinite, or lies
            outside ``[min_temperature_c, max_temperature_c]``.
        """
        lo, hi = self.min_temperature_c, self.max_temperature_c
        if not _is_real(temperature_c):
            raise InputError((field, f"must be a temperature in °C, a number in "
                                     f"[{_fmt(lo)}, {_fmt(hi)}] (got {temperature_c!r})"))
        t = float(temperature_c)
        if not math.isfinite(t):
            raise InputError((field, f"must be finite, a temperature in "
                                     f"[{_fmt(lo)}, {_fmt(hi)}] °C (got {t})"))
        if not (lo <= t <= hi):
            raise InputError((field, f"{_fmt(t)} °C is outside the lubricant law's validity "
                                     f"range [{_fmt(lo)}, {_fmt(hi)}] °C"))

    def density(self, temperature_c) -> float:
        """Density at ``temperature_c``.

        Parameters
        ----------
        temperature_c : float
            Oil temperature, degC, inside the validity range.

        Returns
        -------
        float
            Density, kg/m^3.
        """
        self.check_temperature(temperature_c)
        return _density(self.density_kg_m3, self.density_reference_c, self.expansion_per_k,
                        float(temperature_c))

    def viscosity_pa_s(self, temperature_c) -> float:
        """Dynamic viscosity at ``temperature_c``.

        Parameters
        ----------
        temperature_c : float
            Oil temperature, degC, inside the validity range.

        Returns
        -------
        float
            Dynamic viscosity eta, Pa s.
        """
        self.check_temperature(temperature_c)
        t = float(temperature_c)
        if self.law == "walther":
            # Walther gives kinematic viscosity; the density law turns it into dynamic.
            return self._walther_cst(t) / _CST * self.density(t)
        return self._dynamic(t)

    def kinematic_cst(self, temperature_c) -> float:
        """Kinematic viscosity at ``temperature_c``.

        Parameters
        ----------
        temperature_c : float
            Oil temperature, degC, inside the validity range.

        Returns
        -------
        float
            Kinematic viscosity nu, cSt (mm^2/s).
        """
        self.check_temperature(temperature_c)
        t = float(temperature_c)
        if self.law == "walther":
            return self._walther_cst(t)
        return self._dynamic(t) / self.density(t) * _CST

    def _walther_cst(self, t: float) -> float:
        a, b = self.coefficients
        return _walther_eval(a, b, t)

    def _dynamic(self, t: float) -> float:
        if self.law == "vogel":
            a, b, c = self.coefficients
            return a * math.exp(b / (t + c))
        if self.law == "exponential":
            eta0, beta, t0 = self.coefficients
            return eta0 * math.exp(-beta * (t - t0))
        return self.coefficients[0]


def _density(rho_ref: float, t_ref: float, alpha: float, t: float) -> float:
    return rho_ref * (1.0 - alpha * (t - t_ref))


def _walther_eval(a: float, b: float, t: float) -> float:
    return 10.0 ** (10.0 ** (a - b * math.log10(t + _KELVIN))) - _WALTHER_SHIFT


# ---------------------------------------------------------------------------------------
# Table parsing
# ---------------------------------------------------------------------------------------


class _Reader:
    """Read typed values from a table, collecting every problem instead of stopping."""

    def __init__(self, table: Mapping, path: str):
        self.table = table
        self.path = path
        self.problems: list[tuple[str, str]] = []

    def field(self, key: str) -> str:
        return f"{self.path}.{key}"

    def add(self, key: str, msg: str) -> None:
        self.problems.append((self.field(key), msg))

    def real(self, key: str, default, what: str, *, positive: bool = False,
             above: float | None = None):
        """Return a finite float (or ``default`` if absent), or None after a problem."""
        if key not in self.table:
            return default
        value = self.table[key]
        return self._check_real(value, key, what, positive=positive, above=above)

    def _check_real(self, value, key: str, what: str, *, positive: bool = False,
                    above: float | None = None):
        if not _is_real(value):
            self.add(key, f"must be {what} (got {type(value).__name__} {value!r})")
            return None
        v = float(value)
        if not math.isfinite(v):
            self.add(key, f"must be finite, {what} (got {v})")
            return None
        if positive and v <= 0.0:
            self.add(key, f"must be > 0, {what} (got {_fmt(v)})")
            return None
        if above is not None and v <= above:
            self.add(key, f"must be > {_fmt(above)}, {what} (got {_fmt(v)})")
            return None
        return v

    def real_list(self, key: str, what: str, *, positive: bool = False,
                  above: float | None = None):
        """Return the (present) list as finite floats, or None after a problem."""
        value = self.table[key]
        if not isinstance(value, (list, tuple)) or not value:
            self.add(key, f"must be a non-empty list, each {what} "
                          f"(got {type(value).__name__} {value!r})")
            return None
        out = []
        for i, item in enumerate(value):
            out.append(self._check_real(item, f"{key}[{i}]", what, positive=positive,
                                        above=above))
        return None if any(v is None for v in out) else out


def lubricant_from_table(table: dict, path: str = "lubricant") -> Lubricant:
    """Validate a TOML-style ``[lubricant]`` table and fit its viscosity law.

    Parameters
    ----------
    table : dict
        Keys (all optional unless the law needs them):

        - ``law`` (str, default ``"walther"``): walther, vogel, exponential or constant.
        - ``temperatures_c`` (list of float, degC) with exactly one of
          ``viscosities_pa_s`` (dynamic, Pa s) or ``kinematic_viscosities_cst`` (cSt), of
          the same length: 2 points for walther and exponential, 3 for vogel. Walther is
          fitted on kinematic viscosity, vogel and exponential on dynamic viscosity; the
          density law converts between the two.
        - ``viscosity_pa_s`` (float, Pa s): for law ``"constant"`` only.
        - ``density_kg_m3`` (float, kg/m^3, default 870.0) at ``density_reference_c``
          (degC, default 15.0), ``expansion_per_k`` (1/K, default 6.5e-4).
        - ``min_temperature_c``, ``max_temperature_c`` (degC, defaults -40.0 and 150.0):
          validity range of the law.
    path : str, optional
        Dotted path of the table, used to name fields in errors.

    Returns
    -------
    Lubricant
        The fitted lubricant.

    Raises
    ------
    InputError
        Listing every problem found, each with its dotted path (``<path>.<key>``).
    """
    if not isinstance(table, Mapping):
        raise InputError((path, f"must be a table of lubricant properties "
                                f"(got {type(table).__name__})"))
    r = _Reader(table, path)
    for key in table:
        if key not in _KEYS:
            r.add(str(key), f"unknown key; accepted keys are {', '.join(_KEYS)}")

    law = table.get("law", "walther")
    if not isinstance(law, str) or law not in LAWS:
        r.add("law", f"must be one of {', '.join(LAWS)} (got {law!r})")
        law = None

    rho_ref = r.real("density_kg_m3", 870.0, "a density in kg/m^3", positive=True)
    t_ref = r.real("density_reference_c", 15.0, "a temperature in °C", above=-_KELVIN)
    alpha = r.real("expansion_per_k", 6.5e-4, "an expansion coefficient >= 0 in 1/K")
    if alpha is not None and alpha < 0.0:
        r.add("expansion_per_k", f"must be >= 0, an expansion coefficient in 1/K "
                                 f"(got {_fmt(alpha)})")
        alpha = None
    t_min = r.real("min_temperature_c", -40.0, "a temperature in °C", above=-_KELVIN)
    t_max = r.real("max_temperature_c", 150.0, "a temperature in °C", above=-_KELVIN)
    if t_min is not None and t_max is not None and t_min >= t_max:
        r.add("min_temperature_c", f"must be < max_temperature_c "
                                   f"(got {_fmt(t_min)} >= {_fmt(t_max)})")
        t_min = t_max = None

    points = _read_points(r, law)

    density_ok = None not in (rho_ref, t_ref, alpha, t_min, t_max)
    if density_ok:
        # The fit converts with the density law at the points, and the model evaluates it
        # over the whole range, so it must stay positive everywhere it is used.
        hottest = max([t_max] + (list(points[0] or []) if points else []))
        if _density(rho_ref, t_ref, alpha, hottest) <= 0.0:
            r.add("expansion_per_k", f"gives a non-positive density at {_fmt(hottest)} °C; "
                                     f"need expansion_per_k < 1 / ({_fmt(hottest)} - "
                                     f"density_reference_c)")
            density_ok = False

    coefficients = None
    # Fit whenever its own inputs are valid, so fit problems are reported with the rest.
    if law is not None and density_ok and points is not None:
        def rho(t):
            return _density(rho_ref, t_ref, alpha, t)

        coefficients = _fit(r, law, points, rho, t_min)

    if r.problems:
        raise InputError(r.problems)
    return Lubricant(law=law, coefficients=coefficients, density_kg_m3=rho_ref,
                     density_reference_c=t_ref, expansion_per_k=alpha,
                     min_temperature_c=t_min, max_temperature_c=t_max)


def _read_points(r: _Reader, law: str | None):
    """Read the viscosity data the law needs.

    Returns
    -------
    tuple or None
        ``(temperatures_c, values, key)`` for fitted laws, ``(None, eta, key)`` for the
        constant law, or None if a problem was recorded (or the law is unknown).
    """
    table = r.table
    given = [k for k in ("viscosities_pa_s", "kinematic_viscosities_cst") if k in table]
    if law == "constant":
        for key in ("temperatures_c", *given):
            if key in table:
                r.add(key, "not used with law 'constant'; give viscosity_pa_s instead")
        if "viscosity_pa_s" not in table:
            r.add("viscosity_pa_s", "required with law 'constant': a viscosity > 0 in Pa s")
            return None
        eta = r.real("viscosity_pa_s", None, "a viscosity in Pa s", positive=True)
        return None if eta is None else (None, eta, "viscosity_pa_s")

    if "viscosity_pa_s" in table:
        r.add("viscosity_pa_s", "only used with law 'constant'; give temperatures_c with "
                                "viscosities_pa_s or kinematic_viscosities_cst")
    if law is None:
        return None
    n = _POINTS_NEEDED[law]
    ok = True
    if "temperatures_c" not in table:
        r.add("temperatures_c", f"required with law {law!r}: a list of {n} temperatures in °C")
        ok = False
        temps = None
    else:
        temps = r.real_list("temperatures_c", "a temperature in °C", above=-_KELVIN)
        if temps is not None:
            if len(temps) != n:
                r.add("temperatures_c", f"law {law!r} needs exactly {n} points "
                                        f"(got {len(temps)})")
                temps = None
            elif len(set(temps)) != len(temps):
                r.add("temperatures_c", f"repeated temperature; need {n} distinct "
                                        f"temperatures (got {temps})")
                temps = None
        ok = ok and temps is not None

    if len(given) != 1:
        msg = ("give exactly one of viscosities_pa_s (Pa s) or kinematic_viscosities_cst "
               f"(cSt), a list of {n} values")
        r.add(given[1] if given else "viscosities_pa_s", msg)
        return None
    key = given[0]
    unit = "Pa s" if key == "viscosities_pa_s" else "cSt"
    values = r.real_list(key, f"a viscosity in {unit}", positive=True)
    if values is None or not ok:
        return None
    if len(values) != len(temps):
        r.add(key, f"must have one value per temperature in temperatures_c "
                   f"({len(temps)}, got {len(values)})")
        return None
    order = np.argsort(temps)
    ts = [temps[i] for i in order]
    vs = [values[i] for i in order]
    if not all(v1 > v2 for v1, v2 in zip(vs[:-1], vs[1:], strict=True)):
        r.add(key, "viscosity must decrease strictly as temperature rises "
                   f"(got {values} at {temps} °C)")
        return None
    return ts, vs, key


def _fit(r: _Reader, law: str, points, rho, t_min: float):
    """Fit the law's coefficients through the points (sorted by temperature).

    Returns
    -------
    tuple of float or None
        The coefficients, or None after recording a problem.
    """
    temps, values, key = points
    if law == "constant":
        return (values,)
    if key == "viscosities_pa_s":
        eta = list(values)
        nu = [v / rho(t) * _CST for t, v in zip(temps, values, strict=True)]
    else:
        nu = list(values)
        eta = [v / _CST * rho(t) for t, v in zip(temps, values, strict=True)]

    if law == "walther":
        (t1, t2), (n1, n2) = temps, nu
        if not n1 > n2:
            r.add(key, "kinematic viscosity (after dividing by the density law) must "
                       f"decrease as temperature rises (got {n1:.6g} cSt at {_fmt(t1)} °C and "
                       f"{n2:.6g} cSt at {_fmt(t2)} °C)")
            return None
        if n2 <= 1.0 - _WALTHER_SHIFT:
            # log10(nu + 0.7) must be > 0 for the outer logarithm.
            r.add(key, f"Walther needs kinematic viscosities > 0.3 cSt (got {n2:.6g} cSt)")
            return None
        x1, x2 = math.log10(t1 + _KELVIN), math.log10(t2 + _KELVIN)
        y1 = math.log10(math.log10(n1 + _WALTHER_SHIFT))
        y2 = math.log10(math.log10(n2 + _WALTHER_SHIFT))
        b = (y1 - y2) / (x2 - x1)
        a = y1 + b * x1
        return (a, b)

    if law == "exponential":
        (t1, t2), (e1, e2) = temps, eta
        beta = math.log(e1 / e2) / (t2 - t1)
        return (e1, beta, t1)

    # Vogel through three points: ln eta_i = ln a + b / (T_i + c). The ratio of the two
    # differences of ln eta eliminates a and b and is linear in c.
    (t1, t2, t3), l1, l2, l3 = temps, *(math.log(e) for e in eta)
    ratio = (l1 - l2) / (l2 - l3)
    denom = ratio * (t3 - t2) - (t2 - t1)
    # denom -> 0 means c -> +-infinity: the points are exponential to round-off.
    if abs(denom) <= _FIT_RTOL * (t3 - t1):
        r.add(key, "the points lie on an exponential law (ln eta linear in T), which Vogel "
                   "cannot fit; use law = 'exponential'")
        return None
    c = ((t2 - t1) * t3 - ratio * (t3 - t2) * t1) / denom
    if t1 + c <= 0.0:
        # ln eta is convex in T for a Vogel law with b > 0; concave data gives T + c <= 0.
        r.add(key, f"no Vogel law eta = a exp(b / (T + c)) passes through these points with "
                   f"T + c > 0 (the fit gives c = {c:.6g} °C); the points must have ln eta "
                   "convex in temperature")
        return None
    if t_min + c <= 0.0:
        r.add("min_temperature_c", f"the Vogel fit has c = {c:.6g} °C, so the law is "
                                   f"singular at T = {_fmt(-c)} °C; need min_temperature_c > "
                                   f"{_fmt(-c)}")
        return None
    b = (l1 - l2) * (t1 + c) * (t2 + c) / (t2 - t1)
    a = math.exp(l1 - b / (t1 + c))
    fitted = [a * math.exp(b / (t + c)) for t in temps]
    through = all(math.isclose(f, e, rel_tol=_FIT_RTOL)
                  for f, e in zip(fitted, eta, strict=True))
    if not (0.0 < a < math.inf and through):
        # Nearly exponential data sends c to infinity and a out of floating-point range.
        r.add(key, "the points are (nearly) on an exponential law, which Vogel cannot fit "
                   "accurately; use law = 'exponential'")
        return None
    return (a, b, c)
