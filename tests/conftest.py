"""Shared, expensive runs: computed once per test session."""

import pytest

from rattle_sweep import simulate

PAIR_TEMPERATURES_C = (20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0)
SHORT_WINDOW_S = 0.3  # 4 crank revolutions: enough for the RR and film verdicts


@pytest.fixture(scope="session")
def pair_by_temperature():
    """The built-in pair over 20:80:10 °C with a short analysis window."""
    return {t: simulate("pair", temperature_c=t, duration_s=SHORT_WINDOW_S, timeseries=False)
            for t in PAIR_TEMPERATURES_C}
