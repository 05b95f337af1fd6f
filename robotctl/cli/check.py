"""``robotctl check SPEC``: stability conditions, saturation and L2 bounds before anything runs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import RenderableType

from robotctl.cli.app import JSON, QUIET, WIDE, Column, app, cell, console, fail, table, worded
from robotctl.errors import RobotctlError

if TYPE_CHECKING:
    from robotctl.analysis.check import CheckReport

EXIT_FAILED = 1


CONDITION_COLUMNS = (
    Column("controller", justify="left"),
    Column("condition", justify="left"),
    Column("joint", justify="left"),
    Column("quantity", wide=True),
    Column("value"),
    Column("bound", "the relation the value must meet"),
    Column("result", justify="left"),
    Column("note", justify="left", wide=True),
)


def conditions_table(report: CheckReport, *, wide: bool = False) -> RenderableType:
    """Every condition with the numbers on both sides and whether it holds; under the table, what each
    condition compares and the notes of the ones that fail (``wide``: both in the table's own columns)."""
    rows = []
    for c in report.conditions:
        result = "[green]holds[/]" if c.holds else "[bold red]fails[/]"
        rows.append(
            [c.controller, c.name, c.joint or "all", c.quantity, cell(c.lhs), f"{c.relation} {cell(c.rhs)}", result,
             c.note]
        )  # fmt: skip
    notes = []
    if not wide:
        compared = {c.name: f"{c.quantity} {c.relation} {c.bound}" for c in report.conditions}
        notes = [f"{name}: {what}" for name, what in compared.items()]
        notes += [f"{c.controller} {c.name} ({c.joint or 'all'}) fails: {c.note}" for c in report.conditions
                  if not c.holds and c.note]  # fmt: skip
    title = f"{report.spec.name}: conditions on {report.spec.robot.model} (nothing simulated)"
    return table(CONDITION_COLUMNS, rows, title=title, wide=wide, notes=notes)


def bounds_table(report: CheckReport, *, wide: bool = False) -> RenderableType:
    """The L2 index no arm can beat with each controller's gains, beside the paper's figure."""
    columns = (Column("controller", justify="left"), Column("bound (deg)"), Column("paper (deg)"),
               Column("", justify="left"))  # fmt: skip
    rows = []
    for b in report.bounds:
        remark = "[yellow]the paper reports less than any arm allows[/]" if b.paper_below else ""
        rows.append([b.controller, cell(b.l2_deg), "" if b.paper_l2_deg is None else cell(b.paper_l2_deg), remark])
    title = "L2 lower bound (eq. 19, the massless, frictionless limit)"
    return table(columns, rows, title=title, wide=wide)


@app.command()
def check(
    spec: Annotated[Path, typer.Argument(help="YAML experiment spec", dir_okay=False)],
    as_json: Annotated[bool, JSON] = False,
    strict: Annotated[bool, typer.Option("--strict", help="exit 1 when a condition fails")] = False,
    wide: Annotated[bool, WIDE] = False,
    quiet: Annotated[bool, QUIET] = False,
) -> None:
    """Check a spec's gains against its arm before running: stability conditions, saturation, sampling, L2 bounds.

    Computed from the loaded MuJoCo model (mass matrix over the poses the task visits, friction,
    armature, torque limits, gravity over the joint ranges). Exit 0 with the failed conditions
    shown, 1 with --strict when one fails, 2 when the spec is bad.
    """
    from robotctl.analysis.check import check as check_spec

    try:
        report = check_spec(spec)
    except RobotctlError as exc:
        fail(worded(exc))
        return
    if as_json:
        print(json.dumps(report.as_dict(), indent=2))
    elif not quiet:
        console.print(conditions_table(report, wide=wide))
        if report.bounds:
            console.print(bounds_table(report, wide=wide))
        if report.unchecked:
            console.print(f"no known conditions for the structure of: {', '.join(report.unchecked)}")
    if not as_json:
        console.print(report.summary_line(), highlight=False, markup=False, soft_wrap=True)
    if strict and report.failed:
        raise typer.Exit(EXIT_FAILED)
