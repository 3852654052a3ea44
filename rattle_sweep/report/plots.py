"""Figures of a sweep (matplotlib, PNG): the pictures of ``rattle-sweep report --plots``.

========================= ==============================================================
file (in DIR/figures/)    what it shows
========================= ==============================================================
rr_max.png                each wheel's RR max against the swept parameter, RR = 1 line
waterfall_<wheel>.png     swept parameter against frequency, amplitude (dB) as colour;
                          mesh harmonics, orders, resonance band and film mode overlaid
history_<case_id>.png     film thicknesses, RR and input acceleration (paper figs. 6-8)
rattle_map_<wheel>.png    RR max over two swept axes with the RR = 1 contour
                          (``--map X,Y``: any two of them, ``..._<X>_<Y>.png``)
onsets.png                each wheel's rattle onset with its bracket (``onset --plots``)
rr_histogram.png          RR max per wheel over a tolerance sample (``sample --plots``)
sound.png                 loudness and sharpness at the listener (``--audio``; sound_plot.py)
campbell.png              linearised natural frequencies against oil temperature,
                          with the mesh and engine-order lines
measured_<channel>.png    a measured spectrum (CSV) over the simulated one
========================= ==============================================================

matplotlib is imported inside the functions only: importing the package (as
every sweep worker does) never loads it. Figures are built as
``matplotlib.figure.Figure`` objects on the Agg canvas, without pyplot's global
state, and written atomically (temp file, then ``os.replace``).
"""

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..reference import RATTLE_RR
from .results import (
    AXIS_LABELS,
    axis_label,
    axis_value,
    excitation_orders,
    read_spectra,
    spectral_lines,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..design import SampleResult
    from .results import SweepResults

Made = tuple[Path | None, str | None]  # a figure's path, or None and why not

FMAX_HZ = 1500.0  # default top of the waterfall and Campbell plots
DYNAMIC_RANGE_DB = 80.0  # colour range of the waterfall below its maximum
HISTORY_SPAN_S = 0.3  # time histories show the first 0.3 s of the window (4 crank revs)
DPI = 120
WATERFALL_ROWS = 400  # at most this many peak-hold bands (at least one crank order wide)
CAMPBELL_HARMONIC_MESHES = 2  # more meshes: only their fundamentals, or the lines hide the modes


def _figure(width: float = 8.0, height: float = 5.0, rows: int = 1,
            sharex: bool = False) -> tuple["Figure", Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0]
    return fig, axes if rows > 1 else axes[0]


def _save(fig: "Figure", path: Path) -> Path:
    """Write a PNG atomically: the figure exists whole or not at all."""
    from ..storage import atomic_file

    return atomic_file(path, lambda tmp: fig.savefig(tmp, format="png"))


def case_text(results: "SweepResults", case_id: str) -> str:
    """``oil temperature 20 °C, journal clearance 10 µm`` for a case."""
    row = results.cases.set_index("case_id").loc[case_id]
    return ", ".join(axis_value(a, row[a]) for a in dict.fromkeys(
        ["temperature_c", *results.axes]))


def _safe(name: object) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in str(name))


# --------------------------------------------------------------------------- RR max
def rr_figure(results: "SweepResults", out_dir: str | Path) -> Made:
    """Each wheel's RR max against the primary swept axis, with the RR = 1 line."""
    x_axis = results.primary
    rows = results.slice_cases({x_axis})
    if rows.empty or not results.wheels:
        return None, "RR figure skipped: no case with metrics"
    fig, ax = _figure(8.0, 4.8)
    x = rows[x_axis].to_numpy(float)
    rr = results.rr.loc[rows.case_id]
    markers = "osD^v<>ph*"
    for k, wheel in enumerate(results.wheels):
        ax.plot(x, rr[wheel].to_numpy(float), marker=markers[k % len(markers)], ms=5,
                label=wheel)
    ax.axhline(1.0, color="k", ls="--", lw=1.2, label="RR = 1 (rattle threshold)")
    values = rr.to_numpy(float)
    values = values[np.isfinite(values) & (values > 0)]
    if values.size and values.max() / values.min() > 20:
        ax.set_yscale("log")
    ax.set_xlabel(axis_label(x_axis))
    ax.set_ylabel("RR max = I |φ̈| / T_drag  [-]")
    where = results.slice_note({x_axis})
    ax.set_title(f"{results.name}: rattle ratio per wheel" + (f"\n({where})" if where else ""))
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small")
    return _save(fig, Path(out_dir) / "rr_max.png"), None


# ------------------------------------------------------------------------ waterfall
def peak_hold(freq: np.ndarray, amplitude: np.ndarray, fmax_hz: float,
              rows: int = WATERFALL_ROWS) -> tuple[np.ndarray, np.ndarray]:
    """Maximum amplitude in each of ``rows`` equal bands of 0-``fmax_hz``.

    A line spectrum drawn bin by bin at a few hundred pixels aliases into
    stripes; the band maximum keeps every line's level.

    Returns
    -------
    centres : ndarray (rows,) [Hz]
    peaks : ndarray (rows,)  NaN for a band without a bin
    """
    edges = np.linspace(0.0, fmax_hz, rows + 1)
    which = np.searchsorted(edges, freq, side="right") - 1
    inside = (which >= 0) & (which < rows)
    peaks = np.full(rows, -np.inf)
    np.maximum.at(peaks, which[inside], amplitude[inside])
    peaks[~np.isfinite(peaks)] = np.nan
    return 0.5 * (edges[1:] + edges[:-1]), peaks


def waterfall_figure(results: "SweepResults", wheel: str, out_dir: str | Path,
                     fmax_hz: float = FMAX_HZ) -> Made:
    """Swept parameter against frequency for one wheel, amplitude in dB as colour."""
    from matplotlib.lines import Line2D

    from ..spectra import to_db

    x_axis = results.primary
    rows = results.slice_cases({x_axis})
    channel = f"{wheel}.accel_tangential"
    spectra = read_spectra(results, [channel], rows.case_id, fmax_hz)
    rows = rows[[(cid, channel) in spectra for cid in rows.case_id]]
    if len(rows) < 2:
        return None, f"waterfall of {wheel} skipped: fewer than two cases with spectra"
    ids = list(rows.case_id)
    x = rows[x_axis].to_numpy(float)
    first = spectra[(ids[0], channel)][0]
    # A periodic response has a line at every crank order: bands one order wide
    # draw the envelope of those lines, which is where a band shows.
    crank_hz = max(spectral_lines(results, cid, wheel)[1] for cid in ids)
    n_rows = max(1, min(WATERFALL_ROWS, int(np.sum(first <= fmax_hz)) - 1,
                        int(fmax_hz / crank_hz)))
    bins_hz = fmax_hz / n_rows
    freq = peak_hold(first, first, fmax_hz, n_rows)[0]
    amp = np.stack([peak_hold(*spectra[(cid, channel)], fmax_hz, n_rows)[1] for cid in ids],
                   axis=1)
    db = np.ma.masked_invalid(to_db(amp))
    top = np.nanmax(db)
    fig, ax = _figure(8.5, 6.2)
    mesh = ax.pcolormesh(x, freq, db, shading="nearest", cmap="magma",
                         vmin=top - DYNAMIC_RANGE_DB, vmax=top, rasterized=True)
    fig.colorbar(mesh, ax=ax, label="tangential acceleration [dB re 1 µm/s²]")
    half = 0.5 * (np.diff(x).min() if x.size > 1 else 1.0)
    xs = np.concatenate([[x[0] - half], x, [x[-1] + half]])  # lines across the cells

    def per_case(values: Any) -> np.ndarray:
        return np.concatenate([[values[0]], values, [values[-1]]])

    lines = [spectral_lines(results, cid, wheel) for cid in ids]
    n_mesh = len(lines[0][0])
    for m in range(n_mesh):
        fundamental = np.array([ln[0][m] for ln in lines])
        for n in range(1, int(fmax_hz / fundamental.min()) + 1):
            ax.plot(xs, per_case(n * fundamental), color="cyan", ls="--", lw=0.9, alpha=0.9)
    orders = excitation_orders(results, ids[0])
    crank = np.array([ln[1] for ln in lines])
    for k in orders:
        ax.plot(xs, per_case(k * crank), color="white", ls=":", lw=0.9, alpha=0.9)
    bands = results.bands.loc[[(cid, wheel) for cid in ids]]
    # NaN (no band) breaks the line: a gap, not a segment across cases without a band.
    band = bands.band_hz.to_numpy(float)
    band = np.where(band <= fmax_hz, band, np.nan)
    ax.plot(x, band, "o-", mfc="none", mec="lime", color="lime", mew=1.5, ms=7, lw=1.0)
    mode = bands.film_mode_hz.to_numpy(float)
    mode = np.where(mode <= fmax_hz, mode, np.nan)
    ax.plot(x, mode, "x--", color="deepskyblue", mew=1.5, ms=7, lw=1.0)
    ax.set_xlim(xs[0], xs[-1])
    ax.set_ylim(0.0, fmax_hz)
    ax.set_xlabel(axis_label(x_axis))
    ax.set_ylabel("frequency [Hz]")
    where = results.slice_note({x_axis})
    ax.set_title(f"{results.name}: {wheel} tangential acceleration spectrum, peak hold over "
                 f"{bins_hz:.3g} Hz bands" + (f"\n({where})" if where else ""),
                 fontsize="medium")
    handles = [Line2D([], [], color="cyan", ls="--", label="mesh harmonics n × f_mesh"),
               Line2D([], [], color="white", ls=":", label="engine orders "
                      + ", ".join(f"{k:g}" for k in orders)),
               Line2D([], [], marker="o", mfc="none", mec="lime", color="lime", mew=1.5,
                      label="resonance band centre (smoothed, mesh lines removed)"),
               Line2D([], [], marker="x", color="deepskyblue", ls="--", mew=1.5,
                      label="linearised film mode")]
    if not orders:
        handles.pop(1)
    legend = ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.11),
                       ncol=2, fontsize="small", facecolor="0.25", labelcolor="white")
    legend.get_frame().set_edgecolor("0.5")
    return _save(fig, Path(out_dir) / f"waterfall_{_safe(wheel)}.png"), None


# -------------------------------------------------------------------- time histories
def history_figure(results: "SweepResults", case_id: str, wheel: str | None,
                   out_dir: str | Path, span_s: float = HISTORY_SPAN_S) -> Made:
    """Film thickness, RR and input acceleration of one case (paper figs. 6-8)."""
    from ..storage import load

    if not any((results.directory / "timeseries").glob(f"{case_id}.parquet")):
        return None, (f"time history of case {case_id} skipped: no timeseries/ file (run the "
                      "sweep with --timeseries)")
    ts = load(results.directory, "timeseries", columns=["time_s", "wheel", "h_drive_um",
                                                        "h_coast_um", "rr"],
              filters=[("case_id", "==", case_id), ("wheel", "==", wheel)])
    if ts.empty:
        return None, f"time history of case {case_id} skipped: no samples of {wheel}"
    ts = ts.sort_values("time_s")
    t0 = ts.time_s.iloc[0]
    ts = ts[ts.time_s <= t0 + span_s]
    t = ts.time_s.to_numpy()
    case = results.case(case_id)
    rows = 3 if case is not None else 2
    fig, axes = _figure(8.5, 2.3 * rows + 0.6, rows=rows, sharex=True)
    axes[0].plot(t, ts.h_drive_um, lw=0.9, label="h_drive (drive flank)")
    axes[0].plot(t, ts.h_coast_um, lw=0.9, label="h_coast (coast flank)")
    axes[0].set_ylabel("film thickness [µm]")
    axes[0].legend(loc="upper right", fontsize="small")
    axes[1].plot(t, ts.rr, lw=0.8, color="C3", label=f"RR of {wheel}")
    axes[1].axhline(1.0, color="k", ls="--", lw=1.0, label="RR = 1")
    axes[1].set_ylabel("rattle ratio RR [-]")
    axes[1].legend(loc="upper right", fontsize="small")
    if case is not None:
        _, _, accel = case.series.evaluate(t)
        axes[2].plot(t, accel, lw=0.9, color="C2", label="input (pinion), prescribed")
        axes[2].set_ylabel("input acceleration [rad/s²]")
        axes[2].legend(loc="upper right", fontsize="small")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    what = case_text(results, case_id)
    axes[0].set_title(f"{results.name}: {wheel} at {what} (case {case_id})\nfirst "
                      f"{min(span_s, t[-1] - t0):.3g} s of the analysis window",
                      fontsize="medium")
    return _save(fig, Path(out_dir) / f"history_{_safe(case_id)}.png"), None


# ------------------------------------------------------------------------ rattle map
def rattle_map_figure(results: "SweepResults", wheel: str | None, out_dir: str | Path,
                      axes: tuple[str, str] | None = None) -> Made:
    """RR max of one wheel over two swept axes (``axes``, default the first two), RR = 1 contour.

    The grid is drawn cell by cell (one cell per case, the swept values as tick
    labels); the colour scale is logarithmic and symmetric about RR = 1 (white),
    and the contour interpolates log RR between neighbouring cases.
    """
    from matplotlib.colors import LogNorm

    if len(results.axes) < 2:
        return None, "rattle map skipped: the sweep has fewer than two swept axes"
    x_axis, y_axis = axes or results.axes[:2]
    rows = results.slice_cases({x_axis, y_axis})
    rows = rows.assign(rr=results.rr.loc[rows.case_id, wheel].to_numpy())
    grid = rows.pivot_table(index=y_axis, columns=x_axis, values="rr", aggfunc="first")
    status = rows.pivot_table(index=y_axis, columns=x_axis, values="status", aggfunc="first")
    x, y, z = grid.columns.to_numpy(float), grid.index.to_numpy(float), grid.to_numpy(float)
    finite = z[np.isfinite(z) & (z > 0)]
    if finite.size == 0:
        return None, f"rattle map of {wheel} skipped: no RR values"
    spread = max(2.0, float(finite.max()), 1.0 / float(finite.min()))
    vmin, vmax = 1.0 / spread, spread
    norm = LogNorm(vmin=vmin, vmax=vmax)
    fig, ax = _figure(7.5, 5.5)
    ix, iy = np.arange(x.size), np.arange(y.size)
    mesh = ax.pcolormesh(ix, iy, np.ma.masked_invalid(z), shading="nearest", cmap="RdBu_r",
                         norm=norm)
    bar = fig.colorbar(mesh, ax=ax, label=f"RR max of {wheel} [-] (log scale, white: RR = 1)")
    ticks = [m * 10.0**e for e in range(-4, 5) for m in (1, 2, 5)]
    bar.set_ticks([v for v in ticks if vmin <= v <= vmax],
                  labels=[f"{v:g}" for v in ticks if vmin <= v <= vmax])
    bar.minorticks_off()
    logz = np.log(np.where(z > 0, z, np.nan))
    if (z.shape[0] >= 2 and z.shape[1] >= 2 and np.isfinite(logz).all()
            and logz.min() < 0.0 < logz.max()):
        contour = ax.contour(ix, iy, logz, levels=[0.0], colors="k", linewidths=2.0)
        ax.clabel(contour, fmt="RR = 1", fontsize="small")
    flagged = False
    for i in iy:
        for j in ix:
            if not np.isfinite(z[i, j]):
                continue
            text = f"{z[i, j]:.2f}"
            if status.iloc[i, j] != "ok":
                text += f"\n({status.iloc[i, j]})"
                flagged = True
            ax.text(j, i, text, ha="center", va="center", fontsize="small",
                    weight="bold" if z[i, j] > RATTLE_RR else "normal",
                    color="white" if abs(norm(z[i, j]) - 0.5) > 0.3 else "black")
    ax.set_xticks(ix, labels=[f"{v:g}" for v in x])
    ax.set_yticks(iy, labels=[f"{v:g}" for v in y])
    ax.set_xlabel(axis_label(x_axis))
    ax.set_ylabel(axis_label(y_axis))
    where = results.slice_note({x_axis, y_axis})
    ax.set_title(f"{results.name}:\nrattle map of {wheel} (red: rattles, RR > 1; black line: "
                 "RR = 1)" + (f"\n({where})" if where else "")
                 + ("\n(a status in brackets: the case did not finish ok)" if flagged else ""),
                 fontsize="medium")
    suffix = f"_{_safe(x_axis)}_{_safe(y_axis)}" if axes else ""
    return _save(fig, Path(out_dir) / f"rattle_map_{_safe(wheel)}{suffix}.png"), None


# -------------------------------------------------------------------------- Campbell
def campbell_figure(results: "SweepResults", out_dir: str | Path,
                    fmax_hz: float = FMAX_HZ) -> Made:
    """Undamped natural frequencies against oil temperature, with mesh and order lines.

    Drawn from the stored ``modes`` and ``lines`` datasets of the cases in the
    slice of the sweep where every other axis sits at its first value.
    """
    from matplotlib.lines import Line2D

    rows = results.slice_cases({"temperature_c"})
    if not len(results.modes) or rows.empty:
        return None, "Campbell plot skipped: no modes/ dataset for these cases"
    rows = rows[rows.case_id.isin(set(results.modes.case_id))].sort_values("temperature_c")
    if rows.empty:
        return None, "Campbell plot skipped: no modes/ dataset for these cases"
    temps = rows.temperature_c.to_numpy(float)
    modes = [results.modes[results.modes.case_id == cid].sort_values("mode")
             for cid in rows.case_id]
    fig, ax = _figure(8.5, 5.5)
    bodies = list(dict.fromkeys(b for ms in modes for b in ms.dominant))
    colour = {b: f"C{k % 10}" for k, b in enumerate(bodies)}
    n_modes = min(len(ms) for ms in modes)
    freqs = np.array([ms.frequency_hz.to_numpy()[:n_modes] for ms in modes])
    for k in range(n_modes):
        ax.plot(temps, freqs[:, k], color="0.6", lw=0.8, zorder=1)
    hidden = set()
    for t, ms in zip(temps, modes):
        for m in ms.itertuples():
            if m.frequency_hz > fmax_hz:
                hidden.add(m.dominant)
                continue
            ax.plot(t, m.frequency_hz, "o", ms=6, zorder=3, mec=colour[m.dominant],
                    mfc="white" if math.isnan(m.damped_frequency_hz) else colour[m.dominant])
    first = rows.case_id.iloc[0]
    lines = results.lines[results.lines.case_id == first] if len(results.lines) else None
    meshes = lines[lines.kind.isin(("mesh", "driven_mesh"))] if lines is not None else None
    mesh_lines = {} if meshes is None else dict(zip(meshes.label, meshes.freq_hz))
    crank = (float(lines.freq_hz[lines.kind == "crank"].iloc[0])
             if lines is not None and (lines.kind == "crank").any() else float("nan"))
    orders = excitation_orders(results, first)
    shown = [f for ms in modes for f in ms.frequency_hz if f <= fmax_hz]
    top = min(fmax_hz, 1.15 * max(shown + list(mesh_lines.values())
                                  + [k * crank for k in orders] or [fmax_hz]))
    harmonics = len(mesh_lines) <= CAMPBELL_HARMONIC_MESHES
    for name, f_mesh in mesh_lines.items():
        for n in range(1, int(top / f_mesh) + 1 if harmonics else 2):
            if n * f_mesh > top:
                continue
            ax.axhline(n * f_mesh, color="k", ls="--", lw=0.8, zorder=2)
            ax.annotate(f"{n}×{name}" if n > 1 else name, (1.0, n * f_mesh),
                        xycoords=("axes fraction", "data"), xytext=(3, 0),
                        textcoords="offset points", va="center", fontsize="x-small")
    for order in orders:
        ax.axhline(order * crank, color="C7", ls=":", lw=1.0, zorder=2)
    ax.set_xlim(temps[0] - 2.0, temps[-1] + 2.0)
    ax.set_ylim(0.0, top)
    ax.set_xlabel(axis_label("temperature_c"))
    ax.set_ylabel("frequency [Hz]")
    note = f"; modes of {', '.join(sorted(hidden))} above {fmax_hz:g} Hz" if hidden else ""
    rpm = 60.0 * crank
    ax.set_title(f"{results.name}: linearised natural frequencies at {rpm:g} rpm"
                 f"\n(undamped; hollow: overdamped{note})", fontsize="medium")
    ax.grid(True, alpha=0.3)
    handles = [Line2D([], [], ls="none", marker="o", color=colour[b], label=f"mode of {b}")
               for b in bodies if b not in hidden or any(
                   m.dominant == b and m.frequency_hz <= fmax_hz
                   for ms in modes for m in ms.itertuples())]
    handles += [Line2D([], [], color="k", ls="--", lw=0.8,
                       label="mesh harmonics" if harmonics else "mesh frequencies"),
                Line2D([], [], color="C7", ls=":", label="engine orders "
                       + ", ".join(f"{k:g}" for k in orders))]
    if not orders:
        handles.pop()
    ax.legend(handles=handles, loc="center left", bbox_to_anchor=(1.08, 0.5),
              fontsize="small")
    return _save(fig, Path(out_dir) / "campbell.png"), None


# ---------------------------------------------------------------- measured overlay
def measured_figure(results: "SweepResults", measured: tuple[np.ndarray, np.ndarray],
                    channel: str, case_ids: Sequence[str], out_dir: str | Path,
                    name: str = "measured", fmax_hz: float = FMAX_HZ) -> Made:
    """A measured spectrum over the simulated ``channel`` of ``case_ids``."""
    from ..storage import load

    freq_m, amp_m = measured
    top = min(fmax_hz * 2, max(float(freq_m.max()), fmax_hz))
    spectra = read_spectra(results, [channel], case_ids, top)
    units = load(results.directory, "spectra", columns=["unit"],
                 filters=[("channel", "==", channel), ("case_id", "in", list(case_ids)[:1])])
    unit = units.unit.iloc[0] if not units.empty else ""
    fig, ax = _figure(8.5, 5.0)
    for cid in case_ids:
        if (cid, channel) not in spectra:
            continue
        f, a = spectra[(cid, channel)]
        ax.semilogy(f[1:], np.maximum(a[1:], 1e-12), lw=0.8,
                    label=f"simulated, {case_text(results, cid)}")
    keep = (freq_m > 0) & (freq_m <= top)
    ax.semilogy(freq_m[keep], np.maximum(amp_m[keep], 1e-12), color="k", lw=1.0,
                label=f"measured ({name})")
    ax.set_xlim(0.0, top)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"amplitude [{unit}]" if unit else "amplitude")
    ax.set_title(f"{results.name}: measured spectrum over {channel}")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize="small")
    return _save(fig, Path(out_dir) / f"measured_{_safe(channel)}.png"), None


# ---------------------------------------------------------------------------- all
def write_figures(results: "SweepResults", out_dir: str | Path, wheel: str | None = None,
                  case_ids: Sequence[str] = (),
                  measured: tuple[np.ndarray, np.ndarray] | None = None,
                  channel: str | None = None, measured_name: str = "measured",
                  plots: bool = True, fmax_hz: float = FMAX_HZ,
                  map_axes: tuple[str, str] | None = None
                  ) -> tuple[list[tuple[str, Path]], list[str]]:
    """Write the report's figures into ``out_dir``.

    Returns
    -------
    figures : list of (caption, Path)
    notes : list of str   figures skipped and why
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures: list[tuple[str, Path]] = []
    notes: list[str] = []

    def add(caption: str, made: Made) -> None:
        path, note = made
        if path is not None:
            figures.append((caption, path))
        if note:
            notes.append(note)

    if plots:
        add("RR max per wheel against " + AXIS_LABELS.get(results.primary, (results.primary,))[0],
            rr_figure(results, out))
        for w in results.wheels:
            add(f"Waterfall of {w}", waterfall_figure(results, w, out, fmax_hz))
        for cid in case_ids:
            add(f"Time history of {wheel} at {case_text(results, cid)} (case {cid})",
                history_figure(results, cid, wheel, out))
        if len(results.axes) >= 2:
            add(f"Rattle map of {wheel}", rattle_map_figure(results, wheel, out, map_axes))
        add("Campbell plot: natural frequencies against oil temperature",
            campbell_figure(results, out, fmax_hz))
    if measured is not None:
        assert channel is not None, "a measured overlay needs the channel it is drawn over"
        add(f"Measured spectrum over {channel}",
            measured_figure(results, measured, channel, case_ids, out, measured_name, fmax_hz))
    return figures, notes


# ---------------------------------------------------------------- design studies
def onset_figure(rows: Sequence[Mapping[str, Any]], out_dir: str | Path, key: str) -> Made:
    """Each wheel's onset along ``key`` as a bar from the range's start, bracket as error bar.

    A wheel that never crosses is a hatched bar over the whole range, labelled
    rattling or quiet throughout; one that crosses more than once has a marker
    per crossing.
    """
    from ..onset import NEVER

    if not rows:
        return None, "onset figure skipped: no onsets"
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    wheels = list(dict.fromkeys(r["wheel"] for r in rows))
    start = min(r["bracket_low"] for r in rows)
    fig, ax = _figure(7.5, 0.6 * len(wheels) + 1.8)
    for y, wheel in enumerate(wheels):
        mine = [r for r in rows if r["wheel"] == wheel]
        if mine[0]["status"] == NEVER:
            r = mine[0]
            rattles = r["direction"] == "rattles throughout"
            ax.barh(y, r["bracket_high"] - r["bracket_low"], left=r["bracket_low"],
                    color="tab:red" if rattles else "lightgrey", alpha=0.4, hatch="//")
            ax.text(r["bracket_low"], y, f" {r['direction']}", va="center", fontsize="small")
            continue
        for k, r in enumerate(mine):
            if k == 0:
                ax.barh(y, r["onset"] - start, left=start, color="tab:blue", alpha=0.6)
            err = [[r["onset"] - r["bracket_low"]], [r["bracket_high"] - r["onset"]]]
            ax.errorbar(r["onset"], y, xerr=err, fmt="D" if len(mine) > 1 else "|",
                        color="k", capsize=4)
            ax.text(r["onset"], y + 0.3, f"{r['onset']:.4g} ({r['direction']})",
                    ha="center", fontsize="x-small")
    ax.set_yticks(range(len(wheels)), labels=wheels)
    ax.invert_yaxis()
    ax.set_xlabel(axis_label(key))
    ax.set_title("rattle onset (RR max = 1) per wheel; bar: to the first crossing, "
                 "error bar: the final bracket", fontsize="medium")
    return _save(fig, Path(out_dir) / "onsets.png"), None


def histogram_figure(result: "SampleResult", out_dir: str | Path) -> Made:
    """RR max per wheel over a tolerance sample: one histogram per wheel, RR = 1 marked."""
    wheels = result.wheels
    frame = result.frame
    if frame.empty or not wheels:
        return None, "histogram skipped: no finished case"
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    fig, axes = _figure(7.5, 1.6 * len(wheels) + 1.0, rows=len(wheels), sharex=True)
    axes = np.atleast_1d(axes)
    values = frame[wheels].to_numpy(float)
    finite = values[np.isfinite(values) & (values > 0)]
    if finite.size == 0:
        return None, "histogram skipped: no RR values"
    lo, hi = min(finite.min(), 0.5), max(finite.max(), 2.0)
    bins = np.geomspace(lo, hi, 25)
    probability = {p["wheel"]: p for p in result.probabilities}
    for ax, wheel in zip(axes, wheels):
        rr = frame[wheel].to_numpy(float)
        rr = rr[np.isfinite(rr) & (rr > 0)]
        ax.hist(rr, bins=bins, color="tab:blue", alpha=0.7)
        ax.axvline(RATTLE_RR, color="tab:red", lw=1.5)
        p = probability.get(wheel)
        text = (f"{wheel}: P(RR > 1) = {p['p_rattle']:.2f} [{p['p_low']:.2f}, "
                f"{p['p_high']:.2f}]" if p and p["cases"] else wheel)
        ax.set_title(text, fontsize="small", loc="left")
        ax.set_xscale("log")
        ax.set_ylabel("cases")
    axes[-1].set_xlabel("RR max [-] (log scale; red line: RR = 1)")
    return _save(fig, Path(out_dir) / "rr_histogram.png"), None
