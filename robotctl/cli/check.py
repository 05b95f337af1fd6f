"""``robotctl check SPEC``: stability conditions, saturation and L2 bounds before anything runs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table

from robotctl.cli.app import JSON, QUIET, app, cell, console, fail, worded
from robotctl.errors import RobotctlError

if TYPE_CHECKING:
    from robotctl.analysis.check import CheckReport
    from robotctl.analysis.design import GainDesign

EXIT_FAILED = 1


def conditions_table(report: CheckReport) -> Table:
    """Every condition: both sides with their numbers, and whether it holds."""
    table = Table(title=f"{report.spec.name}: conditions on {report.spec.robot.model} (nothing simulated)")
    for header in ("controller", "condition", "joint", "value", "", "bound", "result", "note"):
        table.add_column(header, justify="right" if header in ("value", "bound") else "left")
    for c in report.conditions:
        result = "[green]holds[/]" if c.holds else "[bold red]fails[/]"
        table.add_row(
            c.controller, c.name, c.joint or "all", f"{c.quantity} = {cell(c.lhs)}", c.relation,
            f"{c.bound} = {cell(c.rhs)}", result, c.note,
        )  # fmt: skip
    return table


def bounds_table(report: CheckReport) -> Table:
    """The L2 index no arm can beat with each controller's gains, beside the paper's figure."""
    table = Table(title="L2 lower bound (eq. 19, the massless, frictionless limit)")
    for header in ("controller", "bound (deg)", "paper (deg)", ""):
        table.add_column(header, justify="left" if header in ("controller", "") else "right")
    for b in report.bounds:
        remark = "[yellow]the paper reports less than any arm allows[/]" if b.paper_below else ""
        table.add_row(b.controller, cell(b.l2_deg), "" if b.paper_l2_deg is None else cell(b.paper_l2_deg), remark)
    return table


def design_table(design: GainDesign) -> Table:
    """One controller's designed gains: per joint its bandwidth and what set it, the gains, and what the model says."""
    table = Table(title=f"{design.label} ({design.kind}): gains designed from the model")
    headers = ["joint", "bandwidth (Hz)", "set by", *design.gains, "clips (ms)", "rest band (deg)", "band (deg)"]
    for header in headers:
        table.add_column(header, justify="left" if header in ("joint", "set by") else "right")
    for j, joint in enumerate(design.joints):
        gains = [cell(values[j]) for values in design.gains.values()]
        table.add_row(joint.joint, cell(joint.bandwidth_hz), joint.limited_by, *gains, cell(joint.saturation_ms),
                      cell(joint.rest_band_deg), cell(joint.band_deg))  # fmt: skip
    return table


def _print_designs(spec: Path, *, as_json: bool, quiet: bool) -> None:
    """``--design``: the designed gains of every ``gains: auto`` controller; nothing runs."""
    from robotctl.analysis.design import GAIN_MARGIN, designed_spec
    from robotctl.spec import load_spec

    try:
        _, designs = designed_spec(load_spec(spec))
    except RobotctlError as exc:
        fail(worded(exc))
        return
    if as_json:
        print(json.dumps([d.as_dict() for d in designs.values()], indent=2))
        return
    if not designs:
        console.print("no controller of the spec says gains: auto; nothing to design", highlight=False)
        return
    for design in designs.values():
        if not quiet:
            console.print(design_table(design))
        stable = "stable" if design.stability < 1.0 else "NOT stable"
        console.print(
            f"{design.label}: the loop with every gain times {GAIN_MARGIN:g} is {stable} (measure "
            f"{design.stability:.3g} < 1)", highlight=False,
        )  # fmt: skip
        for note in design.notes:
            console.print(f"[yellow]{design.label}: {note}[/]", highlight=False, soft_wrap=True)


@app.command()
def check(
    spec: Annotated[Path, typer.Argument(help="YAML experiment spec", dir_okay=False)],
    as_json: Annotated[bool, JSON] = False,
    strict: Annotated[bool, typer.Option("--strict", help="exit 1 when a condition fails")] = False,
    quiet: Annotated[bool, QUIET] = False,
    design: Annotated[
        bool, typer.Option("--design", help="print the gains designed for each 'gains: auto' controller, and stop")
    ] = False,
) -> None:
    """Check a spec's gains against its arm before running: stability conditions, saturation, sampling, L2 bounds.

    Computed from the loaded MuJoCo model (mass matrix over the poses the task visits, friction,
    armature, torque limits, gravity over the joint ranges). Exit 0 with the failed conditions
    shown, 1 with --strict when one fails, 2 when the spec is bad. The gains of a controller that says
    gains: auto are designed first (--design prints them, and why, without the check).
    """
    from robotctl.analysis.check import check as check_spec

    if design:
        _print_designs(spec, as_json=as_json, quiet=quiet)
        return
    try:
        report = check_spec(spec)
    except RobotctlError as exc:
        fail(worded(exc))
        return
    if as_json:
        print(json.dumps(report.as_dict(), indent=2))
    elif not quiet:
        console.print(conditions_table(report))
        if report.bounds:
            console.print(bounds_table(report))
        if report.unchecked:
            console.print(f"no known conditions for the structure of: {', '.join(report.unchecked)}")
    if not as_json:
        console.print(report.summary_line(), highlight=False, markup=False, soft_wrap=True)
    if strict and report.failed:
        raise typer.Exit(EXIT_FAILED)
