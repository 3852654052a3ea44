"""The casing's response at the accelerometers, from the bearing loads (MODEL.md §12).

A linear system applied after the time integration (no feedback on the gears),
either modal (modes ``r``: ``f_r``, ``ζ_r``, unit modal mass, participation
``ψ_{r,k,d}`` of each bearing direction and ``ψ_{r,s}`` of each sensor)

    q̈_r + 2 ζ_r ω_r q̇_r + ω_r² q_r = Σ_{k,d} ψ_{r,k,d} F_{k,d}(t),   a_s = Σ_r ψ_{r,s} q̈_r

or a measured accelerance FRF ``A_{s,k,d}(f)`` [m/s²/N] from a CSV. Both are
applied in the frequency domain to the whole stored record (settling included):
the casing's impulse response (≈ 1/(ζ ω) ≈ 10 ms) is far shorter than the
settling time, so the circular wrap of the FFT touches only the discarded start.

The loads (:func:`bearing_loads`, from the stored shaft channels, so the kernel
records nothing more): each output-shaft bearing's ``Λ`` (eq. 15) in its shaft's
frame, and the input shaft's bearings' ``F_in = −Σ_{m driven by the input} F_m``
in the global frame. The bearing key ``input`` is the input shaft's two bearings
together: each takes ``F_in / 2`` (no positions are modelled), both with the
participation given, so ``ψ_input`` multiplies ``F_in``.

An FRF file is read, hashed and parsed once per process and its read-only table
shared by every case that names it (:func:`_read_frf_once`); a sweep's loky
workers receive a table above 1 MB as one memory map per sweep (joblib's
automatic memmapping), not a copy per case. Its memory and the accelerance at
every FFT bin count in the case's estimate (:meth:`Casing.response_bytes`).
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .gearbox.schema import CASING_FIELDS, CASING_MODE_FIELDS
from .schema import NAME_RULE, Field, check_table, check_value, plain_name
from .spectra import BAND_HZ

if TYPE_CHECKING:
    from .model import Case
    from .solve import Raw

INPUT_BEARING = "input"
DIRECTIONS = ("x", "y")
PARTICIPATION = Field(float, low=-1e3, high=1e3)
MIN_FRF_HZ = BAND_HZ  # an FRF must cover the analysis band


@dataclass(frozen=True)
class Casing:
    """A checked casing: modal or FRF. ``bearings`` order the load columns (pairs x, y)."""

    kind: str
    sensors: tuple[str, ...]
    bearings: tuple[str, ...]  # the gearbox's bearings in order, then "input"
    mode_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (nr,)
    damping: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (nr,)
    psi_load: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 2)))  # (nr, nk, 2)
    psi_sensor: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (nr, ns)
    frf_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (nf,)
    frf: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0, 2), complex))
    file: str | None = None
    sha256: str | None = None  # of the FRF file's content (the case id hashes it)

    def nbytes(self) -> int:
        """Memory of the casing's own tables (an FRF's, shared by every case of a file)."""
        return sum(a.nbytes for a in (self.mode_hz, self.damping, self.psi_load,
                                      self.psi_sensor, self.frf_hz, self.frf))

    def response_bytes(self, n_store: int) -> int:
        """Peak memory of :meth:`response` on ``n_store`` samples [bytes].

        The accelerance at every FFT bin (``A`` and its interpolation buffer,
        complex) and the spectra of the loads and the sensors.
        """
        nf = n_store // 2 + 1
        loads = 2 * len(self.bearings)
        return 16 * nf * (2 * len(self.sensors) * loads + loads + len(self.sensors))

    def accelerance(self, freq_hz: np.ndarray) -> np.ndarray:
        """``A[f, s, k, d]`` [m/s²/N] at ``freq_hz`` (nf,): sensor ``s`` per load ``(k, d)``."""
        f = np.asarray(freq_hz, float)
        if self.kind == "modal":
            w = 2.0 * math.pi * f[:, None]
            wr = 2.0 * math.pi * self.mode_hz[None, :]
            # q̈_r / Q_r = −ω² / (ω_r² − ω² + 2 i ζ_r ω_r ω), unit modal mass
            h = -w**2 / (wr**2 - w**2 + 2j * self.damping[None, :] * wr * w)  # (nf, nr)
            return np.einsum("fr,rs,rkd->fskd", h, self.psi_sensor, self.psi_load)
        grid = self.frf_hz
        table = self.frf
        if grid[0] > 0.0:  # a grounded casing has no accelerance at 0 Hz
            grid = np.concatenate([[0.0], grid])
            table = np.concatenate([np.zeros((1, *table.shape[1:]), complex), table])
        flat = table.reshape(table.shape[0], -1)
        out = np.empty((f.size, flat.shape[1]), complex)
        for c in range(flat.shape[1]):  # linear in re and im; zero above the file's range
            out[:, c] = (np.interp(f, grid, flat[:, c].real, right=0.0)
                         + 1j * np.interp(f, grid, flat[:, c].imag, right=0.0))
        return out.reshape(f.size, *table.shape[1:])

    def response(self, loads: np.ndarray, dt_s: float) -> np.ndarray:
        """Sensor accelerations (n, ns) [m/s²] from the loads (n, 2 nk) [N] sampled at ``dt_s``."""
        loads = np.asarray(loads, float)
        n = loads.shape[0]
        spec = np.fft.rfft(loads, axis=0)  # (nf, 2 nk)
        acc = self.accelerance(np.fft.rfftfreq(n, dt_s))  # (nf, ns, nk, 2)
        out = np.einsum("fsk,fk->fs", acc.reshape(acc.shape[0], acc.shape[1], -1), spec)
        return np.fft.irfft(out, n=n, axis=0)


def _participations(raw: Any, path: str, keys: Sequence[str] | None,
                    problems: list[tuple[str, str]], pair: bool) -> dict[str, Any]:
    """A ``{name: value}`` table of participations (pairs ``[x, y]`` when ``pair``)."""
    out: dict[str, Any] = {}
    if raw is None:
        return out
    if not isinstance(raw, dict):
        problems.append((path, "expected a table of participation factors"))
        return out
    for name, value in raw.items():
        where = f"{path}.{name}"
        if keys is not None and name not in keys:
            problems.append((where, f"unknown bearing; accepted: {', '.join(keys)}"))
            continue
        if keys is None and not plain_name(name):
            problems.append((where, f"bad sensor name; expected {NAME_RULE}"))
            continue
        if pair:
            if not (isinstance(value, list) and len(value) == 2):
                problems.append((where, f"got {value!r}; expected [psi_x, psi_y], each "
                                 f"{PARTICIPATION.accepted()}"))
                continue
            xy = [check_value(PARTICIPATION, v, f"{where}[{i}]", problems)
                  for i, v in enumerate(value)]
            if None not in xy:
                out[name] = xy
        else:
            v = check_value(PARTICIPATION, value, where, problems)
            if v is not None:
                out[name] = v
    return out


def check_casing_table(raw: Any, bearing_names: Sequence[str], base_dir: str | Path | None,
                       problems: list[tuple[str, str]]
                       ) -> tuple["Casing | None", dict[str, Any] | None]:
    """Check a ``[casing]`` table: ``(Casing or None, resolved table or None)``."""
    if raw is None:
        return None, None
    path = "casing"
    keys = (*bearing_names, INPUT_BEARING)
    table = dict(raw) if isinstance(raw, dict) else raw
    modes_raw = table.pop("modes", None) if isinstance(table, dict) else None
    top = check_table(table, CASING_FIELDS, path, problems)
    if top["kind"] is None:
        return None, None
    resolved = {k: v for k, v in top.items() if v is not None and k != "description"}
    if top["kind"] == "modal":
        if top["file"] is not None:
            problems.append((f"{path}.file", "only for kind = 'frf'"))
        if not isinstance(modes_raw, list) or not modes_raw:
            problems.append((f"{path}.modes", "expected at least one [[casing.modes]] entry "
                             "(freq_hz, damping_ratio, bearings, sensors)"))
            return None, None
        modes = []
        for i, m in enumerate(modes_raw):
            where = f"{path}.modes[{i}]"
            if not isinstance(m, dict):
                problems.append((where, "expected a table"))
                continue
            rest = {k: v for k, v in m.items() if k not in ("bearings", "sensors")}
            checked = check_table(rest, CASING_MODE_FIELDS, where, problems)
            loads = _participations(m.get("bearings"), f"{where}.bearings", keys, problems, True)
            sensors = _participations(m.get("sensors"), f"{where}.sensors", None, problems,
                                      False)
            if not sensors and "sensors" not in m:
                problems.append((f"{where}.sensors", "missing; expected {sensor = psi, ...}"))
            modes.append((checked, loads, sensors))
        if problems:
            return None, None
        sensor_names = tuple(dict.fromkeys(s for _, _, sens in modes for s in sens))
        psi_load = np.zeros((len(modes), len(keys), 2))
        psi_sensor = np.zeros((len(modes), len(sensor_names)))
        for r, (_, loads, sens) in enumerate(modes):
            for k, name in enumerate(keys):
                psi_load[r, k] = loads.get(name, (0.0, 0.0))
            for s, name in enumerate(sensor_names):
                psi_sensor[r, s] = sens.get(name, 0.0)
        resolved["modes"] = [{**{k: float(v) for k, v in c.items()},
                              "bearings": {k: [float(x) for x in v] for k, v in lo.items()},
                              "sensors": {k: float(v) for k, v in se.items()}}
                             for c, lo, se in modes]
        casing = Casing("modal", sensor_names, keys,
                        mode_hz=np.array([c["freq_hz"] for c, _, _ in modes], float),
                        damping=np.array([c["damping_ratio"] for c, _, _ in modes], float),
                        psi_load=psi_load, psi_sensor=psi_sensor)
        return casing, resolved
    if modes_raw is not None:
        problems.append((f"{path}.modes", "only for kind = 'modal'"))
    if top["file"] is None:
        problems.append((f"{path}.file", "required for kind = 'frf'; expected an accelerance "
                         "CSV (freq_hz, <sensor>.<bearing>.<x|y>.re/.im)"))
        return None, None
    file = Path(top["file"])
    if not file.is_absolute() and base_dir is not None:
        file = Path(base_dir) / file
    from .errors import InputError

    try:
        sha, freq, columns = _read_frf_once(file, f"{path}.file")
    except InputError as err:
        problems.extend(err.problems)
        return None, None
    if freq[-1] < MIN_FRF_HZ:
        problems.append((f"{path}.file", f"{file}: freq_hz reaches {freq[-1]:g} Hz; expected "
                         f"the FRF to cover the analysis band (>= {MIN_FRF_HZ:g} Hz)"))
        return None, None
    parsed: dict[tuple[str, ...], np.ndarray] = {}
    for name in columns:
        parts = name.split(".")
        if (len(parts) != 4 or parts[1] not in keys or parts[2] not in DIRECTIONS
                or parts[3] not in ("re", "im") or not plain_name(parts[0])):
            problems.append((f"{path}.file", f"{file}: column {name!r}; expected "
                             f"<sensor>.<bearing>.<x|y>.<re|im> with a bearing of "
                             f"{', '.join(keys)}"))
            continue
        parsed[tuple(parts)] = columns[name]
    for (sensor, bearing, d, part) in parsed:
        if (sensor, bearing, d, "im" if part == "re" else "re") not in parsed:
            problems.append((f"{path}.file",
                             f"{file}: {sensor}.{bearing}.{d} needs both .re and .im"))
            return None, None
    if problems:
        return None, None
    resolved["file"] = str(file)
    return _frf_casing(sha, keys, freq, parsed, str(file)), resolved


# One FRF table per file content and bearing set in this process: every case of a
# sweep (a sample plans thousands) shares it instead of reading and holding a copy.
_FRF_FILES: dict[tuple, tuple] = {}  # (path, size, mtime_ns) -> (sha256, freq, columns)
_FRF_TABLES: dict[tuple, "Casing"] = {}  # (sha256, bearings, columns) -> Casing
_CACHE_ENTRIES = 8


def _read_frf_once(file: str | Path,
                   field: str) -> tuple[str, np.ndarray, dict[str, np.ndarray]]:
    """``(sha256, freq, columns)`` of an FRF file, read and parsed once per process."""
    import hashlib

    from .readers import read_frf

    try:
        st = Path(file).stat()
        key = (str(Path(file).resolve()), st.st_size, st.st_mtime_ns)
    except OSError:
        key = None  # read_frf says what is wrong with it
    if key is None or key not in _FRF_FILES:
        freq, columns = read_frf(file, field)
        with open(file, "rb") as fh:
            sha = hashlib.sha256(fh.read()).hexdigest()
        if len(_FRF_FILES) >= _CACHE_ENTRIES:
            _FRF_FILES.clear()
        _FRF_FILES[key] = (sha, freq, columns)  # type: ignore[index]  # None: read_frf raised
    return _FRF_FILES[key]  # type: ignore[index]


def _frf_casing(sha: str, keys: tuple[str, ...], freq: np.ndarray,
                parsed: dict[tuple[str, ...], np.ndarray], file: str) -> "Casing":
    key = (sha, keys, tuple(parsed), file)
    if key not in _FRF_TABLES:
        sensors = tuple(dict.fromkeys(s for s, *_ in parsed))
        frf = np.zeros((freq.size, len(sensors), len(keys), 2), complex)
        for (s, k, d, part), values in parsed.items():
            idx = (slice(None), sensors.index(s), keys.index(k), DIRECTIONS.index(d))
            frf[idx] += values if part == "re" else 1j * values
        frf.setflags(write=False)  # shared by every case: nobody writes into it
        if len(_FRF_TABLES) >= _CACHE_ENTRIES:
            _FRF_TABLES.clear()
        _FRF_TABLES[key] = Casing("frf", sensors, keys, frf_hz=freq, frf=frf, file=file,
                                  sha256=sha)
    return _FRF_TABLES[key]


def bearing_loads(case: "Case", raw: "Raw") -> np.ndarray:
    """The casing's loads (n, 2 nb + 2) [N] from the stored shaft channels (block means).

    Columns: each bearing's ``Λ_k`` (x, y in its shaft's frame), then the input
    shaft's bearings' ``F_in`` (global x, y). Every bearing of a shaft sees the
    shaft's displacement (no rocking, eq. 14), so the shaft's stored bearing force
    splits in proportion to ``K_k`` (exact for equal clearances and damping
    proportional to ``K``; docs/model-notes.md). ``F_in`` from the shafts' force
    balance (eqs. 8, 9) summed over the lateral shafts: every mesh between two
    lateral shafts cancels, leaving ``Σ_{m driven by the input} F_m =
    Σ_s Rᵀ_s (M_s ü_s + Λ_s)``, exact in block means (linear).
    """
    from .kernels import layout as L

    gb = case.gearbox
    lateral = [s for s in gb.shafts if s.lateral]
    row = {s.name: j for j, s in enumerate(lateral)}
    n = raw.shaft.shape[0]
    loads = np.zeros((n, 2 * len(gb.bearings) + 2))
    k_total = {s.name: sum(b.stiffness for b in gb.bearings if b.shaft == s.name)
               for s in lateral}
    for b, bearing in enumerate(gb.bearings):
        j = row[bearing.shaft]
        share = bearing.stiffness / k_total[bearing.shaft]
        loads[:, 2 * b:2 * b + 2] = share * raw.shaft[:, 2 * j:2 * j + 2, L.S_BEARING_FORCE]
    for j, s in enumerate(lateral):
        local = (s.mass * raw.shaft[:, 2 * j:2 * j + 2, L.S_ACCEL]
                 + raw.shaft[:, 2 * j:2 * j + 2, L.S_BEARING_FORCE])
        loads[:, -2:] -= local @ s.frame  # rows of frame: the shaft's x, y in global
    return loads


def sensor_accelerations(case: "Case",
                         raw: "Raw") -> tuple[tuple[str, ...], np.ndarray | None]:
    """``(sensors, accelerations (n, ns) [m/s²])`` of a case's casing; ``((), None)`` if none."""
    casing = case.gearbox.casing
    if casing is None:
        return (), None
    acc = casing.response(bearing_loads(case, raw), raw.store_dt_s)
    if not np.all(np.isfinite(acc)):  # the case's row says so: never "ok" with NaN spectra
        raise FloatingPointError("the casing response is not finite (overflow of the loads "
                                 "times the accelerance)")
    return casing.sensors, acc
