"""examples/: a controller written outside robotctl runs, tunes, checks and sweeps from a folder of its own.

Each example law and its spec are copied to a temporary folder outside the repository (nothing of
robotctl is edited) and driven through the CLI: ``robotctl run``, ``robotctl tune`` (a small swarm,
two worker processes), ``robotctl check`` and ``robotctl sweep`` (two worker processes): the joint-space
saturated PD (``my_controller``) and the task-space Cartesian impedance law (``cartesian_impedance``).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.cli import app

from .conftest import ROOT

runner = CliRunner()


def copied_outside(tmp_path: Path, monkeypatch, example: str, shorten: Callable[[dict], None]) -> Path:
    """examples/<example>.{py,yaml} in a folder of their own (the task shortened), the working folder elsewhere."""
    folder = tmp_path / f"study_{example}"
    folder.mkdir()
    shutil.copy(ROOT / "examples" / f"{example}.py", folder)
    data = yaml.safe_load((ROOT / "examples" / f"{example}.yaml").read_text())
    shorten(data["task"])
    (folder / f"{example}.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert ROOT not in folder.resolve().parents
    return folder / f"{example}.yaml"


@pytest.fixture
def outside(tmp_path: Path, monkeypatch) -> Path:
    """examples/my_controller.{py,yaml} outside the repository, a 0.3 s task."""
    return copied_outside(tmp_path, monkeypatch, "my_controller", lambda task: task.update(duration=0.3))


def test_run_tune_check_and_sweep_a_controller_from_a_file_beside_the_spec(outside: Path, tmp_path: Path) -> None:
    ran = runner.invoke(app, ["run", str(outside), "--out", str(tmp_path / "run"), "--no-rerun", "--json"])
    assert ran.exit_code == 0, ran.output
    metrics = pd.read_csv(tmp_path / "run" / "metrics.csv").set_index("controller")
    assert list(metrics.index) == ["pd", "saturated_pd"] and (metrics["status"] == "ok").all()

    budget = ["--population", "4", "--iterations", "1", "--workers", "2", "--seed", "1"]
    tuned = runner.invoke(app, ["tune", str(outside), *budget, "--out", str(tmp_path / "tune"), "--json"])
    assert tuned.exit_code == 0, tuned.output
    summary = json.loads(tuned.stdout)
    assert summary["tuned"]["fitness"] <= summary["start"]["fitness"]
    assert set(summary["tuned"]["gains"]) == {"kp", "kv", "s"}  # every gain of the user's law was searched
    again = runner.invoke(app, ["run", str(tmp_path / "tune" / "tuned.yaml"), "--out", str(tmp_path / "r2"), "-q"])
    assert again.exit_code == 0, again.output  # the tuned spec names the law's file absolutely

    checked = runner.invoke(app, ["check", str(outside), "--json"])
    assert checked.exit_code == 0, checked.output
    conditions = [c for c in json.loads(checked.stdout)["conditions"] if c["controller"] == "saturated_pd"]
    assert {"loop_radius", "settles", "positive_gains", "derivative_sampling", "proportional_sampling"} <= {
        c["name"] for c in conditions
    }  # its own code linearised: the law declares nothing
    assert {p["controller"] for p in json.loads(checked.stdout)["predictions"]} == {"pd", "saturated_pd"}

    swept = runner.invoke(app, ["sweep", str(outside), "--out", str(tmp_path / "sweep"), "--workers", "2", "--json"])
    assert swept.exit_code == 0, swept.output
    assert not json.loads(swept.stdout)["interrupted"]
    rows = pd.read_csv(tmp_path / "sweep" / "rows.csv")
    mine = rows[rows["controller"] == "saturated_pd"]
    assert sorted(mine["robot.payload.mass"]) == [0.0, 0.2, 0.4] and (mine["status"] == "ok").all()


@pytest.fixture
def impedance_outside(tmp_path: Path, monkeypatch) -> Path:
    """examples/cartesian_impedance.{py,yaml} outside the repository, a 2 cm circle in 0.4 s."""

    def shorten(task: dict) -> None:
        task["path"]["circle"]["radius"] = 0.02
        task["timing"] = {"profile": "quintic", "duration": 0.4}

    return copied_outside(tmp_path, monkeypatch, "cartesian_impedance", shorten)


def test_a_task_space_law_from_a_file_runs_tunes_checks_and_sweeps(impedance_outside: Path, tmp_path: Path) -> None:
    ran = runner.invoke(app, ["run", str(impedance_outside), "--out", str(tmp_path / "run"), "--no-rerun", "--json"])
    assert ran.exit_code == 0, ran.output
    metrics = pd.read_csv(tmp_path / "run" / "metrics.csv").set_index("controller")
    assert list(metrics.index) == ["osc", "impedance"] and (metrics["status"] == "ok").all()
    error = metrics["rms_position_error_m"]
    assert error["osc"] < error["impedance"] < 0.01  # on the 2 cm circle; the law with a model of the arm closer

    budget = ["--population", "4", "--iterations", "1", "--workers", "2", "--seed", "1"]
    tuned = runner.invoke(app, ["tune", str(impedance_outside), *budget, "--out", str(tmp_path / "tune"), "--json"])
    assert tuned.exit_code == 0, tuned.output
    summary = json.loads(tuned.stdout)
    assert summary["tuned"]["fitness"] <= summary["start"]["fitness"]
    assert [d["joint"] for d in summary["summary"]["search_space"]] == ["all", "all"]  # k and d: one number each
    again = runner.invoke(app, ["run", str(tmp_path / "tune" / "tuned.yaml"), "--out", str(tmp_path / "r2"), "-q"])
    assert again.exit_code == 0, again.output

    checked = runner.invoke(app, ["check", str(impedance_outside), "--json"])
    assert checked.exit_code == 0, checked.output

    swept = runner.invoke(app, ["sweep", str(impedance_outside), "--out", str(tmp_path / "sweep"), "--workers", "2"])
    assert swept.exit_code == 0, swept.output
    rows = pd.read_csv(tmp_path / "sweep" / "rows.csv")
    mine = rows[rows["controller"] == "impedance"].sort_values("robot.payload.mass")
    assert list(mine["robot.payload.mass"]) == [0.0, 0.1, 0.2] and (mine["status"] == "ok").all()
    assert mine["rms_position_error_m"].is_monotonic_increasing  # a payload the compensation does not know sags it
