"""What robotctl sees in an MJCF model: controlled joints, their limits and actuators, sites and keyframes.

:func:`describe_model` is what ``robotctl list --robot PATH`` prints: a model is described as it
comes, servos included (as the joints ``robot.actuators: torque`` would control), so that a user
learns the names a spec needs (joints, ``end_effector`` site, keyframes for ``q0: home``) before
writing one.
"""

from __future__ import annotations

import math
from typing import Any

from robotctl.actuators import actuator_name
from robotctl.robot import Robot


def describe_model(model: str, *, site: str | None = None) -> dict[str, Any]:
    """A plain mapping of the model's facts (JSON-ready; angles in rad, torques in Nm, None = none).

    Keys: ``robot``, ``path``, ``joints`` (per controlled joint: name, actuator, its kind,
    ``lower`` / ``upper`` limits, ``torque_limit_nm`` and where it comes from), ``needs``
    (``actuators: torque`` when servos drive joints, and ``torque_limits`` when a servo has no force
    range, else None), ``end_effector`` (the site IK and the Cartesian metrics use), ``sites``
    and ``keyframes`` (name -> controlled joint -> position).
    """
    robot = Robot.load(model, actuators="kinematic", end_effector=site)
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
        "end_effector": None if robot.end_effector is None else robot.end_effector.name,
        "sites": list(robot.site_names),
        "keyframes": keyframes,
        "bodies": int(m.nbody),
        "geoms": int(m.ngeom),
    }
