"""``robotctl view`` and ``robotctl run --no-rerun / --spawn``: exit codes, messages, ports, the viewer's lifetime.

No window ever opens: the native viewer is a stand-in script (``RERUN_CLI_PATH``) that records how it
was called, and the web viewer tests run rerun's real server headless on free ports, then stop it.
"""

from __future__ import annotations

import ipaddress
import json
import os
import re
import select
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from robotctl import recording
from robotctl.cli import app

ROOT = Path(__file__).resolve().parents[1]
REAL_RERUN = recording.viewer_executable()
runner = CliRunner()
linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc; PR_SET_PDEATHSIG")

FAKE_RERUN = """
import json, os, sys
from pathlib import Path
config = Path(os.environ.get("XDG_CONFIG_HOME", "/nonexistent")) / "rerun" / "analytics.json"
record = {
    "argv": sys.argv[1:],
    "config": str(config),
    "analytics": json.loads(config.read_text()) if config.is_file() else None,
    "rust_log": os.environ.get("RUST_LOG"),
}
with open(os.environ["FAKE_RERUN_LOG"], "a") as log:
    log.write(json.dumps(record) + "\\n")
sys.exit(int(os.environ.get("FAKE_RERUN_EXIT", "0")))
"""


class FakeRerun:
    """A stand-in for the rerun binary: each call appends ``{argv, analytics, rust_log}`` to a log, then exits."""

    def __init__(self, folder: Path) -> None:
        self.log = folder / "fake_rerun.jsonl"
        script = folder / "fake_rerun.py"
        script.write_text(FAKE_RERUN)
        self.executable = folder / "rerun"
        self.executable.write_text(f'#!/bin/sh\nexec "{sys.executable}" "{script}" "$@"\n')
        self.executable.chmod(0o755)

    def calls(self) -> list[dict]:
        return [json.loads(line) for line in self.log.read_text().splitlines()] if self.log.exists() else []


@pytest.fixture(autouse=True)
def fake_rerun(tmp_path, monkeypatch) -> FakeRerun:
    """Every viewer started in-process is the stand-in; ``run --spawn`` must never reach ``rr.spawn``."""
    fake = FakeRerun(tmp_path)
    monkeypatch.setenv("RERUN_CLI_PATH", str(fake.executable))
    monkeypatch.setenv("FAKE_RERUN_LOG", str(fake.log))

    def no_spawn(*args, **kwargs):  # pragma: no cover - reaching this would open a viewer
        raise AssertionError("a viewer was spawned")

    monkeypatch.setattr(recording.rr, "spawn", no_spawn)
    return fake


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
    path.write_bytes(b"not really a recording; no real viewer reads it")
    return path


def one_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    assert len(lines) == 1, text
    return lines[0]


# --- bad input: exit 2, one line, nothing started ---------------------------------------------


def test_missing_file_exits_2_with_one_line(tmp_path, fake_rerun):
    result = runner.invoke(app, ["view", str(tmp_path / "nope.rrd")])
    assert result.exit_code == 2
    line = one_line(result.output)
    assert "nope.rrd" in line and "no such recording" in line
    assert not fake_rerun.calls()


def test_run_folder_without_recording(tmp_path, fake_rerun):
    (tmp_path / "folder").mkdir()
    result = runner.invoke(app, ["view", str(tmp_path / "folder")])
    assert result.exit_code == 2
    assert "no run.rrd" in one_line(result.output)
    assert not fake_rerun.calls()


def test_a_file_that_is_not_a_recording_exits_2_with_one_line(tmp_path, display, fake_rerun):
    spec = tmp_path / "spec.yaml"
    spec.write_text("name: x\n")
    result = runner.invoke(app, ["view", str(spec)])
    assert result.exit_code == 2
    line = one_line(result.output)
    assert "spec.yaml" in line and "expected a .rrd recording or a run folder" in line
    assert not fake_rerun.calls()


@pytest.mark.parametrize("flag", ["--port", "--grpc-port"])
@pytest.mark.parametrize("port", ["0", "99999", "-1"])
def test_ports_outside_1_to_65535_exit_2(rrd, headless, fake_rerun, flag, port):
    result = runner.invoke(app, ["view", str(rrd), "--web", flag, port])
    assert result.exit_code == 2, result.output
    assert flag in result.output
    assert not fake_rerun.calls()  # rerun never sees the port


def test_port_without_web_exits_2(rrd, display, fake_rerun):
    result = runner.invoke(app, ["view", str(rrd), "--port", "9191"])
    assert result.exit_code == 2
    assert "--port is the web viewer's HTTP port: use it with --web" in one_line(result.output)
    assert not fake_rerun.calls()


def test_equal_ports_exit_2(rrd, headless, fake_rerun):
    result = runner.invoke(app, ["view", str(rrd), "--web", "--port", "9191", "--grpc-port", "9191"])
    assert result.exit_code == 2
    assert "--port and --grpc-port are both 9191" in one_line(result.output)
    assert not fake_rerun.calls()


@pytest.mark.parametrize(
    ("bind", "message"),
    [("localhost", "expected an IP address such as 127.0.0.1"), ("192.0.2.1", "cannot listen there")],
)
def test_bind_must_be_an_ip_address_of_this_machine(rrd, headless, fake_rerun, bind, message):
    result = runner.invoke(app, ["view", str(rrd), "--web", "--bind", bind])
    assert result.exit_code == 2
    line = one_line(result.output)
    assert bind in line and message in line
    assert not fake_rerun.calls()


def test_no_display_says_so_and_suggests_web(rrd, headless, fake_rerun):
    result = runner.invoke(app, ["view", str(rrd)])
    assert result.exit_code == 2
    line = one_line(result.output)
    assert "no display" in line and "--web" in line
    assert not fake_rerun.calls()


def test_the_library_speaks_of_values(rrd):
    """Flag names belong to the command line; the library names the values."""
    with pytest.raises(recording.ViewerError, match="HTTP port 9191 given, but no web viewer") as given:
        recording.viewer_ports("127.0.0.1", web=False, port=9191)
    with pytest.raises(recording.ViewerError, match="both 9191: they must differ") as equal:
        recording.viewer_ports("127.0.0.1", web=True, port=9191, grpc_port=9191)
    with pytest.raises(recording.ViewerError, match="gRPC port: expected an integer in 1..65535, got 0") as low:
        recording.open_viewer(rrd, web=True, grpc_port=0)
    assert not any("--" in str(e.value) for e in (given, equal, low))


# --- the native viewer (the stand-in) ---------------------------------------------------------


def test_native_viewer_on_a_run_folder(rrd, display, fake_rerun, monkeypatch):
    result = runner.invoke(app, ["view", str(rrd.parent)])
    assert result.exit_code == 0, result.output
    [call] = fake_rerun.calls()
    assert call["argv"][:4] == [str(rrd), "--bind", "127.0.0.1", "--port"]
    assert len(call["argv"]) == 5 and "--serve-web" not in call["argv"]
    monkeypatch.delenv("RERUN_CLI_PATH")
    assert recording.viewer_executable() == REAL_RERUN
    assert REAL_RERUN.is_file() and REAL_RERUN.parent.name == "rerun_cli"  # the binary inside rerun-sdk, not PATH's


def test_native_viewer_gets_a_free_grpc_port_unless_given(rrd, display, fake_rerun):
    """Two native viewers side by side each get their own gRPC port (rerun's default, 9876, is shared)."""
    for args in ([], [], ["--grpc-port", "45678", "--bind", "::1"]):
        assert runner.invoke(app, ["view", str(rrd), *args]).exit_code == 0
    first, second, given = (call["argv"] for call in fake_rerun.calls())
    assert first[first.index("--port") + 1] != second[second.index("--port") + 1]
    for argv in (first, second):
        with socket.socket() as s:  # it was free: it can be bound again now the stand-in has exited
            s.bind(("127.0.0.1", int(argv[argv.index("--port") + 1])))
    assert given[1:] == ["--bind", "::1", "--port", "45678"]


def test_the_viewer_runs_with_analytics_off_in_a_private_config(rrd, display, fake_rerun, tmp_path, monkeypatch):
    """No analytics banner and no analytics notice: the viewer reads a config of its own, the user's is untouched."""
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.delenv("RUST_LOG", raising=False)
    assert runner.invoke(app, ["view", str(rrd)]).exit_code == 0
    [call] = fake_rerun.calls()
    assert call["analytics"] is not None and call["analytics"]["analytics_enabled"] is False
    assert call["analytics"]["config_file_path"] == call["config"]
    assert not Path(call["config"]).exists()  # removed with the viewer
    assert not (tmp_path / "home").exists()
    assert call["rust_log"] == "warn"


def test_viewer_failure_is_reported(rrd, display, monkeypatch):
    monkeypatch.setenv("FAKE_RERUN_EXIT", "3")
    result = runner.invoke(app, ["view", str(rrd)])
    assert result.exit_code == 2
    assert "the rerun viewer exited with code 3" in one_line(result.output)


def test_a_web_viewer_that_ends_before_answering_is_one_line(rrd, headless, fake_rerun, monkeypatch):
    monkeypatch.setenv("FAKE_RERUN_EXIT", "1")
    result = runner.invoke(app, ["view", str(rrd), "--web"])
    assert result.exit_code == 2
    line = one_line(result.output)  # no address was printed
    assert "rerun exited with code 1 before serving ports" in line
    [call] = fake_rerun.calls()
    argv = call["argv"]
    assert argv[argv.index("--web-viewer-port") + 1] in line and argv[argv.index("--port") + 1] in line


@pytest.mark.processes  # a web viewer in a subprocess
def test_addresses_in_urls():
    assert recording.url_host("127.0.0.1") == "127.0.0.1"
    assert recording.url_host("::1") == "[::1]"
    assert recording.url_host("0.0.0.0") == socket.gethostname()  # reachable from elsewhere
    assert recording.url_host("0.0.0.0", local=True) == "127.0.0.1"
    assert recording.url_host("::", local=True) == "[::1]"
    assert recording.web_address("[::1]", 8000, 8001) == (
        "http://[::1]:8000/?url=rerun%2Bhttp%3A%2F%2F%5B%3A%3A1%5D%3A8001%2Fproxy"
    )


# --- the web viewer: rerun's real server, headless, in a robotctl subprocess ------------------

ADDRESS = re.compile(r"(?:web viewer: )?http://(\S+?):(\d+)/\?url=rerun%2Bhttp%3A%2F%2F(\S+?)%3A(\d+)%2Fproxy(?:\s|$)")


def processes_with_parent(pid: int) -> list[int]:
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def running(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def ends_within(pid: int, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while running(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not running(pid)


def listeners(port: int) -> set[str]:
    """The local addresses on which something listens on TCP ``port`` (from /proc/net/tcp and tcp6)."""
    found = set()
    for table in ("tcp", "tcp6"):
        path = Path("/proc/net") / table
        for line in path.read_text().splitlines()[1:] if path.exists() else []:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:
                raw = bytes.fromhex(address)
                found.add(str(ipaddress.ip_address(b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4)))))
    return found


def get(url: str) -> str:
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    with opener.open(url, timeout=5) as response:
        return response.read().decode()


def sigint_default() -> None:  # a background shell may start this test with SIGINT ignored
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Viewer:
    """``robotctl view ... --web`` in a subprocess with a fresh HOME, its address and its rerun child."""

    def __init__(self, folder: Path, args: list[str], rerun: Path = REAL_RERUN) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.home, self.browser_log = folder / "home", folder / "browser.log"
        self.home.mkdir()
        browser = folder / "browser"
        browser.write_text(f'#!/bin/sh\necho "$@" >> "{self.browser_log}"\n')
        browser.chmod(0o755)
        env = {k: v for k, v in os.environ.items() if k not in ("XDG_CONFIG_HOME", "RUST_LOG", "FAKE_RERUN_LOG")}
        env.update(
            RERUN_CLI_PATH=str(rerun),
            HOME=str(self.home),
            TMPDIR=str(folder),
            BROWSER=str(browser),
            PYTHONPATH=os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]),
        )
        self.stderr_path = folder / "stderr.txt"
        with self.stderr_path.open("wb") as stderr:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "robotctl", "view", *args, "--web"],
                env=env,
                stdout=subprocess.PIPE,
                stderr=stderr,
                text=True,
                preexec_fn=sigint_default,
            )
        ready, _, _ = select.select([self.proc.stdout], [], [], 60)
        self.line = self.proc.stdout.readline() if ready else ""
        match = ADDRESS.match(self.line)
        assert match, f"no address printed: {self.line!r}; stderr: {self.stderr()}"
        self.host, self.grpc_host = match.group(1), match.group(3)
        self.port, self.grpc_port = int(match.group(2)), int(match.group(4))
        [self.child] = processes_with_parent(self.proc.pid)

    def stderr(self) -> str:
        return self.stderr_path.read_text()

    def stop(self) -> None:
        for pid in (self.proc.pid, self.child):
            if running(pid):
                os.kill(pid, signal.SIGKILL)
        self.proc.wait(10)
        self.proc.stdout.close()


@contextmanager
def serving(folder: Path, *args: str, rerun: Path = REAL_RERUN) -> Iterator[Viewer]:
    viewer = Viewer(folder, list(args), rerun)
    try:
        yield viewer
    finally:
        viewer.stop()


@pytest.fixture(scope="module")
def recording_file(tmp_path_factory) -> Path:
    """A small real recording (one scalar) for rerun's server to load."""
    path = tmp_path_factory.mktemp("rrd") / "tiny.rrd"
    import rerun as rr

    rec = rr.RecordingStream("robotctl-test")
    rec.save(path)
    rec.log("x", rr.Scalars([1.0]))
    rec.flush()
    rec.disconnect()
    return path


@linux_only
@pytest.mark.processes  # a web viewer in a subprocess
def test_the_address_is_printed_once_the_web_viewer_answers(recording_file, tmp_path):
    """rerun starts 1 s late here: the page must answer at the first try once robotctl prints its address.

    Both servers are on free ports on 127.0.0.1 only; no browser opens; no analytics banner or notice.
    """
    slow = tmp_path / "slow_rerun"
    slow.write_text(f'#!/bin/sh\nsleep 1\nexec "{REAL_RERUN}" "$@"\n')
    slow.chmod(0o755)
    with serving(tmp_path / "v", str(recording_file), rerun=slow) as viewer:
        page = get(f"http://{viewer.host}:{viewer.port}/")
        assert "Rerun" in page
        assert '<meta name="rerun-analytics" content="off"' in page  # no analytics notice in the browser
        assert viewer.host == viewer.grpc_host == "127.0.0.1"
        assert viewer.port != viewer.grpc_port and 9090 not in (viewer.port, viewer.grpc_port)
        assert listeners(viewer.port) == {"127.0.0.1"} and listeners(viewer.grpc_port) == {"127.0.0.1"}
        assert str(recording_file) in viewer.line
    # after the viewer's whole life (served, asked for its page, then ended): no browser was called,
    # no banner or notice printed, the user's rerun config untouched
    assert not viewer.browser_log.exists()
    assert "Welcome to Rerun" not in viewer.stderr() and "analytics" not in viewer.stderr()
    assert not (viewer.home / ".config" / "rerun").exists()


@linux_only
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.processes  # a web viewer in a subprocess
def test_the_web_viewer_ends_with_robotctl(recording_file, tmp_path, signum):
    with serving(tmp_path, str(recording_file)) as viewer:
        assert running(viewer.child)
        viewer.proc.send_signal(signum)
        assert viewer.proc.wait(15) == 0
        assert ends_within(viewer.child, 5)
        assert viewer.proc.stdout.read() == ""  # the address once, nothing more
        assert viewer.stderr() == ""


@linux_only
@pytest.mark.processes  # a web viewer in a subprocess
def test_the_web_viewer_ends_when_robotctl_is_killed(recording_file, tmp_path):
    with serving(tmp_path, str(recording_file)) as viewer:
        viewer.proc.send_signal(signal.SIGKILL)  # no cleanup runs: the kernel tells the child
        viewer.proc.wait(10)
        assert ends_within(viewer.child, 5)


@linux_only
@pytest.mark.processes  # a web viewer in a subprocess
def test_two_web_viewers_side_by_side(recording_file, tmp_path):
    with serving(tmp_path / "a", str(recording_file)) as a, serving(tmp_path / "b", str(recording_file)) as b:
        assert len({a.port, a.grpc_port, b.port, b.grpc_port}) == 4
        for viewer in (a, b):
            assert "Rerun" in get(f"http://{viewer.host}:{viewer.port}/")
            assert running(viewer.child) and viewer.proc.poll() is None


@linux_only
@pytest.mark.processes  # a web viewer in a subprocess
def test_quiet_prints_the_address_alone(recording_file, tmp_path):
    with serving(tmp_path, str(recording_file), "-q") as viewer:
        assert viewer.line.startswith("http://127.0.0.1:") and viewer.line.strip() == viewer.line.split()[0]
        assert "Rerun" in get(viewer.line.strip().split("/?")[0] + "/")


@linux_only
@pytest.mark.processes  # a web viewer in a subprocess
def test_given_ports_and_bind_address_are_used(recording_file, tmp_path):
    port, grpc_port = recording.free_ports("0.0.0.0", 2)
    args = [str(recording_file), "--port", str(port), "--grpc-port", str(grpc_port), "--bind", "0.0.0.0"]
    with serving(tmp_path, *args) as viewer:
        assert (viewer.port, viewer.grpc_port) == (port, grpc_port)
        assert viewer.host == viewer.grpc_host == socket.gethostname()  # for a browser elsewhere
        assert listeners(port) == {"0.0.0.0"} and listeners(grpc_port) == {"0.0.0.0"}
        assert "Rerun" in get(f"http://127.0.0.1:{port}/")


# --- robotctl run ---------------------------------------------------------------------------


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
