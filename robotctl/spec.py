"""YAML experiment spec -> typed, validated :class:`Spec`.

A spec names a robot, the simulation timing, the sensor model, a task, one or more controllers
and the outputs. Units: angles in rad, times in s, gains in the controller's own units (Nm/rad,
Nm s/rad, ...). Numbers may be written as arithmetic on ``pi`` (``pi/4``, ``-0.5*pi``); a
per-joint vector may be given as one number, which is then used for every joint.

Every problem of a spec is found in one pass and reported together, so that a spec is never
fixed in rounds. Checking happens in two stages, both before anything runs:

1. the schema (:func:`spec_from_dict`, :func:`load_spec`): types, unknown keys (with the nearest
   known key), signs, timing; pydantic reports every field it rejects;
2. the checks against the loaded model (:func:`robotctl.build.build`): vector lengths, keyframes
   and joint names, the gains each law declares, the task on the tick grid and within the joint
   limits, sites.

Both stages collect into one :class:`~robotctl.errors.Problems` and raise one
:class:`~robotctl.errors.SpecProblems`, a problem per line (``<field>: <what is wrong>``). When the
schema fails, the sections that did validate are kept as a :class:`PartialSpec` on the error, and
:func:`robotctl.build.load` (what ``robotctl run``, ``check``, ``tune`` and ``sweep`` call) runs the
model checks on them too before it raises, skipping what depends on a rejected section. A new
check adds itself to this scheme by raising a :class:`~robotctl.errors.SpecError` that names its
field, inside its own ``with problems.check():`` block in :func:`robotctl.build.build` (or in a
function called there), so that the checks after it still run.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    FiniteFloat,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

from robotctl import plain_yaml
from robotctl.errors import Problems, SpecError, SpecProblems
from robotctl.notation import parse_number
from robotctl.plain_yaml import read_yaml
from robotctl.timing import TimingError, substeps_of


def _number(value: Any) -> Any:
    if isinstance(value, str):
        return parse_number(value)
    return value


def _vector(value: Any) -> Any:
    if isinstance(value, str | int | float) and not isinstance(value, bool):
        return [_number(value)]  # one value: broadcast to every joint by robotctl.build.per_joint
    if isinstance(value, list | tuple):
        return [_number(v) for v in value]
    return value


Number = Annotated[FiniteFloat, BeforeValidator(_number)]
"""A finite number, possibly written as arithmetic on pi."""
Vector = Annotated[list[FiniteFloat], BeforeValidator(_vector)]
"""A per-joint vector: a list with one value per controlled joint, or one value for all joints."""


def _pose(value: Any) -> Any:
    if isinstance(value, str) and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.-]*", value.strip()) and value.strip() != "pi":
        return value.strip()  # a name: one of the robot's keyframes
    return _vector(value)


Pose = Annotated[list[FiniteFloat] | str, BeforeValidator(_pose)]
"""Joint positions: a per-joint vector (rad), or the name of a keyframe of the robot's MJCF (``home``)."""


class StrictModel(BaseModel):
    """Base of every spec section: unknown keys are errors, values are checked on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class PayloadSpec(StrictModel):
    """A load carried at a site of the arm (``robotctl.variants``): mass at the site's origin, inertia about it."""

    mass: Number = Field(ge=0, description="kg")
    inertia: Annotated[list[Annotated[Number, Field(ge=0)]], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="principal inertia about the site, site frame, kg m^2"
    )
    site: str | None = Field(None, description="the site it is held at; default: the end-effector site")


class EndEffectorSpec(StrictModel):
    """The end effector named in a spec: a site, or a body with an offset (``{body: link7, offset: [0, 0, 0.1]}``)."""

    site: str | None = Field(None, exclude_if=lambda v: v is None, description="a site of the model")
    body: str | None = Field(None, exclude_if=lambda v: v is None, description="a body of the model")
    offset: Annotated[list[Number], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="where on the body, m, in the body's frame"
    )

    @model_validator(mode="after")
    def _site_or_body(self) -> EndEffectorSpec:
        if (self.site is None) == (self.body is None):
            raise ValueError("give exactly one of site, body")
        if self.site is not None and any(self.offset):
            raise ValueError("offset: for a body only (a site is a point already)")
        return self


class ScaleSpec(StrictModel):
    """Model error: factors on the nominal model's values, per controlled joint (one value: every joint)."""

    mass: Vector = Field(default_factory=lambda: [1.0], description="mass and inertia of the body each joint moves")
    damping: Vector = Field(default_factory=lambda: [1.0], description="viscous damping of each joint")
    frictionloss: Vector = Field(default_factory=lambda: [1.0], description="dry friction of each joint")
    armature: Vector = Field(default_factory=lambda: [1.0], description="armature (rotor inertia) of each joint")

    @field_validator("mass", "damping", "frictionloss", "armature")
    @classmethod
    def _non_negative(cls, v: list[float]) -> list[float]:
        if any(x < 0 for x in v):
            raise ValueError("a scale factor must be non-negative")
        return v

    @property
    def nominal(self) -> bool:
        """Every factor is 1: the model as it is."""
        return all(x == 1.0 for v in (self.mass, self.damping, self.frictionloss, self.armature) for x in v)


class RobotSpec(StrictModel):
    """Which arm, the physical parameters the papers did not publish (overrides of the MJCF), and model error.

    ``payload`` and ``scale`` change the simulated arm only: the controller's gravity compensation
    keeps the nominal model (with the overrides) unless ``gravity_model: actual``.
    """

    model: str = Field(description="built-in robot name (see `robotctl list`) or path to an MJCF file")
    damping: Vector | None = Field(None, description="viscous friction per joint, Nm s/rad (MJCF value if unset)")
    frictionloss: Vector | None = Field(None, description="static (dry) friction per joint, Nm (MJCF value if unset)")
    payload: PayloadSpec | None = Field(None, description="a load at the end-effector (or another site)")
    scale: ScaleSpec = Field(default_factory=ScaleSpec, description="factors on masses, damping, friction, armature")
    gravity_model: Literal["nominal", "actual"] = Field(
        "nominal", description="the model of gravity compensation: the nominal one, or the simulated (payload, scales)"
    )
    actuators: Literal["as_is", "torque"] = Field(
        "as_is",
        exclude_if=lambda v: v == "as_is",
        description="'torque': the model's position / velocity / general servos on hinge joints become torque motors",
    )
    torque_limits: Vector | None = Field(
        None, exclude_if=lambda v: v is None, description="torque limit per joint, Nm (default: the MJCF's)"
    )
    end_effector: str | EndEffectorSpec | None = Field(
        None,
        exclude_if=lambda v: v is None,
        description="end-effector site, or {body: NAME, offset: [x, y, z]} (default: the site end_effector, else "
        "attachment_site, else the last body of the controlled chain)",
    )

    @field_validator("damping", "frictionloss")
    @classmethod
    def _non_negative(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and any(x < 0 for x in v):
            raise ValueError("friction must be non-negative")
        return v

    @field_validator("torque_limits")
    @classmethod
    def _positive(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and any(x <= 0 for x in v):
            raise ValueError(f"torque limits must be > 0 (Nm), got {v}")
        return v

    @property
    def varied(self) -> bool:
        """Whether the simulated arm differs from the nominal one (a payload, or a scale other than 1)."""
        return self.payload is not None or not self.scale.nominal


class SimSpec(StrictModel):
    """Timing of the sampled-data loop."""

    physics_dt: Number = Field(0.0005, gt=0, description="physics step, s")
    control_dt: Number = Field(0.0025, gt=0, description="control period (zero-order hold), s")
    delay_ticks: int = Field(
        0, ge=0, description="control delay: whole control periods between computing a torque and applying it"
    )

    @model_validator(mode="after")
    def _integer_ratio(self) -> SimSpec:
        try:
            substeps_of(self.control_dt, self.physics_dt)
        except TimingError as exc:
            raise ValueError(str(exc)) from None
        return self

    @property
    def substeps(self) -> int:
        """Physics steps per control tick (:func:`robotctl.timing.substeps_of`)."""
        return substeps_of(self.control_dt, self.physics_dt)


class SensorSpec(StrictModel):
    """How the controller sees the arm: incremental encoders and backward-difference velocity."""

    encoder_counts: Vector | Literal["robot", "exact"] = Field(
        "robot",
        description="counts per revolution per joint; 'robot' = the MJCF's, 'exact' = no quantisation",
    )
    noise_std: Vector = Field(
        default_factory=lambda: [0.0], description="Gaussian noise added to each measured position, std per joint, rad"
    )
    noise_seed: int | None = Field(None, ge=0, description="seed of the noise; the spec's seed if unset")

    @field_validator("noise_std")
    @classmethod
    def _non_negative_std(cls, v: list[float]) -> list[float]:
        if any(x < 0 for x in v):
            raise ValueError("a standard deviation must be non-negative")
        return v

    @field_validator("encoder_counts")
    @classmethod
    def _positive(cls, v: Any) -> Any:
        if isinstance(v, list) and any(x <= 0 or x != int(x) for x in v):
            raise ValueError("encoder counts must be positive whole numbers")
        return v


class SetpointTask(StrictModel):
    """Move from ``q0`` to the fixed set-point ``q_d`` and hold it for ``duration`` seconds."""

    kind: Literal["setpoint"] = Field("setpoint", description="a step to one set-point")
    q0: Pose = Field(default_factory=lambda: [0.0], description="initial joint positions, rad, or a keyframe name")
    q_d: Pose | None = Field(None, exclude_if=lambda v: v is None, description="set-point, rad, or a keyframe name")
    q_d_offset: Vector | None = Field(
        None, exclude_if=lambda v: v is None, description="set-point relative to q0, rad (instead of q_d)"
    )
    duration: Number = Field(5.0, gt=0, description="experiment time T, s")

    @model_validator(mode="after")
    def _one_setpoint(self) -> SetpointTask:
        if (self.q_d is None) == (self.q_d_offset is None):
            raise ValueError("give exactly one of q_d (the set-point) or q_d_offset (the set-point relative to q0)")
        return self


class RandomSetpointsTask(StrictModel):
    """``count`` set-points drawn uniformly in ``[low, high]`` per joint, each held ``hold`` seconds."""

    kind: Literal["random_setpoints"] = Field(
        "random_setpoints", description="a series of random set-points (the first paper's 20 x 5 s)"
    )
    q0: Pose = Field(default_factory=lambda: [0.0], description="initial joint positions, rad, or a keyframe name")
    count: int = Field(20, ge=1, description="number of set-points")
    hold: Number = Field(5.0, gt=0, description="time each set-point is held, s")
    low: Vector = Field(default_factory=lambda: [0.0], description="lower bound per joint, rad")
    high: Vector = Field(default_factory=lambda: [math.pi / 4], description="upper bound per joint, rad")
    seed: int | None = Field(None, ge=0, description="seed of the draw; the spec's seed if unset")


class IkSpec(StrictModel):
    """How an ``ik_waypoints`` task turns Cartesian targets into joint set-points (:mod:`robotctl.ik`)."""

    method: Literal["gso", "ga", "pso", "dls", "auto"] = Field("gso", description="IK method (second paper: gso)")
    refine: bool = Field(False, description="finish the method with damped least-squares steps")
    tol: Number = Field(1e-9, ge=0, description="residual, m, below which a target counts as reached")
    attempts: int = Field(3, ge=1, description="runs of the method per target when a run ends above tol")
    fix: dict[str, Number] | None = Field(
        None, description="joints held during IK, rad; unset = the robot's default (amiri_5dof: joint5 = 1.57)"
    )
    options: dict[str, Any] = Field(default_factory=dict, description="method options, e.g. iterations (default set 3)")
    seed: int | None = Field(None, ge=0, description="seed of the IK runs; the spec's seed if unset")


class IkWaypointsTask(StrictModel):
    """Cartesian targets solved by IK, then held ``hold`` s each, optionally after a smooth transition.

    Each segment is ``transition`` s of minimum-jerk motion from the previous set-point (q0 for the
    first) followed by ``hold`` s at the IK solution. Targets the arm cannot reach are reported and
    skipped.
    """

    kind: Literal["ik_waypoints"] = Field("ik_waypoints", description="Cartesian targets, reached through IK")
    q0: Pose = Field(default_factory=lambda: [0.0], description="initial joint positions, rad, or a keyframe name")
    targets: str | dict[str, list[Number]] | list[list[Number]] | None = Field(
        None,
        description="targets file (relative to the spec), or name: [x, y, z] / a list of [x, y, z] in m, world "
        "frame; unset = the nine of the second paper's Table 5 (configs/table5_targets.yaml)",
    )
    hold: Number = Field(3.0, gt=0, description="time each target is held, s")
    transition: Number = Field(0.0, ge=0, description="minimum-jerk move to each target before its hold, s (0 = step)")
    ik: IkSpec = Field(default_factory=IkSpec, description="how each target is solved")


class SineSpec(StrictModel):
    """Per joint ``q = amplitude sin(2 pi frequency t + phase) + offset``; each a per-joint vector (or one value)."""

    amplitude: Vector = Field(description="rad")
    frequency: Annotated[list[Annotated[FiniteFloat, Field(ge=0)]], BeforeValidator(_vector)] = Field(
        description="Hz, >= 0"
    )
    phase: Vector = Field(default_factory=lambda: [0.0], description="rad")
    offset: Vector = Field(default_factory=lambda: [0.0], description="rad")


def check_times(times: list[float], *, what: str) -> None:
    """Waypoint times: the first at 0, then strictly rising (a ValueError naming ``what`` reached at each)."""
    if times[0] != 0:
        raise ValueError(f"times: the first {what} is at t = 0, got {times[0]:g}")
    if any(b <= a for a, b in zip(times, times[1:], strict=False)):
        raise ValueError(f"times: expected strictly rising times, got {times}")


class JointWaypointsSpec(StrictModel):
    """Joint waypoints ``q`` (one per-joint vector each) reached at ``times``: minimum-jerk moves between them."""

    times: list[Annotated[Number, Field(ge=0)]] = Field(min_length=2, description="s, rising strictly from 0")
    q: list[Vector] = Field(min_length=2, description="rad, one per-joint vector per time")

    @model_validator(mode="after")
    def _times_rise(self) -> JointWaypointsSpec:
        check_times(self.times, what="waypoint")
        if len(self.q) != len(self.times):
            raise ValueError(f"q: expected one waypoint per time ({len(self.times)}), got {len(self.q)}")
        return self


class TrajectoryTask(StrictModel):
    """Track a smooth joint reference with its derivatives: ``sine`` for ``duration`` s, or ``waypoints``.

    The arm starts at ``q0``, by default where the reference starts. A sinusoid is one segment; the
    waypoints make one segment per move.
    """

    kind: Literal["trajectory"] = Field("trajectory", description="a smooth joint reference to track")
    q0: Vector | None = Field(None, description="initial joint positions, rad; unset = the reference at t = 0")
    sine: SineSpec | None = Field(None, description="per-joint sinusoids (give sine or waypoints)")
    duration: Number | None = Field(None, gt=0, description="experiment time T with sine, s")
    waypoints: JointWaypointsSpec | None = Field(None, description="joint waypoints and their times (or sine)")

    @model_validator(mode="after")
    def _one_reference(self) -> TrajectoryTask:
        if (self.sine is None) == (self.waypoints is None):
            raise ValueError("give exactly one of sine, waypoints")
        if self.sine is not None and self.duration is None:
            raise ValueError("duration: required with sine")
        if self.waypoints is not None and self.duration is not None:
            raise ValueError("duration: the waypoints' last time is the duration; leave duration out")
        return self


Point = Annotated[list[Number], Field(min_length=3, max_length=3)]
"""A point or direction in the world frame, [x, y, z], m."""

Orientation = Annotated[list[Number], Field(min_length=3, max_length=4)]
"""An orientation in the world frame: a quaternion [w, x, y, z], or [roll, pitch, yaw] (rad, extrinsic X-Y-Z)."""


class LinePathSpec(StrictModel):
    """The straight segment from ``start`` to ``end``."""

    start: Point = Field(description="m, world frame")
    end: Point = Field(description="m, world frame")

    @model_validator(mode="after")
    def _apart(self) -> LinePathSpec:
        if self.start == self.end:
            raise ValueError("start and end are the same point: a line needs two")
        return self


class CirclePathSpec(StrictModel):
    """The circle of ``radius`` about ``centre`` in the plane normal to ``normal``, counter-clockwise about it.

    It starts ``phase`` rad from the plane's first axis: world x projected onto the plane (world y when
    the normal is along x).
    """

    centre: Point = Field(description="m, world frame")
    radius: Number = Field(gt=0, description="m")
    normal: Point = Field(default_factory=lambda: [0.0, 0.0, 1.0], description="normal of the circle's plane")
    phase: Number = Field(0.0, description="rad: where the circle starts, about the normal from the plane's first axis")

    @field_validator("normal")
    @classmethod
    def _non_zero(cls, v: list[float]) -> list[float]:
        if not any(v):
            raise ValueError("the normal must not be zero")
        return v


class WaypointPathSpec(StrictModel):
    """Straight legs through ``points`` reached at ``times`` (at rest at each), optionally turning through
    ``orientations`` (one per point)."""

    points: list[Point] = Field(min_length=2, description="m, world frame")
    times: list[Annotated[Number, Field(ge=0)]] = Field(min_length=2, description="s, rising strictly from 0")
    orientations: list[Orientation] | None = Field(
        None, description="one per point: [w, x, y, z] or [roll, pitch, yaw] rad; unset: the task's orientation"
    )

    @model_validator(mode="after")
    def _consistent(self) -> WaypointPathSpec:
        check_times(self.times, what="point")
        if len(self.points) != len(self.times):
            raise ValueError(f"points: expected one point per time ({len(self.times)}), got {len(self.points)}")
        if self.orientations is not None and len(self.orientations) != len(self.points):
            raise ValueError(f"orientations: expected one per point ({len(self.points)}), got {len(self.orientations)}")
        if any(a == b for a, b in zip(self.points, self.points[1:], strict=False)):
            raise ValueError("points: two successive points are the same")
        return self


class PathSpec(StrictModel):
    """The end effector's path: exactly one of ``line``, ``circle``, ``waypoints``."""

    line: LinePathSpec | None = Field(None, exclude_if=lambda v: v is None, description="a straight segment")
    circle: CirclePathSpec | None = Field(None, exclude_if=lambda v: v is None, description="a circle")
    waypoints: WaypointPathSpec | None = Field(
        None, exclude_if=lambda v: v is None, description="straight legs through points at given times"
    )

    @model_validator(mode="after")
    def _one(self) -> PathSpec:
        given = [k for k in ("line", "circle", "waypoints") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of line, circle, waypoints (got {', '.join(given) or 'none'})")
        return self


class TimingSpec(StrictModel):
    """How fast a traversal goes: its speed profile, and its peak speed or its duration (not for waypoints,
    whose times set every leg's duration)."""

    profile: Literal["trapezoidal", "quintic"] = Field(
        "trapezoidal", description="trapezoidal: constant acceleration, cruise, deceleration; quintic: minimum jerk"
    )
    speed: Number | None = Field(None, gt=0, description="peak speed, m/s (or give duration)")
    duration: Number | None = Field(None, gt=0, description="time of one traversal, s (or give speed)")
    accel: Number = Field(0.5, gt=0, description="trapezoidal: acceleration and deceleration, m/s^2")


class PathIkSpec(StrictModel):
    """How a Cartesian path becomes a joint reference: damped least squares at every control tick, each sample
    starting from the previous sample's solution (:mod:`robotctl.ik.path`)."""

    tol: Number = Field(1e-9, gt=0, description="residual (m; and rad, with an orientation) of a reached sample")
    steps: int = Field(20, ge=1, description="damped least-squares steps per sample at most")
    fix: dict[str, Number] | None = Field(
        None, description="joints held, rad; unset = the robot's default (amiri_5dof: joint5 = 1.57)"
    )


class CartesianTask(StrictModel):
    """The end effector follows a Cartesian path, ``repeat`` times, converted to a joint reference by IK.

    The arm starts at rest at the IK solution of the path's first point nearest ``q0``. Each traversal
    is a segment (each leg, for waypoints), from rest to rest, the last held ``hold`` s; an open path
    (a line, waypoints) is traversed there and back, a circle round again. ``orientation``: ``free``
    (the path constrains the position only), ``held`` (the end effector keeps its orientation at
    ``q0``), or one given ([w, x, y, z] or roll, pitch, yaw).
    """

    kind: Literal["cartesian"] = Field("cartesian", description="a Cartesian path of the end effector")
    q0: Pose = Field("home", description="where the IK of the path's start begins (rad, or a keyframe name)")
    path: PathSpec = Field(description="line, circle or waypoints")
    orientation: Literal["free", "held"] | Orientation = Field(
        "free", description="free, held (the orientation at q0), or [w, x, y, z] / [roll, pitch, yaw] rad"
    )
    timing: TimingSpec = Field(default_factory=TimingSpec, description="the speed profile of each traversal")
    repeat: int = Field(1, ge=1, description="traversals (an open path goes there and back)")
    hold: Number = Field(0.0, ge=0, description="s at rest at the end of each traversal (whole control periods)")
    ik: PathIkSpec = Field(default_factory=PathIkSpec, description="the conversion to joint space")

    @model_validator(mode="after")
    def _timing(self) -> CartesianTask:
        waypoints = self.path.waypoints is not None
        given = [k for k in ("speed", "duration") if getattr(self.timing, k) is not None]
        if waypoints and given:
            raise ValueError(f"timing.{given[0]}: the waypoints' times set every leg's duration; leave it out")
        if not waypoints and len(given) != 1:
            raise ValueError("timing: give exactly one of speed (peak, m/s) and duration (s)")
        if waypoints and self.path.waypoints.orientations is not None and self.orientation != "free":
            raise ValueError("orientation: the waypoints give their own orientations; leave it out")
        return self


TaskSpec = Annotated[
    SetpointTask | RandomSetpointsTask | IkWaypointsTask | TrajectoryTask | CartesianTask, Field(discriminator="kind")
]

TASK_KINDS: dict[str, type[StrictModel]] = {
    "setpoint": SetpointTask,
    "random_setpoints": RandomSetpointsTask,
    "ik_waypoints": IkWaypointsTask,
    "trajectory": TrajectoryTask,
    "cartesian": CartesianTask,
}
"""The task sections by their ``kind``."""


class AutoGainsOptions(StrictModel):
    """How ``gains: auto`` designs a controller's gains (:mod:`robotctl.analysis.design`)."""

    bandwidth_hz: Number | None = Field(
        None, gt=0, description="closed-loop bandwidth of every joint, Hz (unset: as fast as the arm allows)"
    )
    damping_ratio: Number = Field(1.0, gt=0, description="damping ratio of each joint's closed loop")


class AutoGains(StrictModel):
    """``gains: auto`` (designed from the model), or ``gains: {auto: {bandwidth_hz: ..., damping_ratio: ...}}``."""

    auto: AutoGainsOptions = Field(default_factory=AutoGainsOptions, description="the design's options")


def _gains_kind(value: Any) -> str:
    """The union tag of a ``gains`` value: designed (``auto``) or given (gain vectors)."""
    auto = value == "auto" or isinstance(value, AutoGains) or (isinstance(value, dict) and set(value) == {"auto"})
    return "gains_auto" if auto else "gains_given"


def _auto_word(value: Any) -> Any:
    return {"auto": {}} if value == "auto" else value


Gains = Annotated[
    Annotated[dict[str, Vector], Tag("gains_given")] | Annotated[AutoGains, Tag("gains_auto")],
    Discriminator(_gains_kind),
    BeforeValidator(_auto_word),
]
"""Per-joint gain vectors by name, or ``auto``: designed from the model."""

UNION_TAGS = ("gains_given", "gains_auto")
"""Tags of the spec's unions that are not fields the user wrote (left out of error locations)."""


class ControllerSpec(StrictModel):
    """One controller: its registered kind, a label for tables, and its per-joint gains (or ``auto``)."""

    kind: str = Field(
        description="controller name (see `robotctl list`), or file.py:Class (relative to the spec) or module:Class"
    )
    label: str | None = Field(None, description="name in tables and plots; defaults to the kind")
    gains: Gains = Field(
        description="per-joint gain vectors, e.g. kp, kv; or auto: designed from the model (robotctl check --design)"
    )
    gravity_compensation: bool | None = Field(None, description="add g(q) at the measured q; kind's default if unset")

    @field_validator("gains")
    @classmethod
    def _non_negative(cls, gains: dict[str, list[float]] | AutoGains) -> dict[str, list[float]] | AutoGains:
        for name, values in ({} if isinstance(gains, AutoGains) else gains).items():
            if any(not math.isfinite(x) or x < 0 for x in values):
                raise ValueError(f"gain {name} must be finite and non-negative, got {values}")
        return gains

    @property
    def designed(self) -> bool:
        """Whether the gains are ``auto``: designed from the model before the experiment is built."""
        return isinstance(self.gains, AutoGains)

    @property
    def name(self) -> str:
        """The label, or the kind when no label was given."""
        return self.label or self.kind


class MetricsSpec(StrictModel):
    """Extra figures computed from each trajectory, and the thresholds of the verdicts."""

    error_times: list[Annotated[Number, Field(ge=0)]] = Field(
        default_factory=list, description="times (s from segment start) at which ||q~|| is reported"
    )
    settling_band_deg: Number = Field(0.5, gt=0, description="settling band around the set-point, deg")
    settling_band_m: Number = Field(
        0.002,
        gt=0,
        description="settling band of the end effector on a cartesian task, m (where its path holds still)",
    )
    verdict_window: Number = Field(
        0.1,
        gt=0,
        le=1,
        description="verdicts: the final fraction of each segment they read (at least verdict_window_min_s)",
    )
    verdict_window_min_s: Number = Field(0.5, gt=0, description="verdicts: the shortest final window, s")
    saturated_fraction: Number = Field(
        0.1, ge=0, le=1, description="verdict saturated: more than this fraction of the window's joint-ticks clipped"
    )
    oscillation_min_hz: Number = Field(
        1.0,
        gt=0,
        description="verdict oscillating: a joint's error swings about its window mean at this rate or more, Hz",
    )
    chatter_share: Number = Field(
        0.25,
        ge=0,
        le=1,
        description="verdict chattering: a joint's torque flips on more than this share of the window's ticks",
    )
    chatter_step: Number = Field(
        0.1, ge=0, description="verdict chattering: a torque step counts when larger than this fraction of the limit"
    )
    tracking_fraction: Number = Field(
        0.1,
        gt=0,
        description="verdicts tracking / lost: a joint's band is this fraction of its reference's range (on a "
        "cartesian task, the end effector's band this fraction of its path's extent)",
    )
    lyapunov_tolerance: Number = Field(
        1e-6, ge=0, description="a tick's rise of V counts when above this fraction of V at the segment's start"
    )
    extra: list[Literal["mean_error_norm", "joint_rms"]] = Field(
        default_factory=list,
        description="diagnostic readings, not eq. 19: mean_error_norm (time mean of ||q~||, deg), joint_rms (deg)",
    )


class OutputSpec(StrictModel):
    """What goes into the run folder."""

    dir: str | None = Field(None, description="run folder; default experiments/<name>/<timestamp>/")
    timeseries: bool = Field(True, description="write timeseries.parquet")
    rerun: bool = Field(True, description="write run.rrd, the rerun recording (3D arm, errors, torques)")
    figures: bool = Field(True, description="write PNG figures: errors and torques per controller, L2 index")
    report: bool = Field(True, description="write report.md: the spec in brief, metrics, figures, paper numbers")


class TuneSpec(StrictModel):
    """How ``robotctl tune`` searches one controller's gains (see :mod:`robotctl.tune` for the rules).

    ``bounds`` maps a gain to ``[lower, upper]``, each a per-joint vector (or one value for every
    joint); a joint whose lower equals its upper is held at that value, and a gain left out of
    ``bounds`` keeps its starting value. Without ``bounds``: the first paper's box for the asinh
    regulator on reyes_3dof, else ``[0.1 x, 10 x]`` the starting gains.
    """

    controller: str | None = Field(None, description="label of the controller to tune; the spec's first if unset")
    method: str | list[str] = Field(
        "pso", description="optimiser: pso, ga, gso or cmaes (`robotctl list`); a list of several runs a study"
    )
    repeats: int | None = Field(
        None, ge=1, description="a study: runs per method, seeds derived from tune.seed (several methods: default 10)"
    )
    population: int | None = Field(None, ge=2, description="candidates per iteration (default 25)")
    iterations: int | None = Field(
        None, ge=1, description="iterations after the initial population (default 15; gso: half GA, half PSO)"
    )
    seed: int | None = Field(None, ge=0, description="optimiser seed; the spec's seed if unset")
    options: dict[str, Any] = Field(default_factory=dict, description="extra keyword options of the optimiser")
    bounds: dict[str, tuple[Vector, Vector]] | None = Field(
        None, description="search box per gain: [[lower per joint], [upper per joint]]"
    )
    objective: Literal["l2", "paper", "abs_error", "position"] = Field(
        "l2",
        description="l2: L2 index squared; paper: first paper eq. 18a + 18b; abs_error: second paper eq. 42; "
        "position: the end effector's RMS position error squared (a cartesian task)",
    )
    penalty: Number = Field(1e6, gt=0, description="saturating rollout: fitness + penalty * (1 + saturated fraction)")
    sigma_kp: Number = Field(1.0, ge=0, description="weight of eq. 18a (objective paper)")
    sigma_kv: Number = Field(1.0, ge=0, description="weight of eq. 18b (objective paper)")
    steady_window: Number = Field(
        0.2, gt=0, le=1, description="abs_error: final fraction of each segment that counts as steady state"
    )

    @field_validator("method")
    @classmethod
    def _distinct(cls, method: str | list[str]) -> Any:
        if isinstance(method, list) and (not method or len(set(method)) != len(method)):
            raise ValueError(f"expected one or more distinct optimisers, got {method}")
        return method

    @property
    def methods(self) -> list[str]:
        """The optimisers named by :attr:`method`, as a list (one for a plain tuning)."""
        return [self.method] if isinstance(self.method, str) else list(self.method)

    @property
    def is_study(self) -> bool:
        """Whether the section asks for a study: several methods, or ``repeats``."""
        return len(self.methods) > 1 or self.repeats is not None

    @field_validator("bounds")
    @classmethod
    def _ordered(cls, bounds: dict[str, tuple[list[float], list[float]]] | None) -> Any:
        for name, (lo, hi) in (bounds or {}).items():
            if any(not math.isfinite(x) or x < 0 for x in lo + hi):
                raise ValueError(f"bounds of {name} must be finite and non-negative")
            if len(lo) == len(hi) and any(a > b for a, b in zip(lo, hi, strict=True)):
                raise ValueError(f"bounds of {name}: lower {lo} exceeds upper {hi}")
        return bounds


NumberOrVector = Annotated[list[FiniteFloat], BeforeValidator(_vector)]
"""One number, or one per joint (as a per-joint vector)."""


class VarySpec(StrictModel):
    """How one spec field varies over a sweep: on a grid (``values``, ``linspace``) or at random.

    Random draws (``uniform: [low, high]``, ``normal: [mean, std]``; each a number or one per
    joint, drawn independently per joint) are made ``sweep.count`` times per grid point.
    ``scale: true`` multiplies the spec's own value of the field by the drawn or listed one.
    """

    values: list[Any] | None = Field(None, description="grid: these values, in order")
    linspace: tuple[Number, Number, Annotated[int, Field(ge=1)]] | None = Field(
        None, description="grid: [first, last, how many], evenly spaced"
    )
    uniform: tuple[NumberOrVector, NumberOrVector] | None = Field(None, description="random: [low, high]")
    normal: tuple[NumberOrVector, NumberOrVector] | None = Field(None, description="random: [mean, std]")
    scale: bool = Field(False, description="multiply the spec's value of the field by the value (a factor)")

    @model_validator(mode="after")
    def _one_kind(self) -> VarySpec:
        given = [k for k in ("values", "linspace", "uniform", "normal") if getattr(self, k) is not None]
        if len(given) != 1:
            got = ", ".join(given) or "none"
            raise ValueError(f"give exactly one of values, linspace, uniform, normal (got {got})")
        if self.values is not None and not self.values:
            raise ValueError("values: give at least one value")
        if self.uniform is not None:
            low, high = self.uniform
            if len(low) != len(high) and 1 not in (len(low), len(high)):
                raise ValueError(f"uniform: low has {len(low)} values, high {len(high)}")
            width = max(len(low), len(high))
            if any(a > b for a, b in zip(low * (width // len(low)), high * (width // len(high)), strict=True)):
                raise ValueError(f"uniform: low {low} exceeds high {high}")
        if self.normal is not None and any(x < 0 for x in self.normal[1]):
            raise ValueError(f"normal: the standard deviation must be non-negative, got {self.normal[1]}")
        return self

    @property
    def random(self) -> bool:
        """Drawn at random (uniform, normal), not listed on a grid."""
        return self.uniform is not None or self.normal is not None


class SweepSpec(StrictModel):
    """What a study varies (``robotctl sweep``): spec fields, each on a grid or at random.

    Keys of ``vary`` are field paths of the spec: ``robot.payload.mass``, ``robot.scale.damping``,
    ``sensors.noise_std``, ``sim.delay_ticks``, ``task.q_d``, ``seed``,
    ``controllers.<label>.gains.kp`` (``controllers.*`` for every controller with that gain). The
    samples are every combination of the grid values (the first key slowest), each with ``count``
    draws of the random ones; every sample runs every controller on its own copy of the task.
    """

    vary: dict[str, VarySpec] = Field(min_length=1, description="field path -> how it varies")
    count: int = Field(1, ge=1, description="random draws per grid point")
    seed: int | None = Field(None, ge=0, description="seed of the random draws; the spec's seed if unset")
    batch: int = Field(64, ge=1, description="samples simulated together (one batch of the engine, one file)")
    record: bool = Field(True, description="rerun recordings of the best and the worst sample per controller")


class Spec(StrictModel):
    """A whole experiment."""

    name: str = Field(
        pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*$",
        description="experiment name (run folder experiments/<name>/...): letters, digits, _ . + -",
    )
    description: str = Field("", description="free text, printed above the tables and in report.md")
    seed: int = Field(0, ge=0, description="seed of every random choice in the run")
    robot: RobotSpec = Field(description="the arm; `robot: NAME` is short for `robot: {model: NAME}`")
    sim: SimSpec = Field(default_factory=SimSpec, description="timing of the sampled-data loop")
    sensors: SensorSpec = Field(default_factory=SensorSpec, description="what the controllers measure")
    task: TaskSpec = Field(description="what the joints are asked to do, by `kind`")
    controllers: list[ControllerSpec] = Field(min_length=1, description="one or more controllers (a comparison)")
    metrics: MetricsSpec = Field(default_factory=MetricsSpec, description="extra figures and the verdicts' thresholds")
    outputs: OutputSpec = Field(default_factory=OutputSpec, description="what the run folder holds")
    tune: TuneSpec | None = Field(
        None, exclude_if=lambda v: v is None, description="gain tuning settings for `robotctl tune` (optional)"
    )
    sweep: SweepSpec | None = Field(
        None, exclude_if=lambda v: v is None, description="what `robotctl sweep` varies (optional)"
    )

    source: Path | None = Field(None, exclude=True, description="the YAML file this spec came from")

    @field_validator("robot", mode="before")
    @classmethod
    def _bare_model_name(cls, robot: Any) -> Any:
        """``robot: reyes_3dof`` is short for ``robot: {model: reyes_3dof}``."""
        return {"model": robot} if isinstance(robot, str) else robot

    @field_validator("name")
    @classmethod
    def _no_parent_dir(cls, name: str) -> str:
        if ".." in name:
            raise ValueError("name must not contain '..' (it names a folder under experiments/)")
        return name

    @model_validator(mode="after")
    def _unique_labels(self) -> Spec:
        names = [c.name for c in self.controllers]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"controller labels must be unique; repeated: {', '.join(dup)} (set `label:`)")
        return self

    @property
    def where(self) -> str:
        """How error messages name this spec: its file, or ``<spec>``."""
        return str(self.source) if self.source else "<spec>"

    @property
    def folder(self) -> Path | None:
        """The spec file's folder, against which the relative paths written in it are read (None: no file)."""
        return self.source.parent if self.source else None

    def resolve_path(self, path: str) -> Path:
        """A path written in the spec, relative to the spec file's folder."""
        p = Path(path).expanduser()
        if p.is_absolute() or self.source is None:
            return p
        return self.source.parent / p

    def portable(self) -> dict[str, Any]:
        """The spec as a mapping, defaults filled in, with the files it names made absolute.

        Such a mapping validates back into a spec that runs from any folder: the robot's MJCF file
        (a built-in name stays a name), the outputs folder, an ``ik_waypoints`` targets file and a
        controller's file (``kind: my_laws.py:SaturatedPD``).
        """
        from robotctl.control.loading import absolute_kind

        data = self.model_dump(mode="json")
        for entry in data["controllers"]:
            entry["kind"] = absolute_kind(entry["kind"], self.folder)
        model_file = self.resolve_path(self.robot.model)
        if model_file.is_file():
            data["robot"]["model"] = str(model_file.resolve())
        if self.outputs.dir is not None:
            data["outputs"]["dir"] = str(self.resolve_path(self.outputs.dir).resolve())
        targets = getattr(self.task, "targets", None)
        if isinstance(targets, str):
            data["task"]["targets"] = str(self.resolve_path(targets).resolve())
        return data

    def to_yaml(self) -> str:
        """The spec (defaults filled in) as YAML."""
        return plain_yaml.dump(self.model_dump(mode="json"))

    def digest(self) -> str:
        """SHA-256 of the resolved spec, to tell runs of the same experiment apart from others."""
        return hashlib.sha256(self.to_yaml().encode()).hexdigest()


def _format_loc(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in TASK_KINDS or part in UNION_TAGS or part in ("function-after", "function-before"):
            continue  # pydantic's union tags and validator names are not fields the user wrote
        else:
            out += f".{part}" if out else str(part)
    return out or "(top level)"


MAPPING_EXAMPLES = {"robot": "{model: reyes_3dof}", "task": "{kind: setpoint, q0: ..., q_d: ..., duration: ...}"}
"""How a few sections look, for the message when one is not a mapping."""

SECTIONS = ("name", "description", "seed", "robot", "sim", "sensors", "task", "controllers", "metrics", "outputs",
            "tune", "sweep")  # fmt: skip
"""The top-level keys of a spec in the order its problems are listed."""


def problems_of(where: str) -> Problems:
    """A new collector of one spec's problems (:class:`~robotctl.errors.Problems`), listed in section order."""
    return Problems(where, order=SECTIONS)


def spec_error_from_validation(exc: ValidationError, where: str) -> SpecProblems:
    """A :class:`~robotctl.errors.SpecProblems` naming every problem pydantic found, one per line, in the spec's
    words (``<field>: <what is wrong>``)."""
    problems = problems_of(where)
    for e in exc.errors(include_url=False):
        problems.add(_problem(e))  # a union reports the same problem once per member: added once
    return SpecProblems(where, problems.sorted())


EXPECTED = {
    "int_parsing": "a whole number",
    "int_type": "a whole number",
    "int_from_float": "a whole number",
    "float_parsing": "a number",
    "float_type": "a number",
    "finite_number": "a finite number",
    "bool_parsing": "true or false",
    "bool_type": "true or false",
    "string_type": "text",
    "list_type": "a list",
    "tuple_type": "a list",
}
"""What a field of pydantic's type errors expects, in the spec's words."""


def _problem(error: Any) -> str:
    """``<field>: <what is wrong>`` for one pydantic error, worded for someone editing YAML."""
    loc, kind, ctx = _format_loc(error["loc"]), error["type"], error.get("ctx") or {}
    got = _shown(error.get("input"))
    bounds = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}
    if kind == "union_tag_invalid":  # e.g. task.kind
        known = sorted(t.strip(" '") for t in str(ctx.get("expected_tags", "")).split(","))
        tag = str(ctx.get("discriminator", "kind")).strip("'")
        return f"{loc}.{tag}: unknown kind {ctx.get('tag')!r}; known: {', '.join(known)}"
    if kind == "union_tag_not_found":
        return f"{loc}.{str(ctx.get('discriminator', 'kind')).strip(chr(39))}: required key is missing"
    if kind == "extra_forbidden":
        known = _known_keys(error["loc"][:-1])
        near = difflib.get_close_matches(str(error["loc"][-1]), known, n=1)
        listed = ", ".join(known)
        if near:
            return f"{loc}: unknown key; did you mean {near[0]}? (known: {listed})"
        return f"{loc}: unknown key" + (f"; known: {listed}" if known else "")
    if kind == "missing":
        last = error["loc"][-1] if error["loc"] else None
        return f"{loc}: missing" if isinstance(last, int) else f"{loc}: required key is missing"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        example = MAPPING_EXAMPLES.get(loc)
        return f"{loc}: expected a mapping{f' such as {example}' if example else ' (key: value lines)'}, got {got}"
    if kind in bounds:
        limit = next(iter(ctx.values()), "?")
        limit = f"{limit:g}" if isinstance(limit, float) else limit
        return f"{loc}: expected a number {bounds[kind]} {limit}, got {got}"
    if kind in EXPECTED:
        return f"{loc}: expected {EXPECTED[kind]}, got {got}"
    if kind == "literal_error":
        return f"{loc}: expected {ctx.get('expected', '?')}, got {got}"
    if kind in ("too_short", "too_long"):
        word = "at least" if kind == "too_short" else "at most"
        size = ctx.get("min_length" if kind == "too_short" else "max_length", "?")
        return f"{loc}: expected {word} {size} item{'s' if size != 1 else ''}, got {ctx.get('actual_length', '?')}"
    if kind == "string_pattern_mismatch":
        return f"{loc}: expected letters, digits and _ . + - (not first: . + -), got {got}"
    return f"{loc}: {str(error['msg']).removeprefix('Value error, ')}"


def _shown(value: Any) -> str:
    """A value as the user wrote it, for a message: YAML-ish words for mappings and lists, else repr."""
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _known_keys(loc: tuple[Any, ...]) -> list[str]:
    """The keys the spec section at ``loc`` (pydantic's location of its parent) accepts."""
    model: Any = Spec
    for part in loc:
        if isinstance(part, int) or model is None:
            continue  # an item of a list of sections: the same model
        if part in TASK_KINDS:
            model = TASK_KINDS[part]
            continue
        field = getattr(model, "model_fields", {}).get(part)
        model = _section_model(field.annotation) if field is not None else None
    fields = getattr(model, "model_fields", None)
    return [] if fields is None else [k for k, f in fields.items() if not f.exclude]


def _section_model(annotation: Any) -> Any:
    """The spec section model inside a field's type (``X``, ``X | None``, ``list[X]``), or None."""
    from typing import get_args

    if isinstance(annotation, type) and issubclass(annotation, StrictModel):
        return annotation
    for arg in get_args(annotation):
        found = _section_model(arg)
        if found is not None:
            return found
    return None


@dataclass
class PartialSpec:
    """What validated of a spec whose schema did not: enough for the checks against the model to run.

    ``spec`` holds every section that validated on its own, and the defaults of the others;
    ``valid`` names those sections (top-level keys); ``controllers`` the controllers that validated,
    by their index in the spec (an invalid one is left out, the others keep their index).
    """

    spec: Spec
    valid: frozenset[str]
    controllers: dict[int, ControllerSpec] = field(default_factory=dict)


def partial_spec(data: dict[str, Any], *, source: Path | None) -> PartialSpec:
    """Each section of ``data`` validated alone (:class:`PartialSpec`); a section that fails keeps its default."""
    partial = Spec.model_construct(controllers=[], source=source)
    valid = {k for k, f in Spec.model_fields.items() if k != "source" and not f.is_required()}
    for key in SECTIONS:
        if key == "controllers" or key not in data:
            continue
        try:
            setattr(partial, key, data[key])
        except ValidationError:
            valid.discard(key)
        else:
            valid.add(key)
    controllers: dict[int, ControllerSpec] = {}
    entries = data.get("controllers")
    for i, entry in enumerate(entries if isinstance(entries, list) else []):
        try:
            controllers[i] = ControllerSpec.model_validate(entry)
        except ValidationError:
            continue
    partial.source = source
    return PartialSpec(partial, frozenset(valid), controllers)


def spec_from_dict(data: Any, *, source: Path | None = None) -> Spec:
    """Validate a mapping (as read from YAML) into a :class:`Spec` (stage 1: without the robot).

    A mapping that does not validate raises one :class:`~robotctl.errors.SpecProblems` listing every
    problem of the schema, with the :class:`PartialSpec` of what did validate.
    """
    where = str(source) if source else "<spec>"
    if not isinstance(data, dict):
        raise SpecError(f"{where}: a spec must be a YAML mapping, got {type(data).__name__}")
    try:
        spec = Spec.model_validate(data)
    except ValidationError as exc:
        error = spec_error_from_validation(exc, where)
        raise SpecProblems(where, error.problems, partial=partial_spec(data, source=source)) from None
    spec.source = source
    return spec


def load_spec(path: str | Path) -> Spec:
    """Read and validate a YAML spec file, or a built-in experiment by name (stage 1: without the robot;
    :func:`robotctl.build.load` adds the checks against the model to a spec that fails here)."""
    from robotctl.resources import spec_path

    path = spec_path(path)
    return spec_from_dict(read_yaml(path), source=path)
