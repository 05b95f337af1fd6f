"""Speed of ``robotctl tune`` against the bare cost of its physics, measured side by side.

``robotctl tune configs/asinh.yaml --method pso`` with the paper's defaults: 25 particles, 15
iterations, so 16 batches of 25 rollouts of 5 s (400 rollouts, 10 000 physics steps each). Three
figures:

1. **rollout phase** (the time the optimiser waits for rollouts, ``rollout_wall_time_s`` of
   ``summary.json``) on 2 workers against ``bare``: the same 16 batches on
   ``mujoco.batch.Batch(nsim=25, nthread=2)``, one ``step(nstep=10000)`` C call each from the
   task's start under a constant random torque (no Python between steps). Also
   against ``replay``: the same batches replaying, substep by substep, the very torques the tuning
   applied (``Batch.rollout``: the same motions, so the solver does the same work);
2. **parallel efficiency** 1 -> 2 workers of the rollout phase, T1 / (2 T2),
   beside that of the bare batch (nthread 1 -> 2);
3. **fixed cost** of the whole command (start-up, checks, worker start, writing the run folder):
   the CLI's wall time from the shell minus its rollout phase.

Everything is repeated ``--repeats`` times, interleaved; medians and fastest runs are printed.

    python benchmarks/tune_speed.py [--spec configs/asinh.yaml] [--method pso] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import batch as mjbatch
from targets import against

from robotctl.build import build
from robotctl.spec import load_spec
from robotctl.tune import DEFAULT_ITERATIONS, DEFAULT_POPULATION, plan, tune
from robotctl.tune.problem import CandidateRollouts

ROOT = Path(__file__).resolve().parents[1]
_NONE = int(mujoco.mjtStage.mjSTAGE_NONE)


def run_cli(spec: str, method: str, workers: int) -> tuple[float, dict]:
    """Wall time of the command from the shell, and its summary.json."""
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(sys.executable).with_name("robotctl")  # the installed console script
        cmd = [str(script)] if script.is_file() else [sys.executable, "-m", "robotctl"]
        cmd += ["tune", spec, "--method", method, "--workers", str(workers), "--out", tmp, "--quiet"]
        started = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        return time.perf_counter() - started, json.loads((Path(tmp) / "summary.json").read_text())


def candidates(spec: str, method: str) -> list[np.ndarray]:
    """Every batch of candidates (B, dim) the tuning rolls out, in order (recorded from one run)."""
    batches: list[np.ndarray] = []
    real = CandidateRollouts.__call__

    def recording(self, X):  # noqa: ANN001, ANN202
        batches.append(np.array(X))
        return real(self, X)

    CandidateRollouts.__call__ = recording
    try:
        tune(spec, method=method, workers=1, write=False, handle_sigint=False)
    finally:
        CandidateRollouts.__call__ = real
    return batches


def applied_torques(spec: str, method: str, batches: list[np.ndarray]) -> list[np.ndarray]:
    """The torques each batch's rollouts applied, (B, K, n) per batch (re-simulated, untimed)."""
    tp = plan(spec, method=method)
    engine = tp.experiment.engine(batches[0].shape[0])
    return [
        np.ascontiguousarray(
            engine.run(tp.problem.controller(X), tp.experiment.schedule).tau_applied[:-1].transpose(1, 0, 2)
        )
        for X in batches
    ]


def baselines(exp, torques: list[np.ndarray], threads: int) -> tuple[float, float]:  # noqa: ANN001
    """(bare, replay) seconds for the batches of ``torques`` on a ``threads``-thread batch."""
    robot = exp.robot
    substeps = round(exp.control_dt / robot.model.opt.timestep)
    b = mjbatch.Batch(robot.model, torques[0].shape[0], threads)
    qpos, ctrl = b.bind("qpos"), b.bind("ctrl")
    rng = np.random.default_rng(0)
    bare = replay = 0.0
    for tau in torques:
        n_steps = tau.shape[1] * substeps
        controls = np.zeros((tau.shape[0], n_steps, robot.model.nu))
        controls[:, :, robot.actuator_index] = np.repeat(tau, substeps, axis=1)
        record = {"qpos": np.empty((tau.shape[0], n_steps, robot.model.nq))}
        b.reset(stage=_NONE)
        qpos[:, robot.qpos_index] = exp.schedule.q0
        ctrl[:, robot.actuator_index] = rng.uniform(-0.5, 0.5, (tau.shape[0], robot.n_joints)) * robot.torque_limits
        t0 = time.perf_counter()
        b.step(None, n_steps)
        bare += time.perf_counter() - t0
        b.reset(stage=_NONE)
        qpos[:, robot.qpos_index] = exp.schedule.q0
        t0 = time.perf_counter()
        b.rollout(n_steps, control=controls, record=("qpos",), out=record)
        replay += time.perf_counter() - t0
    return bare, replay


def line(label: str, values: list[float]) -> str:
    return f"  {label:52s} median {statistics.median(values):6.2f} s  fastest {min(values):6.2f} s"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(ROOT / "configs" / "asinh.yaml"))
    parser.add_argument("--method", default="pso")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    exp = build(load_spec(args.spec))
    torques = applied_torques(args.spec, args.method, candidates(args.spec, args.method))
    t: dict[str, list[float]] = {k: [] for k in ("cli2", "roll2", "roll1", "bare2", "bare1", "replay2", "replay1")}
    for _ in range(args.repeats):
        for workers in (2, 1):
            wall, summary = run_cli(args.spec, args.method, workers)
            t[f"roll{workers}"].append(summary["rollout_wall_time_s"])
            if workers == 2:
                t["cli2"].append(wall)
            bare, replay = baselines(exp, torques, workers)
            t[f"bare{workers}"].append(bare)
            t[f"replay{workers}"].append(replay)
    med = {k: statistics.median(v) for k, v in t.items()}
    fast = {k: min(v) for k, v in t.items()}
    rollouts = summary["rollouts"]
    print(
        f"robotctl tune {Path(args.spec).name} --method {args.method}: {DEFAULT_POPULATION} x ({DEFAULT_ITERATIONS}"
        f" + 1) = {rollouts} rollouts of {exp.schedule.duration:g} s; {args.repeats} runs of each"
    )
    for k, label in (
        ("bare2", "baseline bare batch, nthread 2"),
        ("replay2", "baseline replay batch, nthread 2"),
        ("roll2", "tune rollout phase, 2 workers"),
        ("bare1", "baseline bare batch, nthread 1"),
        ("roll1", "tune rollout phase, 1 worker"),
        ("cli2", "tune whole CLI, 2 workers"),
    ):
        print(line(label, t[k]))
    ratio, fastest = med["roll2"] / med["bare2"], fast["roll2"] / fast["bare2"]
    print(f"1. rollout phase / bare   = {ratio:.3f} median, {fastest:.3f} fastest")
    print(against("tune", fastest, ratio))
    ratio, fastest = med["roll2"] / med["replay2"], fast["roll2"] / fast["replay2"]
    print(f"   rollout phase / replay = {ratio:.3f} median, {fastest:.3f} fastest")
    eff, bare_eff = med["roll1"] / (2 * med["roll2"]), med["bare1"] / (2 * med["bare2"])
    print(f"2. parallel efficiency 1 -> 2 workers = {100 * eff:.1f} %; bare batch {100 * bare_eff:.1f} %")
    fixed = [c - r for c, r in zip(t["cli2"], t["roll2"], strict=True)]
    fixed_med, fixed_min = statistics.median(fixed), min(fixed)
    print(f"3. fixed cost (whole CLI - rollout phase) = {fixed_med:.2f} s median, {fixed_min:.2f} s fastest")
    per_cli, per_roll = rollouts / med["cli2"], rollouts / med["roll2"]
    print(f"   rollouts per second: {per_cli:.1f} (whole CLI), {per_roll:.1f} (rollout phase)")


if __name__ == "__main__":
    main()
