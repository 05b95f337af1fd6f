"""The ``robotctl`` command line (Typer): one module per command, each only parsing and printing.

A planned failure (:class:`RobotctlError`) becomes one line on stderr and exit code 2; Ctrl-C
during a long job writes what was finished and exits 130.
"""

from __future__ import annotations

import sys

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, ProgressColumn, TextColumn, TimeRemainingColumn

app = typer.Typer(
    name="robotctl",
    help="MuJoCo experiment harness for joint-space control of robot arms.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    add_completion=False,
)
# Piped output (files, CI logs, tests) gets wide tables instead of rich's 80-column default.
console = Console(width=None if sys.stdout.isatty() else 200)
err_console = Console(stderr=True, width=None if sys.stderr.isatty() else 200)

EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


def fail(message: str, code: int = EXIT_ERROR) -> None:
    """Print ``error: message`` on stderr and exit with ``code`` (never returns).

    The message is printed literally: brackets in it (``[x, y, z]``) are not rich markup.
    """
    err_console.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def progress_bar(*columns: ProgressColumn, quiet: bool) -> Progress:
    """A transient progress bar on stderr: the task's description, a bar, ``columns``, the time remaining.

    ``quiet`` hides it. Use as ``with progress_bar(...) as bar:``.
    """
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        *columns,
        TimeRemainingColumn(),
        console=err_console,
        disable=quiet,
        transient=True,
    )


def cell(value: object, digits: int = 4) -> str:
    """A table cell: floats to ``digits`` significant figures (whole numbers as integers), NaN as nan."""
    if isinstance(value, float):
        if value != value:
            return "nan"
        return str(int(value)) if value.is_integer() and abs(value) < 1e12 else f"{value:.{digits}g}"
    return str(value)


# Each command module registers itself on `app` when imported.
from robotctl.cli import check, ik, listing, run, tune, view  # noqa: E402, F401
