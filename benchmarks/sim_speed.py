"""Speed of the sampled-data loop against bare MuJoCo, measured in one process.

Runs the first paper's 5 s asinh experiment (configs/asinh.yaml: 2000 control ticks, 10 000
physics steps) through the harness, and on the same model two bare loops of the same number of
``mujoco.mj_step`` calls:

- ``bare``:   ``for _ in range(n): mj_step(m, d)`` with zero torque (the literal baseline);
- ``replay``: the same loop replaying the harness's applied torques tick by tick (the same motion,
  so MuJoCo's constraint solver does the same work; this isolates the harness's own overhead).

Prints the median of ``--repeats`` runs of each and the ratios harness / baseline. Target: <= 1.5.

    python benchmarks/sim_speed.py [--repeats 7] [--spec configs/asinh.yaml]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import mujoco

from robotctl.build import build
from robotctl.sim import simulate
from robotctl.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(ROOT / "configs" / "asinh.yaml"))
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()

    exp = build(load_spec(args.spec))
    label, controller = next(iter(exp.controllers.items()))
    m = exp.robot.model
    substeps = round(exp.control_dt / m.opt.timestep)
    ticks = exp.schedule.n_ticks(exp.control_dt)
    n_steps = ticks * substeps

    def harness() -> object:
        return simulate(exp.robot, controller, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders)

    traj = harness()  # warm-up, and the torques to replay
    torques = traj.tau_applied[:-1]

    def bare() -> None:
        d = mujoco.MjData(m)
        for _ in range(n_steps):
            mujoco.mj_step(m, d)

    def replay() -> None:
        d = mujoco.MjData(m)
        for k in range(ticks):
            d.ctrl[:] = torques[k]
            for _ in range(substeps):
                mujoco.mj_step(m, d)

    times: dict[str, list[float]] = {"harness": [], "bare": [], "replay": []}
    for _ in range(args.repeats):  # interleaved, so machine noise hits all three alike
        for name, fn in (("harness", harness), ("bare", bare), ("replay", replay)):
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in times.items()}
    sim_time = exp.schedule.duration
    print(f"spec: {args.spec}  controller: {label}  {ticks} ticks x {substeps} substeps = {n_steps} mj_step")
    for name in ("harness", "bare", "replay"):
        print(f"{name:8s} {med[name] * 1e3:8.2f} ms   real-time factor {sim_time / med[name]:7.1f}x")
    print(f"ratio harness / bare   = {med['harness'] / med['bare']:.2f}")
    print(f"ratio harness / replay = {med['harness'] / med['replay']:.2f}")


if __name__ == "__main__":
    main()
