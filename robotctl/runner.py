"""``robotctl.run(spec)``: everything ``robotctl run`` does, as one call.

Each controller of the spec runs the same task on a fresh copy of the arm; their metrics and time
series are gathered into two DataFrames and written to one run folder. Ctrl-C stops the run at
the current tick; what was finished is still written and the result says it was interrupted.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from robotctl.build import Experiment, build
from robotctl.metrics import run_metrics
from robotctl.results import new_run_dir, timeseries_frame, versions, write_tables
from robotctl.sim import simulate
from robotctl.sim.loop import STATUS_INTERRUPTED, STATUS_OK, Trajectory
from robotctl.spec import Spec, load_spec

Progress = Callable[[str, int, int], None]
"""``progress(controller_label, done_ticks, total_ticks)``."""


@dataclass
class RunResult:
    """What one run produced. ``metrics`` and ``timeseries`` are the tables written to ``run_dir``."""

    spec: Spec
    experiment: Experiment
    metrics: pd.DataFrame
    timeseries: pd.DataFrame
    trajectories: dict[str, Trajectory]
    summary: dict[str, Any]
    run_dir: Path | None = None
    statuses: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when every controller ran to the end without diverging."""
        return all(s == STATUS_OK for s in self.statuses.values())

    @property
    def interrupted(self) -> bool:
        """True when Ctrl-C stopped the run."""
        return STATUS_INTERRUPTED in self.statuses.values()


def run(
    spec: Spec | str | Path,
    *,
    out: str | Path | None = None,
    write: bool = True,
    progress: Progress | None = None,
) -> RunResult:
    """Run every controller of ``spec`` (a :class:`Spec` or a YAML path) and write the run folder.

    ``out`` overrides the run folder; ``write=False`` keeps everything in memory.
    """
    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    exp = build(spec)  # every check happens here, before anything runs
    run_dir = new_run_dir(spec, out) if write else None
    started = _time.perf_counter()
    trajectories: dict[str, Trajectory] = {}
    walls: dict[str, float] = {}
    for label, controller in exp.controllers.items():
        t0 = _time.perf_counter()
        report = (lambda done, total, _label=label: progress(_label, done, total)) if progress else None
        traj = simulate(
            exp.robot, controller, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders, progress=report
        )
        walls[label] = _time.perf_counter() - t0
        trajectories[label] = traj
        if traj.status == STATUS_INTERRUPTED:
            break
    wall = _time.perf_counter() - started

    metrics = pd.concat([_metrics(exp, label, traj) for label, traj in trajectories.items()], ignore_index=True)
    timeseries = pd.concat(
        [timeseries_frame(traj, exp.schedule, exp.robot.joint_names, label) for label, traj in trajectories.items()],
        ignore_index=True,
    )
    statuses = {label: traj.status for label, traj in trajectories.items()}
    for label in exp.controllers:
        statuses.setdefault(label, "not run")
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
        "messages": {k: t.message for k, t in trajectories.items() if t.message},
    }
    if run_dir is not None:
        summary["run_dir"] = str(run_dir)
        write_tables(
            run_dir,
            spec=spec,
            metrics=metrics,
            timeseries=timeseries if spec.outputs.timeseries else None,
            summary=summary,
        )
    return RunResult(spec, exp, metrics, timeseries, trajectories, summary, run_dir, statuses)


def _metrics(exp: Experiment, label: str, traj: Trajectory) -> pd.DataFrame:
    return run_metrics(
        traj,
        exp.schedule,
        label=label,
        controller=exp.controllers[label],
        torque_limits=exp.robot.torque_limits,
        joint_names=exp.robot.joint_names,
        error_times=exp.spec.metrics.error_times,
        settling_band_deg=exp.spec.metrics.settling_band_deg,
    )
