"""Ctrl-C around long work: note it and finish what is under way, instead of dying half-written."""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from typing import Any


class SigintGuard:
    """``with guard:`` notes Ctrl-C instead of raising; ``guard.caught`` says one came.

    The first Ctrl-C sets :attr:`caught` and calls ``notify()``; with ``second_interrupts`` a
    further one raises :class:`KeyboardInterrupt` at once (to abort a long iteration), otherwise
    it is noted too. Only in the main thread, where Python delivers SIGINT; elsewhere (and with
    ``enabled=False``) the block runs as it is. The guard can be entered again and again, also
    inside itself (a study's guard around each of its runs' own ``with guard:``): each exit
    restores the handler its entry replaced. What was caught stays caught.
    """

    def __init__(
        self, *, second_interrupts: bool = False, notify: Callable[[], None] | None = None, enabled: bool = True
    ) -> None:
        self.second_interrupts, self.notify, self.enabled = second_interrupts, notify, enabled
        self.caught = False
        self._previous: list[Any] = []  # the handlers replaced, innermost entry last (None: nothing replaced)

    def __enter__(self) -> SigintGuard:
        replaced = None
        if self.enabled and threading.current_thread() is threading.main_thread():
            replaced = signal.signal(signal.SIGINT, self._note)
        self._previous.append(replaced)
        return self

    def _note(self, signum: int, frame: Any) -> None:
        if self.caught and self.second_interrupts:
            raise KeyboardInterrupt
        first = not self.caught
        self.caught = True
        if first and self.notify is not None:
            self.notify()

    def __exit__(self, *exc: object) -> None:
        replaced = self._previous.pop() if self._previous else None
        if replaced is not None:
            signal.signal(signal.SIGINT, replaced)
