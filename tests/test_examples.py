"""examples/, the starter study: a controller written outside robotctl runs, tunes, checks and sweeps from a
folder of its own.

``robotctl init`` writes the example law and its spec into a temporary folder outside the
repository (nothing of robotctl is edited), and the CLI drives them: ``robotctl run``,
``robotctl tune`` (a small swarm, two worker processes), ``robotctl check`` and ``robotctl sweep``
(two worker processes).
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.cli import app

from .conftest import ROOT

runner = CliRunner()


@pytest.fixture
def outside(tmp_path: Path, monkeypatch) -> Path:
    """The starter study (``robotctl init``: examples/my_controller.{py,yaml}) in a folder of its own (its task cut
    to 0.3 s), the working folder elsewhere."""
    folder = tmp_path / "my_study"
    assert runner.invoke(app, ["init", str(folder), "-q"]).exit_code == 0
    data = yaml.safe_load((folder / "my_controller.yaml").read_text())
    data["task"]["duration"] = 0.3
    (folder / "my_controller.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert ROOT not in folder.resolve().parents
    return folder / "my_controller.yaml"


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
