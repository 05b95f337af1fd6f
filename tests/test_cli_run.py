"""The CLI end to end: `robotctl run` and `robotctl list` through Typer's runner."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.cli import app

runner = CliRunner()


def test_run_end_to_end(short_compare: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(short_compare), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "asinh" in result.output and "L2: L2 index (eq. 19), deg" in result.output
    assert f"run folder: {out}" in result.output.replace("\n", "")
    assert len(pd.read_csv(out / "metrics.csv")) == 3


def test_bad_spec_exits_2_with_the_field_named_and_no_traceback(short_compare: Path, tmp_path: Path) -> None:
    data = yaml.safe_load(short_compare.read_text())
    data["controllers"][0]["gains"]["kp"] = [1.0, 2.0]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    result = runner.invoke(app, ["run", str(bad), "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert "controllers[0].gains.kp: expected 3 values" in result.output.replace("\n", "")
    assert "Traceback" not in result.output
    assert not (tmp_path / "x").exists()  # nothing ran, nothing was written


def test_missing_spec_file_exits_2(tmp_path: Path) -> None:
    result = runner.invoke(app, ["run", str(tmp_path / "nope.yaml")])
    assert result.exit_code == 2 and "no such spec file" in result.output


def test_list_names_the_registry() -> None:
    result = runner.invoke(app, ["list"])
    assert result.exit_code == 0
    for name in ("reyes_3dof", "amiri_5dof", "pd", "atanh", "asinh", "pid", "setpoint", "random_setpoints"):
        assert name in result.output


@pytest.mark.processes
def test_ctrl_c_on_a_real_run_writes_the_finished_part_and_exits_130(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys

    from .conftest import CONFIGS

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "robotctl", "run", str(CONFIGS / "random_setpoints.yaml"), "--out", str(out)]
    # A process started in the background inherits SIGINT as ignored; give the child the default.
    restore_sigint = lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)  # noqa: E731
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=restore_sigint)
    assert proc.stderr is not None
    assert proc.stderr.readline().startswith("check:")
    # the first progress line (stderr is a pipe: plain lines) comes after the first chunk of ticks of
    # pd, the first of three controllers of 100 s each: the run is inside its loop
    assert proc.stderr.readline().startswith("pd: 400/40000")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)  # a bound on a hang, not a wait: the event is its exit
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert "interrupted at t =" in err
    metrics = pd.read_csv(out / "metrics.csv")
    assert (metrics["status"] == "interrupted").any()
    assert len(pd.read_parquet(out / "timeseries.parquet")) > 0


def test_list_robot_prints_joints_limits_sites_and_keyframes() -> None:
    arm = str(Path(__file__).resolve().parents[1] / "mjcf" / "servo_arm_6dof" / "scene.xml")
    table = runner.invoke(app, ["list", "--robot", arm])
    assert table.exit_code == 0, table.output
    assert "joint2 (position)" in table.output and "[-0.5, 2.6]" in table.output and "80 (forcerange)" in table.output
    assert "end effector: site attachment_site (default; no end_effector site)" in table.output
    assert "keyframe home: joint1 0, joint2 0.8" in table.output
    assert "robot: {actuators: torque}" in table.output
    data = json.loads(runner.invoke(app, ["list", "--robot", arm, "--json"]).output)
    assert [j["name"] for j in data["joints"]] == [f"joint{i}" for i in range(1, 7)]
    assert data["keyframes"]["home"]["joint3"] == -1.6 and data["end_effector"]["name"] == "attachment_site"
    names = runner.invoke(app, ["list", "--robot", "amiri_5dof", "-q"]).output.splitlines()
    assert "site\tend_effector" in names and "keyframe\thome" in names and names[0] == "joint\tjoint1"
    missing = runner.invoke(app, ["list", "--robot", "nope.xml"])
    assert missing.exit_code == 2 and "--robot: robot 'nope.xml': no MJCF file" in missing.output


def test_ik_site_names_a_site_and_an_unknown_one_lists_them() -> None:
    ok = runner.invoke(app, ["ik", "--site", "end_effector", "--target", "0.2", "0.1", "0.3", "-m", "dls", "-q"])
    assert ok.exit_code == 0, ok.output
    bad = runner.invoke(app, ["ik", "--site", "tool", "--target", "0.2", "0.1", "0.3"])
    assert bad.exit_code == 2
    assert "--site: robot 'amiri_5dof' has no site named 'tool'; its sites: end_effector" in bad.output


@pytest.mark.parametrize("quiet", [False, True], ids=["loud", "quiet"])
def test_a_run_checks_its_experiment_once_before_it_runs_and_reports_that_check(
    short_compare: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, quiet: bool
) -> None:
    """The line printed before the run and the report's section are one check, made before the engine starts
    (the check's modelled run costs as much as a short run: made twice, every `robotctl run` paid it twice)."""
    import robotctl.analysis.check as check
    import robotctl.sim.engine as engine

    events: list[str] = []
    made, real_check, real_run = [], check.check_experiment, engine.Engine.run

    def counted_check(exp):  # noqa: ANN001, ANN202
        events.append("check")
        made.append(real_check(exp))
        return made[-1]

    def noted_run(self, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        events.append("run")
        return real_run(self, *args, **kwargs)

    monkeypatch.setattr(check, "check_experiment", counted_check)
    monkeypatch.setattr(engine.Engine, "run", noted_run)
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(short_compare), "--out", str(out), *(["-q"] if quiet else [])])
    assert result.exit_code == 0, result.output
    assert events == ["check", "run", "run", "run"]  # once, before the three controllers run
    line = made[0].summary_line().removeprefix("check: ").split("; `robotctl")[0]
    assert line in (out / "report.md").read_text()
    assert (line in result.stderr) is not quiet
