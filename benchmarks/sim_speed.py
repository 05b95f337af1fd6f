"""Speed of the sampled-data engine against bare MuJoCo, measured side by side in one process.

Three figures. The first two are ratios against a bare Python loop over ``mujoco.mj_step`` that
replays the very torques the harness applied (the same motion, so MuJoCo's solver does the same
work; what is left is the harness's own cost):

1. one run of the first paper's 5 s asinh experiment (configs/asinh.yaml: 2000 control ticks,
   10 000 physics steps) through ``Engine.run`` (B = 1), against ``replay``;
2. a whole ``robotctl.run`` of the same set-point held 40 s, outputs off (``write=False``: the
   experiment is built from the spec, run, and its metrics computed; nothing is written), against
   the replay of its 16 000 ticks;
3. a whole ``robotctl.run`` of configs/pd.yaml (5 s, and held 40 s), outputs off, against ``user``:
   the loop a user would write for the same law, ``d.ctrl[:] = Kp (q_d - q) - Kv qdot +
   qfrc_bias; mj_step(m, d, substeps)`` per tick on MuJoCo's true state (no encoders, no logs, no
   metrics).

A run of pd, atanh or asinh takes the engine's compiled tick where it was built (:mod:`robotctl.sim.compiled`);
figure 1 also times the same run on the Python route (``engine_py``, ``ROBOTCTL_COMPILED_TICK=0``), the same
numbers to the bit.

Each figure is printed beside its target (``targets.py``).

Times are wall time, or with ``--clock cpu`` the CPU time of the thread (which leaves out the time other
jobs held the core on a shared computer). Baselines (each repeated, interleaved with the harness; the ratio
of the fastest runs is the figure, since noise on a shared machine only ever adds time; the ratio of medians
is printed beside it):

- ``replay``:   ``d.ctrl[:] = tau_k; for _ in range(substeps): mj_step(m, d)`` per tick, one
  ``mj_step`` call per physics step (the baseline of the figures);
- ``replay_n``: ``d.ctrl[:] = tau_k; mj_step(m, d, substeps)`` per tick (tighter: one call per tick,
  as the engine itself steps).

    python benchmarks/sim_speed.py [--repeats 31] [--spec configs/asinh.yaml] [--long 40] [--pd configs/pd.yaml]
        [--clock cpu]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import mujoco
import numpy as np
from targets import against

import robotctl
from robotctl.build import build
from robotctl.sim import compiled
from robotctl.spec import Spec, load_spec, spec_from_dict

ROOT = Path(__file__).resolve().parents[1]


def replays(m: mujoco.MjModel, q0: np.ndarray, qi: slice | np.ndarray, torques: np.ndarray, substeps: int):
    """The two bare loops replaying ``torques`` ((ticks, n), applied, one row per control tick)."""

    def replay() -> None:
        d = mujoco.MjData(m)
        d.qpos[qi] = q0
        for tau in torques:
            d.ctrl[:] = tau
            for _ in range(substeps):
                mujoco.mj_step(m, d)

    def replay_n() -> None:
        d = mujoco.MjData(m)
        d.qpos[qi] = q0
        for tau in torques:
            d.ctrl[:] = tau
            mujoco.mj_step(m, d, substeps)

    return replay, replay_n


def user_loop(spec: Spec):
    """The loop a user would write for the PD law of ``spec`` (its first controller): true state, qfrc_bias, no logs."""
    exp = build(spec)
    robot, controller = exp.robot, next(iter(exp.controllers.values()))
    m, qi, vi = robot.model, robot.qpos_index, robot.dof_index
    kp, kv = controller.gains["kp"], controller.gains["kv"]
    q_d, q0 = exp.schedule.segments[0].q_d, exp.schedule.q0
    substeps, ticks = round(exp.control_dt / m.opt.timestep), exp.schedule.n_ticks(exp.control_dt)

    def loop() -> None:
        d = mujoco.MjData(m)
        d.qpos[qi] = q0
        mujoco.mj_forward(m, d)
        for _ in range(ticks):
            d.ctrl[:] = kp * (q_d - d.qpos[qi]) - kv * d.qvel[vi] + d.qfrc_bias[vi]
            mujoco.mj_step(m, d, substeps)

    return loop


def with_duration(spec: Spec, duration: float) -> Spec:
    """``spec`` with its task held ``duration`` s."""
    data = spec.model_dump(mode="json")
    data["task"]["duration"] = duration
    return spec_from_dict(data, source=spec.source)


CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}
"""What a run's time is: wall time, or the CPU time of the calling thread (every figure here runs on that one
thread, MuJoCo included; on a shared computer it leaves out the time other jobs held the core)."""
clock = CLOCKS["wall"]


def timed(fns: dict[str, object], repeats: int) -> tuple[dict[str, float], dict[str, float]]:
    """(fastest, median) seconds of each function over ``repeats`` interleaved runs."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = clock()
            fn()  # type: ignore[operator]
            times[name].append(clock() - t0)
    return {k: min(v) for k, v in times.items()}, {k: statistics.median(v) for k, v in times.items()}


def report(best: dict[str, float], med: dict[str, float], *harnesses: str) -> None:
    """Times, and the two ratios of each of ``harnesses`` against each replay."""
    for name in best:
        print(f"   {name:9s} fastest {best[name] * 1e3:8.2f} ms   median {med[name] * 1e3:8.2f} ms")
    for harness in harnesses:
        for base in ("replay", "replay_n"):
            print(
                f"   ratio {harness} / {base:8s} = {best[harness] / best[base]:.3f} fastest, "
                f"{med[harness] / med[base]:.3f} median"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(ROOT / "configs" / "asinh.yaml"))
    parser.add_argument("--repeats", type=int, default=31)
    parser.add_argument("--long", type=float, default=40.0, help="duration of the whole-run figure, s")
    parser.add_argument("--pd", default=str(ROOT / "configs" / "pd.yaml"), help="the PD spec of figure 3")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="wall", help="wall time, or the thread's CPU time")
    args = parser.parse_args()
    global clock
    clock = CLOCKS[args.clock]

    spec = load_spec(args.spec)
    exp = build(spec)
    label, controller = next(iter(exp.controllers.items()))
    robot, engine = exp.robot, exp.engine()
    substeps = round(exp.control_dt / robot.model.opt.timestep)

    def single() -> object:
        return engine.run(controller, exp.schedule)

    def python_route() -> object:
        os.environ[compiled.SWITCH] = "0"
        try:
            return engine.run(controller, exp.schedule)
        finally:
            del os.environ[compiled.SWITCH]

    torques = single().trajectory(0).tau_applied[:-1]
    replay, replay_n = replays(robot.model, exp.schedule.q0, robot.qpos_index, torques, substeps)
    fns = {"engine": single, "engine_py": python_route, "replay": replay, "replay_n": replay_n}
    best, med = timed(fns, args.repeats)
    ticks = len(torques)
    print(f"1. {Path(args.spec).name}, {label}, B = 1: {ticks} ticks x {substeps} substeps, {args.repeats} runs")
    print(f"   the compiled tick: {'built' if compiled.available() else 'not built (engine is the Python route)'}")
    report(best, med, "engine", "engine_py")
    print(f"   real-time factor {exp.schedule.duration / best['engine']:.1f}x")
    print(against("engine", best["engine"] / best["replay"], med["engine"] / med["replay"]))

    long_spec = with_duration(spec, args.long)
    whole = robotctl.run(long_spec, write=False)
    long_torques = whole.trajectories[label].tau_applied[:-1]
    replay, replay_n = replays(robot.model, exp.schedule.q0, robot.qpos_index, long_torques, substeps)
    repeats = max(5, args.repeats // 4)
    best, med = timed(
        {"run": lambda: robotctl.run(long_spec, write=False), "replay": replay, "replay_n": replay_n}, repeats
    )
    print(f"2. robotctl.run, {args.long:g} s set-point, outputs off: {len(long_torques)} ticks, {repeats} runs")
    report(best, med, "run")
    print(against("run_long", best["run"] / best["replay"], med["run"] / med["replay"]))

    pd_spec = load_spec(args.pd)
    for duration, rounds in ((pd_spec.task.duration, args.repeats), (args.long, repeats)):
        one = with_duration(pd_spec, duration)
        best, med = timed({"run": lambda one=one: robotctl.run(one, write=False), "user": user_loop(one)}, rounds)
        pd_name = Path(args.pd).name
        print(f"3. robotctl.run, {pd_name} held {duration:g} s, outputs off, against the user's loop, {rounds} runs")
        for name in best:
            print(f"   {name:9s} fastest {best[name] * 1e3:8.2f} ms   median {med[name] * 1e3:8.2f} ms")
        print(against("run_pd", best["run"] / best["user"], med["run"] / med["user"]))


if __name__ == "__main__":
    main()
