"""The engine's compiled tick (robotctl.sim.compiled): a run of pd, atanh, asinh or pid gives the Python route's
numbers to the bit, diverges and stops on Ctrl-C where the Python route does, and is the route such a run takes.

Where the extension was not built (no C compiler at install time) every run takes the Python route and these
tests are skipped, unless ``ROBOTCTL_REQUIRE_COMPILED_TICK=1`` (CI) makes a missing extension a failure.
"""

from __future__ import annotations

import copy
import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest

import robotctl
from robotctl.analysis.lyapunov import kinetic_energy
from robotctl.build import build
from robotctl.control.regulators import ASINH, Asinh
from robotctl.logs import Status
from robotctl.sensors import Encoders
from robotctl.sim import Engine, compiled
from robotctl.sim import engine as engine_module
from robotctl.spec import load_spec, spec_from_dict

from .conftest import arm_spec, short_spec_file
from .test_engine import assert_bit_identical, experiment

REQUIRED = os.environ.get("ROBOTCTL_REQUIRE_COMPILED_TICK") == "1"
pytestmark = pytest.mark.skipif(
    not compiled.available() and not REQUIRED, reason="robotctl.sim._tick was not built (no C compiler at install)"
)


def both_routes(monkeypatch, engine: Engine, controller, schedule):
    """The run on the compiled route (checked to be the one taken), then on the Python route."""
    monkeypatch.delenv(compiled.SWITCH, raising=False)
    assert engine_module._Run(engine, controller, schedule).compiled is not None
    fast = engine.run(controller, schedule)
    monkeypatch.setenv(compiled.SWITCH, "0")
    assert engine_module._Run(engine, controller, schedule).compiled is None
    return fast, engine.run(controller, schedule)


def test_the_extension_is_built_and_finds_mujoco() -> None:
    assert compiled.available()
    assert all(isinstance(a, int) and a > 0 for a in compiled.mujoco_functions())


@pytest.mark.parametrize("config", ["pd.yaml", "asinh.yaml", "atanh.yaml", "pid_arm5.yaml"])
@pytest.mark.parametrize("variant", ["as shipped", "exact sensors", "the other gravity option"])
def test_a_compiled_run_logs_the_python_routes_numbers(tmp_path: Path, monkeypatch, config: str, variant: str):
    exp = experiment(tmp_path, config, duration=1.2)  # three chunks of ticks
    controller = next(iter(exp.controllers.values()))
    if variant == "the other gravity option":
        controller = type(controller)(controller.gains, gravity_compensation=not controller.gravity_compensation)
    sensors = Encoders(None) if variant == "exact sensors" else None
    engine = Engine(exp.robot, control_dt=exp.control_dt, sensors=sensors)
    fast, python = both_routes(monkeypatch, engine, controller, exp.schedule)
    assert_bit_identical(fast.trajectory(0), python.trajectory(0))


def test_a_compiled_run_that_diverges_stops_at_the_python_routes_tick(tmp_path: Path, monkeypatch) -> None:
    exp = experiment(tmp_path, "pd.yaml", duration=0.5)
    law = next(iter(exp.controllers.values()))
    controller = type(law)({"kp": np.full(3, np.inf), "kv": law.gains["kv"]})  # inf x 0 at the goal: NaN
    engine = Engine(exp.robot, control_dt=exp.control_dt)
    fast, python = both_routes(monkeypatch, engine, controller, exp.schedule)
    assert fast.status[0] == Status.DIVERGED
    assert_bit_identical(fast.trajectory(0), python.trajectory(0))


@pytest.mark.parametrize("size", [1, 3])
def test_ctrl_c_in_a_compiled_run_keeps_the_ticks_before_it(tmp_path: Path, monkeypatch, size: int) -> None:
    """A KeyboardInterrupt raised in the law's shaping function at tick 700 (the second chunk): both routes keep
    ticks 0-699, mark the rollouts interrupted and log the same numbers."""
    calls = []

    def interrupting(x: np.ndarray, out: np.ndarray) -> np.ndarray:
        calls.append(None)
        if len(calls) == 701:
            raise KeyboardInterrupt
        return np.arcsinh(x, out)

    monkeypatch.setattr(Asinh, "shaping", dataclasses.replace(ASINH, into=interrupting))
    exp = experiment(tmp_path, "asinh.yaml", duration=2.0)
    controller = next(iter(exp.controllers.values()))
    engine = exp.engine(size)
    monkeypatch.delenv(compiled.SWITCH, raising=False)
    assert engine_module._Run(engine, controller, exp.schedule).compiled is not None
    fast = engine.run(controller, exp.schedule)
    calls.clear()
    monkeypatch.setenv(compiled.SWITCH, "0")
    python = engine.run(controller, exp.schedule)
    assert list(fast.status) == [Status.INTERRUPTED] * size and list(fast.rows) == [700] * size
    for i in range(size):
        assert_bit_identical(fast.trajectory(i), python.trajectory(i))


@pytest.mark.parametrize("config", ["pd.yaml", "asinh.yaml", "atanh.yaml"])
def test_a_compiled_run_logs_the_lyapunov_functions_kinetic_energy(tmp_path: Path, monkeypatch, config: str):
    """The kinetic energy MuJoCo computes in each tick's first physics step is, to the bit, what the Lyapunov
    function computes after the run from the logged state; the Python route logs none (and V is the same)."""
    spec_exp = experiment(tmp_path, config, duration=1.2)
    controller = next(iter(spec_exp.controllers.values()))
    engine = spec_exp.engine(kinetic_energy=True)
    fast, python = both_routes(monkeypatch, engine, controller, spec_exp.schedule)
    assert python.kinetic_energy is None
    after = kinetic_energy(spec_exp.plant, fast.q_true[:, 0], fast.qdot_true[:, 0])
    assert np.array_equal(fast.kinetic_energy[:, 0], after)
    assert_bit_identical(fast.trajectory(0), python.trajectory(0))


def test_a_whole_run_gives_the_same_lyapunov_function_on_either_route(tmp_path: Path, monkeypatch) -> None:
    spec = load_spec(short_spec_file(tmp_path, "compare_setpoint.yaml", duration=0.6))
    monkeypatch.delenv(compiled.SWITCH, raising=False)
    fast = robotctl.run(spec, write=False)
    monkeypatch.setenv(compiled.SWITCH, "0")
    python = robotctl.run(spec, write=False)
    for label, traj in fast.trajectories.items():
        assert np.array_equal(traj.lyapunov, python.trajectories[label].lyapunov), label


def test_an_arm_with_joints_it_does_not_control_logs_no_kinetic_energy(monkeypatch) -> None:
    """The gripper arm's fingers move too: its state's energy is not the controlled joints' alone, so the Lyapunov
    function computes theirs after the run, as before."""
    monkeypatch.delenv(compiled.SWITCH, raising=False)
    exp = build(spec_from_dict(arm_spec("gripper_arm_6dof", "pd", gains={"kp": 50.0, "kv": 5.0}, duration=0.3)))
    controller = next(iter(exp.controllers.values()))
    engine = exp.engine(kinetic_energy=True)
    assert exp.robot.model.nq > exp.robot.n_joints
    assert engine_module._Run(engine, controller, exp.schedule).compiled is not None
    assert engine.run(controller, exp.schedule).kinetic_energy is None


def batch_of(exp, size: int, *, seed: int = 1):
    """The experiment's law with gains of its own for each of ``size`` rollouts (as a tuning iteration has), and
    a model of its own for each (its last body's mass scaled, as a payload sweep has)."""
    law = next(iter(exp.controllers.values()))
    rng = np.random.default_rng(seed)
    gains = {k: v * rng.uniform(0.5, 1.5, (size, len(v))) for k, v in law.gains.items()}
    models = []
    for scale in rng.uniform(0.8, 1.3, size):
        m = copy.deepcopy(exp.robot.model)
        m.body_mass[-1] *= scale
        models.append(m)
    return law.with_gains(gains), models


@pytest.mark.parametrize("config", ["pd.yaml", "asinh.yaml", "atanh.yaml", "pid_arm5.yaml"])
@pytest.mark.parametrize("energy", [False, True], ids=["", "kinetic energy"])
def test_a_compiled_batch_logs_the_python_routes_numbers(tmp_path: Path, monkeypatch, config: str, energy: bool):
    """B rollouts, each with gains and a model of its own, stepped by the batch: the same numbers on both routes, the
    kinetic energy the batch computes as it steps included."""
    exp = experiment(tmp_path, config, duration=1.2)
    controller, models = batch_of(exp, 5)
    engine = Engine(exp.robot, control_dt=exp.control_dt, size=5, models=models, kinetic_energy=energy)
    fast, python = both_routes(monkeypatch, engine, controller, exp.schedule)
    assert (fast.kinetic_energy is not None) == energy
    if energy:
        assert np.array_equal(fast.kinetic_energy, python.kinetic_energy, equal_nan=True)
    for i in range(5):
        assert_bit_identical(fast.trajectory(i), python.trajectory(i))


def test_in_a_compiled_batch_a_diverging_rollout_stops_and_the_others_go_on(tmp_path: Path, monkeypatch) -> None:
    exp = experiment(tmp_path, "pd.yaml", duration=1.2)
    law = next(iter(exp.controllers.values()))
    kp = np.stack([law.gains["kp"], np.full(3, np.inf), law.gains["kp"]])
    controller = law.with_gains({"kp": kp, "kv": np.stack([law.gains["kv"]] * 3)})
    fast, python = both_routes(monkeypatch, exp.engine(3), controller, exp.schedule)
    assert list(fast.status) == [Status.OK, Status.DIVERGED, Status.OK]
    for i in range(3):
        assert_bit_identical(fast.trajectory(i), python.trajectory(i))


def test_a_batch_on_several_threads_keeps_the_python_route(tmp_path: Path, monkeypatch) -> None:
    """The compiled tick steps a batch through its own step on the calling thread's schedule; with threads the
    Python route runs it, as before."""
    monkeypatch.delenv(compiled.SWITCH, raising=False)
    exp = experiment(tmp_path, "asinh.yaml", duration=0.1)
    controller = next(iter(exp.controllers.values()))
    assert engine_module._Run(exp.engine(4), controller, exp.schedule).compiled is not None
    assert engine_module._Run(exp.engine(4, threads=2), controller, exp.schedule).compiled is None
