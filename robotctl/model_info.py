"""What robotctl sees in an MJCF model: controlled joints, their limits and actuators, sites and keyframes.

:func:`describe_model` is what ``robotctl list --robot PATH`` prints: a model is described as it
comes, servos included (as the joints ``robot.actuators: torque`` would control), so that a user
learns the names a spec needs (joints, ``end_effector`` site, keyframes for ``q0: home``) before
writing one.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco

from robotctl.actuators import actuator_kind, actuator_name
from robotctl.end_effector import EndEffectorChoice
from robotctl.robot import Robot

JOINT_TYPES = {0: "free", 1: "ball", 2: "slide", 3: "hinge"}
"""MuJoCo's joint types by ``mjtJoint`` value, as an MJCF file names them."""


def describe_model(model: str, *, end_effector: str | EndEffectorChoice | None = None) -> dict[str, Any]:
    """A plain mapping of the model's facts (JSON-ready; angles in rad, torques in Nm, None = none).

    Keys: ``robot``, ``path``, ``joints`` (per controlled joint: name, actuator, its kind,
    ``lower`` / ``upper`` limits, ``torque_limit_nm`` and where it comes from), ``needs``
    (``actuators: torque`` when servos drive joints, and ``torque_limits`` when a servo has no force
    range, else None), ``end_effector`` (the point IK and the Cartesian metrics use, and the rule
    that chose it: :meth:`EndEffector.as_dict <robotctl.end_effector.EndEffector.as_dict>`),
    ``other_joints`` (the joints no controller drives: :func:`other_joints`), ``sites`` and
    ``keyframes`` (name -> controlled joint -> position).
    """
    robot = Robot.load(model, actuators="kinematic", end_effector=end_effector)
    m = robot.model
    converted = {c.joint: c for c in robot.conversions}
    joints = []
    for k, name in enumerate(robot.joint_names):
        c = converted.get(name)
        limit = float(robot.torque_limits[k])
        lower, upper = (float(v) for v in robot.joint_limits[k])
        joints.append(
            {
                "name": name,
                "actuator": actuator_name(m, int(robot.actuator_ids[k])),
                "kind": "motor" if c is None else c.was,
                "lower": lower if math.isfinite(lower) else None,
                "upper": upper if math.isfinite(upper) else None,
                "torque_limit_nm": limit if math.isfinite(limit) else None,
                "torque_limit_from": "ctrlrange / forcerange" if c is None else c.source,
            }
        )
    needs = None
    if robot.conversions:
        needs = "actuators: torque"
        if any(c.source == "none" for c in robot.conversions):
            needs += " and torque_limits (some servos have no forcerange)"
    keyframes = {
        key: dict(zip(robot.joint_names, robot.keyframe(key).tolist(), strict=True)) for key in robot.keyframe_names
    }
    return {
        "robot": robot.name,
        "path": str(robot.path),
        "joints": joints,
        "needs": needs,
        "end_effector": robot.end_effector.as_dict(),
        "other_joints": other_joints(robot),
        "sites": list(robot.site_names),
        "keyframes": keyframes,
        "bodies": int(m.nbody),
        "geoms": int(m.ngeom),
    }


def other_joints(robot: Robot) -> list[dict[str, str | None]]:
    """The model's joints that no controller drives, each with its type and what holds it.

    ``held_by``: the actuator on it (``gripper (position servo)``), else the equality that couples
    it to another joint (``an equality with finger_left``), else None (passive). A run starts
    them at their reference position ``qpos0`` and lets the model move them (a servo of theirs
    gets control 0); IK, collisions and g(q) take them at ``qpos0``.
    """
    m = robot.model
    controlled = set(robot.joint_ids.tolist())
    out = []
    for j in range(m.njnt):
        if j in controlled:
            continue
        actuators = [a for a in range(m.nu) if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                     and m.actuator_trnid[a, 0] == j]  # fmt: skip
        coupled = [
            int(m.eq_obj2id[e] if m.eq_obj1id[e] == j else m.eq_obj1id[e])
            for e in range(m.neq)
            if m.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT and j in (m.eq_obj1id[e], m.eq_obj2id[e])
        ]
        if actuators:
            held = ", ".join(f"{actuator_name(m, a)} ({_servo_kind(m, a)})" for a in actuators)
        elif coupled:
            held = "an equality with " + ", ".join(_joint_name(m, k) for k in coupled)
        else:
            held = None
        out.append({"name": _joint_name(m, j), "type": JOINT_TYPES[int(m.jnt_type[j])], "held_by": held})
    return out


def _servo_kind(m: mujoco.MjModel, a: int) -> str:
    kind = actuator_kind(m, a)
    return kind if kind == "motor" else f"{kind} servo"


def _joint_name(m: mujoco.MjModel, j: int) -> str:
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
