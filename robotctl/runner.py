"""``robotctl.run(spec)``: everything ``robotctl run`` does, as one call.

Each controller of the spec runs the same task on a fresh copy of the arm; their metrics and time
series are gathered into two DataFrames and written to one run folder. Ctrl-C stops the run at
the current tick; what was finished is still written and the result says it was interrupted.
"""

from __future__ import annotations

import dataclasses
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from robotctl.analysis.design import build_designed
from robotctl.analysis.lyapunov import lyapunov
from robotctl.build import Experiment, load
from robotctl.end_effector import ee_pose_function
from robotctl.interrupts import SigintGuard
from robotctl.kinematics import ee_position_function
from robotctl.logs import Status, Trajectory
from robotctl.metrics import MetricsSettings, run_metrics
from robotctl.results import cartesian_reference_frame, new_run_dir, timeseries_frame, versions, write_tables
from robotctl.spec import Spec

if TYPE_CHECKING:
    from robotctl.analysis.check import CheckReport

Progress = Callable[[str, int, int], None]
"""``progress(controller_label, done_ticks, total_ticks)``."""


@dataclass
class RunResult:
    """What one run produced. ``metrics`` and ``timeseries`` are the tables written to ``run_dir``."""

    spec: Spec
    experiment: Experiment
    metrics: pd.DataFrame
    trajectories: dict[str, Trajectory]
    summary: dict[str, Any]
    run_dir: Path | None = None
    statuses: dict[str, Status] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when every controller ran to the end without diverging."""
        return all(s == Status.OK for s in self.statuses.values())

    interrupted_by_user: bool = False

    @cached_property
    def timeseries(self) -> pd.DataFrame:
        """Every logged sample as one wide table (``timeseries.parquet``), made on first use."""
        exp = self.experiment
        ee_pose = ee_pose_function(exp.robot, [exp.schedule])
        frames = [
            timeseries_frame(t, exp.schedule, exp.robot.joint_names, k, ee_pose=ee_pose)
            for k, t in self.trajectories.items()
        ]
        return pd.concat(frames, ignore_index=True)

    @property
    def interrupted(self) -> bool:
        """True when Ctrl-C stopped the run (during a simulation, or while results were written)."""
        return self.interrupted_by_user or Status.INTERRUPTED in self.statuses.values()


def run(
    spec: Spec | Experiment | str | Path,
    *,
    out: str | Path | None = None,
    write: bool = True,
    progress: Progress | None = None,
    spawn: bool = False,
    force: bool = False,
    rerun: bool | None = None,
    check: CheckReport | None = None,
) -> RunResult:
    """Run every controller of ``spec`` (a :class:`Spec`, a YAML path, a built-in experiment's name, or a built
    experiment) and write the run folder: what ``robotctl run`` does, with its options and defaults.

    ``out`` overrides the run folder (a folder that already holds files is refused unless ``force``);
    ``write=False`` keeps everything in memory. ``spawn`` opens a rerun viewer and streams each
    controller to it as soon as it has run (needs a display). ``rerun``: write ``run.rrd`` or not
    (None: the spec's ``outputs.rerun``; ``robotctl run --no-rerun`` is False). ``check``: the experiment's check
    (:func:`~robotctl.analysis.check.check_experiment`) where the caller made it already (``robotctl run`` prints its
    line before the run), for the report; None: made here before the run, when a report is written (a law that
    raises where the check evaluates it then stops the run before it starts, as ``robotctl run`` does).
    """
    if isinstance(spec, Experiment):
        exp, spec = spec, spec.spec
    else:
        spec = load(spec)
        exp = None
    if rerun is not None and rerun != spec.outputs.rerun:
        spec = spec.model_copy(update={"outputs": spec.outputs.model_copy(update={"rerun": rerun})})
        exp = None if exp is None else dataclasses.replace(exp, spec=spec)
    if exp is None:  # every check, and the design of gains: auto, before anything runs
        exp = build_designed(spec)
        spec = exp.spec
    if spawn:
        from robotctl.recording import require_display

        require_display()
    if write and spec.outputs.report and check is None:
        from robotctl.analysis.check import check_experiment

        check = check_experiment(exp)  # once, before the logs exist: its modelled run's memory never adds to theirs
    run_dir = new_run_dir(spec, out, force=force) if write else None
    resolved = exp.resolved_spec()  # what spec.yaml, the recording and the digest say
    recorder = _recorder(resolved, exp, run_dir, spawn=spawn)
    targets = [(seg.info.get("target", str(i)), seg.target) for i, seg in enumerate(exp.schedule.segments)]
    if recorder is not None and any(t is not None for _, t in targets):
        from robotctl.recording import log_targets

        named = [(name, t) for name, t in targets if t is not None]
        log_targets(recorder.rec, np.array([t for _, t in named]), [str(name) for name, _ in named])
    path = exp.schedule.cartesian_reference(exp.control_dt)
    if recorder is not None and path is not None:
        from robotctl.recording import log_reference_path

        log_reference_path(recorder.rec, path.position)
    started = _time.perf_counter()
    trajectories: dict[str, Trajectory] = {}
    walls: dict[str, float] = {}
    held = SigintGuard()
    engine = exp.engine(kinetic_energy=True)  # the Lyapunov function's kinetic energy as the physics steps (if it can)
    for label, controller in exp.controllers.items():
        t0 = _time.perf_counter()
        report = (lambda done, total, _label=label: progress(_label, done, total)) if progress else None
        rollouts = engine.run(controller, exp.schedule, progress=report)
        traj = rollouts.trajectory(0)
        logged = None if rollouts.kinetic_energy is None else rollouts.kinetic_energy[: len(traj.time), 0]
        traj.lyapunov = lyapunov(traj, controller, exp.plant, kinetic=logged)  # the simulated arm's energy
        walls[label] = _time.perf_counter() - t0
        trajectories[label] = traj
        with held:
            if recorder is not None:
                recorder.add(label, traj)
        if traj.status == Status.INTERRUPTED or held.caught:
            break
    with held:  # from here on Ctrl-C waits until the run folder is complete
        result = _finish(resolved, exp, trajectories, walls, _time.perf_counter() - started, run_dir, recorder, check)
    result.interrupted_by_user = held.caught
    return result


def _finish(
    spec: Spec,
    exp: Experiment,
    trajectories: dict[str, Trajectory],
    walls: dict[str, float],
    wall: float,
    run_dir: Path | None,
    recorder: Any,
    check: CheckReport | None,
) -> RunResult:
    """Metrics, tables, summary, recording, figures and report (with ``check``) of the finished trajectories."""
    if recorder is not None:
        recorder.close()

    ee_position = ee_position_function(exp.robot, [exp.schedule])  # built once, shared by every controller
    ee_pose = ee_pose_function(exp.robot, [exp.schedule])
    metrics = pd.concat(
        [_metrics(exp, label, traj, ee_position, ee_pose) for label, traj in trajectories.items()], ignore_index=True
    )
    statuses = {label: traj.status for label, traj in trajectories.items()}
    for label in exp.controllers:
        statuses.setdefault(label, Status.NOT_RUN)
    summary = {
        "name": spec.name,
        "versions": versions(),
        "seed": spec.seed,
        "spec_sha256": spec.digest(),
        "spec_file": str(spec.source) if spec.source else None,
        "robot": exp.robot.name,
        "physics_dt": spec.sim.physics_dt,
        "control_dt": spec.sim.control_dt,
        "simulated_time_s": exp.schedule.duration,
        "wall_time_s": wall,
        "real_time_factor": {k: exp.schedule.duration / v for k, v in walls.items() if v > 0},
        "status": statuses,
        "verdict": _verdicts(metrics),
        "messages": {k: t.message for k, t in trajectories.items() if t.message},
    }
    if exp.designs:  # gains: auto: what the design found (the gains themselves are in spec.yaml)
        summary["designed_gains"] = {label: dict(d) for label, d in exp.designs.items()}
    if exp.robot.conversions:  # robot.actuators: torque: the servos turned into torque motors at load
        summary["model_edits"] = [c.describe() for c in exp.robot.conversions]
    conversion = exp.schedule.conversion
    if conversion is not None:  # a cartesian task: how its path became a joint reference
        summary["cartesian_reference"] = {
            "samples": int(conversion.reached.size),
            "not_reached": int((~conversion.reached).sum()),
            "max_ik_residual_m": float(conversion.residual_m.max()),
            "max_ik_residual_rad": None if conversion.residual_rad is None else float(conversion.residual_rad.max()),
        }
    if exp.schedule.warnings:  # e.g. ik_waypoints targets that were skipped as unreachable
        summary["warnings"] = list(exp.schedule.warnings)
        summary["messages"]["task"] = "; ".join(exp.schedule.warnings)
    result = RunResult(spec, exp, metrics, trajectories, summary, run_dir, statuses)
    if run_dir is not None:
        summary["run_dir"] = str(run_dir)
        names = exp.robot.joint_names
        write_tables(
            run_dir,
            spec=spec,
            metrics=metrics,
            timeseries=result.timeseries if spec.outputs.timeseries else None,
            summary=summary,
            cartesian=None if conversion is None else cartesian_reference_frame(exp.schedule, exp.control_dt, names),
        )
        _write_figures_and_report(run_dir, result, check)
    return result


def _verdicts(metrics: pd.DataFrame) -> dict[str, str]:
    """Each controller's verdict: its ``mean`` row's, or its only row's."""
    controllers, verdicts = metrics["controller"].to_numpy(), metrics["verdict"].to_numpy()
    means = metrics["segment"].to_numpy() == "mean"
    if means.any():
        controllers, verdicts = controllers[means], verdicts[means]
    return dict(zip(controllers.tolist(), verdicts.tolist(), strict=True))


def _metrics(exp: Experiment, label: str, traj: Trajectory, ee_position: Any, ee_pose: Any) -> pd.DataFrame:
    ms = MetricsSettings(
        controller=exp.controllers[label],
        torque_limits=exp.robot.torque_limits,
        joint_names=exp.robot.joint_names,
        settings=exp.spec.metrics,
        ee_position=ee_position,
        ee_pose=ee_pose,
    )
    frame = run_metrics(traj, exp.schedule, label=label, ms=ms)
    if exp.schedule.skipped:
        frame["skipped_targets"] = ", ".join(exp.schedule.skipped)
    return frame


def _recorder(spec: Spec, exp: Experiment, run_dir: Path | None, *, spawn: bool) -> Any:
    """The rerun recorder of this run (``run.rrd`` and/or a live viewer), or None when neither is wanted."""
    to_file = run_dir is not None and spec.outputs.rerun
    if not (to_file or spawn):
        return None
    from robotctl.recording import RECORDING_FILE, Recorder

    return Recorder(
        exp.robot,
        list(exp.controllers),
        duration=exp.schedule.duration,
        path=run_dir / RECORDING_FILE if to_file and run_dir is not None else None,
        spawn=spawn,
        name=f"{spec.name}/{run_dir.name}" if run_dir is not None else spec.name,
        spec_yaml=spec.to_yaml(),
    )


def _write_figures_and_report(run_dir: Path, result: RunResult, check: CheckReport | None) -> None:
    """The PNG figures and ``report.md`` (with the run's ``check``), when the spec's outputs ask for them."""
    spec, robot, metrics, summary = result.spec, result.experiment.robot, result.metrics, result.summary
    figures: list[Path] = []
    if spec.outputs.figures:
        from robotctl.paper import reference_l2
        from robotctl.plots import write_figures

        figures = write_figures(
            run_dir,
            timeseries=result.timeseries,
            metrics=metrics,
            joint_names=robot.joint_names,
            torque_limits=robot.torque_limits,
            reference_l2=reference_l2(spec),
        )
    if spec.outputs.report:
        from robotctl.report import write_report

        write_report(
            run_dir,
            spec=spec,
            metrics=metrics,
            summary=summary,
            figures=figures,
            timeseries=result.timeseries,
            joint_names=robot.joint_names,
            torque_limits=robot.torque_limits,
            check=check,
        )
