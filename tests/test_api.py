"""The Python API is the CLI's: each command and its call, with the same options left at their defaults, agree.

``robotctl.run``, ``check``, ``tune`` (one tuning and a study), ``sweep`` and ``solve_ik`` against
``robotctl run``, ``check``, ``tune``, ``sweep`` and ``ik --target``: the same numbers, to the bit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
from typer.testing import CliRunner

import robotctl
from robotctl.cli import app

from .conftest import CONFIGS, short_spec_file

runner = CliRunner()


def command(*args: str) -> str:
    result = runner.invoke(app, list(args))
    assert result.exit_code == 0, result.output
    return result.stdout


def test_run(tmp_path: Path) -> None:
    no_figures = {"timeseries": False, "figures": False, "report": False}
    spec = short_spec_file(tmp_path, "compare_setpoint.yaml", duration=0.3, outputs=no_figures)
    command("run", str(spec), "--out", str(tmp_path / "cli"), "--no-rerun", "-q")
    result = robotctl.run(spec, out=tmp_path / "api", rerun=False)
    assert (tmp_path / "cli" / "metrics.csv").read_bytes() == (tmp_path / "api" / "metrics.csv").read_bytes()
    assert not (tmp_path / "api" / "run.rrd").exists() and result.run_dir == tmp_path / "api"


def test_check() -> None:
    spec = CONFIGS / "compare_setpoint.yaml"
    assert json.loads(command("check", str(spec), "--json")) == json.loads(json.dumps(robotctl.check(spec).as_dict()))


def test_tune(tmp_path: Path) -> None:
    spec = short_spec_file(tmp_path, "asinh.yaml", duration=0.25)
    budget = ["--population", "3", "--iterations", "1"]
    cli = json.loads(command("tune", str(spec), *budget, "--out", str(tmp_path / "cli"), "--json"))
    api = robotctl.tune(spec, population=3, iterations=1, out=tmp_path / "api")
    assert isinstance(api, robotctl.tune.TuneResult)
    assert cli["tuned"] == json.loads(json.dumps(api.best)) and cli["start"] == json.loads(json.dumps(api.start))
    drop = ["wall_time_s", "run_dir"]
    study = ["-m", "pso,ga", "--repeats", "2"]
    command("tune", str(spec), *study, *budget, "--out", str(tmp_path / "cli-study"), "-q")
    result = robotctl.tune(spec, method="pso,ga", repeats=2, population=3, iterations=1, out=tmp_path / "api-study")
    cli_runs = pd.read_csv(tmp_path / "cli-study" / "runs.csv").drop(columns=drop)
    pd.testing.assert_frame_equal(cli_runs, pd.read_csv(tmp_path / "api-study" / "runs.csv").drop(columns=drop))
    assert list(result.runs["method"]) == ["pso", "ga", "pso", "ga"]


def test_sweep(tmp_path: Path) -> None:
    spec = short_spec_file(tmp_path, "asinh.yaml", duration=0.25)
    command("sweep", str(spec), "-V", "robot.payload.mass=[0, 0.2]", "--count", "1", "--out", str(tmp_path / "cli"),
            "-q")  # fmt: skip
    api = robotctl.sweep(spec, vary={"robot.payload.mass": [0, 0.2]}, count=1, out=tmp_path / "api")
    for name in ("rows.csv", "summary.csv"):
        assert (tmp_path / "cli" / name).read_bytes() == (tmp_path / "api" / name).read_bytes(), name
    assert api.summary is not None and len(api.rows) == 2


def test_solve_ik() -> None:
    """The CLI prefers the home keyframe's pose among the solutions: so does solve_ik, by default."""
    cli = json.loads(command("ik", "--target", "0.15", "0.10", "0.30", "--json"))
    api = robotctl.solve_ik("amiri_5dof", [0.15, 0.10, 0.30])
    assert list(cli["q"].values()) == api.q.tolist() and cli["verdict"] == api.verdict
    free = robotctl.solve_ik("amiri_5dof", [0.15, 0.10, 0.30], near=None)  # no preference: another pose
    assert not np.allclose(free.q, api.q)
    servo = json.loads(command("ik", "--robot", "servo_arm_6dof", "--target", "0.3", "0.1", "0.4", "--json"))
    servo_api = robotctl.solve_ik("servo_arm_6dof", [0.3, 0.1, 0.4])  # its servos count as joints, as in the CLI
    assert list(servo["q"].values()) == servo_api.q.tolist()


def test_check_and_run_design_gains_auto_as_the_commands_do(tmp_path: Path) -> None:
    import yaml

    from .conftest import arm_spec

    spec = tmp_path / "auto.yaml"
    spec.write_text(yaml.safe_dump(arm_spec("redundant_arm_7dof", duration=0.3)))
    assert json.loads(command("check", str(spec), "--json")) == json.loads(json.dumps(robotctl.check(spec).as_dict()))
    command("run", str(spec), "--out", str(tmp_path / "cli"), "-q")
    result = robotctl.run(spec, out=tmp_path / "api")
    assert (tmp_path / "cli" / "metrics.csv").read_bytes() == (tmp_path / "api" / "metrics.csv").read_bytes()
    assert (tmp_path / "cli" / "spec.yaml").read_text() == (tmp_path / "api" / "spec.yaml").read_text()
    assert result.experiment.designs["pd"]["gains"] == yaml.safe_load((tmp_path / "api" / "spec.yaml").read_text())[
        "controllers"][0]["gains"]  # fmt: skip


def test_solve_ik_at_a_body_end_effector() -> None:
    """The arm with no site, its end effector a body with an offset: --body and --offset, and body= and offset=."""
    target = ["0.4", "0.1", "0.5"]
    cli = json.loads(command("ik", "--robot", "redundant_arm_7dof", "--target", *target, "--body", "link7",
                             "--offset", "0", "0", "0.1", "--json"))  # fmt: skip
    api = robotctl.solve_ik("redundant_arm_7dof", [0.4, 0.1, 0.5], body="link7", offset=[0, 0, 0.1])
    assert list(cli["q"].values()) == api.q.tolist() and cli["verdict"] == api.verdict == "reached"
    assert api.end_effector.kind == "body" and api.end_effector.offset == (0.0, 0.0, 0.1)
