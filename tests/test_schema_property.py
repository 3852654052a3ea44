"""Property (issue 13): whatever ``gearbox check`` accepts runs to a status row, or is refused.

Hypothesis changes one to three numeric keys of the built-in ``pair`` to any
value inside the schema's own bounds (so the search covers the plausibility
limits themselves, where the hangs and overflows were) and then either
resolves the case, which must raise nothing but an InputError, or computes
it, which must end in a status row that is not ``error`` (an ``error`` row is an
exception no check foresaw). Derandomised, so CI runs the same examples
every time; the deadline only guards against a hang (a case takes about 1 s).
"""

import copy
import datetime
import tomllib
from importlib import resources

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rattle_sweep.compute import compute
from rattle_sweep.errors import InputError
from rattle_sweep.excitation import ORDER_FIELDS
from rattle_sweep.gearbox.schema import MODEL_FIELDS, SECTIONS
from rattle_sweep.lubricant import LUBRICANT_FIELDS
from rattle_sweep.model import Solver, resolve_case
from rattle_sweep.status import STATUSES

PAIR = tomllib.loads(resources.files("rattle_sweep.gearboxes").joinpath("pair.toml").read_text())
SOLVER = Solver(duration_s=0.05)


def numeric_keys():
    """``(path, field)`` of every numeric key the pair has or could have."""
    keys = []
    for section, fields in SECTIONS.items():
        for entry in PAIR.get(section, {}):
            keys += [((section, entry, k), f) for k, f in fields.items()
                     if f.kind in (float, int) and (section != "bodies" or entry != "input")]
    for section, fields in (("excitation", ORDER_FIELDS), ("model", MODEL_FIELDS),
                            ("lubricant", LUBRICANT_FIELDS)):
        keys += [((section, k), f) for k, f in fields.items() if f.kind in (float, int)
                 and k not in ("min_temperature_c", "max_temperature_c", "viscosity_pa_s")]
    return keys


KEYS = numeric_keys()


@st.composite
def value_of(draw, field):
    low = -1e6 if field.low is None else field.low
    high = 1e6 if field.high is None else field.high
    if field.kind is int:
        return draw(st.integers(int(low), int(high)))
    return draw(st.floats(low, high, exclude_min=field.open_low, exclude_max=field.open_high,
                          allow_nan=False, allow_infinity=False))


@st.composite
def changed_pair(draw):
    table = copy.deepcopy(PAIR)
    chosen = draw(st.lists(st.sampled_from(range(len(KEYS))), min_size=1, max_size=3,
                           unique=True))
    for index in chosen:
        path, field = KEYS[index]
        node = table
        for key in path[:-1]:
            node = node.setdefault(key, {})
        node[path[-1]] = draw(value_of(field))
    return table


@settings(max_examples=40, derandomize=True, deadline=datetime.timedelta(seconds=120),
          suppress_health_check=[HealthCheck.too_slow], database=None)
@given(changed_pair())
def test_an_accepted_gearbox_runs_to_a_status_row_or_is_refused(table):
    try:
        case = resolve_case(table, solver=SOLVER)
    except InputError:
        return  # refused with its fields named: the other half of the property
    result = compute(case)
    assert result.status in {s.name for s in STATUSES}
    assert result.status != "error", result.case["message"]
