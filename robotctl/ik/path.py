"""A Cartesian path as a joint reference: the ``cartesian`` task's traversals, converted by IK at the control rate.

The path (:mod:`robotctl.paths`) is sampled at every control tick ``k dt`` and converted sample by
sample (:func:`convert`):

- the first sample is solved from ``q0`` (a damped least-squares descent; when it falls short or
  ends in collision, the ``dls`` method with restarts, preferring the solution nearest ``q0``,
  polished): the arm starts at rest there;
- every later sample is a damped least-squares descent (:class:`~robotctl.ik.dls.DampedLeastSquares`,
  the joint limits as a box, at most ``steps`` steps, on to rounding: :data:`POLISH_STALL`) from the
  previous sample's solution, so the joint path is continuous; a goal orientation adds three rows
  (position and orientation are solved together);
- a sample is *reached* when its residual is within ``tol`` and the pose is collision-free
  (MuJoCo's own collision detection, :class:`~robotctl.ik.collision.Collisions`). A sample that is
  not is marked and the reference holds the closest pose: the descent's answer, or, when that
  collides, the previous sample's pose;
- the joint velocity and acceleration references come from the Jacobian at the solution
  (:class:`~robotctl.end_effector.FrameKinematics`): qdot = J^+ xdot and qddot = J^+ (xddot - Jdot
  qdot), J^+ = J^T (J J^T + mu I)^-1 over the joints IK moves (held joints stay still, mu =
  :data:`~robotctl.ik.dls.MU_FLOOR`); at a sample not reached both are zero (the reference holds).

The conversion runs once, before the run, and is stored in the run folder
(``cartesian_reference.parquet``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from robotctl.end_effector import FrameKinematics
from robotctl.errors import ModelError, RobotctlError, SpecError, UnknownNameError
from robotctl.ik.dls import MU_FLOOR
from robotctl.ik.result import format_point
from robotctl.paths import CartesianReference, Circle, Line, PathMotion, Quintic, Trapezoidal, sample
from robotctl.tasks import PathConversion, SampledMotion, Schedule, Segment

if TYPE_CHECKING:
    from robotctl.ik.solver import IkSolver
    from robotctl.robot import Robot

START_STEPS = 200
"""Damped least-squares steps at most of the first sample's descent from ``q0`` (before restarts are tried)."""

START_DAMPING = 1e-3
"""m^2: the initial damping of the first sample's descent (a step from ``q0`` may be long)."""

SAMPLE_DAMPING = 1e-6
"""m^2: the initial damping of every later sample's descent (a step of one tick's motion)."""

POLISH_STALL = 2
"""A sample's descent goes on to rounding (no tolerance stops it) until this many steps in a row fail to lower the
residual: the joint reference is then the solution to the last bits whatever the floating-point kernels, and the
tolerance only decides whether the sample counts as reached."""


def convert(
    reference: CartesianReference, solver: IkSolver, q0: np.ndarray, *, dt: float, tol: float, steps: int
) -> PathConversion:
    """The joint reference of ``reference`` (``K + 1`` samples ``dt`` s apart) by ``solver``'s IK, from ``q0``.

    The rules are in the module docstring. :class:`SpecError` when the path's first sample cannot be
    reached (the arm would not start on the path).
    """
    robot, dls, free = solver.robot, solver.dls, solver.free
    kinematics = FrameKinematics(robot)
    rows = slice(0, reference.rows)
    count, n = len(reference.position), robot.n_joints
    q, qdot, qddot = np.zeros((count, n)), np.zeros((count, n)), np.zeros((count, n))
    residual_m, residual_rad = np.zeros(count), np.zeros(count)
    reached = np.zeros(count, dtype=bool)
    current = _start(reference, solver, q0, tol=tol)
    try:
        for k in range(count):
            target = reference.position[k]
            dls.orientation = None if reference.quat is None else reference.quat[k]
            if k > 0:
                found, r, _ = dls.descend(current, target, steps=steps, tol=0.0, mu=SAMPLE_DAMPING, stall=POLISH_STALL)
                free_pose = solver.collisions.depth(found) == 0.0
                reached[k] = r <= tol and free_pose
                current = found if free_pose else current
            else:
                reached[k] = True
            e = dls.error(current, target)
            residual_m[k], residual_rad[k] = np.linalg.norm(e[:3]), np.linalg.norm(e[3:])
            q[k] = solver.full(current)
            if reached[k]:
                qdot[k], qddot[k] = _rates(kinematics, q[k], reference, k, free, rows)
    finally:
        dls.orientation = None
    motion = SampledMotion(dt, q, qdot, qddot)
    return PathConversion(motion, residual_m, None if reference.quat is None else residual_rad, reached)


def _start(reference: CartesianReference, solver: IkSolver, q0: np.ndarray, *, tol: float) -> np.ndarray:
    """The free joints of the first sample's solution: a descent from ``q0``, else the ``dls`` method near it."""
    dls, target = solver.dls, reference.position[0]
    goal = None if reference.quat is None else reference.quat[0]
    dls.orientation = goal
    start = np.clip(np.asarray(q0, float)[solver.free], solver.lower, solver.upper)
    found, r, _ = dls.descend(start, target, steps=START_STEPS, tol=0.0, mu=START_DAMPING)
    if r <= tol and solver.collisions.depth(found) == 0.0:
        return found
    result = solver.solve(target, method="dls", tol=tol, near=q0, orientation=goal, seed=0)
    if not result.reached:
        raise SpecError(f"the path's start {format_point(target)} cannot be reached from q0: {result.message}")
    dls.orientation = goal  # the solve put it back to None
    polished, r = dls.refine(result.q[solver.free], target)
    return polished if r <= tol and solver.collisions.depth(polished) == 0.0 else result.q[solver.free]


def _rates(
    kinematics: FrameKinematics,
    q: np.ndarray,
    reference: CartesianReference,
    k: int,
    free: np.ndarray,
    rows: slice,
) -> tuple[np.ndarray, np.ndarray]:
    """qdot = J^+ xdot and qddot = J^+ (xddot - Jdot qdot) at sample ``k`` over the ``free`` joints, ``(n,)`` each."""
    kinematics.pose(q)
    J = kinematics.jacobian()[rows][:, free]
    inverse = J.T @ np.linalg.inv(J @ J.T + MU_FLOOR * np.eye(J.shape[0]))
    qdot, qddot = np.zeros(q.size), np.zeros(q.size)
    qdot[free] = inverse @ reference.velocity[k, rows]
    drift = kinematics.jacobian_dot(qdot)[rows] @ qdot
    qddot[free] = inverse @ (reference.acceleration[k, rows] - drift)
    return qdot, qddot


# --- the cartesian task ----------------------------------------------------------------------


def traversals(task: Any, *, orientation: np.ndarray | None, dt: float) -> list[tuple[PathMotion, float]]:
    """The ``cartesian`` task's traversals (legs, for waypoints) back to back, each with the time it ends (s).

    A line or a circle traversal lasts its timing law's duration rounded up to whole control periods
    (``dt``; at rest for the rest of its last period); waypoint legs take their times. The last
    segment of each traversal ends ``task.hold`` s later (at rest). ``orientation`` (unit quaternion)
    is the held one, None for a free orientation (waypoints with orientations bring their own).
    """
    timing, path = task.timing, task.path
    out: list[tuple[PathMotion, float]] = []
    start = 0.0
    for lap in range(task.repeat):
        back = lap % 2 == 1
        if path.waypoints is not None:
            legs = _legs(path.waypoints, timing, orientation, back=back)
        else:
            if path.line is not None:
                ends = (np.array(path.line.start, float), np.array(path.line.end, float))
                geometry: Line | Circle = Line(*(ends[::-1] if back else ends))
            else:
                c = path.circle
                geometry = Circle(np.array(c.centre, float), float(c.radius), np.array(c.normal, float), c.phase)
            law = _law(timing, geometry.length, duration=timing.duration, speed=timing.speed)
            legs = [(geometry, law, None if orientation is None else (orientation, orientation))]
        for i, (geometry, law, turn) in enumerate(legs):
            end = start + _on_grid(law.duration, dt) + (task.hold if i == len(legs) - 1 else 0.0)
            out.append((PathMotion(geometry, law, start, turn), end))
            start = end
    return out


def _legs(waypoints: Any, timing: Any, orientation: np.ndarray | None, *, back: bool) -> list[tuple]:
    """The legs of a waypoint path (reversed for a traversal back): (line, timing law, orientation turn)."""
    points = [np.array(p, float) for p in waypoints.points]
    times = list(waypoints.times)
    given = waypoints.orientations
    quats = [quaternion(o) for o in given] if given is not None else [orientation] * len(points)
    if back:
        points, quats = points[::-1], quats[::-1]
        times = [times[-1] - t for t in times[::-1]]
    legs = []
    for i in range(len(points) - 1):
        line = Line(points[i], points[i + 1])
        law = _law(timing, line.length, duration=times[i + 1] - times[i], speed=None)
        turn = None if quats[i] is None else (quats[i], quats[i + 1])
        legs.append((line, law, turn))
    return legs


def _law(timing: Any, length: float, *, duration: float | None, speed: float | None) -> Trapezoidal | Quintic:
    """The timing law of one traversal of ``length`` m: by peak ``speed`` (m/s) or ``duration`` (s)."""
    if timing.profile == "quintic":
        return Quintic.peaking(length, speed) if speed is not None else Quintic(length, float(duration))
    if speed is not None:
        return Trapezoidal(length, float(speed), float(timing.accel))
    return Trapezoidal.lasting(length, float(duration), float(timing.accel))


def quaternion(values: Any) -> np.ndarray:
    """An orientation as written in a spec: [w, x, y, z], or [roll, pitch, yaw] (rad, extrinsic X-Y-Z)."""
    from robotctl.ik.solver import goal_quaternion

    return goal_quaternion(values, "dls")


def cartesian_schedule(spec: Any, robot: Robot, q0: np.ndarray) -> Schedule:
    """The :class:`~robotctl.tasks.Schedule` of a ``cartesian`` task on ``robot``, IK started from ``q0`` (rad).

    One segment per traversal (per leg, for waypoints); the arm starts at the IK solution of the
    path's first point. Every error names the spec field.
    """
    from robotctl.ik.solver import IkSolver

    task, where, dt = spec.task, spec.where, spec.sim.control_dt
    try:
        solver = IkSolver(robot, fixed=task.ik.fix)
    except (SpecError, UnknownNameError) as exc:
        raise SpecError(f"{where}: task.ik.fix: {exc}") from None
    except ModelError as exc:
        raise SpecError(f"{where}: {exc.field or 'task'}: {exc}") from None
    times = task.path.waypoints.times if task.path.waypoints is not None else []
    for field, values in (("task.path.waypoints.times", times), ("task.hold", [task.hold])):
        off = [t for t in values if abs(t / dt - round(t / dt)) > 1e-9 * max(1.0, t / dt)]
        if off:
            raise SpecError(f"{where}: {field}: {off[0]:g} s is not a whole number of control periods ({dt:g} s)")
    held = None
    if task.orientation == "held":
        held = FrameKinematics(robot).pose(q0)[1]
    elif task.orientation != "free":
        held = quaternion(task.orientation)
    try:
        pieces = traversals(task, orientation=held, dt=dt)
    except RobotctlError as exc:
        raise SpecError(f"{where}: task.timing: {exc}") from None
    motions, ends = [m for m, _ in pieces], [end for _, end in pieces]
    times = np.arange(round(ends[-1] / dt) + 1) * dt
    reference = sample(motions, ends, times)
    try:
        conversion = convert(reference, solver, q0, dt=dt, tol=task.ik.tol, steps=task.ik.steps)
    except SpecError as exc:
        raise SpecError(f"{where}: task.path: {exc}") from None
    q = conversion.motion.q
    starts = [m.start for m in motions]
    segments = tuple(
        Segment(a, b, q[round(b / dt)], motion=conversion.motion, path=m)
        for m, a, b in zip(motions, starts, ends, strict=True)
    )
    missed = int((~conversion.reached).sum())
    warnings = (f"{missed} of {len(times)} path samples not reached (the reference holds the closest pose)",)
    return Schedule(q[0], segments, warnings if missed else (), conversion=conversion)


def _on_grid(duration: float, dt: float) -> float:
    """``duration`` rounded up to whole control periods, s."""
    return math.ceil(duration / dt - 1e-9) * dt
