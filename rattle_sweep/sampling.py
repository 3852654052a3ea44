"""Tolerance Monte Carlo: sampled gearbox fields (``rattle-sweep sample``).

A parameter is ``PATH~DIST(a,b)``: ``meshes.*.backlash_um~uniform(60,100)``
(uniform on [a, b]) or ``journals.W5.clearance_um~normal(35,5)`` (mean, standard
deviation). Unit-cube points come from ``scipy.stats.qmc`` (scrambled Sobol',
Latin hypercube) or a plain NumPy generator, all seeded, and are mapped through
each distribution's inverse CDF, truncated to the field's valid range from the
schema (``Field.low``/``high``): ``x = F⁻¹(F(low) + u (F(high) − F(low)))``, the
exact truncated distribution. Values are rounded to 12 significant digits
(:func:`rattle_sweep.ranges.canonical`), so a rerun with the same seed plans the
same case ids and resumes.
"""

import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InputError
from .ranges import canonical
from .reference import RATTLE_RR

if TYPE_CHECKING:
    import pandas as pd

METHODS = ("sobol", "lhs", "random")
MAX_CASES = 100_000  # of one sample
DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "sd")}
PARAM_PATTERN = re.compile(r"\s*([^~\s]+)\s*~\s*([a-z]+)\s*\(([^)]*)\)\s*")
Z95 = 1.959963984540054  # two-sided 95 % normal quantile
MIN_RELATIVE_WIDTH = 1e-9  # of a distribution's width (or sd) to its values
MIN_WIDTH = 1e-300


@dataclass(frozen=True)
class Param:
    """One sampled parameter: the case keyword (a path) and its distribution."""

    key: str
    dist: str
    a: float
    b: float
    low: float | None = None  # the field's valid range (None: unbounded)
    high: float | None = None

    @property
    def text(self) -> str:
        """``path~dist(a,b)`` as given (canonical numbers)."""
        return f"{self.key}~{self.dist}({self.a:g},{self.b:g})"

    def frozen(self) -> Any:
        """The untruncated ``scipy.stats`` distribution."""
        from scipy import stats

        if self.dist == "uniform":
            return stats.uniform(loc=self.a, scale=self.b - self.a)
        return stats.norm(loc=self.a, scale=self.b)

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Values at unit-cube coordinates ``u`` of the distribution truncated to the range."""
        dist = self.frozen()
        lo = 0.0 if self.low is None else float(dist.cdf(self.low))
        hi = 1.0 if self.high is None else float(dist.cdf(self.high))
        x = dist.ppf(lo + np.asarray(u, float) * (hi - lo))
        if self.low is not None:  # an open bound (a clearance > 0) is never reached exactly
            x = np.maximum(x, np.nextafter(self.low, math.inf))
        if self.high is not None:
            x = np.minimum(x, self.high)
        return x


def parse_param(text: str, option: str = "param") -> "Param":
    """Parse ``PATH~uniform(a,b)`` or ``PATH~normal(mu,sd)`` (bounds are added later)."""
    from .axes import axis_keyword

    m = PARAM_PATTERN.fullmatch(text or "")
    usage = ("expected PATH~uniform(low,high) or PATH~normal(mean,sd), e.g. "
             "'meshes.*.backlash_um~uniform(60,100)'")
    if not m:
        raise InputError((option, f"{text!r}: {usage}"))
    key, dist, args = m.group(1), m.group(2), m.group(3).split(",")
    if dist not in DISTRIBUTIONS:
        raise InputError((option, f"{text!r}: unknown distribution {dist!r}; {usage}"))
    try:
        a, b = (float(v) for v in args)
    except ValueError:
        raise InputError((option, f"{text!r}: expected two numbers in the brackets; "
                          f"{usage}")) from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise InputError((option, f"{text!r}: expected finite numbers"))
    # A width below 1e-9 of the values (or below 1e-300) is no distribution: its CDF
    # overflows (uniform(0,5e-324)), and rounded to 12 digits every case is the same.
    least = max(MIN_RELATIVE_WIDTH * max(abs(a), abs(b) if dist == "uniform" else 0.0),
                MIN_WIDTH)
    if dist == "uniform" and not b - a >= least:
        raise InputError((option, f"{text!r}: expected low < high, at least {least:.3g} apart"))
    if dist == "normal" and not b >= least:
        raise InputError((option, f"{text!r}: expected a standard deviation >= {least:.3g}"))
    return Param(axis_keyword(key, option), dist, canonical(a), canonical(b))


def bounded(param: "Param", table: dict[str, Any]) -> "Param":
    """``param`` with its field's valid range (InputError if the range has no mass)."""
    from dataclasses import replace

    from .fields import field_of, is_path
    from .model import OVERRIDE_FIELDS

    if is_path(param.key):
        field = field_of(table, param.key)
        if field.kind is not float:
            raise InputError((param.key, "sampling needs a continuous (float) field; this "
                              "one is an integer"))
    elif param.key in OVERRIDE_FIELDS:
        field = OVERRIDE_FIELDS[param.key]
    else:  # temperature: the lubricant's range is checked per case
        field = None
    low, high = (None, None) if field is None else (field.low, field.high)
    p = replace(param, low=low, high=high)
    dist = p.frozen()
    mass = (1.0 if high is None else dist.cdf(high)) - (0.0 if low is None else dist.cdf(low))
    if not mass > 1e-12:
        raise InputError((param.key, f"{param.text} puts no probability inside the field's "
                          f"valid range, {field.accepted() if field else 'unbounded'}"))
    return p


def unit_points(n: int, d: int, method: str = "sobol", seed: int = 0) -> np.ndarray:
    """``(n, d)`` points in the unit cube, deterministic per ``seed``."""
    from scipy.stats import qmc

    if method == "sobol":
        with warnings.catch_warnings():  # n not a power of 2 loses balance, not validity
            warnings.simplefilter("ignore", UserWarning)
            return qmc.Sobol(d, scramble=True, rng=seed).random(n)
    if method == "lhs":
        return qmc.LatinHypercube(d, rng=seed).random(n)
    if method == "random":
        return np.random.default_rng(seed).random((n, d))
    raise InputError(("method", f"got {method!r}; expected one of {', '.join(METHODS)}"))


def sample_points(params: Sequence["Param"], n: int, method: str = "sobol",
                  seed: int = 0) -> list[dict[str, float]]:
    """The sample: ``n`` dicts ``{key: value}`` (canonical floats), one per case."""
    u = unit_points(n, len(params), method, seed)
    columns = [p.ppf(u[:, k]) for k, p in enumerate(params)]
    return [{p.key: canonical(float(col[i])) for p, col in zip(params, columns)}
            for i in range(n)]


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k/n``: ``(low, high)``."""
    if n <= 0:
        return (math.nan, math.nan)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    return (max(0.0, centre - half), min(1.0, centre + half))


def spearman(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Spearman rank correlation and its p-value (NaN when either is constant)."""
    from scipy import stats

    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return math.nan, math.nan
    res = stats.spearmanr(x, y)
    return float(res.statistic), float(res.pvalue)


def first_order_indices(params: Sequence["Param"], x: np.ndarray, y: np.ndarray, seed: int = 0
                        ) -> tuple[dict[str, tuple[float, float]] | None, str | None]:
    """First-order variance-based (Sobol') indices by SALib's RBD-FAST, or a note.

    RBD-FAST estimates the first-order indices from any sample (no Saltelli
    design needed). Returns ``({key: (S1, conf)}, None)`` or ``(None, note)``.
    """
    try:
        from SALib.analyze import rbd_fast
    except ImportError:
        return None, ("Sobol' indices skipped: SALib is not installed (pip install "
                      "'rattle-sweep[sensitivity]')")
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(y)
    # Few harmonics: a smooth response needs few, and on tens of cases more of
    # them add noise (M = 10, SALib's default, is meant for hundreds).
    harmonics = min(4, (n - 1) // 8)
    if harmonics < 1 or np.ptp(y) == 0:
        return None, f"Sobol' indices skipped: {n} cases are too few (or RR max is constant)"
    problem = {"num_vars": len(params), "names": [p.key for p in params],
               "bounds": [[float(x[:, k].min()), float(x[:, k].max())]
                          for k in range(len(params))]}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = rbd_fast.analyze(problem, x, y, M=harmonics, num_resamples=100, seed=seed)
    return {p.key: (float(s), float(c)) for p, s, c in zip(params, res["S1"], res["S1_conf"])}, \
        None


def summarise(frame: "pd.DataFrame", params: Sequence["Param"], wheels: Sequence[str],
              seed: int = 0) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[str]]:
    """Per wheel: P(RR max > 1) with its Wilson interval, and each parameter's influence.

    ``frame``: one row per finished case with a column per parameter key and
    one per wheel (RR max; NaN for a failed case, left out of the counts).
    Returns ``(probabilities, influence, notes)``: lists of dict rows.
    """
    probabilities: list[dict[str, Any]] = []
    influence: list[dict[str, Any]] = []
    notes: list[str] = []
    keys = [p.key for p in params]
    for wheel in wheels:
        rows = frame[np.isfinite(frame[wheel].to_numpy(float))]
        rr = rows[wheel]
        n, k = len(rows), int((rr > RATTLE_RR).sum())
        lo, hi = wilson_interval(k, n)
        probabilities.append({"wheel": wheel, "cases": n, "rattling": k,
                              "p_rattle": k / n if n else math.nan, "p_low": lo, "p_high": hi})
        x, y = rows[keys].to_numpy(float), rows[wheel].to_numpy(float)
        indices, note = first_order_indices(params, x, y, seed) if n else (None, None)
        if note and note not in notes:
            notes.append(note)
        for j, key in enumerate(keys):
            rho, pvalue = spearman(x[:, j], y)
            s1, conf = (indices or {}).get(key, (math.nan, math.nan))
            influence.append({"wheel": wheel, "param": key, "spearman": rho, "p_value": pvalue,
                              "sobol_s1": s1, "sobol_s1_conf": conf})
    return probabilities, influence, notes


__all__ = ["MAX_CASES", "METHODS", "Param", "parse_param", "bounded", "unit_points",
           "sample_points", "wilson_interval", "spearman", "first_order_indices", "summarise"]
