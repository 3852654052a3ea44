"""The race against the compiled peers (benchmarks/scipy_compare.py, issue 22 item 5).

What makes the race fair is checked here, not assumed: the peers' compiled callback
computes the same right-hand side as the kernel's force function (bit for bit, on
the pair and the transaxle, at a perturbed state), their output instants end at
the window's end (a dense output asked past its last step extrapolates), the grids
go by half-decades, every method is timed to the quantities, and the table says
where a peer wins. A peer's plumbing (descriptor, callback, dense output) is run
end to end on a short pair window against the Newmark reference: a wrong field
offset or a shifted output grid gives errors of order 1, a working one 1e-4.
"""

import ctypes
import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))

import scipy_compare as sc  # noqa: E402

from rattle_sweep.kernels.newmark import make_work  # noqa: E402


def test_rtol_grid_is_half_decades():
    steps = np.log10(np.array(sc.RTOLS))
    assert np.allclose(np.diff(steps), -0.5)
    assert sc.RTOLS[0] == pytest.approx(1e-2) and sc.RTOLS[-1] == pytest.approx(1e-10)
    assert [sc.rtol_label(r) for r in sc.RTOLS[:4]] == ["1e-2", "3.2e-3", "1e-3", "3.2e-4"]


def test_newmark_grid_is_half_decades_and_stores_whole_samples():
    per = np.array(sc.NEWMARK_STEPS_PER_SAMPLE)
    assert per[0] == 1  # the coarsest step is the storage interval
    assert np.all(np.abs(np.diff(np.log10(per)) - 0.5) < 0.03)  # 1, 3, 10, 32
    assert np.allclose(np.array(sc.NEWMARK_DT_US) * per, sc.SAMPLE_S * 1e6)


@pytest.mark.parametrize("per", sc.OUTPUT_PER_SAMPLE)
def test_output_times_end_at_the_span(per):
    t = sc.output_times(per)
    assert t[-1] == sc.SPAN_S  # exactly: never past the peer's last step
    assert t.size == round(sc.WINDOW_S / sc.SAMPLE_S) * per
    assert np.allclose(np.diff(t), sc.SAMPLE_S / per)
    assert t[0] == pytest.approx(sc.SPAN_S - sc.WINDOW_S + sc.SAMPLE_S / per)


@pytest.fixture(scope="module")
def callbacks():
    return sc.Callbacks.get()


@pytest.mark.parametrize("gearbox", ["pair", "transaxle"])
def test_compiled_callbacks_are_the_kernels_rhs(callbacks, gearbox):
    prob = sc.Problem(gearbox, 60.0)
    rng = np.random.default_rng(1)
    y = prob.y0() * (1 + 1e-3 * rng.standard_normal(prob.x0.size * 2))
    y[prob.x0.size:] = 1e-2 * rng.standard_normal(prob.x0.size)
    expect = sc._rhs_work(0.0123, y, prob.p, make_work(prob.p))
    assert np.all(np.isfinite(expect)) and np.any(expect[prob.x0.size:] != 0)
    wk = make_work(prob.p)
    desc = callbacks.descriptor(prob.p, wk)
    dy = np.full_like(y, np.nan)
    cyrk = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p,
                            ctypes.c_void_p)(callbacks.cyrk_address)
    cyrk(dy.ctypes.data, 0.0123, y.ctypes.data, desc.ctypes.data)
    assert np.array_equal(dy, expect)


def _short_window(monkeypatch):
    monkeypatch.setattr(sc, "SPAN_S", 0.06)
    monkeypatch.setattr(sc, "WINDOW_S", 0.04)


@pytest.mark.parametrize("peer", ["CyRK RK45", "CVODE BDF"])
def test_peer_meets_the_reference_through_its_dense_output(monkeypatch, peer):
    runner, method, module, _ = sc.PEERS[peer]
    if not sc.installed(module):
        pytest.skip(f"{module} not installed (the [bench] extra)")
    _short_window(monkeypatch)
    prob = sc.Problem("pair", 20.0)
    ref = sc.newmark_run(prob, sc.REFERENCE_DT)[0]
    res = runner(prob, method, 1e-7)
    assert set(res) == set(sc.OUTPUT_PER_SAMPLE)
    for per, (q, wall) in res.items():
        err = np.max(np.abs(q - ref) / np.abs(ref))
        # Measured: 1e-4 (one point per sample) to 1e-5; a field read at the wrong slot
        # of the descriptor, or a grid shifted by one instant, is off by far more.
        assert err < 1e-3, (per, err)
        assert wall > 0


def test_newmark_timed_to_the_quantities(monkeypatch):
    """The race times Newmark up to its quantities, as it times the peers."""
    _short_window(monkeypatch)
    prob = sc.Problem("pair", 20.0)
    quantities = prob.quantities

    def slow(*args):
        time.sleep(0.05)
        return quantities(*args)

    prob.quantities = slow
    q1, kernel_only, _, _ = sc.newmark_run(prob, 20e-6)
    q2, to_quantities, _, _ = sc.newmark_run(prob, 20e-6, timed_post=True)
    assert np.array_equal(q1, q2)
    assert kernel_only < 0.05 <= to_quantities


def _result(newmark_s, peer_s, peer="CyRK RK45"):
    r = {"Newmark": {"setting": "dt = 20 µs", "wall_s": newmark_s, "error": 1e-4},
         peer: {"setting": "rtol = 1e-3, 1/sample", "wall_s": peer_s, "error": 1e-4}}
    for name in sc.COMPILED_PEERS:
        r.setdefault(name, {"missing": "none up to rtol 1e-10"})
    return r


def _res(rows):
    return {"rows": rows, "when": "2026-12-22 18:00 UTC", "minutes": 1.0, "cpu": "test CPU",
            "cores": 2, "load": (1.0, 2.0), "versions": {"numba": "0"}, "quick": False}


def test_table_says_where_a_peer_wins():
    rows = [("pair", 20.0, {1e-2: _result(0.01, 0.05), 1e-3: _result(0.01, 0.015),
                            "impacts": 0}),
            ("transaxle", 39.4, {1e-2: _result(0.1, 0.3, "CVODE BDF"),
                                 1e-3: _result(0.5, 0.25, "CVODE BDF"), "impacts": 8})]
    res = _res(rows)
    ratios = [(c, t, round(x, 3), n) for c, t, x, n, _ in sc.ratios(res)]
    assert ratios == [("pair 20 °C", 1e-2, 5.0, "CyRK RK45"),
                      ("pair 20 °C", 1e-3, 1.5, "CyRK RK45"),
                      ("transaxle 39.4 °C", 1e-2, 3.0, "CVODE BDF"),
                      ("transaxle 39.4 °C", 1e-3, 0.5, "CVODE BDF")]
    text = "\n".join(sc.section(res))
    assert "**CVODE BDF wins: 2.00× faster than Newmark**" in text
    assert ("Where a peer wins (against the default fixed step): transaxle 39.4 °C at 1e-03 "
            "(CVODE BDF, 2.00× faster)") in text
    assert "1.50× (CyRK RK45): **short of 2×**" in text
    (target, measured, met), = [c for c in sc.checks(res) if "compiled peer" in c[0]]
    assert not met and measured.startswith("0.50× (transaxle 39.4 °C 1e-03, CVODE BDF)")


def test_no_peer_meeting_the_target_is_not_a_win():
    r = _result(0.01, 0.05)
    r["CyRK RK45"] = {"missing": "none up to rtol 1e-10"}
    res = _res([("pair", 80.0, {1e-2: r, 1e-3: r, "impacts": 8})])
    assert all(math.isinf(x) for _, _, x, _, _ in sc.ratios(res))
    assert "no compiled peer meets it" in "\n".join(sc.section(res))


def test_write_section_replaces_the_section_and_the_summary_row(tmp_path):
    readme = tmp_path / "README.md"
    notes = "## Notes on the figures (hand-written, appended by `make bench`)\n"
    (tmp_path / "NOTES.md").write_text(notes + "* new note\n")
    old_row = "| >= 2× the best compiled peer at equal accuracy (worst case) | 9.9× | yes |"
    readme.write_text(f"# Benchmarks\n\n{sc.BEGIN}\nold race\n{sc.END}\n\n## Targets\n\n"
                      f"| target | measured | met |\n|---|---|---|\n{old_row}\n\n"
                      f"{notes}* old note\n")
    res = _res([("pair", 20.0, {1e-2: _result(0.01, 0.005), 1e-3: _result(0.01, 0.05),
                                "impacts": 0})])
    sc.write_section(res, readme)
    text = readme.read_text()
    assert "old race" not in text and text.count(sc.BEGIN) == 1
    assert old_row not in text
    assert ("| >= 2× the best compiled peer at equal accuracy (worst case) | 0.50× "
            "(pair 20 °C 1e-02, CyRK RK45)") in text
    assert text.endswith(notes + "* new note\n") and "old note" not in text


def test_compare_picks_settings_from_the_grids_that_meet_the_targets(monkeypatch):
    if not sc.installed("CyRK"):
        pytest.skip("CyRK not installed (the [bench] extra)")
    _short_window(monkeypatch)
    monkeypatch.setattr(sc, "RETIME_ROUNDS", 1)
    logged = []
    out = sc.compare("pair", 20.0, targets=(1e-2, 1e-3), peers=["CyRK RK45"],
                     log=lambda *a: logged.append(a))
    newmark = [f"dt = {dt:.3g} µs" for dt in sc.NEWMARK_DT_US]
    for target in (1e-2, 1e-3):
        for name, grid in (("Newmark", newmark), ("CyRK RK45", None)):
            r = out[target][name]
            assert r["error"] <= target and r["wall_s"] > 0, (target, name, r)
            if grid is not None:
                assert r["setting"] in grid
            else:
                rtol, per = r["setting"].removeprefix("rtol = ").split(", ")
                assert rtol in [sc.rtol_label(x) for x in sc.RTOLS]
                assert int(per.removesuffix("/sample")) in sc.OUTPUT_PER_SAMPLE
    # The chosen settings were timed again, in turn.
    assert any(a[-2] == "again" for a in logged)
