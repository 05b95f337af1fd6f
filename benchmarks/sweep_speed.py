"""Throughput of ``robotctl sweep`` against the bare cost of its physics, measured side by side.

The study is ``configs/robustness_payload.yaml`` (21 payloads x 20 friction draws = 420 samples, x 3
controllers = 1260 runs of 5 s, 10 000 physics steps each), in its units of 64 samples. Figures:

1. **throughput ratio**: the sweep's wall time for its units (``wall_time_s`` of the driver: batches,
   metrics, Lyapunov functions, parquet files, worker start) against ``bare``: the same runs as
   ``mujoco.batch.Batch`` rollouts on the same compiled per-sample models, one ``step(nstep=10000)``
   C call per unit and controller from the task's start under a constant random torque (no Python
   between steps, no controller, no metrics; building the batches is not timed, and each is freed
   before the next, so that the sweep forks its workers from a process that holds none). On 1 worker against
   a 1-thread batch, and on 2 workers against a 2-thread batch;
2. **parallel efficiency** 1 -> 2 workers of the sweep, T1 / (2 T2), beside that of the bare batch;
   with ``--replay`` also ``replay`` against ``bare``: the same 1-thread batches replaying, tick by tick,
   the very torques the sweep's rollouts applied (recorded untimed from the engine: the same motions,
   so MuJoCo's solver does the same work), and the units' thread CPU time beside both;
3. **the whole command**: ``robotctl sweep configs/robustness_payload.yaml`` from the shell with every
   output (rows.csv, summary.csv with its bootstrap intervals, figures, report, the six recordings),
   2 workers.

Everything is repeated ``--repeats`` times, interleaved; medians and fastest runs are printed.

    python benchmarks/sweep_speed.py [--spec configs/robustness_payload.yaml] [--repeats 1] [--no-cli] [--replay]
"""

from __future__ import annotations

import argparse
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

from robotctl.build import batch_engine, load_robot, simulated_models
from robotctl.spec import load_spec
from robotctl.sweep import plan_sweep, sweep
from robotctl.sweep.execute import run_unit
from robotctl.sweep.plan import SweepPlan, Unit, unit_experiments

ROOT = Path(__file__).resolve().parents[1]
_NONE = int(mujoco.mjtStage.mjSTAGE_NONE)


def unit_batch(plan: SweepPlan, unit: Unit, threads: int) -> tuple[mjbatch.Batch, np.ndarray, int]:
    """A batch on the unit's samples' compiled models, its start positions ``(B, n)``, its physics steps."""
    samples = unit_experiments(plan, unit)
    robot = samples[0].robot
    b = mjbatch.Batch(robot.model, len(samples), max(1, min(threads, len(samples))))
    models = simulated_models(samples)
    if models is not None:
        b.set_models(models)
    q0 = np.stack([s.schedule.q0 for s in samples])
    return b, q0, int(round(samples[0].schedule.duration / samples[0].control_dt)) * samples[0].substeps


def bare(plan: SweepPlan, threads: int) -> float:
    """Seconds for every unit's rollouts, once per controller, as single ``Batch.step`` calls.

    Each unit's batch is built (untimed), stepped and freed before the next, so the process that
    forks the sweep's workers afterwards holds no batches.
    """
    robot = load_robot(plan.spec)
    rng = np.random.default_rng(0)
    total = 0.0
    for unit in plan.units:
        b, q0, steps = unit_batch(plan, unit, threads)
        for _ in plan.spec.controllers:
            total += bare_steps(b, robot, q0, rng, steps, clock=time.perf_counter)
        del b
    return total


def bare_steps(b, robot, q0: np.ndarray, rng: np.random.Generator, steps: int, *, clock) -> float:  # noqa: ANN001
    """Seconds by ``clock`` of one bare rollout of the batch ``b`` from ``q0`` under a constant random torque (drawn
    from ``rng``) for ``steps`` physics steps."""
    b.reset(stage=_NONE)
    b.bind("qpos")[:, robot.qpos_index] = q0
    b.bind("ctrl")[:, robot.actuator_index] = rng.uniform(-0.5, 0.5, (len(q0), robot.n_joints)) * robot.torque_limits
    started = clock()
    b.step(None, steps)
    return clock() - started


def replay(plan: SweepPlan) -> tuple[float, float, float]:
    """Thread CPU seconds of (the bare batch, the same batch replaying the sweep's applied torques tick by tick,
    the sweep's units run in this process), over every unit and controller on one thread."""
    rng = np.random.default_rng(0)
    bare_s = replay_s = units_s = 0.0
    for unit in plan.units:
        samples = unit_experiments(plan, unit)
        robot, engine = samples[0].robot, batch_engine(samples)
        torques = []
        for label, first in samples[0].controllers.items():
            gains = {g: np.stack([s.controllers[label].gains[g] for s in samples]) for g in first.gains}
            torques.append(engine.run(first.with_gains(gains), [s.schedule for s in samples]).tau_applied)
        del engine
        b, q0, steps = unit_batch(plan, unit, 1)
        qpos, ctrl = b.bind("qpos"), b.bind("ctrl")
        substeps = samples[0].substeps
        for tau in torques:
            bare_s += bare_steps(b, robot, q0, rng, steps, clock=time.thread_time)
            b.reset(stage=_NONE)
            qpos[:, robot.qpos_index] = q0
            started = time.thread_time()
            for k in range(steps // substeps):
                ctrl[:, robot.actuator_index] = tau[k]
                b.step(None, substeps, _NONE)
            replay_s += time.thread_time() - started
        del b, qpos, ctrl
        started = time.thread_time()
        run_unit(plan, unit)
        units_s += time.thread_time() - started
    return bare_s, replay_s, units_s


def run_sweep(spec: str, workers: int) -> float:
    """The driver's wall time for every unit of the sweep on ``workers`` (outputs off)."""
    with tempfile.TemporaryDirectory() as tmp:
        return sweep(spec, out=Path(tmp) / "s", outputs=False, workers=workers).facts["wall_time_s"]


def run_cli(spec: str, workers: int) -> float:
    """Wall time of the whole command from the shell, every output on."""
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(sys.executable).with_name("robotctl")  # the installed console script
        cmd = [str(script)] if script.is_file() else [sys.executable, "-m", "robotctl"]
        cmd += ["sweep", spec, "--workers", str(workers), "--out", str(Path(tmp) / "s"), "--quiet"]
        started = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        return time.perf_counter() - started


def line(label: str, values: list[float]) -> str:
    return f"  {label:44s} median {statistics.median(values):6.2f} s  fastest {min(values):6.2f} s"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(ROOT / "configs" / "robustness_payload.yaml"))
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--no-cli", action="store_true", help="skip figure 3 (the whole command)")
    parser.add_argument("--replay", action="store_true", help="also the replay baseline (figure 2, about 3 min)")
    args = parser.parse_args()

    plan = plan_sweep(load_spec(args.spec))
    runs = plan.size * len(plan.spec.controllers)
    t: dict[str, list[float]] = {k: [] for k in ("sweep1", "sweep2", "bare1", "bare2", "cli2")}
    for _ in range(args.repeats):
        for workers in (2, 1):
            t[f"bare{workers}"].append(bare(plan, workers))
            t[f"sweep{workers}"].append(run_sweep(args.spec, workers))
        if not args.no_cli:
            t["cli2"].append(run_cli(args.spec, 2))
    med = {k: statistics.median(v) for k, v in t.items() if v}
    fast = {k: min(v) for k, v in t.items() if v}
    print(f"robotctl sweep {Path(args.spec).name}: {plan.size} samples x {len(plan.spec.controllers)} controllers "
          f"= {runs} runs in {len(plan.units)} units; {args.repeats} runs of each")  # fmt: skip
    for k, label in (
        ("bare1", "baseline bare batch, nthread 1"),
        ("sweep1", "sweep, 1 worker"),
        ("bare2", "baseline bare batch, nthread 2"),
        ("sweep2", "sweep, 2 workers"),
        ("cli2", "whole command with every output, 2 workers"),
    ):
        if t[k]:
            print(line(label, t[k]))
    for w in (1, 2):
        ratio, fastest = med[f"sweep{w}"] / med[f"bare{w}"], fast[f"sweep{w}"] / fast[f"bare{w}"]
        print(f"1. sweep / bare, {w} worker(s) = {ratio:.3f} median, {fastest:.3f} fastest")
        print(against("sweep", fastest, ratio))
    eff, bare_eff = med["sweep1"] / (2 * med["sweep2"]), med["bare1"] / (2 * med["bare2"])
    print(f"2. parallel efficiency 1 -> 2 workers = {100 * eff:.1f} %; bare batch {100 * bare_eff:.1f} %")
    print(f"   runs per second: {runs / med['sweep2']:.1f} (sweep, 2 workers), {runs / med['bare2']:.1f} (bare)")
    if args.replay:
        bare_s, replay_s, units_s = replay(plan)
        print(f"2. thread CPU time, 1 thread: replay / bare = {replay_s / bare_s:.3f}, units / bare = "
              f"{units_s / bare_s:.3f}, units / replay = {units_s / replay_s:.3f} ({bare_s:.1f} s bare)")  # fmt: skip
    if t["cli2"]:
        print(f"3. whole command, 2 workers = {med['cli2']:.1f} s median")


if __name__ == "__main__":
    main()
