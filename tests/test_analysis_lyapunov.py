"""Lyapunov functions along runs (robotctl.analysis.lyapunov) on a real MuJoCo arm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from robotctl.analysis.lyapunov import increases, kinetic_energy, lyapunov
from robotctl.build import build
from robotctl.control.regulators import ASINH, ATANH, IDENTITY
from robotctl.spec import spec_from_dict

from .conftest import write_arm


@pytest.mark.parametrize("shaping", [IDENTITY, ASINH, ATANH])
def test_the_spring_energy_is_the_integral_of_the_shaping_function(shaping) -> None:
    for e in (0.3, -0.7, 0.95, 1.4):
        by_quad = quad(lambda s: float(shaping.f(np.array(s))), 0.0, e, limit=200)[0]
        assert float(shaping.potential(np.array(e))) == pytest.approx(by_quad, rel=1e-7, abs=1e-12)


def test_the_asinh_spring_energy_is_the_first_papers_eq_8() -> None:
    e = np.array([0.2, -1.3])
    np.testing.assert_allclose(ASINH.potential(e), e * np.arcsinh(e) - np.sqrt(e**2 + 1) + 1, rtol=1e-15)


def continuous_limit(tmp_path: Path, kind: str, *, gains, limit: float, q_d=(1.5, 0.8, -0.9)):
    """The test arm without friction, 0.1 ms control on 0.1 ms physics, exact encoders."""
    data = {
        "name": "lyapunov",
        "robot": {"model": str(write_arm(tmp_path)), "damping": 0.0, "frictionloss": 0.0},
        "sim": {"physics_dt": 0.0001, "control_dt": 0.0001},
        "sensors": {"encoder_counts": "exact"},
        "task": {"kind": "setpoint", "q0": 0.0, "q_d": list(q_d), "duration": 1.0},
        "controllers": [{"kind": kind, "gains": {"kp": [gains[0]] * 3, "kv": [gains[1]] * 3}}],
    }
    exp = build(spec_from_dict(data))
    exp.robot.torque_limits = np.full(3, limit)
    c = exp.controllers[kind]
    traj = exp.engine().run(c, exp.schedule).trajectory(0)
    return exp, c, traj


@pytest.mark.parametrize("kind", ["pd", "asinh", "atanh"])
def test_v_never_rises_in_the_frictionless_unsaturated_continuous_limit(tmp_path: Path, kind: str) -> None:
    exp, c, traj = continuous_limit(tmp_path, kind, gains=(20.0, 3.0), limit=1e6, q_d=(0.5, 0.4, -0.3))
    v = lyapunov(traj, c, exp.robot)
    assert v.shape == traj.time.shape and v[-1] < 1e-3 * v[0]
    assert np.diff(v).max() <= 0.0  # strictly a Lyapunov function here
    assert increases(v, tolerance=1e-9) == (0.0, 0.0)


def test_saturation_shows_up_as_rises_of_v(tmp_path: Path) -> None:
    exp, c, traj = continuous_limit(tmp_path, "pd", gains=(200.0, 5.0), limit=3.0)
    assert (np.abs(traj.tau_cmd) > 3.0).mean() > 0.3
    fraction, largest = increases(lyapunov(traj, c, exp.robot), tolerance=1e-6)
    assert fraction > 0.1 and largest > 1e-3


def test_kinetic_energy_is_mujocos(tmp_path: Path) -> None:
    import mujoco

    exp, c, traj = continuous_limit(tmp_path, "pd", gains=(20.0, 3.0), limit=1e6)
    m, d = exp.robot.model, mujoco.MjData(exp.robot.model)
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    k = 1234
    d.qpos[:], d.qvel[:] = traj.q_true[k], traj.qdot_true[k]
    mujoco.mj_forward(m, d)
    assert kinetic_energy(exp.robot, traj.q_true[k : k + 1], traj.qdot_true[k : k + 1])[0] == pytest.approx(
        d.energy[1], rel=1e-12
    )


def test_a_batch_engine_logs_the_kinetic_energy_of_its_rollouts_to_the_bit(tmp_path: Path) -> None:
    import copy

    from robotctl.analysis.lyapunov import rollout_kinetic_energy
    from robotctl.sim import Engine

    exp, c, _ = continuous_limit(tmp_path, "asinh", gains=(20.0, 3.0), limit=2.0)
    models = []
    for scale in (1.0, 1.3, 0.7):  # each rollout on a model of its own, as a sweep's samples
        m = copy.deepcopy(exp.robot.model)
        m.body_mass[:] *= scale
        models.append(m)
    schedule = exp.schedule

    def run(kinetic_energy: bool):
        engine = Engine(exp.robot, control_dt=0.001, size=3, models=models, kinetic_energy=kinetic_energy)
        return engine.run(c, schedule)

    logged, plain = run(True), run(False)
    assert plain.kinetic_energy is None and logged.kinetic_energy.shape == logged.q_true.shape[:2]
    np.testing.assert_array_equal(logged.q_true, plain.q_true)  # the physics is the same to the bit
    np.testing.assert_array_equal(logged.tau_cmd, plain.tau_cmd)
    recomputed = rollout_kinetic_energy(exp.robot, plain.q_true, plain.qdot_true, models)
    np.testing.assert_array_equal(logged.kinetic_energy, recomputed)
    assert logged.kinetic_energy[-1].min() > 0.0  # the arms move
