"""The test arms that look like published ones (mjcf/servo_arm_6dof, redundant_arm_7dof, gripper_arm_6dof): what
their READMEs say of them holds, and they step with random commands without a MuJoCo warning."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from .conftest import ROOT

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
