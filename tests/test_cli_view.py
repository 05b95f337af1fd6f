"""``robotctl view`` and ``robotctl run --no-rerun / --spawn``: exit codes and messages; no viewer ever opens."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from robotctl import recording
from robotctl.cli import app

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


@pytest.fixture(autouse=True)
def no_viewer(monkeypatch):
    """Record the viewer command instead of running it."""
    calls: list[list[str]] = []

    def call(cmd, *args, **kwargs):
        calls.append(list(cmd))
        return 0

    monkeypatch.setattr(recording.subprocess, "call", call)

    def no_spawn(*args, **kwargs):  # pragma: no cover - reaching this would open a viewer
        raise AssertionError("a viewer was spawned")

    monkeypatch.setattr(recording.rr, "spawn", no_spawn)
    return calls


@pytest.fixture
def headless(monkeypatch):
    monkeypatch.setattr(recording.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


@pytest.fixture
def display(monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")


@pytest.fixture
def rrd(tmp_path) -> Path:
    path = tmp_path / "run.rrd"
    path.write_bytes(b"not really a recording; the viewer is never started here")
    return path


def one_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    assert len(lines) == 1, text
    return lines[0]


def test_missing_file_exits_2_with_one_line(tmp_path, no_viewer):
    result = runner.invoke(app, ["view", str(tmp_path / "nope.rrd")])
    assert result.exit_code == 2
    line = one_line(result.output)
    assert "nope.rrd" in line and "no such recording" in line
    assert not no_viewer


def test_run_folder_without_recording(tmp_path, no_viewer):
    result = runner.invoke(app, ["view", str(tmp_path)])
    assert result.exit_code == 2
    assert "no run.rrd" in one_line(result.output)
    assert not no_viewer


def test_a_file_that_is_not_a_recording_exits_2_with_one_line(tmp_path, display, no_viewer):
    spec = tmp_path / "spec.yaml"
    spec.write_text("name: x\n")
    result = runner.invoke(app, ["view", str(spec)])
    assert result.exit_code == 2
    line = one_line(result.output)
    assert "spec.yaml" in line and "expected a .rrd recording or a run folder" in line
    assert not no_viewer


@pytest.mark.parametrize("port", ["0", "99999", "-1"])
def test_web_port_outside_1_to_65535_exits_2(rrd, headless, no_viewer, port):
    result = runner.invoke(app, ["view", str(rrd), "--web", "--port", port])
    assert result.exit_code == 2, result.output
    assert "--port" in result.output
    assert not no_viewer  # rerun never sees the port


def test_no_display_says_so_and_suggests_web(rrd, headless, no_viewer):
    result = runner.invoke(app, ["view", str(rrd)])
    assert result.exit_code == 2
    line = one_line(result.output)
    assert "no display" in line and "--web" in line
    assert not no_viewer


def test_native_viewer_on_a_run_folder(rrd, display, no_viewer):
    result = runner.invoke(app, ["view", str(rrd.parent)])
    assert result.exit_code == 0, result.output
    assert no_viewer == [recording.viewer_command(rrd)]
    assert Path(no_viewer[0][0]) == recording.viewer_executable()  # the binary inside rerun-sdk, not PATH's
    assert recording.viewer_executable().is_file()


def test_web_viewer_prints_its_address(rrd, headless, no_viewer):
    result = runner.invoke(app, ["view", str(rrd), "--web", "--port", "9191"])
    assert result.exit_code == 0, result.output
    assert "http://127.0.0.1:9191" in result.output
    assert no_viewer == [recording.viewer_command(rrd, web=True, port=9191)]
    assert "--web-viewer" in no_viewer[0]


def test_viewer_failure_is_reported(rrd, display, monkeypatch):
    monkeypatch.setattr(recording.subprocess, "call", lambda *a, **k: 3)
    result = runner.invoke(app, ["view", str(rrd)])
    assert result.exit_code == 2
    assert "exited with code 3" in one_line(result.output)


def short_yaml(tmp_path: Path) -> Path:
    data = yaml.safe_load((ROOT / "configs" / "compare_setpoint.yaml").read_text())
    data["task"]["duration"] = 0.05
    data["outputs"] = {"figures": False, "report": False}
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_run_spawn_without_display_fails_early(tmp_path, headless):
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(short_yaml(tmp_path)), "--spawn", "-o", str(out), "-q"])
    assert result.exit_code == 2
    assert "--web" in one_line(result.output)
    assert not out.exists()  # nothing ran


def test_run_writes_a_recording_unless_no_rerun(tmp_path):
    spec = short_yaml(tmp_path)
    result = runner.invoke(app, ["run", str(spec), "-o", str(tmp_path / "a"), "-q"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "a" / "run.rrd").is_file()
    result = runner.invoke(app, ["run", str(spec), "-o", str(tmp_path / "b"), "-q", "--no-rerun"])
    assert result.exit_code == 0, result.output
    assert not (tmp_path / "b" / "run.rrd").exists()
    assert "rerun: false" in (tmp_path / "b" / "spec.yaml").read_text()
