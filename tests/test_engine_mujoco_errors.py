"""A MuJoCo error in a run (``mujoco.FatalError``: here its memory arena running out when the arm meets a wall) stops
the rollout at that tick with MuJoCo's message, on every route of the engine, and keeps the ticks before it; the
other rollouts of a batch go on. Before the first tick, it is a one-line error. Never a traceback."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import robotctl
from robotctl.build import build
from robotctl.errors import RobotctlError
from robotctl.logs import Status
from robotctl.sim import compiled
from robotctl.sim import engine as engine_module
from robotctl.spec import spec_from_dict

from .conftest import ARM_XML, MOTORS
from .test_engine import assert_bit_identical

BOX = '<geom type="box" pos="0 0 -0.3" size="0.1 0.1 0.1"/>'
"""The test arm's last link as a box that collides."""


def arm_by_a_wall(tmp_path: Path, memory: str, *, wall_x: float = -0.3) -> Path:
    """The test arm (its last link a box) beside a wall it swings into, with MuJoCo's arena of ``memory``."""
    xml = ARM_XML.format(name="walled", passive="", actuators="\n    ".join(MOTORS.values()))
    xml = xml.replace('<geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.015" contype="0" conaffinity="0"/>', BOX)
    wall = f'<size memory="{memory}"/>\n  <worldbody>\n    <geom type="box" pos="{wall_x} 0 0.5" size="0.05 1 1"/>'
    path = tmp_path / f"walled_{memory}.xml"
    path.write_text(xml.replace("<worldbody>", wall, 1))
    return path


def spec(path: Path, kind: str = "asinh") -> dict:
    return {
        "name": "walled",
        "robot": {"model": str(path)},
        "task": {"kind": "setpoint", "q0": 0.1, "q_d": [0.0, 1.2, 0.0], "duration": 0.5},
        "controllers": [{"kind": kind, "gains": {"kp": [20.0, 30.0, 4.0], "kv": [3.0, 4.0, 0.5]}}],
        "outputs": {"rerun": False, "figures": False, "report": False},
    }


def assert_stopped_by_mujoco(message: str) -> None:
    assert "MuJoCo error: mj_stackAlloc: out of memory" in message
    assert 'increase <size memory="..."/>' in message and "\n" not in message


@pytest.mark.parametrize("kind", ["asinh", "pid"])
def test_a_mujoco_error_stops_a_run_at_its_tick_on_every_route(tmp_path: Path, monkeypatch, kind: str) -> None:
    """asinh takes the compiled route (where built), then the plain one; pid the plain one, then the general one."""
    gains = {"kp": [20.0, 30.0, 4.0], "ki": [1.0, 1.0, 1.0], "kd": [3.0, 4.0, 0.5]} if kind == "pid" else None
    data = spec(arm_by_a_wall(tmp_path, "1K"), kind)
    if gains:
        data["controllers"][0]["gains"] = gains
    exp = build(spec_from_dict(data))
    controller = next(iter(exp.controllers.values()))
    runs = [exp.engine().run(controller, exp.schedule)]
    monkeypatch.setenv(compiled.SWITCH, "0")
    runs.append(exp.engine().run(controller, exp.schedule))
    monkeypatch.setattr(engine_module._Run, "_plain_route", lambda self: False)
    runs.append(exp.engine().run(controller, exp.schedule))
    for run in runs:
        assert run.status[0] == Status.DIVERGED and 0 < run.rows[0] < 201
        assert_stopped_by_mujoco(run.messages[0])
        assert_bit_identical(run.trajectory(0), runs[0].trajectory(0))


def test_in_a_batch_only_the_rollouts_mujoco_stopped_stop(tmp_path: Path) -> None:
    """Rollouts 0 and 2 swing into the wall, 1 away from it: 0 and 2 diverge where a single run of theirs does, 1
    runs to the end with the numbers of its single run."""
    path = arm_by_a_wall(tmp_path, "1K")
    into = build(spec_from_dict(spec(path)))
    away = spec(path)
    away["task"]["q_d"] = [0.0, -0.3, 0.0]
    away = build(spec_from_dict(away))
    controller = next(iter(into.controllers.values()))
    schedules = [into.schedule, away.schedule, into.schedule]
    batch = into.engine(3).run(controller, schedules)
    assert list(batch.status) == [Status.DIVERGED, Status.OK, Status.DIVERGED]
    for i, exp in enumerate((into, away, into)):
        alone = exp.engine().run(controller, exp.schedule)
        assert batch.rows[i] == alone.rows[0] and batch.messages[i] == alone.messages[0]
        assert_bit_identical(batch.trajectory(i), alone.trajectory(0))
    assert_stopped_by_mujoco(batch.messages[0])


def test_a_model_mujoco_cannot_start_is_a_one_line_error(tmp_path: Path) -> None:
    """The wall touching the arm from the start: the first forward pass already runs out of memory."""
    exp = build(spec_from_dict(spec(arm_by_a_wall(tmp_path, "1K", wall_x=-0.12))))
    with pytest.raises(RobotctlError, match="MuJoCo cannot start the run: mj_stackAlloc: out of memory") as raised:
        exp.engine().run(next(iter(exp.controllers.values())), exp.schedule)
    assert "\n" not in str(raised.value)


def test_a_whole_run_of_such_an_arm_finishes_and_reports_the_divergence(tmp_path: Path) -> None:
    result = robotctl.run(spec_from_dict(spec(arm_by_a_wall(tmp_path, "1K"))), write=False)
    traj = next(iter(result.trajectories.values()))
    assert traj.status == Status.DIVERGED
    assert_stopped_by_mujoco(traj.message)
    assert np.isfinite(traj.q_true).all()
