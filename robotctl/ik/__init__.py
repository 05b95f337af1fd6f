"""Inverse kinematics of an arm's end effector as minimisation, and a reachability verdict.

IK is the second paper's minimisation (eq. 17): find joint angles within the joint limits
(eq. 21-24) that minimise the Euclidean distance from the end-effector site to a target point
(world frame, m). Joints named in ``fixed`` are held (the 5-DOF arm's wrist, joint 5, at
1.57 rad: eq. 25); the others are the search variables.

Methods:

- ``gso``, ``ga``, ``pso``: the optimisers of :mod:`robotctl.optim` on the batched distance of
  :mod:`robotctl.kinematics`, with the second paper's set-3 parameters as defaults (Table 3:
  population 40; GSO = GA 300 generations then PSO 300 iterations; GA 400 generations, PSO 400
  iterations; crossover 0.7, mutation 0.3). They stop early once the distance is <= ``tol``.
- ``dls``: damped least squares (Levenberg-Marquardt) on MuJoCo's site Jacobian (``mj_jacSite``):
  dq = J^T (J J^T + mu I)^-1 e, steps clipped to the joint limits (a joint at a limit that the
  step pushes outward is frozen for that step), mu adapted (down on success, up on failure),
  restarted from seeded random points when it stalls; the classic baseline.
- ``refine=True`` finishes any method with damped least-squares steps from its answer (the
  optimisers then stop at :data:`REFINE_HANDOVER` and the steps polish to rounding). When every
  run of the method ends in a basin without the target (the polish stalls above ``tol``), the
  ``dls`` method (restarts from seeded random points) finishes, and ``IkResult.rescued`` says so.
- ``attempts``: a run that ends above ``tol`` is repeated with a fresh seed, up to
  :data:`DEFAULT_ATTEMPTS` runs. A single GSO run with the set-3 budget lands in a wrong basin
  for a few % of targets (local minima at joint-limit corners, e.g. the arm leaning back over the
  top when the yaw limit forbids turning round); repeated runs fail together less often, but not
  independently (the hard targets are hard for every seed).

Collisions (:mod:`robotctl.ik.collision`): an answer counts only if MuJoCo's own collision
detection (``mj_collision`` at the pose, the model's contact rules) finds no penetration. A run
that reaches the target in collision is a failed run: dls restarts, and the optimisers' later
runs minimise the distance plus a penalty on the penetration depth. Every pose a result returns
carries its contacts (:attr:`IkResult.contacts`). ``near=`` (a pose) prefers, among the
collision-free solutions found, the nearest to it (:mod:`robotctl.ik.near`); the joint-space
distance is reported.

A solve keeps what it finds: with ``diagnose`` (one solve, as ``robotctl ik`` runs it), when every
run of the method ends above ``tol`` or in collision, a multi-start damped least-squares search
follows, and a collision-free pose within ``tol`` from any stage is the answer (``reached``,
:attr:`IkResult.found_by` names the stage). Statistics runs (``diagnose=False``) keep what the
method alone reached.

Verdict (:attr:`IkResult.verdict`, :mod:`robotctl.ik.reachability`): ``reached`` (distance <=
``tol``, no collision), ``unreachable`` (beyond the reach sphere, said at once with the closest
point found), ``limits`` (inside the sphere, but the joint limits or the held joints forbid it:
the search does no better than ``tol`` either), ``in_collision`` (every pose found that reaches
the target collides; the least penetrating is the answer, the closest collision-free point is
given beside it), ``not_converged`` (above ``tol`` without the search: statistics runs).

Modules, one job each:

- :mod:`~robotctl.ik.result`: :class:`IkResult`, the verdict names, :data:`DEFAULT_TOL`;
- :mod:`~robotctl.ik.options`: each method's typed options (:class:`DlsOptions`; the
  optimisers' from :mod:`robotctl.optim`), IK's defaults :data:`SET3`, :data:`METHODS`;
- :mod:`~robotctl.ik.solver`: :class:`IkSolver` (variables, box, method runs, attempts, rescue);
- :mod:`~robotctl.ik.dls`: damped least squares on ``mj_jacSite``, restarts, refinement;
- :mod:`~robotctl.ik.collision`: collision checks and contacts by ``mj_collision``, the optimisers' penalty;
- :mod:`~robotctl.ik.choice`: choices between equally good candidates that do not hang on rounding;
- :mod:`~robotctl.ik.near`: the solution nearest a preferred pose (``--near``);
- :mod:`~robotctl.ik.reachability`: the search that keeps what it finds, closest points and the verdicts;
- :mod:`~robotctl.ik.targets`: targets files, Table 5, the ``ik_waypoints`` schedule;
- :mod:`~robotctl.ik.sampling`: random targets of an arm for studies (reachable, beyond the reach, below the floor);
- :mod:`~robotctl.ik.statistics`: statistics over runs (Tables 3 and 4), Kruskal-Wallis.

The names below are imported lazily: ``import robotctl.ik`` loads none of mujoco, scipy or pandas.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from robotctl.lazy_exports import lazy_exports

DEFAULT_NEAR = "home"
"""The preferred pose unless one is given (``robotctl ik --near``, ``solve_ik(near=...)``): the model's ``home``
keyframe, zero where it has none (:func:`robotctl.ik.near.preferred_pose`)."""

_EXPORTS = {
    "result": (
        "DEFAULT_TOL",
        "IN_COLLISION",
        "LIMITS",
        "NOT_CONVERGED",
        "REACHED",
        "UNREACHABLE",
        "VERDICTS",
        "IkResult",
    ),
    "collision": ("Collisions", "CollisionFree", "Contact"),
    "options": ("METHODS", "SET3", "DlsOptions", "check_method", "method_options", "resolve_options"),
    "near": ("NearError", "preferred_pose"),
    "solver": ("DEFAULT_ATTEMPTS", "REFINE_HANDOVER", "IkSolver", "solve_ik"),
    "dls": ("DampedLeastSquares",),
    "reachability": ("closest_point",),
    "targets": ("TABLE5_TARGETS", "load_targets", "parse_targets", "targets_robot", "waypoint_schedule"),
    "statistics": ("STAT_COLUMNS", "IkStatistics", "IkStatisticsResult", "options_per_method", "statistics_table"),
}
"""Submodule -> the public names it defines (imported on first use)."""

__all__ = [
    "DEFAULT_ATTEMPTS",
    "DEFAULT_TOL",
    "IN_COLLISION",
    "LIMITS",
    "METHODS",
    "NearError",
    "NOT_CONVERGED",
    "REACHED",
    "REFINE_HANDOVER",
    "SET3",
    "STAT_COLUMNS",
    "TABLE5_TARGETS",
    "UNREACHABLE",
    "VERDICTS",
    "CollisionFree",
    "Collisions",
    "Contact",
    "DampedLeastSquares",
    "DlsOptions",
    "IkResult",
    "IkSolver",
    "IkStatistics",
    "IkStatisticsResult",
    "check_method",
    "closest_point",
    "load_targets",
    "method_options",
    "options_per_method",
    "parse_targets",
    "preferred_pose",
    "resolve_options",
    "solve_ik",
    "statistics_table",
    "targets_robot",
    "waypoint_schedule",
]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)


if TYPE_CHECKING:
    from robotctl.ik.collision import CollisionFree, Collisions, Contact
    from robotctl.ik.dls import DampedLeastSquares
    from robotctl.ik.near import NearError, preferred_pose
    from robotctl.ik.options import METHODS, SET3, DlsOptions, check_method, method_options, resolve_options
    from robotctl.ik.reachability import closest_point
    from robotctl.ik.result import (
        DEFAULT_TOL,
        IN_COLLISION,
        LIMITS,
        NOT_CONVERGED,
        REACHED,
        UNREACHABLE,
        VERDICTS,
        IkResult,
    )
    from robotctl.ik.solver import DEFAULT_ATTEMPTS, REFINE_HANDOVER, IkSolver, solve_ik
    from robotctl.ik.statistics import (
        STAT_COLUMNS,
        IkStatistics,
        IkStatisticsResult,
        options_per_method,
        statistics_table,
    )
    from robotctl.ik.targets import TABLE5_TARGETS, load_targets, parse_targets, targets_robot, waypoint_schedule
