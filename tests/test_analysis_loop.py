"""The sampled loop linearised (robotctl.analysis.loop, .law): against the engine, and the unit-inertia regions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robotctl.analysis.law import LawLineariser, OperatingPoint
from robotctl.analysis.prediction import LoopAnalysis, Pose
from robotctl.build import build
from robotctl.sim.engine import substeps_of
from robotctl.spec import load_spec, spec_from_dict
from robotctl.tasks import setpoint

from .conftest import CONFIGS

T = 0.0025
UNIT_JOINT = """<mujoco model="unit_joint">
  <option timestep="{step}" gravity="0 0 0"/>
  <worldbody>
    <body name="link">
      <joint name="hinge" axis="0 0 1" armature="1" damping="0"/>
      <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-12 1e-12 1e-12"/>
    </body>
  </worldbody>
  <actuator><motor name="motor" joint="hinge" ctrlrange="-1e9 1e9"/></actuator>
</mujoco>
"""


def unit_joint(tmp_path: Path, a: float, b: float, *, substeps: int = 5, q0: float = 1e-6, duration: float = 0.25):
    """A built experiment: one joint of unit inertia (armature 1), a = Kp T^2 / m, b = Kd T / m, exact encoders."""
    path = tmp_path / f"unit_{substeps}.xml"
    path.write_text(UNIT_JOINT.format(step=T / substeps))
    spec = {
        "name": "unit_joint",
        "robot": {"model": str(path)},
        "sim": {"physics_dt": T / substeps, "control_dt": T},
        "sensors": {"encoder_counts": "exact"},
        "task": {"kind": "setpoint", "q0": q0, "q_d": 0.0, "duration": duration},
        "controllers": [{"kind": "pd", "gains": {"kp": a / T**2, "kv": b / T}}],
    }
    return build(spec_from_dict(spec))


def loop_of(exp, label: str, q: np.ndarray):
    analysis = LoopAnalysis(exp.robot, exp.plant, control_dt=exp.control_dt, delay_ticks=exp.spec.sim.delay_ticks,
                            substeps=substeps_of(exp.control_dt, exp.robot.model.opt.timestep))  # fmt: skip
    zeros = np.zeros_like(q)
    return analysis.at(analysis.lineariser(exp.controllers[label]), Pose("here", 0.0, q, zeros, zeros))


def linear_run(loop, plant, dq: np.ndarray, ticks: int) -> np.ndarray:
    """The joints' deviations over ``ticks + 1`` ticks of the tick map from rest at ``dq`` (the first estimate 0)."""
    z = np.zeros(loop.matrix.shape[0])
    z[plant.position_rows] = dq
    z[plant.Phi.shape[0] : plant.Phi.shape[0] + dq.size] = dq
    out = []
    for _ in range(ticks + 1):
        out.append(loop.positions @ z)
        z = loop.matrix @ z
    return np.array(out)


@pytest.mark.parametrize(("a", "b"), [(0.5, 1.0), (0.9, 1.0), (0.3, 2.4)])
def test_the_tick_map_is_the_engines_loop_on_a_unit_inertia(tmp_path: Path, a: float, b: float) -> None:
    exp = unit_joint(tmp_path, a, b)
    _, plant, loop = loop_of(exp, "pd", np.zeros(1))
    traj = exp.engine().run(exp.controllers["pd"], exp.schedule).trajectory(0)
    predicted = linear_run(loop, plant, np.array([1e-6]), len(traj.time) - 1)[:, 0]
    np.testing.assert_allclose(traj.q_true[:, 0], predicted, rtol=1e-9, atol=1e-18)


def test_a_equal_2_b_equal_1_is_unstable_and_grows_as_predicted(tmp_path: Path) -> None:
    """Kp T^2 / m = 2, Kd T / m = 1: stable on paper for the true velocity's limit a < 2 b, not with the estimate."""
    exp = unit_joint(tmp_path, 2.0, 1.0, duration=0.2)
    _, _, loop = loop_of(exp, "pd", np.zeros(1))
    radius = loop.spectral_radius()
    assert radius == pytest.approx(1.2696, abs=1e-4)
    traj = exp.engine().run(exp.controllers["pd"], exp.schedule).trajectory(0)
    # the engine's state (q, qdot, previous q) projected on the growing mode's left eigenvector, before the
    # 1e9 Nm limit clips: its magnitude grows by the radius every tick
    values, vectors = np.linalg.eig(loop.matrix)
    left = np.linalg.inv(vectors)[int(np.argmax(np.abs(values)))]
    states = np.column_stack([traj.q_true[1:80, 0], traj.qdot_true[1:80, 0], traj.q_true[:79, 0]])
    amplitude = np.abs(states @ left)
    np.testing.assert_allclose(amplitude[1:] / amplitude[:-1], radius, rtol=1e-6)


def test_the_unit_inertia_regions_of_the_backward_difference(tmp_path: Path) -> None:
    """With many physics steps per tick the arm tends to the zero-order hold of a continuous inertia, where the
    backward-difference loop is stable iff b < 2 and a < 2 b (2 - b) / (2 + b); 5 steps stretch b beyond 2."""
    edge = 2 * 1.0 * (2 - 1.0) / (2 + 1.0)  # 2/3 at b = 1
    fine = {a: loop_of(unit_joint(tmp_path, a, 1.0, substeps=200), "pd", np.zeros(1))[2].spectral_radius()
            for a in (0.97 * edge, 1.03 * edge)}  # fmt: skip
    assert fine[0.97 * edge] < 1.0 < fine[1.03 * edge]
    assert loop_of(unit_joint(tmp_path, 0.05, 1.9, substeps=200), "pd", np.zeros(1))[2].spectral_radius() < 1.0
    assert loop_of(unit_joint(tmp_path, 0.05, 2.1, substeps=200), "pd", np.zeros(1))[2].spectral_radius() > 1.0
    assert loop_of(unit_joint(tmp_path, 0.05, 2.2, substeps=5), "pd", np.zeros(1))[2].spectral_radius() < 1.0


def test_the_tick_map_follows_a_coupled_arm_near_its_goal() -> None:
    """compare_setpoint's PD on reyes_3dof without dry friction, exact encoders: a small step off the goal."""
    data = load_spec(CONFIGS / "compare_setpoint.yaml").portable()
    data["robot"]["frictionloss"], data["sensors"]["encoder_counts"] = [0.0], "exact"
    exp = build(spec_from_dict(data))
    goal = exp.schedule.segments[0].q_d
    _, plant, loop = loop_of(exp, "pd", goal)
    dq = np.array([2e-5, -1e-5, 3e-5])
    traj = exp.engine().run(exp.controllers["pd"], setpoint(goal + dq, goal, 0.5)).trajectory(0)
    predicted = linear_run(loop, plant, dq, len(traj.time) - 1)
    np.testing.assert_allclose(traj.q_true - goal, predicted, atol=2e-4 * np.abs(dq).max())


def test_a_pid_loop_grows_as_the_tick_map_says() -> None:
    """pid_arm5's Table 6 PID (gravity compensated here, so that the goal is an equilibrium from the start):
    a 1e-9 rad step of joints 3 and 5 off the goal grows by their modes (the wrist's 4.78 per tick), as the
    map predicts, until the wrist's 2 Nm clip."""
    data = load_spec(CONFIGS / "pid_arm5.yaml").portable()
    data["controllers"][0]["gravity_compensation"] = True
    exp = build(spec_from_dict(data))
    goal = exp.schedule.segments[0].q_d
    _, plant, loop = loop_of(exp, "pid", goal)
    dq = np.array([0.0, 0.0, 1e-9, 0.0, 1e-9])
    traj = exp.engine().run(exp.controllers["pid"], setpoint(goal + dq, goal, 0.015)).trajectory(0)
    predicted = linear_run(loop, plant, dq, len(traj.time) - 1)
    assert loop.spectral_radius() == pytest.approx(4.7757, abs=1e-3)
    assert np.abs(predicted[-1]).max() > 100 * np.abs(dq).max()  # grown a hundredfold in 6 ticks
    np.testing.assert_allclose(traj.q_true - goal, predicted, rtol=1e-4, atol=1e-4 * np.abs(predicted).max())


def test_a_pid_law_is_realised_with_one_integrator_per_joint() -> None:
    exp = build(load_spec(CONFIGS / "pid_arm5.yaml"))
    pid = exp.controllers["pid"]
    zeros, goal = np.zeros(5), exp.schedule.segments[0].q_d
    law = LawLineariser(pid, exp.robot, control_dt=T).linearise(OperatingPoint(0.0, goal, zeros, zeros, goal, zeros))
    assert law.A.shape == (5, 5) and law.integrates
    np.testing.assert_allclose(np.linalg.eigvals(law.A), np.ones(5), atol=1e-9)
    g = pid.gains
    np.testing.assert_allclose(law.stiffness, np.diag(g["kp"] + g["ki"] * T), rtol=1e-7)  # gravity not compensated
    np.testing.assert_allclose(law.damping, np.diag(g["kd"]), rtol=1e-7)
    # the realisation reproduces the law on any input sequence: tau_k = D u_k + C s_k, s_(k+1) = A s_k + B u_k
    rng = np.random.default_rng(0)
    u = 1e-4 * rng.standard_normal((8, 10))
    s, predicted = np.zeros(5), []
    for row in u:
        predicted.append(law.D @ row + law.C @ s)
        s = law.A @ s + law.B @ row
    integral, direct = np.zeros(5), []
    for row in u:
        integral += -row[:5] * T
        direct.append(-g["kp"] * row[:5] + g["ki"] * integral - g["kd"] * row[5:])
    np.testing.assert_allclose(np.array(predicted), np.array(direct), atol=1e-10)


def test_a_law_without_memory_has_no_state_and_its_own_jacobian() -> None:
    exp = build(load_spec(CONFIGS / "tracking_sine.yaml"))
    zeros = np.zeros(3)
    q = np.array([0.3, 0.9, 0.4])
    for label in ("asinh", "computed_torque"):
        law = LawLineariser(exp.controllers[label], exp.robot, control_dt=T).linearise(
            OperatingPoint(0.0, q + 0.1, zeros, zeros, q, zeros)
        )
        assert law.A.size == 0 and not law.integrates
    asinh = exp.controllers["asinh"].gains
    law = LawLineariser(exp.controllers["asinh"], exp.robot, control_dt=T).linearise(
        OperatingPoint(0.0, q + 0.1, zeros, zeros, q, zeros)
    )
    h = 1e-6
    dg = np.stack([(exp.robot.gravity_torque(q + h * e) - exp.robot.gravity_torque(q - h * e)) / (2 * h)
                   for e in np.eye(3)], axis=1)  # fmt: skip
    # tau = Kp asinh(q_ref - q) - Kv asinh(qdot) + g(q): -d tau / dq = Kp / sqrt(1 + e^2) - dg/dq
    np.testing.assert_allclose(law.stiffness, np.diag(asinh["kp"] / np.sqrt(1 + 0.1**2)) - dg, atol=1e-6)
    np.testing.assert_allclose(law.damping, np.diag(asinh["kv"]), rtol=1e-7)
