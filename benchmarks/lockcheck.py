"""The bench's figures belong to the locked versions: compare what is installed with the lock.

``requirements.lock`` (``make lock``) pins every dependency, extras included; ``make``
installs with it as constraints. A figure measured with other versions (a hand-upgraded
numba, a stale venv) is not the benchmark of this tree, so ``run.py`` refuses to write
its tables then. A locked package that is not installed (an optional peer whose install
failed) is no mismatch: the bench reports that peer as missing.
"""

import importlib.metadata as metadata
import re
import sys
from pathlib import Path

from packaging.markers import Marker

LOCK = Path(__file__).resolve().parent.parent / "requirements.lock"
_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;]+)\s*(?:;\s*(.+))?$")


def locked(path=LOCK):
    """``{normalised name: version}`` of every pin in the lock file that applies here.

    The lock is universal: a package may be pinned twice under exclusive environment
    markers (``pyuff==2.5.8 ; python_full_version < '3.13'``); only the pin whose
    marker holds for this interpreter counts.
    """
    pins = {}
    for line in Path(path).read_text().splitlines():
        m = _PIN.match(line.strip())
        if m and (m.group(3) is None or Marker(m.group(3)).evaluate()):
            pins[_normal(m.group(1))] = m.group(2)
    return pins


def _normal(name):
    return re.sub(r"[-_.]+", "-", name).lower()


def mismatches(path=LOCK):
    """``"name: installed X, locked Y"`` for every installed package the lock pins otherwise."""
    out = []
    for name, version in sorted(locked(path).items()):
        try:
            installed = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
        if installed != version:
            out.append(f"{name}: installed {installed}, locked {version}")
    return out


def versions(names=("numpy", "numba", "llvmlite", "scipy", "pandas", "pyarrow", "joblib")):
    """``{name: installed version}`` of the libraries a figure depends on."""
    found = {}
    for name in names:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def refuse_unlocked(path=LOCK):
    """Exit (code 2) when the installed versions are not the lock's: no table is written."""
    wrong = mismatches(path)
    if wrong:
        print("benchmarks: installed versions differ from requirements.lock, so no table "
              "is written (run `make` to install the locked versions, or `make lock` "
              "after changing the dependencies):\n  " + "\n  ".join(wrong), file=sys.stderr)
        sys.exit(2)
