"""The cartesian task: a path converted to a joint reference by IK at the control rate, with its rates from J."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from robotctl import rotations
from robotctl.build import build_schedule, load_robot
from robotctl.end_effector import FrameKinematics
from robotctl.errors import SpecError
from robotctl.ik.collision import Collisions
from robotctl.spec import spec_from_dict

from .conftest import ROOT

ARM6 = {"model": str(ROOT / "mjcf" / "servo_arm_6dof" / "scene.xml"), "actuators": "torque"}
DT = 0.0025


def spec(task: dict, robot: dict | str = ARM6):
    base = {"kind": "cartesian", "q0": "home", "timing": {"profile": "quintic", "duration": 1.0}}
    data = {"name": "path", "robot": robot, "task": {**base, **task}, "controllers": [{"kind": "pd", "gains": {}}]}
    data["controllers"][0]["gains"] = {"kp": 1, "kv": 1}
    return spec_from_dict(data)


def schedule_of(task: dict, robot: dict | str = ARM6):
    s = spec(task, robot)
    return build_schedule(s, load_robot(s)), load_robot(s)


CIRCLE = {"path": {"circle": {"centre": [0.45, 0.0, 0.3], "radius": 0.05}}}


def test_every_sample_is_reached_and_the_joint_reference_puts_the_end_effector_on_it() -> None:
    schedule, robot = schedule_of(CIRCLE)
    conversion, reference = schedule.conversion, schedule.cartesian_reference(DT)
    assert conversion.reached.all() and conversion.residual_m.max() < 1e-12  # polished to rounding
    q = conversion.motion.q
    positions, _ = FrameKinematics(robot).poses(q)
    np.testing.assert_allclose(positions, reference.position, atol=1e-12)
    np.testing.assert_array_equal(schedule.q0, q[0])  # the arm starts on the path, at rest
    assert np.abs(np.diff(q, axis=0)).max() < 0.01  # continuous: each solve starts from the last
    assert len(schedule.segments) == 1 and schedule.duration == pytest.approx(1.0)


def test_the_rates_are_the_jacobians_so_that_the_end_effector_moves_as_the_path() -> None:
    schedule, robot = schedule_of(CIRCLE)
    motion, reference = schedule.conversion.motion, schedule.cartesian_reference(DT)
    kinematics = FrameKinematics(robot)
    for k in range(1, len(motion.q) - 1, 37):
        kinematics.pose(motion.q[k])
        J = kinematics.jacobian()[:3].copy()
        np.testing.assert_allclose(J @ motion.qdot[k], reference.velocity[k, :3], atol=1e-9)
        drift = kinematics.jacobian_dot(motion.qdot[k])[:3] @ motion.qdot[k]
        np.testing.assert_allclose(J @ motion.qddot[k] + drift, reference.acceleration[k, :3], atol=1e-8)
    step = np.diff(motion.q, axis=0)  # the reference's own motion agrees: its steps are the rates' trapezoid
    assert np.abs(step - 0.5 * (motion.qdot[1:] + motion.qdot[:-1]) * DT).max() < 1e-3 * np.abs(step).max()


def test_a_held_orientation_is_the_one_at_q0_and_the_reference_keeps_it() -> None:
    line = {"path": {"line": {"start": [0.45, -0.05, 0.28], "end": [0.45, 0.05, 0.3]}}, "orientation": "held"}
    schedule, robot = schedule_of(line)
    kinematics = FrameKinematics(robot)
    start_quat = kinematics.pose(robot.keyframe("home"))[1]
    reference = schedule.cartesian_reference(DT)
    assert rotations.angle_between(reference.quat, start_quat).max() < 1e-12
    _, quats = kinematics.poses(schedule.conversion.motion.q)
    assert rotations.angle_between(quats, start_quat).max() < 1e-12
    assert schedule.conversion.residual_rad.max() < 1e-12


def test_a_waypoint_path_is_one_segment_per_leg_turning_through_its_orientations() -> None:
    quats = [[1, 0, 0, 0], [0.0, 0.0, 0.3], [0.0, 0.2, 0.3]]  # a quaternion, then roll-pitch-yaw angles
    points = [[0.45, 0.0, 0.28], [0.45, 0.05, 0.3], [0.42, 0.05, 0.33]]
    home_quat = FrameKinematics(load_robot(spec(CIRCLE))).pose(load_robot(spec(CIRCLE)).keyframe("home"))[1]
    quats[0] = home_quat.tolist()
    task = {"path": {"waypoints": {"points": points, "times": [0, 1.0, 2.5], "orientations": quats}}}
    task["timing"] = {"profile": "quintic"}
    schedule, robot = schedule_of(task)
    assert [(s.start, s.end) for s in schedule.segments] == [(0.0, 1.0), (1.0, 2.5)]
    assert schedule.conversion.reached.all()
    _, at = FrameKinematics(robot).poses(schedule.conversion.motion.q[[0, 400, 1000]])
    goals = np.array([quats[0], rotations_rpy(quats[1]), rotations_rpy(quats[2])])
    assert rotations.angle_between(at, goals).max() < 1e-10


def rotations_rpy(rpy: list[float]) -> np.ndarray:
    from robotctl.ik.path import quaternion

    return quaternion(rpy)


def test_repeat_goes_there_and_back_on_a_line_and_round_again_on_a_circle() -> None:
    line = {"path": {"line": {"start": [0.45, -0.05, 0.28], "end": [0.45, 0.05, 0.3]}}, "repeat": 3, "hold": 0.25}
    schedule, _ = schedule_of(line)
    assert [(s.start, s.end) for s in schedule.segments] == [(0.0, 1.25), (1.25, 2.5), (2.5, 3.75)]
    ref = schedule.cartesian_reference(DT)
    np.testing.assert_allclose(ref.position[[0, 500, 1000, 1500]], [[0.45, -0.05, 0.28], [0.45, 0.05, 0.3]] * 2)
    circle, _ = schedule_of({**CIRCLE, "repeat": 2})
    ref = circle.cartesian_reference(DT)
    np.testing.assert_allclose(ref.position[400], ref.position[0], atol=1e-15)  # back at the start, round again
    assert len(circle.segments) == 2 and circle.conversion.reached.all()


def test_the_joints_ik_holds_stay_where_they_are_held() -> None:
    amiri = {"path": {"circle": {"centre": [0.3, 0.0, 0.3], "radius": 0.05}}, "q0": [0, 0.8, -1.2, -0.5, 1.57]}
    schedule, robot = schedule_of(amiri, "amiri_5dof")
    motion = schedule.conversion.motion
    assert (motion.q[:, 4] == 1.57).all() and not motion.qdot[:, 4].any() and not motion.qddot[:, 4].any()
    assert schedule.conversion.reached.all()


def test_samples_out_of_reach_are_marked_and_the_reference_holds_the_closest_pose() -> None:
    task = {"path": {"line": {"start": [0.5, 0.0, 0.3], "end": [0.8, 0.0, 0.3]}}}  # reach 0.63 m from the shoulder
    schedule, robot = schedule_of(task)
    conversion = schedule.conversion
    missed = ~conversion.reached
    assert conversion.reached[0] and missed[-1]
    assert (conversion.residual_m[missed] > 1e-9).all()
    assert not conversion.motion.qdot[missed].any() and not conversion.motion.qddot[missed].any()
    beyond = np.linalg.norm(schedule.cartesian_reference(DT).position - [0.0, 0.0, 0.25], axis=1) - 0.63
    np.testing.assert_allclose(conversion.residual_m[missed], beyond[missed], atol=1e-3)  # the arm stretched out
    assert any("path samples not reached" in w for w in schedule.warnings)


def test_a_pose_in_collision_is_not_taken_the_reference_holds_the_last_free_one() -> None:
    task = {"path": {"line": {"start": [0.45, 0.0, 0.1], "end": [0.45, 0.0, -0.05]}}}  # into the floor
    schedule, robot = schedule_of(task)
    conversion = schedule.conversion
    assert not conversion.reached[-1] and conversion.reached[0]
    collisions = Collisions(robot, np.arange(robot.n_joints), {})
    assert all(collisions.depth(q) == 0.0 for q in conversion.motion.q[::20])


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"path": {"line": {"start": [1.5, 0, 0.3], "end": [1.6, 0, 0.3]}}}, "task.path: the path's start"),
        ({**CIRCLE, "hold": 0.001}, "task.hold: 0.001 s is not a whole number of control periods"),
        (
            {
                "path": {"waypoints": {"points": [[0.45, 0, 0.28], [0.45, 0.05, 0.3]], "times": [0, 0.3333]}},
                "timing": {"profile": "quintic"},
            },
            "task.path.waypoints.times: 0.3333 s",
        ),  # fmt: skip
        (
            {**CIRCLE, "timing": {"profile": "trapezoidal", "duration": 1.0, "accel": 0.1}},
            "task.timing: a trapezoidal profile cannot cover",
        ),
        ({**CIRCLE, "timing": {"speed": 0.1, "duration": 1.0}}, "give exactly one of speed"),
        ({"path": {}}, "give exactly one of line, circle, waypoints"),
        ({"path": {"line": {"start": [0, 0, 0], "end": [0, 0, 0]}}}, "a line needs two"),
        ({**CIRCLE, "q0": "crouch"}, "task.q0"),
    ],
)
def test_bad_cartesian_tasks_name_the_field(change: dict, message: str) -> None:
    with pytest.raises(SpecError, match=message.replace("(", r"\(").replace(")", r"\)")):
        task = copy.deepcopy(change)
        schedule_of(task)
