"""Sound at a listener from the casing channels (MODEL.md §14), and calibrated WAV files.

The casing channels of §12 (surface accelerations ``A`` [m/s²] at the sensors)
radiate as a pulsating sphere of the casing's area ``S`` (radius ``a = √(S/4π)``)
in a free field. At distance ``r``

    p(r, ω) = ρ a² A(ω) / (r (1 + i k a)) · e^{−i k (r − a)},   k = ω / c

(time dependence ``e^{iωt}``, numpy's inverse FFT). Below ``ka ≈ 1`` it is the
monopole ``ρ S A / (4π r)``; far above, ``|p| → ρ c a |A| / (ω r)`` (radiation
efficiency one). Or a user's noise transfer function (NTF) [Pa/N] per bearing
direction, applied to the bearing loads of :func:`rattle_sweep.casing.bearing_loads`.

Both are applied in the frequency domain to the analysis window at the stored
rate (≥ 48 kHz). The window is a whole number of crank revolutions of a
periodic (settled) response, so the circular convolution is the periodic steady
state; the propagation delay ``(r − a)/c`` is a circular shift.

A gearbox without a casing (the pair: its shafts are rigid, so no stored
bearing load exists) is heard through the input shaft's bearings: their load
``F_in = −Σ F_m`` comes, for wheels on fixed shafts, from each driven wheel's
torque balance (eq. 6) with its drag at the window mean (:func:`rigid_input_load`),
and for lateral shafts from their force balance (casing.bearing_loads), through
the assumed casing :data:`ASSUMED_MODES` (the built-in transaxle's modes at its
input bearing, assumed like those). Its ``source`` column says so.

Runs in sweep workers (numpy and scipy only); the parent writes the WAV files
(:func:`write_wavs`) atomically, named by case id, with their SHA-256 in the
``sound`` dataset.
"""

import hashlib
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InputError

if TYPE_CHECKING:
    from .casing import Casing
    from .compute import CaseResult
    from .model import Case
    from .solve import Raw

CasingOut = tuple[tuple[str, ...], np.ndarray | None]  # casing.sensor_accelerations

RHO_KG_M3 = 1.2  # air (MODEL.md §14)
C_M_S = 343.0
WAV_RATE_HZ = 48_000
WAV_BITS = 24
FULL_SCALE_STEPS = (1.0, 2.0, 5.0)  # Pa per full scale: the next 1-2-5 value above the peak
AUDIO_FOLDER = "audio"
SOUND_FIELDS_DEFAULTS = {"radiating_area_m2": 0.5, "distance_m": 1.0}

# The assumed casing of a gearbox without one: the transaxle's four modes
# (transaxle.toml [casing]) with its input bearing's participations [x, y] and its
# in_bearing sensor's. Assumed, not measured, like those.
ASSUMED_MODES = (  # (freq_hz, damping_ratio, psi_input_x, psi_input_y, psi_sensor)
    (1250.0, 0.02, 1.0, 0.6, 1.0),
    (1850.0, 0.02, 0.4, 1.0, 0.4),
    (2600.0, 0.02, -0.7, 0.5, 0.8),
    (3400.0, 0.02, 0.5, -0.8, -0.6),
)
ASSUMED_SENSOR = "in_bearing"


@dataclass(frozen=True)
class Listener:
    """Where and through what the sound is heard (gearbox ``[sound]``, SI)."""

    radiating_area_m2: float = 0.5
    distance_m: float = 1.0
    ntf_file: str | None = None

    @property
    def sphere_radius_m(self) -> float:
        """Radius ``a = √(S / 4π)`` of the pulsating sphere [m]."""
        return math.sqrt(self.radiating_area_m2 / (4.0 * math.pi))


def check_listener(raw: dict | None, where: str = "sound") -> Listener:
    """A checked :class:`Listener` from a ``[sound]`` table (None: the defaults).

    Raises InputError naming the field and the accepted range.
    """
    raw = dict(raw or {})
    problems = []
    unknown = sorted(set(raw) - {"radiating_area_m2", "distance_m", "ntf_file"})
    for key in unknown:
        problems.append((f"{where}.{key}", "unknown key; accepted: radiating_area_m2, "
                         "distance_m, ntf_file"))
    values = {}
    for key, default in SOUND_FIELDS_DEFAULTS.items():
        value = raw.get(key, default)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok or not math.isfinite(value) or value <= 0.0:
            problems.append((f"{where}.{key}", f"got {value!r}; expected a number > 0 "
                             f"({'m^2' if key.endswith('m2') else 'm'})"))
            continue
        values[key] = float(value)
    ntf = raw.get("ntf_file")
    if ntf is not None and not isinstance(ntf, str):
        problems.append((f"{where}.ntf_file", f"got {ntf!r}; expected a CSV path"))
    if not problems and values["distance_m"] < math.sqrt(values["radiating_area_m2"]
                                                         / (4.0 * math.pi)):
        problems.append((f"{where}.distance_m", f"got {values['distance_m']:g}; expected at "
                         "least the sphere's radius sqrt(radiating_area_m2 / 4 pi)"))
    if problems:
        raise InputError(problems)
    return Listener(values["radiating_area_m2"], values["distance_m"], ntf)


def sphere_transfer(freq_hz: np.ndarray, area_m2: float, distance_m: float) -> np.ndarray:
    """``p / A`` [Pa per m/s²] of the pulsating sphere at ``freq_hz`` (nf,), MODEL.md §14."""
    a = math.sqrt(area_m2 / (4.0 * math.pi))
    k = 2.0 * math.pi * np.asarray(freq_hz, float) / C_M_S
    return (RHO_KG_M3 * a**2 / (distance_m * (1.0 + 1j * k * a))
            * np.exp(-1j * k * (distance_m - a)))


def radiate(accel: np.ndarray, dt_s: float, area_m2: float, distance_m: float) -> np.ndarray:
    """Pressure (n, nc) [Pa] at the listener from surface accelerations (n, nc) [m/s²]."""
    accel = np.asarray(accel, float)
    n = accel.shape[0]
    h = sphere_transfer(np.fft.rfftfreq(n, dt_s), area_m2, distance_m)
    return np.fft.irfft(np.fft.rfft(accel, axis=0) * h[:, None], n=n, axis=0)


# --- noise transfer functions -------------------------------------------------------


@dataclass(frozen=True)
class Ntf:
    """A checked NTF: ``table[f, k, d]`` [Pa/N] on ``freq_hz``, loads in casing order."""

    freq_hz: np.ndarray
    table: np.ndarray  # (nf, nk, 2) complex
    bearings: tuple[str, ...]
    file: str

    def pressure(self, loads: np.ndarray, dt_s: float) -> np.ndarray:
        """Pressure (n,) [Pa] from the loads (n, 2 nk) [N] (zero above the file's range)."""
        n = loads.shape[0]
        f = np.fft.rfftfreq(n, dt_s)
        flat = self.table.reshape(self.table.shape[0], -1)
        grid, rows = self.freq_hz, flat
        if grid[0] > 0.0:  # a static force makes no sound
            grid = np.concatenate([[0.0], grid])
            rows = np.concatenate([np.zeros((1, rows.shape[1]), complex), rows])
        h = np.empty((f.size, rows.shape[1]), complex)
        for c in range(rows.shape[1]):
            h[:, c] = (np.interp(f, grid, rows[:, c].real, right=0.0)
                       + 1j * np.interp(f, grid, rows[:, c].imag, right=0.0))
        return np.fft.irfft(np.sum(h * np.fft.rfft(loads, axis=0), axis=1), n=n)


def read_ntf(path: str | Path, bearings: Sequence[str], min_hz: float,
             where: str = "sound.ntf_file") -> Ntf:
    """Read an NTF CSV: ``freq_hz``, ``<bearing>.<x|y>.re`` and ``.im`` [Pa/N].

    Validated like the casing's FRF files (:func:`rattle_sweep.readers.read_frf`:
    finite, increasing frequencies) and it must reach ``min_hz`` (the band the
    sound is computed over). InputError naming the file otherwise.
    """
    from .casing import DIRECTIONS
    from .readers import read_frf

    file = Path(path)
    freq, columns = read_frf(file, where)
    if freq[-1] < min_hz:
        raise InputError((where, f"{file}: freq_hz reaches {freq[-1]:g} Hz; expected the NTF "
                          f"to cover the band (>= {min_hz:g} Hz)"))
    table = np.zeros((freq.size, len(bearings), 2), complex)
    seen = set()
    for name, values in columns.items():
        parts = name.split(".")
        if (len(parts) != 3 or parts[0] not in bearings or parts[1] not in DIRECTIONS
                or parts[2] not in ("re", "im")):
            raise InputError((where, f"{file}: column {name!r}; expected <bearing>.<x|y>.<re|im>"
                              f" with a bearing of {', '.join(bearings)}"))
        k, d = bearings.index(parts[0]), DIRECTIONS.index(parts[1])
        table[:, k, d] += values if parts[2] == "re" else 1j * values
        seen.add(tuple(parts))
    for bearing, direction, part in seen:
        if (bearing, direction, "im" if part == "re" else "re") not in seen:
            raise InputError((where, f"{file}: {bearing}.{direction} needs both .re and .im"))
    return Ntf(freq, table, tuple(bearings), str(file))


def check_ntf(path: str | Path, bearing_names: Sequence[str]) -> Ntf:
    """The gearbox's NTF, which must cover the analysis band (as a casing FRF must)."""
    from .casing import INPUT_BEARING, MIN_FRF_HZ

    keys = tuple(bearing_names)
    keys = keys if keys and keys[-1] == INPUT_BEARING else (*keys, INPUT_BEARING)
    return read_ntf(path, keys, MIN_FRF_HZ)


# --- loads of a gearbox on rigid shafts --------------------------------------------


def rigid_input_load(case: "Case", raw: "Raw", lateral_too: bool = False) -> np.ndarray:
    """The input bearings' load ``F_in`` (n, 2) [N, global x, y] of wheels on fixed shafts.

    ``lateral_too``: of every mesh the input drives (a test compares it with the
    exact ``F_in`` of :func:`rattle_sweep.casing.bearing_loads` on lateral shafts).

    Each driven wheel's torque balance (eq. 6) gives its mesh's net flank load
    ``W_d − W_c = (I φ̈ + T_petrov + T_f + T_extra + T_passed) / (r_bw cos β_b)``,
    leaves first (``T_passed`` from the meshes the wheel drives). The drag is its
    window mean (the trackers): its fluctuation is left out. With the paper's
    nearest-flank model one flank carries the load, so the force on the driven
    wheel is ``cos β_b (max(W, 0) n_d + max(−W, 0) n_c)`` (MODEL.md §6).
    """
    from .kernels import layout as L
    from .model import kinematic_ratios, loa_vectors

    gb = case.gearbox
    _, sense = kinematic_ratios(gb)
    net: dict[str, Any] = {}
    for i in reversed(range(len(gb.wheels))):  # driver-first order: children first
        wheel = gb.wheels[i]
        mesh = gb.mesh_driving(wheel.name)
        g = mesh.geometry
        tr = raw.trackers[i]
        drag = ((tr[L.TR_PETROV_SUM] + tr[L.TR_FRICTION_SUM] + tr[L.TR_EXTRA_SUM])
                / raw.n_window_steps)
        passed = sum(m.geometry.base_radius_driver * math.cos(m.geometry.base_helix_angle)
                     * net[m.name] for m in gb.meshes if m.driver == wheel.name)
        net[mesh.name] = ((wheel.inertia * raw.wheel[:, i, L.W_ACCEL] + drag + passed)
                          / (g.base_radius_driven * math.cos(g.base_helix_angle)))
    load = np.zeros((raw.wheel.shape[0], 2))
    for m in gb.meshes:
        if m.driver != "input" or (gb.shaft(gb.wheel(m.driven).shaft).lateral
                                    and not lateral_too):
            continue
        n_d, n_c = loa_vectors(gb, m, sense)
        w = net[m.name]
        cb = math.cos(m.geometry.base_helix_angle)
        load -= cb * (np.maximum(w, 0.0)[:, None] * n_d + np.maximum(-w, 0.0)[:, None] * n_c)
    return load


def assumed_casing() -> "Casing":
    """The :data:`ASSUMED_MODES` casing at the input bearings (casing.Casing, modal)."""
    from .casing import INPUT_BEARING, Casing

    modes = np.array(ASSUMED_MODES)
    return Casing("modal", (ASSUMED_SENSOR,), (INPUT_BEARING,), mode_hz=modes[:, 0],
                  damping=modes[:, 1], psi_load=modes[:, None, 2:4],
                  psi_sensor=modes[:, 4:5])


# --- one case ------------------------------------------------------------------------


@dataclass(frozen=True)
class CaseSound:
    """The pressure at the listener of one case's channels, at :data:`WAV_RATE_HZ`."""

    channels: tuple[str, ...]  # names: ``casing.<sensor>`` or ``ntf``
    pressure_pa: np.ndarray  # (n, nc) at WAV_RATE_HZ, the analysis window
    source: str  # what the channels are: casing model, assumed casing, NTF
    bandwidth_hz: float  # up to where the casing (or NTF) model covers the signal
    pa_full_scale: float  # one scale for every channel of the case


def full_scale(peak_pa: float) -> float:
    """The next 1-2-5 value [Pa] at or above ``peak_pa`` (a WAV's full scale)."""
    if not peak_pa > 0.0:
        return 1e-6
    decade = 10.0 ** math.floor(math.log10(peak_pa))
    return next(s * decade for s in (*FULL_SCALE_STEPS, 10.0) if s * decade >= peak_pa)


def to_wav_rate(signal: np.ndarray, rate_hz: float) -> np.ndarray:
    """Resample (n, nc) from ``rate_hz`` to :data:`WAV_RATE_HZ` (polyphase, exact ratio)."""
    from fractions import Fraction

    from scipy.signal import resample_poly

    ratio = Fraction(WAV_RATE_HZ / rate_hz).limit_denominator(1000)
    if ratio == 1:
        return np.asarray(signal, float)
    return resample_poly(signal, ratio.numerator, ratio.denominator, axis=0)


def case_sound(case: "Case", raw: "Raw", casing_acc: CasingOut, listener: Listener) -> CaseSound:
    """Pressure at the listener of one case over its analysis window (MODEL.md §14).

    ``casing_acc``: :func:`rattle_sweep.casing.sensor_accelerations`'s
    ``(sensors, (n, ns))`` of the whole stored record.
    """
    from .casing import INPUT_BEARING, bearing_loads

    gb = case.gearbox
    dt = raw.store_dt_s
    w0 = raw.window
    nyquist = 0.5 / dt
    sensors, acc = casing_acc
    if listener.ntf_file is not None:
        keys = (*[b.name for b in gb.bearings], INPUT_BEARING)
        ntf = check_ntf(listener.ntf_file, keys)
        loads = bearing_loads(case, raw) if gb.casing is not None or any(
            s.lateral for s in gb.shafts) else np.zeros((raw.wheel.shape[0], 2 * len(keys)))
        loads[:, -2:] += rigid_input_load(case, raw)
        p = ntf.pressure(loads[w0:], dt)[:, None]
        channels: tuple[str, ...] = ("ntf",)
        source, band = f"NTF {Path(ntf.file).name}", float(ntf.freq_hz[-1])
    else:
        if sensors:
            assert acc is not None and gb.casing is not None  # sensors come from a casing
            source, window_acc = "casing", acc[w0:]
            band = nyquist if gb.casing.kind == "modal" else float(gb.casing.frf_hz[-1])
        else:  # no casing: the input bearings' load through the assumed one
            load = rigid_input_load(case, raw)
            if any(sh.lateral for sh in gb.shafts):  # their meshes' share, exact (casing.py)
                load = load + bearing_loads(case, raw)[:, -2:]
            sensors = (ASSUMED_SENSOR,)
            window_acc = assumed_casing().response(load, dt)[w0:]
            source, band = "assumed casing (input-bearing load)", nyquist
        p = radiate(window_acc, dt, listener.radiating_area_m2, listener.distance_m)
        channels = tuple(f"casing.{s}" for s in sensors)
    p48 = to_wav_rate(p - p.mean(axis=0), 1.0 / dt)  # a static pressure is no sound
    band = min(band, nyquist, WAV_RATE_HZ / 2)
    return CaseSound(channels, p48, source, band, full_scale(float(np.abs(p48).max())))


# --- WAV files -----------------------------------------------------------------------


def wav_bytes(pressure_pa: np.ndarray, pa_full_scale: float, comment: str) -> bytes:
    """A mono 48 kHz 24-bit PCM WAV of ``pressure_pa`` (n,), with a LIST/INFO ICMT comment."""
    top = 2 ** (WAV_BITS - 1) - 1
    q = np.clip(np.round(np.asarray(pressure_pa, float) / pa_full_scale * top), -top, top)
    q = q.astype("<i4")
    data = q.view(np.uint8).reshape(-1, 4)[:, :3].tobytes()  # little-endian low 3 bytes
    text = comment.encode("ascii", "replace") + b"\0"
    if len(text) % 2:
        text += b"\0"
    info = b"INFO" + b"ICMT" + struct.pack("<I", len(text)) + text
    fmt = struct.pack("<HHIIHH", 1, 1, WAV_RATE_HZ, WAV_RATE_HZ * 3, 3, WAV_BITS)
    body = (b"WAVE" + b"fmt " + struct.pack("<I", len(fmt)) + fmt
            + b"data" + struct.pack("<I", len(data)) + data + (b"\0" if len(data) % 2 else b"")
            + b"LIST" + struct.pack("<I", len(info)) + info)
    return b"RIFF" + struct.pack("<I", len(body)) + body


def calibration_comment(pa_full_scale: float, channel: str, case_id: str) -> str:
    """The WAV's ICMT text: its calibration first, in a form :func:`read_calibration` parses."""
    return f"pa_full_scale={pa_full_scale!r}; channel={channel}; case_id={case_id}; rattle-sweep"


def read_calibration(path: str | Path) -> float:
    """Pa per full scale from a WAV written by :func:`wav_bytes` (its LIST/INFO ICMT)."""
    blob = Path(path).read_bytes()
    at = blob.find(b"ICMT")
    if at < 0:
        raise ValueError(f"{path}: no ICMT comment")
    size = struct.unpack("<I", blob[at + 4:at + 8])[0]
    text = blob[at + 8:at + 8 + size].rstrip(b"\0").decode()
    return float(text.split(";")[0].split("=")[1])


def wav_path(out_dir: str | Path, case_id: str, channel: str) -> Path:
    """Where a case's channel WAV lives: ``audio/<case_id>/<channel>.wav``."""
    return Path(out_dir) / AUDIO_FOLDER / case_id / f"{channel}.wav"


def write_wavs(out_dir: str | Path, case_id: str, sound_cols: dict[str, Any],
               pressure_pa: np.ndarray) -> dict[str, Any]:
    """Write each channel's WAV atomically; return the columns with ``wav`` and ``wav_sha256``."""
    from .storage import atomic_file

    cols = dict(sound_cols)
    paths, hashes = [], []
    from .errors import StorageError

    for c, channel in enumerate(cols["channel"]):
        scale = float(cols["pa_full_scale"][c])
        blob = wav_bytes(pressure_pa[:, c], scale, calibration_comment(scale, channel, case_id))
        path = wav_path(out_dir, case_id, channel)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_file(path, lambda tmp, b=blob: Path(tmp).write_bytes(b), durable=True)
        except OSError as err:  # like write_case: one line, every finished case kept
            raise StorageError(("out", f"cannot write {path}: "
                                f"{err.strerror or type(err).__name__}")) from None
        paths.append(str(path.relative_to(out_dir)))
        hashes.append(hashlib.sha256(blob).hexdigest())
    cols["wav"] = np.array(paths, dtype=object)
    cols["wav_sha256"] = np.array(hashes, dtype=object)
    return cols


__all__ = ["Listener", "check_listener", "sphere_transfer", "radiate", "Ntf", "read_ntf",
           "rigid_input_load", "assumed_casing", "CaseSound", "case_sound", "full_scale",
           "to_wav_rate", "wav_bytes", "read_calibration", "wav_path", "write_wavs"]


# --- the case-level hooks ----------------------------------------------------------


def case_audio(case: "Case", raw: "Raw",
               casing_acc: CasingOut) -> tuple[dict[str, Any], dict[str, Any], CaseSound]:
    """``(sound columns, case row columns, CaseSound)`` of one case (worker side).

    The ``sound`` dataset has one row per channel: its metrics
    (:data:`rattle_sweep.psychoacoustics.METRIC_COLUMNS`), its calibration and
    what it was computed from; the WAV paths and hashes join in the parent
    (:func:`with_wavs`).
    """
    from .psychoacoustics import METRIC_COLUMNS, metrics

    listener = getattr(case.gearbox, "listener", None) or Listener()
    snd = case_sound(case, raw, casing_acc, listener)
    cols = {"channel": np.array(snd.channels, dtype=object)}
    rows = [metrics(snd.pressure_pa[:, c], WAV_RATE_HZ) for c in range(len(snd.channels))]
    for key in METRIC_COLUMNS:
        cols[key] = np.array([r[key] for r in rows], float)
    nc = len(snd.channels)
    cols["p_rms_pa"] = np.sqrt(np.mean(snd.pressure_pa**2, axis=0))
    cols["pa_full_scale"] = np.full(nc, snd.pa_full_scale)
    cols["bandwidth_hz"] = np.full(nc, snd.bandwidth_hz)
    cols["radiating_area_m2"] = np.full(nc, listener.radiating_area_m2)
    cols["distance_m"] = np.full(nc, listener.distance_m)
    cols["source"] = np.array([snd.source] * nc, dtype=object)
    row = {"audio_pa_full_scale": snd.pa_full_scale, "audio_bandwidth_hz": snd.bandwidth_hz,
           "audio_source": snd.source}
    return cols, row, snd


def with_wavs(out_dir: str | Path, result: "CaseResult") -> "CaseResult":
    """The result with its WAV files written (parent side) and their paths, hashes joined."""
    from dataclasses import replace

    if result.audio is None:
        return result
    assert result.sound is not None  # computed with the audio
    cols = write_wavs(out_dir, result.case_id, result.sound, result.audio)
    return replace(result, sound=cols, audio=None)
