"""The Typer app of ``robotctl`` and what every command shares: consoles, options, exit codes, error lines.

Every command module (:mod:`robotctl.cli`) imports its app and shared options from here and
registers itself on :data:`app`; nothing here imports a command module. A planned failure
(:class:`~robotctl.errors.RobotctlError`) becomes one line on stderr and exit code 2; Ctrl-C during
a long job writes what was finished and exits 130. The exit codes, whole (:func:`outcome_code`
decides the first two):

- 0: every run finished, whatever its verdict (settled or not, saturated, some diverged);
- 1: a run failed (a user law raised or returned what cannot be applied), or every run diverged;
- 2: bad input (a spec, an option, a model, a folder), refused before anything ran;
- 130: interrupted (Ctrl-C); what had finished is kept.

Output width: every table fits 80 columns (:func:`table`: short headers explained under the table,
numbers to 4 significant digits; ``--wide`` shows every column). The consoles are as wide as
``COLUMNS`` says when it is set (a terminal or not), else as the terminal, else (output piped to a
file or a log) :data:`PIPED_WIDTH` columns, so that lines a terminal would wrap stay whole in logs.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Iterable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, NoReturn

import typer
from rich import box
from rich.console import Console, Group, RenderableType
from rich.constrain import Constrain
from rich.markup import escape
from rich.table import Table
from rich.text import Text
from typer.core import TyperArgument, TyperCommand, TyperGroup, TyperOption

from robotctl.cli.plain_values import read_command_plainly
from robotctl.cli.progress import PlainProgress
from robotctl.errors import RobotctlError, RunFailedError
from robotctl.execution import BACKENDS, ForkUnavailableError

if TYPE_CHECKING:
    from rich.progress import Progress, ProgressColumn

try:  # typer vendors click and bases its exceptions on TyperException
    from typer import TyperException as UsageErrors
except ImportError:  # pragma: no cover - a typer on the click package
    from click import ClickException as UsageErrors


class PlainMetavars:
    """Help that shows what to type: an argument by its name in capitals (``SPEC``; ``[SPEC]`` when optional, in
    the usage line too), a flag without a type (no ``<bool>``); an option's metavar as given, else its type."""

    def get_params(self, ctx: Any) -> list[Any]:
        params = super().get_params(ctx)  # type: ignore[misc]
        for param in params:
            if isinstance(param, TyperOption) and param.is_flag and param.metavar is None:
                param.metavar = ""
            elif isinstance(param, TyperArgument) and param.metavar is None:
                param.metavar = param.name.upper()
        return params

    def collect_usage_pieces(self, ctx: Any) -> list[str]:
        pieces = super().collect_usage_pieces(ctx)  # type: ignore[misc]
        return [re.sub(r"^\{(.+)\}", r"\1", piece) for piece in pieces]  # a required argument: SPEC, not {SPEC}


class PlainParsing:
    """Option values that are plainly of their type read without pydantic (:mod:`robotctl.cli.plain_values`);
    the rest, and every error, typer's."""

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        read_command_plainly(self, ctx)
        return super().parse_args(ctx, args)  # type: ignore[misc]


class PlainHelp(PlainParsing, PlainMetavars, TyperCommand):
    """Every command's class (:class:`PlainParsing`, :class:`PlainMetavars`)."""


class OneLineErrors(PlainParsing, PlainMetavars, TyperGroup):
    """The app's command group: a usage error (an option's bad value, an unknown option or command) is one
    ``error:`` line on stderr and exit code 2, as a :class:`~robotctl.errors.RobotctlError` is, instead of
    typer's boxed panel."""

    def main(
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        fit_consoles()
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except UsageErrors as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":  # the help was printed when the error was made
                sys.exit(exc.exit_code)
            context = getattr(exc, "ctx", None)
            command = "robotctl" if context is None else context.command_path
            if context is None or context.command is self:  # an option of a command the parser had not entered
                given = list(sys.argv[1:] if args is None else args)
                named = next((a for a in given if a in self.commands), None)
                command = "robotctl" if named is None else f"robotctl {named}"
            print_error(f"{exc.format_message()} (`{command} -h` for help)")
            sys.exit(exc.exit_code)
        except typer.Abort:
            err_console.print("aborted", highlight=False)
            sys.exit(1)
        sys.exit(code if isinstance(code, int) else 0)


class App(typer.Typer):
    """The Typer app whose commands are :class:`PlainHelp` commands."""

    def command(self, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("cls", PlainHelp)
        return super().command(*args, **kwargs)


app = App(
    cls=OneLineErrors,
    name="robotctl",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    rich_markup_mode="markdown",
    context_settings={"help_option_names": ["-h", "--help"]},
)
PIPED_WIDTH = 200
"""Columns of the output when it is not a terminal and ``COLUMNS`` is not set."""

console = Console()
err_console = Console(stderr=True)


def console_width(stream: Any) -> int | None:
    """How wide the output on ``stream`` is: ``COLUMNS`` when set, else None (the terminal's) for a terminal,
    else :data:`PIPED_WIDTH`."""
    columns = os.environ.get("COLUMNS", "").strip()
    if columns.isdigit() and int(columns) > 0:
        return int(columns)
    return None if stream.isatty() else PIPED_WIDTH


def fit_consoles() -> None:
    """Set both consoles' width for this invocation (:func:`console_width`; read when a command starts, since
    the environment and the streams are the caller's then)."""
    console.width = console_width(sys.stdout)  # type: ignore[assignment] - None: the terminal's
    err_console.width = console_width(sys.stderr)  # type: ignore[assignment]


EXIT_OK = 0
EXIT_RUN_FAILED = 1
EXIT_ERROR = 2
EXIT_INTERRUPTED = 130

QUIET = typer.Option("--quiet", "-q", help="no progress bar and no tables: only what a script needs")
"""The ``-q`` every command takes."""

JSON = typer.Option("--json", help="machine-readable output on stdout: the same facts as the tables")
"""The ``--json`` of the commands that print tables."""


WIDE = typer.Option("--wide", help="every column in the tables (the default ones fit 80 columns)")
"""The ``--wide`` of the commands that print tables."""

FORCE = typer.Option("--force", help="write into an --out folder (or over an --out file) that already exists")
"""The ``--force`` of the commands that take ``--out``."""

ADDRESS = typer.Option("--address", help="Ray cluster address (backend ray; default: a local Ray)")
"""The ``--address`` of the commands that run on the execution layer (tune, sweep, ik statistics)."""


Backend = StrEnum("Backend", {name.upper(): name for name in BACKENDS.names()})
Backend.__doc__ = (
    "The ``--backend`` choices of tune and sweep: the execution layer's :data:`~robotctl.execution.BACKENDS`."
)


def _version(value: bool) -> None:
    if value:
        from robotctl.version import __version__

        print(f"robotctl {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="print the version and exit")
    ] = False,
) -> None:
    """MuJoCo experiment harness for joint-space control of robot arms.

    Built-in experiments run by name from any folder (`robotctl run compare_setpoint`); `robotctl list`
    names them. Every command takes -q; run, tune, sweep, list, check and ik take --json.
    """


def outcome_code(statuses: Iterable[str]) -> int:
    """The exit code of finished runs by their statuses: :data:`EXIT_RUN_FAILED` when one failed or every
    one diverged, else :data:`EXIT_OK` (no runs: OK)."""
    found = [str(s) for s in statuses]
    if "failed" in found or (found and all(s == "diverged" for s in found)):
        return EXIT_RUN_FAILED
    return EXIT_OK


def error_code(exc: RobotctlError) -> int:
    """The exit code of a library error: :data:`EXIT_RUN_FAILED` for a run that failed (a user law's fault), else
    :data:`EXIT_ERROR` (bad input)."""
    return EXIT_RUN_FAILED if isinstance(exc, RunFailedError) else EXIT_ERROR


def print_json(data: Any) -> None:
    """``data`` as indented JSON on stdout (numpy values and paths converted, NaN as null)."""
    import json

    from robotctl.results import jsonable

    print(json.dumps(jsonable(data), indent=2))


def print_error(message: str) -> None:
    """Print ``error: message`` on stderr, literally: brackets in it (``[x, y, z]``) are not rich markup."""
    err_console.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)


def print_whole(text: str) -> None:
    """``text`` on stdout as one line, literally: a path or a command to copy is never broken (a terminal may
    still wrap it on screen)."""
    console.print(text, highlight=False, markup=False, soft_wrap=True)


def command_line(command: str, spec: str, options: dict[str, Any]) -> list[str]:
    """``robotctl COMMAND SPEC`` with the ``options`` (name -> value, a list for a repeated option; None left out)
    that decide what runs and where: the command that resumes a job."""
    args = ["robotctl", command, spec]
    for name, value in options.items():
        for one in value if isinstance(value, list) else [value]:
            if one is not None:
                args += [f"--{name}", str(one)]
    return args


def print_resume(what: str, command: list[str], folder: Path) -> None:
    """On stderr: ``what; resume with`` and, indented on one line to copy, ``command --resume folder``."""
    import shlex

    err_console.print(
        f"[yellow]{escape(what)}; resume with[/]\n  {escape(shlex.join([*command, '--resume', str(folder)]))}",
        highlight=False,
        soft_wrap=True,  # one line to copy, however long the paths
    )


def fail(message: str, code: int = EXIT_ERROR) -> NoReturn:
    """Print ``error: message`` on stderr (:func:`print_error`) and exit with ``code`` (never returns)."""
    print_error(message)
    raise typer.Exit(code)


def worded(exc: RobotctlError) -> str:
    """The line the CLI prints for a library error: its message, and the flags that can fix it where there are.

    The library's messages name spec fields and values, never a flag; a command words its own
    errors (``--vary``, ``--resume``, ``--site``) before it hands the rest here.
    """
    from robotctl.resume import ResumeError  # loaded here: a command that resumes nothing need not load it

    if isinstance(exc, ForkUnavailableError):
        return f"{exc}; use --workers 1 or --backend ray"
    if isinstance(exc, ResumeError):  # a sweep's or a study's folder
        return f"--resume {exc.folder}: {exc.reason}"
    return str(exc)


def prepare_out(path: Path, *, force: bool, option: str = "--out", file: bool = False) -> Path:
    """``path`` checked and ready for output before any work starts; else :func:`fail` with one line.

    A folder (or with ``file``, a file) that already exists is refused unless ``force``; a path
    that cannot be created or written (a file in the way, no permission, ``/proc``) is refused.
    ``option`` names where the path came from in the message.
    """
    from robotctl.results import prepare_file, prepare_folder

    with _worded(option, file=file):
        return (prepare_file if file else prepare_folder)(path, force=force)


@contextmanager
def reserved_out(path: Path | None, *, force: bool, option: str = "--out") -> Iterator[None]:
    """:func:`prepare_out` of the folder ``path`` around the work that fills it (nothing when None).

    If the work fails before writing anything, the empty folder it would have filled is removed.
    """
    if path is None:
        yield
        return
    from robotctl.results import reserved_folder

    with ExitStack() as stack:
        with _worded(option, file=False):
            stack.enter_context(reserved_folder(path, force=force))
        yield


@contextmanager
def _worded(option: str, *, file: bool) -> Iterator[None]:
    """An :class:`~robotctl.results.OutputError` inside becomes one line naming ``option`` (and --force)."""
    from robotctl.results import OutputError

    try:
        yield
    except OutputError as exc:
        hint = ("; --force overwrites it" if file else "; --force writes into it") if exc.occupied else ""
        fail(f"{option} {exc.path}: {exc.reason}{hint}")


def progress_bar(*columns: ProgressColumn, quiet: bool) -> Progress | PlainProgress:
    """A transient progress bar on stderr: the task's description, a bar, ``columns``, the time remaining.

    ``quiet`` hides it; when stderr is not a terminal, plain lines stand in for it
    (:class:`~robotctl.cli.progress.PlainProgress`). Use as ``with progress_bar(...) as bar:``. (rich's progress
    module is imported here: a command that shows no bar never loads it.)
    """
    if not quiet and not err_console.is_terminal:
        return PlainProgress()
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        *columns,
        TimeRemainingColumn(),
        console=err_console,
        disable=quiet,
        transient=True,
    )


def parse_names(text: str, *, option: str, kind: str, known: Sequence[str]) -> list[str]:
    """A comma list such as ``--method "ga,pso"`` -> ``["ga", "pso"]``, every name one of ``known``.

    Empty -> SpecError "``option`` 'text': expected one or more of ..."; an unknown name ->
    UnknownNameError ("unknown ``kind`` 'x'; known: ..."); a name given twice -> SpecError.
    """
    from robotctl.errors import SpecError, UnknownNameError

    known = [str(k) for k in known]  # a StrEnum's members too
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise SpecError(f"{option} {text!r}: expected one or more of {', '.join(known)}")
    for name in names:
        if name not in known:
            raise UnknownNameError(kind, name, known)
    twice = [n for i, n in enumerate(names) if n in names[:i]]
    if twice:
        raise SpecError(f"{option} {text!r}: {twice[0]!r} is named twice")
    return names


def cell(value: object, digits: int = 4) -> str:
    """A table cell: floats to ``digits`` significant figures (whole numbers as integers), NaN as nan."""
    if isinstance(value, float):
        if value != value:
            return "nan"
        return str(int(value)) if value.is_integer() and abs(value) < 1e12 else f"{value:.{digits}g}"
    return str(value)


LEGEND_WIDTH = 80
"""Columns at most of the lines under a table (its legend and notes), however wide the console."""


@dataclass(frozen=True)
class Column:
    """One column of a :func:`table`: its ``header``, what it means (``legend``, said under the table when the
    column is shown), its alignment, and whether only ``--wide`` shows it."""

    header: str
    legend: str = ""
    justify: Literal["left", "right"] = "right"
    wide: bool = False
    legend_name: str = ""  # the legend's name for it (several columns explained at once), else the header


def table(
    columns: Sequence[Column],
    rows: Sequence[Sequence[Any]],
    *,
    title: str | None = None,
    wide: bool = False,
    notes: Sequence[str | Text] = (),
) -> RenderableType:
    """The one table style of the commands: the ``title`` on a line above; compact, so that the default columns
    fit 80 columns, every cell whole (a cell too wide for a narrow terminal wraps, it is never cut); the legend
    of the shown columns' abbreviations and then ``notes`` under it, one line each.

    ``rows`` hold one cell per column (text, rich markup, or a renderable); ``wide`` shows the
    columns marked ``wide`` too; ``notes`` are plain text (a :class:`~rich.text.Text` for style).
    """
    shown = [i for i, c in enumerate(columns) if wide or not c.wide]
    grid = Table(box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False, collapse_padding=True)
    for i in shown:
        grid.add_column(columns[i].header, justify=columns[i].justify, overflow="fold")
    for row in rows:
        grid.add_row(*(row[i] for i in shown))
    legend = "; ".join(
        f"{columns[i].legend_name or columns[i].header}: {columns[i].legend}" for i in shown if columns[i].legend
    )
    under: list[RenderableType] = [Text(legend, style="dim")] if legend else []
    under += [note if isinstance(note, Text) else Text(note) for note in notes]
    under = [Constrain(u, width=LEGEND_WIDTH) for u in under]
    above = [Text(title, style="bold")] if title else []  # a line of its own: wrapped at the console's width
    return Group(*above, grid, *under) if above or under else grid


def warning_line(message: str) -> Text:
    """``warning: message``, the word in yellow, the message literal (for a table's notes)."""
    return Text.assemble(("warning:", "yellow"), " ", message)
