"""Variants of an arm's model, made with ``mujoco.MjSpec``: a payload at a site, scaled link masses, joint friction.

A robustness study runs one arm under many physical variations while the controller keeps its
nominal knowledge. :class:`ModelVariants` parses the robot's MJCF once into an ``MjSpec``, edits
the spec for each variant and compiles it; the file on disk is never touched. What can vary
(:class:`ModelEdits`), per controlled joint ``j`` unless said otherwise:

- a payload: a body without geoms at a site (default: the end-effector site), its mass (kg) at the
  site's origin and its principal inertia (kg m^2) about it, in the site's frame;
- the mass of the body that joint ``j`` moves, scaled (its inertia scales with it, its centre of
  mass stays);
- joint ``j``'s viscous damping (Nm s/rad) and dry friction (Nm), given or the nominal, and its
  armature (kg m^2), each scaled.

Scales multiply the nominal values: the model's own, or the spec's ``robot.damping`` /
``robot.frictionloss`` overrides when given (a sweep may give each sample its own). So that every
variant has the nominal model's layout (what :meth:`robotctl.robot.Robot.adopt` requires), a robot
whose variants carry a payload gets a massless payload body in its nominal model too
(:meth:`ModelVariants.nominal`): a body without mass changes no number of the simulation or of g(q).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from robotctl.errors import ModelError, first_line
from robotctl.robot import Robot, drive_by_torque

PAYLOAD_BODY = "robotctl_payload"
"""Name of the body that carries a payload."""


@dataclass(frozen=True)
class ModelEdits:
    """One variant of the arm; the defaults are the nominal model. Arrays are ``(n,)``, one per controlled joint."""

    payload_mass: float = 0.0  # kg
    payload_inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)  # kg m^2, principal, about the site
    damping: np.ndarray | None = None  # Nm s/rad, instead of the nominal (before the scale)
    frictionloss: np.ndarray | None = None  # Nm, instead of the nominal (before the scale)
    mass_scale: np.ndarray | None = None
    damping_scale: np.ndarray | None = None
    frictionloss_scale: np.ndarray | None = None
    armature_scale: np.ndarray | None = None

    def key(self) -> tuple:
        """A hashable form: equal keys compile to equal models."""
        arrays = (self.damping, self.frictionloss, self.mass_scale, self.damping_scale, self.frictionloss_scale)
        arrays += (self.armature_scale,)
        return (
            self.payload_mass,
            self.payload_inertia,
            *(None if a is None else tuple(np.asarray(a, float).tolist()) for a in arrays),
        )


class ModelVariants:
    """Compiles variants of ``robot`` (already loaded, with the spec's friction overrides and time step).

    ``payload_site``: where a payload goes (None: no variant carries one). The nominal values the
    scales multiply are ``robot.model``'s.
    """

    def __init__(self, robot: Robot, *, payload_site: str | None = None) -> None:
        self.robot = robot
        try:
            self.spec = robot.mjspec()  # with the load's own edits (servos converted to torque motors)
        except ValueError as exc:  # pragma: no cover - the robot was loaded from this very file
            raise ModelError(f"robot {robot.name!r}: {exc}") from None
        m = robot.model
        self._joints = [self.spec.joint(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)) for j in robot.joint_ids]
        self._bodies = [self._body_of(j) for j in robot.joint_ids]
        self._nominal_body = [
            (float(m.body_mass[b]), m.body_ipos[b].copy(), m.body_iquat[b].copy(), m.body_inertia[b].copy())
            for b in (int(m.jnt_bodyid[j]) for j in robot.joint_ids)
        ]
        dof = robot.dof_adr
        self._nominal_dof = {
            "damping": m.dof_damping[dof].copy(),
            "frictionloss": m.dof_frictionloss[dof].copy(),
            "armature": m.dof_armature[dof].copy(),
        }
        self._payload = self._add_payload_body(payload_site) if payload_site is not None else None

    def _body_of(self, joint_id: int) -> mujoco.MjsBody:
        m = self.robot.model
        return self.spec.body(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.jnt_bodyid[joint_id])))

    def _add_payload_body(self, site_name: str) -> mujoco.MjsBody:
        self.robot.site(site_name, field="robot.payload.site")  # NoFrameError listing the sites
        site = self.spec.site(site_name)
        body = site.parent.add_body(name=PAYLOAD_BODY, pos=site.pos, quat=site.quat)
        body.explicitinertial = True
        body.mass, body.ipos, body.iquat, body.inertia = 0.0, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        return body

    def model(self, edits: ModelEdits = ModelEdits()) -> mujoco.MjModel:
        """The compiled variant, its time step the robot's, driven by torque as the robot is."""
        if self._payload is not None:
            self._payload.mass = float(edits.payload_mass)
            self._payload.inertia = list(edits.payload_inertia)
        elif edits.payload_mass or any(edits.payload_inertia):
            raise ModelError("a payload needs the site it sits at (ModelVariants(payload_site=...))")
        ones = np.ones(self.robot.n_joints)
        mass = ones if edits.mass_scale is None else edits.mass_scale
        for body, (m0, ipos, iquat, inertia), s in zip(self._bodies, self._nominal_body, mass, strict=True):
            body.explicitinertial = True
            body.mass, body.ipos, body.iquat, body.inertia = m0 * s, ipos, iquat, inertia * s
        scales = {"damping": edits.damping_scale, "frictionloss": edits.frictionloss_scale}
        scales["armature"] = edits.armature_scale
        given = {"damping": edits.damping, "frictionloss": edits.frictionloss, "armature": None}
        for name, scale in scales.items():
            own = self._nominal_dof[name] if given[name] is None else given[name]
            values = own * (ones if scale is None else scale)
            for joint, value in zip(self._joints, values, strict=True):
                if name == "damping":  # MuJoCo 4: a polynomial, the first coefficient is the viscous one
                    joint.damping = [float(value), *list(joint.damping)[1:]]
                else:
                    setattr(joint, name, float(value))
        try:
            m = self.spec.compile()
        except ValueError as exc:
            raise ModelError(f"robot {self.robot.name!r}: a variant does not compile: {first_line(exc)}") from None
        m.opt.timestep = self.robot.model.opt.timestep
        drive_by_torque(m, self.robot.actuator_ids, self.robot.torque_limits)
        return m

    def nominal(self) -> Robot:
        """The robot on the nominal variant (with the massless payload body, if variants carry a payload)."""
        if self._payload is None:
            return self.robot
        return dataclasses.replace(self.robot, model=self.model())
