"""Model options: both films loaded, signed friction, the driver's friction reaction."""

import math

import pytest

from rattle_sweep import simulate
from rattle_sweep.kernels.films import FRICTION_COEFF, flank_friction_torques
from rattle_sweep.model import pack, resolve_case
from rattle_sweep.solve import evaluate, static_state


def test_both_films_carry_load_in_proportion_to_their_gaps():
    case = resolve_case("pair", temperature_c=20.0,
                        gearbox_overrides={"model": {"far_flank": "both"}})
    p = pack(case)
    x0, ok = static_state(p)
    assert ok
    _, h, loads = evaluate(p, x0)
    near, far = (0, 1) if h[0, 0] < h[0, 1] else (1, 0)
    # MODEL.md §5: the far film carries about h_near / h_far of the near one's load
    # (the two flanks' line integrals differ a little at one mesh phase).
    assert loads[0, far] / loads[0, near] == pytest.approx(h[0, near] / h[0, far], rel=0.1)
    result = simulate("pair", temperature_c=20.0, duration_s=0.15, timeseries=False,
                      gearbox_overrides={"model": {"far_flank": "both"}})
    assert result.ok


def test_signed_friction_follows_the_sliding_direction():
    eta, h, om_p, om_w = 0.05, 10e-6, 80.0, 85.0
    a_lo, b_lo, c_lo, a_hi, b_hi, c_hi = 1e-7, 2e-7, 0.5e-7, 1.5e-7, 0.8e-7, 2.5e-7
    k = FRICTION_COEFF * eta / math.sqrt(h)
    w_lo, w_hi = om_w * b_lo - om_p * a_lo, om_p * a_hi - om_w * b_hi
    p_lo, p_hi = om_w * a_lo - om_p * c_lo, om_p * c_hi - om_w * a_hi
    paper = flank_friction_torques(eta, h, om_p, om_w, a_lo, b_lo, c_lo, a_hi, b_hi, c_hi, False)
    signed = flank_friction_torques(eta, h, om_p, om_w, a_lo, b_lo, c_lo, a_hi, b_hi, c_hi, True)
    assert paper == pytest.approx((-k * (w_lo + w_hi), -k * (p_lo + p_hi)), rel=1e-14)
    # Below the pitch point the wheel surface is faster (u_s < 0): friction brakes it;
    # above, the pinion drags it forward. The driver sees the opposite.
    assert signed == pytest.approx((k * (w_hi - w_lo), -k * (p_hi - p_lo)), rel=1e-14)


def test_friction_options_change_the_run():
    base = simulate("pair", temperature_c=20.0, duration_s=0.15, timeseries=False)
    signed = simulate("pair", temperature_c=20.0, duration_s=0.15, timeseries=False,
                      gearbox_overrides={"model": {"friction": "signed"}})
    assert signed.ok
    assert signed.metrics.h_drive_mean_um.iloc[0] != base.metrics.h_drive_mean_um.iloc[0]
