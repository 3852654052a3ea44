"""Per-wheel and per-shaft metrics from the raw kernel output (MODEL.md §8).

Inputs are plain numpy (this runs in sweep workers); outputs are dicts of
columns with units in their names.
"""

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .excitation import ENGINE_CYCLE_REVS
from .kernels import layout as L
from .reference import RATTLE_RR
from .spectra import amplitude_spectrum, decimate_window, decimation_factor

if TYPE_CHECKING:
    from .gearbox.records import Mesh, Wheel
    from .model import Case
    from .modes import Mode
    from .solve import Raw

Columns = dict[str, Any]  # a dataset's columns: name -> list or array
CasingOut = tuple[tuple[str, ...], np.ndarray | None]  # casing.sensor_accelerations

FLIGHT_FRACTION = 0.05  # a flank flies while its load is below this × the static load
FLANKS = ("drive", "coast")


def _exceedance(series: np.ndarray, threshold: float) -> float:
    return float(np.mean(series > threshold)) if series.size else float("nan")


def flank_impacts(load_n: np.ndarray, w_static_n: float, w_flight_n: float,
                  store_dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closures after a free flight, from a flank's block-mean load (MODEL.md §13).

    Parameters
    ----------
    load_n : ndarray (n,) [N]
        Block means of the flank's load ``W`` (rolling + squeeze), one per
        ``store_dt_s``.
    w_static_n : float [N]
        The flank's load in the static state (0 for an unloaded flank).
    w_flight_n : float [N]
        Below this load the flank is in free flight: ``FLIGHT_FRACTION`` × the
        static load of the mesh's loaded flank.
    store_dt_s : float [s]

    Returns
    -------
    start, peak : ndarray (k,) int
        Per impact, the first sample of the closure (the flight's end: the
        first sample at or above ``w_flight_n`` after one below it) and the
        first local maximum of the load from there on. A closure still rising
        at the record's end, or one that started before it, is not counted.
    impulse_n_s : ndarray (k,) [N s]
        ``∫ (W − W_static) dt`` from the flight's end to the load's maximum.
        Block means integrate the load exactly over whole blocks; inside the
        two end blocks the ends are located from the neighbouring means: the
        crossing as a step from the flight's load to the next block's (the
        share ``α`` of the start block after it), the maximum as the vertex of
        the parabola through the three means around it (the share ``β`` of
        the peak block before it). Without that, a sharp squeeze peak put ~9 %
        into one 20 µs block (tests/test_impacts_load.py).
    """
    none = np.zeros(0, dtype=np.int64)
    n = load_n.size
    if n < 3:
        return none, none, np.zeros(0)
    flying = load_n < w_flight_n
    starts = np.nonzero(flying[:-1] & ~flying[1:])[0] + 1
    # Candidate peaks: a sample above the next one and not below the previous one.
    falls = load_n[:-1] > load_n[1:]
    rises = np.concatenate([[True], load_n[1:] >= load_n[:-1]])
    peaks_all = np.nonzero(falls & rises[:-1])[0]
    first = np.searchsorted(peaks_all, starts)
    keep = first < peaks_all.size
    starts = starts[keep]
    peaks = peaks_all[first[keep]]  # a start can be its own peak (a graze)
    excess = load_n - w_static_n
    csum = np.concatenate([[0.0], np.cumsum(excess)])
    before, after = load_n[starts - 1], load_n[np.minimum(starts + 1, n - 1)]
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = np.clip(np.nan_to_num((load_n[starts] - before) / (after - before), nan=1.0),
                        0.0, 1.0)
        a, b, c = load_n[peaks - 1], load_n[peaks], load_n[peaks + 1]
        beta = np.clip(0.5 + np.nan_to_num(0.5 * (a - c) / (a - 2.0 * b + c)), 0.0, 1.0)
    blocks = csum[peaks + 1] - csum[starts]
    impulse = blocks - (1.0 - alpha) * (before - w_static_n) - (1.0 - beta) * excess[peaks]
    return starts, peaks, impulse * store_dt_s


def wheel_metrics(case: "Case", raw: "Raw") -> Columns:
    """One row per loose wheel: RR, squeeze-to-roll, films, impacts, validity."""
    gb = case.gearbox
    w0 = raw.window
    n_win = raw.n_window_steps
    sigma3 = 3.0 * gb.model.roughness_um * 1e-6
    # Each wheel's channels as contiguous rows (wheel, channel, sample): the stored
    # layout interleaves them, and every reduction below is ~3x slower on a stride.
    window = np.ascontiguousarray(np.moveaxis(raw.wheel[w0:], 0, -1))
    rows: dict[str, Any] = {}
    for i, wheel in enumerate(gb.wheels):
        mesh = gb.mesh_driving(wheel.name)
        m = gb.meshes.index(mesh)
        h_static = float(raw.h_static[m].min())  # the loaded flank
        g = mesh.geometry
        ch = window[i]
        tr = raw.trackers[i]
        drag = tr[L.TR_DRAG_SUM] / n_win
        ratio = g.base_radius_driver / g.base_radius_driven
        rr = wheel.inertia * ch[L.W_ABS_ACCEL] / drag
        rr_kin = wheel.inertia * ch[L.W_ABS_DRIVER_ACCEL] * ratio / drag
        sr = ch[L.W_SR]
        hd, hc = ch[L.W_H_DRIVE], ch[L.W_H_COAST]
        accel = ch[L.W_ACCEL]
        row = {
            "wheel": wheel.name,
            "mesh": mesh.name,
            "rr_max": wheel.inertia * tr[L.TR_MAX_ABS_ACCEL] / drag,
            "rr_p99": float(np.percentile(rr, 99)),
            "rr_frac_above_1": _exceedance(rr, RATTLE_RR),
            "rr_kin_max": wheel.inertia * tr[L.TR_MAX_ABS_DRIVER_ACCEL] * ratio / drag,
            "rr_kin_p99": float(np.percentile(rr_kin, 99)),
            "rr_kin_frac_above_1": _exceedance(rr_kin, RATTLE_RR),
            "rattles": bool(wheel.inertia * tr[L.TR_MAX_ABS_ACCEL] / drag > RATTLE_RR),
            "sr_max": tr[L.TR_MAX_SR],
            "sr_p99": float(np.percentile(sr, 99)),
            "sr_frac_above_1": _exceedance(sr, RATTLE_RR),
            "h_drive_min_um": hd.min() * 1e6,
            "h_drive_max_um": hd.max() * 1e6,
            "h_drive_pp_um": (hd.max() - hd.min()) * 1e6,
            "h_drive_mean_um": hd.mean() * 1e6,
            "h_coast_min_um": hc.min() * 1e6,
            "h_coast_max_um": hc.max() * 1e6,
            "h_coast_pp_um": (hc.max() - hc.min()) * 1e6,
            "h_min_um": tr[L.TR_MIN_H] * 1e6,
            "h_static_um": h_static * 1e6,
            "frac_h_below_3sigma": float(np.mean(np.minimum(hd, hc) < sigma3)),
            "pressure_viscosity_max": tr[L.TR_MAX_PRESSURE],
            "accel_rms_rad_s2": float(np.sqrt(np.mean(accel**2))),
            "accel_tangential_rms_m_s2": float(np.sqrt(np.mean(accel**2))) * g.pitch_radius_driven,
            "drag_torque_n_m": drag,
            "petrov_torque_n_m": tr[L.TR_PETROV_SUM] / n_win,
            "friction_torque_n_m": tr[L.TR_FRICTION_SUM] / n_win,
            "extra_torque_n_m": tr[L.TR_EXTRA_SUM] / n_win,
            "passed_torque_n_m": tr[L.TR_PASSED_SUM] / n_win,
            "mesh_frequency_hz": mesh_frequency_hz(case, mesh),
        }
        assert raw.w_static is not None  # an analysed case has its static loads
        row.update(impact_columns(case, wheel, ch, raw.w_static[m], raw.store_dt_s))
        for key, value in row.items():
            rows.setdefault(key, []).append(value)
    return rows


def impact_columns(case: "Case", wheel: "Wheel", ch: np.ndarray, w_static_n: np.ndarray,
                   store_dt_s: float) -> Columns:
    """Per flank: impacts, their rate, impulse, approach speed and energy (MODEL.md §13).

    ``ch`` (channels, n): the wheel's stored channels over the window;
    ``w_static_n`` (2,): the drive and coast loads of the static state [N]. The
    flight threshold is ``FLIGHT_FRACTION`` × the loaded flank's static load
    (the coast flank carries none in the static state, so its own value would
    be no threshold). The speed at a closure's start is its first sample's:
    ``|ḣ|`` of the flank [m/s], along the tooth normal, and the relative
    angular speed ``φ̇_i − φ̇_driver r_bp/r_bw = (ḣ_drive − ḣ_coast) /
    (2 r_bw cos β_b)`` (exact on rigid shafts; shaft motion adds its velocity
    along the pitch tangent, µm/s against mm/s) for the kinetic energy.
    """
    g = case.gearbox.mesh_driving(wheel.name).geometry
    n = ch.shape[1]
    duration = n * store_dt_s
    cycles = duration * case.idle_rpm / 60.0 / ENGINE_CYCLE_REVS
    hdot = {"drive": ch[L.W_HDOT_DRIVE], "coast": ch[L.W_HDOT_COAST]}
    rel = (hdot["drive"] - hdot["coast"]) / (2.0 * g.base_radius_driven
                                             * np.cos(g.base_helix_angle))
    w_flight = FLIGHT_FRACTION * float(np.max(w_static_n))
    cols, counts, energy = {}, {}, 0.0
    for f, load in zip(FLANKS, (ch[L.W_LOAD_DRIVE], ch[L.W_LOAD_COAST])):
        start, _, impulse = flank_impacts(load, float(w_static_n[FLANKS.index(f)]), w_flight,
                                          store_dt_s)
        speed = np.maximum(-hdot[f][start], 0.0)
        kinetic = 0.5 * wheel.inertia * rel[start] ** 2
        counts[f] = start.size
        energy += kinetic.sum()
        cols.update({
            f"impacts_{f}": int(start.size),
            f"impact_rate_{f}_hz": start.size / duration,
            f"impact_impulse_{f}_mean_n_s": _stat(impulse, np.mean),
            f"impact_speed_{f}_mean_mm_s": _stat(speed, np.mean) * 1e3,
            f"impact_speed_{f}_max_mm_s": _stat(speed, np.max) * 1e3,
            f"impact_energy_{f}_mean_uj": _stat(kinetic, np.mean) * 1e6,
            f"impact_energy_{f}_max_uj": _stat(kinetic, np.max) * 1e6,
            f"impact_energy_{f}_per_cycle_uj": kinetic.sum() / cycles * 1e6,
        })
    total = counts["drive"] + counts["coast"]
    cols["impact_rate_hz"] = total / duration
    cols["impact_energy_per_cycle_uj"] = energy / cycles * 1e6
    cols["impact_sides"] = ("none" if total == 0 else
                            "two-sided" if counts["drive"] and counts["coast"] else "one-sided")
    return cols


def _stat(values: np.ndarray, fn: Callable[[np.ndarray], Any]) -> float:
    """``fn(values)`` as a float, 0 for no values (no impacts)."""
    return float(fn(values)) if values.size else 0.0


def mesh_frequency_hz(case: "Case", mesh: "Mesh") -> float:
    """Meshing frequency [Hz]: driver teeth times driver mean speed."""
    from .model import kinematic_ratios

    kappa, _ = kinematic_ratios(case.gearbox)
    return mesh.geometry.teeth_driver * kappa[mesh.driver] * case.idle_rpm / 60.0


def shaft_rows(case: "Case") -> list[tuple[str, str]]:
    """``(shaft, direction)`` of each lateral DOF, in kernel order."""
    return [(s.name, axis) for s in case.gearbox.shafts if s.lateral for axis in "xy"]


def shaft_metrics(case: "Case", raw: "Raw") -> Columns:
    """One row per lateral shaft direction: RMS acceleration, peak bearing force."""
    rows: dict[str, Any] = {"shaft": [], "direction": [], "accel_rms_m_s2": [], "disp_rms_nm": [],
            "disp_max_nm": [], "bearing_force_max_n": [], "bearing_force_mean_n": []}
    for j, (name, axis) in enumerate(shaft_rows(case)):
        ch = raw.shaft[raw.window:, j, :]
        acc = ch[:, L.S_ACCEL]
        rows["shaft"].append(name)
        rows["direction"].append(axis)
        rows["accel_rms_m_s2"].append(float(np.sqrt(np.mean((acc - acc.mean()) ** 2))))
        rows["disp_rms_nm"].append(float(np.sqrt(np.mean(ch[:, L.S_DISP] ** 2))) * 1e9)
        rows["disp_max_nm"].append(float(np.abs(ch[:, L.S_DISP]).max()) * 1e9)
        rows["bearing_force_max_n"].append(float(np.abs(ch[:, L.S_BEARING_FORCE]).max()))
        rows["bearing_force_mean_n"].append(float(ch[:, L.S_BEARING_FORCE].mean()))
    rows["shaft"] = np.array(rows["shaft"], dtype=object)  # strings, even with no row
    rows["direction"] = np.array(rows["direction"], dtype=object)
    return rows


def spectra(case: "Case", raw: "Raw", casing: CasingOut = ((), None)) -> Columns:
    """Amplitude spectra of every wheel and shaft channel (long format columns).

    Then the input shaft's (``input.accel``, with a clutch damper: MODEL.md §2)
    and the casing sensors' (``casing.<sensor>.accel``; ``casing`` is
    :func:`rattle_sweep.casing.sensor_accelerations`'s ``(sensors, (n, ns))``).
    """
    from .kernels.decimate import gather_channels

    rate = 1.0 / raw.store_dt_s
    channels, units = [], []
    w_idx, w_ch, w_scale = [], [], []
    for i, wheel in enumerate(case.gearbox.wheels):
        r_w = case.gearbox.mesh_driving(wheel.name).geometry.pitch_radius_driven
        channels += [f"{wheel.name}.accel", f"{wheel.name}.accel_tangential"]
        units += ["rad/s^2", "m/s^2"]
        w_idx += [i, i]
        w_ch += [L.W_ACCEL, L.W_ACCEL]
        w_scale += [1.0, r_w]  # 1.0: the sample itself; r_w: the tangential acceleration
    shafts = shaft_rows(case)
    for name, axis in shafts:
        channels.append(f"{name}.{axis}.accel")
        units.append("m/s^2")
    extra = []  # channels beyond the wheels' and shafts' stored ones
    if case.gearbox.driveline is not None:
        channels.append("input.accel")
        units.append("rad/s^2")
        assert raw.driveline is not None  # a driveline case stores its channels
        extra.append(raw.driveline[:, L.DL_INPUT_ACCEL])
    sensors, acc = casing
    for s, sensor in enumerate(sensors):
        assert acc is not None  # sensors come with their accelerations
        channels.append(f"casing.{sensor}.accel")
        units.append("m/s^2")
        extra.append(acc[:, s])
    if not channels:
        return {"channel": [], "freq_hz": [], "amplitude": [], "unit": []}
    n = raw.wheel.shape[0]
    series = gather_channels(raw.wheel, raw.shaft, np.array(w_idx, np.int64),
                             np.array(w_ch, np.int64), np.array(w_scale, float),
                             np.arange(len(shafts), dtype=np.int64),
                             np.full(len(shafts), L.S_ACCEL, np.int64),
                             np.column_stack(extra) if extra else np.zeros((n, 0)), np.arange(n))
    # The decimated window of the whole record (settling included, so the filter's
    # edge effects fall outside the window); only the window's samples are computed.
    factor = rate / (rate / decimation_factor(rate))
    start = int(np.ceil(raw.window / factor))
    count = int(round((n - raw.window) / factor))
    low, new_rate = decimate_window(series, rate, start, count)
    freq, amp = amplitude_spectrum(low, new_rate)
    n = freq.size
    return {
        "channel": np.repeat(np.array(channels, dtype=object), n),
        "freq_hz": np.tile(freq, len(channels)),
        "amplitude": amp.T.reshape(-1),
        "unit": np.repeat(np.array(units, dtype=object), n),
    }


def timeseries(case: "Case", raw: "Raw", casing: CasingOut = ((), None)) -> Columns:
    """Stored block means over the analysis window, one row per sample and wheel.

    With a casing (MODEL.md §12), one row per sample and sensor too (``wheel`` =
    ``casing.<sensor>``, the wheel columns NaN) and a column ``accel_m_s2``: the
    sensor's acceleration, and for a wheel its tangential acceleration.
    """
    w0 = raw.window
    n = raw.wheel.shape[0] - w0
    t = (np.arange(n) + w0 + 0.5) * raw.store_dt_s
    cols: dict[str, Any] = {"time_s": [], "wheel": [], "h_drive_um": [], "h_coast_um": [],
                            "accel_rad_s2": [], "rr": [], "sr": []}
    for i, wheel in enumerate(case.gearbox.wheels):
        ch = raw.wheel[w0:, i, :]
        drag = raw.trackers[i, L.TR_DRAG_SUM] / raw.n_window_steps
        cols["time_s"].append(t)
        cols["wheel"].append(np.full(n, wheel.name, dtype=object))
        cols["h_drive_um"].append(ch[:, L.W_H_DRIVE] * 1e6)
        cols["h_coast_um"].append(ch[:, L.W_H_COAST] * 1e6)
        cols["accel_rad_s2"].append(ch[:, L.W_ACCEL])
        cols["rr"].append(wheel.inertia * ch[:, L.W_ABS_ACCEL] / drag)
        cols["sr"].append(ch[:, L.W_SR])
    sensors, acc = casing
    if sensors:
        cols["accel_m_s2"] = [a * case.gearbox.mesh_driving(w.name).geometry.pitch_radius_driven
                              for a, w in zip(cols["accel_rad_s2"], case.gearbox.wheels)]
        nan = np.full(n, np.nan)
        for s, sensor in enumerate(sensors):
            for key in ("h_drive_um", "h_coast_um", "accel_rad_s2", "rr", "sr"):
                cols[key].append(nan)
            cols["time_s"].append(t)
            cols["wheel"].append(np.full(n, f"casing.{sensor}", dtype=object))
            assert acc is not None  # sensors come with their accelerations
            cols["accel_m_s2"].append(acc[w0:, s])
    return {k: np.concatenate(v) for k, v in cols.items()}


PEAKS_PER_CHANNEL = 10


def peaks(case: "Case", spectra_cols: Columns,
          modes: Sequence["Mode"] = ()) -> tuple[Columns, Columns]:
    """The strongest peaks of every wheel's acceleration spectrum, labelled by source.

    ``modes`` are the case's linearised modes (:func:`rattle_sweep.modes.natural_modes`).
    Returns the ``peaks`` columns (``channel, rank, freq_hz, amplitude, unit,
    label``) and, per wheel, its resonance band (MODEL.md §8): ``band_hz``
    (centre of the smoothed envelope over 150-3000 Hz, mesh lines removed; nan
    when no hump stands out), ``band_level_rad_s2`` (the envelope's RMS there),
    ``band_prominence`` (that level over the envelope's median) and
    ``film_mode_hz`` (the undamped mode in which the wheel dominates; nan if none).
    """
    from .peaks import band_sideband_orders, labelled_peaks, resonance_band

    gb = case.gearbox
    crank = case.idle_rpm / 60.0
    natural_hz = [m.frequency_hz for m in modes]
    own_mode: dict[str, Any] = {}
    for m in modes:  # lowest mode a wheel dominates
        own_mode.setdefault(m.dominant, m.frequency_hz)
    channel = np.asarray(spectra_cols["channel"])
    cols: dict[str, Any] = {"channel": [], "rank": [], "freq_hz": [], "amplitude": [],
                            "unit": [], "label": []}
    bands: dict[str, Any] = {"band_hz": [], "band_level_rad_s2": [], "band_prominence": [],
                             "film_mode_hz": []}
    exc = gb.excitation
    sidebands = band_sideband_orders((exc.orders or ()) if exc.kind == "orders" else ())
    for wheel in gb.wheels:
        name = f"{wheel.name}.accel"
        sel = channel == name
        freq = np.asarray(spectra_cols["freq_hz"])[sel]
        amp = np.asarray(spectra_cols["amplitude"])[sel]
        meshes = wheel_mesh_frequencies_hz(case, wheel.name)
        for rank, (f, a, lab) in enumerate(labelled_peaks(freq, amp, meshes, crank, natural_hz,
                                                          PEAKS_PER_CHANNEL), 1):
            for key, value in zip(cols, (name, rank, f, a, "rad/s^2", lab)):
                cols[key].append(value)
        centre, level, prominence = resonance_band(freq, amp, meshes, crank, sidebands)
        bands["band_hz"].append(centre)
        bands["band_level_rad_s2"].append(level)
        bands["band_prominence"].append(prominence)
        bands["film_mode_hz"].append(float(own_mode.get(wheel.name, float("nan"))))
    cols["channel"] = np.array(cols["channel"], dtype=object)
    cols["unit"] = np.array(cols["unit"], dtype=object)
    cols["label"] = np.array(cols["label"], dtype=object)
    return cols, bands


def expected_lines(case: "Case") -> Columns:
    """Each wheel's expected spectral lines (the ``lines`` dataset, one row per line).

    Columns: ``wheel``; ``kind``: ``mesh`` (the fundamental of the mesh driving the
    wheel, ``label`` its name), ``driven_mesh`` (of each mesh the wheel drives, as
    W1 drives the reverse mesh), ``crank`` (order 1), ``excitation_order`` (each
    engine order of the excitation; none for a measured record) and
    ``max_order`` (the highest order labelled, inside the analysis band);
    ``order`` (in crank orders) and ``freq_hz``.
    """
    from .peaks import max_order

    crank = case.idle_rpm / 60.0
    exc = case.gearbox.excitation
    orders = [float(k) for k in exc.orders or ()] if exc.kind == "orders" else []
    cols: dict[str, Any] = {"wheel": [], "kind": [], "label": [], "order": [], "freq_hz": []}

    def add(wheel: str, kind: str, label: str, order: float, freq: float) -> None:
        for key, value in zip(cols, (wheel, kind, label, order, freq)):
            cols[key].append(value)

    top = max_order(crank)
    for wheel in case.gearbox.wheels:
        for m in case.gearbox.meshes:
            if wheel.name in (m.driven, m.driver):
                f = mesh_frequency_hz(case, m)
                add(wheel.name, "mesh" if m.driven == wheel.name else "driven_mesh", m.name,
                    f / crank, f)
        add(wheel.name, "crank", "order 1", 1.0, crank)
        for k in orders:
            add(wheel.name, "excitation_order", f"order {k:g}", k, k * crank)
        add(wheel.name, "max_order", f"order {top}", float(top), top * crank)
    for key in ("wheel", "kind", "label"):
        cols[key] = np.array(cols[key], dtype=object)
    return cols


def wheel_mesh_frequencies_hz(case: "Case", wheel_name: str) -> list[float]:
    """Mesh frequencies [Hz] of a wheel's own meshes: the one driving it and those it drives."""
    return [mesh_frequency_hz(case, m) for m in case.gearbox.meshes
            if wheel_name in (m.driven, m.driver)]
