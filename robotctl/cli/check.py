"""``robotctl check SPEC``: what each controller will do on the simulated arm, and why, before anything runs."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import RenderableType

from robotctl.cli.app import (
    JSON,
    QUIET,
    WIDE,
    Column,
    app,
    cell,
    console,
    error_code,
    fail,
    print_json,
    table,
    worded,
)
from robotctl.errors import RobotctlError

if TYPE_CHECKING:
    from robotctl.analysis.check import CheckReport
    from robotctl.analysis.design import GainDesign

EXIT_FAILED = 1

OUTCOME_STYLE = {"can_settle": "green", "stable": "green", "will_not_settle": "yellow", "unstable": "bold red"}
KIND_STYLE = {"prediction": "bold", "information": "", "explanation": "dim"}
KIND_SHORT = {"prediction": "pred", "information": "info", "explanation": "expl"}
"""A condition's kind as the 80-column table writes it (``--wide``: in full)."""

PREDICTION_COLUMNS = (
    Column("controller", justify="left"),
    Column("prediction", justify="left"),
    Column("radius", "the largest spectral radius of the sampled loop at a goal (< 1: stable)"),
    Column("slowest mode at the goal", justify="left"),
    Column("why", justify="left", wide=True),
)


def predictions_table(report: CheckReport, *, wide: bool = False) -> RenderableType:
    """One row per controller: the outcome, the largest spectral radius at a goal, the slowest mode; why (under the
    table, or a column with ``wide``)."""
    rows, notes = [], []
    for p in report.predictions.values():
        goals = [x for x in p.poses if x.pose.goal] or p.poses
        worst = max(goals, key=lambda x: x.radius)
        style = OUTCOME_STYLE.get(p.outcome, "white")
        why = "; ".join(p.reasons)
        rows.append([p.controller, f"[{style}]{p.outcome.replace('_', ' ')}[/]", cell(worst.radius, 6),
                     worst.slowest.describe(), why])  # fmt: skip
        if why and not wide:
            notes.append(f"{p.controller}: {why}")
    title = f"{report.spec.name}: what each controller will do on {report.spec.robot.model}"
    return table(PREDICTION_COLUMNS, rows, title=title, wide=wide, notes=notes)


CONDITION_COLUMNS = (
    Column("controller", justify="left"),
    Column(
        "kind",
        "pred: a prediction rests on it; info: information; expl: an explanation (idealised arms)",
        justify="left",
    ),  # fmt: skip
    Column("condition", justify="left"),
    Column("joint", justify="left"),
    Column("quantity", justify="left", wide=True),
    Column("value"),
    Column("bound", "the relation the value is held to"),
    Column("result", justify="left"),
    Column("note", justify="left", wide=True),
)


def conditions_table(report: CheckReport, *, wide: bool = False) -> RenderableType:
    """Every condition: its kind, both sides with their numbers, and whether it holds; under the table what each
    condition compares and the notes of those that do not hold (``wide``: both in columns of their own)."""
    rows = []
    for c in report.conditions:
        result = "[green]holds[/]" if c.holds else ("[bold red]fails[/]" if c.kind == "prediction" else "[yellow]no[/]")
        name = c.kind if wide else KIND_SHORT.get(c.kind, c.kind)
        kind = f"[{KIND_STYLE[c.kind]}]{name}[/]" if KIND_STYLE[c.kind] else name
        rows.append([c.controller, kind, c.name, c.joint or "all", c.quantity, cell(c.lhs),
                     f"{c.relation} {cell(c.rhs)}", result, c.note])  # fmt: skip
    notes = []
    if not wide:
        compared = {c.name: f"{c.quantity} {c.relation} {c.bound}" for c in report.conditions}
        notes = [f"{name}: {what}" for name, what in compared.items()]
        notes += [f"{c.controller} {c.name} ({c.joint or 'all'}): {c.note}" for c in report.conditions
                  if not c.holds and c.note]  # fmt: skip
    title = "conditions (prediction: what it rests on; information; explanation: idealised arms)"
    return table(CONDITION_COLUMNS, rows, title=title, wide=wide, notes=notes)


def massless_table(report: CheckReport, *, wide: bool = False) -> RenderableType:
    """The massless L2 figure of each controller's gains, beside the paper's figure."""
    columns = (Column("controller", justify="left"), Column("massless L2 (deg)"), Column("paper (deg)"),
               Column("", justify="left"))  # fmt: skip
    rows = []
    for b in report.massless:
        remark = "[yellow]the paper reports less[/]" if b.paper_below else ""
        rows.append([b.controller, cell(b.l2_deg), "" if b.paper_l2_deg is None else cell(b.paper_l2_deg), remark])
    title = "massless L2 (eq. 19 of each joint alone, massless and frictionless: not a bound for an arm)"
    return table(columns, rows, title=title, wide=wide)


def design_table(design: GainDesign, *, wide: bool = False) -> RenderableType:
    """One controller's designed gains: per joint its bandwidth and what set it, the gains, and what the model says."""
    columns = [
        Column("joint", justify="left"),
        Column("Hz", "the closed-loop bandwidth"),
        Column("set by", justify="left"),
        *(Column(g) for g in design.gains),
        Column("clips ms", "how long the modelled step clips the torque"),
        Column("rest deg", "where dry friction can hold the joint from the goal, at most"),
        Column("band deg", "the settling band"),
    ]
    rows = []
    for j, joint in enumerate(design.joints):
        gains = [cell(values[j]) for values in design.gains.values()]
        rows.append([joint.joint, cell(joint.bandwidth_hz), joint.limited_by, *gains, cell(joint.saturation_ms),
                     cell(joint.rest_band_deg), cell(joint.band_deg)])  # fmt: skip
    return table(columns, rows, title=f"{design.label} ({design.kind}): gains designed from the model", wide=wide)


def _print_designs(spec: Path, *, as_json: bool, quiet: bool, wide: bool) -> None:
    """``--design``: the designed gains of every ``gains: auto`` controller; nothing runs."""
    from robotctl.analysis.design import GAIN_MARGIN, designed_spec
    from robotctl.build import load

    try:
        _, designs = designed_spec(load(spec))
    except RobotctlError as exc:
        fail(worded(exc), error_code(exc))
        return
    if as_json:
        print_json([d.as_dict() for d in designs.values()])
        return
    if not designs:
        console.print("no controller of the spec says gains: auto; nothing to design", highlight=False)
        return
    for design in designs.values():
        if not quiet:
            console.print(design_table(design, wide=wide))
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
    wide: Annotated[bool, WIDE] = False,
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
        _print_designs(spec, as_json=as_json, quiet=quiet, wide=wide)
        return
    try:
        report = check_spec(spec)
    except RobotctlError as exc:
        fail(worded(exc), error_code(exc))
        return
    if as_json:
        print_json(report.as_dict())
    elif not quiet:
        console.print(predictions_table(report, wide=wide))
        console.print(conditions_table(report, wide=wide))
        if report.massless:
            console.print(massless_table(report, wide=wide))
    if not as_json:
        console.print(report.summary_line(), highlight=False, markup=False, soft_wrap=True)
    if strict and report.doubtful:
        raise typer.Exit(EXIT_FAILED)
