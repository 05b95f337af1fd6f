"""IK speed and success on random reachable targets of the 5-DOF arm (joint 5 held at 1.57 rad).

Targets are the end-effector positions of joint vectors drawn uniformly within the joint limits
(eq. 21-24), so every one is reachable. Each method solves every target once (seed = target
index) with tol = 1e-9 m; success is residual < 1e-9 m. Rows:

- ``gso``: the second paper's set 3 (population 40, GA 300 + PSO 300), one run per target;
- ``gso x3``: the same, a run that ends above tol repeated with a fresh seed, up to 3 runs
  (robotctl's default for single solves);
- ``gso --refine``: up to 3 runs, each stopped at 1e-6 m and finished by damped least squares;
  ``rescued`` counts targets that needed the dls fallback after all runs;
- ``pso``, ``ga``: set 3 (40 particles x 400 iterations, 40 individuals x 400 generations), one run;
- ``dls``: damped least squares on mj_jacSite with restarts.

Usage: ``python benchmarks/ik_speed.py [--n 1000] [--seed 0]``. Targets (issue 5): gso median
< 20 ms per solve; gso --refine success >= 99.9 %.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from robotctl.ik import IkSolver
from robotctl.robot import Robot

ROWS = [
    ("gso", "gso", False, 1),
    ("gso x3", "gso", False, 3),
    ("gso --refine", "gso", True, 3),
    ("pso", "pso", False, 1),
    ("ga", "ga", False, 1),
    ("dls", "dls", False, 1),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="number of random reachable targets")
    parser.add_argument("--seed", type=int, default=0, help="seed of the target draw")
    parser.add_argument("--tol", type=float, default=1e-9, help="success threshold and stopping tolerance, m")
    args = parser.parse_args()

    solver = IkSolver(Robot.load("amiri_5dof"))
    rng = np.random.default_rng(args.seed)
    q = solver.lower + (solver.upper - solver.lower) * rng.random((args.n, solver.n_free))
    targets = solver.position(q)
    print(f"{args.n} random reachable targets (seed {args.seed}), tol {args.tol:g} m, joint5 = 1.57 rad held")
    header = (
        f"{'method':<14}{'median ms':>10}{'p90 ms':>9}{'success':>10}{'fails':>7}"
        f"{'median res':>12}{'max res':>10}{'runs':>6}{'rescued':>9}"
    )
    print(header)
    print("-" * len(header))
    started = time.perf_counter()
    for label, method, refine, attempts in ROWS:
        times, residuals, runs, rescued = [], [], [], 0
        for i, target in enumerate(targets):
            r = solver.solve(
                target, method=method, seed=i, tol=args.tol, refine=refine, attempts=attempts, diagnose=False
            )
            times.append(r.time_s)
            residuals.append(r.residual)
            runs.append(r.attempts)
            rescued += r.rescued
        t = np.array(times) * 1e3
        res = np.array(residuals)
        ok = res < args.tol
        print(
            f"{label:<14}{np.median(t):>10.2f}{np.percentile(t, 90):>9.2f}{100 * ok.mean():>9.2f}%{(~ok).sum():>7d}"
            f"{np.median(res):>12.1e}{res.max():>10.1e}{np.mean(runs):>6.2f}{rescued:>9d}"
        )
    print(f"total wall time {time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
