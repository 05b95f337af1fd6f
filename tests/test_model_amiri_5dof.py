"""The amiri_5dof MJCF model against the second paper (Soleimani Amiri & Ramli, Sensors 2021).

Real MuJoCo, no mocks. Numbers come from the paper's Table 1 (links), eq. 21-24 (joint limits), eq. 25 (joint 5
fixed at 1.57 rad during IK) and Table 5 (target coordinates); see mjcf/amiri_5dof/README.md.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.optimize import least_squares

from .conftest import TABLE5

MODEL_DIR = Path(__file__).resolve().parents[1] / "mjcf" / "amiri_5dof"
SCENE = MODEL_DIR / "scene.xml"
ROBOT = MODEL_DIR / "robot.xml"

JOINTS = ("joint1", "joint2", "joint3", "joint4", "joint5")
BODIES = ("link1", "link2", "link3", "link4", "link5")
# Table 1 of the paper
LENGTHS = np.array([0.30, 0.19, 0.14, 0.15, 0.04])
MASSES = np.array([0.748, 0.802, 0.792, 0.691, 0.2562])
INERTIAS = np.array([0.0013, 0.0043, 0.0023, 0.0015, 0.00012])
FRICTION = np.array([0.72, 0.83, 0.95, 1.88, 0.83])
# eq. 21-24 of the paper; joint 5 is not given there (README step 6)
RANGES = np.array([[-3.02, 2.89], [-0.13, 2.16], [-2.22, 2.05], [-2.03, 1.87]])
THETA5 = 1.57  # eq. 25
WARNINGS = [w for w in mujoco.mjtWarning.__members__.values() if w.name != "mjNWARNING"]


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(SCENE))


def _random_poses(model: mujoco.MjModel, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(model.jnt_range[:, 0], model.jnt_range[:, 1], size=(n, model.nq))


def _gravity_torque(model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> np.ndarray:
    data.qpos[:] = q
    data.qvel[:] = 0.0
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    tau = np.zeros(model.nv)
    mujoco.mj_rne(model, data, 0, tau)
    return tau


@pytest.mark.parametrize("path", [ROBOT, SCENE], ids=["robot", "scene"])
def test_compiles_and_steps_with_random_torques(path: Path) -> None:
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    assert model.opt.timestep == 0.0005
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    np.testing.assert_allclose(model.opt.gravity, [0.0, 0.0, -9.81])
    rng = np.random.default_rng(12345)
    lo, hi = model.actuator_ctrlrange.T
    for _ in range(2000):  # 1 s; random torques may drive the arm into itself or the floor: contacts, no warning
        data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
    assert data.time == pytest.approx(1.0)
    for w in WARNINGS:
        assert data.warning[int(w)].number == 0, f"MuJoCo warning {w.name}"
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert np.all(np.isfinite(data.qacc))


def test_the_arm_collides_with_itself_and_the_floor_but_not_at_home() -> None:
    model = mujoco.MjModel.from_xml_path(str(SCENE))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0  # home: nothing touches (the column on its plate is an excluded pair)
    data.qpos[:] = [0.0, -0.13, -2.22, 0.0, 1.57]  # the elbow folded as far as it goes: the wrist meets the column
    mujoco.mj_forward(model, data)
    pairs = {tuple(sorted(model.geom(int(g)).name for g in c.geom)) for c in data.contact if c.dist < 0}
    assert any("link1_column" in p or "link1_motor" in p for p in pairs), pairs
    data.qpos[:] = [0.0, -0.13, -1.44, 0.0, 1.57]  # the forearm pointing straight down: the tip below the floor
    mujoco.mj_forward(model, data)
    floor = {tuple(sorted(model.geom(int(g)).name for g in c.geom)) for c in data.contact if c.dist < 0}
    assert any("floor" in p for p in floor), floor


def test_joints_and_actuators(model: mujoco.MjModel) -> None:
    assert model.nq == model.nv == model.nu == 5
    for i, name in enumerate(JOINTS):
        jid = model.joint(name).id
        assert jid == i
        assert model.jnt_type[jid] == mujoco.mjtJoint.mjJNT_HINGE
        assert model.jnt_limited[jid]
        act = model.actuator(name)
        assert act.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT
        assert act.trnid[0] == jid
        assert act.gear[0] == 1.0
        assert model.actuator_ctrllimited[act.id]
        lo, hi = act.ctrlrange
        assert lo == -hi and hi > 0
    assert model.site("end_effector").bodyid[0] == model.body("link5").id


def test_masses_inertias_damping_ranges(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    data.qpos[:] = _random_poses(model, 1, seed=3)[0]
    mujoco.mj_kinematics(model, data)
    for i, body in enumerate(BODIES):
        b = model.body(body)
        assert b.mass[0] == pytest.approx(MASSES[i], abs=1e-12)
        # Table 1's I_i is the inertia about the axis of joint i through the link's centre of mass (README step 5)
        rot = data.ximat[b.id].reshape(3, 3)
        inertia_world = rot @ np.diag(b.inertia) @ rot.T
        axis = data.xaxis[model.joint(JOINTS[i]).id]
        assert axis @ inertia_world @ axis == pytest.approx(INERTIAS[i], rel=1e-9)
    np.testing.assert_allclose(model.dof_damping, FRICTION, rtol=0, atol=1e-12)
    np.testing.assert_allclose(model.jnt_range[:4], RANGES, rtol=0, atol=1e-12)
    assert model.jnt_range[4, 0] <= THETA5 <= model.jnt_range[4, 1]


def test_link_lengths_com_and_axes(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    site = model.site("end_effector").id
    for q in _random_poses(model, 5, seed=4):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        ends = np.vstack([data.xanchor, data.site_xpos[site]])  # joint 1..5 anchors, then the tip
        np.testing.assert_allclose(np.linalg.norm(np.diff(ends, axis=0), axis=1), LENGTHS, atol=1e-12)
        for i, body in enumerate(BODIES):
            np.testing.assert_allclose(data.xipos[model.body(body).id], 0.5 * (ends[i] + ends[i + 1]), atol=1e-12)
        axes = data.xaxis
        np.testing.assert_allclose(axes[0], [0.0, 0.0, 1.0], atol=1e-12)  # base yaw
        for k in (1, 2, 3):  # pitch: horizontal and parallel
            assert abs(axes[k, 2]) < 1e-12
            np.testing.assert_allclose(axes[k], axes[1], atol=1e-12)
        link4 = (ends[4] - ends[3]) / LENGTHS[3]
        link5 = (ends[5] - ends[4]) / LENGTHS[4]
        np.testing.assert_allclose(axes[4], link4, atol=1e-12)  # wrist roll about the last link axis
        np.testing.assert_allclose(link5, link4, atol=1e-12)
    assert np.allclose(data.xanchor[0], 0.0)  # stands on the world origin
    assert model.body("link1").parentid[0] == model.body("base").id
    assert model.body("base").parentid[0] == 0 and model.nq == 5  # fixed base, no freejoint


def test_zero_configuration(model: mujoco.MjModel) -> None:
    """q = 0: arm straight out along world +x at shoulder height; positive joint 2 lifts it (README step 3)."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    assert np.all(model.key("home").qpos >= model.jnt_range[:, 0])
    assert np.all(model.key("home").qpos <= model.jnt_range[:, 1])
    mujoco.mj_kinematics(model, data)
    tip = data.site("end_effector").xpos.copy()
    np.testing.assert_allclose(tip, [LENGTHS[1:].sum(), 0.0, LENGTHS[0]], atol=1e-12)
    data.qpos[1] = 0.5
    mujoco.mj_kinematics(model, data)
    assert data.site("end_effector").xpos[2] > LENGTHS[0]


def test_torque_limits_hold_against_gravity(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    limit = model.actuator_ctrlrange[:, 1]
    worst = np.zeros(model.nv)
    for q in _random_poses(model, 200, seed=5):
        worst = np.maximum(worst, np.abs(_gravity_torque(model, data, q)))
    assert np.all(worst < limit)
    # the worst pose is the arm stretched out horizontally (q = 0): the limits keep a margin of at least 2
    g0 = np.abs(_gravity_torque(model, data, np.zeros(model.nq)))
    assert np.all(g0 >= worst - 1e-12)
    assert np.all(2.0 * g0 <= limit)


@pytest.mark.parametrize("name", sorted(TABLE5))
def test_table5_target_reachable(model: mujoco.MjModel, name: str) -> None:
    data = mujoco.MjData(model)
    site = model.site("end_effector").id
    target = np.array(TABLE5[name])
    lo, hi = model.jnt_range[:4, 0], model.jnt_range[:4, 1]
    jacp = np.zeros((3, model.nv))

    def fk(x: np.ndarray) -> None:
        data.qpos[:4] = x
        data.qpos[4] = THETA5
        mujoco.mj_kinematics(model, data)

    def residual(x: np.ndarray) -> np.ndarray:
        fk(x)
        return data.site_xpos[site] - target

    def jacobian(x: np.ndarray) -> np.ndarray:
        fk(x)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, None, site)
        return jacp[:, :4].copy()

    rng = np.random.default_rng(7)
    starts = [0.5 * (lo + hi), *rng.uniform(lo, hi, size=(7, 4))]
    best = np.inf
    for x0 in starts:
        sol = least_squares(residual, x0, jac=jacobian, bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15)
        assert np.all(sol.x >= lo) and np.all(sol.x <= hi)
        best = min(best, float(np.linalg.norm(residual(sol.x))))
        if best < 1e-9:
            break
    assert best < 1e-6, f"target {name} {target} not reached: residual {best:.3g} m"
