"""``rattle-sweep report DIR --html``: one self-contained interactive page per sweep.

Plotly's script is inlined (the page opens offline, from an e-mail attachment):
each wheel's RR max, squeeze-to-roll max and impact measure against the sweep's
first axis; the rattle map; the waterfall with the resonance band centre and
the film mode; the sound metrics when the sweep ran with ``--audio``; the
validate table where the folder has one; and a case panel: clicking any point
shows that case's parameters, its labelled spectra and its sound (a player per
channel, the WAV embedded up to :data:`EMBED_LIMIT_BYTES`, linked beyond).

The players are calibrated against each other: each one's volume is its Pa per
full scale over the sweep's largest, so that a louder case sounds louder.

Everything is read from what the sweep stored (:mod:`rattle_sweep.report.results`).
"""

import base64
import html
import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..spectra import BAND_HZ
from .results import axis_label, read_spectra

if TYPE_CHECKING:
    import pandas as pd

    from .results import SweepResults

Column = tuple[str, str, str]  # (dataset column, what, unit)
Figure = dict[str, Any]  # a plotly figure: {data, layout}

# The metrics columns the page reads, in one place (renamed here at a merge):
# (column, what, unit). The impact measure is the first of IMPACT_COLUMNS present.
RR_COLUMN = ("rr_max", "RR max", "-")
SR_COLUMN = ("sr_max", "SR max", "-")
IMPACT_COLUMNS = (("impact_energy_per_cycle_j", "impact energy per engine cycle", "J"),
                  ("impact_energy_j", "impact energy", "J"),
                  ("impact_rate_hz", "impact rate", "1/s"))
SOUND_COLUMNS = (("loudness_n5_sone", "loudness N5", "sone"),
                 ("sharpness_acum", "sharpness", "acum"),
                 ("laeq_db", "LAeq", "dB(A)"),
                 ("roughness_asper", "roughness", "asper"),
                 ("crest_factor", "crest factor", "-"),
                 ("peaks_per_s", "impulses", "1/s"))
VALIDATE_FILES = ("validate.json", "validate.md")  # written beside a sweep by `validate`
EMBED_LIMIT_BYTES = 1 << 20  # a WAV up to 1 MiB (≈ 7 s at 48 kHz, 24 bit) is embedded
EMBED_TOTAL_BYTES = 32 << 20  # and no more than this in one page; beyond, linked
SPECTRUM_MAX_HZ = BAND_HZ  # the spectra end at the analysis band
WATERFALL_MAX_HZ = 1500.0
PAGE_NAME = "report.html"


def _finite(values: Iterable[Any]) -> list[float | None]:
    """JSON-safe list: NaN and inf become None (plotly leaves a gap)."""
    out = []
    for v in np.asarray(values, float).tolist():
        out.append(v if math.isfinite(v) else None)
    return out


def _round(values: Iterable[Any], digits: int = 5) -> list[float | None]:
    return [None if v is None else float(f"{v:.{digits}g}") for v in _finite(values)]


def _title(what: str, unit: str) -> str:
    return f"{what} [{unit}]"


def _layout(x_title: str, y_title: str, **extra: Any) -> dict[str, Any]:
    return {"xaxis": {"title": {"text": x_title}}, "yaxis": {"title": {"text": y_title}},
            "margin": {"l": 70, "r": 20, "t": 40, "b": 55}, "hovermode": "closest",
            "legend": {"orientation": "h", "y": -0.25}, **extra}


def _metrics(results: "SweepResults") -> tuple["pd.DataFrame", Column | None]:
    from ..storage import load

    ids = list(results.ok_cases.case_id)
    frame = load(results.directory, "metrics", filters=[("case_id", "in", ids)])
    impact = next((c for c in IMPACT_COLUMNS if c[0] in frame.columns), None)
    return frame, impact


def _sound(results: "SweepResults") -> "pd.DataFrame | None":
    from ..storage import load

    folder = Path(results.directory) / "sound"
    if not folder.is_dir() or not any(folder.glob("*.parquet")):
        return None
    ids = list(results.ok_cases.case_id)
    frame = load(results.directory, "sound", filters=[("case_id", "in", ids)])
    return frame if len(frame) else None


def _x(results: "SweepResults") -> tuple[str, str, "pd.Series"]:
    key = results.primary
    return key, axis_label(key), results.cases.set_index("case_id")[key]


def _per_wheel_figure(results: "SweepResults", frame: "pd.DataFrame", column: Column,
                      x_of: "pd.Series", x_title: str) -> Figure:
    name, what, unit = column
    traces = []
    for wheel in results.wheels:
        rows = frame[frame.wheel == wheel].copy()
        rows["x"] = rows.case_id.map(x_of)
        rows = rows.sort_values("x")
        traces.append({"type": "scatter", "mode": "lines+markers", "name": wheel,
                       "x": _finite(rows.x), "y": _round(rows[name]),
                       "customdata": list(rows.case_id),
                       "hovertemplate": f"{wheel}: %{{y}} {unit}<extra>%{{customdata}}</extra>"})
    layout = _layout(x_title, _title(what, unit), title={"text": f"{what} per wheel"})
    if name == RR_COLUMN[0]:
        layout["shapes"] = [{"type": "line", "xref": "paper", "x0": 0, "x1": 1, "y0": 1,
                             "y1": 1, "line": {"dash": "dash", "color": "grey"}}]
    return {"data": traces, "layout": layout}


def _rattle_map(results: "SweepResults", frame: "pd.DataFrame", x_of: "pd.Series",
                x_title: str) -> Figure:
    """RR max over the first two axes of the wheel with the highest RR (one axis: per wheel)."""
    rows = frame.copy()
    if len(results.axes) >= 2:
        wheel = rows.groupby("wheel").rr_max.max().idxmax()
        rows = rows[rows.wheel == wheel]
        cases = results.cases.set_index("case_id")
        a, b = results.axes[:2]
        rows["a"], rows["b"] = rows.case_id.map(cases[a]), rows.case_id.map(cases[b])
        grid = rows.pivot_table(index="b", columns="a", values="rr_max", aggfunc="first")
        ids = rows.pivot_table(index="b", columns="a", values="case_id", aggfunc="first")
        z, xs, ys, title = grid.to_numpy(), grid.columns, grid.index, f"rattle map of {wheel}"
        custom = ids.to_numpy().tolist()
        x_title, y_title = axis_label(a), axis_label(b)
    else:
        rows["x"] = rows.case_id.map(x_of)
        grid = rows.pivot_table(index="wheel", columns="x", values="rr_max", aggfunc="first")
        ids = rows.pivot_table(index="wheel", columns="x", values="case_id", aggfunc="first")
        grid, ids = grid.reindex(results.wheels), ids.reindex(results.wheels)
        z, xs, ys, title = grid.to_numpy(), grid.columns, list(grid.index), "rattle map"
        custom = ids.to_numpy().tolist()
        y_title = "wheel [-]"
    trace = {"type": "heatmap", "x": _finite(xs), "y": list(ys) if not len(results.axes) >= 2
             else _finite(ys), "z": [_round(r) for r in z], "customdata": custom,
             "colorscale": [[0, "#2c7bb6"], [0.5, "#ffffbf"], [1, "#d7191c"]],
             "zmid": 1.0, "colorbar": {"title": {"text": "RR max [-]"}},
             "hovertemplate": "RR max %{z}<extra>%{customdata}</extra>"}
    return {"data": [trace], "layout": _layout(x_title, y_title, title={"text": title})}


def _waterfall(results: "SweepResults", frame: "pd.DataFrame", x_of: "pd.Series",
               x_title: str) -> Figure:
    """The highest-RR wheel's spectrum against the first axis, band centre and film mode."""
    from .plots import peak_hold

    wheel = frame.groupby("wheel").rr_max.max().idxmax()
    ids = sorted(results.ok_cases.case_id, key=lambda c: x_of[c])
    spectra = read_spectra(results, [f"{wheel}.accel"], ids, WATERFALL_MAX_HZ)
    xs, rows, kept = [], [], []
    for cid in ids:
        if (cid, f"{wheel}.accel") not in spectra:
            continue
        freq, amp = spectra[(cid, f"{wheel}.accel")]
        centres, peak = peak_hold(freq, amp, WATERFALL_MAX_HZ, rows=300)
        with np.errstate(divide="ignore"):
            rows.append(_round(20.0 * np.log10(peak), 4))
        xs.append(x_of[cid])
        kept.append(cid)
    bands = frame[frame.wheel == wheel].set_index("case_id").reindex(kept)
    data = [{"type": "heatmap", "x": _round(centres) if kept else [], "y": _finite(xs),
             "z": rows, "colorscale": "Viridis", "name": "spectrum",
             "customdata": [[c] * (len(rows[0]) if rows else 0) for c in kept],
             "colorbar": {"title": {"text": "level [dB re 1 rad/s²]"}},
             "hovertemplate": "%{x} Hz: %{z} dB<extra>%{customdata}</extra>"}]
    for col, label, style in (("band_hz", "band centre", "circle"),
                              ("film_mode_hz", "film mode", "x")):
        if col in bands:
            data.append({"type": "scatter", "mode": "markers+lines", "name": label,
                         "x": _round(bands[col]), "y": _finite(xs), "customdata": kept,
                         "marker": {"symbol": style, "size": 9, "color": "white",
                                    "line": {"color": "black", "width": 1}},
                         "hovertemplate": f"{label} %{{x}} Hz<extra>%{{customdata}}</extra>"})
    layout = _layout("frequency [Hz]", x_title,
                     title={"text": f"waterfall of {wheel}.accel, band centre and film mode"})
    return {"data": data, "layout": layout}


def _sound_figure(results: "SweepResults", sound: "pd.DataFrame", x_of: "pd.Series",
                  x_title: str) -> Figure:
    data = []
    for k, (col, what, unit) in enumerate(SOUND_COLUMNS[:2]):
        for channel in dict.fromkeys(sound.channel):
            rows = sound[sound.channel == channel].copy()
            rows["x"] = rows.case_id.map(x_of)
            rows = rows.sort_values("x")
            data.append({"type": "scatter", "mode": "lines+markers",
                         "name": f"{what} [{unit}], {channel}", "x": _finite(rows.x),
                         "y": _round(rows[col]), "customdata": list(rows.case_id),
                         "yaxis": "y" if k == 0 else "y2",
                         "hovertemplate": f"%{{y}} {unit}<extra>%{{customdata}}</extra>"})
    layout = _layout(x_title, _title(*SOUND_COLUMNS[0][1:]),
                     title={"text": "sound at the listener: loudness and sharpness"},
                     yaxis2={"title": {"text": _title(*SOUND_COLUMNS[1][1:])},
                             "overlaying": "y", "side": "right"})
    layout["margin"]["r"] = 80  # room for the right axis' ticks and title
    return {"data": data, "layout": layout}


def _validate_table(directory: Path) -> str | None:
    for name in VALIDATE_FILES:
        path = Path(directory) / name
        if not path.is_file():
            continue
        if name.endswith(".json"):
            try:
                rows = json.loads(path.read_text())
            except (OSError, ValueError):
                continue
            rows = rows.get("claims", rows) if isinstance(rows, dict) else rows
            if isinstance(rows, list) and rows and isinstance(rows[0], dict):
                keys = list(dict.fromkeys(k for r in rows for k in r))
                head = "".join(f"<th>{html.escape(str(k))}</th>" for k in keys)
                body = "".join("<tr>" + "".join(f"<td>{html.escape(str(r.get(k, '')))}</td>"
                                                for k in keys) + "</tr>" for r in rows)
                return f"<table class='grid'><tr>{head}</tr>{body}</table>"
        return f"<pre>{html.escape(path.read_text())}</pre>"
    return None


def _case_data(results: "SweepResults", frame: "pd.DataFrame", sound: "pd.DataFrame | None",
               impact: Column | None) -> tuple[dict[str, Any], list[str]]:
    """Per case: its parameters, spectra (wheels and casing) with labelled peaks, sound."""
    from ..storage import load

    ids = list(results.ok_cases.case_id)
    cases = results.cases.set_index("case_id")
    keep = [c for c in cases.columns if c not in ("message", "fail_where", "fail_time_s")]
    spectra_all = load(results.directory, "spectra", columns=["channel"],
                       filters=[("case_id", "in", ids[:1])])
    channels = [c for c in dict.fromkeys(spectra_all.channel)
                if c.endswith(".accel") and (c.count(".") == 1 or c.startswith("casing."))]
    spectra = read_spectra(results, channels, ids, SPECTRUM_MAX_HZ)
    peaks = load(results.directory, "peaks", filters=[("case_id", "in", ids)])
    audio = _audio(results, sound)
    out = {}
    for cid in ids:
        row = cases.loc[cid]
        params = {k: (row[k].item() if hasattr(row[k], "item") else row[k]) for k in keep}
        params = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                  for k, v in params.items()}
        wheel_rows = frame[frame.case_id == cid]
        for _, w in wheel_rows.iterrows():
            params[f"{w.wheel} {RR_COLUMN[1]} [-]"] = round(float(w[RR_COLUMN[0]]), 4)
            if impact is not None:
                params[f"{w.wheel} {impact[1]} [{impact[2]}]"] = float(f"{w[impact[0]]:.4g}")
        if sound is not None:
            for _, s in sound[sound.case_id == cid].iterrows():
                for col, what, unit in SOUND_COLUMNS:
                    params[f"{s.channel} {what} [{unit}]"] = float(f"{s[col]:.4g}")
        chans = {}
        for channel in channels:
            if (cid, channel) in spectra:
                freq, amp = spectra[(cid, channel)]
                chans[channel] = {"f": _round(freq, 6), "a": _round(amp, 4)}
        labels = peaks[peaks.case_id == cid]
        marks = [{"channel": r.channel, "f": float(r.freq_hz), "a": float(r.amplitude),
                  "label": str(r.label)} for r in labels.itertuples()]
        out[cid] = {"params": params, "spectra": chans, "peaks": marks,
                    "audio": audio.get(cid, [])}
    return out, channels


def _audio(results: "SweepResults", sound: "pd.DataFrame | None") -> dict[str, Any]:
    """Per case: ``[{channel, src, volume, pa_full_scale, embedded}]``."""
    if sound is None or "wav" not in sound:
        return {}
    top = float(sound.pa_full_scale.max())
    out: dict[str, Any] = {}
    used = 0
    for r in sound.itertuples():
        path = Path(results.directory) / r.wav
        if not path.is_file():
            continue
        size = path.stat().st_size
        embed = size <= EMBED_LIMIT_BYTES and used + size <= EMBED_TOTAL_BYTES
        if embed:
            used += size
            src = "data:audio/wav;base64," + base64.b64encode(path.read_bytes()).decode()
        else:
            src = str(Path(r.wav).as_posix())
        out.setdefault(r.case_id, []).append({
            "channel": r.channel, "src": src, "embedded": embed,
            "pa_full_scale": float(r.pa_full_scale), "volume": float(r.pa_full_scale) / top,
            "bytes": int(size)})
    return out


def build_page(results: "SweepResults") -> str:
    """The report page (HTML text) of a collected sweep (:func:`results.collect`)."""
    from plotly.offline import get_plotlyjs

    frame, impact = _metrics(results)
    if frame.empty:
        raise InputError(("dir", f"{results.directory} holds no case with metrics (every "
                          "case failed); nothing to report"))
    key, x_title, x_of = _x(results)
    figures = {"fig-rr": _per_wheel_figure(results, frame, RR_COLUMN, x_of, x_title)}
    if SR_COLUMN[0] in frame:
        figures["fig-sr"] = _per_wheel_figure(results, frame, SR_COLUMN, x_of, x_title)
    if impact is not None:
        figures["fig-impact"] = _per_wheel_figure(results, frame, impact, x_of, x_title)
    figures["fig-map"] = _rattle_map(results, frame, x_of, x_title)
    figures["fig-waterfall"] = _waterfall(results, frame, x_of, x_title)
    sound = _sound(results)
    if sound is not None:
        figures["fig-sound"] = _sound_figure(results, sound, x_of, x_title)
    cases, channels = _case_data(results, frame, sound, impact)
    first = min(cases, key=lambda c: x_of[c])
    validate = _validate_table(results.directory)
    notes = list(results.notes)
    if sound is None:
        notes.append("no sound: rerun the sweep with --audio to hear its cases")
    else:
        bands = sorted({f"{b:g} Hz" for b in sound.bandwidth_hz})
        notes.append(f"sound at {sound.distance_m.iloc[0]:g} m from a pulsating sphere of "
                     f"{sound.radiating_area_m2.iloc[0]:g} m² ({sound.source.iloc[0]}); "
                     f"bandwidth {', '.join(bands)}; the players' volumes follow each case's "
                     "Pa per full scale")
    payload = {"figures": figures, "cases": cases, "first": first, "channels": channels,
               "order": sorted(cases, key=lambda c: x_of[c])}
    divs = "\n".join(f'<div class="fig" id="{k}"></div>' for k in figures)
    notes_html = "".join(f"<li>{html.escape(n)}</li>" for n in notes)
    validate_html = (f"<h2>Validation</h2>{validate}" if validate else "")
    title = html.escape(f"rattle-sweep report: {results.name}")
    data = json.dumps(payload, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return PAGE.format(title=title, plotly=get_plotlyjs(), divs=divs, notes=notes_html,
                       validate=validate_html, data=data, script=SCRIPT,
                       subtitle=html.escape(f"gearbox {results.gearbox}; "
                                            f"{len(cases)} cases; x axis: {x_title}"))


def write_page(results: "SweepResults", path: str | Path | None = None) -> Path:
    """Write the page atomically (``DIR/report.html`` by default); its path."""
    from ..storage import atomic_text

    text = build_page(results)
    path = Path(path) if path is not None else Path(results.directory) / PAGE_NAME
    return atomic_text(text, path)


PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>{title}</title>
<style>
body {{ font-family: sans-serif; margin: 1em 2em; color: #222; }}
.fig {{ width: 100%; max-width: 1100px; height: 420px; }}
#case-panel {{ border: 1px solid #aaa; padding: 0.5em 1em; max-width: 1100px; }}
table.grid {{ border-collapse: collapse; font-size: 90%; }}
table.grid td, table.grid th {{ border: 1px solid #ccc; padding: 2px 6px; text-align: left; }}
.player {{ margin: 0.3em 0; }}
</style>
<script>{plotly}</script>
</head><body>
<h1>{title}</h1>
<p>{subtitle}. Click any point to show that case below.</p>
<ul>{notes}</ul>
{divs}
{validate}
<h2>Case</h2>
<div id="case-panel">
<h3 id="case-title"></h3>
<div id="case-audio"></div>
<div class="fig" id="fig-spectrum"></div>
<table class="grid" id="case-params"></table>
</div>
<script id="report-data" type="application/json">{data}</script>
<script>{script}</script>
</body></html>
"""

SCRIPT = r"""
const REPORT = JSON.parse(document.getElementById("report-data").textContent);
const CONFIG = {responsive: true, displaylogo: false};
function el(tag, attrs, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}
function showCase(id) {
  const c = REPORT.cases[id];
  if (!c) return;
  document.getElementById("case-panel").dataset.caseId = id;
  document.getElementById("case-title").textContent = "case " + id;
  const table = document.getElementById("case-params");
  table.replaceChildren();
  for (const [k, v] of Object.entries(c.params)) {
    const tr = el("tr");
    tr.appendChild(el("th", {}, k));
    tr.appendChild(el("td", {}, v === null ? "" : String(v)));
    table.appendChild(tr);
  }
  const box = document.getElementById("case-audio");
  box.replaceChildren();
  if (!c.audio.length) box.appendChild(el("p", {}, "no sound stored for this case (--audio)"));
  for (const a of c.audio) {
    const div = el("div", {class: "player"});
    div.appendChild(el("span", {}, a.channel + " (" + a.pa_full_scale + " Pa full scale" +
                                     (a.embedded ? "" : ", linked file") + "): "));
    const audio = el("audio", {controls: "", preload: "auto", src: a.src,
                               "data-channel": a.channel});
    audio.volume = Math.min(1, Math.max(0, a.volume));
    div.appendChild(audio);
    box.appendChild(div);
  }
  const traces = [];
  for (const [ch, s] of Object.entries(c.spectra)) {
    traces.push({type: "scatter", mode: "lines", name: ch, x: s.f, y: s.a,
                 yaxis: ch.startsWith("casing.") ? "y2" : "y"});
  }
  const marks = c.peaks.filter(p => c.spectra[p.channel]);
  traces.push({type: "scatter", mode: "markers+text", name: "labelled peaks",
               x: marks.map(p => p.f), y: marks.map(p => p.a), text: marks.map(p => p.label),
               textposition: "top center", textfont: {size: 9}, marker: {size: 6}});
  Plotly.react("fig-spectrum", traces, {
    title: {text: "spectra of case " + id},
    xaxis: {title: {text: "frequency [Hz]"}},
    yaxis: {title: {text: "wheel angular acceleration [rad/s²]"}, type: "log"},
    yaxis2: {title: {text: "casing acceleration [m/s²]"}, type: "log", overlaying: "y",
             side: "right"},
    margin: {l: 70, r: 70, t: 40, b: 55}, legend: {orientation: "h", y: -0.25}
  }, CONFIG);
}
for (const [id, fig] of Object.entries(REPORT.figures)) {
  Plotly.newPlot(id, fig.data, fig.layout, CONFIG).then(gd => {
    gd.on("plotly_click", ev => {
      const p = ev.points[0];
      let cid = p.customdata;
      if (Array.isArray(cid)) cid = cid[0];
      if (cid) showCase(cid);
    });
  });
}
showCase(REPORT.first);
"""

__all__ = ["build_page", "write_page", "IMPACT_COLUMNS", "SOUND_COLUMNS", "EMBED_LIMIT_BYTES"]
