"""Collisions of an arm at a pose, by MuJoCo's own collision detection: what collision-aware IK checks.

At a pose (every controlled joint; other joints at ``qpos0``) :class:`Collisions` runs
``mj_kinematics`` then ``mj_collision`` on a private ``MjData``: MuJoCo's broad and narrow phase
with the model's own rules (``contype`` / ``conaffinity``, ``<exclude>`` pairs, explicit
``<pair>``\\ s, parent-child filtering), self-collision and the scene (a floor) included. A pose
*collides* when some contact has ``dist < 0`` (penetration; contacts inside a geom's margin with
``dist >= 0`` are not collisions). Its *depth* is the sum of the penetrations, m: the penalty the
optimisers add to the distance to the target. Its *contacts* (:meth:`Collisions.contacts`) name
each penetrating pair by its bodies and geoms, deepest first: what every IK answer reports of the
pose it returns.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from robotctl.ik.choice import first_nearest
from robotctl.robot import Robot


@dataclass(frozen=True)
class Contact:
    """Two geoms that penetrate each other at a pose, by ``depth`` m (MuJoCo's ``-dist``, the deepest point
    of the pair): each side's body, and its geom's name (None for an unnamed geom)."""

    body1: str
    geom1: str | None
    body2: str
    geom2: str | None
    depth: float

    @property
    def pair(self) -> str:
        """``link1_column - link5_jaw_a``: each side's geom name, or its body's for an unnamed geom."""
        return f"{self.geom1 or self.body1} - {self.geom2 or self.body2}"

    def describe(self) -> str:
        """``link1_column - link5_jaw_a (4.1 mm)``."""
        return f"{self.pair} ({1e3 * self.depth:.2g} mm)"

    def as_dict(self) -> dict[str, str | float | None]:
        """Plain-JSON form: both bodies and geoms, the depth in m."""
        return {"body1": self.body1, "geom1": self.geom1, "body2": self.body2, "geom2": self.geom2,
                "depth_m": self.depth}  # fmt: skip


class Collisions:
    """Collision checks of ``robot`` at poses of its controlled joints, ``fixed`` joints (by name, rad) held.

    ``possible`` is False when no two geoms of the model can ever collide (every ``contype`` or
    every ``conaffinity`` zero and no explicit pairs): every check then answers "no collision"
    without calling MuJoCo.
    """

    def __init__(self, robot: Robot, free: np.ndarray, fixed: Mapping[str, float]) -> None:
        m = robot.model
        self.model = m
        self._data = mujoco.MjData(m)
        for name, value in fixed.items():
            self._data.qpos[robot.qpos_adr[robot.joint_index(name)]] = value
        self._qadr = robot.qpos_adr[free]
        self.possible = bool(m.npair > 0 or (np.any(m.geom_contype) and np.any(m.geom_conaffinity)))
        self.calls = 0

    def _collide(self, q_free: np.ndarray) -> mujoco.MjData:
        d = self._data
        d.qpos[self._qadr] = q_free
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_collision(self.model, d)
        self.calls += 1
        return d

    def depth(self, q_free: np.ndarray) -> float:
        """Sum of the penetration depths at the pose of the free joints ``q_free`` (m,), m; 0 when none."""
        if not self.possible:
            return 0.0
        d = self._collide(q_free)
        if d.ncon == 0:
            return 0.0
        dist = d.contact.dist
        return float(-dist[dist < 0].sum())

    def depths(self, Q: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """(B,) :meth:`depth` of each row of ``Q`` (B, m); only ``rows`` (indices) are checked, the others get 0."""
        out = np.zeros(Q.shape[0])
        if not self.possible:
            return out
        for i in range(Q.shape[0]) if rows is None else rows:
            out[i] = self.depth(Q[i])
        return out

    def contacts(self, q_free: np.ndarray) -> list[Contact]:
        """The penetrating geom pairs at the pose ``q_free`` (m,), deepest first (a pair with several contact
        points once, at its deepest; equally deep pairs in MuJoCo's order)."""
        if not self.possible:
            return []
        d = self._collide(q_free)
        if d.ncon == 0:  # no contact at all (reading MuJoCo's contact structs costs some 0.2 ms)
            return []
        deepest: dict[tuple[int, int], float] = {}
        for c in d.contact[: d.ncon]:
            if c.dist < 0:
                key = (int(c.geom[0]), int(c.geom[1]))
                deepest[key] = max(deepest.get(key, 0.0), float(-c.dist))
        found = [self._contact(g1, g2, depth) for (g1, g2), depth in deepest.items()]
        return sorted(found, key=lambda c: -c.depth)

    def _contact(self, g1: int, g2: int, depth: float) -> Contact:
        m = self.model
        body1, body2 = (_name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g]), "body") for g in (g1, g2))
        geom1, geom2 = (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or None for g in (g1, g2))
        return Contact(body1, geom1, body2, geom2, depth)


def _name(m: mujoco.MjModel, obj: mujoco.mjtObj, i: int, kind: str) -> str:
    return mujoco.mj_id2name(m, obj, i) or f"{kind}{i}"


def describe_contacts(contacts: list[Contact], *, most: int = 4) -> str:
    """``a - b (4.1 mm), c - d (1 mm)`` for the first ``most`` pairs, then how many more."""
    text = ", ".join(c.describe() for c in contacts[:most])
    return text + (f" and {len(contacts) - most} more" if len(contacts) > most else "")


SAME_DEPTH = 1e-6
"""m: colliding poses whose depths differ by less are equally deep (the one nearest the preferred pose is kept)."""


class CollisionFree:
    """``accept(q_free) -> bool``: the pose does not collide. Remembers the colliding poses it turned down.

    Handed to the damped least-squares searches (a descent that reaches the target in collision is
    a failed start: they restart) and used on the optimisers' answers. ``hits``: the rejected poses
    (m,) and their depths (m), in the order found; :meth:`least_penetrating` chooses among them.
    """

    def __init__(self, collisions: Collisions) -> None:
        self.collisions = collisions
        self.hits: list[tuple[np.ndarray, float]] = []

    def __call__(self, q_free: np.ndarray) -> bool:
        """Whether the pose ``q_free`` (m,), which reaches the target, is free; a colliding one is remembered."""
        depth = self.collisions.depth(q_free)
        if depth == 0.0:
            return True
        self.hits.append((np.array(q_free, dtype=float), depth))
        return False

    @property
    def hit(self) -> np.ndarray | None:
        """The first colliding pose turned down (m,); None while every pose was free."""
        return self.hits[0][0] if self.hits else None

    def least_penetrating(self, near: np.ndarray | None) -> np.ndarray:
        """Of the :attr:`hits` (at least one), the least deep; of those within :data:`SAME_DEPTH` of it, the one
        nearest ``near`` (rad; None: the first found), by :func:`~robotctl.ik.choice.first_nearest`."""
        least = min(depth for _, depth in self.hits)
        return first_nearest([q for q, depth in self.hits if depth <= least + SAME_DEPTH], near)

    def free(self, q_free: np.ndarray) -> bool:
        """Whether the pose ``q_free`` (m,) is collision-free (nothing remembered)."""
        return self.collisions.depth(q_free) == 0.0


PENALTY_WEIGHT = 10.0
"""Penalty of the optimisers' objective per metre of penetration (m of distance per m of depth)."""

PENALTY_RADIUS = 0.02
"""Rows of a population farther than this from the target (m) are not collision-checked (no answer is there)."""


def penalised(
    distance: Callable[[np.ndarray], np.ndarray], collisions: Collisions
) -> Callable[[np.ndarray], np.ndarray]:
    """``f(Q) = distance(Q) + PENALTY_WEIGHT * depth(Q)``, (B, m) -> (B,) m; depth within :data:`PENALTY_RADIUS`."""

    def objective(Q: np.ndarray) -> np.ndarray:
        d = distance(Q)
        near = np.flatnonzero(d < PENALTY_RADIUS)
        return d + PENALTY_WEIGHT * collisions.depths(Q, near) if near.size else d

    return objective
