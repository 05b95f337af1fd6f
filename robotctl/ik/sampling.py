"""Random targets of an arm, for studies of IK: reachable without collision, beyond the reach, below the floor.

- :func:`free_poses`: joint vectors uniform in the IK box whose pose collides with nothing
  (MuJoCo's contacts); their end-effector positions (:func:`reachable_targets`) are targets with
  at least one collision-free solution;
- :func:`beyond_reach_targets`: points 1.02 to 1.5 reaches from the reach centre, in uniform
  random directions: no pose reaches them;
- :func:`below_floor_targets`: points 3 to 8 cm below the scene's floor (its first plane fixed to
  the world), within the reach sphere: a pose that reaches one puts the end effector in the floor,
  so every such pose collides (unless the end effector is a point more than 3 cm from the arm's
  geometry).

Every draw comes from the ``rng`` given (:func:`robotctl.seeds.generator` of a seed).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from robotctl.errors import ModelError

if TYPE_CHECKING:
    from robotctl.ik.solver import IkSolver

BELOW_FLOOR = (0.03, 0.08)
"""m: how far below the floor :func:`below_floor_targets` draws its points (uniform)."""


def free_poses(solver: IkSolver, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, m): uniform random vectors of the solver's free joints within its box, each collision-free."""
    poses: list[np.ndarray] = []
    while len(poses) < n:
        Q = solver.lower + (solver.upper - solver.lower) * rng.random((n, solver.n_free))
        poses += [q for q in Q if solver.collisions.depth(q) == 0.0]
    return np.array(poses[:n])


def reachable_targets(solver: IkSolver, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(poses (n, m), targets (n, 3) m): :func:`free_poses` and where each puts the end effector."""
    poses = free_poses(solver, n, rng)
    return poses, solver.position(poses)


def _directions(n: int, rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def beyond_reach_targets(solver: IkSolver, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) m: points 1.02 to 1.5 reaches from the reach centre (uniform), in uniform random directions."""
    scale = solver.reach * rng.uniform(1.02, 1.5, size=(n, 1))
    return solver.centre + scale * _directions(n, rng)


def below_floor_targets(solver: IkSolver, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) m: points :data:`BELOW_FLOOR` below the floor plane and within the reach sphere.

    The floor is the model's first plane geom fixed to the world; a model without one is a
    :class:`~robotctl.errors.ModelError`.
    """
    m = solver.robot.model
    planes = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE and m.geom_bodyid[g] == 0]
    if not planes:
        raise ModelError(f"robot {solver.robot.name!r} has no floor (a plane fixed to the world)")
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    origin, normal = d.geom_xpos[planes[0]], d.geom_xmat[planes[0]].reshape(3, 3)[:, 2]
    out: list[np.ndarray] = []
    while len(out) < n:
        p = solver.centre + solver.reach * rng.random() ** (1 / 3) * _directions(1, rng)[0]
        depth = -(p - origin) @ normal  # moved along the normal into the band, kept when still within reach
        p = p + (depth - rng.uniform(*BELOW_FLOOR)) * normal
        if np.linalg.norm(p - solver.centre) < solver.reach:
            out.append(p)
    return np.array(out)
