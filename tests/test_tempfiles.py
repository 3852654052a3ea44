"""Temp files beside their destination: nothing left behind, whatever interrupts.

The SIGTERM test of test_reliability once found a ``metrics/.<case>.<random>.tmp``
after the sweep stopped: ``tempfile.mkstemp`` had created the file and the
signal's handler ran before mkstemp returned its name. These tests interrupt at
that moment and at the others.
"""

import os

import pytest

from rattle_sweep import storage, tables, tempfiles


def interrupt_after_creating(monkeypatch):
    """``os.open`` creates its file, then Ctrl-C lands before the caller sees it."""
    real_open = os.open

    def open_then_interrupt(*args, **kwargs):
        real_open(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(tempfiles.os, "open", open_then_interrupt)


def test_an_interrupt_as_the_temp_file_is_created_leaves_nothing(tmp_path, monkeypatch):
    interrupt_after_creating(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        storage.atomic_text("data", tmp_path / "a.txt")
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


def test_an_interrupt_while_writing_leaves_nothing_and_keeps_the_old_file(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old")

    def write(tmp):
        tmp.write_text("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        storage.atomic_file(target, write)
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"] and target.read_text() == "old"


def test_a_taken_name_is_skipped_and_never_removed(tmp_path, monkeypatch):
    names = iter(["0" * 16, "1" * 16])
    monkeypatch.setattr(tempfiles.secrets, "token_hex", lambda n: next(names))
    other = tmp_path / f".a.{'0' * 16}.tmp"
    other.write_text("another writer's")
    storage.atomic_text("data", tmp_path / "a.txt")
    assert sorted(p.name for p in tmp_path.iterdir()) == [other.name, "a.txt"]
    assert other.read_text() == "another writer's" and (tmp_path / "a.txt").read_text() == "data"


def test_the_table_cache_leaves_no_temp_file_when_interrupted(tmp_path, monkeypatch):
    import numpy as np

    interrupt_after_creating(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        tables.save_array(tmp_path / "t.npy", np.zeros(3))
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []
    tables.save_array(tmp_path / "t.npy", np.arange(3.0))
    assert tables.load_array(tmp_path / "t.npy").tolist() == [0.0, 1.0, 2.0]
