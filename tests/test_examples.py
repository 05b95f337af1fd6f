"""examples/, the starter study: a controller written outside robotctl runs, tunes, checks and sweeps from a
folder of its own.

The starter study that ``robotctl init`` writes (the saturated PD of ``examples/my_controller.py``) and the
task-space Cartesian impedance law (``examples/cartesian_impedance.py``, copied) sit in temporary folders
outside the repository (nothing of robotctl is edited), and the CLI drives them: ``robotctl run``,
``robotctl tune`` (a small swarm, two worker processes), ``robotctl check`` and ``robotctl sweep`` (two
worker processes).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.cli import app

from .conftest import ROOT

runner = CliRunner()


def elsewhere(tmp_path: Path, monkeypatch, spec: Path) -> Path:
    """``spec`` (in a folder of its own, outside the repository), the working folder elsewhere."""
    work = tmp_path / "elsewhere"
    work.mkdir()
    monkeypatch.chdir(work)
    assert ROOT not in spec.resolve().parents
    return spec


@pytest.fixture
def outside(tmp_path: Path, monkeypatch) -> Path:
    """The starter study (``robotctl init``: examples/my_controller.{py,yaml}) in a folder of its own (its task cut
    to 0.3 s), the working folder elsewhere."""
    folder = tmp_path / "my_study"
    assert runner.invoke(app, ["init", str(folder), "-q"]).exit_code == 0
    data = yaml.safe_load((folder / "my_controller.yaml").read_text())
    data["task"]["duration"] = 0.3
    (folder / "my_controller.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return elsewhere(tmp_path, monkeypatch, folder / "my_controller.yaml")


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

    folder = tmp_path / "study_cartesian_impedance"
    folder.mkdir()
    shutil.copy(ROOT / "examples" / "cartesian_impedance.py", folder)
    data = yaml.safe_load((ROOT / "examples" / "cartesian_impedance.yaml").read_text())
    data["task"]["path"]["circle"]["radius"] = 0.02
    data["task"]["timing"] = {"profile": "quintic", "duration": 0.4}
    (folder / "cartesian_impedance.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return elsewhere(tmp_path, monkeypatch, folder / "cartesian_impedance.yaml")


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


def test_init_writes_the_starter_study_and_refuses_to_overwrite_it(tmp_path: Path) -> None:
    folder = tmp_path / "study"
    first = runner.invoke(app, ["init", str(folder)])
    assert first.exit_code == 0, first.output
    for name in ("my_controller.yaml", "my_controller.py"):
        assert (folder / name).read_bytes() == (ROOT / "examples" / name).read_bytes()
        assert f"wrote {folder / name}" in first.output
    assert "robotctl run my_controller.yaml" in first.output
    (folder / "my_controller.py").write_text("# my edits\n")
    (folder / "notes.txt").write_text("mine")
    again = runner.invoke(app, ["init", str(folder)])
    assert again.exit_code == 2
    assert (
        again.output.strip() == f"error: init {folder / 'my_controller.yaml'}: the file exists; --force overwrites it"
    )
    assert (folder / "my_controller.py").read_text() == "# my edits\n"  # nothing was written
    forced = runner.invoke(app, ["init", str(folder), "--force", "-q"])
    assert forced.exit_code == 0 and forced.output.strip() == str(folder / "my_controller.yaml")
    assert (folder / "my_controller.py").read_bytes() == (ROOT / "examples" / "my_controller.py").read_bytes()
    assert (folder / "notes.txt").read_text() == "mine"  # other files are left alone


def test_the_starter_spec_runs_from_its_own_folder(tmp_path: Path, monkeypatch) -> None:
    folder = tmp_path / "study"
    runner.invoke(app, ["init", str(folder), "-q"])
    monkeypatch.chdir(folder)
    checked = runner.invoke(app, ["check", "my_controller.yaml", "-q"])
    assert checked.exit_code == 0 and checked.output.startswith("check: ")
