"""Servos as robotctl finds them in models as they come (MuJoCo Menagerie), and their conversion to torque motors.

robotctl commands joint torque; a model's ``motor`` actuators (fixed gain, no bias, no activation
dynamics) are torque actuators already. Menagerie arms drive their hinge joints with ``position``,
``velocity`` or ``general`` servos instead (a gain on the control and a bias on the joint's
position and velocity). With ``robot: {actuators: torque}`` each such servo on a hinge joint is
turned into a torque motor in the model's ``mujoco.MjSpec`` before it is compiled (the file on disk
is never edited): fixed unit gain, no bias, no dynamics, no control range (a servo's control range
is a position or a velocity, not a torque), its gear kept, its force limited to its own
``forcerange`` or, where the spec gives them, to ``robot.torque_limits`` (Nm at the joint).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from robotctl.errors import ModelError


def is_motor(m: mujoco.MjModel, a: int) -> bool:
    """Actuator ``a`` is a torque motor on a hinge joint: joint transmission, fixed gain, no bias, no dynamics."""
    return (
        is_on_hinge(m, a)
        and m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
        and m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
        and m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
    )


def is_on_hinge(m: mujoco.MjModel, a: int) -> bool:
    """Actuator ``a`` drives one hinge joint directly (joint transmission)."""
    return (
        m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
        and m.jnt_type[m.actuator_trnid[a, 0]] == mujoco.mjtJoint.mjJNT_HINGE
    )


def actuator_kind(m: mujoco.MjModel, a: int) -> str:
    """What actuator ``a`` is, as its MJCF element would name it: motor, position, velocity, intvelocity, general."""
    gain, bias = m.actuator_gainprm[a], m.actuator_biasprm[a]
    fixed = m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
    affine = m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
    dyn = m.actuator_dyntype[a]
    if is_motor(m, a):
        return "motor"
    if fixed and affine and dyn == mujoco.mjtDyn.mjDYN_INTEGRATOR:
        return "intvelocity"
    if fixed and affine and dyn == mujoco.mjtDyn.mjDYN_NONE and bias[0] == 0:
        if bias[1] == -gain[0] and gain[0] != 0:
            return "position"
        if bias[1] == 0 and bias[2] == -gain[0] and gain[0] != 0:
            return "velocity"
    return "general"


def servos(m: mujoco.MjModel) -> list[int]:
    """Actuators on hinge joints that are not torque motors (position, velocity, general servos), in order."""
    return [a for a in range(m.nu) if is_on_hinge(m, a) and not is_motor(m, a)]


def actuator_name(m: mujoco.MjModel, a: int) -> str:
    """The actuator's name, or ``actuator<a>`` for an unnamed one."""
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"actuator{a}"


@dataclass(frozen=True)
class Conversion:
    """One servo turned into a torque motor: its name, what it was, its torque limit (Nm at the joint) and whence."""

    actuator: str
    was: str  # position, velocity, intvelocity, general
    joint: str
    limit: float  # Nm, at the joint (force range x gear)
    source: str  # "forcerange" or "robot.torque_limits"

    def describe(self) -> str:
        """One line for the run folder: ``a (position servo on joint j) -> torque motor, limit 150 Nm (forcerange)``."""
        return (
            f"{self.actuator} ({self.was} servo on joint {self.joint}) -> torque motor, "
            f"limit {self.limit:g} Nm ({self.source})"
        )


def convert_servos(
    spec: mujoco.MjSpec,
    m: mujoco.MjModel,
    *,
    limits: Mapping[str, float] | None = None,
    where: str = "robot",
    unlimited: bool = False,
) -> tuple[Conversion, ...]:
    """Turn every servo of ``m`` (the compiled ``spec``) on a hinge joint into a torque motor, editing ``spec``.

    ``limits``: torque limits (Nm at the joint) by joint name that replace the servos' force
    ranges; a servo without either is a :class:`ModelError` naming ``robot.torque_limits`` (with
    ``unlimited``, a motor without a force limit: for kinematics only).
    Returns what was converted, in actuator order.
    """
    limits = dict(limits or {})
    done, missing = [], []
    for a in servos(m):
        name = actuator_name(m, a)
        joint = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.actuator_trnid[a, 0])) or f"joint{a}"
        gear = abs(float(m.actuator_gear[a, 0]))
        if joint in limits:
            limit, source = float(limits[joint]), "robot.torque_limits"
        elif m.actuator_forcelimited[a]:
            limit, source = float(np.min(np.abs(m.actuator_forcerange[a]))) * gear, "forcerange"
        elif unlimited:
            limit, source = np.inf, "none"
        else:
            missing.append(name)
            continue
        act = spec.actuators[a]
        was = actuator_kind(m, a)
        act.set_to_motor()
        act.gainprm = [1.0] + [0.0] * (len(act.gainprm) - 1)
        act.biasprm = [0.0] * len(act.biasprm)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
        if np.isfinite(limit):
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-limit / gear, limit / gear]
        done.append(Conversion(name, was, joint, limit, source))
    if missing:
        raise ModelError(
            f"{where}: actuators {', '.join(missing)} have no forcerange, so their torque limits are unknown: "
            "give robot.torque_limits (Nm, one per controlled joint)",
            field="robot.torque_limits",
        )
    return tuple(done)
