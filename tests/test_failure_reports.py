"""Failures reported against the right body, and failed results with every dataset key."""

import numpy as np

from rattle_sweep.compute import failed_result as _failed_result
from rattle_sweep.gearbox import read_gearbox_table
from rattle_sweep.kernels import layout, newmark
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.solve import allocate, describe_failure, static_state, step_settings
from rattle_sweep.storage import RESULT_DATASETS


def _fail_with(case, **broken):
    p = pack(case)
    x0, ok = static_state(p)
    assert ok
    out = allocate(p, 10)
    code = newmark.integrate(p._replace(**broken), x0, step_settings(Solver(), 1e-6, 10, 0, 1),
                             out)
    return code, out.info


def test_a_nan_film_is_reported_at_its_mesh_not_at_the_dof_of_that_index():
    # Before the fix, a NaN film's mesh index was read as a DOF index: "W3", a wheel,
    # for a film of the 3rd mesh.
    case = resolve_case("transaxle", temperature_c=39.4)
    names = [m.name for m in case.gearbox.meshes]
    wheels = [w.name for w in case.gearbox.wheels]
    p = pack(case)
    bad = p.half_backlash.copy()
    bad[2] = np.nan  # a NaN film in the third mesh
    code, info = _fail_with(case, half_backlash=bad)
    assert code == layout.NON_FINITE
    assert info[layout.INFO_FAIL_ON_MESH] == 1.0 and info[layout.INFO_FAIL_INDEX] == 2
    _, where, message = describe_failure(case, code, info, 1e-6)
    assert where == f"mesh {names[2]}" and names[2] in message
    # A non-finite DOF is reported as the DOF: the shaft direction after the wheels.
    info = np.zeros(layout.INFO_SIZE)
    info[layout.INFO_FAIL_STEP], info[layout.INFO_FAIL_INDEX] = 5, len(wheels) + 1
    assert describe_failure(case, layout.NON_FINITE, info, 1e-6)[1] == "S1.y"


def test_failed_result_has_every_dataset_key():
    case = resolve_case("pair", temperature_c=39.4)
    result = _failed_result(case, "error", "boom")
    for name in (*RESULT_DATASETS, "timeseries"):
        assert result.dataset(name) is None, name
    assert result.status == "error" and result.case["message"] == "boom"


def test_a_measured_record_is_read_once_in_the_parent(tmp_path):
    """The case carries its input series: packing it (in a worker) reads no file."""
    import pandas as pd

    t = np.arange(0.0, 0.6, 1e-4)
    speed = 800.0 + 3.0 * np.sin(2 * np.pi * 26.6667 * t)
    record = tmp_path / "idle.csv"
    pd.DataFrame({"time_s": t, "speed_rpm": speed}).to_csv(record, index=False)
    table, _ = read_gearbox_table("pair")
    table["excitation"] = {"kind": "measured", "file": str(record)}
    case = resolve_case(table, temperature_c=39.4, solver=Solver(duration_s=0.05))
    record.unlink()  # a worker on another machine has no such file
    p = pack(case)
    assert p.exc_omega.size == case.series.omega.size > 0
    assert abs(p.mean_speed * 60 / (2 * np.pi) - 800.0) < 0.01
