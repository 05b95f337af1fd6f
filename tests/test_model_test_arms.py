"""The test arms that look like published ones (mjcf/servo_arm_6dof, redundant_arm_7dof, gripper_arm_6dof): what
their READMEs say of them holds, and they step with random commands without a MuJoCo warning."""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from .conftest import ROOT, arm_spec

ARMS = {
    name: ROOT / "mjcf" / name / "scene.xml" for name in ("servo_arm_6dof", "redundant_arm_7dof", "gripper_arm_6dof")
}


def at_home(name: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    m = mujoco.MjModel.from_xml_path(str(ARMS[name]))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    return m, d


@pytest.mark.parametrize("name", sorted(ARMS))
def test_the_arm_steps_with_random_commands_without_warnings_and_home_touches_nothing(name: str) -> None:
    m, d = at_home(name)
    assert d.ncon == 0
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    for _ in range(2000):
        d.ctrl[:] = lo + (hi - lo) * rng.random(m.nu)
        mujoco.mj_step(m, d)
    assert np.isfinite(d.qpos).all()
    assert all(w.number == 0 for w in d.warning)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_every_torque_limit_holds_the_arm_against_gravity_anywhere(name: str) -> None:
    m, d = at_home(name)
    limits = np.array([m.actuator_forcerange[a, 1] if m.actuator_forcelimited[a] else m.actuator_ctrlrange[a, 1]
                       for a in range(m.nu)])  # fmt: skip
    dofs = m.jnt_dofadr[m.actuator_trnid[:, 0]]
    lo = np.where(m.jnt_limited, m.jnt_range[:, 0], -math.pi)
    hi = np.where(m.jnt_limited, m.jnt_range[:, 1], math.pi)
    rng = np.random.default_rng(1)
    worst = np.zeros(m.nv)
    for _ in range(500):
        d.qpos[:] = lo + (hi - lo) * rng.random(m.nq)
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        worst = np.maximum(worst, np.abs(d.qfrc_bias))
    assert np.all(worst[dofs] < limits / 2)


def test_the_redundant_arm_has_no_site_general_affine_servos_friction_and_the_implicit_integrator() -> None:
    m, d = at_home("redundant_arm_7dof")
    assert m.nsite == 0 and m.nu == m.njnt == 7
    assert np.all(m.actuator_biastype == mujoco.mjtBias.mjBIAS_AFFINE)
    assert np.all(m.actuator_biasprm[:, 1] == -m.actuator_gainprm[:, 0])  # tau = kp (ctrl - q) - kv qdot
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICIT
    assert np.all(m.dof_frictionloss > 0) and np.all(m.dof_armature > 0)
    np.testing.assert_allclose(d.xpos[m.body("hand").id], [0.416, 0, 0.294], atol=1e-3)


def test_the_gripper_arm_reads_degrees_has_continuous_joints_and_coupled_fingers() -> None:
    m, d = at_home("gripper_arm_6dof")
    np.testing.assert_allclose(m.jnt_range[m.joint("joint2").id], np.radians([-180, 30]))
    assert [bool(m.jnt_limited[m.joint(f"joint{i}").id]) for i in range(1, 7)] == [0, 1, 1, 0, 1, 0]
    assert d.qpos[m.joint("joint2").id] == -1.2  # the keyframe is in radians
    assert [m.site(i).name for i in range(m.nsite)] == ["tcp"]
    d.ctrl[m.actuator("gripper").id] = 0.035
    for _ in range(4000):
        mujoco.mj_step(m, d)
    left, right = (d.qpos[m.jnt_qposadr[m.joint(f).id]] for f in ("finger_left", "finger_right"))
    assert left == pytest.approx(0.035, abs=2e-3) and right == pytest.approx(left, abs=1e-3)


TEST_ARMS = ("servo_arm_6dof", "redundant_arm_7dof", "gripper_arm_6dof")
"""Every test arm, by its built-in name."""


@pytest.mark.parametrize("name", TEST_ARMS)
def test_list_robot_names_the_joints_the_end_effector_and_what_holds_the_rest(name: str) -> None:
    from typer.testing import CliRunner

    from robotctl.cli import app

    result = CliRunner().invoke(app, ["list", "--robot", name, "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.output)
    ee = info["end_effector"]
    expected = {"servo_arm_6dof": ("site", "attachment_site"), "redundant_arm_7dof": ("body", "hand"),
                "gripper_arm_6dof": ("body", "gripper")}[name]  # fmt: skip
    assert (ee["kind"], ee["name"]) == expected and ee["rule"].startswith("default")
    other = {j["name"]: j["held_by"] for j in info["other_joints"]}
    if name == "gripper_arm_6dof":  # the fingers: one held by its servo, the other by the equality
        assert other == {"finger_left": "gripper (position servo)", "finger_right": "an equality with finger_left"}
    else:
        assert other == {}


def assert_settles_or_the_design_says_why(name: str, kind: str, *, duration: float) -> None:
    """The run with designed gains settles with no clipping after 100 ms, as the check predicts; a joint left
    outside the band is one the design named (its dry friction against what the torque limits allow), and the
    check said it would not settle."""
    import robotctl
    from robotctl.analysis.check import check_experiment
    from robotctl.analysis.prediction import CAN_SETTLE, WILL_NOT_SETTLE
    from robotctl.spec import spec_from_dict

    result = robotctl.run(spec_from_dict(arm_spec(name, kind, duration=duration)), write=False)
    traj = next(iter(result.trajectories.values()))
    late = traj.time > 0.1
    names = result.experiment.robot.joint_names
    clips = (traj.tau_cmd[late] != traj.tau_applied[late]).any(axis=0)
    clipped = [j for j, c in zip(names, clips, strict=True) if c]
    assert clipped == [], f"{kind} on {name} clips after 100 ms: {clipped}"
    verdict = result.metrics.iloc[0]["verdict"]
    predicted = check_experiment(result.experiment).predictions[kind]
    assert predicted.outcome == (CAN_SETTLE if verdict == "settled" else WILL_NOT_SETTLE), (verdict, predicted)
    if verdict == "settled":
        return
    design = result.experiment.designs[kind]
    band = math.radians(result.spec.metrics.settling_band_deg)
    outside = [j for j, e in zip(names, np.abs(traj.error[-1]), strict=True) if e > band]
    named = " ".join(design["notes"])
    assert outside and all(f"{j}: dry friction" in named for j in outside), (verdict, outside, design["notes"])


@pytest.mark.parametrize("name", TEST_ARMS)
def test_check_designs_and_checks_each_test_arm_with_gains_auto(name: str, tmp_path) -> None:
    import yaml
    from typer.testing import CliRunner

    from robotctl.cli import app

    path = tmp_path / "auto.yaml"
    path.write_text(yaml.safe_dump(arm_spec(name, "pd", duration=1.0)))
    result = CliRunner().invoke(app, ["check", str(path), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["robot"] == name and report["conditions"]  # the designed gains, checked against this arm


@pytest.mark.parametrize("name", TEST_ARMS)
def test_a_pd_with_designed_gains_settles_on_every_test_arm(name: str) -> None:
    assert_settles_or_the_design_says_why(name, "pd", duration=1.5)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["pd", "asinh", "atanh", "pid", "pd_plus", "computed_torque"])
@pytest.mark.parametrize("name", TEST_ARMS)
def test_every_law_with_designed_gains_settles_or_the_design_says_why(name: str, kind: str) -> None:
    assert_settles_or_the_design_says_why(name, kind, duration=3.0)
