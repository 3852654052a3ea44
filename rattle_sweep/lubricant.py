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
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import InputError
from .reference import PAPER_TEMPERATURES_C, PAPER_VISCOSITIES_PA_S
from .schema import Field, check_table

Note = Callable[[str, str], None]  # note(key, message): records a problem

__all__ = ["Lubricant", "lubricant_from_table", "DEFAULT_LUBRICANT_TABLE", "LUBRICANT_FIELDS",
           "LAWS"]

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

# Plausibility bounds (issue 13): a gearbox oil's life, not physics' limits.
_TEMPERATURE: dict[str, Any] = {"low": -100.0, "high": 400.0, "unit": "°C",
                                "why": "beyond it no gear oil is liquid, or it has decomposed"}
MAX_VISCOSITY_PA_S = 1000.0  # a 75W gear oil at -40 °C is below 150 Pa s
_VISCOSITY: dict[str, Any] = {"low": 1e-4, "high": MAX_VISCOSITY_PA_S,
              "why": "a thin oil at 150 °C is above 1e-3 Pa s, a 75W one at -40 °C below 150"}

LUBRICANT_FIELDS: dict[str, Field] = {
    "law": Field(str, "walther", choices=LAWS),
    # Needed or refused depending on the law (lubricant_from_table checks which): no default.
    "temperatures_c": Field(list, None, per_item=True, **_TEMPERATURE),
    "viscosities_pa_s": Field(list, None, per_item=True, unit="Pa s", **_VISCOSITY),
    "kinematic_viscosities_cst": Field(list, None, per_item=True, unit="cSt", low=0.1,
                                       high=1e6, why="0.1 to 1e6 cSt: 1e-4 to 1000 Pa s"),
    "viscosity_pa_s": Field(float, None, unit="Pa s", **_VISCOSITY),
    # The density law and validity range: the paper's fluid unless the table says otherwise.
    "density_kg_m3": Field(float, 870.0, unit="kg/m^3", low=500.0, high=3000.0,
                           why="oils are 800 to 1000 kg/m^3, fluorinated ones below 2000"),
    "density_reference_c": Field(float, 15.0, **_TEMPERATURE),
    "expansion_per_k": Field(float, 6.5e-4, low=0.0, high=0.01, unit="1/K",
                             why="liquids expand by about 1e-3 per K"),
    "min_temperature_c": Field(float, -40.0, **_TEMPERATURE),
    "max_temperature_c": Field(float, 150.0, **_TEMPERATURE),
}
"""The keys of a ``[lubricant]`` table (:mod:`rattle_sweep.schema` fields): types, bounds,
units and defaults. The defaults written here are the only ones; a key whose default is
None is required or refused depending on the law."""

DEFAULT_LUBRICANT_TABLE: dict = {
    "law": LUBRICANT_FIELDS["law"].default,
    "temperatures_c": list(PAPER_TEMPERATURES_C),
    "viscosities_pa_s": list(PAPER_VISCOSITIES_PA_S),
    **{key: field.default for key, field in LUBRICANT_FIELDS.items()
       if key != "law" and field.default is not None},
}
"""The default fluid as a TOML-style ``[lubricant]`` table.

A Walther fit through the paper's two points, eta = 0.0512 Pa s at 39.4 degC and
0.0951 Pa s at 24.2 degC, with the density law and validity range of the
:data:`LUBRICANT_FIELDS` defaults, rho(T) = 870 [1 - 6.5e-4 (T - 15)] kg/m^3 from -40 degC
to 150 degC. It gives KV40 = 58.5 cSt, KV100 = 11.7 cSt. Copy before editing: this dict
is shared.
"""

#: The keys each kind of law refuses (given, they are reported instead of checked).
_UNUSED = {
    "constant": ("temperatures_c", "viscosities_pa_s", "kinematic_viscosities_cst"),
    "fitted": ("viscosity_pa_s",),
}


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
    coefficients: tuple[float, ...]
    density_kg_m3: float
    density_reference_c: float
    expansion_per_k: float
    min_temperature_c: float
    max_temperature_c: float

    def __post_init__(self) -> None:
        problems: list[tuple[str, str]] = []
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

    def check_temperature(self, temperature_c: object, field: str = "temperature_c") -> None:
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
        # Any real number (a numpy scalar from a sweep too), but not a bool.
        if not isinstance(temperature_c, numbers.Real) or isinstance(temperature_c, bool):
            raise InputError((field, f"must be a temperature in °C, a number in "
                                     f"[{_fmt(lo)}, {_fmt(hi)}] (got {temperature_c!r})"))
        t = float(temperature_c)
        if not math.isfinite(t):
            raise InputError((field, f"must be finite, a temperature in "
                                     f"[{_fmt(lo)}, {_fmt(hi)}] °C (got {t})"))
        if not (lo <= t <= hi):
            raise InputError((field, f"{_fmt(t)} °C is outside the lubricant law's validity "
                                     f"range [{_fmt(lo)}, {_fmt(hi)}] °C"))

    def density(self, temperature_c: float) -> float:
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

    def viscosity_pa_s(self, temperature_c: float) -> float:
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

    def kinematic_cst(self, temperature_c: float) -> float:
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


def lubricant_from_table(table: dict, path: str = "lubricant") -> Lubricant:
    """Validate a TOML-style ``[lubricant]`` table and fit its viscosity law.

    Parameters
    ----------
    table : dict
        The keys of :data:`LUBRICANT_FIELDS` (types, bounds and defaults are there):

        - ``law`` (str): walther, vogel, exponential or constant.
        - ``temperatures_c`` (list of float, degC) with exactly one of
          ``viscosities_pa_s`` (dynamic, Pa s) or ``kinematic_viscosities_cst`` (cSt), of
          the same length: 2 points for walther and exponential, 3 for vogel. Walther is
          fitted on kinematic viscosity, vogel and exponential on dynamic viscosity; the
          density law converts between the two.
        - ``viscosity_pa_s`` (float, Pa s): for law ``"constant"`` only.
        - ``density_kg_m3`` (float, kg/m^3) at ``density_reference_c`` (degC),
          ``expansion_per_k`` (1/K).
        - ``min_temperature_c``, ``max_temperature_c`` (degC): validity range of the law.
    path : str, optional
        Dotted path of the table, used to name fields in errors.

    Returns
    -------
    Lubricant
        The fitted lubricant.

    Raises
    ------
    InputError
        Listing every problem found, each with its dotted path (``<path>.<key>`` or
        ``<path>.<key>[i]``).
    """
    if isinstance(table, Mapping):
        table = dict(table)
    problems: list[tuple[str, str]] = []
    values = check_table(table, LUBRICANT_FIELDS, path, problems)
    if not isinstance(table, dict):
        raise InputError(problems)

    def note(key: str, msg: str) -> None:
        problems.append((f"{path}.{key}", msg))

    law = values["law"]
    # A key the law does not use is reported as such, not also checked as a value.
    unused = [key for key in _UNUSED["constant" if law == "constant" else "fitted"]
              if key in table]
    if unused:
        def own(field: str, key: str) -> bool:
            return field == f"{path}.{key}" or field.startswith(f"{path}.{key}[")

        problems[:] = [p for p in problems if not any(own(p[0], key) for key in unused)]

    rho_ref, t_ref, alpha, t_min, t_max = (values[key] for key in (
        "density_kg_m3", "density_reference_c", "expansion_per_k", "min_temperature_c",
        "max_temperature_c"))
    if t_min is not None and t_max is not None and t_min >= t_max:
        note("min_temperature_c", f"must be < max_temperature_c "
                                  f"(got {_fmt(t_min)} >= {_fmt(t_max)})")
        t_min = t_max = None

    points = _read_points(table, values, law, note)

    density_ok = None not in (rho_ref, t_ref, alpha, t_min, t_max)
    if density_ok:
        # The fit converts with the density law at the points, and the model evaluates it
        # over the whole range, so it must stay positive everywhere it is used.
        hottest = max([t_max] + (list(points[0] or []) if points else []))
        if _density(rho_ref, t_ref, alpha, hottest) <= 0.0:
            note("expansion_per_k", f"gives a non-positive density at {_fmt(hottest)} °C; "
                                    f"need expansion_per_k < 1 / ({_fmt(hottest)} - "
                                    f"density_reference_c)")
            density_ok = False

    coefficients = None
    # Fit whenever its own inputs are valid, so fit problems are reported with the rest.
    if law is not None and density_ok and points is not None:
        def rho(t: float) -> float:
            return _density(rho_ref, t_ref, alpha, t)

        coefficients = _fit(note, law, points, rho, t_min)

    if problems:
        raise InputError(problems)
    assert coefficients is not None  # every path that records no problem has fitted
    return Lubricant(law=law, coefficients=coefficients, density_kg_m3=rho_ref,
                     density_reference_c=t_ref, expansion_per_k=alpha,
                     min_temperature_c=t_min, max_temperature_c=t_max)


def _read_points(table: dict, values: dict, law: str | None, note: Note) -> tuple | None:
    """Check that the table gives the viscosity data the law needs, and only that.

    ``values`` are the table's values after :func:`~rattle_sweep.schema.check_table`
    (None where absent or already reported); ``note(key, msg)`` records a problem.

    Returns
    -------
    tuple or None
        ``(temperatures_c, values, key)`` for fitted laws, ``(None, eta, key)`` for the
        constant law, or None if a problem was recorded (or the law is unknown).
    """
    given = [k for k in ("viscosities_pa_s", "kinematic_viscosities_cst") if k in table]
    if law == "constant":
        for key in _UNUSED["constant"]:
            if key in table:
                note(key, "not used with law 'constant'; give viscosity_pa_s instead")
        if "viscosity_pa_s" not in table:
            note("viscosity_pa_s", "required with law 'constant': "
                                   + LUBRICANT_FIELDS["viscosity_pa_s"].accepted())
            return None
        eta = values["viscosity_pa_s"]
        return None if eta is None else (None, eta, "viscosity_pa_s")

    if "viscosity_pa_s" in table:
        note("viscosity_pa_s", "only used with law 'constant'; give temperatures_c with "
                               "viscosities_pa_s or kinematic_viscosities_cst")
    if law is None:
        return None
    n = _POINTS_NEEDED[law]
    temps = values["temperatures_c"]
    if "temperatures_c" not in table:
        note("temperatures_c", f"required with law {law!r} ({n} points): "
                               + LUBRICANT_FIELDS["temperatures_c"].accepted())
    elif temps is not None:
        if len(temps) != n:
            note("temperatures_c", f"law {law!r} needs exactly {n} points (got {len(temps)})")
            temps = None
        elif len(set(temps)) != len(temps):
            note("temperatures_c", f"repeated temperature; need {n} distinct "
                                   f"temperatures (got {temps})")
            temps = None

    if len(given) != 1:
        msg = ("give exactly one of viscosities_pa_s (Pa s) or kinematic_viscosities_cst "
               f"(cSt), a list of {n} values")
        note(given[1] if given else "viscosities_pa_s", msg)
        return None
    key = given[0]
    points = values[key]
    if points is None or temps is None:
        return None
    if len(points) != len(temps):
        note(key, f"must have one value per temperature in temperatures_c "
                  f"({len(temps)}, got {len(points)})")
        return None
    order = np.argsort(temps)
    ts = [temps[i] for i in order]
    vs = [points[i] for i in order]
    if not all(v1 > v2 for v1, v2 in zip(vs[:-1], vs[1:], strict=True)):
        note(key, "viscosity must decrease strictly as temperature rises "
                  f"(got {points} at {temps} °C)")
        return None
    return ts, vs, key


def _fit(note: Note, law: str, points: tuple, rho: Callable[[float], float],
         t_min: float) -> tuple[float, ...] | None:
    """Fit the law's coefficients through the points (sorted by temperature).

    ``note(key, msg)`` records a problem.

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
            note(key, "kinematic viscosity (after dividing by the density law) must "
                       f"decrease as temperature rises (got {n1:.6g} cSt at {_fmt(t1)} °C and "
                       f"{n2:.6g} cSt at {_fmt(t2)} °C)")
            return None
        if n2 <= 1.0 - _WALTHER_SHIFT:
            # log10(nu + 0.7) must be > 0 for the outer logarithm.
            note(key, f"Walther needs kinematic viscosities > 0.3 cSt (got {n2:.6g} cSt)")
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
        note(key, "the points lie on an exponential law (ln eta linear in T), which Vogel "
                   "cannot fit; use law = 'exponential'")
        return None
    c = ((t2 - t1) * t3 - ratio * (t3 - t2) * t1) / denom
    if t1 + c <= 0.0:
        # ln eta is convex in T for a Vogel law with b > 0; concave data gives T + c <= 0.
        note(key, f"no Vogel law eta = a exp(b / (T + c)) passes through these points with "
                   f"T + c > 0 (the fit gives c = {c:.6g} °C); the points must have ln eta "
                   "convex in temperature")
        return None
    if t_min + c <= 0.0:
        note("min_temperature_c", f"the Vogel fit has c = {c:.6g} °C, so the law is "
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
        note(key, "the points are (nearly) on an exponential law, which Vogel cannot fit "
                   "accurately; use law = 'exponential'")
        return None
    return (a, b, c)


#: Vogel's ``c`` [degC] when only two points are known: Cameron's value for mineral
#: oils (``eta = a exp(b / (T + 95))``), an assumption the paper does not make.
VOGEL_C_DEFAULT = 95.0


def vogel_through(temperatures_c: Sequence[float], viscosities_pa_s: Sequence[float],
                  c_c: float = VOGEL_C_DEFAULT,
                  third_c: float = 80.0) -> tuple[tuple[float, float, float], list[float],
                                                   list[float]]:
    """A Vogel law through two points with ``c`` fixed: ``(a, b, c)`` and three points.

    ``eta = a exp(b / (T + c))`` has three coefficients; two points fix ``a`` and
    ``b`` once ``c`` is chosen. Returns ``((a, b, c), temperatures, viscosities)``,
    the three points being the two given and the law's value at ``third_c``, so
    that a ``[lubricant]`` table with ``law = "vogel"`` fits the same law back.
    """
    (t1, t2), (e1, e2) = temperatures_c, viscosities_pa_s
    b = math.log(e1 / e2) / (1.0 / (t1 + c_c) - 1.0 / (t2 + c_c))
    a = e1 / math.exp(b / (t1 + c_c))
    e3 = a * math.exp(b / (third_c + c_c))
    return (a, b, c_c), [float(t1), float(t2), float(third_c)], [float(e1), float(e2), e3]
