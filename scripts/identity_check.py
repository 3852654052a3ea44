"""Behaviour identity check for refactorings: the same sweeps, bit for bit.

    python scripts/identity_check.py capture DIR   # before the refactoring
    python scripts/identity_check.py compare DIR   # after: reruns into DIR-after, compares

Runs the main job (``rattle-sweep temperature 20:80:5`` on the transaxle) and
a pair temperature sweep (20:80:5, with time series) and compares every
Parquet dataset (cases, metrics, shafts, spectra, peaks, timeseries) row by
row and bit by bit, but for ``wall_s``, the only column allowed to differ
between reruns. ``--ignore-ids`` also leaves ``case_id`` out and matches rows
by their swept values (for a change that rehashes case ids on purpose).
``--only-old`` compares only what the first capture has: channels (``channel``,
``wheel`` values) and columns new in the second are left out (for a change
that adds outputs, e.g. the casing channels, and must leave the old ones as
they were).
Exit code 0 when identical, 1 with the first differences listed.
"""

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from typer.testing import CliRunner

from rattle_sweep.cli import app

SWEEPS = {
    "transaxle-temperature": ["temperature", "20:80:5", "--gearbox", "transaxle"],
    "pair-temperature": ["temperature", "20:80:5", "--gearbox", "pair", "--timeseries"],
}
DATASETS = ("cases", "metrics", "shafts", "spectra", "peaks", "modes", "lines", "timeseries")
VOLATILE = ("wall_s",)


def capture(root):
    """Run both sweeps into ``root`` (fresh)."""
    for name, args in SWEEPS.items():
        result = CliRunner().invoke(app, [*args, "--out", str(Path(root) / name), "--fresh",
                                          "--yes"])
        if result.exit_code != 0:
            raise SystemExit(f"{name}: exit {result.exit_code}\n{result.output}")


def _read(directory, dataset, ignore_ids):
    path = Path(directory) / dataset
    if not path.exists() or not list(path.glob("*.parquet")):
        return None
    frame = pd.read_parquet(path)
    frame = frame.drop(columns=[c for c in VOLATILE if c in frame.columns])
    if ignore_ids:
        cases = pd.read_parquet(Path(directory) / "cases")
        keys = cases.set_index("case_id")["temperature_c"]
        if "case_id" in frame.columns:
            frame = frame.assign(temperature_c=frame.case_id.map(keys)).drop(columns="case_id")
    sort = [c for c in ("case_id", "temperature_c", "wheel", "channel", "shaft", "direction",
                        "rank", "mode", "kind", "label", "freq_hz", "time_s") if c in frame.columns]
    return frame.sort_values(sort, kind="stable").reset_index(drop=True)


def _old_only(a, b):
    """``b`` restricted to the columns and the channel/wheel values ``a`` has."""
    b = b[[c for c in b.columns if c in a.columns]]
    for key in ("channel", "wheel"):
        if key in a.columns:
            b = b[b[key].isin(set(a[key]))]
    return b.reset_index(drop=True)


def compare(before, after, ignore_ids=False, only_old=False):
    """List the differences between two captures (empty when bit-identical)."""
    problems = []
    for name in SWEEPS:
        for dataset in DATASETS:
            a = _read(Path(before) / name, dataset, ignore_ids)
            b = _read(Path(after) / name, dataset, ignore_ids)
            where = f"{name}/{dataset}"
            if a is None or b is None:
                if (a is None) != (b is None):
                    problems.append(f"{where}: present in only one capture")
                continue
            if only_old:
                b = _old_only(a, b)
            if list(a.columns) != list(b.columns):
                problems.append(f"{where}: columns {list(a.columns)} != {list(b.columns)}")
                continue
            if len(a) != len(b):
                problems.append(f"{where}: {len(a)} rows != {len(b)} rows")
                continue
            for col in a.columns:
                x, y = a[col].to_numpy(), b[col].to_numpy()
                if x.dtype.kind == "f":
                    same = np.array_equal(x.view(np.uint64), y.view(np.uint64))
                else:
                    same = bool((x == y).all())
                if not same:
                    problems.append(f"{where}: column {col} differs")
            print(f"{where}: {len(a)} rows compared", flush=True)
    return problems


def main():
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("capture", "compare"))
    parser.add_argument("directory", type=Path)
    parser.add_argument("--ignore-ids", action="store_true")
    parser.add_argument("--only-old", action="store_true")
    args = parser.parse_args()
    if args.action == "capture":
        capture(args.directory)
        return 0
    after = args.directory.with_name(args.directory.name + "-after")
    capture(after)
    problems = compare(args.directory, after, args.ignore_ids, args.only_old)
    for p in problems:
        print("DIFFERS:", p)
    print("identical" if not problems else f"{len(problems)} differences")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
