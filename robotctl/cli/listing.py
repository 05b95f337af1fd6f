"""``robotctl list``: what is built in, as a table, names (``-q``) or JSON (``--json``)."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.markup import escape

from robotctl.cli.app import JSON, QUIET, Column, app, console, fail, print_json, table
from robotctl.errors import RobotctlError

TASKS = {
    "setpoint": "q0 -> q_d, held for duration s",
    "random_setpoints": "count set-points drawn in [low, high], each held hold s",
    "ik_waypoints": "Cartesian targets solved by IK, each reached and held hold s",
    "trajectory": "track per-joint sinusoids for duration s, or minimum-jerk moves through joint waypoints",
    "cartesian": "the end effector follows a line, circle or waypoints, converted to joints by IK at every tick",
}
"""The task kinds of a spec's ``task.kind``, in brief."""


def registry_rows() -> list[dict[str, str]]:
    """Every built-in thing as ``{kind, name, details}``: robots, experiments, controllers, tasks, optimisers."""
    from robotctl.control import CONTROLLERS
    from robotctl.control.loading import controller_class, controller_entry_points
    from robotctl.optim import OPTIMISERS
    from robotctl.plain_yaml import read_yaml
    from robotctl.resources import built_in_experiments
    from robotctl.robot import BUILTIN_ROBOTS, model_defaults, robot_path

    rows = []
    for n in BUILTIN_ROBOTS:
        description = model_defaults(robot_path(n))["description"]
        rows.append(
            {"kind": "robot", "name": n, "details": f"mjcf/{n}/scene.xml" + (f": {description}" * bool(description))}
        )
    for name, path in built_in_experiments().items():
        description = (read_yaml(path) or {}).get("description", "")
        rows.append({"kind": "experiment", "name": name, "details": f"configs/{path.name}: {description}"})
    for name in CONTROLLERS.names():
        rows.append({"kind": "controller", "name": name, "details": controller_details(CONTROLLERS.get(name))})
    for name, ep in controller_entry_points().items():
        if name in CONTROLLERS:
            details = f"entry point {ep.value}: not used, the registered {name} comes first"
        else:
            try:
                details = f"entry point {ep.value}: {controller_details(controller_class(name))}"
            except RobotctlError as exc:
                details = f"entry point {ep.value}: unusable: {exc}"
        rows.append({"kind": "controller", "name": name, "details": details})
    rows += [{"kind": "task", "name": name, "details": details} for name, details in TASKS.items()]
    for name in OPTIMISERS.names():
        rows.append({"kind": "optimiser", "name": name, "details": "robotctl tune --method / robotctl ik --method"})
    rows.append(
        {"kind": "ik method", "name": "dls", "details": "damped least squares on MuJoCo's site Jacobian (robotctl ik)"}
    )
    rows.append(
        {
            "kind": "ik method",
            "name": "auto",
            "details": "dls with restarts, a short swarm when they fail (robotctl ik)",
        }
    )
    return rows


def controller_details(cls: type) -> str:
    """A controller class in brief: its gains, its law, and the context fields it asks for."""
    needs = f" (needs {', '.join(sorted(cls.needs))})" if cls.needs else ""
    return f"gains {', '.join(cls.gain_names)}: {cls.description}{needs}"


@app.command("list")
def list_names(
    robot: Annotated[
        str | None,
        typer.Option("--robot", help="describe this model instead (built-in name or MJCF path): joints, sites, keys"),
    ] = None,
    as_json: Annotated[bool, JSON] = False,
    quiet: Annotated[bool, QUIET] = False,
) -> None:
    """List what is built in: robots, experiments, controllers, task kinds, optimisers and IK methods.

    One row each, with its kind, its name and details: a robot's MJCF file; an experiment's spec
    file and description (run it by name: `robotctl run compare_setpoint`); a controller's gain
    names and law; what a task kind does; which commands take an optimiser. -q prints `kind name`
    lines; --json a list of {kind, name, details}. With --robot MODEL: that model's controlled
    joints (actuator, limits, torque limit), its sites (the end-effector marked) and keyframes;
    -q prints `kind<TAB>name` lines (joint, site, keyframe), --json one mapping.
    """
    if robot is not None:
        _describe(robot, as_json=as_json, quiet=quiet)
        return
    rows = registry_rows()
    if as_json:
        print_json(rows)
        return
    if quiet:
        for row in rows:
            print(f"{row['kind']}\t{row['name']}")
        return
    columns = [Column(c, justify="left") for c in ("kind", "name", "details")]
    cells = [[escape(row[c]) for c in ("kind", "name", "details")] for row in rows]
    console.print(table(columns, cells, title="robotctl: built in"), highlight=False)


def _describe(model: str, *, as_json: bool, quiet: bool) -> None:
    """``list --robot MODEL``: the model's joints, sites and keyframes (a table, names or JSON)."""
    from robotctl.model_info import describe_model

    try:
        info = describe_model(model)
    except RobotctlError as exc:
        fail(f"--robot: {exc}")
    if as_json:
        print_json(info)
        return
    if quiet:
        other = [j["name"] for j in info["other_joints"]]
        lines = [("joint", [j["name"] for j in info["joints"]]), ("other_joint", other), ("site", info["sites"])]
        lines += [("end_effector", [f"{info['end_effector']['kind']} {info['end_effector']['name']}"])]
        lines += [("keyframe", list(info["keyframes"]))]
        for kind, names in lines:
            for name in names:
                print(f"{kind}\t{name}")
        return
    columns = [Column(c, justify="left") for c in ("joint", "actuator", "range (rad)", "torque limit (Nm)")]
    cells = []
    for j in info["joints"]:
        lo, hi = j["lower"], j["upper"]
        span = "unlimited" if lo is None else f"[{lo:.6g}, {hi:.6g}]"
        limit = "none" if j["torque_limit_nm"] is None else f"{j['torque_limit_nm']:.6g} ({j['torque_limit_from']})"
        cells.append([escape(c) for c in (j["name"], f"{j['actuator']} ({j['kind']})", span, limit)])
    console.print(f"{info['robot']}: {info['path']}", highlight=False, markup=False, soft_wrap=True)
    console.print(table(columns, cells, title="controlled joints"), highlight=False)
    console.print(f"end effector: {info['end_effector']['description']}", highlight=False, markup=False, soft_wrap=True)
    console.print(f"sites: {', '.join(info['sites']) or 'none'}", highlight=False, markup=False, soft_wrap=True)
    if info["other_joints"]:
        other = ", ".join(
            f"{j['name']} ({j['type']}, {'passive' if j['held_by'] is None else 'held by ' + j['held_by']})"
            for j in info["other_joints"]
        )
        console.print(f"other joints: {other}", highlight=False, markup=False, soft_wrap=True)
    for name, q in info["keyframes"].items():
        pose = ", ".join(f"{k} {v:.6g}" for k, v in q.items())
        console.print(f"keyframe {name}: {pose}", highlight=False, markup=False, soft_wrap=True)
    if not info["keyframes"]:
        console.print("keyframes: none", highlight=False, markup=False)
    if info["needs"]:
        console.print(
            f"servos drive these joints: a spec needs robot: {{{info['needs']}}}", highlight=False, markup=False
        )
