"""The range grammar of sweep axes (``rattle_sweep.ranges``).

``start:stop:step`` includes the stop when it lies on the grid (to 1e-9 of the
step) and excludes it otherwise; a comma list keeps its order and drops
duplicates; every value is canonical (12 significant digits), so that a value
reached by arithmetic equals the same value typed. Bad text is an InputError
naming the field.
"""

import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from rattle_sweep.errors import InputError
from rattle_sweep.ranges import GRID_TOLERANCE, MAX_VALUES, canonical, parse_range


# ------------------------------------------------------------------- the grammar
def test_inclusive_stop_on_the_grid():
    values = parse_range("20:80:5")
    assert len(values) == 13
    assert values[0] == 20.0 and values[-1] == 80.0
    assert values == [20.0 + 5.0 * k for k in range(13)]


def test_stop_off_the_grid_is_excluded():
    assert parse_range("20:81:5") == parse_range("20:80:5")
    assert parse_range("20:84.999:5")[-1] == 80.0
    assert parse_range("20:85:5")[-1] == 85.0


def test_single_value_range():
    assert parse_range("20:20:5") == [20.0]
    assert parse_range("20:24:5") == [20.0]


def test_stop_within_tolerance_of_the_grid_is_included():
    # 0.3 / 0.1 is 2.9999999999999996 in binary floating point
    assert parse_range("0:0.3:0.1") == [0.0, 0.1, 0.2, 0.3]
    # a stop short of a grid point by less than 1e-9 of the step is on the grid ...
    assert parse_range(f"0:{1 - 0.5 * GRID_TOLERANCE * 0.25!r}:0.25")[-1] == 1.0
    assert parse_range(f"0:{3 - 0.5 * GRID_TOLERANCE!r}:1")[-1] == 3.0
    # ... short by more than that is not
    assert parse_range(f"0:{1 - 4 * GRID_TOLERANCE * 0.25!r}:0.25")[-1] == 0.75
    assert parse_range(f"0:{3 - 2 * GRID_TOLERANCE!r}:1")[-1] == 2.0


def test_negative_values():
    assert parse_range("-20:40:10") == [-20.0, -10.0, 0.0, 10.0, 20.0, 30.0, 40.0]
    assert parse_range("-40:-20:10") == [-40.0, -30.0, -20.0]
    assert parse_range("-5,5") == [-5.0, 5.0]


def test_whitespace_is_ignored():
    assert parse_range(" 20 : 80 : 30 ") == [20.0, 50.0, 80.0]
    assert parse_range(" 20 , 40 ") == [20.0, 40.0]


def test_comma_list_keeps_order_and_drops_duplicates():
    assert parse_range("60,20,40") == [60.0, 20.0, 40.0]
    assert parse_range("20,39.4,80,20,39.40") == [20.0, 39.4, 80.0]
    assert parse_range("1e1,10,10.0,2") == [10.0, 2.0]
    assert parse_range("40") == [40.0]
    assert parse_range("20,40,") == [20.0, 40.0]  # a trailing comma is harmless


def test_comma_list_duplicates_after_canonicalisation():
    assert parse_range(f"0.3,{0.1 * 3}") == [0.3]


def test_canonical():
    assert 0.1 * 3 != 0.3
    assert canonical(0.1 * 3) == canonical(0.3) == 0.3
    assert hash(canonical(0.1 * 3)) == hash(canonical(0.3))
    assert canonical(1 / 3) == 0.333333333333
    assert canonical(123456789.123456789) == 123456789.123
    assert math.copysign(1.0, canonical(-0.0)) == 1.0
    assert canonical(-1e-30) == -1e-30  # small values keep 12 significant digits


def test_grid_values_are_canonical():
    values = parse_range("0:1:0.1")
    assert values == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    assert parse_range("0:1:0.1")[3] == parse_range("0.3")[0]
    assert set(parse_range("0.1:0.7:0.3")) == set(parse_range("0.1,0.4,0.7"))


def test_grid_point_at_zero_is_zero():
    values = parse_range("-0.3:0.3:0.1")
    assert len(values) == 7
    assert 0.0 in values
    assert values == parse_range("-0.3,-0.2,-0.1,0,0.1,0.2,0.3")
    assert parse_range("-1:1:0.1")[10] == 0.0
    assert parse_range("-20:40:0.1")[200] == 0.0


def test_grid_start_is_the_typed_start():
    assert parse_range("1.978515625:1000:27")[0] == 1.978515625
    assert parse_range("20.123456789:100000:10")[0] == parse_range("20.123456789")[0]


def test_too_many_values_is_rejected():
    with pytest.raises(InputError) as err:
        parse_range(f"0:{MAX_VALUES}:1", "temperature")
    assert err.value.problems[0][0] == "temperature"
    assert str(MAX_VALUES) in err.value.problems[0][1]
    assert len(parse_range(f"1:{MAX_VALUES}:1")) == MAX_VALUES


# ------------------------------------------------------------------ rejections
BAD = [
    ("20:80:0", "step must be positive"),
    ("20:80:-5", "step must be positive"),
    ("20:80:-0", "step must be positive"),
    ("20:80:nan", "not finite"),
    ("20:80:inf", "not finite"),
    ("20:80:-inf", "not finite"),
    ("80:20:5", "below start"),
    ("a:b:c", "not a number"),
    ("20::5", "not a number"),
    (":80:5", "not a number"),
    ("1:2", "three numbers"),
    ("1:2:3:4", "three numbers"),
    ("", "empty"),
    ("   ", "empty"),
    (",", "empty"),
    (" , ,", "empty"),
    ("nan", "not finite"),
    ("inf", "not finite"),
    ("-inf", "not finite"),
    ("20,nan", "not finite"),
    ("20,abc", "not a number"),
    ("1e999", "not finite"),
    ("nan:80:5", "not finite"),
    ("20:inf:5", "not finite"),
]


@pytest.mark.parametrize(("text", "said"), BAD)
def test_bad_ranges_raise_input_error_naming_the_field(text, said):
    with pytest.raises(InputError) as err:
        parse_range(text, "clearance")
    problems = err.value.problems
    assert len(problems) == 1
    field, message = problems[0]
    assert field == "clearance"
    assert said in message
    assert str(err.value).startswith("clearance: ")
    assert isinstance(err.value, ValueError)


def test_default_field_name():
    with pytest.raises(InputError) as err:
        parse_range("1:2")
    assert err.value.problems[0][0] == "range"


def test_stop_below_start_message_names_both():
    with pytest.raises(InputError) as err:
        parse_range("80:20:5", "temperature")
    message = err.value.problems[0][1]
    assert "80" in message and "20" in message and "start <= stop" in message


# ------------------------------------------------------------- property-based
starts = st.floats(-1000, 1000, allow_nan=False, allow_infinity=False)
steps = st.floats(0.01, 100, allow_nan=False, allow_infinity=False)


@settings(database=None, derandomize=True)
@given(start=starts, step=steps, count=st.integers(0, 200))
@example(start=0.0, step=0.1, count=3)
@example(start=-20.0, step=10.0, count=6)
@example(start=0.1, step=0.1, count=199)
@example(start=-0.3, step=0.1, count=6)
@example(start=1.978515625, step=27.0, count=37)
def test_grid_properties(start, step, count):
    stop = start + count * step
    values = parse_range(f"{start!r}:{stop!r}:{step!r}", "axis")
    assert len(values) == count + 1
    scale = max(abs(start), abs(stop), step)
    # exactly canonical(start) where the start has no more digits than the range's
    # scale keeps (test_grid_start_is_the_typed_start covers the others)
    assert values[0] == pytest.approx(canonical(start), rel=1e-11, abs=1e-11 * scale)
    if start == round(start, 2):
        assert values[0] == canonical(start)
    assert all(b > a for a, b in zip(values, values[1:]))
    for a, b in zip(values, values[1:]):
        assert b - a == pytest.approx(step, rel=1e-9, abs=1e-10 * scale)
    assert values[-1] == pytest.approx(stop, rel=1e-9, abs=1e-10 * scale)
    assert all(v == canonical(v) for v in values)


@settings(database=None, derandomize=True)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False), min_size=1,
                max_size=20))
def test_comma_list_round_trips(values):
    parsed = parse_range(",".join(repr(v) for v in values), "axis")
    expected = list(dict.fromkeys(canonical(v) for v in values))
    assert parsed == expected
    # every parsed value reads back as itself, alone or as a list
    for v in parsed:
        assert parse_range(repr(v)) == [v]
        assert parse_range(str(v)) == [v]
    assert parse_range(",".join(str(v) for v in parsed)) == parsed


@settings(database=None, derandomize=True)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_canonical_is_idempotent(value):
    once = canonical(value)
    assert canonical(once) == once
    assert once == pytest.approx(value, rel=1e-11, abs=0.0) or value == 0.0
