"""The end effector: which point of the arm it is (resolved once, at load), and the frame task-space code reads.

**Which point.** The end effector is the point IK moves and the Cartesian metrics, a payload, the
recording and the viewer follow. A spec (``robot.end_effector``) or a command line (``--site``,
``--body``, ``--offset``) may name it (:class:`EndEffectorChoice`); else the default rule picks it
(:func:`resolve`):

1. a site named ``end_effector``, else one named ``attachment_site`` (MuJoCo Menagerie's flange);
2. else the last body of the controlled chain: the body of the deepest controlled joint, followed
   down while it has exactly one child body and that child has no joint (a hand fixed to the
   flange is the end effector; a gripper's palm, not its moving fingers).

A body end effector becomes a site once, when the model is compiled: robotctl adds the site
:data:`ADDED_SITE` to that body at the offset (in the body's frame, no rotation) in the model's
``mujoco.MjSpec`` (:func:`add_site`; the file on disk is never edited, and a massless site changes
no number of the simulation). Everything downstream then reads one site id, whichever way the end
effector was given (:class:`EndEffector`).

**The frame.** Every task-space computation (the IK conversion of a Cartesian path, the task-space
context of the engine, the task-space metrics) goes through :class:`EndEffectorFrame`: body
``body`` of the model and a fixed offset in that body's frame (position ``pos``, m; orientation
``quat``, w x y z): the end effector's site (its body, ``site_pos``, ``site_quat``);
:meth:`EndEffectorFrame.of` is the one place where the robot's end effector becomes a frame.

At a configuration (:class:`FrameKinematics`, one private ``MjData``; joints that are not
controlled sit at ``qpos0``):

- pose: ``x = xpos[body] + xmat[body] pos`` and ``quat = xquat[body] * quat`` after
  ``mj_kinematics`` (for a site, MuJoCo's ``site_xpos`` and ``site_xmat`` to rounding);
- Jacobian: ``mj_jac`` at the frame's world point on its body, after ``mj_comPos``: 6 rows (linear,
  m per rad; angular, rad per rad), one column per controlled joint;
- Jacobian derivative: ``mj_jacDot`` at the same point, after ``mj_comVel`` at the joint velocities.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from robotctl.errors import ModelError

if TYPE_CHECKING:
    from robotctl.robot import Robot
    from robotctl.tasks import Schedule

END_EFFECTOR_SITES = ("end_effector", "attachment_site")
"""Sites that are the end effector unless one is named, in order of preference."""

ADDED_SITE = "robotctl_end_effector"
"""The site robotctl adds to a body end effector (at its offset) when it compiles the model."""

DEFAULT_RULES = (
    "default",
    "default; no end_effector site",
    "default: no end-effector site, the last body of the controlled chain",
)
"""How :attr:`EndEffector.rule` words each step of the default rule (the two sites, then the body)."""


@dataclass(frozen=True)
class EndEffectorChoice:
    """The end effector as named by a spec or a command line: a ``site``, or a ``body`` with an ``offset``.

    ``offset`` (m, in the body's frame) is for a body only. Neither given: the default rule.
    """

    site: str | None = None
    body: str | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.site is not None and self.body is not None:
            raise ModelError("name the end effector's site or its body, not both", field="robot.end_effector")
        if self.body is None and any(self.offset):
            raise ModelError("an offset is for a body end effector (name its body)", field="robot.end_effector")
        offset = np.asarray(self.offset, dtype=float).reshape(-1)
        if offset.shape != (3,) or not np.isfinite(offset).all():
            raise ModelError(f"offset: expected x, y, z (m), got {list(self.offset)}", field="robot.end_effector")
        object.__setattr__(self, "offset", tuple(float(v) for v in offset))


@dataclass(frozen=True)
class EndEffector:
    """The resolved end effector: the site everything reads, and what it stands for.

    ``site`` is its id in the compiled model: the named (or default) site, or :data:`ADDED_SITE` on
    a body end effector; ``name`` is the site's or the body's name.
    """

    name: str
    site: int
    kind: str  # "site" or "body"
    body: int  # the id of the body it sits on
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, in the body's frame
    rule: str | None = None  # the default rule that chose it; None: named

    def describe(self) -> str:
        """``site tcp``, ``body link7 + (0, 0, 0.107) m``, ``site attachment_site (default; no end_effector site)``:
        what it is, and the default rule's words when it chose it."""
        what = f"{self.kind} {self.name}"
        if any(self.offset):
            what += " + (" + ", ".join(f"{v:g}" for v in self.offset) + ") m"
        return what if self.rule is None else f"{what} ({self.rule})"

    def as_dict(self) -> dict[str, object]:
        """Plain-JSON form: kind, name, offset (m), rule (None: named), and the :meth:`describe` text."""
        return {
            "kind": self.kind,
            "name": self.name,
            "offset": list(self.offset),
            "rule": self.rule,
            "description": self.describe(),
        }


class NoFrameError(ModelError):
    """Robot ``robot`` has no ``kind`` (``site`` or ``body``) named ``name``; ``known``: the model's names of that kind.

    ``field`` is the spec field that named it (``robot.end_effector`` unless the caller says which).
    """

    def __init__(self, robot: str, kind: str, name: str, known: Sequence[str], *, field: str = "robot.end_effector"):
        self.robot, self.kind, self.name, self.known = robot, kind, name, tuple(known)
        plural = {"site": "sites", "body": "bodies"}[kind]
        listing = f"its {plural}: {', '.join(known)}" if known else f"it has no {plural}"
        super().__init__(f"robot {robot!r} has no {kind} named {name!r}; {listing}", field=field)


def names(m: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> tuple[str, ...]:
    """The named objects of one kind of ``m`` in model order (robotctl's added site left out)."""
    found = (mujoco.mj_id2name(m, obj, i) for i in range(count))
    return tuple(n for n in found if n and not (obj == mujoco.mjtObj.mjOBJ_SITE and n == ADDED_SITE))


def resolve(m: mujoco.MjModel, choice: EndEffectorChoice, joints: Sequence[int], robot: str) -> EndEffector:
    """The end effector of ``m`` (the model as compiled from its file) for ``choice``; see the module docstring.

    ``joints``: the controlled joints' ids (the chain of the default rule). A body end effector
    comes back with ``site = -1``: its site is :func:`add_site`'s, found by :func:`compiled`. A
    site or body the model lacks is a :class:`NoFrameError` listing the model's names of that kind.
    """
    if choice.site is not None:
        site = _site(m, choice.site, robot)
        return EndEffector(choice.site, site, "site", int(m.site_bodyid[site]))
    if choice.body is not None:
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, choice.body)
        if body <= 0:  # the world is no end effector
            raise NoFrameError(robot, "body", choice.body, names(m, mujoco.mjtObj.mjOBJ_BODY, m.nbody)[1:])
        return EndEffector(choice.body, -1, "body", body, choice.offset)
    for name, rule in zip(END_EFFECTOR_SITES, DEFAULT_RULES, strict=False):
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
        if site >= 0:
            return EndEffector(name, site, "site", int(m.site_bodyid[site]), rule=rule)
    body = last_body(m, joints)
    name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"
    return EndEffector(name, -1, "body", body, rule=DEFAULT_RULES[-1])


def _site(m: mujoco.MjModel, name: str, robot: str) -> int:
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
    if site < 0:
        raise NoFrameError(robot, "site", name, names(m, mujoco.mjtObj.mjOBJ_SITE, m.nsite))
    return site


def last_body(m: mujoco.MjModel, joints: Sequence[int]) -> int:
    """The last body of the chain of ``joints`` (ids): the deepest one's body, followed down through a lone
    child body without joints, as long as there is one."""
    bodies = [int(m.jnt_bodyid[j]) for j in joints]
    body = max(bodies, key=lambda b: (_depth(m, b), bodies.index(b)))
    while True:
        children = [b for b in range(m.nbody) if b != body and m.body_parentid[b] == body]
        if len(children) != 1 or m.body_jntnum[children[0]] > 0:
            return body
        body = children[0]


def _depth(m: mujoco.MjModel, body: int) -> int:
    depth = 0
    while body != 0:
        body, depth = int(m.body_parentid[body]), depth + 1
    return depth


def add_site(spec: mujoco.MjSpec, ee: EndEffector) -> None:
    """Add :data:`ADDED_SITE` to the body of the body end effector ``ee``, at its offset, in ``spec``."""
    spec.bodies[ee.body].add_site(name=ADDED_SITE, pos=list(ee.offset))  # the spec's bodies in the model's order


def compiled(m: mujoco.MjModel, ee: EndEffector) -> EndEffector:
    """``ee`` in the compiled model ``m``: its site's id there (a body's: the added site)."""
    name = ee.name if ee.kind == "site" else ADDED_SITE
    return dataclasses.replace(ee, site=int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)))


@dataclass(frozen=True)
class EndEffectorFrame:
    """A frame fixed on body ``body``: origin ``pos`` (m, ``(3,)``) and orientation ``quat`` (``(4,)``) in its frame."""

    body: int
    pos: np.ndarray
    quat: np.ndarray

    @classmethod
    def of(cls, robot: Robot) -> EndEffectorFrame:
        """The frame of ``robot``'s end effector: its site's (a body end effector's is the site robotctl added)."""
        site = robot.end_effector.site
        m = robot.model
        return cls(int(m.site_bodyid[site]), np.array(m.site_pos[site]), np.array(m.site_quat[site]))

    def pose(self, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """World position (m, ``(3,)``) and orientation (``(4,)``) of the frame in ``d`` (after ``mj_kinematics``)."""
        b = self.body
        position = d.xpos[b] + d.xmat[b].reshape(3, 3) @ self.pos
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, d.xquat[b], self.quat)
        return position, quat


class FrameKinematics:
    """Pose, Jacobian and its derivative of ``robot``'s end-effector frame at configurations of the controlled joints.

    ``fixed`` maps MuJoCo ``qpos`` addresses to held values (joints held during IK); every other
    joint that is not controlled sits at ``qpos0``. ``model`` defaults to the robot's. Arrays returned
    are new (``pose``) or views of buffers the next call overwrites (``jacobian``, ``jacobian_dot``).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        frame: EndEffectorFrame | None = None,
        model: mujoco.MjModel | None = None,
        fixed: dict[int, float] | None = None,
    ) -> None:
        self.model = robot.model if model is None else model
        self.frame = EndEffectorFrame.of(robot) if frame is None else frame
        self.data = mujoco.MjData(self.model)
        for adr, value in (fixed or {}).items():
            self.data.qpos[adr] = value
        self._qi, self._di = robot.qpos_index, robot.dof_index
        nv = self.model.nv
        self._jac = np.zeros((6, nv))
        self._jacp, self._jacr = self._jac[:3], self._jac[3:]
        self._point = np.zeros(3)

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position (m, ``(3,)``) and orientation (``(4,)``) at the controlled joints' positions ``q`` (rad, ``(n,)``);
        the data stays at that configuration."""
        d = self.data
        d.qpos[self._qi] = q
        mujoco.mj_kinematics(self.model, d)
        position, quat = self.frame.pose(d)
        self._point[:] = position
        return position, quat

    def poses(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``(K, 3)`` m and orientations ``(K, 4)`` at each row of ``Q`` (``(K, n)`` rad)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        positions, quats = np.empty((len(Q), 3)), np.empty((len(Q), 4))
        for k, q in enumerate(Q):
            positions[k], quats[k] = self.pose(q)
        return positions, quats

    def jacobian(self) -> np.ndarray:
        """``(6, n)`` at the configuration of the last :meth:`pose`: linear rows (m/rad), then angular (rad/rad)."""
        m, d = self.model, self.data
        mujoco.mj_comPos(m, d)
        mujoco.mj_jac(m, d, self._jacp, self._jacr, self._point, self.frame.body)
        return self._jac[:, self._di]

    def jacobian_dot(self, qdot: np.ndarray) -> np.ndarray:
        """``(6, n)`` time derivative of the Jacobian at the last :meth:`pose` moving at ``qdot`` (rad/s, ``(n,)``),
        after :meth:`jacobian` (which forwards the positions it needs)."""
        m, d = self.model, self.data
        d.qvel[:] = 0.0
        d.qvel[self._di] = qdot
        mujoco.mj_comVel(m, d)
        mujoco.mj_jacDot(m, d, self._jacp, self._jacr, self._point, self.frame.body)
        return self._jac[:, self._di]


def ee_pose_function(
    robot: Robot, schedules: Sequence[Schedule]
) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None:
    """The end effector's poses at joint positions, ``Q (K, n) -> (positions (K, 3), orientations (K, 4))``, for the
    task-space metrics, figures and time series; None when no segment of ``schedules`` follows a Cartesian path."""
    if all(seg.path is None for s in schedules for seg in s.segments):
        return None
    return FrameKinematics(robot).poses
