"""MODEL.md v4 §13: impacts from the load, not from the film.

A flank flies while its load is below ``FLIGHT_FRACTION`` of the static load;
the impact is the closure that ends the flight, from the flight's end to the
first maximum of the load. Measured on the pair with ``simulate("pair",
temperature_c=T, gearbox_overrides={"excitation": {"scale": s}})`` (1.2 s windows,
0.6 s settling; the minimum load and the v3 film rule's counts over 0.6 s):

=======================  ======  =================  ======================  ==========
case                     RR max  min W_drive / W_s  impacts drive, coast    µJ / cycle
=======================  ======  =================  ======================  ==========
20 °C                    0.15    0.84               0, 0                    0
39.4 °C                  0.24    0.77               0, 0                    0
80 °C, 0.9× amplitude    0.83    0.40               0, 0 (film rule: 15)    0
80 °C, 1.0×              1.32    0.32               0, 0 (film rule: 15)    0
80 °C, 1.1×              2.45    --                 0, 0                    0
80 °C, 1.24× (0.3 s)     5.81    0.18               0, 0                    0
80 °C, 1.25×             5.51    0                  16, 16 (dt 1, 0.5 µs:   0.80
                                                    16, 16)
80 °C, 1.5× (0.3 s)      6.20    0                  7, 8 (dt 1, 0.5 µs:     19.7
                                                    7, 8)
=======================  ======  =================  ======================  ==========

At 1.24× the wheel comes to the backlash centre (its load there, 0.18 W_s, is
the lowest a nearer flank can have) and turns back; at 1.25× it crosses at
1.5 mm/s. The tests use 0.3 s windows and 1.5×, away from that onset.
"""

import numpy as np
import pytest
from reference_pair import UM, PairReference

from rattle_sweep import simulate, solve
from rattle_sweep.excitation import build_series
from rattle_sweep.kernels import layout as L
from rattle_sweep.kernels import newmark
from rattle_sweep.metrics import FLIGHT_FRACTION, flank_impacts, impact_columns
from rattle_sweep.model import Solver, pack, resolve_case
from rattle_sweep.status import NAME_OF_CODE

WINDOW_S = 0.3
STRONG = 1.5  # × the calibrated amplitudes: the 80 °C wheel crosses its backlash


def _pair(temperature_c, scale=1.0, dt_us=None):
    return simulate("pair", temperature_c=temperature_c, duration_s=WINDOW_S, dt_us=dt_us,
                    timeseries=False,
                    gearbox_overrides={"excitation": {"scale": scale}}).metrics.iloc[0]


@pytest.fixture(scope="module")
def pair_runs():
    cases = {"20": (20.0, 1.0), "39.4": (39.4, 1.0), "80x0.9": (80.0, 0.9),
             "80": (80.0, 1.0), "80 strong": (80.0, STRONG)}
    return {name: _pair(t, s) for name, (t, s) in cases.items()}


# ------------------------------------------------------------ (a) no flight, no impact
@pytest.mark.parametrize("name", ["20", "39.4", "80x0.9"])
def test_a_wheel_whose_inertia_never_exceeds_its_drag_has_no_impact(pair_runs, name):
    m = pair_runs[name]
    assert m.rr_max < 1.0
    assert m.impacts_drive == 0 and m.impacts_coast == 0
    assert m.impact_sides == "none" and m.impact_energy_per_cycle_uj == 0.0
    # The film doubles under the firing pulses at 80 °C (0.9×: 7.4 -> 17.5 µm), which
    # the v3 film rule counted as one flight per firing; the load never falls below
    # 40 % of its static value.
    if name == "80x0.9":
        assert m.h_drive_max_um > 2.0 * m.h_static_um


def test_the_calibrated_80c_pair_never_leaves_its_film(pair_runs):
    # RR max 1.32, yet the rolling film's load (∝ 1/h) only falls to a third of its
    # static value: no free flight, whatever fraction below that is chosen.
    m = pair_runs["80"]
    assert m.rr_max > 1.0
    assert m.impacts_drive == 0 and m.impacts_coast == 0


# ------------------------------------------------------------ (c) a rattling pair
def test_the_80c_pair_at_a_stronger_engine_impacts_both_flanks(pair_runs):
    m = pair_runs["80 strong"]
    assert m.rr_max > 1.0
    # The wheel crosses its backlash about four times per engine cycle (two per 0.3 s).
    assert m.impacts_drive >= 4 and m.impacts_coast >= 4
    assert m.impact_sides == "two-sided"
    for f in ("drive", "coast"):
        assert m[f"impact_energy_{f}_mean_uj"] > 0.0
        assert m[f"impact_speed_{f}_max_mm_s"] > 0.0
        assert m[f"impact_rate_{f}_hz"] == pytest.approx(m[f"impacts_{f}"] / WINDOW_S)
    cycles = WINDOW_S * 800.0 / 60.0 / 2.0
    total = sum(m[f"impact_energy_{f}_mean_uj"] * m[f"impacts_{f}"] for f in ("drive", "coast"))
    assert m.impact_energy_per_cycle_uj == pytest.approx(total / cycles)


# ------------------------------------------------------------ (d) dt halved
def test_the_count_moves_by_at_most_one_when_dt_halves(pair_runs):
    coarse = pair_runs["80 strong"]  # dt 2 µs
    fine = _pair(80.0, STRONG, dt_us=1.0)
    for f in ("drive", "coast"):
        assert coarse[f"impacts_{f}"] >= 2
        assert abs(int(fine[f"impacts_{f}"]) - int(coarse[f"impacts_{f}"])) <= 1


# ------------------------------------------------------------ (b) one analytic flight
DT, BLOCK = 2e-6, 10  # the default step and storage (20 µs)
N_STEPS = 4000  # 8 ms: the flight (2.4 ms) and its closure (1.6 ms)


def _reference_closure(ref, w_static, e0):
    """Speed [m/s] at the flight's end, impulse ``∫ (W − W_s) dt`` [N s] to the peak.

    The independent pair model (tests/reference_pair.py, LSODA at rtol 1e-12, the
    flank switch located as an event): the flight ends at the switch to the drive
    flank, where its load jumps from 0 to ~0.37 W_s; the impulse is integrated by
    the trapezoidal rule on a 0.5 µs grid up to the first maximum of the load.
    """
    segments = ref.simulate(e0, N_STEPS * DT)
    assert len(segments) == 2  # one switch: a single flight
    t_switch, t_end, dense = segments[1]
    half = 0.5 * ref.backlash
    t = np.linspace(t_switch, min(t_end, t_switch + 2.5e-3), 5001)
    e, edot = dense(t) / UM
    load = np.empty(t.size)
    for k in range(t.size):
        phi, w_in, _ = ref.input_motion(t[k])
        off = (ref.r_bp * phi + ref.phi0) % ref.p_bt
        load[k] = ref.flank(off, half + e[k], edot[k], w_in,
                            ref.kappa * w_in + edot[k] / ref.scale)[0]
    peak = np.nonzero((load[1:-1] >= load[:-2]) & (load[1:-1] > load[2:]))[0][0] + 1
    impulse = np.trapezoid(load[:peak + 1] - w_static, t[:peak + 1])
    return edot[0], impulse, load[0] / w_static


def _thrown_pair(**scales):
    """The 80 °C pair without excitation, the wheel released on its coast film."""
    case = resolve_case("pair", temperature_c=80.0,
                        gearbox_overrides={"excitation": {"scale": 0.0}})
    p = pack(case)
    x_static, ok = solve.static_state(p)
    assert ok
    h_static, w_static = solve.drag_state(p, x_static)
    ref = PairReference.from_case(case, build_series(case.gearbox.excitation), **scales)
    # Released at rest with the coast film at the static film's thickness: the coast
    # film and the drag throw the wheel across the backlash onto its drive film.
    e0 = 0.5 * ref.backlash - h_static[0].min()
    return case, p, x_static, w_static[0], ref, e0


@pytest.fixture(scope="module")
def thrown():
    case, p, x_static, w_static, ref, e0 = _thrown_pair()
    x0 = x_static.copy()
    x0[0] = e0 / ref.scale  # q = e / (r_bw cos β_b)
    out = solve.allocate(p, N_STEPS // BLOCK)
    code = newmark.integrate(p, x0, solve.step_settings(Solver(), DT, N_STEPS, 0, BLOCK), out)
    assert NAME_OF_CODE[code] == "ok"
    ch = np.ascontiguousarray(out.wheel[:, 0, :].T)
    cols = impact_columns(case, case.gearbox.wheels[0], ch, w_static, DT * BLOCK)
    return cols, ch, w_static, ref, e0


def test_b_a_thrown_wheel_gives_the_reference_impulse_and_energy(thrown):
    cols, _, w_static, ref, e0 = thrown
    speed, impulse, jump = _reference_closure(ref, w_static[L.DRIVE], e0)
    energy_uj = 0.5 * ref.inertia * (speed / ref.scale) ** 2 * 1e6
    # Measured: impulse 0.9950, energy 1.0015, speed 1.0008 of the reference's
    # (2.96e-3 N s, 54.3 µJ, 24.5 mm/s); 0.9972-1.0035 at 20, 39.4 °C and another throw.
    assert cols["impacts_drive"] == 1 and cols["impacts_coast"] == 0
    assert jump > FLIGHT_FRACTION  # the flight ends at the switch
    assert cols["impact_impulse_drive_mean_n_s"] == pytest.approx(impulse, rel=0.02)
    assert cols["impact_energy_drive_mean_uj"] == pytest.approx(energy_uj, rel=0.02)
    assert cols["impact_speed_drive_mean_mm_s"] == pytest.approx(abs(speed) * 1e3, rel=0.02)


def test_b_the_comparison_resolves_a_wrong_drag_and_unlocated_ends(thrown):
    cols, ch, w_static, _, e0 = thrown
    # A journal drag 10 % too strong in the reference throws the wheel 3.6 % faster:
    # energy +7.3 %, impulse +9 %. (The squeeze law barely moves the impulse to the
    # peak, -0.8 % for +10 %: it is the wheel's momentum, whatever stops it.)
    *_, ref_wrong, _ = _thrown_pair(petrov_scale=1.1)
    speed, wrong, _ = _reference_closure(ref_wrong, w_static[L.DRIVE], e0)
    energy_uj = 0.5 * ref_wrong.inertia * (speed / ref_wrong.scale) ** 2 * 1e6
    assert abs(cols["impact_impulse_drive_mean_n_s"] / wrong - 1.0) > 0.05
    assert abs(cols["impact_energy_drive_mean_uj"] / energy_uj - 1.0) > 0.05
    # Whole blocks from the start block to the peak block (no end location): +8.8 %.
    load = ch[L.W_LOAD_DRIVE]
    start, peak, _ = flank_impacts(load, w_static[L.DRIVE],
                                   FLIGHT_FRACTION * w_static.max(), DT * BLOCK)
    blocks = np.sum(load[start[0]:peak[0] + 1] - w_static[L.DRIVE]) * DT * BLOCK
    assert abs(blocks / cols["impact_impulse_drive_mean_n_s"] - 1.0) > 0.02


# ------------------------------------------------------------ the closure on samples
def test_flank_impacts_on_a_known_load():
    # Flight (load 0), a linear rise to a triangular peak at 5 W_s, then loaded.
    dt, w_s = 1e-5, 2.0
    t = np.arange(3000) * dt
    load = np.full(t.size, w_s)
    load[1000:1500] = 0.0
    rise = np.arange(1500, 1600)
    load[rise] = 5.0 * w_s * (rise - 1500 + 1) / 100.0
    fall = np.arange(1600, 1700)
    load[fall] = 5.0 * w_s - 4.0 * w_s * (fall - 1599) / 100.0
    start, peak, impulse = flank_impacts(load, w_s, FLIGHT_FRACTION * w_s, dt)
    assert start.tolist() == [1500]  # its load, 0.1 W_s, is above the fraction
    assert peak.tolist() == [1599]
    # Exact: ∫ (W − W_s) over the ramp's samples from the start to the peak.
    exact = np.sum(load[start[0]:1600] - w_s) * dt
    assert impulse[0] == pytest.approx(exact, rel=0.02)
    # A load that dips but stays above the fraction (a firing pulse) is no flight.
    ripple = w_s * (1.0 - 0.9 * np.sin(np.pi * t / t[-1]) ** 2)
    assert flank_impacts(ripple, w_s, FLIGHT_FRACTION * w_s, dt)[0].size == 0
    # Below the fraction, then up to a maximum: one impact per flight.
    three = np.tile(np.concatenate([np.zeros(50), np.linspace(0.1, 3.0, 30) * w_s,
                                    np.full(20, w_s)]), 3)
    assert flank_impacts(three, w_s, FLIGHT_FRACTION * w_s, dt)[0].size == 3
