"""``robotctl check SPEC``: what each controller will do on the simulated arm, and why, before anything runs."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table

from robotctl.cli.app import JSON, QUIET, app, cell, console, fail, print_json, worded
from robotctl.errors import RobotctlError

if TYPE_CHECKING:
    from robotctl.analysis.check import CheckReport
    from robotctl.analysis.design import GainDesign

EXIT_FAILED = 1

OUTCOME_STYLE = {"can_settle": "green", "stable": "green", "will_not_settle": "yellow", "unstable": "bold red"}
KIND_STYLE = {"prediction": "bold", "information": "", "explanation": "dim"}


def predictions_table(report: CheckReport) -> Table:
    """One row per controller: the outcome, the largest spectral radius at a goal, and why."""
    table = Table(title=f"{report.spec.name}: what each controller will do on {report.spec.robot.model}")
    for header in ("controller", "prediction", "spectral radius", "slowest mode at the goal", "why"):
        table.add_column(header, justify="right" if header == "spectral radius" else "left")
    for p in report.predictions.values():
        goals = [x for x in p.poses if x.pose.goal] or p.poses
        worst = max(goals, key=lambda x: x.radius)
        style = OUTCOME_STYLE.get(p.outcome, "white")
        table.add_row(p.controller, f"[{style}]{p.outcome.replace('_', ' ')}[/]", cell(worst.radius, 6),
                      worst.slowest.describe(), "; ".join(p.reasons))  # fmt: skip
    return table


def conditions_table(report: CheckReport) -> Table:
    """Every condition: its kind, both sides with their numbers, and whether it holds."""
    table = Table(title="conditions (prediction: what it rests on; information; explanation: idealised arms)")
    for header in ("controller", "kind", "condition", "joint", "value", "", "bound", "result", "note"):
        table.add_column(header, justify="right" if header in ("value", "bound") else "left")
    for c in report.conditions:
        result = "[green]holds[/]" if c.holds else ("[bold red]fails[/]" if c.kind == "prediction" else "[yellow]no[/]")
        kind = f"[{KIND_STYLE[c.kind]}]{c.kind}[/]" if KIND_STYLE[c.kind] else c.kind
        table.add_row(
            c.controller, kind, c.name, c.joint or "all", f"{c.quantity} = {cell(c.lhs)}", c.relation,
            f"{c.bound} = {cell(c.rhs)}", result, c.note,
        )  # fmt: skip
    return table


def massless_table(report: CheckReport) -> Table:
    """The massless L2 figure of each controller's gains, beside the paper's figure."""
    table = Table(title="massless L2 (eq. 19 of each joint alone, massless and frictionless: not a bound for an arm)")
    for header in ("controller", "massless L2 (deg)", "paper (deg)", ""):
        table.add_column(header, justify="left" if header in ("controller", "") else "right")
    for b in report.massless:
        remark = "[yellow]the paper reports less[/]" if b.paper_below else ""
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
        print_json([d.as_dict() for d in designs.values()])
        return
    if not designs:
        console.print("no controller of the spec says gains: auto; nothing to design", highlight=False)
        return
    for design in designs.values():
        if not quiet:
            console.print(design_table(design))
        stable, side = ("stable", "<") if design.stability < 1.0 else ("NOT stable", ">=")
        console.print(
            f"{design.label}: the loop with every gain times {GAIN_MARGIN:g} is {stable} (spectral radius "
            f"{design.stability:.4f} {side} 1)", highlight=False,
        )  # fmt: skip
        for note in design.notes:
            console.print(f"[yellow]{design.label}: {note}[/]", highlight=False, soft_wrap=True)


@app.command()
def check(
    spec: Annotated[Path, typer.Argument(help="YAML experiment spec", dir_okay=False)],
    as_json: Annotated[bool, JSON] = False,
    strict: Annotated[
        bool, typer.Option("--strict", help="exit 1 when a controller is not predicted to settle (or stay stable)")
    ] = False,
    quiet: Annotated[bool, QUIET] = False,
    design: Annotated[
        bool, typer.Option("--design", help="print the gains designed for each 'gains: auto' controller, and stop")
    ] = False,
) -> None:
    """Predict what each controller of a spec will do on its arm before running: unstable, will not settle, can settle.

    From the loaded MuJoCo model: the sampled loop the engine runs, linearised at the task's poses
    (MuJoCo's transition Jacobians over the physics steps of a tick, zero-order hold, encoders,
    backward-difference velocity, delay, the law's own Jacobian), its spectral radius and modes;
    where dry friction lets each joint rest; a model of each set-point segment read by the verdicts'
    rules. Exit 0 with the predictions shown, 1 with --strict when a controller is not predicted to
    settle (on a moving reference: to stay stable), 2 when the spec is bad. The gains of a controller
    that says gains: auto are designed first (--design prints them, and why, without the check).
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
        print_json(report.as_dict())
    elif not quiet:
        console.print(predictions_table(report))
        console.print(conditions_table(report))
        if report.massless:
            console.print(massless_table(report))
    if not as_json:
        console.print(report.summary_line(), highlight=False, markup=False, soft_wrap=True)
    if strict and report.doubtful:
        raise typer.Exit(EXIT_FAILED)
