"""The ``rattle-sweep`` command line (typer): a thin shell over the package.

Every command turns bad input into one line per problem on stderr, naming the
field and what is accepted, with exit code 2 and no files written; ``--debug``
shows tracebacks instead. Exit code 1 means a case failed numerically.
"""

import errno
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TypeVar

import typer

from .errors import InputError, Terminated
from .reference import DEFAULT_TEMPERATURE_C

if TYPE_CHECKING:  # the commands import the library when they run (a fast --help)
    from .budget import Budget
    from .model import Solver
    from .report.results import SweepResults
    from .request import CaseSpec, Design, Grid, Onset, RunOptions, Sample
    from .sweep import Outcome

T = TypeVar("T")

BULK_TEMPERATURE_HELP = f"Bulk oil temperature [°C] (default {DEFAULT_TEMPERATURE_C:g})."
FIXED_TEMPERATURE_HELP = f"Fixed oil temperature [°C] ({DEFAULT_TEMPERATURE_C:g})."

# No rich markup in help texts: "[s]" and "[Hz]" are units here, not styles.
app = typer.Typer(no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
                  rich_markup_mode=None,
                  help="Idle gear rattle of manual transaxles: single cases and sweeps.")
gearbox_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None,
                          help="List, show and check gearbox files.")
app.add_typer(gearbox_app, name="gearbox")

EXIT_INPUT = 2
EXIT_FAILED = 1
EXIT_SIGINT = 130  # 128 + the signal's number, as a shell reports it
EXIT_SIGTERM = 143
PATH_ERRNOS = (errno.ENAMETOOLONG, errno.ELOOP)
# A range may start with '-' (temperature -30:-20:5): not an option.
RANGE_COMMAND: dict[str, Any] = {"context_settings": {"ignore_unknown_options": True}}


def fail_input(err: InputError) -> NoReturn:
    """Print an InputError as one line per problem and exit 2."""
    for field, msg in err.problems:
        typer.echo(f"error: {field}: {msg}", err=True)
    raise typer.Exit(EXIT_INPUT)


@contextmanager
def input_errors(debug: bool) -> Iterator[None]:
    """Turn an InputError inside the block into a clean exit 2, unless ``--debug``.

    A Ctrl-C or SIGTERM that no sweep caught (it landed outside a sweep's run)
    exits 130 or 143 with a line: every result file is written whole or not at all.
    """
    try:
        yield
    except InputError as err:
        if debug:
            raise
        fail_input(err)
    except OSError as err:  # a path no file system takes (pathlib's checks raise these)
        if debug or err.errno not in PATH_ERRNOS:
            raise
        shown = str(err.filename)
        shown = shown if len(shown) <= 80 else shown[:60] + f"... ({len(shown)} characters)"
        fail_input(InputError(("path", f"{shown}: {(err.strerror or '').lower()}; expected a path "
                               "of components up to 255 bytes, without symlink loops")))
    except KeyboardInterrupt as err:
        if debug:
            raise
        name = "SIGTERM" if isinstance(err, Terminated) else "SIGINT"
        typer.echo(f"interrupted ({name}): every result file written so far is kept whole",
                   err=True)
        raise typer.Exit(EXIT_SIGTERM if name == "SIGTERM" else EXIT_SIGINT) from None


DebugOpt = typer.Option(False, "--debug", help="Show tracebacks.")
# Options shared by the sweep commands (typer reads these defaults per command).
JobsOpt = typer.Option(None, help="Worker processes (default: all cores).")
DurationOpt = typer.Option(None, help="Analysis window after settling [s] (1.2).")
SettleOpt = typer.Option(None, help="Discarded settling time [s] (0.6).")
DtOpt = typer.Option(None, help="Time step [µs] (2).")
TimeseriesOpt = typer.Option(False, help="Also write time series.")
AudioOpt = typer.Option(False, "--audio", help="Also compute the sound at a listener: WAV "
                        "files, loudness, sharpness (gearbox [sound]; MODEL.md §14).")
FreshOpt = typer.Option(False, help="Recompute finished cases.")
RetryOpt = typer.Option(False, help="Rerun failed cases.")
SchedulerOpt = typer.Option(None, help="Dask scheduler address tcp://HOST:PORT.")
DaskLocalOpt = typer.Option(None, help="Start a local Dask cluster of N workers.")
YesOpt = typer.Option(False, help="Allow more than 1000 cases.")
MaxStepsOpt = typer.Option(1e9, help="Refuse a case of more time steps than this.")
MaxMemoryOpt = typer.Option(4.0, help="Refuse a case needing more memory than this [GiB].")
DEFAULT_GEARBOX = "transaxle"
GearboxOpt = typer.Option(DEFAULT_GEARBOX, "--gearbox", help="Built-in name or TOML path.")


def budget_from(max_steps: float, max_memory_gib: float) -> "Budget":
    """A checked per-case :class:`~rattle_sweep.budget.Budget`."""
    from .budget import Budget

    return Budget(max_steps, max_memory_gib).check()


def solver_from(duration_s: float | None, settle_s: float | None,
                dt_us: float | None) -> "Solver":
    """A checked Solver with the given settings over the defaults."""
    from .model import Solver

    return Solver().replaced(duration_s=duration_s, settle_s=settle_s, dt_us=dt_us).check()


def _given(**values: float | None) -> dict[str, float]:
    """The options given (not None), as a :class:`~rattle_sweep.request.CaseSpec`'s ``fixed``."""
    return {k: v for k, v in values.items() if v is not None}


@app.command()
def run(
    gearbox: str = GearboxOpt,
    temperature_c: float = typer.Option(None, help=BULK_TEMPERATURE_HELP),
    viscosity_pa_s: float = typer.Option(None, help="Dynamic viscosity [Pa s]: overrides "
                                         "the lubricant law."),
    journal_clearance_um: float = typer.Option(None, help="Journal radial clearance [µm]."),
    journal: str = typer.Option(None, help="Apply the clearance to this journal only."),
    backlash_um: float = typer.Option(None, help="Normal backlash [µm]."),
    mesh: str = typer.Option(None, help="Apply the backlash to this mesh only."),
    idle_rpm: float = typer.Option(None, help="Idle speed [rpm]."),
    duration_s: float = DurationOpt,
    settle_s: float = SettleOpt,
    dt_us: float = DtOpt,
    timeseries: bool = typer.Option(True, help="Write the time series dataset."),
    audio: bool = AudioOpt,
    out: Path = typer.Option(None, help="Output directory (default results/<gearbox>-run)."),
    max_steps: float = MaxStepsOpt,
    max_memory_gib: float = MaxMemoryOpt,
    debug: bool = DebugOpt,
) -> None:
    """Simulate one case, print a summary and write its Parquet datasets."""
    with input_errors(debug):
        from .request import CaseSpec, resolve
        from .simulation import simulate
        from .storage import check_out_dir, locked, prepare_dir

        solver = solver_from(duration_s, settle_s, dt_us)
        given = _given(temperature_c=temperature_c, viscosity_pa_s=viscosity_pa_s,
                       journal_clearance_um=journal_clearance_um, backlash_um=backlash_um,
                       idle_rpm=idle_rpm)
        case = resolve(CaseSpec(gearbox, fixed=given, solver=solver,
                                budget=budget_from(max_steps, max_memory_gib), journal=journal,
                                mesh=mesh))
        out_dir = out or Path("results") / f"{case.gearbox.name}-run"
        check_out_dir(out_dir)  # before the computation: a bad --out costs nothing
        result = simulate(case, timeseries=timeseries, audio=audio)  # a failure is a status
        with locked(prepare_dir(out_dir)):  # a sweep writing there keeps this case out
            result.write(out_dir)
        from .report.console import print_case

        print_case(case, result.output, out_dir)
        if result.status != "ok":
            raise typer.Exit(EXIT_FAILED)


@app.command()
def modes(
    gearbox: str = GearboxOpt,
    temperature_c: float = typer.Option(None, help=BULK_TEMPERATURE_HELP),
    viscosity_pa_s: float = typer.Option(None, help="Dynamic viscosity [Pa s]."),
    journal_clearance_um: float = typer.Option(None, help="Journal radial clearance [µm]."),
    backlash_um: float = typer.Option(None, help="Normal backlash [µm]."),
    idle_rpm: float = typer.Option(None, help="Idle speed [rpm]."),
    debug: bool = DebugOpt,
) -> None:
    """Linearised natural frequencies about the static state (undamped and damped)."""
    with input_errors(debug):
        from .modes import natural_modes
        from .report.console import print_modes
        from .request import CaseSpec, resolve

        given = _given(temperature_c=temperature_c, viscosity_pa_s=viscosity_pa_s,
                       journal_clearance_um=journal_clearance_um, backlash_um=backlash_um,
                       idle_rpm=idle_rpm)
        case = resolve(CaseSpec(gearbox, fixed=given))
        import numpy as np

        try:
            with np.errstate(all="ignore"):
                found = natural_modes(case)
        except (np.linalg.LinAlgError, ArithmeticError) as err:  # as a run's static_failed
            typer.echo(f"static_failed: no static equilibrium at t = 0 for this case, so no "
                       f"linearised modes ({type(err).__name__}: {err})", err=True)
            raise typer.Exit(EXIT_FAILED) from None
        print_modes(case, found)


@app.command()
def validate(
    out: Path = typer.Option(Path("results") / "validate", help="Where the cases are kept."),
    duration_s: float = DurationOpt,
    jobs: int = JobsOpt,
    markdown: Path = typer.Option(None, help="Also write the table as markdown."),
    json_out: Path = typer.Option(None, "--json", help="Also write one record per claim and "
                                  "sub-criterion as JSON ('-': to stdout, nothing else)."),
    claims: str = typer.Option(None, help="Only these claims (comma list, e.g. 1,2,7)."),
    margins: bool = typer.Option(True, help="Search each amplitude margin (0.5×-2×)."),
    variants: bool = typer.Option(True, help="Judge under the 11 variants of the unknowns."),
    settings: bool = typer.Option(True, help="Re-read under the varied reading settings."),
    light: str = typer.Option(None, "--skip-margins", help="Claims judged without their "
                              "margin search (comma list; e.g. 9, whose 4.8 s window is "
                              "the costly one)."),
    quick: bool = typer.Option(False, help="0.3 s windows (claim 9's too) and margins to "
                               "5 %: a cheap look, not the documented verdicts."),
    debug: bool = DebugOpt,
) -> None:
    """Judge MODEL.md §11's claims as §13 asks: kinds, margins, variants, reading settings."""
    with input_errors(debug):
        import datetime

        from . import verdicts as vd
        from .report.console import sweep_progress
        from .storage import atomic_text
        from .validation import CLAIM9_WINDOW_S, CLAIM_TEXT

        if quick and duration_s is None:
            duration_s = 0.3
        solver = solver_from(duration_s, None, None)
        chosen = list(CLAIM_TEXT)
        if claims:
            chosen = [c.strip() for c in claims.split(",") if c.strip()]
            unknown = [c for c in chosen if c not in CLAIM_TEXT]
            if unknown or not chosen:
                raise InputError(("claims", f"got {claims!r}; expected a comma list of "
                                  f"{', '.join(CLAIM_TEXT)}"))
        light_claims = [c.strip() for c in (light or "").split(",") if c.strip()]
        if any(c not in CLAIM_TEXT for c in light_claims):
            raise InputError(("skip-margins", f"got {light!r}; expected a comma list of "
                              f"{', '.join(CLAIM_TEXT)}"))
        window9 = solver.duration_s if quick else CLAIM9_WINDOW_S
        rel_tol = 0.05 if quick else vd.REL_TOL
        note = (f"Written by `rattle-sweep validate` on {datetime.date.today().isoformat()}: "
                f"analysis window {solver.duration_s:g} s after {solver.settle_s:g} s of "
                f"settling (claim 9: {max(window9, solver.duration_s):g} s), dt = "
                f"{solver.dt_us:g} µs; margins searched in 0.5×-2× to {rel_tol:.0%}; cases in "
                f"{out}/.")
        if light_claims:
            note += (f" Claim {', '.join(light_claims)}: no margin search (compute: "
                     "its 4.8 s window costs ~40 s a run on the shared machine).")
        runner = vd.Runner(out, solver, jobs, claim9_window_s=window9)
        to_stdout = json_out is not None and str(json_out) == "-"

        def judged() -> dict[str, Any]:  # Ctrl-C: the study's cases kept, exit 130 / 143
            return _study_outcome(lambda: vd.validate(runner, chosen, margins, variants,
                                                      settings, rel_tol, light_claims))

        if to_stdout:  # the JSON alone on stdout: no progress bar
            result = judged()
        else:
            with sweep_progress(0) as advance:
                runner.progress = advance
                result = judged()
        result["note"] = note
        text = "# Paper-claim verdicts (generated)\n\n" + vd.markdown(result, note)
        if to_stdout:
            typer.echo(vd.to_json(result))
            return
        typer.echo(text)
        if markdown:
            atomic_text(text, markdown)
        if json_out is not None:
            atomic_text(vd.to_json(result), json_out)


@app.command()
def report(
    directory: Path = typer.Argument(..., metavar="DIR", help="A sweep's result directory."),
    plots: bool = typer.Option(False, help="Write the figures into DIR/figures/."),
    markdown: Path = typer.Option(None, help="Also write a markdown report (figures linked)."),
    wheel: str = typer.Option(None, help="Wheel of the rattle map and time histories "
                              "(default: the highest RR max)."),
    cases: str = typer.Option(None, help="Case ids (comma list, unique prefixes) for time "
                              "histories and the overlay (default: coldest and hottest)."),
    measured: Path = typer.Option(None, help="Measured spectrum CSV (freq_hz, amplitude) to "
                                  "overlay on --channel."),
    channel: str = typer.Option(None, help="Simulated channel of the overlay (default "
                                "<wheel>.accel_tangential)."),
    fmax_hz: float = typer.Option(1500.0, help="Top of the waterfall and Campbell plots [Hz]."),
    map_axes: str = typer.Option(None, "--map", metavar="X,Y", help="The rattle map's two "
                                 "axes (default: the first two swept axes)."),
    html_page: bool = typer.Option(False, "--html", help="Write DIR/report.html: one "
                                   "self-contained interactive page (figures, sound)."),
    debug: bool = DebugOpt,
) -> None:
    """Summary table of a sweep (RR max and resonance band per wheel); figures, markdown."""
    with input_errors(debug):
        from .report.results import check_channel, choose_cases, choose_wheel, collect
        from .report.tables import markdown as to_markdown
        from .report.tables import print_report
        from .storage import atomic_text

        if not 0 < fmax_hz <= MAX_FMAX_HZ:
            raise InputError(("fmax-hz", f"got {fmax_hz:g}; expected a frequency in "
                              f"(0, {MAX_FMAX_HZ:g}] Hz"))
        results = collect(directory)
        # Every choice is checked before anything is printed or written.
        chosen_wheel = choose_wheel(results, wheel)
        chosen_map = choose_map(results, map_axes)
        case_ids = choose_cases(results, cases)
        spectrum = overlay = None
        if measured is not None:
            from .readers import read_measured

            overlay = check_channel(results, channel, chosen_wheel)
            spectrum = read_measured(measured)
        if markdown is not None and markdown.parent.exists() and not markdown.parent.is_dir():
            raise InputError(("markdown", f"{markdown.parent} is not a directory"))
        if markdown is not None and markdown.is_dir():
            raise InputError(("markdown", f"{markdown} is a directory; expected a file name "
                              "for the markdown report"))
        if plots or spectrum is not None:
            from .storage import check_folder

            check_folder(results.directory / "figures", "figures")
        page = None
        if html_page:  # built whole before anything is printed, then written atomically
            from .report.html import build_page

            page = build_page(results)
        print_report(results)
        if page is not None:
            from .report.html import PAGE_NAME
            from .storage import atomic_text

            typer.echo(f"wrote {atomic_text(page, results.directory / PAGE_NAME)}")
        figures: list[tuple[str, Path]] = []
        notes: list[str] = []
        if plots or spectrum is not None:
            from .report.plots import write_figures

            figures, notes = write_figures(
                results, results.directory / "figures", wheel=chosen_wheel, case_ids=case_ids,
                measured=spectrum, channel=overlay,
                measured_name=measured.name if measured else "", plots=plots, fmax_hz=fmax_hz,
                map_axes=chosen_map)
            if plots:  # the PNG twin of the page's sound figure (report/sound_plot.py)
                from .report.sound_plot import sound_figure

                made, note = sound_figure(results, results.directory / "figures")
                figures += [("Loudness and sharpness at the listener", made)] if made else []
                notes += [note] if note else []
            for _, path in figures:
                typer.echo(f"wrote {path}")
            for note in notes:
                typer.echo(f"note: {note}")
        if markdown is not None:
            markdown.parent.mkdir(parents=True, exist_ok=True)
            atomic_text(to_markdown(results, figures, markdown.parent, notes), markdown)
            typer.echo(f"wrote {markdown}")


MAX_FMAX_HZ = 1e5  # the stored spectra end far below (the analysis band is 6 kHz)


def choose_map(results: "SweepResults", text: str | None) -> tuple[str, str] | None:
    """The rattle map's two axes from ``X,Y`` (named axes or paths), checked against the sweep."""
    if text is None:
        return None
    from .axes import axis_keyword

    names = [t.strip() for t in text.split(",")]
    keys = [axis_keyword(n, "map") for n in names if n]
    if len(keys) != 2 or keys[0] == keys[1] or not set(keys) <= set(results.axes):
        raise InputError(("map", f"got {text!r}; expected two different swept axes of this "
                          f"sweep: {', '.join(results.axes) or 'none'}"))
    return keys[0], keys[1]


@gearbox_app.command("list")
def gearbox_list() -> None:
    """List the built-in gearboxes."""
    from .gearbox import builtin_names, load_gearbox

    for name in builtin_names():
        typer.echo(f"{name:12s} {load_gearbox(name).description}")


@gearbox_app.command("show")
def gearbox_show(name: str = typer.Argument(..., help="Built-in gearbox name.")) -> None:
    """Print a built-in gearbox's TOML."""
    from .gearbox import builtin_names, builtin_text

    if name not in builtin_names():
        fail_input(InputError(("name", f"{name!r} is not a built-in gearbox; built-ins: "
                               + ", ".join(builtin_names()))))
    typer.echo(builtin_text(name), nl=False)


@gearbox_app.command("check")
def gearbox_check(
    file: str = typer.Argument(..., help="Gearbox TOML file or built-in name."),
    idle_rpm: float = typer.Option(None, help="Speed for the mesh frequencies [rpm]."),
    debug: bool = DebugOpt,
) -> None:
    """Validate a gearbox file and print its derived geometry."""
    with input_errors(debug):
        from .report.console import print_geometry
        from .request import CaseSpec, resolve

        case = resolve(CaseSpec(file, fixed=_given(idle_rpm=idle_rpm)))
        print_geometry(case)


def _run_options(out: Path | None, jobs: int | None, fresh: bool, retry_failed: bool,
                 scheduler: str | None, dask_local: int | None, yes: bool = False,
                 plots: bool = False) -> "RunOptions":
    """The CLI's run options as :class:`~rattle_sweep.request.RunOptions`."""
    from .request import RunOptions

    return RunOptions(out=out, jobs=jobs, fresh=fresh, retry_failed=retry_failed,
                      scheduler=scheduler, dask_local=dask_local, yes=yes,
                      folders=("figures",) if plots else ())


def _run_study(spec: "CaseSpec", design: "Design", options: "RunOptions",
               plots: bool = False) -> None:
    """Run a request with a progress bar, print its summary; exit code by outcome."""
    from .request import Grid, Sample

    if isinstance(design, Grid):
        _run_grid(spec, design, options)
    elif isinstance(design, Sample):
        _run_sample(spec, design, options, plots)
    else:
        _run_onset(spec, design, options, plots)


def _run_grid(spec: "CaseSpec", grid: "Grid", options: "RunOptions") -> None:
    """A sweep: the bar starts once every case is planned (input errors print alone)."""
    from .design import Interrupted
    from .report.console import print_sweep
    from .request import run_study, sweep_spec

    summary = sweep_spec(spec, grid)  # the summary's name and swept axes
    try:
        outcome = _with_bar(lambda bar: run_study(spec, grid, bar(options)))
    except Interrupted as stop:
        outcome = stop.outcome
    if outcome.planning:
        _interrupted(outcome)
    print_sweep(summary, outcome)
    if outcome.interrupted:
        _interrupted(outcome)
    _exit_if_failed(outcome.failed, len(set(outcome.case_ids)), outcome.out_dir)


def _with_bar(run: Callable[[Callable[["RunOptions"], "RunOptions"]], T]) -> T:
    """``run(with_bar)``: ``with_bar(options)`` adds a progress bar opened once planned.

    The bar starts when every case is planned (``RunOptions.on_planned``), so an input
    error found while planning prints its one line and no empty bar.
    """
    from contextlib import ExitStack
    from dataclasses import replace

    from .report.console import sweep_progress

    with ExitStack() as stack:
        bar: list[Callable[..., None]] = []

        def planned(count: int) -> None:
            if not bar:
                bar.append(stack.enter_context(sweep_progress(count)))

        def advance(*args: object) -> None:
            planned(0)
            bar[0](*args)

        return run(lambda options: replace(options, progress=advance, on_planned=planned))


def _exit_if_failed(failed: list[str], total: int, out_dir: Path) -> None:
    """Exit 1, saying how many cases failed and where their errors are, if any did."""
    failed = list(dict.fromkeys(failed))
    if failed:
        typer.echo(f"{len(failed)} of {total} cases failed: their rows in {out_dir}/cases/ "
                   "(status, message) say why; --retry-failed reruns them", err=True)
        raise typer.Exit(EXIT_FAILED)


def _axis_command(axis: str, unit: str, what: str) -> None:
    """Register ``rattle-sweep <axis> RANGE``: one parametric sweep."""

    def command(
        values: str = typer.Argument(..., metavar="RANGE",
                                     help=f"{what} [{unit}]: start:stop:step or a,b,c."),
        gearbox: str = GearboxOpt,
        journal: str = typer.Option(None, help="Clearance sweeps: this journal only."),
        mesh: str = typer.Option(None, help="Backlash sweeps: this mesh only."),
        temperature_c: float = typer.Option(None, help=FIXED_TEMPERATURE_HELP),
        out: Path = typer.Option(None, help="Output directory (results/<gearbox>-<axis>)."),
        jobs: int = JobsOpt,
        duration_s: float = DurationOpt,
        settle_s: float = SettleOpt,
        dt_us: float = DtOpt,
        timeseries: bool = TimeseriesOpt,
        audio: bool = AudioOpt,
        fresh: bool = FreshOpt,
        retry_failed: bool = RetryOpt,
        scheduler: str = SchedulerOpt,
        dask_local: int = DaskLocalOpt,
        yes: bool = YesOpt,
        max_steps: float = MaxStepsOpt,
        max_memory_gib: float = MaxMemoryOpt,
        debug: bool = DebugOpt,
    ) -> None:
        with input_errors(debug):
            from .axes import AXES
            from .parsers import parse_range
            from .request import CaseSpec, Grid

            keyword = AXES[axis][0]
            grid = Grid({keyword: parse_range(values, axis)})
            # A fixed temperature is a one-value axis first (ignored on a temperature sweep).
            fixed = ({"temperature_c": temperature_c}
                     if temperature_c is not None and keyword != "temperature_c" else {})
            spec = CaseSpec(gearbox=gearbox, fixed=fixed,
                            solver=solver_from(duration_s, settle_s, dt_us),
                            budget=budget_from(max_steps, max_memory_gib),
                            timeseries=timeseries, audio=audio, journal=journal, mesh=mesh,
                            name=f"{Path(gearbox).stem}-{axis}")
            _run_study(spec, grid, _run_options(out, jobs, fresh, retry_failed, scheduler,
                                                dask_local, yes))

    command.__doc__ = f"Sweep the {what} over RANGE [{unit}]."
    app.command(axis, **RANGE_COMMAND)(command)


def _sweep_commands() -> None:
    from .axes import AXES

    for axis in SWEEP_COMMANDS:
        _, unit, what = AXES[axis]
        _axis_command(axis, unit, what)


SWEEP_COMMANDS = ("temperature", "clearance", "backlash", "speed")  # one command per axis
_sweep_commands()


@app.command()
def grid(
    axes: list[str] = typer.Argument(..., metavar="AXIS=RANGE...",
                                     help="e.g. temperature=20:80:10 clearance=10:60:10"),
    gearbox: str = GearboxOpt,
    out: Path = typer.Option(None, help="Output directory (results/<gearbox>-grid)."),
    jobs: int = JobsOpt,
    duration_s: float = DurationOpt,
    settle_s: float = SettleOpt,
    dt_us: float = DtOpt,
    timeseries: bool = TimeseriesOpt,
    audio: bool = AudioOpt,
    fresh: bool = FreshOpt,
    retry_failed: bool = RetryOpt,
    scheduler: str = SchedulerOpt,
    dask_local: int = DaskLocalOpt,
    yes: bool = YesOpt,
    max_steps: float = MaxStepsOpt,
    max_memory_gib: float = MaxMemoryOpt,
    debug: bool = DebugOpt,
) -> None:
    """Sweep the cartesian product of several axes (named, or gearbox fields by path).

    AXIS is temperature, clearance, backlash, speed or viscosity, or a dotted
    gearbox path: meshes.5th.backlash_um, bodies.W5.inertia_kg_m2,
    journals.*.clearance_um (every journal), excitation.scale.
    """
    with input_errors(debug):
        from .parsers import parse_axes
        from .request import CaseSpec, Grid, folder_name

        grid = Grid(parse_axes(axes, "grid"))
        name = folder_name(f"{Path(gearbox).stem}-grid-"
                           + "-".join(a.partition("=")[0] for a in axes))
        spec = CaseSpec(gearbox=gearbox, solver=solver_from(duration_s, settle_s, dt_us),
                        budget=budget_from(max_steps, max_memory_gib), timeseries=timeseries,
                        audio=audio, name=name)
        _run_study(spec, grid, _run_options(out, jobs, fresh, retry_failed, scheduler,
                                            dask_local, yes))


SetOpt = typer.Option(None, "--set", metavar="AXIS=VALUE",
                      help="A fixed value for every case, repeatable: temperature=30, "
                      "meshes.5th.backlash_um=90, excitation.scale=1.2.")
TemperatureOpt = typer.Option(None, help=FIXED_TEMPERATURE_HELP)


def _interrupted(outcome: "Outcome") -> NoReturn:
    """Say what an interrupted sweep kept and exit 130 (Ctrl-C) or 143 (SIGTERM)."""
    if outcome.planning:
        typer.echo(f"interrupted ({outcome.signal_name}) while planning the cases: none was "
                   f"run, nothing was written to {outcome.out_dir}", err=True)
    else:
        typer.echo(f"interrupted ({outcome.signal_name}): {outcome.computed} cases finished "
                   f"and kept in {outcome.out_dir}; rerun the same command to resume",
                   err=True)
    raise typer.Exit(EXIT_SIGTERM if outcome.signal_name == "SIGTERM" else EXIT_SIGINT)


def _study_outcome(run: Callable[[], T]) -> T:
    """Run a design study; Ctrl-C (Interrupted) keeps its cases and exits 130."""
    from .design import Interrupted

    try:
        return run()
    except Interrupted as stop:
        _interrupted(stop.outcome)


def _run_sample(spec: "CaseSpec", sample: "Sample", options: "RunOptions",
                plots: bool) -> None:

    from .report.console import print_sample
    from .request import run_study

    result = _with_bar(lambda bar: _study_outcome(lambda: run_study(spec, sample,
                                                                    bar(options))))
    print_sample(result)
    if plots:
        from .report.plots import histogram_figure

        path, note = histogram_figure(result, result.out_dir / "figures")
        typer.echo(f"wrote {path}" if path else f"note: {note}")
    failed = result.outcome.failed if result.outcome is not None else []
    _exit_if_failed(failed, len(result.frame), result.out_dir)


def _run_onset(spec: "CaseSpec", onset: "Onset", options: "RunOptions",
               plots: bool) -> None:

    from .report.console import print_onsets
    from .request import run_study

    result = _with_bar(lambda bar: _study_outcome(lambda: run_study(spec, onset,
                                                                    bar(options))))
    print_onsets(result)
    if plots:
        from .report.plots import onset_figure

        path, note = onset_figure(result.rows, result.out_dir / "figures", result.key)
        typer.echo(f"wrote {path}" if path else f"note: {note}")
    _exit_if_failed(result.failed, len(result.evaluated), result.out_dir)


@app.command()
def sample(
    n: int = typer.Argument(..., metavar="N", help="Number of cases."),
    param: list[str] = typer.Option(..., "--param", help="PATH~uniform(low,high) or "
                                    "PATH~normal(mean,sd), repeatable; truncated to the "
                                    "field's valid range."),
    method: str = typer.Option("sobol", help="sobol (scrambled Sobol'), lhs (Latin "
                               "hypercube) or random."),
    seed: int = typer.Option(0, help="Seed of the sampler: the same seed, the same cases."),
    gearbox: str = GearboxOpt,
    temperature_c: float = TemperatureOpt,
    fixed: list[str] = SetOpt,
    out: Path = typer.Option(None, help="Output directory (results/<gearbox>-sample-<method>"
                             "-<seed>-<hash of the design>)."),
    plots: bool = typer.Option(False, help="Draw the RR max histograms into DIR/figures/."),
    jobs: int = JobsOpt,
    duration_s: float = DurationOpt,
    settle_s: float = SettleOpt,
    dt_us: float = DtOpt,
    audio: bool = AudioOpt,
    fresh: bool = FreshOpt,
    retry_failed: bool = RetryOpt,
    scheduler: str = SchedulerOpt,
    dask_local: int = DaskLocalOpt,
    yes: bool = YesOpt,
    max_steps: float = MaxStepsOpt,
    max_memory_gib: float = MaxMemoryOpt,
    debug: bool = DebugOpt,
) -> None:
    """Tolerance Monte Carlo: N cases of sampled gearbox fields; P(RR max > 1) per wheel."""
    with input_errors(debug):
        from .parsers import parse_fixed, parse_params
        from .request import CaseSpec, Sample, folder_name

        design = Sample(parse_params(param), n, method, seed)
        solver = solver_from(duration_s, settle_s, dt_us)
        budget = budget_from(max_steps, max_memory_gib)
        spec = CaseSpec(gearbox=gearbox, fixed=parse_fixed(fixed, temperature_c),
                        solver=solver, budget=budget, audio=audio,
                        name=folder_name(f"{Path(gearbox).stem}-sample-{method}-{seed}"))
        _run_study(spec, design, _run_options(out, jobs, fresh, retry_failed, scheduler,
                                              dask_local, yes, plots), plots)


@app.command(**RANGE_COMMAND)  # a span may start with '-': onset temperature -30:-10
def onset(
    axis: str = typer.Argument(..., help="temperature, clearance, backlash, speed, "
                               "viscosity or a gearbox path (excitation.scale, "
                               "meshes.5th.backlash_um)."),
    span: str = typer.Argument(..., metavar="LOW:HIGH", help="The range searched."),
    wheel: str = typer.Option("all", help="all, or a comma list of wheels."),
    tol: float = typer.Option(None, help="Bracket width to stop at (0.5 °C for temperature; "
                              "1 % of the range for any other axis)."),
    coarse: int = typer.Option(None, help="Points of the bracketing grid (7)."),
    gearbox: str = GearboxOpt,
    temperature_c: float = TemperatureOpt,
    fixed: list[str] = SetOpt,
    out: Path = typer.Option(None, help="Output directory (results/<gearbox>-onset-<axis>-"
                             "<hash of the search>)."),
    plots: bool = typer.Option(False, help="Draw the onset bars into DIR/figures/."),
    jobs: int = JobsOpt,
    duration_s: float = DurationOpt,
    settle_s: float = SettleOpt,
    dt_us: float = DtOpt,
    audio: bool = AudioOpt,
    fresh: bool = FreshOpt,
    retry_failed: bool = RetryOpt,
    scheduler: str = SchedulerOpt,
    dask_local: int = DaskLocalOpt,
    max_steps: float = MaxStepsOpt,
    max_memory_gib: float = MaxMemoryOpt,
    debug: bool = DebugOpt,
) -> None:
    """Rattle onset: where each wheel's RR max crosses 1 along AXIS (grid, then bisection)."""
    with input_errors(debug):
        from .axes import axis_keyword
        from .parsers import parse_fixed, parse_span, parse_wheels
        from .request import CaseSpec, Onset, folder_name

        key = axis_keyword(axis, "axis")
        low, high = parse_span(span)
        solver = solver_from(duration_s, settle_s, dt_us)
        budget = budget_from(max_steps, max_memory_gib)
        spec = CaseSpec(gearbox=gearbox, fixed=parse_fixed(fixed, temperature_c),
                        solver=solver, budget=budget, audio=audio,
                        name=folder_name(f"{Path(gearbox).stem}-onset-{axis}"))
        design = Onset(key, low, high, tol, coarse, parse_wheels(wheel))
        _run_study(spec, design, _run_options(out, jobs, fresh, retry_failed, scheduler,
                                              dask_local, plots=plots), plots)


@app.command()
def study(
    file: Path = typer.Argument(..., help="Study TOML file, or a built-in study's name "
                                "(fig06-07 ... fig18-19, see studies/)."),
    out: Path = typer.Option(None, help="Output directory (results/<study name>)."),
    jobs: int = JobsOpt,
    fresh: bool = FreshOpt,
    retry_failed: bool = RetryOpt,
    scheduler: str = SchedulerOpt,
    dask_local: int = DaskLocalOpt,
    yes: bool = YesOpt,
    plots: bool = typer.Option(False, help="Sample and onset studies: draw their figure."),
    audio: bool = AudioOpt,
    max_steps: float = MaxStepsOpt,
    max_memory_gib: float = MaxMemoryOpt,
    debug: bool = DebugOpt,
) -> None:
    """Run a study file: a sweep ([axes]), a tolerance sample ([sample]) or an onset search."""
    with input_errors(debug):
        from dataclasses import replace

        from .request import DEFAULT_ROOT, Grid, study_request
        from .study import read_study

        read = read_study(file)
        budget = budget_from(max_steps, max_memory_gib)
        spec, design = study_request(read)
        spec = replace(spec, budget=budget, audio=spec.audio or audio)
        plots = plots and not isinstance(design, Grid)  # a sweep draws with report --plots
        _run_study(spec, design, _run_options(out or DEFAULT_ROOT / str(spec.name), jobs,
                                              fresh, retry_failed, scheduler, dask_local, yes,
                                              plots), plots)


def _terminate(signum: int, frame: object) -> NoReturn:
    """SIGTERM as Ctrl-C: stop the workers, keep finished cases, release the lock."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends it at once
    raise Terminated()


def main() -> None:
    """Console entry point."""
    signal.signal(signal.SIGTERM, _terminate)
    try:
        app()
    except KeyboardInterrupt as err:
        typer.echo("interrupted", err=True)
        sys.exit(EXIT_SIGTERM if isinstance(err, Terminated) else EXIT_SIGINT)
    finally:  # a command that ran a sweep: its idle workers go now, not at our exit
        sweep = sys.modules.get("rattle_sweep.sweep")
        if sweep is not None:
            sweep.release_workers()
