"""One unit of a sweep: its samples as one batch of the engine per controller, and their metrics rows.

Each sample is its spec resolved as any spec is (:func:`robotctl.build.build`), on the unit's
:class:`~robotctl.build.Arm`: the group's nominal arm (the spec's robot, with a massless payload
body when some sample carries a payload), each sample's simulated model compiled once per
distinct variant, each distinct task built once. The samples' experiments then run together
(:func:`~robotctl.build.batch_engine`: their own models, sensors, noise seeds, references), each
controller with every sample's gains as one row (:meth:`Controller.with_gains
<robotctl.control.Controller.with_gains>`). A rollout's numbers are those of the same sample run
alone by ``robotctl run`` (the engine is bit-identical whatever the batch), so a sweep row equals
the ``metrics.csv`` row of that sample's spec.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np

from robotctl.analysis.lyapunov import rollout_kinetic_energy, spring_energy
from robotctl.build import batch_engine, simulated_models
from robotctl.control import ShapedPD
from robotctl.end_effector import ee_pose_function
from robotctl.kinematics import ee_position_function
from robotctl.logs import Status
from robotctl.metrics import MetricsSettings, metrics_records
from robotctl.robot import Robot
from robotctl.sweep.plan import SweepPlan, Unit, unit_experiments
from robotctl.sweep.store import SAMPLE, UNIT

if TYPE_CHECKING:
    import pandas as pd


MESSAGE = "message"
"""The last column: the engine's message of a run that failed, diverged or was interrupted (else empty)."""


def run_unit(plan: SweepPlan, unit: Unit) -> pd.DataFrame:
    """Every controller of the sweep on every sample of ``unit``: the metrics rows of :mod:`robotctl.metrics`.

    Columns: ``sample``, ``unit``, ``controller``, ``segment``, one per parameter (a value per
    joint as ``<key>.<joint>``), then the metrics of ``metrics.csv`` and ``message`` (:data:`MESSAGE`).
    """
    import pandas as pd

    samples = unit_experiments(plan, unit)
    robot = samples[0].robot
    schedules = [s.schedule for s in samples]
    shaped = any(isinstance(c, ShapedPD) for c in samples[0].controllers.values())
    engine = batch_engine(samples, kinetic_energy=shaped)  # the Lyapunov functions' kinetic energy, as it steps
    models = simulated_models(samples)
    ee_position, ee_pose = ee_position_function(robot, schedules), ee_pose_function(robot, schedules)
    records, rows_of = [], []
    for label, first in samples[0].controllers.items():
        each = [s.controllers[label] for s in samples]
        controller = first.with_gains({g: np.stack([c.gains[g] for c in each]) for g in first.gains})
        rollouts = engine.run(controller, schedules)
        if (rollouts.status == Status.INTERRUPTED).any():
            raise KeyboardInterrupt  # Ctrl-C reached the engine: this unit is not finished, and not written
        energy = None
        if isinstance(controller, ShapedPD):
            energy = rollouts.kinetic_energy  # None where the engine logged none (robotctl.sim.physics.make_physics)
            if energy is None:
                energy = rollout_kinetic_energy(robot, rollouts.q_true, rollouts.qdot_true, models)
        limits = engine.torque_limits
        for b, (i, sample) in enumerate(zip(unit.samples, samples, strict=True)):
            traj = rollouts.trajectory(b)
            if energy is not None:
                rows = len(traj.time)
                traj.lyapunov = energy[:rows, b] + spring_energy(each[b], traj.q_ref - traj.q_true)
            ms = MetricsSettings(
                controller=each[b],
                torque_limits=limits if limits.ndim == 1 else limits[b],
                joint_names=robot.joint_names,
                settings=sample.spec.metrics,
                ee_position=ee_position,
                ee_pose=ee_pose,
            )
            run_rows = metrics_records(traj, sample.schedule, label=label, ms=ms)
            for row in run_rows:
                row[MESSAGE] = traj.message  # why a run failed or diverged (empty when it finished)
            rows_of.append(np.full(len(run_rows), i))
            records.extend(run_rows)
    return _with_parameters(pd.DataFrame(records), np.concatenate(rows_of), plan, unit, robot)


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
