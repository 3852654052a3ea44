"""Mesh tables: compiled builder against the numpy reference, and the per-geometry cache."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rattle_sweep import tables
from rattle_sweep.geometry import MeshGeometry
from rattle_sweep.model import resolve_case

SIZE = 512  # small tables: the arithmetic per row does not depend on the size


def _reference(g, size=SIZE):
    return g.line_integrals(np.arange(size) * (g.base_pitch / size))


def _same_bits(a, b):
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


@pytest.mark.parametrize("gearbox", ["pair", "transaxle"])
def test_compiled_tables_are_bit_identical_to_numpy(gearbox):
    for mesh in resolve_case(gearbox).gearbox.meshes:
        assert _same_bits(tables.build(mesh.geometry, SIZE), _reference(mesh.geometry)), mesh.name


@settings(max_examples=25, deadline=None, database=None, derandomize=True)
@given(st.integers(17, 60), st.integers(17, 80), st.sampled_from([0.0, 1e-4, 12.0, 33.0]),
       st.floats(5e-3, 30e-3), st.floats(-0.3, 0.3))
def test_compiled_tables_bit_identical_over_geometries(zp, zw, beta, b, shift):
    """Spur (β = 0), near-spur, helical; with profile shift."""
    g = MeshGeometry(teeth_driver=zp, teeth_driven=zw, normal_module=2.5e-3,
                     normal_pressure_angle=math.radians(20.0), helix_angle=math.radians(beta),
                     face_width=b, backlash=80e-6, shift_driver=shift, shift_driven=-shift)
    assert _same_bits(tables.build(g, 64), _reference(g, 64))


def _geometry():
    return resolve_case("pair").gearbox.meshes[0].geometry


def test_key_depends_on_shape_inputs_only():
    g = _geometry()
    key = tables.table_key(g, SIZE)
    # Backlash and phase do not shape the contact lines: the same table.
    assert tables.table_key(dataclasses.replace(g, backlash=g.backlash * 2, phase=1e-4),
                            SIZE) == key
    assert tables.table_key(dataclasses.replace(g, face_width=g.face_width * 1.01), SIZE) != key
    assert tables.table_key(dataclasses.replace(g, teeth_driven=g.teeth_driven + 1),
                            SIZE) != key
    assert tables.table_key(g, SIZE * 2) != key


def test_disk_cache_round_trip(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(tables, "_MEMORY", {})
    g = dataclasses.replace(_geometry(), face_width=0.0123)  # a geometry no other test builds
    first = tables.mesh_table(g, SIZE)
    files = list((tmp_path / "tables").glob("*.npy"))
    assert len(files) == 1 and not list((tmp_path / "tables").glob(".*.tmp"))
    assert not first.flags.writeable  # shared between cases: nobody may change it
    monkeypatch.setattr(tables, "_MEMORY", {})  # a new process: read from disk, not built
    monkeypatch.setattr(tables, "build", lambda *a: pytest.fail("rebuilt a cached table"))
    assert _same_bits(tables.mesh_table(g, SIZE), first)


def test_corrupt_cache_file_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(tables, "_MEMORY", {})
    g = dataclasses.replace(_geometry(), face_width=0.0124)
    path = tmp_path / "tables" / f"{tables.table_key(g, SIZE)}.npy"
    path.parent.mkdir()
    path.write_bytes(b"not a table")
    assert _same_bits(tables.mesh_table(g, SIZE), _reference(g))


def test_unwritable_cache_is_skipped(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocker))  # tables/ cannot be created under it
    monkeypatch.setattr(tables, "_MEMORY", {})
    g = dataclasses.replace(_geometry(), face_width=0.0125)
    assert _same_bits(tables.mesh_table(g, SIZE), _reference(g))
