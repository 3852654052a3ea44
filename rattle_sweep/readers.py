"""Readers of the files users give (pvlib's ``iotools``): TOML, CSV and Parquet.

Each turns an unreadable or malformed file into an :class:`InputError` naming
the field it came from, in one line; the physics modules take the arrays and
tables these return and never open a file themselves. pandas is imported only
inside the readers that need it.
"""

import tomllib
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InputError

if TYPE_CHECKING:
    import pandas as pd

PathLike = str | Path

RECORD_COLUMNS = ("accel_rad_s2", "speed_rpm", "speed_rad_s")
MAX_RECORD_ROWS = 1_000_000


def _numeric(frame: "pd.DataFrame", names: Sequence[str], file: PathLike, field: str,
             what: str) -> list[np.ndarray]:
    """The named columns as float arrays; InputError if any is not numeric."""
    try:
        return [frame[name].to_numpy(dtype=float) for name in names]
    except (TypeError, ValueError):
        raise InputError((field, f"{file}: non-numeric {what}")) from None


def _finite(arrays: Iterable[np.ndarray], file: PathLike, field: str, what: str) -> None:
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise InputError((field, f"{file}: NaN or infinite {what}"))


MAX_TOML_DEPTH = 16  # tables and arrays within each other: ours need 4
MAX_TOML_BYTES = 16 * 2**20  # a gearbox or study file is a few kB


def read_toml(path: PathLike, field: str) -> dict[str, Any]:
    """A TOML file as a table; InputError on ``field`` if it is not valid TOML."""
    path = Path(path)
    if path.is_dir():
        raise InputError((field, f"{path} is a directory; expected a TOML file"))
    try:
        if path.stat().st_size > MAX_TOML_BYTES:
            raise InputError((field, f"{path}: {path.stat().st_size} bytes; expected a TOML "
                              f"file of at most {MAX_TOML_BYTES // 2**20} MiB"))
        table = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise InputError((field, f"{path}: not valid TOML ({str(err).splitlines()[0]})")) from None
    except RecursionError:
        raise InputError((field, f"{path}: nested deeper than {MAX_TOML_DEPTH} levels")) from None
    except OSError as err:
        raise InputError((field, f"{path}: cannot read ({err.strerror})")) from None
    if table_depth(table) > MAX_TOML_DEPTH:
        raise InputError((field, f"{path}: nested deeper than {MAX_TOML_DEPTH} levels"))
    return table


def table_depth(value: object) -> int:
    """Nesting depth of tables and lists, without recursion (a hostile file may be deep)."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            item = list(item.values())
        if isinstance(item, list):
            deepest = max(deepest, depth)
            if depth <= MAX_TOML_DEPTH:  # no need to walk further than the limit
                stack.extend((v, depth + 1) for v in item)
    return deepest


def read_record(file: PathLike,
                field: str = "excitation.file") -> tuple[np.ndarray, str, np.ndarray]:
    """Read a measured record into ``(time_s, column, values)``; InputError if unusable."""
    import pandas as pd

    path = Path(file)
    expected = "expected a CSV or Parquet file with time_s and one of " + ", ".join(RECORD_COLUMNS)
    if path.is_dir():
        raise InputError((field, f"{file} is a directory; {expected}"))
    if not path.is_file():
        raise InputError((field, f"{file}: no such file; {expected}"))
    rows = _row_count(path)
    if rows > MAX_RECORD_ROWS:
        raise InputError((field, f"{file}: {rows} rows; expected at most {MAX_RECORD_ROWS} (a "
                          "record of a few seconds at up to 100 kHz)"))
    try:
        frame = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except Exception as err:  # any parser error is the user's file, said in one line
        raise InputError((field, f"{file}: unreadable ({type(err).__name__}: "
                          f"{str(err).splitlines()[0] if str(err) else ''})")) from None
    found = [c for c in RECORD_COLUMNS if c in frame.columns]
    if "time_s" not in frame.columns or len(found) != 1:
        raise InputError((field, f"{file}: columns {list(frame.columns)}; expected time_s and "
                          "exactly one of " + ", ".join(RECORD_COLUMNS)))
    t, v = _numeric(frame, ("time_s", found[0]), file, field, "samples")
    if t.size < 16:
        raise InputError((field, f"{file}: {t.size} samples; expected at least 16"))
    _finite((t, v), file, field, "samples")
    if not np.all(np.diff(t) > 0):
        raise InputError((field, f"{file}: time_s must increase strictly"))
    return t, found[0], v


def _row_count(path: Path) -> int:
    """Rows of a record without parsing it: Parquet's footer, or a CSV's newlines."""
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        try:
            return pq.read_metadata(path).num_rows
        except Exception:  # noqa: BLE001 - the reader says what is wrong with it
            return 0
    lines = 0
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            lines += chunk.count(b"\n")
            if lines > MAX_RECORD_ROWS + 1:
                break
    return max(0, lines - 1)  # the header


def read_measured(path: PathLike) -> tuple[np.ndarray, np.ndarray]:
    """A measured spectrum CSV (``freq_hz, amplitude``): ``(freq, amp)``; InputError if bad."""
    path = Path(path)
    field = "measured"
    frame = _read_csv(path, field, "a CSV with columns freq_hz, amplitude")
    if not {"freq_hz", "amplitude"} <= set(frame.columns):
        raise InputError((field, f"{path}: columns {list(frame.columns)}; expected freq_hz, "
                          "amplitude"))
    freq, amp = _numeric(frame, ("freq_hz", "amplitude"), path, field, "values")
    if freq.size < 2:
        raise InputError((field, f"{path}: {freq.size} rows; expected at least 2"))
    _finite((freq, amp), path, field, "values")
    if np.any(freq < 0) or np.any(amp < 0):
        raise InputError((field, f"{path}: negative frequencies or amplitudes"))
    order = np.argsort(freq, kind="stable")
    return freq[order], amp[order]


def _read_csv(path: Path, field: str, expected: str) -> "pd.DataFrame":
    """A user's CSV as a frame with stripped column names; InputError in one line if not."""
    import pandas as pd

    if path.is_dir():
        raise InputError((field, f"{path} is a directory; expected {expected}"))
    if not path.is_file():
        raise InputError((field, f"{path}: no such file; expected {expected}"))
    try:
        frame = pd.read_csv(path, skipinitialspace=True)
    except Exception as err:  # any parser error is the user's file, said in one line
        first = str(err).splitlines()[0] if str(err) else ""
        raise InputError((field, f"{path}: unreadable CSV ({type(err).__name__}: "
                          f"{first})")) from None
    frame.columns = [str(c).strip() for c in frame.columns]
    return frame


MAX_FRF_BYTES = 64 * 2**20  # 65536 rows of 50 columns
MAX_FRF_POINTS = 65_536  # frequency rows: 0.5 Hz steps to 32 kHz
MAX_ACCELERANCE = 1e6  # |re|, |im| [m/s^2/N]: a gearbox casing's peaks are far below


def read_frf(path: PathLike,
             field: str = "casing.file") -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """An accelerance FRF CSV: ``(freq_hz, {column: values})``; InputError if unusable.

    ``freq_hz`` and any number of ``<sensor>.<bearing>.<x|y>.re`` / ``.im``
    columns [m/s^2/N] (checked against the gearbox by the caller). At most
    :data:`MAX_FRF_BYTES` and :data:`MAX_FRF_POINTS` rows, every value finite
    and within :data:`MAX_ACCELERANCE` (a larger one overflows the response).
    """
    path = Path(path)
    if path.is_file() and path.stat().st_size > MAX_FRF_BYTES:
        raise InputError((field, f"{path}: {path.stat().st_size} bytes; expected an FRF file "
                          f"of at most {MAX_FRF_BYTES // 2**20} MiB"))
    frame = _read_csv(path, field, "a CSV with freq_hz and <sensor>.<bearing>.<x|y>.re/.im "
                      "columns")
    if len(frame) > MAX_FRF_POINTS:
        raise InputError((field, f"{path}: {len(frame)} frequency rows; expected at most "
                          f"{MAX_FRF_POINTS}"))
    if "freq_hz" not in frame.columns or frame.shape[1] < 2:
        raise InputError((field, f"{path}: columns {list(frame.columns)}; expected freq_hz and "
                          "accelerance columns"))
    names = list(frame.columns)
    arrays = _numeric(frame, names, path, field, "values")
    _finite(arrays, path, field, "values")
    freq = arrays[0]
    if freq.size < 2 or np.any(freq < 0) or not np.all(np.diff(freq) > 0):
        raise InputError((field, f"{path}: freq_hz must be >= 0 and increase strictly (at "
                          "least 2 rows)"))
    for name, values in zip(names[1:], arrays[1:]):
        if np.any(np.abs(values) > MAX_ACCELERANCE):
            raise InputError((field, f"{path}: column {name!r} has |value| up to "
                              f"{np.max(np.abs(values)):.3g}; expected accelerances within "
                              f"+-{MAX_ACCELERANCE:g} m/s^2/N"))
    return freq, dict(zip(names[1:], arrays[1:]))
