"""Parquet storage: one file per case in each dataset, written atomically; ``load()``.

Layout of a result directory::

    cases/<case_id>.parquet      written last: a case is complete when it exists
    metrics/<case_id>.parquet    one row per loose wheel
    shafts/<case_id>.parquet     one row per lateral shaft direction
    spectra/<case_id>.parquet    case_id, channel, freq_hz, amplitude, unit
    peaks/<case_id>.parquet      strongest peaks of each wheel spectrum, labelled by source
    modes/<case_id>.parquet      the linearised modes (undamped, damped, damping, body)
    lines/<case_id>.parquet      each wheel's expected lines: meshes, crank, orders
    timeseries/<case_id>.parquet on request
    sound/<case_id>.parquet      with --audio: one row per listener channel (sound.py)
    audio/<case_id>/<channel>.wav  with --audio: calibrated 48 kHz 24-bit WAV files
    sweep.toml                   the resolved sweep definition and its case ids
    .lock                        while a sweep runs: its pid, under an advisory lock

Every file's schema metadata holds the case's full resolved parameters and the
code version.
"""

import json
import os
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from . import __version__
from .errors import InputError, StorageError
from .model import MODEL_VERSION
from .status import ANALYSED
from .tempfiles import temp_beside

if TYPE_CHECKING:
    import pandas as pd

    from .compute import CaseResult

PathLike = str | os.PathLike[str]
Filters = Sequence[tuple[str, str, Any]]  # pyarrow's (column, op, value) triples

try:
    import fcntl
except ImportError:  # not POSIX: sweeps run without the directory lock
    fcntl = None  # type: ignore[assignment]

# cases/ is written last; a case is finished only with all its result datasets.
RESULT_DATASETS = ("metrics", "shafts", "spectra", "peaks", "modes", "lines")
DATASETS = (*RESULT_DATASETS, "timeseries", "sound")  # the last two on request
# The design studies' tables: dataset name -> (folder, file pattern). A sample's three
# tables are one file each; the onsets are one file per search (same columns).
SUMMARIES = {"sample": ("sample", "cases.parquet"),
             "sample_probability": ("sample", "rattle_probability.parquet"),
             "sample_influence": ("sample", "influence.parquet"),
             "onsets": ("onsets", "*.parquet")}
META_KEY = b"rattle_sweep"
LOCK_NAME = ".lock"


def _table(columns: dict[str, Any], case_id: str, parameters: dict[str, Any]) -> pa.Table:
    n = len(next(iter(columns.values()))) if columns else 0
    data = {"case_id": pa.array([case_id] * n, pa.string())}
    for key, values in columns.items():
        if key == "case_id":
            continue
        arr = np.asarray(values)
        if arr.dtype == object or arr.dtype.kind in "US":
            data[key] = pa.array(arr.tolist(), pa.string() if not arr.size else None)
        else:
            data[key] = pa.array(arr)
    meta = {META_KEY: json.dumps({"version": __version__, "model_version": MODEL_VERSION,
                                  "parameters": parameters}, sort_keys=True).encode()}
    return pa.table(data).replace_schema_metadata(meta)


def _public(path: PathLike) -> None:
    """Give a temp file the mode a plain ``open()`` would (it is made 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def atomic_file(path: PathLike, write: Callable[..., object], durable: bool = False) -> Path:
    """Create ``path`` whole or not at all: the one atomic writer of the package.

    ``write(tmp)`` fills a hidden temp file beside ``path`` (``.<stem>.<random>.tmp``),
    which then replaces ``path``; on any error or interrupt the temp file is
    removed (:func:`rattle_sweep.tempfiles.temp_beside`). ``durable`` fsyncs the
    data before the name points at it (result files).
    """
    path = Path(path)
    with temp_beside(path) as tmp:
        write(tmp)
        _public(tmp)
        if durable:
            _fsync(tmp)
        os.replace(tmp, path)
    return path


def atomic_write(table: pa.Table, path: PathLike) -> Path:
    """Write a Parquet ``table`` to ``path`` atomically and durably."""
    return atomic_file(path, lambda tmp: pq.write_table(table, tmp), durable=True)


def _fsync(path: PathLike) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_text(text: str, path: PathLike) -> Path:
    """Write a text file atomically."""
    return atomic_file(path, lambda tmp: Path(tmp).write_text(text))


def _no_file_on_path(out_dir: PathLike) -> Path:
    """``Path(out_dir)``; InputError if it or one of its parents is a file."""
    out = Path(out_dir)
    for parent in [out, *out.parents]:
        if parent.exists() and not parent.is_dir():
            raise InputError(("out", f"{parent} is a file; expected a directory for results"))
    return out


def check_out_dir(out_dir: PathLike) -> Path:
    """InputError unless results could be written into ``out_dir``; creates nothing.

    No component of the path may be a file, its nearest existing folder must be
    writable, and no sweep may hold it now (:func:`check_unlocked`).
    """
    out = _no_file_on_path(out_dir)
    existing = next(p for p in [out, *out.parents] if p.exists())
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(("out", f"cannot write into {existing}: permission denied"))
    check_unlocked(out)
    return out


def check_folder(path: PathLike, what: str) -> Path:
    """InputError if ``path`` (a folder results go into) exists as something else."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(("out", f"{path} is a file; expected a folder for the {what} "
                          "(move or remove the file)"))
    return path


def prepare_dir(out_dir: PathLike) -> Path:
    """Create the dataset folders; a clear error if a path component is a file."""
    out = _no_file_on_path(out_dir)
    try:
        for name in ("cases", *RESULT_DATASETS):  # timeseries/ when it gets a file
            (out / name).mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(("out", f"cannot create {out}: {err.strerror}")) from None
    return out


def _in_use(out_dir: PathLike, fd: int) -> InputError:
    owner = os.read(fd, 32).decode(errors="replace").strip()
    return InputError(("out", f"{out_dir} is in use by another sweep (pid {owner or 'unknown'}); "
                       "wait for it or choose another --out"))


@contextmanager
def locked(out_dir: PathLike) -> Iterator[Path]:
    """Hold ``out_dir/.lock`` (an exclusive ``flock``) for one sweep; InputError if taken.

    The lock file holds the owner's pid and is removed on release. The kernel
    drops the lock when its process dies, however it dies, so a stale file left
    by a killed sweep never blocks the next one.
    """
    path = Path(out_dir) / LOCK_NAME
    fd = None
    while fcntl is not None:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as err:
            raise InputError(("out", f"cannot create {path}: {err.strerror}")) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            in_use = _in_use(out_dir, fd)
            os.close(fd)
            raise in_use from None
        except OSError:  # a filesystem without locks (ENOLCK): advisory, so run unlocked
            os.close(fd)
            fd = None
            break
        try:  # the previous owner may have removed the file between our open and flock
            if os.stat(path).st_ino == os.fstat(fd).st_ino:
                break
        except FileNotFoundError:
            pass
        os.close(fd)
        fd = None
    if fd is None:  # no locking here (not POSIX, or not this filesystem)
        yield path
        return
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield path
    finally:
        path.unlink(missing_ok=True)  # before the unlock: a waiter then re-opens a new file
        os.close(fd)


def check_unlocked(out_dir: PathLike) -> None:
    """Raise the InputError of :func:`locked` if a sweep holds ``out_dir`` now.

    Creates nothing: an early, friendly check; :func:`locked` still decides.
    """
    if fcntl is None:
        return
    try:
        fd = os.open(Path(out_dir) / LOCK_NAME, os.O_RDONLY)
    except OSError:  # no lock file (or no such directory: prepare_dir says so)
        return
    try:  # held for an instant: a sweep starting in that instant is refused (and may retry)
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        fcntl.flock(fd, fcntl.LOCK_UN)
    except BlockingIOError:
        raise _in_use(out_dir, fd) from None
    except OSError:
        pass
    finally:
        os.close(fd)


def write_case(out_dir: PathLike, result: "CaseResult", parameters: dict[str, Any]) -> None:
    """Write one computed case (a :class:`rattle_sweep.compute.CaseResult`)."""
    out = Path(out_dir)
    case_id = result.case_id
    target = out
    try:
        for name in DATASETS:
            cols = result.dataset(name)
            target = out / name / f"{case_id}.parquet"
            if cols is not None:
                target.parent.mkdir(exist_ok=True)  # timeseries/ only once it has a file
                atomic_write(_table(cols, case_id, parameters), target)
            else:  # a rerun that now fails (or runs without time series) leaves nothing stale
                target.unlink(missing_ok=True)
        row = {k: [v] for k, v in result.case.items()}
        target = out / "cases" / f"{case_id}.parquet"
        atomic_write(_table(row, case_id, parameters), target)
        _fsync(out / "cases")  # the directory entry too: the case row survives a crash
    except OSError as err:
        raise StorageError(("out", f"cannot write {target}: "
                            f"{err.strerror or type(err).__name__}")) from None


def finished_cases(out_dir: PathLike, timeseries: bool = False,
                   audio: bool = False) -> dict[str, str]:
    """``{case_id: status}`` of every complete case.

    Complete: its ``cases/`` file parses and, for a case that produced results,
    every result dataset's file (and the time series, when asked) exists and its
    footer parses. Anything less is recomputed.
    """
    out = Path(out_dir)
    folder = out / "cases"
    done: dict[str, str] = {}
    if not folder.is_dir():
        return done
    needs = (RESULT_DATASETS + (("timeseries",) if timeseries else ())
             + (("sound",) if audio else ()))
    for path in folder.glob("*.parquet"):
        try:
            status = pq.read_table(path, columns=["status"]).column("status")[0].as_py()
            if status in ANALYSED:
                for name in needs:
                    pq.read_schema(out / name / path.name)
        except (OSError, pa.ArrowException, IndexError):
            continue  # not a complete case: it is recomputed
        done[path.stem] = status
    return done


class CorruptFileWarning(UserWarning):
    """A result file that does not parse was left out of what :func:`load` returns."""


def _dataset_frame(folder: PathLike, columns: Sequence[str] | None = None,
                   filters: Filters | None = None, case_ids: Iterable[str] | None = None,
                   pattern: str = "*.parquet") -> "pd.DataFrame | None":
    import pyarrow.compute as pc

    files = sorted(str(p) for p in Path(folder).glob(pattern) if p.is_file())
    if not files:
        return None
    expr = pq.filters_to_expression(filters) if filters else None
    if case_ids is not None:  # a typed array: an empty list must still be strings
        match = pc.field("case_id").isin(pa.array(case_ids, pa.string()))
        expr = match if expr is None else expr & match
    try:
        return _read(files, columns, expr)
    except (OSError, pa.ArrowException):  # a corrupt file: find it, say so, read the rest
        good = []
        for name in files:
            try:
                pq.read_metadata(name)
                good.append(name)
            except (OSError, pa.ArrowException):
                warnings.warn(f"{name} is not a readable Parquet file and was left out; "
                              "delete it (a sweep rerun recomputes its case)",
                              CorruptFileWarning, stacklevel=3)
        return _read(good, columns, expr) if good else None


def _read(files: list[str], columns: Sequence[str] | None, expr: Any) -> "pd.DataFrame":
    import pyarrow.dataset as ds

    schema = None
    if Path(files[0]).parent.name == "cases":  # a sweep by gearbox path has its path columns
        schemas = [pq.read_schema(f) for f in files]
        if any(s.names != schemas[0].names for s in schemas):  # else as before: the first's
            schema = pa.unify_schemas(schemas, promote_options="permissive")
    dataset = ds.dataset(files, format="parquet", schema=schema)
    names = None
    if columns is not None:
        names = [c for c in dict.fromkeys(["case_id", *columns]) if c in dataset.schema.names]
    return dataset.to_table(columns=names, filter=expr).to_pandas()


def _columns_of(folder: PathLike) -> set[str]:
    """Column names of a dataset folder (its first file's schema), or an empty set."""
    first = next(iter(sorted(Path(folder).glob("*.parquet"))), None)
    if first is None:
        return set()
    try:
        return set(pq.read_schema(first).names)
    except (OSError, pa.ArrowException):
        return set()


def load(out_dir: PathLike, dataset: str = "metrics", columns: Sequence[str] | None = None,
         filters: Filters | None = None) -> "pd.DataFrame":
    """Read a result dataset as a DataFrame, joined to its ``cases`` rows.

    Parameters
    ----------
    out_dir : path
    dataset : {"metrics", "shafts", "spectra", "peaks", "modes", "lines", "timeseries", "cases",
               "sample", "sample_probability", "sample_influence", "onsets"}
        The last four are the design studies' tables (no join to ``cases``): a
        sample's cases (one row per case), its P(RR max > 1) per wheel, its
        parameter influence, and every onset search's rows.
    columns : list of str, optional
        Columns to read (of the dataset or of ``cases``); ``case_id`` always.
    filters : list of tuples, optional
        pyarrow filters (``[("temperature_c", ">=", 40)]``) on the dataset's or on
        the cases' columns; only matching rows are read.

    Raises InputError for an unknown dataset or column, a directory without
    finished cases, or one without the design study's table asked for; a
    corrupt file is left out with a :class:`CorruptFileWarning` naming it (its
    case is unfinished: a rerun of the sweep recomputes it).
    """
    import pandas as pd

    if dataset not in ("cases", *DATASETS, *SUMMARIES):
        raise InputError(("dataset", f"{dataset!r} is not a dataset; accepted: "
                          + ", ".join(("cases", *DATASETS, *SUMMARIES))))
    out = Path(out_dir)
    if dataset in SUMMARIES:  # tables over many cases: nothing to join
        folder, pattern = SUMMARIES[dataset]
        frame = _dataset_frame(out / folder, columns=columns, filters=filters, pattern=pattern)
        if frame is None:
            verb = "sample" if folder == "sample" else "onset"
            raise InputError(("dir", f"{out} holds no {dataset} table ({folder}/{pattern}); "
                              f"rattle-sweep {verb} writes it"))
        return frame
    cases = _dataset_frame(out / "cases")
    if cases is None:
        raise InputError(("dir", f"{out} holds no finished case (no cases/*.parquet)"))
    known = set(cases.columns) | (_columns_of(out / dataset) if dataset != "cases" else set())
    asked = list(columns or []) + [f[0] for f in filters or []]
    unknown = [c for c in dict.fromkeys(asked) if c not in known]
    if unknown and (dataset == "cases" or known - set(cases.columns)):
        raise InputError(("columns", f"{', '.join(map(repr, unknown))} not in {dataset} or "
                          f"cases; accepted: {', '.join(sorted(known))}"))
    if filters:
        case_cols = set(cases.columns)
        case_filters = [f for f in filters if f[0] in case_cols and f[0] != "case_id"]
        other = [f for f in filters if f not in case_filters]
    else:
        case_filters, other = [], []
    if case_filters:
        filtered = _dataset_frame(out / "cases", filters=case_filters)
        assert filtered is not None  # the same files as above
        cases = filtered
    if dataset == "cases":
        return cases if columns is None else cases[[c for c in ["case_id", *columns]
                                                    if c in cases.columns]]
    ids = cases["case_id"].tolist()
    data = _dataset_frame(out / dataset, columns=columns, filters=other or None,
                          case_ids=ids if case_filters else None)
    if data is None:
        return pd.DataFrame()
    keep = cases
    if columns is not None:
        keep = cases[[c for c in dict.fromkeys(["case_id", *columns]) if c in cases.columns]]
    return keep.merge(data, on="case_id", how="inner", suffixes=("", "_data"))


def read_metadata(path: PathLike) -> dict[str, Any]:
    """The parameters and versions stored in a result file's schema metadata."""
    meta = pq.read_schema(path).metadata or {}
    return json.loads(meta[META_KEY])
