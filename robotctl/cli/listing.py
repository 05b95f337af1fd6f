"""``robotctl list``: the built-in robots, controllers and task kinds."""

from __future__ import annotations

from rich.table import Table

from robotctl.cli import app, console


@app.command("list")
def list_names() -> None:
    """List the built-in robots, controllers and task kinds."""
    from robotctl.control import CONTROLLERS
    from robotctl.optim import OPTIMIZERS
    from robotctl.resources import MJCF_DIR
    from robotctl.robot import BUILTIN_ROBOTS

    table = Table(title="robotctl registry")
    table.add_column("kind")
    table.add_column("name")
    table.add_column("details")
    for name in BUILTIN_ROBOTS:
        table.add_row("robot", name, str((MJCF_DIR / name / "scene.xml").relative_to(MJCF_DIR.parent)))
    for name in CONTROLLERS.names():
        cls = CONTROLLERS.get(name)
        table.add_row("controller", name, f"gains {', '.join(cls.gain_names)}: {cls.description}")
    table.add_row("task", "setpoint", "q0 -> q_d, held for duration s")
    table.add_row("task", "random_setpoints", r"count set-points in \[low, high], each held hold s")
    table.add_row("task", "ik_waypoints", "Cartesian targets solved by IK, each reached and held hold s")
    for name in OPTIMIZERS.names():
        table.add_row("optimiser", name, "robotctl tune --method / robotctl ik --method")
    table.add_row("ik method", "dls", "damped least squares on MuJoCo's site Jacobian (robotctl ik only)")
    console.print(table)
