"""The ``rattle-sweep`` command line (typer): a thin shell over the package.

Every command turns bad input into one line per problem on stderr, naming the
field and what is accepted, with exit code 2 and no files written; ``--debug``
shows tracebacks instead. Exit code 1 means a case failed numerically.
"""

import sys
from pathlib import Path

import typer

from .errors import InputError

app = typer.Typer(no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
                  help="Idle gear rattle of manual transaxles: single cases and sweeps.")
gearbox_app = typer.Typer(no_args_is_help=True, help="List, show and check gearbox files.")
app.add_typer(gearbox_app, name="gearbox")

EXIT_INPUT = 2
EXIT_FAILED = 1
DEBUG = {"on": False}


def fail_input(err: InputError):
    """Print an InputError as one line per problem and exit 2."""
    for field, msg in err.problems:
        typer.echo(f"error: {field}: {msg}", err=True)
    raise typer.Exit(EXIT_INPUT)


def guarded(func):
    """Run ``func`` turning InputError into a clean exit unless --debug."""
    try:
        return func()
    except InputError as err:
        if DEBUG["on"]:
            raise
        fail_input(err)


DebugOpt = typer.Option(False, "--debug", help="Show tracebacks.")
GearboxOpt = typer.Option("pair", "--gearbox", help="Built-in name or TOML path.")


def solver_from(duration_s, settle_s, dt_us):
    """A Solver with the given settings over the defaults."""
    from .model import Solver

    settings = {k: v for k, v in (("duration_s", duration_s), ("settle_s", settle_s),
                                  ("dt_us", dt_us)) if v is not None}
    return Solver(**settings).check()


@app.command()
def run(
    gearbox: str = GearboxOpt,
    temperature_c: float = typer.Option(None, help="Bulk oil temperature [°C] (default 39.4)."),
    viscosity_pa_s: float = typer.Option(None, help="Dynamic viscosity [Pa s]: overrides "
                                         "the lubricant law."),
    journal_clearance_um: float = typer.Option(None, help="Journal radial clearance [µm]."),
    journal: str = typer.Option(None, help="Apply the clearance to this journal only."),
    backlash_um: float = typer.Option(None, help="Normal backlash [µm]."),
    mesh: str = typer.Option(None, help="Apply the backlash to this mesh only."),
    idle_rpm: float = typer.Option(None, help="Idle speed [rpm]."),
    duration_s: float = typer.Option(None, help="Analysis window after settling [s] (1.2)."),
    settle_s: float = typer.Option(None, help="Discarded settling time [s] (0.6)."),
    dt_us: float = typer.Option(None, help="Time step [µs] (1)."),
    timeseries: bool = typer.Option(True, help="Write the time series dataset."),
    out: Path = typer.Option(None, help="Output directory (default results/<gearbox>-run)."),
    debug: bool = DebugOpt,
):
    """Simulate one case, print a summary and write its Parquet datasets."""
    DEBUG["on"] = debug

    def body():
        from .compute import compute
        from .model import resolve_case
        from .storage import prepare_dir, write_case

        solver = solver_from(duration_s, settle_s, dt_us)
        case = resolve_case(gearbox, temperature_c=temperature_c, viscosity_pa_s=viscosity_pa_s,
                            journal_clearance_um=journal_clearance_um, journal=journal,
                            backlash_um=backlash_um, mesh=mesh, idle_rpm=idle_rpm, solver=solver)
        out_dir = out or Path("results") / f"{case.gearbox.name}-run"
        prepare_dir(out_dir)
        result = compute(case, with_timeseries=timeseries)
        write_case(out_dir, result, case.parameters)
        from .report import print_case

        print_case(case, result, out_dir)
        if result["case"]["status"] != "ok":
            raise typer.Exit(EXIT_FAILED)

    guarded(body)


@gearbox_app.command("list")
def gearbox_list():
    """List the built-in gearboxes."""
    from .gearbox import builtin_names, load_gearbox

    for name in builtin_names():
        typer.echo(f"{name:12s} {load_gearbox(name).description}")


@gearbox_app.command("show")
def gearbox_show(name: str = typer.Argument(..., help="Built-in gearbox name.")):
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
):
    """Validate a gearbox file and print its derived geometry."""
    DEBUG["on"] = debug

    def body():
        from .model import resolve_case
        from .report import print_geometry

        case = resolve_case(file, idle_rpm=idle_rpm)
        print_geometry(case)

    guarded(body)


def main():
    """Console entry point."""
    try:
        app()
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        sys.exit(130)
