"""Readers of the files users give (pvlib's ``iotools``): TOML, CSV and Parquet.

Each turns an unreadable or malformed file into an :class:`InputError` naming
the field it came from, in one line; the physics modules take the arrays and
tables these return and never open a file themselves. pandas is imported only
inside the readers that need it.
"""

import tomllib
from pathlib import Path

import numpy as np

from .errors import InputError

RECORD_COLUMNS = ("accel_rad_s2", "speed_rpm", "speed_rad_s")


def _numeric(frame, names, file, field, what):
    """The named columns as float arrays; InputError if any is not numeric."""
    try:
        return [frame[name].to_numpy(dtype=float) for name in names]
    except (TypeError, ValueError):
        raise InputError((field, f"{file}: non-numeric {what}")) from None


def _finite(arrays, file, field, what):
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise InputError((field, f"{file}: NaN or infinite {what}"))


def read_toml(path, field):
    """A TOML file as a table; InputError on ``field`` if it is not valid TOML."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise InputError((field, f"{path}: not valid TOML ({err})")) from None


def read_record(file, field="excitation.file"):
    """Read a measured record into ``(time_s, column, values)``; InputError if unusable."""
    import pandas as pd

    path = Path(file)
    if not path.is_file():
        raise InputError((field, f"{file}: no such file; expected a CSV or Parquet file with "
                          "time_s and one of " + ", ".join(RECORD_COLUMNS)))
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


def read_measured(path):
    """A measured spectrum CSV (``freq_hz, amplitude``): ``(freq, amp)``; InputError if bad."""
    import pandas as pd

    path = Path(path)
    field = "measured"
    if not path.is_file():
        raise InputError((field, f"{path}: no such file; expected a CSV with columns "
                          "freq_hz, amplitude"))
    try:
        frame = pd.read_csv(path, skipinitialspace=True)
    except Exception as err:  # any parser error is the user's file, said in one line
        first = str(err).splitlines()[0] if str(err) else ""
        raise InputError((field, f"{path}: unreadable CSV ({type(err).__name__}: "
                          f"{first})")) from None
    frame.columns = [str(c).strip() for c in frame.columns]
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


def read_frf(path, field="casing.file"):
    """An accelerance FRF CSV: ``(freq_hz, {column: values})``; InputError if unusable.

    ``freq_hz`` and any number of ``<sensor>.<bearing>.<x|y>.re`` / ``.im``
    columns [m/s^2/N] (checked against the gearbox by the caller).
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise InputError((field, f"{path}: no such file; expected a CSV with freq_hz and "
                          "<sensor>.<bearing>.<x|y>.re/.im columns"))
    try:
        frame = pd.read_csv(path, skipinitialspace=True)
    except Exception as err:  # any parser error is the user's file, said in one line
        first = str(err).splitlines()[0] if str(err) else ""
        raise InputError((field, f"{path}: unreadable CSV ({type(err).__name__}: "
                          f"{first})")) from None
    frame.columns = [str(c).strip() for c in frame.columns]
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
    return freq, dict(zip(names[1:], arrays[1:]))
