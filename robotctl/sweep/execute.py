"""One unit of a sweep: its samples as one batch of the engine per controller, and their metrics rows.

The controller's side is the group's nominal arm (the spec's robot, with a massless payload body
when some sample carries a payload); each sample brings its own simulated model (compiled once
per distinct variant), sensors (encoder counts, noise and its seed), reference (its set-points,
seeds) and gains. A rollout's numbers are those of the same sample run alone by ``robotctl run``
(the engine is bit-identical whatever the batch), so a sweep row equals the ``metrics.csv`` row of
that sample's spec.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from robotctl.analysis.lyapunov import rollout_kinetic_energy, spring_energy
from robotctl.build import build_encoders, build_one_controller, build_schedule, load_robot, model_edits, payload_site
from robotctl.control import ShapedPD
from robotctl.errors import SpecError
from robotctl.kinematics import ee_position_function
from robotctl.logs import Status
from robotctl.metrics import MetricsSettings, run_metrics
from robotctl.robot import Robot
from robotctl.sensors import Encoders
from robotctl.sim import Engine
from robotctl.spec import Spec, spec_from_dict
from robotctl.sweep import paths
from robotctl.sweep.plan import PER_ROLLOUT, PLANT, SweepPlan, Unit
from robotctl.tasks import Schedule
from robotctl.variants import ModelVariants

if TYPE_CHECKING:
    import pandas as pd

SAMPLE, UNIT = "sample", "unit"
"""The columns that name a row's sample and unit (then ``controller``, ``segment``, the parameters, the metrics)."""


@dataclass
class UnitArms:
    """The arms of one unit: the controller's (nominal), and each sample's simulated model (None: the nominal)."""

    nominal: Robot
    plants: list[mujoco.MjModel | None]

    @property
    def models(self) -> list[mujoco.MjModel] | None:
        """One model per rollout for the engine, or None when every sample runs the nominal arm."""
        if all(p is None for p in self.plants):
            return None
        return [self.nominal.model if p is None else p for p in self.plants]

    def plant(self, b: int) -> Robot:
        """Sample ``b``'s simulated arm."""
        model = self.plants[b]
        return self.nominal if model is None else dataclasses.replace(self.nominal, model=model)


def group_spec(plan: SweepPlan, unit: Unit) -> Spec:
    """The unit's shared spec: its first sample's, with every per-rollout field as the sweep's spec has it."""
    data = plan.sample_data(unit.samples[0])
    own = PER_ROLLOUT if (data["robot"].get("gravity_model") != "actual") else PER_ROLLOUT[len(PLANT) :]
    for loc in own:
        ours = paths.get(data, loc[:-1]) if len(loc) > 1 else data
        theirs = paths.get(plan.base, loc[:-1]) if len(loc) > 1 else plan.base
        if isinstance(ours, dict):
            if isinstance(theirs, dict) and loc[-1] in theirs:
                ours[loc[-1]] = theirs[loc[-1]]
            else:
                ours.pop(loc[-1], None)
    for controller, original in zip(data["controllers"], plan.base["controllers"], strict=True):
        controller["gains"] = original["gains"]
    return spec_from_dict(data, source=plan.spec.source)


def unit_arms(shared: Spec, specs: list[Spec]) -> UnitArms:
    """The nominal arm of ``shared`` and each sample's simulated model (variants by ``mujoco.MjSpec``)."""
    robot = load_robot(shared)
    sites = {payload_site(s, robot) for s in specs} - {None}
    if len(sites) > 1:
        raise SpecError(f"{shared.where}: sweep: robot.payload.site: one site for every sample, found {sorted(sites)}")
    site = next(iter(sites), None)
    variants = ModelVariants(robot, payload_site=site)
    nominal = variants.nominal()
    compiled: dict[tuple, mujoco.MjModel] = {}
    plants: list[mujoco.MjModel | None] = []
    for spec in specs:
        same_friction = (
            spec.robot.damping == shared.robot.damping and spec.robot.frictionloss == shared.robot.frictionloss
        )
        if not spec.robot.varied and same_friction:
            plants.append(None)
            continue
        edits = model_edits(spec, nominal)
        key = edits.key()
        if key not in compiled:
            compiled[key] = variants.model(edits)
        plants.append(compiled[key])
    if shared.robot.gravity_model == "actual" and plants[0] is not None:  # one plant per unit (the group key)
        return UnitArms(dataclasses.replace(nominal, model=plants[0]), [None] * len(specs))
    return UnitArms(nominal, plants)


def unit_sensors(specs: list[Spec], robot: Robot) -> Encoders:
    """One sensor model for the batch: each sample's encoder counts, noise and noise seed as a row."""
    each = [build_encoders(s, robot) for s in specs]
    counts = None if each[0].counts is None else np.stack([e.counts for e in each])
    noise = [np.zeros(robot.n_joints) if e.noise_std is None else e.noise_std for e in each]
    return Encoders(counts, noise_std=np.stack(noise), noise_seed=[int(e.noise_seed) for e in each])


def unit_schedules(specs: list[Spec], shared: Spec, robot: Robot) -> list[Schedule]:
    """Each sample's reference: the shared one where the sample's task and seed are the spec's, else its own."""
    built: dict[str, Schedule] = {}

    def schedule(spec: Spec) -> Schedule:
        key = json.dumps([spec.task.model_dump(mode="json"), spec.seed])
        if key not in built:
            built[key] = build_schedule(spec, robot)
        return built[key]

    schedule(shared)
    return [schedule(s) for s in specs]


def run_unit(plan: SweepPlan, unit: Unit) -> pd.DataFrame:
    """Every controller of the sweep on every sample of ``unit``: the metrics rows of :mod:`robotctl.metrics`.

    Columns: ``sample``, ``unit``, ``controller``, ``segment``, one per parameter (a value per
    joint as ``<key>.<joint>``), then the metrics of ``metrics.csv``.
    """
    import pandas as pd

    specs = [plan.sample_spec(i) for i in unit.samples]
    shared = group_spec(plan, unit)
    arms = unit_arms(shared, specs)
    robot = arms.nominal
    schedules = unit_schedules(specs, shared, robot)
    engine = Engine(
        robot,
        control_dt=shared.sim.control_dt,
        size=len(specs),
        sensors=unit_sensors(specs, robot),
        models=arms.models,
        delay_ticks=shared.sim.delay_ticks,
    )
    ee_position = ee_position_function(robot, schedules)
    frames, samples = [], []
    for index, cspec in enumerate(shared.controllers):
        per_sample = [build_one_controller(s.controllers[index], index, robot, s) for s in specs]
        gains = {g: np.stack([c.gains[g] for c in per_sample]) for g in per_sample[0].gains}
        controller = type(per_sample[0])(gains, gravity_compensation=cspec.gravity_compensation)
        rollouts = engine.run(controller, schedules)
        if (rollouts.status == Status.INTERRUPTED).any():
            raise KeyboardInterrupt  # Ctrl-C reached the engine: this unit is not finished, and not written
        energy = None
        if isinstance(controller, ShapedPD):
            energy = rollout_kinetic_energy(robot, rollouts.q_true, rollouts.qdot_true, arms.models)
        limits = engine.torque_limits
        for b, i in enumerate(unit.samples):
            traj = rollouts.trajectory(b)
            if energy is not None:
                rows = len(traj.time)
                traj.lyapunov = energy[:rows, b] + spring_energy(per_sample[b], traj.q_ref - traj.q_true)
            ms = MetricsSettings(
                controller=per_sample[b],
                torque_limits=limits if limits.ndim == 1 else limits[b],
                joint_names=robot.joint_names,
                settings=specs[b].metrics,
                ee_position=ee_position,
            )
            frame = run_metrics(traj, schedules[b], label=cspec.name, ms=ms)
            samples.append(np.full(len(frame), i))
            frames.append(frame)
    return _with_parameters(pd.concat(frames, ignore_index=True), np.concatenate(samples), plan, unit, robot)


def _with_parameters(
    metrics: pd.DataFrame, samples: np.ndarray, plan: SweepPlan, unit: Unit, robot: Robot
) -> pd.DataFrame:
    """``sample``, ``unit``, the metrics' ``controller`` and ``segment``, each row's parameter columns, the metrics.

    ``samples``: the sample of each row of ``metrics``, ``(rows,)``.
    """
    import pandas as pd

    per_sample = {i: parameter_columns(plan, i, robot.joint_names) for i in unit.samples}
    columns = list(per_sample[unit.samples[0]])
    parameters = pd.DataFrame({c: [per_sample[i][c] for i in samples] for c in columns}, index=metrics.index)
    head = pd.DataFrame({SAMPLE: samples, UNIT: unit.index}, index=metrics.index)
    return pd.concat([head, metrics.iloc[:, :2], parameters, metrics.iloc[:, 2:]], axis=1)


def parameter_columns(plan: SweepPlan, i: int, joint_names: tuple[str, ...]) -> dict[str, Any]:
    """Sample ``i``'s parameter values as columns: ``<key>``, or ``<key>.<joint>`` for a value per joint."""
    out: dict[str, Any] = {}
    for key, value in plan.values[i].items():
        if isinstance(value, list) and len(value) == len(joint_names):
            out.update({f"{key}.{j}": v for j, v in zip(joint_names, value, strict=True)})
        elif isinstance(value, list) and len(value) == 1:
            out[key] = value[0]
        else:
            out[key] = value if not isinstance(value, list) else json.dumps(value)
    return out
