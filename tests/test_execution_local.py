"""The local backend's forked workers: a Ctrl-C stops them whichever of the process's threads the kernel gives it,
and even when Python swallowed the ``KeyboardInterrupt`` it first raised."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ENDLESS_WORK = """
import signal, sys, threading, time
from pathlib import Path

from robotctl.execution.local import LocalBackend

ready = Path(sys.argv[1])


def endless(shared, item):
    ready.touch()
    while True:
        time.sleep(0.01)
"""
"""The start of each script: two items of endless work; a worker touches ``ready`` (argv[1]) when it has begun."""

INTERRUPTED_FROM_ANOTHER_THREAD = """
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

SWALLOWED_IN_A_FINALISER = """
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


def run_interrupted(tmp_path: Path, scenario: str, *args: str) -> subprocess.CompletedProcess:
    """The script of :data:`ENDLESS_WORK` and ``scenario`` run to its end; it must print ``interrupted`` and exit 0."""
    script = tmp_path / "interrupted.py"
    script.write_text(ENDLESS_WORK + scenario)
    done = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "ready"), *args],
        capture_output=True,
        text=True,
        timeout=120,  # a bound on a hang, not a wait: the event is the process's exit
    )
    assert (done.returncode, done.stdout) == (0, "interrupted\n"), done.stderr
    return done


@pytest.mark.processes
@pytest.mark.parametrize("call", ["as_completed", "map"])
def test_a_ctrl_c_on_a_thread_other_than_the_main_one_stops_the_workers(tmp_path: Path, call: str) -> None:
    run_interrupted(tmp_path, INTERRUPTED_FROM_ANOTHER_THREAD, call)


@pytest.mark.processes
def test_a_ctrl_c_whose_interrupt_a_finaliser_swallowed_still_stops_the_workers(tmp_path: Path) -> None:
    """Python swallows an exception raised in ``__del__`` (as the garbage collector may run one at any moment): the
    backend's wait has the Ctrl-C handled again. Without it the command waits for ever, as a sweep twice did."""
    done = run_interrupted(tmp_path, SWALLOWED_IN_A_FINALISER)
    assert "Exception ignored" in done.stderr and "KeyboardInterrupt" in done.stderr  # it was swallowed once
