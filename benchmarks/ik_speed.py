"""IK speed and success on random reachable targets, and false "reached" on unreachable ones.

Arms: ``amiri_5dof`` (joint 5 held at 1.57 rad, eq. 25) and the 6-DOF test arm
``mjcf/servo_arm_6dof`` (its servos converted, nothing held). Reachable targets are the
end-effector positions of joint vectors drawn uniformly within the joint limits, kept only when
the pose is collision-free (MuJoCo's contacts), so each has a collision-free solution.
Unreachable targets (``--unreachable``): half beyond the reach sphere (1.02-1.5 reaches from its
centre), half inside it where a thorough search (48 damped least-squares starts, no collision
check) stays more than 1 mm away: outside what the joint limits allow. Each method solves every
target once (seed = target index, ``diagnose=False``, no ``--near`` preference) with tol = 1e-9 m;
success is the verdict ``reached`` (residual <= tol and no collision). Rows (``--methods``):

- ``gso``: the second paper's set 3 (population 40, GA 300 + PSO 300), one run per target; printed with
  its FK floor, the same number of batched forward-kinematics calls on a population alone;
- ``gso x3``: up to 3 runs (robotctl's default for single solves);
- ``gso --refine``: up to 3 runs, each stopped at 1e-6 m and finished by damped least squares;
- ``pso``, ``ga``: set 3, one run;
- ``dls``: damped least squares on mj_jacSite with restarts, up to 3 runs;
- ``auto``: dls with restarts, a short PSO swarm when they fail, up to 3 runs.

Usage: ``python benchmarks/ik_speed.py [--robot amiri_5dof|servo_arm_6dof] [--n 1000] [--methods gso,dls,auto]
[--unreachable 1000] [--orientation] [--seed 0]``; ``--orientation`` asks for each pose's site orientation
too (dls and auto only), and its auto row adds the percentiles of each solve's thread CPU time (which other
jobs on the computer inflate less than the wall times). The figures of ``docs/speed.md`` come from it.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np
from targets import against

from robotctl.ik import IkSolver
from robotctl.ik.sampling import beyond_reach_targets, free_poses
from robotctl.robot import Robot

ROWS = {
    "gso": ("gso", False, 1),
    "gso x3": ("gso", False, 3),
    "gso --refine": ("gso", True, 3),
    "pso": ("pso", False, 1),
    "ga": ("ga", False, 1),
    "dls": ("dls", False, 3),
    "auto": ("auto", False, 3),
}
"""Row label -> (method, refine, attempts)."""

ARMS = {
    "amiri_5dof": lambda: Robot.load("amiri_5dof"),
    "servo_arm_6dof": lambda: Robot.load("servo_arm_6dof", actuators="torque"),
}


def reachable_targets(solver: IkSolver, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Of n uniform random collision-free poses within the limits: the site positions (n, 3) m and
    orientations (n, 4) (unit quaternions, w x y z, world frame)."""
    points, quats = [], []
    for row in free_poses(solver, n, rng):
        points.append(solver.dls.site(row))
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, solver.dls._data.site_xmat[solver.dls.site_id])
        quats.append(quat)
    return np.array(points), np.array(quats)


def unreachable_targets(solver: IkSolver, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3): n // 2 beyond the reach sphere, the rest inside it but more than 1 mm from any reachable point found."""
    from robotctl.ik.reachability import closest_point

    def direction() -> np.ndarray:
        v = rng.standard_normal(3)
        return v / np.linalg.norm(v)

    out = list(beyond_reach_targets(solver, n // 2, rng))
    while len(out) < n:
        p = solver.centre + solver.reach * rng.random() ** (1 / 3) * direction()
        _, r = closest_point(solver.dls, p, rng=rng, restarts=48, start=None, tol=1e-3)
        if r > 1e-3:
            out.append(p)
    return np.array(out)


def fk_floor_ms(solver: IkSolver, targets: np.ndarray, iterations: list[int]) -> np.ndarray:
    """Per target, ms: ``iterations + 1`` calls of the batched distance on one population of 40 (set 3), the
    forward kinematics an optimiser run of that many iterations cannot do without."""
    Q = solver.lower + (solver.upper - solver.lower) * np.random.default_rng(0).random((40, solver.n_free))
    out = []
    for target, n in zip(targets, iterations, strict=True):
        distance = solver.kinematics.distance_function(target)
        started = time.perf_counter()
        for _ in range(n + 1):
            distance(Q)
        out.append((time.perf_counter() - started) * 1e3)
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="amiri_5dof", choices=sorted(ARMS), help="the arm")
    parser.add_argument("--n", type=int, default=1000, help="number of random reachable targets")
    parser.add_argument("--methods", default="gso,gso x3,gso --refine,dls,auto", help="comma list of rows")
    parser.add_argument("--unreachable", type=int, default=0, help="number of unreachable targets (false reached)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the target draw")
    parser.add_argument("--orientation", action="store_true", help="position and orientation targets (dls, auto)")
    parser.add_argument("--tol", type=float, default=1e-9, help="success threshold and stopping tolerance, m")
    args = parser.parse_args()

    solver = IkSolver(ARMS[args.robot]())
    rng = np.random.default_rng(args.seed)
    targets, quats = reachable_targets(solver, args.n, rng)
    far = unreachable_targets(solver, args.unreachable, rng) if args.unreachable else np.zeros((0, 3))
    held = ", ".join(f"{k} = {v:g}" for k, v in solver.fixed.items()) or "nothing"
    print(
        f"{args.robot}: {args.n} random reachable collision-free {'poses' if args.orientation else 'targets'} "
        f"(seed {args.seed}), "
        f"{len(far)} unreachable, tol {args.tol:g} m, {held} held"
    )
    header = (
        f"{'method':<14}{'median ms':>10}{'p90 ms':>9}{'p99 ms':>9}{'success':>10}{'fails':>7}"
        f"{'max res':>10}{'runs':>6}{'false reached':>15}"
    )
    print(header)
    print("-" * len(header))
    started = time.perf_counter()
    for label in [m.strip() for m in args.methods.split(",")]:
        method, refine, attempts = ROWS[label]
        times, residuals, runs, ok, iterations, cpu = [], [], [], [], [], []
        for i, target in enumerate(targets):
            started_cpu = time.thread_time()
            r = solver.solve(
                target,
                method=method,
                seed=i,
                tol=args.tol,
                refine=refine,
                attempts=attempts,
                diagnose=False,
                orientation=quats[i] if args.orientation else None,
            )
            cpu.append(time.thread_time() - started_cpu)
            times.append(r.time_s)
            residuals.append(r.residual)
            runs.append(r.attempts)
            ok.append(r.reached)
            iterations.append(r.iterations)
        false = sum(
            solver.solve(
                t, method=method, seed=i, tol=args.tol, refine=refine, attempts=attempts, diagnose=False
            ).reached
            for i, t in enumerate(far)
        )
        t = np.array(times) * 1e3
        good = np.array(ok)
        print(
            f"{label:<14}{np.median(t):>10.3f}{np.percentile(t, 90):>9.3f}{np.percentile(t, 99):>9.3f}"
            f"{100 * good.mean():>9.3f}%{(~good).sum():>7d}{max(residuals):>10.1e}{np.mean(runs):>6.2f}"
            f"{false if len(far) else '-':>15}"
        )
        if label == "gso":
            floor = fk_floor_ms(solver, targets, iterations)
            print(
                against("gso_median_ms", float(np.median(t)), label="median"),
                f"(FK floor {np.median(floor):.3f} ms: the same runs' population FK calls alone)",
            )
        if label == "auto" and args.orientation:
            print(
                against("auto_orientation_p99_ms", float(np.percentile(t, 99)), label="p99"),
                f"({100 * good.mean():.3f} % reached; thread CPU time of a whole solve, verdict included: "
                f"median {1e3 * np.median(cpu):.3f} ms, p99 {1e3 * np.percentile(cpu, 99):.3f} ms)",
            )
    print(f"total wall time {time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
