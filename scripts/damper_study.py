"""Clutch pre-damper study (MODEL.md §2 v3 driveline): rattle against the damper's design.

    python scripts/damper_study.py [--out results/damper-study] [--jobs 2] [--quick]

The built-in transaxle at 39.4 °C with its calibrated excitation as the
flywheel's motion and ``[driveline] kind = "damper"`` (the assumed defaults of
MODEL.md §2 but for the swept key):

* pre-damper stiffness ``k_1`` 0.2 to 2 N·m/° (hysteresis 0.2 N·m);
* pre-damper hysteresis ``T_h,1`` 0 to 1 N·m (``k_1`` = 0.5 N·m/°);

and the prescribed input shaft (the paper's model) as the reference; 1.2 s of
settling (a "not_settled" case is kept in the table and marked x in the figure). Per case:
every wheel's RR max, the input shaft's acceleration at orders 1 and 2 relative
to the flywheel's (the damper's transmissibility there), the damper's swing
and the fraction of time its friction sticks, and the linearised input-shaft
mode. Writes ``damper_study.csv`` into ``--out`` and the figure
``docs/figures/damper-study.png``.
"""

import argparse
import math
import sys
from pathlib import Path

import numpy as np

STIFFNESS_N_M_DEG = (0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5, 1.8, 2.0)
HYSTERESIS_N_M = (0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0)
DEFAULT_K1, DEFAULT_TH1 = 0.5, 0.2
TEMPERATURE_C = 39.4
STICK_RATE_RAD_S = 0.05  # |θ̇| below 5 ω_ε: the friction holds (stick)
FIGURE = Path(__file__).resolve().parent.parent / "docs" / "figures" / "damper-study.png"


def _harmonic(t, y, omega):
    return 2.0 * abs(np.mean(y * np.exp(-1j * omega * t)))


def input_transmissibility(case, raw, orders=(1, 2)):
    """The input shaft's acceleration amplitude over the flywheel's at crank ``orders``.

    Over the analysis window of ``raw``; the flywheel's is the case's excitation
    (``case.series``). Without a damper the input is the flywheel itself.
    """
    from rattle_sweep.kernels import layout as L

    w0 = raw.window
    t = (np.arange(raw.driveline.shape[0] - w0) + w0 + 0.5) * raw.store_dt_s
    a_f = case.series.evaluate(t)[2]
    a_in = raw.driveline[w0:, L.DL_INPUT_ACCEL] if case.gearbox.driveline is not None else a_f
    crank = 2.0 * math.pi * case.idle_rpm / 60.0
    return [_harmonic(t, a_in, k * crank) / _harmonic(t, a_f, k * crank) for k in orders]


def one_case(sweep, value, solver=None):
    """Run one damper setting (``sweep`` = "k1", "th1" or "prescribed"); a dict row."""
    from rattle_sweep.compute import compute
    from rattle_sweep.kernels import layout as L
    from rattle_sweep.model import Solver, resolve_case

    driveline = {"kind": "damper", "pre_damper_stiffness_n_m_deg": DEFAULT_K1,
                 "pre_damper_hysteresis_n_m": DEFAULT_TH1}
    if sweep == "k1":
        driveline["pre_damper_stiffness_n_m_deg"] = value
    elif sweep == "th1":
        driveline["pre_damper_hysteresis_n_m"] = value
    overrides = {} if sweep == "prescribed" else {"driveline": driveline}
    case = resolve_case("transaxle", temperature_c=TEMPERATURE_C, solver=solver or Solver(),
                        gearbox_overrides=overrides)
    res = compute(case)
    row = {"sweep": sweep, "value": value, "status": res.status,
           "k1_n_m_deg": driveline["pre_damper_stiffness_n_m_deg"] if overrides else math.nan,
           "hysteresis1_n_m": driveline["pre_damper_hysteresis_n_m"] if overrides else math.nan}
    if res.metrics is None:
        return row
    for wheel, rr in zip(res.metrics["wheel"], res.metrics["rr_max"]):
        row[f"rr_max_{wheel}"] = float(rr)
    raw, w0 = res.raw, res.raw.window
    for k, ratio in zip((1, 2), input_transmissibility(case, raw)):
        row[f"transmissibility_order{k}"] = ratio
    if overrides:
        theta = raw.driveline[w0:, L.DL_ANGLE]
        rate = raw.driveline[w0:, L.DL_RATE]
        row["wind_up_mean_deg"] = math.degrees(theta.mean())
        row["swing_pp_deg"] = math.degrees(np.ptp(theta))
        row["stick_fraction"] = float(np.mean(np.abs(rate) < STICK_RATE_RAD_S))
        modes = res.modes
        inp = [f for f, d in zip(modes["frequency_hz"], modes["dominant"]) if d == "input"]
        row["input_mode_hz"] = float(min(inp)) if inp else math.nan
        row["pre_damper_hz_rigid"] = case.gearbox.driveline.pre_damper_hz
    return row


def plan(quick=False):
    """The ``(sweep, value)`` cases of the study."""
    k1 = STIFFNESS_N_M_DEG[::3] if quick else STIFFNESS_N_M_DEG
    th = HYSTERESIS_N_M[::2] if quick else HYSTERESIS_N_M
    return [("prescribed", 0.0)] + [("k1", v) for v in k1] + [("th1", v) for v in th]


def figure(frame, path):
    """RR max of every wheel against k_1 and T_h,1; transmissibility at orders 1, 2."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    wheels = [c[len("rr_max_"):] for c in frame.columns if c.startswith("rr_max_")]
    ref = frame[frame.sweep == "prescribed"].iloc[0]
    ks = frame[frame.sweep == "k1"].sort_values("value")
    ths = frame[frame.sweep == "th1"].sort_values("value")
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, data, xlabel in ((axes[0], ks, "pre-damper stiffness k1 [N·m/°]"),
                             (axes[1], ths, "pre-damper hysteresis T_h,1 [N·m]")):
        odd = data[data.status != "ok"]  # not settled: marked, not hidden
        for i, w in enumerate(wheels):
            c = colors[i % len(colors)]
            ax.plot(data.value, data[f"rr_max_{w}"], "o-", color=c, label=w, ms=4)
            ax.plot(odd.value, odd[f"rr_max_{w}"], "x", color="k", ms=7)
            ax.axhline(ref[f"rr_max_{w}"], color=c, ls=":", lw=0.8)
        ax.axhline(1.0, color="k", lw=1.0)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("RR max (dotted: prescribed input shaft)")
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(ncol=2, fontsize=8)
    i_in = 4e-3
    modes = ks.dropna(subset=["input_mode_hz"])
    for k, ls in ((1, "--"), (2, "-.")):
        # grey: √(k1/I_in)/2π meets order k; black: the linearised input-shaft mode
        # (the wheels' reflected inertia included) meets it
        k1 = i_in * (2 * math.pi * k * 800 / 60) ** 2 * math.pi / 180
        lines = [(k1, "grey", f"√(k1/I_in) = order {k}")]
        f_k = k * 800 / 60
        ok = modes[modes.input_mode_hz < 40]  # the locked (main-stage) cases excluded
        if len(ok) > 1 and ok.input_mode_hz.min() < f_k < ok.input_mode_hz.max():
            lines.append((float(np.interp(f_k, ok.input_mode_hz, ok.value)), "k",
                          f"input mode = order {k}"))
        for x, color, text in lines:
            for ax in (axes[0], axes[2]):
                ax.axvline(x, color=color, ls=ls, lw=0.9)
            axes[0].text(x, 0.06, f" {text}", rotation=90, va="bottom", fontsize=7,
                         color=color)
    from matplotlib.ticker import FixedLocator, NullLocator, ScalarFormatter

    for ax in (axes[0], axes[2]):
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(FixedLocator([0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0]))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.xaxis.set_major_formatter(ScalarFormatter())
    ax = axes[2]
    for k in (1, 2):
        ax.plot(ks.value, ks[f"transmissibility_order{k}"], "o-", ms=4,
                label=f"order {k} ({k * 13.33:.1f} Hz)")
    ax.axhline(1.0, color="k", lw=1.0)
    ax.set_yscale("log")
    ax.set_xlabel("pre-damper stiffness k1 [N·m/°]")
    ax.set_ylabel("input-shaft / flywheel acceleration")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.suptitle(f"Clutch pre-damper, transaxle at {TEMPERATURE_C} °C (T_h,1 = {DEFAULT_TH1} "
                 f"N·m in the k1 sweep, k1 = {DEFAULT_K1} N·m/° in the T_h sweep)")
    fig.tight_layout()
    from rattle_sweep.storage import atomic_file

    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_file(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)


def main():
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results") / "damper-study")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="every third setting, short window")
    parser.add_argument("--figure", type=Path, default=FIGURE)
    parser.add_argument("--from-csv", action="store_true", help="redraw from --out's CSV")
    args = parser.parse_args()
    import pandas as pd

    if args.from_csv:
        frame = pd.read_csv(args.out / "damper_study.csv")
        figure(frame[frame.status.isin(("ok", "not_settled"))], args.figure)
        return 0
    from joblib import Parallel, delayed

    from rattle_sweep.model import Solver

    # 1.2 s of settling: a lightly damped pre-damper resonance (T_h,1 → 0) rings long.
    solver = Solver(duration_s=0.3) if args.quick else Solver(settle_s=1.2)
    rows = Parallel(n_jobs=args.jobs)(delayed(one_case)(s, v, solver)
                                      for s, v in plan(args.quick))
    frame = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(args.out / "damper_study.csv", index=False)
    with pd.option_context("display.width", 200, "display.max_columns", 40):
        print(frame.round(3).to_string(index=False))
    bad = frame[frame.status != "ok"]
    if len(bad):
        print(f"{len(bad)} cases not ok: {bad[['sweep', 'value', 'status']].values.tolist()}")
    figure(frame[frame.status.isin(("ok", "not_settled"))], args.figure)
    print(f"wrote {args.out / 'damper_study.csv'} and {args.figure}")
    return 1 if len(bad) else 0


if __name__ == "__main__":
    sys.exit(main())
