"""The local backend's forked workers: a Ctrl-C is handled whichever of the process's threads the kernel gives it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

INTERRUPTED_FROM_ANOTHER_THREAD = """
import signal, sys, threading, time
from pathlib import Path

from robotctl.execution.local import LocalBackend

ready = Path(sys.argv[1])


def endless(shared, item):
    ready.touch()
    while True:
        time.sleep(0.01)


def interrupt_on_this_thread():
    while not ready.exists():
        time.sleep(0.01)
    signal.pthread_kill(threading.get_ident(), signal.SIGINT)  # as the kernel may deliver a Ctrl-C: not to main


backend = LocalBackend(None, workers=2)
threading.Thread(target=interrupt_on_this_thread, daemon=True).start()
try:
    if sys.argv[2] == "map":
        backend.map(endless, [1, 2])
    else:
        for _ in backend.as_completed(endless, [1, 2]):
            pass
except KeyboardInterrupt:
    print("interrupted")
finally:
    backend.close()
"""


@pytest.mark.processes
@pytest.mark.parametrize("call", ["as_completed", "map"])
def test_a_ctrl_c_on_a_thread_other_than_the_main_one_stops_the_workers(tmp_path: Path, call: str) -> None:
    script = tmp_path / "interrupted.py"
    script.write_text(INTERRUPTED_FROM_ANOTHER_THREAD)
    done = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "ready"), call],
        capture_output=True,
        text=True,
        timeout=120,  # a bound on a hang, not a wait: the event is the process's exit
    )
    assert (done.returncode, done.stdout) == (0, "interrupted\n"), done.stderr


SWALLOWED_IN_A_FINALISER = """
import signal, sys, time
from pathlib import Path

from robotctl.execution.local import LocalBackend

ready = Path(sys.argv[1])


def endless(shared, item):
    ready.touch()
    while True:
        time.sleep(0.01)


class Finalised:
    def __del__(self):  # Python runs the Ctrl-C's handler in here, and swallows its KeyboardInterrupt
        signal.raise_signal(signal.SIGINT)
        for _ in range(10000):
            pass


def submitted(item):
    if item == 2:
        while not ready.exists():
            time.sleep(0.01)
        Finalised()


backend = LocalBackend(None, workers=2)
try:
    for _ in backend.as_completed(endless, [1, 2], submitted=submitted):
        pass
except KeyboardInterrupt:
    print("interrupted")
finally:
    backend.close()
"""


@pytest.mark.processes
def test_a_ctrl_c_whose_interrupt_a_finaliser_swallowed_still_stops_the_workers(tmp_path: Path) -> None:
    """Python swallows an exception raised in ``__del__`` (as the garbage collector may run one at any moment): the
    backend's wait raises the Ctrl-C again. Without it the command waits for ever, as a sweep once did in CI."""
    script = tmp_path / "swallowed.py"
    script.write_text(SWALLOWED_IN_A_FINALISER)
    done = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "ready")],
        capture_output=True,
        text=True,
        timeout=120,  # a bound on a hang, not a wait: the event is the process's exit
    )
    assert (done.returncode, done.stdout) == (0, "interrupted\n"), done.stderr
    assert "Exception ignored" in done.stderr and "KeyboardInterrupt" in done.stderr  # it was swallowed once
