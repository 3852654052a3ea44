"""The ``rattle-sweep`` command line (typer)."""

import typer

app = typer.Typer(no_args_is_help=True, add_completion=False)


def main():
    app()
