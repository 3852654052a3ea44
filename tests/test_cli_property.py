"""Issue 23: the whole CLI under generated arguments (hypothesis).

Every verb (but ``validate``, whose runs are the paper's studies) gets generated
arguments: ranges, numbers at the edges of float64, duplicates, unicode, paths
that exist as files or folders, empty files, a finished result folder. Each
example runs in-process in a fresh working folder under a time limit and must
end in exit code 0, 1, 2, 130 or 143: never a traceback, never a warning, never
over the limit. Any real run is capped (``--max-steps``, ``--jobs 1``, a fixed
``--out`` by default inside the working folder), so most examples end at
validation.

The default suite runs :data:`EXAMPLES` examples (about 30 s on a loaded machine);
``make fuzz`` runs ``RATTLE_FUZZ_EXAMPLES`` (2000). Failing examples are kept
in hypothesis' database (``.hypothesis/``, git-ignored) and, once fixed, as
``@example`` regression cases below.
"""

import os
import shutil
import signal
import tempfile
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.database import DirectoryBasedExampleDatabase
from shared import invoke

from rattle_sweep.gearbox import builtin_text

EXAMPLES = int(os.environ.get("RATTLE_FUZZ_EXAMPLES", "40"))
LIMIT_S = float(os.environ.get("RATTLE_FUZZ_LIMIT_S", "60"))  # per example, loaded machine
DATABASE = Path(__file__).resolve().parent.parent / ".hypothesis" / "cli"
ALLOWED = {0, 1, 2, 130, 143}
CAP = ["--max-steps", "4e4", "--jobs", "1"]  # last: it wins over a generated one
CAPPED = {"run", "temperature", "clearance", "backlash", "speed", "grid", "study", "sample",
          "onset"}

# --------------------------------------------------------------------- the grammar
EDGE_NUMBERS = ["0", "-0", "1", "-1", "20", "80", "39.4", "0.5", "1e308", "-1e308",
                "1.7976931348623157e308", "5e-324", "-5e-324", "2.2250738585072014e-308",
                "1e-300", "1e400", "nan", "NaN", "inf", "-inf", "+inf", "1e9", "1e20",
                "9007199254740993", "0x10", "1_000", "２０", "٢٠", "", " ", "1e", ".", "-",
                "20 ", "3.0e+01"]
numbers = st.one_of(st.sampled_from(EDGE_NUMBERS),
                    st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.integers(-10**20, 10**20).map(str))
ranges = st.one_of(
    numbers,
    st.builds(lambda a, b, c: f"{a}:{b}:{c}", numbers, numbers, numbers),
    st.builds(lambda a, b: f"{a}:{b}", numbers, numbers),
    st.lists(numbers, min_size=1, max_size=4).map(",".join),
    st.sampled_from(["20:80:5", "20,20,20", "20,", ",20", "20::5", "1:2:3:4", "-30:-20:5",
                     "20:20:1", "0:1e308:1e307", "0:1:1e-300", ":", ","]),
)
AXES = ["temperature", "clearance", "backlash", "speed", "viscosity", "temperature_c",
        "journal_clearance_um", "meshes.5th.backlash_um", "meshes.*.backlash_um",
        "journals.*.clearance_um", "journals.W5.clearance_um", "journals.W?.clearance_um",
        "excitation.scale", "excitation.idle_rpm", "bodies.W5.inertia_kg_m2",
        "meshes.5th.teeth_driver", "meshes.5th.driver", "model.roughness_um",
        "lubricant.viscosity_pa_s", "casing.kind", "x", "", ".", "a..b", "é.ü.ö",
        "journals.[.clearance_um", "meshes.9th.backlash_um", "excitation.orders"]
axes = st.sampled_from(AXES)
PATHS = ["gb.toml", "empty.toml", "file.txt", "dir", "missing.toml", "ünï.toml", "done",
         "done/cases", "done/sweep.toml", "binary.toml", "out_file", "/dev/null", "",
         "dir/../gb.toml", "a" * 300]
paths = st.sampled_from(PATHS)
GEARBOXES = ["pair", "pair", "transaxle", "nope", "gb.toml", "empty.toml", "dir", "file.txt",
             "ünï.toml", "binary.toml", "/dev/null", ""]
gearboxes = st.sampled_from(GEARBOXES)
words = st.one_of(st.sampled_from(["all", "W5", "W5,W5", "W1,WR", ",", "", "5th", "S2",
                                   "sobol", "lhs", "random", "halton"]),
                  st.text(max_size=8))
dists = st.sampled_from(["uniform", "normal", "lognormal", ""])
params = st.builds(lambda a, d, x, y: f"{a}~{d}({x},{y})", axes, dists, numbers, numbers)
assignments = st.builds(lambda a, v: f"{a}={v}", axes, ranges)
ints = st.one_of(st.sampled_from(["0", "1", "2", "-1", "1000", "100001", "99999999999999999999",
                                  "2.5", "", "x"]), st.integers(-5, 5).map(str))


def option(name, values):
    return st.tuples(st.just(name), values).map(list)


TINY = ["--dt-us", "20", "--duration-s", "0.05"]  # a real run that costs ~0.1 s
VALUES = {  # option name -> its values (by name first, then by the option's type)
    "--gearbox": gearboxes, "--param": params, "--set": assignments, "--method": words,
    "--wheel": words, "--cases": words, "--channel": words, "--map": words,
    "--journal": words, "--mesh": words, "--scheduler": st.sampled_from(
        ["nonsense", "", "tcp://"]),
}
# Verbs' positional arguments, by the metavar the CLI gives them.
POSITIONAL = {"RANGE": ranges, "AXIS=RANGE...": assignments, "N": ints, "DIR": paths,
              "LOW:HIGH": ranges, "axis": axes, "file": st.one_of(
                  gearboxes, paths, st.sampled_from(["fig10", "design-sample", "nope"])),
              "name": gearboxes}
SKIP = {"validate", "--dask-local", "--debug", "--help"}  # the paper's studies; a cluster
# per example; tracebacks on purpose


def _verbs():
    """``{verb: (positional strategies, [(option, strategy or None for a flag)])}``.

    Read from the CLI itself, so an option added later is generated too.
    """
    import inspect
    from pathlib import PurePath

    import typer

    from rattle_sweep.cli import app

    root = typer.main.get_command(app)
    found = {}
    by_type = {float: numbers, int: ints, str: words}

    def walk(group, prefix):
        for name, cmd in group.commands.items():
            if hasattr(cmd, "commands"):
                walk(cmd, prefix + [name])
                continue
            if name in SKIP:
                continue
            hints = inspect.signature(cmd.callback).parameters
            positional, options = [], []
            for param in cmd.params:
                flag = next((o for o in param.opts if o.startswith("--")), None)
                if flag is None:  # an argument
                    key = (param.metavar or param.name).strip("{}")
                    positional.append((POSITIONAL.get(key, ranges), param.nargs == -1))
                elif flag not in SKIP:
                    kind = hints[param.name].annotation
                    kind = getattr(kind, "__origin__", kind)  # list[str] -> list
                    if param.is_flag:
                        options.append((flag, None))
                    elif flag in VALUES:
                        options.append((flag, VALUES[flag]))
                    elif isinstance(kind, type) and issubclass(kind, PurePath):
                        options.append((flag, paths))
                    else:
                        options.append((flag, by_type.get(kind, words)))
            found[" ".join(prefix + [name])] = (positional, options)

    walk(root, [])
    return found


VERBS = _verbs()


@st.composite
def command_lines(draw):
    verb = draw(st.sampled_from(sorted(VERBS)))
    positional, options = VERBS[verb]
    args = verb.split()
    for strategy, many in positional:
        args += draw(st.lists(strategy, min_size=0, max_size=3)) if many else [draw(strategy)]
    for flag, strategy in draw(st.lists(st.sampled_from(options), max_size=5)
                               if options else st.just([])):
        args += [flag] if strategy is None else [flag, draw(strategy)]
    if verb in CAPPED:
        if draw(st.booleans()):
            args += ["--gearbox", "pair", *TINY]
        args += CAP
    return args


# ------------------------------------------------------------------- the workplace
def _done_folder(root):
    """One finished pair case (a tiny window), made once and copied into every example."""
    out = root / "done"
    result = invoke("temperature", "20", "--gearbox", "pair", "--duration-s", "0.05",
                    "--dt-us", "20", "--jobs", "1", "--out", out)
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli-fuzz")
    _done_folder(root)
    (root / "gb.toml").write_text(builtin_text("pair"))
    (root / "ünï.toml").write_text(builtin_text("pair"))
    (root / "empty.toml").write_text("")
    (root / "file.txt").write_text("not toml [[[")
    (root / "binary.toml").write_bytes(b"\x80\x04\x95\x00\xff")
    (root / "out_file").write_text("")
    (root / "dir").mkdir()
    return root


class OverLimit(BaseException):
    """The example ran past its time limit (raised by SIGALRM inside the CLI)."""


def _alarm(signum, frame):
    raise OverLimit()


def run_in(template, args):
    """Run ``args`` in a fresh copy of the workplace; ``(result, seconds)``."""
    with tempfile.TemporaryDirectory() as work:
        shutil.copytree(template, work, dirs_exist_ok=True)
        cwd = os.getcwd()
        os.chdir(work)
        previous = signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, LIMIT_S)
        start = time.perf_counter()
        try:
            result = invoke(*args)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
            os.chdir(cwd)
        return result, time.perf_counter() - start


def check(result, args, seconds):
    said = f"rattle-sweep {' '.join(map(repr, args))}\n{result.output[-3000:]}"
    assert not isinstance(result.exception, OverLimit), f"over {LIMIT_S:g} s: {said}"
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"{type(result.exception).__name__}: {result.exception}\n{said}")
    assert result.exit_code in ALLOWED, f"exit {result.exit_code}: {said}"
    assert "Traceback" not in result.output, said
    if result.exit_code == 2:  # bad input: one line per problem, or click's usage error
        lines = result.stderr.strip().splitlines()
        assert lines and (all(line.startswith("error: ") for line in lines)
                          or "Usage:" in result.stderr), said


# Regression cases: what the property test found (each failed before its fix).
REGRESSIONS = [
    ["report", "a" * 300],  # OSError: File name too long (pathlib's exists() raises it)
    ["temperature", "20", "--gearbox", "pair", "--out", "a" * 300, *CAP],
    ["report", "done", "--markdown", "dir"],  # IsADirectoryError
    ["report", "done", "--plots", "--fmax-hz", "1e308"],  # overflow warning in the figures
    ["sample", "1", "--param", "excitation.scale~uniform(0,5e-324)", "--gearbox", "pair",
     *CAP],  # overflow warning in the truncated CDF
    ["onset", "excitation.scale", "-1e308:1e308", "--gearbox", "pair", *CAP],  # width inf
    ["backlash", "-1.0:0:5e-324", *CAP],  # OverflowError: (stop - start) / step is inf
    ["temperature", "-1e308:1e308:1", *CAP],
    ["modes", "--temperature-c", "0", "--backlash-um", "1"],  # LinAlgError: SVD did not converge
    ["grid", "journals.*.clearance_um=10:60:50", "journals.W5.clearance_um=20:30:10",
     "--gearbox", "pair", *CAP],
    ["onset", "temperature", "20:80", "--wheel", "W5,W5", "--gearbox", "pair", *CAP],
]


@pytest.mark.parametrize("args", REGRESSIONS)
def test_regressions(template, args):
    result, seconds = run_in(template, args)
    check(result, args, seconds)


FUZZ = bool(os.environ.get("RATTLE_FUZZ_EXAMPLES"))


# The default suite: the same examples every run (derandomized, no database); make fuzz:
# random ones, failures kept in the database and replayed first on the next run.
@settings(max_examples=EXAMPLES, deadline=None, derandomize=not FUZZ,
    database=DirectoryBasedExampleDatabase(str(DATABASE)) if FUZZ else None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    print_blob=True)
@given(args=command_lines())
@example(args=["sample", "2", "--param", "excitation.scale~uniform(1e308,inf)", *CAP])
@example(args=["temperature", "1e308:1.7976931348623157e308:1e300", "--gearbox", "pair", *CAP])
@example(args=["report", "done", "--map", "é,ü", "--markdown", "dir"])
@example(args=["study", "empty.toml", *CAP])
def test_every_verb_ends_in_an_exit_code(template, args):
    result, seconds = run_in(template, args)
    check(result, args, seconds)
