"""The prescribed input-shaft motion (MODEL.md §2).

Both forms end as one harmonic series of angular acceleration,
``φ̈_in = Σ a_k sin(ω_k t + θ_k)`` about a mean speed ``Ω``, whose exact
integrals give ``φ̇_in = Ω − Σ (a_k/ω_k) cos(ω_k t + θ_k)`` (zero-mean
fluctuation) and ``φ_in`` with ``φ_in(0) = 0``. So the three are always exactly
consistent, whether the series came from engine orders or a measured record.
"""

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .schema import Field, check_table, positive

ENGINE_CYCLE_REVS = 2.0  # a four-stroke engine cycle is two crank revolutions

# Shared by both kinds (MODEL.md §2 v3): an amplitude factor on the fluctuating
# part, and seeded cycle-to-cycle variability (coefficient of variation σ).
VARIATION_FIELDS = {
    "scale": Field(float, 1.0, low=0.0, high=100.0),
    "cycle_cov": Field(float, 0.0, low=0.0, high=0.3),
    "seed": Field(int, 0, low=0, high=2**63 - 1),
}
MAX_RECORD_CYCLES = 4096  # longest record period searched for the variability's grid

# Plausibility bounds (issue 13): an idle speed, orders a crank can excite, an
# irregularity far above any engine's, and a record band the step can resolve.
IDLE_RPM = Field(float, low=100.0, high=10_000.0, unit="rpm",
                 why="idle and low crawl speeds of car engines lie well inside it")
ORDER_FIELDS = {
    "kind": Field(str, "orders", choices=("orders", "measured")),
    "idle_rpm": IDLE_RPM,
    "orders": Field(list, low=0.1, high=100.0,
                    why="half orders are the slowest a four-stroke crank shows; above 100 "
                    "they lie beyond the analysis band"),
    "accel_rad_s2": Field(list, None, low=0.0, high=1e5, unit="rad/s^2",
                          why="an idling engine's crank irregularity is below 1e4 rad/s^2"),
    "speed_fluctuation_rpm": Field(list, None, low=0.0, high=1000.0, unit="rpm",
                                   why="a fluctuation beyond it would stop an idling engine"),
    "phases_deg": Field(list, None, low=-3600.0, high=3600.0, unit="deg"),
    **VARIATION_FIELDS,
}
MEASURED_FIELDS = {
    "kind": Field(str, choices=("orders", "measured")),
    "file": Field(str),
    "idle_rpm": replace(IDLE_RPM, default=None),
    "max_frequency_hz": positive("Hz", default=1000.0, high=20_000.0,
                                 why="above the 6 kHz analysis band with margin"),
    **VARIATION_FIELDS,
}


@dataclass(frozen=True)
class Excitation:
    """A checked ``[excitation]`` table (MODEL.md §2), units in the names.

    ``kind`` ``orders``: ``idle_rpm`` and, per engine order, ``accel_rad_s2`` or
    ``speed_fluctuation_rpm`` (±rpm) and optional ``phases_deg``; ``measured``:
    a record ``file`` (absolute path), its Fourier series up to
    ``max_frequency_hz``. Both: ``scale`` on the fluctuating part, seeded
    cycle-to-cycle variability ``cycle_cov`` (σ, 0 = off) with ``seed``.
    """

    kind: str = "orders"
    idle_rpm: float | None = None
    orders: tuple[float, ...] | None = None
    accel_rad_s2: tuple[float, ...] | None = None
    speed_fluctuation_rpm: tuple[float, ...] | None = None
    phases_deg: tuple[float, ...] | None = None
    file: str | None = None
    max_frequency_hz: float = 1000.0
    scale: float = 1.0
    cycle_cov: float = 0.0
    seed: int = 0

    @classmethod
    def of(cls, table: "Excitation | dict[str, Any]") -> "Excitation":
        """An Excitation from itself or from a table (missing keys: the defaults)."""
        if isinstance(table, Excitation):
            return table
        known: dict[str, Any] = {k: (tuple(v) if isinstance(v, list) else v)
                                 for k, v in table.items()
                 if k in cls.__dataclass_fields__ and v is not None}
        return cls(**known)

    def replaced(self, **changes: Any) -> "Excitation":
        """A copy with some fields changed."""
        return replace(self, **changes)


@dataclass(frozen=True)
class HarmonicSeries:
    """Input-shaft motion as a harmonic series of angular acceleration.

    Attributes
    ----------
    mean_speed : float [rad/s]
    omega : ndarray (n,) [rad/s]  angular frequency of each harmonic
    accel : ndarray (n,) [rad/s^2] amplitude of each harmonic
    phase : ndarray (n,) [rad]
    """

    mean_speed: float
    omega: np.ndarray
    accel: np.ndarray
    phase: np.ndarray

    @property
    def phi_offset(self) -> float:
        """Constant making ``φ_in(0) = 0`` [rad]."""
        return float(np.sum(self.accel / self.omega**2 * np.sin(self.phase)))

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(φ, φ̇, φ̈)`` of the input at times ``t`` [s] (numpy reference)."""
        t = np.asarray(t, dtype=float)[..., None]
        arg = self.omega * t + self.phase
        acc = (self.accel * np.sin(arg)).sum(-1)
        vel = self.mean_speed - (self.accel / self.omega * np.cos(arg)).sum(-1)
        ang = (self.mean_speed * t[..., 0] - (self.accel / self.omega**2 * np.sin(arg)).sum(-1)
               + self.phi_offset)
        return ang, vel, acc


def check_excitation_table(table: Any, path: str, problems: list[tuple[str, str]],
                           base_dir: Path | None = None) -> dict[str, Any] | None:
    """Validate an ``[excitation]`` table; return the checked dict (problems appended)."""
    if not isinstance(table, dict):
        problems.append((path, "missing or not a table; expected kind = 'orders' (idle_rpm, "
                         "orders, accel_rad_s2 or speed_fluctuation_rpm) or kind = 'measured'"))
        return None
    kind = table.get("kind", "orders")
    if kind == "measured":
        out = check_table(table, MEASURED_FIELDS, path, problems)
        if out["file"] is not None:
            file = Path(out["file"])
            if not file.is_absolute() and base_dir is not None:
                file = Path(base_dir) / file
            out["file"] = str(file)
        return out
    out = check_table(table, ORDER_FIELDS, path, problems)
    orders = out["orders"]
    if orders is None:
        return out
    if not orders:
        problems.append((f"{path}.orders", "expected at least one engine order"))
    present = [k for k in ("accel_rad_s2", "speed_fluctuation_rpm") if k in table]
    if len(present) != 1:
        problems.append((path, "give exactly one of accel_rad_s2, speed_fluctuation_rpm"))
    given = [k for k in present if out[k] is not None]
    for key in given + (["phases_deg"] if out["phases_deg"] is not None else []):
        if len(out[key]) != len(orders):
            problems.append((f"{path}.{key}", f"expected {len(orders)} values, one per order"))
    return out


def series_from_orders(table: "Excitation | dict[str, Any]",
                       idle_rpm: float | None = None) -> HarmonicSeries:
    """Build the series from a checked ``kind = 'orders'`` excitation (record or table)."""
    exc = Excitation.of(table)
    rpm = exc.idle_rpm if idle_rpm is None else idle_rpm
    assert rpm is not None  # a checked 'orders' table has its idle speed
    mean = 2.0 * math.pi * rpm / 60.0
    orders = np.asarray(exc.orders, dtype=float)
    omega = orders * mean
    if exc.accel_rad_s2 is not None:
        accel = np.asarray(exc.accel_rad_s2, dtype=float)
    else:  # ±Δω per order: A_k = k Ω Δω_k
        accel = omega * np.asarray(exc.speed_fluctuation_rpm) * (2.0 * math.pi / 60.0)
    phases = exc.phases_deg
    phase = np.radians(phases) if phases is not None else np.zeros_like(omega)
    return HarmonicSeries(mean, omega, accel, np.asarray(phase, dtype=float))


def series_from_record(table: "Excitation | dict[str, Any]", idle_rpm: float | None = None,
                       field: str = "excitation.file") -> HarmonicSeries:
    """Fourier series (to ``max_frequency_hz``) of a measured record, cut to whole cycles."""
    from .readers import read_record

    exc = Excitation.of(table)
    assert exc.file is not None  # a checked 'measured' table has its file
    t, column, v = read_record(exc.file, field)
    if column == "accel_rad_s2":
        rpm = idle_rpm if idle_rpm is not None else exc.idle_rpm
        if rpm is None:
            raise InputError(("excitation.idle_rpm", "required with an acceleration record; "
                              "expected the mean speed in rpm"))
        mean = 2.0 * math.pi * rpm / 60.0
    else:
        if idle_rpm is not None:
            raise InputError(("idle_rpm", "a measured speed record sets its own mean speed; "
                              "it cannot be overridden or swept"))
        if exc.idle_rpm is not None:
            raise InputError(("excitation.idle_rpm", "a measured speed record sets its own "
                              "mean speed; remove idle_rpm (it is for acceleration records)"))
        speed = v * (2.0 * math.pi / 60.0) if column == "speed_rpm" else v
        mean = float(np.trapezoid(speed, t) / (t[-1] - t[0]))
    if not mean > 0:
        raise InputError((field, "mean speed must be positive"))
    n = max(1024, int(2 ** math.ceil(math.log2(len(t)))))
    # The cut depends on the mean speed and, for a speed record, the mean on the
    # cut: iterate to the fixed point (each pass shrinks the error ~100 times).
    for _ in range(20):
        cycle = ENGINE_CYCLE_REVS * 2.0 * math.pi / mean
        n_cycles = int((t[-1] - t[0]) // cycle)
        if n_cycles < 1:
            raise InputError((field, f"record of {t[-1] - t[0]:.4g} s is shorter than one "
                              f"engine cycle ({cycle:.4g} s)"))
        length = n_cycles * cycle
        grid = t[0] + np.arange(n) * (length / n)
        samples = np.interp(grid, t, v)
        if column == "accel_rad_s2":
            break
        new_mean = samples.mean() * (2.0 * math.pi / 60.0 if column == "speed_rpm" else 1.0)
        converged = abs(new_mean - mean) <= 1e-13 * mean
        mean = new_mean
        if converged:
            break
    coeffs = np.fft.rfft(samples) / n
    freq = np.arange(coeffs.size) / length
    keep = (freq > 0) & (freq <= exc.max_frequency_hz) & (
        np.arange(coeffs.size) < n // 2)
    omega = 2.0 * math.pi * freq[keep]
    amp = 2.0 * np.abs(coeffs[keep])
    psi = np.angle(coeffs[keep])  # sample = Σ amp cos(ω t' + psi), t' from the cut start
    if column == "accel_rad_s2":
        accel, phase = amp, psi + math.pi / 2.0  # cos(x) = sin(x + π/2)
    else:
        scale = 2.0 * math.pi / 60.0 if column == "speed_rpm" else 1.0
        accel, phase = amp * scale * omega, psi + math.pi  # d/dt of a cosine speed term
    return HarmonicSeries(mean, omega, accel, phase)


def scaled(series: HarmonicSeries, factor: float) -> HarmonicSeries:
    """The series with its fluctuating part multiplied by ``factor``."""
    if factor == 1.0:
        return series
    return HarmonicSeries(series.mean_speed, series.omega, series.accel * factor, series.phase)


def _record_cycles(series: HarmonicSeries) -> int:
    """Smallest whole number of engine cycles over which ``series`` is periodic."""
    cycle_omega = 2.0 * math.pi / (ENGINE_CYCLE_REVS * 2.0 * math.pi / series.mean_speed)
    for q in range(1, MAX_RECORD_CYCLES + 1):
        n = series.omega * q / cycle_omega
        if np.all(np.abs(n - np.round(n)) <= 1e-6 * np.maximum(1.0, n)):
            return q
    raise InputError(("excitation.cycle_cov", "cycle-to-cycle variability needs an excitation "
                      "periodic over whole engine cycles (orders that are multiples of 0.5)"))


def with_cycle_variability(series: HarmonicSeries, cov: float, seed: int,
                           span_s: float) -> HarmonicSeries:
    """Seeded cycle-to-cycle variability (MODEL.md §2 v3) as an exact Fourier series.

    Engine cycle ``k`` (two crank revolutions) gets the factor ``1 + cov ε_k`` on
    the fluctuating acceleration, ``ε_k`` standard normal from
    ``numpy.random.default_rng(seed)``. The factors are blended by the
    trigonometric interpolant through the cycle centres, whose period is the
    whole number of cycles ``N`` covering ``span_s`` [s] (a multiple of the
    series' own period), so nothing repeats inside the simulated span and the
    product is again a finite harmonic series: ``φ, φ̇, φ̈`` stay exact
    integrals of one another. Each line ``ω_j`` becomes lines at
    ``ω_j ± n ω_0`` (``ω_0 = 2π / (N T_cycle)``, ``n ≤ N/2``).
    """
    cycle_s = ENGINE_CYCLE_REVS * 2.0 * math.pi / series.mean_speed
    q = _record_cycles(series)
    n_cycles = q * max(1, math.ceil(span_s / (q * cycle_s) - 1e-9))
    omega0 = 2.0 * math.pi / (n_cycles * cycle_s)
    eps = np.random.default_rng(seed).standard_normal(n_cycles)
    # Trigonometric interpolant through (k T_cycle, eps_k) in τ = t − T_cycle/2:
    # m(τ) − 1 = cov Re Σ_n d_n e^{i n ω0 τ}.
    d = np.fft.rfft(eps) / n_cycles
    d[1:] *= 2.0
    if n_cycles % 2 == 0:
        d[-1] *= 0.5  # the Nyquist term is shared by ±N/2
    shift = np.arange(d.size) * omega0 * 0.5 * cycle_s
    mod_amp, mod_phase = cov * np.abs(d), np.angle(d) - shift
    index = np.round(series.omega / omega0).astype(np.int64)
    top = int(index.max()) + d.size
    phasor = np.zeros(top + 1, dtype=complex)  # Σ of a e^{iθ} per line index
    np.add.at(phasor, index, series.accel * np.exp(1j * series.phase))
    for n in range(d.size):  # sin(x) cos(y) = [sin(x + y) + sin(x − y)] / 2
        half = 0.5 * series.accel * mod_amp[n]
        np.add.at(phasor, index + n, half * np.exp(1j * (series.phase + mod_phase[n])))
        lower = index - n
        # sin(−w t + θ) = sin(w t − θ + π): fold a negative line onto its mirror.
        folded = np.where(lower >= 0, series.phase - mod_phase[n],
                          math.pi - series.phase + mod_phase[n])
        np.add.at(phasor, np.abs(lower), half * np.exp(1j * folded))
    phasor[0] = 0.0  # a constant acceleration would make the mean speed drift
    keep = np.nonzero(np.abs(phasor) > 1e-12 * np.abs(phasor).max())[0]
    return HarmonicSeries(series.mean_speed, keep * omega0, np.abs(phasor[keep]),
                          np.angle(phasor[keep]))


def build_series(table: "Excitation | dict[str, Any]", idle_rpm: float | None = None,
                 span_s: float | None = None) -> HarmonicSeries:
    """The input motion of a checked excitation table, optionally at another idle speed.

    ``span_s`` [s], the simulated span (settling + window), is needed when the
    table asks for cycle-to-cycle variability.
    """
    exc = Excitation.of(table)
    if exc.kind == "measured":
        series = series_from_record(exc, idle_rpm)
    else:
        series = series_from_orders(exc, idle_rpm)
    series = scaled(series, exc.scale)
    cov = exc.cycle_cov
    if cov > 0.0:
        if span_s is None:
            raise ValueError("cycle_cov needs the simulated span")
        series = with_cycle_variability(series, cov, exc.seed, span_s)
    return series
