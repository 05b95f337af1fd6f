"""A user law's faults end its own run with one line and exit code 1; the other controllers still run.

The laws of tests/laws/faulty.py each break the contract one way, at t = 0.1 s (tick 40): they
run through `robotctl run`, `sweep` and `tune` as a user would run them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.build import build
from robotctl.cli import app
from robotctl.control import build_controller
from robotctl.logs import Status
from robotctl.robot import Robot
from robotctl.sensors import Encoders
from robotctl.sim import simulate
from robotctl.spec import spec_from_dict
from robotctl.tasks import setpoint

runner = CliRunner()
LAWS = Path(__file__).parent / "laws" / "faulty.py"
FAULT_TICK = 40  # FAULT_TIME 0.1 s at 2.5 ms


def spec_file(tmp_path: Path, law: str, *, first: bool = False, duration: float = 0.3, **changes: object) -> Path:
    """A short spec: the first paper's PD beside the faulty ``law`` (or the law alone, with ``first``)."""
    faulty = {"kind": f"{LAWS}:{law}", "label": "mine", "gains": {"kp": 1.0}}
    pd_law = {"kind": "pd", "gains": {"kp": [40.107, 50.0383, 5.093], "kv": [22.46, 31.5, 2.87]}}
    data = {
        "name": f"faulty_{law.lower()}",
        "robot": "reyes_3dof",
        "task": {"kind": "setpoint", "q0": 0, "q_d": "pi/8", "duration": duration},
        "controllers": [faulty] if first else [pd_law, faulty],
        "outputs": {"rerun": False, "figures": False, "report": False},
        **changes,
    }
    path = tmp_path / f"{law}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def no_traceback(result) -> None:  # noqa: ANN001 - click's Result
    assert "Traceback" not in result.output and result.exception is None or isinstance(result.exception, SystemExit)


SHAPE = "expected a float array of shape (1, 3) (rollouts x joints)"
FAULTS = {
    "Raises": "Raises.torque raised RuntimeError: the law's own bug (line 31 of faulty.py)",
    "WrongShape": "WrongShape.torque returned an array of shape (7,); " + SHAPE,
    "Broadcastable": "Broadcastable.torque returned an array of shape (3,); " + SHAPE,
    "ReturnsNone": "ReturnsNone.torque returned None; " + SHAPE,
    "ReturnsList": "ReturnsList.torque returned a list; " + SHAPE,
    "WrongDtype": "WrongDtype.torque returned an array of dtype complex128; " + SHAPE,
    "ReturnsInf": "ReturnsInf.torque returned a non-finite torque (inf)",
    "ReturnsNan": "ReturnsNan.torque returned a non-finite torque (nan)",
}


@pytest.mark.parametrize("law", sorted(FAULTS))
def test_a_faulty_law_fails_its_run_in_one_line_and_the_other_controller_still_runs(tmp_path: Path, law: str) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(spec_file(tmp_path, law)), "-o", str(out), "-q"])
    no_traceback(result)
    assert result.exit_code == 1, result.output
    line = f"mine: failed at tick {FAULT_TICK} (t = 0.1000 s): {LAWS}: {FAULTS[law]}"
    assert line in result.stderr.splitlines(), result.stderr
    metrics = pd.read_csv(out / "metrics.csv").set_index("controller")
    assert metrics.loc["pd", "status"] == "ok" and metrics.loc["mine", "status"] == "failed"
    assert metrics.loc["mine", "verdict"] == "failed"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == {"pd": "ok", "mine": "failed"}
    series = pd.read_parquet(out / "timeseries.parquet")
    assert (series["controller"] == "mine").sum() == FAULT_TICK  # the ticks before the fault are kept


def test_a_law_whose_reset_raises_fails_before_its_first_tick(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(spec_file(tmp_path, "ResetRaises")), "-o", str(out), "-q"])
    no_traceback(result)
    assert result.exit_code == 1
    assert (
        f"mine: failed at tick 0 (t = 0.0000 s): {LAWS}: ResetRaises.reset raised ValueError: cannot size the buffers"
        in result.stderr
    )
    assert pd.read_csv(out / "metrics.csv").set_index("controller").loc["pd", "status"] == "ok"


def test_a_law_whose_constructor_raises_is_bad_input_named_in_one_line(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(spec_file(tmp_path, "InitRaises")), "-o", str(out)])
    no_traceback(result)
    assert result.exit_code == 2
    assert result.stderr.count("\n") == 1
    assert "controllers[1].kind:" in result.stderr and "InitRaises(...) raised TypeError" in result.stderr
    assert not out.exists()


def test_whole_number_torques_are_real_numbers_and_run(tmp_path: Path) -> None:
    result = runner.invoke(app, ["run", str(spec_file(tmp_path, "IntegerTorque")), "-o", str(tmp_path / "r"), "-q"])
    assert result.exit_code == 0, result.output


def test_a_faulty_law_without_out_keeps_its_run_folder_with_what_finished(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["run", str(spec_file(tmp_path, "WrongShape", first=True)), "-q"])
    assert result.exit_code == 1
    (folder,) = (tmp_path / "experiments" / "faulty_wrongshape").iterdir()
    assert {"metrics.csv", "summary.json", "spec.yaml", "timeseries.parquet"} <= {p.name for p in folder.iterdir()}


def test_a_built_in_laws_infinite_torque_is_a_divergence_named_as_such() -> None:
    robot = Robot.load("reyes_3dof")
    law = build_controller("pd", {"kp": np.full(3, 1e308), "kv": np.zeros(3)}, gravity_compensation=False)
    traj = simulate(robot, law, setpoint(np.zeros(3), np.full(3, 2.0), 0.1), control_dt=0.0025, encoders=Encoders(None))
    assert traj.status == Status.DIVERGED
    assert traj.message == "diverged at t = 0.0000 s (non-finite torque: inf)"


def test_every_run_diverged_exits_1_and_one_of_two_exits_0(tmp_path: Path) -> None:
    huge = {"kind": "pd", "label": "huge", "gains": {"kp": 1e308, "kv": 0.0}, "gravity_compensation": False}
    fine = {"kind": "pd", "label": "fine", "gains": {"kp": 40.0, "kv": 20.0}}
    base = {
        "name": "diverging",
        "robot": "reyes_3dof",
        "task": {"kind": "setpoint", "q0": 0, "q_d": 2.0, "duration": 0.1},
        "outputs": {"rerun": False, "figures": False, "report": False, "timeseries": False},
    }
    for controllers, code in (([huge], 1), ([huge, fine], 0)):
        path = tmp_path / f"d{code}.yaml"
        path.write_text(yaml.safe_dump({**base, "controllers": controllers}))
        result = runner.invoke(app, ["run", str(path), "-o", str(tmp_path / f"out{code}"), "-q"])
        assert result.exit_code == code, result.output
        assert "huge: diverged at t = 0.0000 s (non-finite torque: inf)" in result.stderr


def test_a_sweep_of_a_faulty_law_runs_every_sample_says_why_and_exits_1(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    sweep = {"vary": {"robot.payload.mass": {"values": [0.0, 0.1]}}, "record": False}
    path = spec_file(tmp_path, "Raises", sweep=sweep)
    result = runner.invoke(app, ["sweep", str(path), "-o", str(out), "--workers", "1", "-q"])
    no_traceback(result)
    assert result.exit_code == 1, result.output
    assert "mine: failed in 2 of 2 samples; sample 0: failed at tick 40" in result.stderr
    rows = pd.read_csv(out / "rows.csv")
    assert set(rows["status"]) == {"ok", "failed"} and (out / "summary.csv").is_file()
    assert rows.loc[rows["status"] == "failed", "message"].str.contains("Raises.torque raised RuntimeError").all()


def test_a_tuning_of_a_faulty_law_stops_in_one_line_exits_1_and_leaves_no_folder(tmp_path: Path) -> None:
    out = tmp_path / "tune"
    path = spec_file(tmp_path, "Raises", first=True, tune={"bounds": {"kp": [0.5, 2.0]}})
    args = ["tune", str(path), "-o", str(out), "--iterations", "1", "--population", "2", "--workers", "1"]
    result = runner.invoke(app, args)
    no_traceback(result)
    assert result.exit_code == 1, result.output
    assert result.stderr.startswith("error: controller mine: failed at tick 40") and result.stderr.count("\n") == 1
    assert not out.exists()


def test_a_faulty_law_in_a_batch_fails_every_rollout_of_the_batch_at_its_tick() -> None:
    spec = spec_from_dict(
        {
            "name": "batch",
            "robot": "reyes_3dof",
            "task": {"kind": "setpoint", "q0": 0, "q_d": 0.3, "duration": 0.2},
            "controllers": [{"kind": f"{LAWS}:WrongShape", "gains": {"kp": 1.0}}],
        }
    )
    exp = build(spec)
    rollouts = exp.engine(3).run(next(iter(exp.controllers.values())), exp.schedule)
    assert list(rollouts.status) == [Status.FAILED] * 3 and list(rollouts.rows) == [FAULT_TICK] * 3
    assert "expected a float array of shape (3, 3)" in rollouts.messages[0]


ALWAYS_RAISES = """
from robotctl.control import Controller


class Broken(Controller):
    gain_names = ("kp",)

    def torque(self, ctx):
        raise ZeroDivisionError("the law's own bug")
"""


def test_check_of_a_law_that_raises_is_one_line_naming_it_and_exit_code_1(tmp_path: Path) -> None:
    (tmp_path / "broken.py").write_text(ALWAYS_RAISES)
    data = yaml.safe_load(spec_file(tmp_path, "Raises").read_text())
    data["controllers"][1]["kind"] = "broken.py:Broken"
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    result = runner.invoke(app, ["check", str(path)])
    no_traceback(result)
    assert result.exit_code == 1, result.output
    assert result.stderr.count("\n") == 1, result.stderr
    assert "controller mine:" in result.stderr and f"{tmp_path / 'broken.py'}: Broken raised ZeroDivisionError" in (
        result.stderr
    )
    assert "(line 9 of broken.py) where the check evaluated it" in result.stderr


def test_a_law_that_raises_where_the_check_evaluates_it_stops_a_quiet_run_with_a_report_before_it_starts(
    tmp_path: Path,
) -> None:
    """The run's report needs the check, made before the run: so a quiet run stops there too, in one line, as a loud
    one does, and leaves no run folder."""
    (tmp_path / "broken.py").write_text(ALWAYS_RAISES)
    data = yaml.safe_load(spec_file(tmp_path, "Raises").read_text())
    data["controllers"][1]["kind"] = "broken.py:Broken"
    data["outputs"]["report"] = True
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(path), "-o", str(out), "-q"])
    no_traceback(result)
    assert result.exit_code == 1, result.output
    assert result.stderr.count("\n") == 1, result.stderr
    assert "(line 9 of broken.py) where the check evaluated it" in result.stderr
    assert not out.exists()
