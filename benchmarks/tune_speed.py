"""Speed of ``robotctl tune`` against the bare cost of its physics, measured in one run.

Runs ``robotctl tune configs/asinh.yaml --method pso`` with the paper's defaults (25 particles,
15 iterations: 25 for the initial swarm + 15 x 25 = 400 rollouts of 5 s, 10 000 physics steps
each; the starting gains are one of the 25 initial particles, not an extra rollout) as a
subprocess, timed from the command line to its exit. On the same model, the same number of
``mj_step`` calls spread over the same cores (``mujoco.batch.Batch(nsim=25, nthread=workers)``,
one C call per batch, no Python between steps):

- ``bare``:   16 batches of ``step(nstep=10000)`` from the task's start, a constant random
  torque per member (the literal baseline);
- ``replay``: the same 16 batches replaying, substep by substep, the torques the tuning applied
  (``Batch.rollout``): the very same motions, so MuJoCo's constraint solver does the same work;
  this isolates the harness's own cost. The torques come from the same tuning run in-process
  (same seed, so the same candidates), whose wall time is reported too;
- ``loop``: the same replay as ``benchmarks/sim_speed.py`` does it, a Python loop of single
  ``mj_step(m, d)`` calls per rollout, the rollouts spread over ``workers`` forked processes.

Everything is repeated ``--repeats`` times, interleaved (machine noise hits all alike), and the
medians are printed: wall times, ratios tune / baseline (target <= 1.5), rollouts per second.

    python benchmarks/tune_speed.py [--spec configs/asinh.yaml] [--method pso] [--workers N] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from robotctl.build import build
from robotctl.sim.batch import BatchSimulator, available_cores
from robotctl.spec import TuneSpec, load_spec
from robotctl.tune import DEFAULT_ITERATIONS, DEFAULT_POPULATION, LocalEvaluator, make_problem, tune

ROOT = Path(__file__).resolve().parents[1]
_NONE = int(mujoco.mjtStage.mjSTAGE_NONE)


def run_cli(spec: str, method: str, workers: int) -> tuple[float, dict]:
    """Wall time of the command, and its summary.json."""
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(sys.executable).with_name("robotctl")  # the installed console script
        cmd = [str(script)] if script.is_file() else [sys.executable, "-c", "from robotctl.cli import app; app()"]
        cmd += ["tune", spec, "--method", method, "--workers", str(workers), "--out", tmp, "--quiet"]
        started = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - started
        return wall, json.loads((Path(tmp) / "summary.json").read_text())


def run_in_process(spec: str, method: str, workers: int) -> tuple[float, list[np.ndarray]]:
    """The same tuning through the Python API (timed), and every batch's candidates (B, dim)."""
    batches: list[np.ndarray] = []
    real_call = LocalEvaluator.__call__

    def recording_call(self, X):  # noqa: ANN001, ANN202
        batches.append(np.array(X))
        return real_call(self, X)

    LocalEvaluator.__call__ = recording_call
    try:
        started = time.perf_counter()
        tune(spec, method=method, workers=workers, write=False, handle_sigint=False)
        wall = time.perf_counter() - started
    finally:
        LocalEvaluator.__call__ = real_call
    return wall, batches


def applied_torques(spec: str, batches: list[np.ndarray]) -> list[np.ndarray]:
    """The torques each batch's rollouts applied, (B, K, n) per batch (re-simulated, untimed)."""
    loaded = load_spec(spec)
    exp = build(loaded)
    problem = make_problem(loaded, exp, loaded.controllers[0].name, loaded.tune or TuneSpec())
    out = []
    for X in batches:
        res = BatchSimulator(exp.robot, X.shape[0]).run(
            problem.controller(X), exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders
        )
        applied = np.clip(res.tau_cmd[:-1], -res.torque_limits, res.torque_limits)
        out.append(np.ascontiguousarray(applied.transpose(1, 0, 2)))
    return out


def baselines(exp, torques: list[np.ndarray], workers: int) -> tuple[float, float]:  # noqa: ANN001
    """(bare, replay) seconds for the batches of ``torques`` on ``workers`` threads."""
    robot = exp.robot
    substeps = round(exp.control_dt / robot.model.opt.timestep)
    sizes = sorted({t.shape[0] for t in torques})
    batches = {s: mjbatch.Batch(robot.model, s, min(workers, s)) for s in sizes}
    rng = np.random.default_rng(0)
    bare = replay = 0.0
    for tau in torques:
        b = batches[tau.shape[0]]
        qpos, ctrl = b.bind("qpos"), b.bind("ctrl")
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


_LOOP: dict = {}


def _loop_rollouts(indices: list[int]) -> float:
    m, substeps, q0, qi, ai, rollouts = (_LOOP[k] for k in ("model", "substeps", "q0", "qi", "ai", "rollouts"))
    started = time.perf_counter()
    for i in indices:
        d = mujoco.MjData(m)
        d.qpos[qi] = q0
        ctrl = d.ctrl
        for tau in rollouts[i]:
            ctrl[ai] = tau
            for _ in range(substeps):
                mujoco.mj_step(m, d)
    return time.perf_counter() - started


def loop_baseline(exp, torques: list[np.ndarray], workers: int) -> float:  # noqa: ANN001
    """Seconds for the replay as Python loops of mj_step(m, d), spread over ``workers`` processes."""
    robot = exp.robot
    _LOOP.update(
        model=robot.model,
        substeps=round(exp.control_dt / robot.model.opt.timestep),
        q0=exp.schedule.q0,
        qi=robot.qpos_index,
        ai=robot.actuator_index,
        rollouts=[row for batch in torques for row in batch],
    )
    parts = [p.tolist() for p in np.array_split(np.arange(len(_LOOP["rollouts"])), workers)]
    with multiprocessing.get_context("fork").Pool(workers) as pool:  # forked: the rollouts are inherited
        started = time.perf_counter()
        pool.map(_loop_rollouts, parts, chunksize=1)
        return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(ROOT / "configs" / "asinh.yaml"))
    parser.add_argument("--method", default="pso")
    parser.add_argument("--workers", type=int, default=None, help="default: every core")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    workers = args.workers or available_cores()
    exp = build(load_spec(args.spec))
    times: dict[str, list[float]] = {k: [] for k in ("cli", "rollouts", "api", "bare", "replay", "loop")}
    summary: dict = {}
    torques: list[np.ndarray] = []
    for _ in range(args.repeats):
        cli_wall, summary = run_cli(args.spec, args.method, workers)
        times["cli"].append(cli_wall)
        times["rollouts"].append(summary["rollout_wall_time_s"])
        api_wall, batches = run_in_process(args.spec, args.method, workers)
        times["api"].append(api_wall)
        torques = torques or applied_torques(args.spec, batches)  # the same every run (same seed)
        bare, replay = baselines(exp, torques, workers)
        times["bare"].append(bare)
        times["replay"].append(replay)
        times["loop"].append(loop_baseline(exp, torques, workers))
    med = {k: statistics.median(v) for k, v in times.items()}

    rollouts = summary["rollouts"]
    assert rollouts == sum(t.shape[0] for t in torques), "the in-process run must repeat the CLI's"
    steps = sum(t.shape[0] * t.shape[1] for t in torques) * round(exp.control_dt / exp.robot.model.opt.timestep)
    print(
        f"robotctl tune {Path(args.spec).name} --method {args.method}: {DEFAULT_POPULATION} x "
        f"({DEFAULT_ITERATIONS} + 1) = {rollouts} rollouts of {exp.schedule.duration:g} s, "
        f"{steps:,} mj_step calls, {workers} workers; medians of {args.repeats} runs"
    )
    labels = {
        "bare": "baseline bare   (constant torque, C thread pool)",
        "replay": "baseline replay (same motions, C thread pool)",
        "loop": f"baseline loop   (same motions, mj_step loops, {workers} processes)",
        "cli": "tune, whole CLI (start-up, rollouts, writing)",
        "api": "tune, Python API (no files)",
        "rollouts": "tune, rollout phase (CLI summary)",
    }
    for k in ("bare", "replay", "loop"):
        print(f"  {labels[k]:58s} {med[k]:6.2f} s   (runs: {', '.join(f'{t:.2f}' for t in times[k])})")
    for k in ("cli", "api", "rollouts"):
        ratios = "  ".join(f"{med[k] / med[b]:.2f} vs {b}" for b in ("bare", "replay", "loop"))
        print(f"  {labels[k]:58s} {med[k]:6.2f} s   ratio {ratios}")
    print(
        f"  rollouts per second: {rollouts / med['cli']:.1f} (whole CLI), {rollouts / med['rollouts']:.1f} (rollouts)"
    )
    for b in ("bare", "replay", "loop"):
        verdict = "met" if med["cli"] / med[b] <= 1.5 else "NOT met"
        print(f"  target ratio <= 1.5, whole CLI vs {b}: {verdict}")


if __name__ == "__main__":
    main()
