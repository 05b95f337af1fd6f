"""How many processes or threads to use: the cores this process may run on, and a checked count."""

from __future__ import annotations

import os

import numpy as np

from robotctl.errors import RobotctlError


def available_cores() -> int:
    """Cores this process may run on (the default number of workers)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def check_workers(workers: int | None) -> int:
    """``workers`` as a positive int, ``None`` meaning every available core."""
    if workers is None:
        return available_cores()
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise RobotctlError(f"workers: expected a whole number >= 1, found {workers!r}")
    return int(workers)
