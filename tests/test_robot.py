"""Any MJCF arm: controlled joints from motor actuators, limits from ctrlrange / forcerange."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from robotctl.end_effector import EndEffectorChoice
from robotctl.errors import ModelError, UnknownNameError
from robotctl.robot import Robot

ARM = """
<mujoco>
  <worldbody>
    <body name="a"><joint name="j1" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
      <body name="b" pos="0.3 0 0"><joint name="j2" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.5"/>
        <site name="end_effector" pos="0.2 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>{actuators}</actuator>
</mujoco>
"""


def write(tmp_path: Path, actuators: str) -> Path:
    path = tmp_path / "arm.xml"
    path.write_text(ARM.format(actuators=actuators))
    return path


def test_a_user_model_is_read_from_its_motors(tmp_path: Path) -> None:
    path = write(tmp_path, '<motor joint="j2" ctrlrange="-3 3" gear="2"/><motor joint="j1" forcerange="-5 5"/>')
    robot = Robot.load(str(path))
    assert robot.joint_names == ("j2", "j1")  # actuator order
    np.testing.assert_array_equal(robot.torque_limits, [6.0, 5.0])
    assert robot.encoder_counts is None  # none in the MJCF: exact measurement
    assert robot.end_effector is not None


def test_a_model_without_actuators_on_its_joints_is_rejected(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="no torque actuators"):
        Robot.load(str(write(tmp_path, "")))


def test_a_model_with_servos_is_rejected_with_the_option_named(tmp_path: Path) -> None:
    path = write(tmp_path, '<position name="p1" joint="j1" kp="10" ctrlrange="-1 1"/><velocity name="v" joint="j2"/>')
    with pytest.raises(ModelError, match=r"servos \(position: p1; velocity: v\).*`actuators: torque`") as info:
        Robot.load(str(path))
    assert info.value.field == "robot.actuators"
    mixed = write(tmp_path, '<position joint="j1" kp="10" ctrlrange="-1 1"/><motor joint="j2" ctrlrange="-1 1"/>')
    assert Robot.load(str(mixed)).joint_names == ("j2",)  # with a motor, a servo stays: it holds a passive joint


SERVOS = (
    '<position name="p" joint="j1" kp="50" kv="3" ctrlrange="-1 1" forcerange="-7 7" gear="2"/>'
    '<velocity name="v" joint="j2" kv="4" forcerange="-3 3"/>'
    '<general name="g" joint="j2" gainprm="9" biastype="affine" biasprm="1 -5 -1" forcerange="-2 2"/>'
)


def test_servos_become_torque_motors_limited_by_their_forcerange_and_the_file_is_kept(tmp_path: Path) -> None:
    path = write(tmp_path, SERVOS[: SERVOS.index("<general")])
    before = path.read_bytes()
    robot = Robot.load(str(path), actuators="torque")
    assert path.read_bytes() == before  # the MJCF on disk is never edited
    assert robot.joint_names == ("j1", "j2")
    np.testing.assert_array_equal(robot.torque_limits, [14.0, 3.0])  # forcerange x gear, at the joint
    assert [(c.actuator, c.was, c.source) for c in robot.conversions] == [
        ("p", "position", "forcerange"),
        ("v", "velocity", "forcerange"),
    ]
    import mujoco

    d = mujoco.MjData(robot.model)
    d.qpos[:] = [0.4, -0.2]
    d.qvel[:] = [1.0, 2.0]
    d.ctrl[robot.actuator_ids] = [5.0, -100.0]
    mujoco.mj_forward(robot.model, d)
    np.testing.assert_array_equal(d.qfrc_actuator[robot.dof_adr], [5.0, -3.0])  # torque, no servo bias, clamped


def test_a_general_servo_is_converted_and_torque_limits_replace_the_forcerange(tmp_path: Path) -> None:
    path = write(tmp_path, SERVOS[: SERVOS.index("<velocity")] + SERVOS[SERVOS.index("<general") :])
    robot = Robot.load(str(path), actuators="torque", torque_limits=[4.0, 1.5])
    assert [c.was for c in robot.conversions] == ["position", "general"]
    np.testing.assert_array_equal(robot.torque_limits, [4.0, 1.5])
    assert robot.model.actuator_biastype[robot.actuator_ids].tolist() == [0, 0]


def test_a_servo_without_a_force_range_needs_torque_limits(tmp_path: Path) -> None:
    path = write(tmp_path, '<position name="p" joint="j1" kp="10"/><motor joint="j2" ctrlrange="-1 1"/>')
    with pytest.raises(ModelError, match="actuators p have no forcerange.*give robot.torque_limits") as info:
        Robot.load(str(path), actuators="torque")
    assert info.value.field == "robot.torque_limits"
    assert Robot.load(str(path), actuators="torque", torque_limits=[9.0, 1.0]).torque_limits.tolist() == [9.0, 1.0]
    with pytest.raises(ModelError, match=r"expected 2 values \(one per joint of arm: j1, j2\) or one for all, got 3"):
        Robot.load(str(path), actuators="torque", torque_limits=[1.0, 2.0, 3.0])


def test_the_end_effector_default_rule_and_a_named_site(tmp_path: Path) -> None:
    path = tmp_path / "arm.xml"
    motors = '<motor joint="j1" ctrlrange="-1 1"/><motor joint="j2" ctrlrange="-1 1"/>'
    path.write_text(ARM.format(actuators=motors).replace("end_effector", "attachment_site"))
    robot = Robot.load(str(path))
    assert robot.end_effector.name == "attachment_site"  # Menagerie's flange, when there is no end_effector
    assert robot.end_effector.rule == "default; no end_effector site"
    with pytest.raises(ModelError, match="has no site named 'tool'; its sites: attachment_site") as info:
        Robot.load(str(path), end_effector="tool")
    assert info.value.field == "robot.end_effector"
    path.write_text(ARM.format(actuators=motors).replace("end_effector", "tip"))
    ee = Robot.load(str(path)).end_effector  # no default site: the last body of the chain, at its origin
    assert (ee.kind, ee.name, ee.offset) == ("body", "b", (0.0, 0.0, 0.0)) and ee.rule.startswith("default: no")
    named = Robot.load(str(path), end_effector="tip").end_effector
    assert (named.kind, named.name, named.rule) == ("site", "tip", None)


HAND = ARM.replace(
    '<site name="end_effector" pos="0.2 0 0"/>',
    '<body name="hand" pos="0.2 0 0"><geom type="box" size="0.01 0.01 0.01" mass="0.1"/>'
    '<body name="camera"><joint name="lens" type="slide" axis="1 0 0"/><geom type="sphere" size="0.01" mass="0.01"/>'
    "</body></body>",
)
"""The arm with a hand fixed to its last link (no site at all), and a camera on a slide joint no motor drives."""


def test_a_body_end_effector_is_a_point_on_that_body_and_changes_no_simulated_number(tmp_path: Path) -> None:
    path = tmp_path / "hand.xml"
    path.write_text(HAND.format(actuators='<motor joint="j1" ctrlrange="-1 1"/><motor joint="j2" ctrlrange="-1 1"/>'))
    default = Robot.load(str(path)).end_effector
    assert (default.kind, default.name) == ("body", "hand")  # fixed to the last link; the camera moves: not it
    robot = Robot.load(str(path), end_effector=EndEffectorChoice(body="b", offset=(0.1, 0.0, 0.02)))
    assert robot.site_names == ()  # the site robotctl adds is its own
    m, d = robot.model, mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = [0.3, -0.7]
    mujoco.mj_kinematics(m, d)
    b = m.body("b").id
    np.testing.assert_allclose(
        d.site_xpos[robot.end_effector.site], d.xpos[b] + d.xmat[b].reshape(3, 3) @ [0.1, 0, 0.02]
    )
    plain = mujoco.MjModel.from_xml_path(str(path))  # the file as it is: the same arm, step for step
    runs = []
    for model in (plain, robot.model):
        data = mujoco.MjData(model)
        data.ctrl[:] = [0.5, -0.5]
        for _ in range(200):
            mujoco.mj_step(model, data)
        runs.append(data.qpos.copy())
    np.testing.assert_array_equal(runs[0], runs[1])
    with pytest.raises(ModelError, match="has no body named 'palm'; its bodies: a, b, hand, camera"):
        Robot.load(str(path), end_effector=EndEffectorChoice(body="palm"))


def test_keyframes_give_the_controlled_joints_positions() -> None:
    robot = Robot.load("amiri_5dof")
    assert robot.keyframe_names == ("home",)
    np.testing.assert_array_equal(robot.keyframe("home"), np.zeros(5))
    with pytest.raises(UnknownNameError, match="unknown keyframe of robot 'amiri_5dof' 'rest'; known: home"):
        robot.keyframe("rest")


def test_a_motor_without_limits_is_rejected(tmp_path: Path) -> None:
    path = write(tmp_path, '<motor name="m1" joint="j1"/>')
    with pytest.raises(ModelError, match="'m1' has no torque limit"):
        Robot.load(str(path))


def test_unknown_robot_name_lists_the_builtins() -> None:
    with pytest.raises(UnknownNameError, match="reyes_3dof") as info:
        Robot.load("no_such_arm")
    assert "amiri_5dof" in str(info.value)


def test_batched_gravity_equals_one_at_a_time() -> None:
    robot = Robot.load("amiri_5dof")
    q = np.random.default_rng(0).uniform(-1, 1, size=(5, robot.n_joints))
    batched = robot.gravity_torque(q)
    for row, g in zip(q, batched, strict=True):
        np.testing.assert_array_equal(robot.gravity_torque(row), g)


def _one_joint(tmp_path, actuator: str, joint_extra: str = "") -> Robot:
    xml = f"""<mujoco><option gravity="0 0 0"/><worldbody><body><joint name="j" axis="0 0 1" {joint_extra}/>
      <inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.01 0.01"/></body></worldbody>
      <actuator>{actuator}</actuator></mujoco>"""
    path = tmp_path / "one.xml"
    path.write_text(xml)
    return Robot.load(str(path))


def _applied(robot, command: float) -> float:
    """The joint torque MuJoCo applies for a commanded torque (Nm)."""
    import mujoco

    d = mujoco.MjData(robot.model)
    d.ctrl[robot.actuator_ids] = command
    mujoco.mj_forward(robot.model, d)
    return float(d.qfrc_actuator[robot.dof_adr[0]])


@pytest.mark.parametrize(
    ("actuator", "joint_extra", "limit"),
    [
        ('<motor joint="j" ctrlrange="-30 30"/>', "", 30.0),
        ('<motor joint="j" ctrlrange="-30 30" forcerange="-20 25"/>', "", 20.0),  # the tighter range wins
        ('<motor joint="j" ctrlrange="-10 10" gear="3"/>', "", 30.0),  # joint torque = gear x control
        ('<motor joint="j" forcerange="-5 5" gear="2"/>', "", 10.0),
        ('<motor joint="j" ctrlrange="-30 30"/>', 'actuatorfrcrange="-12 12"', 12.0),
    ],
)
def test_the_torque_limit_is_what_reaches_the_joint_and_mujoco_clamps_to_it(tmp_path, actuator, joint_extra, limit):
    robot = _one_joint(tmp_path, actuator, joint_extra)
    assert robot.torque_limits[0] == pytest.approx(limit)
    for command in (0.3 * limit, limit, 2.5 * limit, -4.0 * limit):
        assert _applied(robot, command) == min(max(command, -limit), limit)  # bit for bit
    robot.torque_limits = np.array([2.0 * limit])  # a new limit is the only one left
    assert _applied(robot, 3.0 * limit) == 2.0 * limit
