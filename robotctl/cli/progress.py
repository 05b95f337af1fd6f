"""Progress when stderr is not a terminal (a log file, a CI job, a cluster's batch system): plain lines.

A rich progress bar redraws itself in place, which a log cannot show; with stderr redirected the
commands print instead one line per task as soon as it has work done, then at most every
:data:`PLAIN_INTERVAL` seconds: ``description: done/total (percent), rate/s, time left`` (the rate
counted from the first line). The first line also tells a caller (a script, a test) that the job is
past loading and inside its loop.
"""

from __future__ import annotations

import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TextIO

PLAIN_INTERVAL = 10.0
"""Seconds between two lines of one task at least."""

LINE = re.compile(r"^.+: \d[\d.e+]*/\d[\d.e+]*( \(\d+ %\))?(, [\d.e+]+/s(, .+ left)?)?$")
"""What a progress line looks like (:func:`line`): for readers of logs that want to tell them apart."""


@dataclass
class _Task:
    description: str
    total: float
    completed: float = 0.0
    origin: tuple[float, float] | None = None  # (clock, completed) at the first line: where the rate counts from
    printed: float = 0.0  # clock of the last line


@dataclass
class PlainProgress:
    """The subset of :class:`rich.progress.Progress` the commands use (``add_task``, ``update``, a
    context manager), printing plain lines on ``stream`` (default: ``sys.stderr`` when written to).

    ``clock`` (seconds, monotonic) is injectable so that tests do not wait on the real one.
    """

    interval: float = PLAIN_INTERVAL
    clock: Callable[[], float] = time.monotonic
    stream: TextIO | None = None
    _tasks: list[_Task] = field(default_factory=list)

    def __enter__(self) -> PlainProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def add_task(self, description: str, *, total: float | None = None, **fields: Any) -> int:
        """A new task (its id); ``fields`` (rich's custom columns) are ignored."""
        self._tasks.append(_Task(description, float(total or 0)))
        return len(self._tasks) - 1

    def update(
        self, task: int, *, completed: float | None = None, description: str | None = None, **fields: Any
    ) -> None:
        """Record progress; print a line on the first update with work done, then every ``interval`` s."""
        t = self._tasks[task]
        if description is not None:
            t.description = description
        if completed is not None:
            t.completed = float(completed)
        now = self.clock()
        if t.completed <= 0 or (t.origin is not None and now - t.printed < self.interval):
            return
        rate = None
        if t.origin is None:
            t.origin = (now, t.completed)
        elif now > t.origin[0]:
            rate = (t.completed - t.origin[1]) / (now - t.origin[0])
        t.printed = now
        print(line(t.description, t.completed, t.total, rate), file=self.stream or sys.stderr, flush=True)


def line(description: str, done: float, total: float, rate: float | None) -> str:
    """``description: done/total (p %)``, then ``, rate/s, time left`` when the ``rate`` (per s) is known."""
    text = f"{description}: {done:g}/{total:g}"
    if total > 0:
        text += f" ({100 * done / total:.0f} %)"
    if rate is not None:
        text += f", {rate:.3g}/s"
        if total > done and rate > 0:
            text += f", {duration((total - done) / rate)} left"
    return text


def duration(seconds: float) -> str:
    """``seconds`` as ``2 h 5 min``, ``3 min 20 s`` or ``12 s``."""
    s = round(seconds)
    if s >= 3600:
        return f"{s // 3600} h {s % 3600 // 60} min"
    if s >= 60:
        return f"{s // 60} min {s % 60} s"
    return f"{s} s"
