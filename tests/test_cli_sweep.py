"""``robotctl sweep``: --vary on the command line, errors before anything runs, Ctrl-C and --resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.sweep import store, sweep

from .conftest import short_spec_file

runner = CliRunner()

VARY = ["--vary", "robot.payload.mass=[0, 0.3]", "--vary", "sensors.noise_std=[0, 1e-4]"]
"""Two grid parameters; ``1e-4`` is text to YAML 1.1 and a number once validated."""


def test_vary_on_the_command_line_is_a_sweep_section(tmp_path: Path) -> None:
    spec = short_spec_file(tmp_path, "asinh.yaml", duration=0.25)
    out = tmp_path / "cli"
    result = runner.invoke(app, ["sweep", str(spec), *VARY, "--workers", "1", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["folder"] == str(out) and not data["interrupted"]
    assert [row["controller"] for row in data["summary"]] == ["asinh"] and data["summary"][0]["runs"] == 4
    assert {Path(f).name for f in data["files"]} >= {"rows.csv", "summary.csv", "report.md", "l2_box.png"}
    assert "robotctl sweep" in (out / "report.md").read_text()

    written = yaml.safe_load(spec.read_text())
    vary = {"robot.payload.mass": {"values": [0, 0.3]}, "sensors.noise_std": {"values": [0, 0.0001]}}
    written["sweep"] = {"vary": vary}
    (tmp_path / "with_section.yaml").write_text(yaml.safe_dump(written))
    library = sweep(tmp_path / "with_section.yaml", out=tmp_path / "lib", outputs=False, workers=1)
    pd.testing.assert_frame_equal(store.read_rows(out), library.rows)
    assert sorted(library.rows["sensors.noise_std"].unique()) == [0.0, 1e-4]


def test_an_interval_from_fewer_than_ten_samples_is_marked(tmp_path: Path) -> None:
    spec = short_spec_file(tmp_path, "asinh.yaml", duration=0.25)
    out = tmp_path / "few"
    result = runner.invoke(app, ["sweep", str(spec), *VARY, "--workers", "1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    said = " ".join(result.output.split())
    assert "]* " in said  # the L2 interval of 4 samples
    assert "warning: * an interval from fewer than 10 values: rough, it says little about the mean" in said
    report = (out / "report.md").read_text()
    assert "]\\*" in report and "\\* an interval from fewer than 10 values" in report


@pytest.mark.parametrize(
    ("vary", "message"),
    [
        ("robot.payload.mass", "--vary 'robot.payload.mass': expected KEY=VALUES"),
        ("robot.payload.mass={linspace: [0, 1]}", "--vary robot.payload.mass: linspace"),
        ("robot.payload.mass=abc", "--vary robot.payload.mass: expected a list of values or a mapping"),
        ("controllers.lqr.gains.kp=[1, 2]", "--vary controllers.lqr.gains.kp: no controller 'lqr'; the spec's: asinh"),
        ("robot.payload.mass=[0, -1]", "sample 1 (robot.payload.mass = -1): robot.payload.mass: expected a number"),
        ("robot.weight=[1]", "robot.weight: unknown key; known: model"),
    ],
)
def test_a_bad_vary_is_one_line_and_nothing_is_written(tmp_path: Path, vary: str, message: str) -> None:
    spec = short_spec_file(tmp_path, "asinh.yaml", duration=0.25)
    out = tmp_path / "never"
    result = runner.invoke(app, ["sweep", str(spec), "--vary", vary, "--out", str(out)])
    assert result.exit_code == 2
    assert result.output.startswith("error: ") and message in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not out.exists()


def test_a_spec_without_a_sweep_says_how_to_give_one(tmp_path: Path) -> None:
    result = runner.invoke(app, ["sweep", str(short_spec_file(tmp_path, "asinh.yaml"))])
    assert result.exit_code == 2 and "no sweep: section (or --vary KEY=VALUES" in result.output


def test_out_and_resume_are_one_or_the_other(tmp_path: Path) -> None:
    spec = short_spec_file(tmp_path, "asinh.yaml")
    result = runner.invoke(app, ["sweep", str(spec), *VARY, "--out", "a", "--resume", "b"])
    assert result.exit_code == 2 and "--out and --resume: give one" in result.output
    result = runner.invoke(app, ["sweep", str(spec), *VARY, "--resume", str(tmp_path)])
    assert result.exit_code == 2 and "not a sweep folder (no plan.json)" in result.output


GATE = """
import os, time
from pathlib import Path

from robotctl.control.regulators import Asinh
from robotctl.sweep import store


class GatedAsinh(Asinh):
    \"\"\"The asinh regulator; with GATE_DIR set, a unit that starts once another has finished says so
    (ready, beside GATE_DIR) and waits for Ctrl-C: the sweep cannot end before the test interrupts it.\"\"\"

    def reset(self, ctx):
        super().reset(ctx)
        folder = os.environ.get("GATE_DIR")
        if folder and store.done_units(Path(folder)):
            Path(folder).with_name("ready").touch()
            while True:
                time.sleep(0.01)
"""


@pytest.mark.processes
def test_ctrl_c_keeps_the_finished_batches_and_resume_runs_the_rest(tmp_path: Path) -> None:
    spec = short_spec_file(tmp_path, "asinh.yaml", duration=0.1)
    (tmp_path / "gate.py").write_text(GATE)
    data = yaml.safe_load(spec.read_text())
    data["controllers"][0]["kind"] = "gate.py:GatedAsinh"
    data["sweep"] = {"count": 80, "batch": 1, "record": False, "vary": {"robot.payload.mass": {"uniform": [0, 0.3]}}}
    spec.write_text(yaml.safe_dump(data))
    out = tmp_path / "cut"
    args = ["sweep", str(spec), "--out", str(out), "--workers", "2", "-q"]
    process = subprocess.Popen(
        [sys.executable, "-m", "robotctl", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "GATE_DIR": str(out)},
        start_new_session=True,  # its own process group, as a terminal's Ctrl-C reaches robotctl and its workers
    )
    deadline = time.monotonic() + 120  # a bound on a stuck test, not a wait: the event is the ready file
    ready = tmp_path / "ready"
    while not ready.exists() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.01)
    assert ready.exists(), process.communicate()
    os.killpg(process.pid, signal.SIGINT)
    stdout, stderr = process.communicate(timeout=300)  # a bound on a hang, not a wait: the event is its exit
    assert process.returncode == 130, stderr
    kept = store.done_units(out)
    assert 0 < len(kept) < 80
    assert "resume with" in stderr and f"--resume {out}" in stderr and "--out" not in stderr.split("resume with")[1]
    assert not (out / "summary.csv").exists()

    resumed = runner.invoke(app, ["sweep", str(spec), "--resume", str(out), "--workers", "1", "--json"])
    assert resumed.exit_code == 0, resumed.output
    facts = json.loads(resumed.stdout)["facts"]
    assert facts["units_run_now"] == 80 - len(kept)
    whole = sweep(spec, out=tmp_path / "whole", outputs=False, workers=1).rows
    pd.testing.assert_frame_equal(store.read_rows(out), whole)
    assert (out / "summary.csv").is_file()
