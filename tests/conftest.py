"""Shared test settings (the shared expensive runs are session fixtures in their files).

The fast tier (``make test-fast``, ``pytest -m fast``): the modules below check
kernels, records, parsers and input errors without running a sweep; together
they take well under a minute on a warm Numba cache. A module joins the tier
only when none of its tests runs a full case.
"""

from pathlib import Path

import pytest

FAST_MODULES = frozenset({
    "test_arith", "test_case_identity", "test_excitation", "test_lubricant", "test_ranges",
    "test_reynolds", "test_tables", "test_tempfiles", "test_pair_model", "test_settling",
    "test_transaxle", "test_geometry_properties", "test_cli_input_errors", "test_parsers",
    "test_readme_requests", "test_benchmark_sections",
})


def pytest_collection_modifyitems(config, items):
    for item in items:
        if Path(str(item.fspath)).stem in FAST_MODULES:
            item.add_marker(pytest.mark.fast)
