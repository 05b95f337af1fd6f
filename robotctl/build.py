"""Spec -> the concrete objects of one experiment (stage 2 of validation: against the robot).

Every per-joint vector in the spec is checked against the loaded robot here, before anything
runs; a vector of one value is broadcast to every joint.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from robotctl.control import Controller
from robotctl.control.loading import controller_class
from robotctl.errors import ModelError, SpecError, UnknownNameError
from robotctl.robot import NoSiteError, Robot
from robotctl.sensors import Encoders
from robotctl.spec import (
    ControllerSpec,
    IkWaypointsTask,
    RandomSetpointsTask,
    ScaleSpec,
    SetpointTask,
    Spec,
    TrajectoryTask,
    spec_from_dict,
)
from robotctl.tasks import (
    Schedule,
    Sinusoid,
    minimum_jerk_trajectory,
    random_setpoints,
    setpoint,
    sine_trajectory,
)
from robotctl.variants import ModelEdits, ModelVariants

if TYPE_CHECKING:
    from robotctl.sim import Engine


@dataclass(frozen=True)
class Seeds:
    """The seed of every random choice of one experiment, by what it draws: the section's own seed where the
    spec gives one, else the spec's ``seed`` (:func:`section_seeds`, the one rule)."""

    spec: int  # the spec's seed: the random poses of the check's gravity bound
    task: int  # random_setpoints: the set-points (task.seed)
    noise: int  # the sensor noise (sensors.noise_seed)
    ik: int  # ik_waypoints: the IK solves (task.ik.seed)
    tune: int  # the optimiser of a tuning, and a study's run seeds (tune.seed)
    sweep: int  # a sweep's random draws and its summary's intervals (sweep.seed)


def section_seeds(spec: Spec) -> Seeds:
    """Every section's seed of ``spec``: its own, else the spec's ``seed``."""

    def own(seed: int | None) -> int:
        return spec.seed if seed is None else seed

    task = spec.task
    return Seeds(
        spec=spec.seed,
        task=own(task.seed if isinstance(task, RandomSetpointsTask) else None),
        noise=own(spec.sensors.noise_seed),
        ik=own(task.ik.seed if isinstance(task, IkWaypointsTask) else None),
        tune=own(spec.tune.seed if spec.tune is not None else None),
        sweep=own(spec.sweep.seed if spec.sweep is not None else None),
    )


@dataclass
class Experiment:
    """A spec made concrete: the robot, the reference schedule, the sensors and the controllers.

    ``robot`` is the arm as the controller knows it (its g(q)); ``plant_model`` the simulated arm
    when it differs (a payload, scaled masses or friction: :mod:`robotctl.variants`), else None.
    """

    spec: Spec
    robot: Robot
    schedule: Schedule
    encoders: Encoders
    controllers: dict[str, Controller]  # label -> controller, in spec order
    seeds: Seeds
    plant_model: mujoco.MjModel | None = None

    @property
    def plant(self) -> Robot:
        """The simulated arm: the robot on the plant model (the robot itself when there is none)."""
        return self.robot if self.plant_model is None else dataclasses.replace(self.robot, model=self.plant_model)

    @property
    def control_dt(self) -> float:
        """Control period, s."""
        return self.spec.sim.control_dt

    def resolved_spec(self) -> Spec:
        """The spec as it runs: every default written out, so that its YAML says all that the run used.

        Controller labels and gravity compensation, the joints' damping and dry friction (the MJCF's
        unless overridden), the torque limits of an arm whose servos became torque motors, the encoder
        counts, and file paths made absolute (:meth:`Spec.portable`).
        Running the resolved spec gives the same numbers as running this one.
        """
        data = self.spec.portable()
        for entry, (label, controller) in zip(data["controllers"], self.controllers.items(), strict=True):
            entry["label"] = label
            has_option = type(controller).gravity_compensation_default is not None
            entry["gravity_compensation"] = controller.gravity_compensation if has_option else None
        if self.spec.robot.actuators == "torque":  # the limits of the converted servos, whatever their source
            data["robot"]["torque_limits"] = self.robot.torque_limits.tolist()
        data["robot"]["damping"] = self.robot.damping.tolist()
        data["robot"]["frictionloss"] = self.robot.frictionloss.tolist()
        counts = self.encoders.counts
        data["sensors"]["encoder_counts"] = "exact" if counts is None else counts.tolist()
        return spec_from_dict(data, source=self.spec.source)

    def engine(self, size: int = 1, *, threads: int = 1) -> Engine:
        """The sampled-data engine for ``size`` rollouts of this experiment's robot, timing and sensors."""
        from robotctl.sim import Engine

        return Engine(
            self.robot,
            control_dt=self.control_dt,
            size=size,
            sensors=self.encoders,
            threads=threads,
            delay_ticks=self.spec.sim.delay_ticks,
            models=None if self.plant_model is None else [self.plant_model] * size,
        )


def per_joint(values: list[float], field: str, robot: Robot, spec: Spec) -> np.ndarray:
    """A spec vector as shape ``(n,)``: one value is broadcast; any other length is a SpecError."""
    n = robot.n_joints
    if len(values) == 1:
        return np.full(n, float(values[0]))
    if len(values) != n:
        raise SpecError(
            f"{spec.where}: {field}: expected {n} values (one per joint of {robot.name}: "
            f"{', '.join(robot.joint_names)}) or one for all, got {len(values)}"
        )
    return np.asarray(values, dtype=float)


def pose(values: list[float] | str, field: str, robot: Robot, spec: Spec) -> np.ndarray:
    """Joint positions ``(n,)`` rad: a spec vector (:func:`per_joint`) or the name of one of the robot's keyframes."""
    if not isinstance(values, str):
        return per_joint(values, field, robot, spec)
    try:
        return robot.keyframe(values)
    except (ModelError, UnknownNameError) as exc:
        raise SpecError(f"{spec.where}: {field}: {exc}") from None


def load_robot(spec: Spec) -> Robot:
    """The spec's robot with its friction overrides and physics step applied."""
    base_dir = spec.folder
    r = spec.robot
    try:
        robot = Robot.load(
            r.model,
            base_dir=base_dir,
            physics_dt=spec.sim.physics_dt,
            actuators=r.actuators,
            torque_limits=r.torque_limits,
            end_effector=r.end_effector,
        )
    except (ModelError, UnknownNameError) as exc:
        raise SpecError(f"{spec.where}: {getattr(exc, 'field', None) or 'robot.model'}: {exc}") from None
    for name in ("damping", "frictionloss"):
        values = getattr(spec.robot, name)
        if values is not None:
            arr = per_joint(values, f"robot.{name}", robot, spec)
            getattr(robot.model, f"dof_{name}")[robot.dof_adr] = arr
    return robot


def model_edits(spec: Spec, robot: Robot) -> ModelEdits:
    """The spec's payload and scale factors as :class:`ModelEdits` of ``robot``, vectors checked per joint."""
    payload, scale = spec.robot.payload, spec.robot.scale
    given = {k: getattr(spec.robot, k) for k in ("damping", "frictionloss")}
    return ModelEdits(
        payload_mass=0.0 if payload is None else payload.mass,
        payload_inertia=(0.0, 0.0, 0.0) if payload is None else tuple(payload.inertia),
        **{k: None if v is None else per_joint(v, f"robot.{k}", robot, spec) for k, v in given.items()},
        **{f"{k}_scale": per_joint(getattr(scale, k), f"robot.scale.{k}", robot, spec) for k in ScaleSpec.model_fields},
    )


def payload_site(spec: Spec, robot: Robot) -> str | None:
    """The site the spec's payload sits at: ``robot.payload.site``, else the end effector's; None without a payload.

    A site the robot lacks (or no end effector to default to) is a :class:`SpecError` naming ``robot.payload.site``.
    """
    payload = spec.robot.payload
    if payload is None:
        return None
    try:
        if payload.site is None:
            return robot.required_end_effector().name
        robot.site(payload.site)
    except NoSiteError as exc:
        raise SpecError(f"{spec.where}: robot.payload.site: {exc}") from None
    return payload.site


def model_variants(spec: Spec, robot: Robot) -> ModelVariants:
    """The variants of ``robot`` a spec (or a sweep of it) makes: with a payload body if it carries a payload."""
    return ModelVariants(robot, payload_site=payload_site(spec, robot))


def load_plant(spec: Spec, robot: Robot) -> tuple[Robot, mujoco.MjModel | None]:
    """(the arm as the controller knows it, the simulated model or None): the spec's payload and scales."""
    if not spec.robot.varied:
        return robot, None
    variants = model_variants(spec, robot)
    plant = variants.model(model_edits(spec, robot))
    nominal = variants.nominal()
    if spec.robot.gravity_model == "actual":
        return dataclasses.replace(nominal, model=plant), None
    return nominal, plant


def build_schedule(spec: Spec, robot: Robot) -> Schedule:
    """The task's reference schedule, with joint-limit checks on every set-point."""
    task = spec.task
    if isinstance(task, TrajectoryTask):
        sched = trajectory_schedule(task, robot, spec)
        _check_limits(sched.reference(spec.sim.control_dt), "task reference", robot, spec)
        return sched
    q0 = pose(task.q0, "task.q0", robot, spec)
    if isinstance(task, SetpointTask):
        if task.q_d is None:
            q_d = q0 + per_joint(task.q_d_offset, "task.q_d_offset", robot, spec)
        else:
            q_d = pose(task.q_d, "task.q_d", robot, spec)
        sched = setpoint(q0, q_d, task.duration)
    elif isinstance(task, RandomSetpointsTask):
        low = per_joint(task.low, "task.low", robot, spec)
        high = per_joint(task.high, "task.high", robot, spec)
        if np.any(high < low):
            raise SpecError(f"{spec.where}: task.high must not be below task.low")
        seed = section_seeds(spec).task
        sched = random_setpoints(q0, count=task.count, hold=task.hold, low=low, high=high, seed=seed)
    elif isinstance(task, IkWaypointsTask):
        from robotctl.ik import waypoint_schedule  # IK runs here: every target is solved before the run

        sched = waypoint_schedule(spec, robot, q0, seed=section_seeds(spec).ik)
    else:  # pragma: no cover - the spec's discriminated union admits no other kind
        raise SpecError(f"{spec.where}: task.kind: unsupported {task.kind!r}")
    _check_on_the_tick_grid(sched, spec)
    _check_limits(q0[None], "task.q0", robot, spec)
    _check_limits(sched.q_d_matrix(), "task set-points", robot, spec)
    return sched


def trajectory_schedule(task: TrajectoryTask, robot: Robot, spec: Spec) -> Schedule:
    """The ``trajectory`` task's schedule: a sinusoid, or minimum-jerk moves through joint waypoints."""
    if task.sine is not None:
        sine = task.sine
        fields = ("amplitude", "frequency", "phase", "offset")
        motion = Sinusoid(**{k: per_joint(getattr(sine, k), f"task.sine.{k}", robot, spec) for k in fields})
        start = motion.at(np.zeros(1))[0][0]
        q0 = start if task.q0 is None else per_joint(task.q0, "task.q0", robot, spec)
        sched = sine_trajectory(q0, motion, float(task.duration))
    else:
        points = np.stack([per_joint(q, f"task.waypoints.q[{i}]", robot, spec) for i, q in enumerate(task.waypoints.q)])
        q0 = points[0] if task.q0 is None else per_joint(task.q0, "task.q0", robot, spec)
        sched = minimum_jerk_trajectory(q0, np.array(task.waypoints.times), points)
    _check_on_the_tick_grid(sched, spec)
    _check_limits(q0[None], "task.q0", robot, spec)
    return sched


def _check_on_the_tick_grid(sched: Schedule, spec: Spec) -> None:
    """Every segment must start and end on a control tick (durations are whole control periods)."""
    dt = spec.sim.control_dt
    fields = {SetpointTask: "task.duration", RandomSetpointsTask: "task.hold"}
    fields[TrajectoryTask] = "task.waypoints.times" if getattr(spec.task, "waypoints", None) else "task.duration"
    field = fields.get(type(spec.task), "task.hold / task.transition")
    for seg in sched.segments:
        for t in (seg.start, seg.end):
            ticks = t / dt
            if abs(ticks - round(ticks)) > 1e-9 * max(1.0, ticks):
                raise SpecError(
                    f"{spec.where}: {field}: {seg.duration:g} s is not a whole number of control periods "
                    f"({dt:g} s): {seg.duration / dt:g} ticks"
                )


def _check_limits(q: np.ndarray, field: str, robot: Robot, spec: Spec) -> None:
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    bad = np.argwhere((q < lo - 1e-12) | (q > hi + 1e-12))
    if bad.size:
        row, j = bad[0]
        raise SpecError(
            f"{spec.where}: {field}: joint {robot.joint_names[j]} = {q[row, j]:.4f} rad is outside its "
            f"limits [{lo[j]:.4f}, {hi[j]:.4f}]"
        )


def build_encoders(spec: Spec, robot: Robot) -> Encoders:
    """The sensors of the spec: the robot's encoder counts, exact measurement, or counts given per
    joint; and the measurement noise, seeded by ``sensors.noise_seed`` (else the spec's seed)."""
    sensors = spec.sensors
    counts = sensors.encoder_counts
    if counts == "robot":
        per_rev = robot.encoder_counts
    elif counts == "exact":
        per_rev = None
    else:
        per_rev = per_joint(counts, "sensors.encoder_counts", robot, spec)
    noise = per_joint(sensors.noise_std, "sensors.noise_std", robot, spec)
    return Encoders(per_rev, noise_std=noise, noise_seed=section_seeds(spec).noise)


def build_one_controller(c: ControllerSpec, index: int, robot: Robot, spec: Spec) -> Controller:
    """The controller of ``controllers[index]``: its kind resolved (a file relative to the spec's folder),
    its gravity option and gains checked against the robot."""
    where = f"{spec.where}: controllers[{index}]"
    try:
        cls = controller_class(c.kind, base_dir=spec.folder)
    except (SpecError, KeyError) as exc:  # KeyError: UnknownNameError
        raise SpecError(f"{where}.kind: {exc}") from None
    if c.gravity_compensation is not None and cls.gravity_compensation_default is None:
        raise SpecError(f"{where}.gravity_compensation: {c.kind} has no such option (its law holds g(q)); leave it out")
    gains = {k: per_joint(v, f"controllers[{index}].gains.{k}", robot, spec) for k, v in c.gains.items()}
    try:
        return cls(gains, gravity_compensation=c.gravity_compensation)
    except SpecError as exc:
        raise SpecError(f"{where}.gains: {exc}") from None


def build(spec: Spec) -> Experiment:
    """Load the robot and check the whole spec against it; nothing has run yet."""
    robot, plant = load_plant(spec, load_robot(spec))
    return Experiment(
        spec=spec,
        robot=robot,
        schedule=build_schedule(spec, robot),
        encoders=build_encoders(spec, robot),
        controllers={c.name: build_one_controller(c, i, robot, spec) for i, c in enumerate(spec.controllers)},
        seeds=section_seeds(spec),
        plant_model=plant,
    )
