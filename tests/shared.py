"""Helpers shared by the test modules: the CLI in-process and bitwise frame equality."""

import numpy as np
import pandas as pd
from typer.testing import CliRunner

from rattle_sweep.cli import app


def invoke(*args):
    """Run ``rattle-sweep ARGS`` in this process (typer's runner); its Result."""
    return CliRunner().invoke(app, [str(a) for a in args])


def assert_bitwise_equal(a, b):
    """Equal frames, floats compared by their bits (NaN == NaN, 0.0 != -0.0)."""
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    for col in a.columns:
        if pd.api.types.is_float_dtype(a[col]):
            bits_a = a[col].to_numpy(np.float64).view(np.uint64)
            bits_b = b[col].to_numpy(np.float64).view(np.uint64)
            assert np.array_equal(bits_a, bits_b), f"{col} differs in its bits"
