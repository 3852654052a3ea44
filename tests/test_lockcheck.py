import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))

from lockcheck import locked  # noqa: E402


def test_a_universal_lock_counts_only_the_pin_whose_marker_holds(tmp_path):
    # uv's universal lock pins pyuff twice under exclusive markers; reading the second one
    # regardless made the bench refuse a venv that matches the lock (found by make bench).
    lock = tmp_path / "requirements.lock"
    lock.write_text("numpy==2.4.6\n    # via x\n"
                    "pyuff==2.5.8 ; python_full_version < '3.0'\n"
                    "pyuff==2.8.0 ; python_full_version >= '3.0'\n")
    assert locked(lock) == {"numpy": "2.4.6", "pyuff": "2.8.0"}


def test_the_bench_refuses_to_write_tables_when_a_version_differs(tmp_path):
    from lockcheck import refuse_unlocked

    lock = tmp_path / "requirements.lock"
    lock.write_text("numpy==0.0.1\n")
    with pytest.raises(SystemExit) as exc:
        refuse_unlocked(lock)
    assert exc.value.code == 2
