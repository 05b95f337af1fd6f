"""Models robotctl cannot run as an arm are refused when the robot is loaded, by every command alike, in one line.

A floating base, a ball joint, a tendon actuator and an actuator that would never be commanded are each refused
by `run`, `check`, `tune`, `sweep` and `ik` with the same reason and exit code 2, leaving no folder; a free body
elsewhere in the scene and a servo holding a passive joint stay allowed.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.errors import ModelError
from robotctl.robot import Robot

from .conftest import ARM_XML, MOTORS
from .refusals import assert_refused

runner = CliRunner()

MOTOR_LINES = "\n    ".join(MOTORS[j] for j in ("j1", "j2", "j3"))
BOX = '<body name="box" pos="1 0 0.1"><freejoint name="box_free"/><geom type="box" size="0.05 0.05 0.05"/></body>'


def arm(tmp_path: Path, *, passive: str = "", actuators: str = MOTOR_LINES, before: str = "", after: str = "") -> Path:
    """The tests' 3-joint arm with ``passive`` before j3, extra ``actuators``, and MJCF ``before`` / ``after`` the
    arm's root body (a floating base wraps it: ``before`` opens a body, ``after`` closes it)."""
    xml = ARM_XML.format(name="arm", passive=passive, actuators=actuators)
    xml = xml.replace('<body name="l1"', f'{before}<body name="l1"', 1)
    xml = xml.replace("  </worldbody>", f"{after}\n  </worldbody>", 1)
    path = tmp_path / "arm.xml"
    path.write_text(xml)
    return path


INERTIA = '<inertial pos="0 0 0" mass="0.5" diaginertia="0.01 0.01 0.01"/>'
TENDON = '<tendon><fixed name="t2"><joint joint="j2" coef="1"/></fixed></tendon>\n  <actuator>'
REFUSED = {
    "floating base": (
        dict(before=f'<body name="base"><freejoint name="float"/>{INERTIA}', after="</body>"),
        "joint 'float' is a free joint (a floating base); robotctl runs fixed-base arms of hinge and slide joints",
    ),
    "ball wrist": (
        dict(passive=f'<body name="hand" pos="0 0 -0.3"><joint name="wrist" type="ball"/>{INERTIA}</body>'),
        "joint 'wrist' is a ball joint; robotctl runs fixed-base arms of hinge and slide joints",
    ),
    "tendon motor": (
        dict(actuators=MOTOR_LINES + '\n    <motor name="pull" tendon="t2" ctrlrange="-5 5"/>'),
        "actuator 'pull' has a tendon transmission; robotctl commands joint actuators only",
    ),
    "motor on a slide joint": (
        dict(
            passive='<joint name="extend" type="slide" axis="0 0 1" range="-0.1 0.1"/>',
            actuators=MOTOR_LINES + '\n    <motor name="push" joint="extend" ctrlrange="-5 5"/>',
        ),
        "actuator 'push' drives joint 'extend', which robotctl does not control (it drives hinge joints by torque "
        "motors): it would never be commanded (a servo that holds its joint stays)",
    ),
}


def model(tmp_path: Path, case: str) -> Path:
    path = arm(tmp_path, **REFUSED[case][0])
    if case == "tendon motor":
        path.write_text(path.read_text().replace("  <actuator>", TENDON, 1))
    return path


def spec(tmp_path: Path, model_path: Path) -> Path:
    data = {
        "name": "odd_arm",
        "robot": str(model_path),
        "task": {"kind": "setpoint", "q0": 0, "q_d": 0.2, "duration": 0.05},
        "controllers": [{"kind": "pd", "gains": {"kp": 20.0, "kv": 2.0}}],
        "outputs": {"rerun": False, "figures": False, "report": False},
        "tune": {"iterations": 1, "population": 2},
        "sweep": {"vary": {"seed": {"values": [0, 1]}}},
    }
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_a_model_robotctl_cannot_run_is_refused_at_load(tmp_path: Path, case: str) -> None:
    with pytest.raises(ModelError, match=REFUSED[case][1].split(";")[0].replace("(", r"\(").replace(")", r"\)")):
        Robot.load(str(model(tmp_path, case)))


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_every_command_refuses_it_alike_and_leaves_no_folder(tmp_path: Path, case: str) -> None:
    path = spec(tmp_path, model(tmp_path, case))
    for command in ("run", "check", "tune", "sweep"):
        out = tmp_path / f"out-{command}"
        result = runner.invoke(app, [command, str(path), *(["-o", str(out)] if command != "check" else [])])
        assert_refused(result, says=REFUSED[case][1], absent=[out])
    result = runner.invoke(app, ["ik", "--robot", str(model(tmp_path, case)), "--target", "0.1", "0", "0.5"])
    assert_refused(result, says=REFUSED[case][1])


def test_a_free_body_beside_the_arm_and_a_servo_holding_a_passive_joint_run(tmp_path: Path) -> None:
    held = MOTOR_LINES + '\n    <position name="hold" joint="slack" kp="20" ctrlrange="-1 1"/>'
    path = arm(tmp_path, passive='<joint name="slack" axis="1 0 0" damping="2"/>', actuators=held, after=BOX)
    robot = Robot.load(str(path))
    assert robot.joint_names == ("j1", "j2", "j3")
    result = runner.invoke(app, ["run", str(spec(tmp_path, path)), "-o", str(tmp_path / "run"), "-q"])
    assert result.exit_code == 0, result.output


def test_the_gripper_arms_held_servo_on_a_slide_joint_stays_allowed() -> None:
    from .conftest import ROOT

    robot = Robot.load(str(ROOT / "mjcf" / "gripper_arm_6dof" / "scene.xml"))
    assert robot.n_joints == 6 and "finger_left" not in robot.joint_names
