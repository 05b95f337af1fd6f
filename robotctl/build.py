"""Spec -> one resolved experiment: every fact a run derives from its spec, decided here, once.

:func:`build` checks the whole spec against the loaded robot (stage 2 of validation; stage 1 is
:func:`robotctl.spec.load_spec`) and returns a frozen :class:`Experiment`. Nothing downstream
(the engine, the runner, tuning, sweeps, the check, the report, IK) re-checks the spec or looks a
name up again. Each fact, and the one function that decides it:

- the robot: its MJCF, servos converted, torque limits, end effector, physics step and the
  spec's friction overrides (:func:`load_robot`; :meth:`robotctl.robot.Robot.load`);
- the payload's site (:func:`payload_site`) and the simulated plant: the nominal model, or its
  variant with the payload, the scaled masses and friction (:meth:`Arm.plant`), and which of them
  the controller's g(q) knows (``gravity_model``, in :func:`build`);
- per-joint vectors: one value broadcast, any other length refused (:func:`per_joint`), joint
  positions from keyframes (:func:`pose`);
- the reference: set-points, draws, IK waypoints, motions, on the tick grid and within the joint
  limits (:func:`build_schedule`);
- the sensors: encoder counts, noise and its seed (:func:`build_encoders`);
- the controllers: the law by kind, the gains per joint checked against the law's declared gains,
  the gravity option, a task-space law on a Cartesian task only (:func:`build_one_controller`);
- every seed: a section's own, else the spec's (:func:`section_seeds`);
- the substeps per control tick (:func:`robotctl.timing.substeps_of`, read as
  :attr:`Experiment.substeps`) and the control delay.

Every check collects into one :class:`~robotctl.errors.Problems` and :func:`build` raises them
together, one per line (:mod:`robotctl.spec` says how the two stages of checking meet): a check
that fails does not hide the ones after it. Only a robot that cannot be loaded stops the checks
at once, since every other check needs it. :func:`load` reads a spec for building: when its
schema fails, the model checks run on the sections that did validate and their problems join the
schema's.

A tuning's candidates and a sweep's samples are experiments too: the candidates replace a
controller's gains (:meth:`robotctl.control.Controller.with_gains`), a sweep's samples are
built on one :class:`Arm` and run together (:func:`batch_engine`), so that a sweep row equals
that sample's spec run alone by construction.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from robotctl.control import Controller
from robotctl.control.base import GainDesignError, GravityOptionError
from robotctl.control.loading import absolute_kind, build_controller, controller_class
from robotctl.end_effector import EndEffectorChoice, NoFrameError
from robotctl.errors import ModelError, Problems, SpecError, SpecProblems, UnknownNameError
from robotctl.robot import Robot
from robotctl.sensors import Encoders
from robotctl.sim.faults import is_built_in, raised
from robotctl.spec import (
    AutoGains,
    CartesianTask,
    ControllerSpec,
    IkWaypointsTask,
    PartialSpec,
    RandomSetpointsTask,
    ScaleSpec,
    SetpointTask,
    Spec,
    TrajectoryTask,
    load_spec,
    problems_of,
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
from robotctl.timing import TaskLengthError, check_task_length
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

    task = getattr(spec, "task", None)  # a partial spec (robotctl.spec.PartialSpec) whose task did not validate: none
    return Seeds(
        spec=spec.seed,
        task=own(task.seed if isinstance(task, RandomSetpointsTask) else None),
        noise=own(spec.sensors.noise_seed),
        ik=own(task.ik.seed if isinstance(task, IkWaypointsTask) else None),
        tune=own(spec.tune.seed if spec.tune is not None else None),
        sweep=own(spec.sweep.seed if spec.sweep is not None else None),
    )


@dataclass(frozen=True)
class Experiment:
    """A spec resolved against its robot, once: everything a run needs, immutable.

    ``robot`` is the arm as the controller knows it (its g(q), M(q)); ``plant_model`` the simulated
    arm when it differs (a payload, scaled masses or friction: :mod:`robotctl.variants`), else
    None; ``schedule`` the reference; ``encoders`` the sensor model with its noise seed;
    ``controllers`` each law with its gains checked per joint, by label in spec order (``kinds``:
    each one's kind, a file made absolute, by which it is rebuilt where the experiment is
    unpickled: a Ray worker); ``seeds`` every section's seed. A tuning's candidates and a sweep's
    samples are this experiment with fields replaced (:func:`dataclasses.replace`,
    :meth:`Controller.with_gains <robotctl.control.Controller.with_gains>`).
    """

    spec: Spec
    robot: Robot
    schedule: Schedule
    encoders: Encoders
    controllers: Mapping[str, Controller]  # label -> controller, in spec order
    kinds: Mapping[str, str]  # label -> the controller's kind, a file's path absolute
    seeds: Seeds
    plant_model: mujoco.MjModel | None = None
    designs: Mapping[str, Mapping[str, Any]] = dataclasses.field(default_factory=dict)
    """The gains designed for the controllers whose spec said ``gains: auto``, by label: what the design found
    (:meth:`robotctl.analysis.design.GainDesign.as_dict`); empty when no gains were designed."""

    @property
    def plant(self) -> Robot:
        """The simulated arm: the robot on the plant model (the robot itself when there is none)."""
        return self.robot if self.plant_model is None else dataclasses.replace(self.robot, model=self.plant_model)

    @property
    def control_dt(self) -> float:
        """Control period, s."""
        return self.spec.sim.control_dt

    @property
    def substeps(self) -> int:
        """Physics steps per control tick (:func:`robotctl.timing.substeps_of`)."""
        return self.spec.sim.substeps

    @property
    def delay_ticks(self) -> int:
        """Control periods between computing a torque and applying it."""
        return self.spec.sim.delay_ticks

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
            entry["gravity_compensation"] = controller.gravity_option
        if self.spec.robot.actuators == "torque":  # the limits of the converted servos, whatever their source
            data["robot"]["torque_limits"] = self.robot.torque_limits.tolist()
        data["robot"]["damping"] = self.robot.damping.tolist()
        data["robot"]["frictionloss"] = self.robot.frictionloss.tolist()
        counts = self.encoders.counts
        data["sensors"]["encoder_counts"] = "exact" if counts is None else counts.tolist()
        return spec_from_dict(data, source=self.spec.source)

    def engine(self, size: int = 1, *, threads: int = 1, kinetic_energy: bool = False) -> Engine:
        """The sampled-data engine for ``size`` rollouts of this experiment (:func:`batch_engine`)."""
        return batch_engine([self] * size, threads=threads, kinetic_energy=kinetic_energy)

    def __getstate__(self) -> dict[str, Any]:
        """The experiment as data: each controller as its kind, gains and gravity option, rebuilt on unpickling,
        so that a law from a file reaches another process (a Ray worker) by its path."""
        state = dict(self.__dict__)
        state["controllers"] = {
            label: (self.kinds[label], c.gains, c.gravity_option) for label, c in self.controllers.items()
        }
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        recipes = state.pop("controllers")
        self.__dict__.update(state)
        controllers = {
            label: build_controller(kind, gains, gravity_compensation=g) for label, (kind, gains, g) in recipes.items()
        }
        object.__setattr__(self, "controllers", controllers)


def simulated_models(experiments: Sequence[Experiment]) -> list[mujoco.MjModel] | None:
    """The model each experiment simulates (its plant, else its robot's), or None when none has a plant of its own."""
    if all(e.plant_model is None for e in experiments):
        return None
    return [e.plant.model for e in experiments]


def batch_engine(experiments: Sequence[Experiment], *, threads: int = 1, kinetic_energy: bool = False) -> Engine:
    """One engine for B experiments that share their robot and timing and differ in what a rollout may have of
    its own (the samples of a sweep's unit, or B copies of one): each one's simulated model and sensors.

    The encoder counts, noise and noise seed of each become a row of one sensor model
    (:meth:`Encoders.stacked <robotctl.sensors.Encoders.stacked>`); each simulates its plant, or the
    robot's model when none has one. ``kinetic_energy``: the rollouts log the arm's kinetic energy
    (:class:`~robotctl.sim.Engine`).
    """
    from robotctl.sim import Engine

    first = experiments[0]
    models = simulated_models(experiments)
    same = all(e.encoders is first.encoders for e in experiments)
    sensors = first.encoders if same else Encoders.stacked([e.encoders for e in experiments], first.robot.n_joints)
    return Engine(
        first.robot,
        control_dt=first.control_dt,
        size=len(experiments),
        sensors=sensors,
        threads=threads,
        delay_ticks=first.delay_ticks,
        models=models,
        kinetic_energy=kinetic_energy,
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


def end_effector_choice(spec: Spec) -> EndEffectorChoice | None:
    """The spec's ``robot.end_effector`` as an :class:`EndEffectorChoice` (None: the default rule)."""
    ee = spec.robot.end_effector
    if ee is None:
        return None
    if isinstance(ee, str):
        return EndEffectorChoice(site=ee)
    return EndEffectorChoice(site=ee.site, body=ee.body, offset=tuple(ee.offset))


def load_robot(spec: Spec, problems: Problems | None = None) -> Robot:
    """The spec's robot with its friction overrides and physics step applied.

    A robot that cannot be loaded is a SpecError at once; a friction override of the wrong length
    is recorded in ``problems`` and not applied (None: raised after the other override is checked).
    """
    own = problems is None
    problems = problems_of(spec.where) if problems is None else problems
    base_dir = spec.folder
    r = spec.robot
    try:
        robot = Robot.load(
            r.model,
            base_dir=base_dir,
            physics_dt=spec.sim.physics_dt,
            actuators=r.actuators,
            torque_limits=r.torque_limits,
            end_effector=end_effector_choice(spec),
        )
    except (ModelError, UnknownNameError) as exc:
        raise SpecError(f"{spec.where}: {getattr(exc, 'field', None) or 'robot.model'}: {exc}") from None
    for name in ("damping", "frictionloss"):
        values = getattr(spec.robot, name)
        if values is not None:
            with problems.check():
                arr = per_joint(values, f"robot.{name}", robot, spec)
                getattr(robot.model, f"dof_{name}")[robot.dof_adr] = arr
    if own:
        problems.raise_if_any()
    return robot


def model_edits(spec: Spec, robot: Robot) -> ModelEdits:
    """The spec's payload and scale factors as :class:`ModelEdits` of ``robot``, vectors checked per joint."""
    payload, scale = spec.robot.payload, spec.robot.scale
    problems = problems_of(spec.where)
    vectors: dict[str, np.ndarray | None] = {}
    given = {k: getattr(spec.robot, k) for k in ("damping", "frictionloss")}
    fields = {**{k: (v, f"robot.{k}") for k, v in given.items()}}
    fields.update({f"{k}_scale": (getattr(scale, k), f"robot.scale.{k}") for k in ScaleSpec.model_fields})
    for key, (values, field) in fields.items():
        vectors[key] = None
        if values is not None:
            with problems.check():
                vectors[key] = per_joint(values, field, robot, spec)
    problems.raise_if_any()
    return ModelEdits(
        payload_mass=0.0 if payload is None else payload.mass,
        payload_inertia=(0.0, 0.0, 0.0) if payload is None else tuple(payload.inertia),
        **vectors,
    )


def payload_site(spec: Spec, robot: Robot) -> str | None:
    """The site the spec's payload sits at: ``robot.payload.site``, else the end effector's; None without a payload.

    For a body end effector that is the site robotctl added to it. A site the robot lacks is a
    :class:`SpecError` naming ``robot.payload.site``.
    """
    payload = spec.robot.payload
    if payload is None:
        return None
    if payload.site is None:
        return mujoco.mj_id2name(robot.model, mujoco.mjtObj.mjOBJ_SITE, robot.end_effector.site)
    try:
        robot.site(payload.site, field="robot.payload.site")
    except NoFrameError as exc:
        raise SpecError(f"{spec.where}: robot.payload.site: {exc}") from None
    return payload.site


class Arm:
    """The arm of one experiment or of the samples of a sweep's unit: the controller's nominal robot, and the
    variants of it they simulate.

    ``robot`` is the spec's arm as loaded (:func:`load_robot`); ``payload_site`` where a payload
    sits (:func:`payload_site`; None: no experiment carries one). The nominal robot is ``robot``,
    with a massless payload body when payloads are carried (a body without mass changes no
    number). A spec whose arm is not varied (no payload, no scale other than 1) and whose
    friction overrides are ``robot``'s simulates the nominal model; any other gets its variant,
    compiled once per distinct :class:`~robotctl.variants.ModelEdits`. Schedules are built once
    per distinct task and seed (an ``ik_waypoints`` task solves IK once).
    """

    def __init__(self, spec: Spec, robot: Robot, *, payload_site: str | None) -> None:
        self.spec, self.payload_site = spec, payload_site
        self._variants = ModelVariants(robot, payload_site=payload_site) if payload_site is not None else None
        self.nominal = robot if self._variants is None else self._variants.nominal()
        self._loaded = robot
        self._compiled: dict[tuple, mujoco.MjModel] = {}
        self._schedules: dict[str, Schedule] = {}

    @classmethod
    def of(cls, spec: Spec, problems: Problems | None = None) -> Arm:
        """The arm of one spec: its robot, its payload's site (problems recorded in ``problems``; None: raised)."""
        own = problems is None
        problems = problems_of(spec.where) if problems is None else problems
        robot = load_robot(spec, problems)
        site = None
        with problems.check():
            site = payload_site(spec, robot)
        if own:
            problems.raise_if_any()
        return cls(spec, robot, payload_site=site)

    def carries(self, spec: Spec) -> bool:
        """Whether this arm can carry ``spec``'s payload: it has none, or the arm knows its site (else the site's
        problem was reported by :meth:`of`)."""
        return spec.robot.payload is None or self.payload_site is not None

    def plant(self, spec: Spec) -> mujoco.MjModel | None:
        """The model ``spec`` simulates: None for the nominal one, else its variant (compiled once per edits)."""
        own = self.spec.robot
        if not spec.robot.varied and (spec.robot.damping, spec.robot.frictionloss) == (own.damping, own.frictionloss):
            return None
        if self._variants is None:
            self._variants = ModelVariants(self._loaded)
        edits = model_edits(spec, self.nominal)
        key = edits.key()
        if key not in self._compiled:
            self._compiled[key] = self._variants.model(edits)
        return self._compiled[key]

    def schedule(self, spec: Spec) -> Schedule:
        """``spec``'s reference on the nominal robot (:func:`build_schedule`), built once per task, seed and control
        period (a cartesian task's path is converted at the control rate)."""
        key = json.dumps([spec.task.model_dump(mode="json"), spec.seed, spec.sim.control_dt])
        if key not in self._schedules:
            self._schedules[key] = build_schedule(spec, self.nominal)
        return self._schedules[key]


def task_length(spec: Spec) -> tuple[float, str]:
    """How long the spec's task lasts, s, as its fields say before anything is built, and the field that says it."""
    task = spec.task
    if isinstance(task, SetpointTask):
        return float(task.duration), "task.duration"
    if isinstance(task, RandomSetpointsTask):
        return float(task.count) * float(task.hold), "task.count x task.hold"
    if isinstance(task, TrajectoryTask):
        return (float(task.duration), "task.duration") if task.waypoints is None else (
            float(task.waypoints.times[-1]), "task.waypoints.times")  # fmt: skip
    if isinstance(task, CartesianTask):  # at least the given traversal time; the path's length is known once converted
        return task.repeat * (float(task.timing.duration or 0.0) + float(task.hold)), "task.timing"
    targets = task.targets if isinstance(task.targets, dict | list) else None  # a file: its count is read later
    count = len(targets) if targets is not None else 1
    return count * (float(task.hold) + float(task.transition)), "task.hold + task.transition"


def build_schedule(spec: Spec, robot: Robot) -> Schedule:
    """The task's reference schedule, with joint-limit checks on every set-point (every problem at once); a task
    longer than :data:`robotctl.timing.MAX_TICKS` ticks is refused before anything is drawn or allocated."""
    return _schedule(spec, robot, on_grid=True, solve=True)


def _schedule(spec: Spec, robot: Robot, *, on_grid: bool, solve: bool) -> Schedule | None:
    """:func:`build_schedule`; ``on_grid``: check the segments against the control period and the task's length
    in ticks (``sim`` is valid); ``solve``: solve an ``ik_waypoints`` task's targets (else None is returned after
    its q0 is checked)."""
    duration, field = task_length(spec)
    if on_grid:
        _check_task_length(duration, spec, field=field)
    task = spec.task
    if isinstance(task, TrajectoryTask):
        sched = trajectory_schedule(task, robot, spec, on_grid=on_grid)
        if on_grid:
            _check_limits(sched.reference(spec.sim.control_dt), "task reference", robot, spec)
        return sched
    problems = problems_of(spec.where)
    q0 = q_d = low = high = None
    with problems.check():
        q0 = pose(task.q0, "task.q0", robot, spec)
    if isinstance(task, SetpointTask):
        with problems.check():
            if task.q_d is None:
                q_d = per_joint(task.q_d_offset, "task.q_d_offset", robot, spec)
            else:
                q_d = pose(task.q_d, "task.q_d", robot, spec)
    elif isinstance(task, RandomSetpointsTask):
        with problems.check():
            low = per_joint(task.low, "task.low", robot, spec)
        with problems.check():
            high = per_joint(task.high, "task.high", robot, spec)
        if low is not None and high is not None and np.any(high < low):
            problems.add("task.high must not be below task.low")
    if q0 is not None:
        with problems.check():
            _check_limits(q0[None], "task.q0", robot, spec)
    if isinstance(task, SetpointTask) and q_d is not None and (task.q_d is not None or q0 is not None):
        q_d = q_d if task.q_d is not None else q0 + q_d
        with problems.check():
            _check_limits(q_d[None], "task.q_d" if task.q_d is not None else "task.q_d_offset", robot, spec)
    problems.raise_if_any()
    if isinstance(task, SetpointTask):
        sched = setpoint(q0, q_d, task.duration)
    elif isinstance(task, RandomSetpointsTask):
        seed = section_seeds(spec).task
        sched = random_setpoints(q0, count=task.count, hold=task.hold, low=low, high=high, seed=seed)
    elif isinstance(task, IkWaypointsTask):
        if not solve:
            return None
        from robotctl.ik import waypoint_schedule  # IK runs here: every target is solved before the run

        sched = waypoint_schedule(spec, robot, q0, seed=section_seeds(spec).ik)
    elif isinstance(task, CartesianTask):
        from robotctl.ik.path import cartesian_schedule  # the path is converted to joints here, before the run

        sched = cartesian_schedule(spec, robot, q0)
        _check_limits(sched.reference(spec.sim.control_dt), "task reference", robot, spec)
    else:  # pragma: no cover - the spec's discriminated union admits no other kind
        raise SpecError(f"{spec.where}: task.kind: unsupported {task.kind!r}")
    with problems.check():
        if on_grid:
            _check_task_length(sched.duration, spec, field=field)  # an ik_waypoints file's targets, a path
            _check_on_the_tick_grid(sched, spec)
    if not isinstance(task, SetpointTask):  # a set-point's limits were checked above
        with problems.check():
            _check_limits(sched.q_d_matrix(), "task set-points", robot, spec)
    problems.raise_if_any()
    return sched


def trajectory_schedule(task: TrajectoryTask, robot: Robot, spec: Spec, *, on_grid: bool = True) -> Schedule:
    """The ``trajectory`` task's schedule: a sinusoid, or minimum-jerk moves through joint waypoints.

    Every vector of the wrong length is reported at once; ``on_grid``: check the segments against the
    control period.
    """
    problems = problems_of(spec.where)
    vectors: dict[str, np.ndarray] = {}

    def vector(values: list[float], field: str) -> None:
        with problems.check():
            vectors[field] = per_joint(values, field, robot, spec)

    if task.sine is not None:
        fields = ("amplitude", "frequency", "phase", "offset")
        for k in fields:
            vector(getattr(task.sine, k), f"task.sine.{k}")
    else:
        for i, q in enumerate(task.waypoints.q):
            vector(q, f"task.waypoints.q[{i}]")
    if task.q0 is not None:
        vector(task.q0, "task.q0")
    problems.raise_if_any()
    if task.sine is not None:
        motion = Sinusoid(**{k: vectors[f"task.sine.{k}"] for k in fields})
        q0 = vectors.get("task.q0", motion.at(np.zeros(1))[0][0])
        sched = sine_trajectory(q0, motion, float(task.duration))
    else:
        points = np.stack([vectors[f"task.waypoints.q[{i}]"] for i in range(len(task.waypoints.q))])
        q0 = vectors.get("task.q0", points[0])
        sched = minimum_jerk_trajectory(q0, np.array(task.waypoints.times), points)
    with problems.check():
        if on_grid:
            _check_on_the_tick_grid(sched, spec)
    with problems.check():
        _check_limits(q0[None], "task.q0", robot, spec)
    problems.raise_if_any()
    return sched


def _check_task_length(duration: float, spec: Spec, *, field: str) -> None:
    """:func:`robotctl.timing.check_task_length` of ``duration`` s at the spec's control period, as a spec error."""
    try:
        check_task_length(duration, spec.sim.control_dt, field=field)
    except TaskLengthError as exc:
        raise SpecError(f"{spec.where}: {exc}") from None


def _check_on_the_tick_grid(sched: Schedule, spec: Spec) -> None:
    """Every segment must start and end on a control tick (durations are whole control periods)."""
    dt = spec.sim.control_dt
    fields = {SetpointTask: "task.duration", RandomSetpointsTask: "task.hold"}
    fields[CartesianTask] = "task.path.waypoints.times"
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
            f"limits [{lo[j]:.4f}, {hi[j]:.4f}]{_degrees_hint(robot, lo[j], hi[j])}"
        )


DEGREE_SIZED = 2 * math.pi * math.pi / 180
"""A joint range within +-this (rad) reads 2 pi or less as written in degrees: likely radians read as degrees."""


def _degrees_hint(robot: Robot, lo: float, hi: float) -> str:
    """The hint for a joint range (rad) that looks like radians written in an MJCF whose angles are in degrees
    (MuJoCo's default unless ``<compiler angle="radian"/>``), else ``""``."""
    if max(abs(lo), abs(hi)) > DEGREE_SIZED:
        return ""
    try:
        degrees = mujoco.MjSpec.from_file(str(robot.path)).compiler.degree
    except ValueError:  # pragma: no cover - the model compiled from this file at load
        return ""
    if not degrees:
        return ""
    written = f"{math.degrees(lo):.4g} {math.degrees(hi):.4g}"
    return (
        f"; {robot.path.name} gives angles in degrees (MuJoCo's default), so its range {written!r} is in "
        f'degrees: if it is meant in radians, add <compiler angle="radian"/> to the MJCF'
    )


def build_encoders(spec: Spec, robot: Robot) -> Encoders:
    """The sensors of the spec: the robot's encoder counts, exact measurement, or counts given per
    joint; and the measurement noise, seeded by ``sensors.noise_seed`` (else the spec's seed)."""
    sensors = spec.sensors
    counts = sensors.encoder_counts
    problems = problems_of(spec.where)
    per_rev = noise = None
    if counts == "robot":
        per_rev = robot.encoder_counts
    elif counts != "exact":
        with problems.check():
            per_rev = per_joint(counts, "sensors.encoder_counts", robot, spec)
    with problems.check():
        noise = per_joint(sensors.noise_std, "sensors.noise_std", robot, spec)
    problems.raise_if_any()
    return Encoders(per_rev, noise_std=noise, noise_seed=section_seeds(spec).noise)


class UndesignedGainsError(SpecError):
    """A controller's ``gains: auto`` reached :func:`build` undesigned (its law can be designed, the design comes first:
    :func:`robotctl.analysis.design.designed_spec`)."""


def build_one_controller(c: ControllerSpec, index: int, robot: Robot, spec: Spec) -> Controller:
    """The controller of ``controllers[index]``: its kind resolved (a file relative to the spec's folder), its
    gains per joint of ``robot``, checked against the law's declared gains, and its gravity option."""
    where = f"{spec.where}: controllers[{index}]"
    try:
        cls = controller_class(c.kind, base_dir=spec.folder)
    except (SpecError, KeyError) as exc:  # KeyError: UnknownNameError
        raise SpecError(f"{where}.kind: {exc}") from None
    problems = problems_of(spec.where)
    if "task_space" in cls.needs and not isinstance(spec.task, CartesianTask):
        problems.add(
            f"controllers[{index}].kind: {c.kind} needs the task-space context, which only a cartesian task has "
            f"(task.kind: {spec.task.kind})"
        )
    if isinstance(c.gains, AutoGains):  # what the design will need of the law, then the refusal to build undesigned
        if not cls.designable():
            problems.add(f"controllers[{index}].gains: auto: {GainDesignError(cls.__name__)}")
        _check_gravity_option(cls, c, index, problems)
        problems.raise_if_any()
        raise UndesignedGainsError(
            f"{where}.gains: auto: designed gains are made before the experiment is built "
            "(robotctl.analysis.design.designed_spec; robotctl run, check, tune and sweep do it)"
        )
    gains: dict[str, np.ndarray] = {}
    for k, v in c.gains.items():
        with problems.check():
            gains[k] = per_joint(v, f"controllers[{index}].gains.{k}", robot, spec)
    if problems:  # the law's own checks of what it was given, without the gains of the wrong length
        try:
            cls.check_gain_names(c.gains)
        except SpecError as exc:
            problems.add(f"controllers[{index}].gains: {exc}")
        _check_gravity_option(cls, c, index, problems)
        problems.raise_if_any()
    try:
        return cls(gains, gravity_compensation=c.gravity_compensation)
    except GravityOptionError as exc:
        raise SpecError(f"{where}.gravity_compensation: {exc}") from None
    except SpecError as exc:
        raise SpecError(f"{where}.gains: {exc}") from None
    except Exception as exc:  # a user law's constructor: its fault, named in one line
        if is_built_in(cls):
            raise
        raise SpecError(f"{where}.kind: {c.kind}: {cls.__name__}(...) {raised(exc, cls)}") from None


def _check_gravity_option(cls: type[Controller], c: ControllerSpec, index: int, problems: Problems) -> None:
    """Record in ``problems`` a gravity option ``controllers[index]`` gives a law without one."""
    try:
        cls.check_gravity_option(c.gravity_compensation)
    except SpecError as exc:
        problems.add(f"controllers[{index}].gravity_compensation: {exc}")


def build(spec: Spec, *, arm: Arm | None = None) -> Experiment:
    """Resolve ``spec`` against its robot into one :class:`Experiment`; nothing has run yet.

    Every check of the spec against the arm happens here, each fact decided once: the robot
    (:func:`load_robot`), the simulated plant and the payload's site (:class:`Arm`), the reference
    (:func:`build_schedule`), the sensors (:func:`build_encoders`), the controllers
    (:func:`build_one_controller`), the seeds (:func:`section_seeds`); the substeps are the spec's
    (:func:`robotctl.timing.substeps_of`). ``arm``: the arm of a sweep's unit, shared by its
    samples (default: the spec's own, :meth:`Arm.of`). Every problem found is raised at once
    (:class:`~robotctl.errors.SpecProblems`).
    """
    problems = problems_of(spec.where)
    arm = Arm.of(spec, problems) if arm is None else arm
    plant = schedule = encoders = None
    with problems.check():
        plant = arm.plant(spec) if arm.carries(spec) else None
    with problems.check():
        schedule = arm.schedule(spec)
    with problems.check():
        encoders = build_encoders(spec, arm.nominal)
    controllers = {}
    for i, c in enumerate(spec.controllers):
        with problems.check():
            controllers[c.name] = build_one_controller(c, i, arm.nominal, spec)
    check_tune_bounds(spec, arm.nominal, problems)
    problems.raise_if_any()
    robot = arm.nominal
    if spec.robot.gravity_model == "actual" and plant is not None:  # the controller knows the simulated arm
        robot, plant = dataclasses.replace(robot, model=plant), None
    return Experiment(
        spec=spec,
        robot=robot,
        schedule=schedule,
        encoders=encoders,
        controllers=controllers,
        kinds={c.name: absolute_kind(c.kind, spec.folder) for c in spec.controllers},
        seeds=section_seeds(spec),
        plant_model=plant,
    )


def model_problems(partial: PartialSpec) -> list[str]:
    """The problems the checks against the model find in what validated of a spec (:class:`PartialSpec`).

    The checks of :func:`build`, each on the sections it reads and only when those validated: none
    without a valid robot; the reference without the tick grid when ``sim`` did not validate, and
    without solving an ``ik_waypoints`` task's targets (its q0 is checked); the controllers that
    validated, by their index.
    """
    spec, valid = partial.spec, partial.valid
    if "robot" not in valid:
        return []
    problems = problems_of(spec.where)
    try:
        arm = Arm.of(spec, problems)
    except SpecError as exc:
        problems.add(exc)
        return problems.problems
    with problems.check():
        if arm.carries(spec):
            arm.plant(spec)
    if "task" in valid:
        with problems.check():
            _schedule(spec, arm.nominal, on_grid="sim" in valid, solve=False)
    if "sensors" in valid:
        with problems.check():
            build_encoders(spec, arm.nominal)
    for i, c in partial.controllers.items():
        with problems.check(), contextlib.suppress(UndesignedGainsError):  # designable: designed later
            build_one_controller(c, i, arm.nominal, spec)
    if "tune" in valid:
        check_tune_bounds(spec, arm.nominal, problems)
    return problems.problems


def check_tune_bounds(spec: Spec, robot: Robot, problems: Problems) -> None:
    """Record in ``problems`` every ``tune.bounds`` vector of the wrong length for ``robot`` (the search box itself
    is the tuning's, :func:`robotctl.tune.problem.search_box`; its lengths are checked here, with the others)."""
    bounds = spec.tune.bounds if spec.tune is not None else None
    for gain, (lower, upper) in (bounds or {}).items():
        for side, values in ((0, lower), (1, upper)):
            with problems.check():
                per_joint(values, f"tune.bounds.{gain}[{side}]", robot, spec)


def load(spec: Spec | str | Path) -> Spec:
    """A spec to build: a :class:`Spec` as it is, else a YAML file or a built-in experiment's name, validated.

    A spec whose schema fails raises one :class:`~robotctl.errors.SpecProblems` listing the schema's
    problems and those the checks against the model find in the sections that validated
    (:func:`model_problems`): every problem at once.
    """
    if isinstance(spec, Spec):
        return spec
    with every_problem():
        return load_spec(spec)


def from_dict(data: Any, *, source: Path | None = None) -> Spec:
    """:func:`load` of a mapping (as read from YAML): :func:`robotctl.spec.spec_from_dict` with the model's checks."""
    with every_problem():
        return spec_from_dict(data, source=source)


@contextmanager
def every_problem() -> Iterator[None]:
    """Inside: a :class:`~robotctl.errors.SpecProblems` of the schema gets the model's problems added
    (:func:`model_problems` of its partial spec) before it leaves."""
    try:
        yield
    except SpecProblems as exc:
        if not isinstance(exc.partial, PartialSpec):
            raise
        problems = problems_of(exc.where)
        for p in exc.problems + model_problems(exc.partial):
            problems.add(p)
        raise SpecProblems(exc.where, problems.sorted()) from None
