"""Tests of robotctl.interrupts: Ctrl-C noted, not raised; a guard nested in itself restores the right handler."""

from __future__ import annotations

import os
import signal

import pytest

from robotctl.interrupts import SigintGuard


def test_ctrl_c_is_noted_and_a_nested_guard_restores_each_handler():
    before = signal.getsignal(signal.SIGINT)
    told = []
    guard = SigintGuard(notify=lambda: told.append(1))
    with guard:  # a study's guard ...
        with guard:  # ... around each run's own
            os.kill(os.getpid(), signal.SIGINT)
        assert guard.caught and told == [1]
        assert signal.getsignal(signal.SIGINT) == guard._note  # the outer entry still guards
        os.kill(os.getpid(), signal.SIGINT)  # noted again, not raised; notify only once
        assert told == [1]
    assert signal.getsignal(signal.SIGINT) is before


def test_a_second_ctrl_c_raises_when_asked():
    guard = SigintGuard(second_interrupts=True)
    with pytest.raises(KeyboardInterrupt), guard:
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGINT)
    assert guard.caught
