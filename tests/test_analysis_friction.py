"""Dry friction against the law (robotctl.analysis.friction) and the modelled run (robotctl.analysis.response)."""

from __future__ import annotations

import numpy as np
import pytest

import robotctl
from robotctl.analysis.check import check, check_experiment
from robotctl.analysis.friction import creep_damping, rest_bands
from robotctl.analysis.law import LawLineariser, OperatingPoint
from robotctl.analysis.loop import ArmLinearisation
from robotctl.analysis.response import step_response
from robotctl.build import build
from robotctl.spec import load_spec, spec_from_dict

from .conftest import CONFIGS

T = 0.0025


def bands_of(exp, label: str):
    goal, zeros = exp.schedule.segments[0].q_d, np.zeros(exp.robot.n_joints)
    lineariser = LawLineariser(exp.controllers[label], exp.robot, control_dt=T)
    law = lineariser.linearise(OperatingPoint(0.0, goal, zeros, zeros, goal, zeros))
    arm = ArmLinearisation(exp.plant, substeps=5)
    return rest_bands(exp.controllers[label], law, robot=exp.robot, arm=arm, goal=goal, control_dt=T)


def test_a_compensated_regulator_rests_within_f_inverse_of_friction_over_kp() -> None:
    exp = build(load_spec(CONFIGS / "compare_setpoint.yaml"))
    friction = exp.robot.frictionloss
    for label, inverse in (("pd", lambda y: y), ("asinh", np.sinh), ("atanh", np.tanh)):
        kp = exp.controllers[label].gains["kp"]
        for band, edge in zip(bands_of(exp, label), inverse(friction / kp), strict=True):
            assert band.upper == pytest.approx(edge, rel=1e-9) and band.lower == pytest.approx(-edge, rel=1e-9)
            assert band.offset == pytest.approx(0.0, abs=1e-12) and band.holds_goal and not band.integrates


def test_without_compensation_the_band_is_shifted_by_gravity_and_an_integrator_closes_it() -> None:
    data = load_spec(CONFIGS / "compare_setpoint.yaml").portable()
    data["controllers"] = [
        {"kind": "pd", "gains": {"kp": [40.107, 50.0383, 5.093], "kv": [22.46, 31.5, 2.87]},
         "gravity_compensation": False},
        {"kind": "pid", "gains": {"kp": [40.0, 50.0, 5.0], "ki": [10.0, 10.0, 1.0], "kd": [20.0, 30.0, 2.0]}},
    ]  # fmt: skip
    exp = build(spec_from_dict(data))
    goal = exp.schedule.segments[0].q_d
    pd = bands_of(exp, "pd")
    shoulder = pd[1]
    # at the offset the spring holds the arm: Kp e = g(q_d - e), the shoulder alone
    q = goal.copy()
    q[1] -= shoulder.offset
    assert 50.0383 * shoulder.offset == pytest.approx(exp.robot.gravity_torque(q)[1], rel=1e-6)
    assert shoulder.offset > np.radians(5.0)  # ~8.7 Nm of gravity on a 50 Nm/rad spring
    assert all(b.integrates and b.worst == 0.0 for b in bands_of(exp, "pid"))


def test_a_goal_the_motor_cannot_hold_is_predicted_not_to_settle() -> None:
    data = load_spec(CONFIGS / "asinh.yaml").portable()
    data["robot"]["torque_limits"] = [60.0, 100.0, 0.5]  # the elbow needs 1.094 Nm at pi/4
    report = check_experiment(build(spec_from_dict(data)))
    p = report.predictions["asinh"]
    assert p.outcome == "will_not_settle"
    assert any("elbow needs 1.094 Nm to hold the goal, its limit is 0.5 Nm" in r for r in p.reasons)


def test_mujocos_soft_friction_creeps_like_a_damper() -> None:
    exp = build(load_spec(CONFIGS / "compare_setpoint.yaml"))
    arm = ArmLinearisation(exp.plant, substeps=5)
    c = creep_damping(arm, exp.schedule.segments[0].q_d)
    assert np.all(np.isfinite(c)) and np.all(c > 10.0)  # 20-400 Nm s/rad: a joint under half its friction creeps
    servo = build(spec_from_dict({
        "name": "servo",
        "robot": {"model": str(CONFIGS.parent / "mjcf/servo_arm_6dof/scene.xml"), "actuators": "torque"},
        "task": {"kind": "setpoint", "q0": "home", "q_d": "home", "duration": 1.0},
        "controllers": [{"kind": "pd", "gains": {"kp": 10.0, "kv": 1.0}}],
    }))  # fmt: skip
    assert np.all(np.isinf(creep_damping(ArmLinearisation(servo.plant, substeps=5), servo.schedule.q0)))


def test_the_modelled_run_agrees_with_the_engine_on_compare_setpoint() -> None:
    """Over the verdict's window the modelled run's largest error per joint is within 0.1 deg of the run's
    (PD's within 0.02 deg), and PD's elbow clips for the same first 20 ms."""
    report = check(CONFIGS / "compare_setpoint.yaml")
    r = robotctl.run(CONFIGS / "compare_setpoint.yaml", write=False)
    for label, p in report.predictions.items():
        model = np.degrees(p.segments[0].figures.max_error)
        run = r.metrics.loc[r.metrics["controller"] == label].filter(like="window_max_error_deg.").to_numpy(float)[0]
        np.testing.assert_allclose(model, run, atol=0.02 if label == "pd" else 0.1, err_msg=label)
    assert report.predictions["pd"].segments[0].clipping_ms().tolist() == [0.0, 0.0, 20.0]
    tau = r.trajectories["pd"].tau_cmd[:-1, 2]
    assert (np.flatnonzero(np.abs(tau) > 4.0)[-1] + 1) * T * 1e3 == pytest.approx(20.0)


def test_a_glide_is_the_tick_by_tick_model_where_nothing_changes() -> None:
    """On amiri_5dof (no dry friction) with exact encoders the model's glides (their motion's forces held, see
    robotctl.analysis.response) stay within 1e-5 rad of the model ticked one by one (2.9e-6 rad measured)."""
    import robotctl.analysis.response as response

    data = load_spec(CONFIGS / "ik_targets.yaml").portable()
    data["task"] = {"kind": "setpoint", "q0": 0, "q_d": [0.6, 0.9, -0.7, 0.5, 1.57], "duration": 2.0}
    data["controllers"] = data["controllers"][1:]  # the PD with gravity compensation
    exp = build(spec_from_dict(data))
    goal, zeros = exp.schedule.segments[0].q_d, np.zeros(5)
    lineariser = LawLineariser(exp.controllers["pd_gravity"], exp.robot, control_dt=T)
    law = lineariser.linearise(OperatingPoint(0.0, goal, zeros, zeros, goal, zeros))
    arm = ArmLinearisation(exp.plant, substeps=5)
    runs = []
    for quiet in (response.QUIET_TICKS, 10**9):
        response.QUIET_TICKS, saved = quiet, response.QUIET_TICKS
        try:
            runs.append(step_response(arm, lineariser, law, start=exp.schedule.q0, goal=goal, t0=0.0, ticks=800,
                                      delay_ticks=0))  # fmt: skip
        finally:
            response.QUIET_TICKS = saved
    np.testing.assert_allclose(runs[0].error, runs[1].error, atol=1e-5)
    assert np.abs(runs[0].error - runs[1].error).max() > 0.0  # it did glide
