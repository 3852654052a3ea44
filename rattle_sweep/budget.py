"""What a case will cost and resolve, checked before it runs (issue 13).

A case that passes the file checks may still ask for more than a machine has
(a window of hours, a step of picoseconds) or for a step that cannot follow
the fastest line of its input. Both are refused here, in one line naming the
setting and the accepted range, before anything is allocated or written:

* every mesh frequency and every excitation line gets at least
  :data:`MIN_STEPS_PER_PERIOD` steps per period (docs/numerics.md);
* the settling span covers at least two engine cycles (the settling test
  compares the last two, MODEL.md §7);
* the analysis window, rounded to whole revolutions, stays within the
  solver's 600 s;
* the steps and the memory of one case stay below a :class:`Budget` that an
  option raises (``--max-steps``, ``--max-memory-gib``).
"""

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .errors import InputError
from .kernels import layout

if TYPE_CHECKING:
    from .model import Case

MIN_STEPS_PER_PERIOD = 40  # of the fastest mesh or excitation line: a table row per 9°
MAX_WINDOW_S = 600.0
# Peak memory growth of a case over its kernel output arrays (the arrays, their
# spectra and the frames written), measured with /usr/bin/time-style max RSS:
# 2.9x on the transaxle with a 10 s window, 3.4x on the pair with 20 s.
MEMORY_FACTOR = 3.5
BYTES_PER_FLOAT = 8


@dataclass(frozen=True)
class Budget:
    """The most one case may cost; a sweep checks every case before the first runs."""

    max_steps: float = 1e9  # about 20 min of the transaxle's kernel
    max_memory_gib: float = 4.0

    def check(self) -> "Budget":
        """Raise InputError naming a bad limit."""
        for name, value, low in (("max_steps", self.max_steps, 1e3),
                                 ("max_memory_gib", self.max_memory_gib, 0.01)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= low):
                raise InputError((name.replace("_", "-"), f"got {value!r}; expected a "
                                  f"finite number >= {low:g}"))
        return self


def fastest_line_hz(case: "Case") -> tuple[float, str]:
    """``(frequency [Hz], what)`` of the fastest mesh or excitation line of a case."""
    from .model import kinematic_ratios

    kappa, _ = kinematic_ratios(case.gearbox)
    lines = [(m.geometry.teeth_driver * kappa[m.driver] * case.idle_rpm / 60.0,
              f"mesh {m.name}") for m in case.gearbox.meshes]
    omega = [w for w in case.series.omega if math.isfinite(w)]
    if omega:
        lines.append((max(omega) / (2.0 * math.pi), "excitation line"))
    return max(lines)


def estimate(case: "Case") -> tuple[int, float]:
    """``(steps, memory GiB)`` of a case, before it runs."""
    from .model import steps_for

    dt, n_settle, n_window, block = steps_for(case.solver, case.idle_rpm)
    gb = case.gearbox
    per_sample = (len(gb.wheels) * len(layout.WHEEL_CHANNELS)
                  + 2 * sum(s.lateral for s in gb.shafts) * len(layout.SHAFT_CHANNELS))
    n_store = (n_settle + n_window) // block
    gib = MEMORY_FACTOR * n_store * per_sample * BYTES_PER_FLOAT / 2**30
    if gb.casing is not None:  # its tables, and the accelerance at every FFT bin (§12)
        gib += (gb.casing.nbytes() + gb.casing.response_bytes(n_store)) / 2**30
    return n_settle + n_window, gib


def check_case(case: "Case", budget: Budget | None = None) -> tuple[int, float]:
    """Raise InputError if the case cannot be resolved or costs more than ``budget``."""
    from .model import steps_for

    budget = (budget or Budget()).check()
    s = case.solver
    dt, n_settle, n_window, _ = steps_for(s, case.idle_rpm)
    problems = []
    f_max, what = fastest_line_hz(case)
    if f_max * dt * MIN_STEPS_PER_PERIOD > 1.0:
        problems.append(("dt_us", f"got {s.dt_us:g}; the {what} at {f_max:.5g} Hz needs "
                         f"{MIN_STEPS_PER_PERIOD} steps a period: expected dt_us <= "
                         f"{1e6 / (f_max * MIN_STEPS_PER_PERIOD):.4g}"))
    cycle_s = 2.0 * 60.0 / case.idle_rpm  # a four-stroke engine cycle
    if s.settle_s < 2.0 * cycle_s:
        problems.append(("settle_s", f"got {s.settle_s:g}; two engine cycles at "
                         f"{case.idle_rpm:g} rpm take {2 * cycle_s:.4g} s: expected settle_s "
                         f">= {2 * cycle_s:.4g} s"))
    window_s = n_window * dt
    if window_s > MAX_WINDOW_S:
        problems.append(("duration_s", f"got {s.duration_s:g}; rounded to whole revolutions "
                         f"at {case.idle_rpm:g} rpm it is {window_s:.4g} s; expected at most "
                         f"{MAX_WINDOW_S:g} s"))
    steps, gib = estimate(case)
    if steps > budget.max_steps:
        problems.append(("max-steps", f"the case needs {steps:.3g} steps; the limit is "
                         f"{budget.max_steps:.3g} (raise --max-steps, or dt_us, or shorten "
                         "settle_s and duration_s)"))
    if gib > budget.max_memory_gib:
        problems.append(("max-memory-gib", f"the case needs about {gib:.3g} GiB; the limit is "
                         f"{budget.max_memory_gib:g} GiB (raise --max-memory-gib, or shorten "
                         "settle_s and duration_s)"))
    if problems:
        raise InputError(problems)
    return steps, gib
