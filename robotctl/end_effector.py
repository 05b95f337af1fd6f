"""The end effector of an arm: a site of its model, or a body with an optional offset, resolved once.

The end effector is the point IK moves and the Cartesian metrics, a payload, the recording and the
viewer follow. A spec (``robot.end_effector``) or a command line (``--site``, ``--body``,
``--offset``) may name it (:class:`EndEffectorChoice`); else the default rule picks it
(:func:`resolve`):

1. a site named ``end_effector``, else one named ``attachment_site`` (MuJoCo Menagerie's flange);
2. else the last body of the controlled chain: the body of the deepest controlled joint, followed
   down while it has exactly one child body and that child has no joint (a hand fixed to the
   flange is the end effector; a gripper's palm, not its moving fingers).

A body end effector becomes a site once, when the model is compiled: robotctl adds the site
:data:`ADDED_SITE` to that body at the offset (in the body's frame, no rotation) in the model's
``mujoco.MjSpec`` (:func:`add_site`; the file on disk is never edited, and a massless site changes
no number of the simulation). Everything downstream then reads one site id, whichever way the end
effector was given.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from robotctl.errors import ModelError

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
