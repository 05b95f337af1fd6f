"""Cartesian targets: the targets file, inline targets, Table 5, and the ``ik_waypoints`` schedule.

A target is a point (x, y, z) in m, world frame. A targets file is YAML::

    targets: {A: [0.11, 0.25, 0.14], ...}    # or a list of [x, y, z] (named T1, T2, ...)
    frame: world                             # optional; only world
    units: m                                 # optional; only m
    robot: amiri_5dof                        # optional; description and source too
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robotctl.errors import ModelError, SpecError, UnknownNameError
from robotctl.ik.result import IN_COLLISION, LIMITS, NOT_CONVERGED, UNREACHABLE, format_point
from robotctl.notation import parse_number
from robotctl.resources import CONFIGS_DIR

if TYPE_CHECKING:
    from robotctl.ik.solver import IkSolver
    from robotctl.robot import Robot
    from robotctl.tasks import Schedule

TABLE5_TARGETS = CONFIGS_DIR / "table5_targets.yaml"
"""The nine targets of the second paper's Table 5 (world frame, m)."""

_FILE_KEYS = {"targets", "description", "frame", "units", "robot", "source"}


def load_targets(path: str | Path) -> dict[str, np.ndarray]:
    """A targets file: YAML ``targets:`` mapping name -> [x, y, z] (m, world), or a list of points."""
    from robotctl.plain_yaml import read_yaml  # yaml: only when a file is read

    path = Path(path)
    data = read_yaml(path, what="targets")
    if not isinstance(data, dict) or "targets" not in data:
        raise SpecError(f"{path}: expected a mapping with a `targets:` key (name: [x, y, z] in m)")
    unknown = sorted(set(data) - _FILE_KEYS)
    if unknown:
        raise SpecError(f"{path}: {unknown[0]}: unknown key")
    if data.get("frame", "world") != "world" or data.get("units", "m") != "m":
        raise SpecError(f"{path}: targets must be in the world frame, in m (frame: world, units: m)")
    return parse_targets(data["targets"], where=f"{path}: targets")


def targets_robot(path: str | Path) -> str | None:
    """The ``robot:`` a targets file names, if any."""
    from robotctl.plain_yaml import read_yaml

    data = read_yaml(Path(path), what="targets")
    name = data.get("robot") if isinstance(data, dict) else None
    return str(name) if name else None


def parse_targets(raw: Any, *, where: str) -> dict[str, np.ndarray]:
    """Targets given as a mapping name -> [x, y, z] or a list of [x, y, z] (named T1, T2, ...).

    ``where`` starts every error message (a file and key, a spec field, a CLI flag).
    """
    if isinstance(raw, list):
        raw = {f"T{i + 1}": p for i, p in enumerate(raw)}
    if not isinstance(raw, dict) or not raw:
        raise SpecError(f"{where}: expected a non-empty mapping name: [x, y, z] or a list of [x, y, z]")
    out: dict[str, np.ndarray] = {}
    for name, point in raw.items():
        try:
            if not isinstance(point, list | tuple) or len(point) != 3:
                raise ValueError("expected [x, y, z]")
            xyz = np.array([parse_number(v) if isinstance(v, str) else float(v) for v in point], float)
            if isinstance(point[0], bool) or not np.isfinite(xyz).all():
                raise ValueError("expected three finite numbers")
        except (TypeError, ValueError, OverflowError) as exc:
            raise SpecError(f"{where}.{name}: {exc}, got {point!r}") from None
        out[str(name)] = xyz
    return out


def waypoint_schedule(spec: Any, robot: Robot, q0: np.ndarray, *, seed: int) -> Schedule:
    """The :class:`~robotctl.tasks.Schedule` of an ``ik_waypoints`` task: every target solved first.

    Each target is solved with the task's ``ik`` settings, seeded from ``seed`` (the task's IK seed,
    :class:`robotctl.build.Seeds`) through a numpy SeedSequence, one seed per target, preferring the solution nearest
    the previous waypoint's (``q0`` for the first). A target the arm cannot reach (verdict
    ``unreachable`` or ``limits``) or reaches only in collision (``in_collision``) is left out with
    a warning in ``Schedule.warnings``; one the method fell short of (``not_converged``) is kept
    with its best attempt and a warning.
    """
    from robotctl.seeds import derived_seeds
    from robotctl.tasks import waypoints

    task, where = spec.task, spec.where
    settings = task.ik
    points = _task_points(spec)
    solver = _task_solver(spec, robot)
    q_points, targets, infos, warnings, skipped = [], [], [], [], []
    previous = q0
    for (name, point), s in zip(points.items(), derived_seeds(seed, len(points)), strict=True):
        try:
            res = solver.solve(
                point,
                method=settings.method,
                seed=s,
                tol=settings.tol,
                refine=settings.refine,
                attempts=settings.attempts,
                options=settings.options,
                near=previous,
            )
        except SpecError as exc:
            raise SpecError(f"{where}: task.ik: {exc}") from None
        if res.verdict in (UNREACHABLE, LIMITS, IN_COLLISION):
            warnings.append(f"target {name} skipped, {res.message}")
            skipped.append(name)
            continue
        if res.verdict == NOT_CONVERGED:
            warnings.append(f"target {name}: {res.message}; its best attempt is used")
        q_points.append(res.q)
        previous = res.q
        targets.append(point)
        infos.append(
            {"target": name, "target_xyz": format_point(point), "ik_residual_m": res.residual, "ik_time_s": res.time_s}
        )
    if not q_points:
        raise SpecError(f"{where}: task.targets: no target can be reached: {'; '.join(warnings)}")
    return waypoints(
        q0,
        np.array(q_points),
        hold=task.hold,
        transition=task.transition,
        targets=targets,
        infos=infos,
        warnings=warnings,
        skipped=skipped,
    )


def _task_points(spec: Any) -> dict[str, np.ndarray]:
    """The task's targets: Table 5 if unset, a file (relative to the spec), or inline points."""
    targets = spec.task.targets
    if targets is None:
        return load_targets(TABLE5_TARGETS)
    if isinstance(targets, str):
        return load_targets(spec.resolve_path(targets))
    return parse_targets(targets, where=f"{spec.where}: task.targets")


def _task_solver(spec: Any, robot: Robot) -> IkSolver:
    """The solver of the task's robot with ``task.ik.fix`` held; its errors name the spec field."""
    from robotctl.ik.solver import IkSolver

    try:
        return IkSolver(robot, fixed=spec.task.ik.fix)
    except (SpecError, UnknownNameError) as exc:
        raise SpecError(f"{spec.where}: task.ik.fix: {exc}") from None
    except ModelError as exc:
        raise SpecError(f"{spec.where}: {exc.field or 'task'}: {exc}") from None
