"""The 6-DOF servo test arm (mjcf/servo_arm_6dof), a model as it comes: run, check, tune, ik and sweep, no edits.

It is laid out as a MuJoCo Menagerie arm is (position servos, ``attachment_site``, a ``home``
keyframe, capsules that collide), so these tests are what a new user with a Menagerie model
meets: only ``robot: {actuators: torque}`` in the spec, nothing in the file.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

import robotctl
from robotctl.cli import app
from robotctl.robot import Robot
from robotctl.sweep import sweep

from .conftest import ROOT

ARM = ROOT / "mjcf" / "servo_arm_6dof" / "scene.xml"
runner = CliRunner()

SPEC = {
    "name": "servo_arm_setpoint",
    "robot": {"model": str(ARM), "actuators": "torque"},
    "task": {"kind": "setpoint", "q0": "home", "q_d_offset": [0.3, -0.2, 0.3, 0.5, -0.3, 0.5], "duration": 0.5},
    "controllers": [
        {"kind": "asinh", "gains": {"kp": [40, 60, 30, 4, 4, 4], "kv": [10, 15, 8, 1, 1, 1]}},
        {"kind": "pd", "gains": {"kp": [200, 300, 150, 20, 20, 20], "kv": [20, 30, 15, 1, 1, 1]}},
    ],
    "outputs": {"rerun": False, "figures": False},
}


def spec_file(tmp_path: Path, **changes: object) -> Path:
    data = {**SPEC, **changes}
    path = tmp_path / "arm6.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_home_is_collision_free_and_the_wrist_is_spherical() -> None:
    robot = Robot.load(str(ARM), actuators="torque")
    m, d = robot.model, mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = robot.keyframe("home")
    mujoco.mj_forward(m, d)
    assert d.ncon == 0
    rng = np.random.default_rng(1)
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    for _ in range(20):  # joints 4, 5, 6: three axes through one point, whatever the pose
        d.qpos[robot.qpos_adr] = lo + (hi - lo) * rng.random(6)
        mujoco.mj_kinematics(m, d)
        centre = d.xanchor[robot.joint_ids[3]]
        for j in robot.joint_ids[3:]:
            off = centre - d.xanchor[j]
            assert np.linalg.norm(off - d.xaxis[j] * (off @ d.xaxis[j])) < 1e-12


def test_without_the_option_a_run_names_it(tmp_path: Path) -> None:
    path = spec_file(tmp_path, robot={"model": str(ARM)})
    result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    text = result.output.replace("\n", "")
    assert "robot.actuators:" in text and "set `actuators: torque` under `robot:`" in text
    assert "Traceback" not in result.output


def test_run_records_the_conversion_and_its_spec_yaml_repeats_it(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(spec_file(tmp_path)), "--out", str(out)])
    assert result.exit_code == 0, result.output
    metrics = pd.read_csv(out / "metrics.csv")
    assert set(metrics["verdict"]) <= {"settled", "not_settled"} and (metrics["status"] == "ok").all()
    summary = json.loads((out / "summary.json").read_text())
    assert (
        summary["model_edits"][0] == "joint1 (position servo on joint joint1) -> torque motor, limit 80 Nm (forcerange)"
    )
    resolved = yaml.safe_load((out / "spec.yaml").read_text())
    assert resolved["robot"]["actuators"] == "torque"
    assert resolved["robot"]["torque_limits"] == [80.0, 80.0, 40.0, 8.0, 8.0, 8.0]
    assert resolved["task"]["q0"] == "home"
    again = tmp_path / "again"
    assert runner.invoke(app, ["run", str(out / "spec.yaml"), "--out", str(again)]).exit_code == 0
    assert (again / "metrics.csv").read_bytes() == (out / "metrics.csv").read_bytes()
    # the set-point is home + offset, and the arm starts at home
    traj_q0 = pd.read_parquet(out / "timeseries.parquet").iloc[0]
    assert traj_q0["q_true.joint2"] == pytest.approx(0.8) and traj_q0["q_ref.joint2"] == pytest.approx(0.6)


def test_check_and_a_tiny_tune_run_on_it(tmp_path: Path) -> None:
    path = spec_file(tmp_path)
    checked = runner.invoke(app, ["check", str(path), "--json"])
    assert checked.exit_code == 0, checked.output
    report = json.loads(checked.output)
    assert report["arm"]["torque_limits"]["joint2"] == 80.0  # the converted servo's forcerange
    assert {c["name"] for c in report["conditions"]} >= {"loop_radius", "first_tick_torque", "holds_goal", "settles"}
    out = tmp_path / "tune"
    args = ["tune", str(path), "--method", "pso", "--population", "3", "--iterations", "1", "--workers", "1"]
    tuned = runner.invoke(app, [*args, "--out", str(out), "-q"])
    assert tuned.exit_code == 0, tuned.output
    assert yaml.safe_load((out / "tuned.yaml").read_text())["robot"]["actuators"] == "torque"


def test_ik_finds_the_attachment_site_by_default(tmp_path: Path) -> None:
    target = [0.35, 0.15, 0.30]
    result = runner.invoke(app, ["ik", "--robot", str(ARM), "--target", *map(str, target), "--method", "dls", "--json"])
    assert result.exit_code == 0, result.output
    answer = json.loads(result.output)
    assert answer["verdict"] == "reached"
    m = mujoco.MjModel.from_xml_path(str(ARM))
    d = mujoco.MjData(m)
    d.qpos[:] = list(answer["q"].values())
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(d.site("attachment_site").xpos, target, atol=1e-9)


def test_a_sweep_row_is_the_run_of_its_sample_alone(tmp_path: Path) -> None:
    path = spec_file(tmp_path, sweep={"vary": {"robot.payload.mass": {"values": [0.0, 0.5]}}, "record": False})
    result = sweep(path, out=tmp_path / "s", outputs=False, workers=1)
    assert len(result.rows) == 2 * 2
    for i in (0, 1):
        alone = robotctl.run(result.plan.sample_spec(i), write=False).metrics
        mine = result.rows[result.rows["sample"] == i][list(alone.columns)].reset_index(drop=True)
        pd.testing.assert_frame_equal(alone, mine, check_dtype=False, rtol=0, atol=0)
    heavy = result.rows[result.rows["sample"] == 1]["l2_deg"].to_numpy()
    assert not np.array_equal(heavy, result.rows[result.rows["sample"] == 0]["l2_deg"].to_numpy())


def test_torque_limits_replace_the_servos_forcerange_in_the_simulated_variant_too() -> None:
    """With a payload the plant is a variant of the arm, compiled again from its file: robot.torque_limits must
    win over the servos' forcerange there as in the nominal arm (the controller's limits are the plant's)."""
    from robotctl.build import build
    from robotctl.spec import spec_from_dict

    given = [50.0, 50.0, 30.0, 5.0, 5.0, 5.0]  # each below the servo's forcerange (80, 80, 40, 8, 8, 8)
    robot = {**SPEC["robot"], "torque_limits": given, "payload": {"mass": 0.2}}
    exp = build(spec_from_dict({**SPEC, "robot": robot}))
    assert exp.plant_model is not None  # the payload: a variant, compiled from the MJCF
    assert [c.source for c in exp.robot.conversions] == ["robot.torque_limits"] * 6
    assert [c.limit for c in exp.robot.conversions] == given
    np.testing.assert_array_equal(exp.robot.torque_limits, given)
    np.testing.assert_array_equal(exp.engine().torque_limits, [given])  # (B, n): the variant's own limits
