"""IK as one ``robotctl ik`` solve runs it, on every shipped arm: reached, collision-free, which stage found it, time.

Each arm is loaded as ``robotctl ik --robot NAME`` loads it (servos taken as joints), its default
end effector, nothing held but the model's defaults (amiri_5dof: joint 5 at 1.57 rad), the home
keyframe preferred (``--near``'s default). Targets (:mod:`robotctl.ik.sampling`, seeded):

- reachable: the end-effector positions of uniform random collision-free poses (``--n``, seed 0);
- unreachable: 1.02-1.5 reaches from the reach centre (``--unreachable``, seed 1);
- below the floor: 3-8 cm under it, within the reach sphere (``--below``, seed 2): every pose that
  reaches one collides, or none reaches it.

Each target is solved once with the default method (``--method``, gso: up to 3 runs, then the
search that keeps what it finds), seed = its index, tol 1e-9 m. Printed per arm: how many
reachable targets were reached by a collision-free pose (checked again by ``mj_forward`` on a
fresh MjData), by which stage (the method's first run, a later run, the search), the solve times
(median, p90, max, ms; the verdict's own closest-point searches not counted) and the verdicts of
the other targets with their wall time per target.

Usage: ``python benchmarks/ik_any_arm.py [--arms servo_arm_6dof,...] [--n 200] [--unreachable 50] [--below 50]
[--method gso]``. The tables of ``docs/guide/ik.md`` come from it.
"""

from __future__ import annotations

import argparse
import collections
import time

import mujoco
import numpy as np

from robotctl.ik import IkSolver
from robotctl.ik.sampling import below_floor_targets, beyond_reach_targets, reachable_targets
from robotctl.robot import BUILTIN_ROBOTS, Robot
from robotctl.seeds import generator

DEFAULT_ARMS = ("servo_arm_6dof", "redundant_arm_7dof", "gripper_arm_6dof", "amiri_5dof")


def collision_free(robot: Robot, q: np.ndarray) -> bool:
    """No penetrating contact at ``q`` (every controlled joint) by a full ``mj_forward``."""
    d = mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = q
    mujoco.mj_forward(robot.model, d)
    return not any(c.dist < 0 for c in d.contact[: d.ncon])


def stage(found_by: str | None, method: str) -> str:
    """The stage in brief: the method's first run, a later run, or the search."""
    if found_by == method:
        return "run 1"
    if found_by and found_by.startswith(f"{method}, run"):
        return "later run"
    return "search"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", default=",".join(DEFAULT_ARMS), help=f"comma list of {', '.join(BUILTIN_ROBOTS)}")
    parser.add_argument("--n", type=int, default=200, help="reachable targets per arm")
    parser.add_argument("--unreachable", type=int, default=50, help="targets beyond the reach per arm")
    parser.add_argument("--below", type=int, default=50, help="targets below the floor per arm")
    parser.add_argument("--method", default="gso", help="IK method")
    args = parser.parse_args()
    print(f"method {args.method}, tol 1e-9 m, home preferred; times in ms (reachable) and s per target (others)")
    header = (
        f"{'arm':<20}{'reached free':>14}{'run 1':>7}{'later':>7}{'search':>8}{'median':>9}{'p90':>8}{'max':>8}"
        f"   others"
    )
    print(header)
    print("-" * len(header))
    for name in [a.strip() for a in args.arms.split(",")]:
        robot = Robot.load(name, actuators="kinematic")
        solver, home = IkSolver(robot), robot.keyframe("home")
        _, targets = reachable_targets(solver, args.n, generator(0))
        ok, stages, times = 0, collections.Counter(), []
        for i, target in enumerate(targets):
            r = solver.solve(target, method=args.method, seed=i, near=home)
            ok += r.reached and collision_free(robot, r.q)
            stages[stage(r.found_by, args.method)] += r.reached
            times.append(1e3 * r.time_s)
        others = []
        kinds = (("beyond", beyond_reach_targets, args.unreachable, 1), ("below", below_floor_targets, args.below, 2))
        for label, draw, n, seed in kinds:
            t0, verdicts = time.perf_counter(), collections.Counter()
            for i, target in enumerate(draw(solver, n, generator(seed))):
                verdicts[solver.solve(target, method=args.method, seed=i, near=home).verdict] += 1
            per = (time.perf_counter() - t0) / max(n, 1)
            others.append(f"{label}: {dict(verdicts)} {per:.2f} s")
        t = np.array(times)
        print(
            f"{name:<20}{f'{ok} / {args.n}':>14}{stages['run 1']:>7}{stages['later run']:>7}{stages['search']:>8}"
            f"{np.median(t):>9.1f}{np.percentile(t, 90):>8.1f}{t.max():>8.1f}   {'; '.join(others)}"
        )


if __name__ == "__main__":
    main()
