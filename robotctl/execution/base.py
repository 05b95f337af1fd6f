"""What every backend is: calls of one task function over items, on workers that hold one shared object.

A driver (tuning, a sweep, an optimiser study, IK statistics) opens a backend with the object its
work needs (a tuning problem, a sweep plan, an IK solver): the **shared** object, which a local
worker inherits when it is forked and a Ray worker receives once. It then hands the backend a
module-level task function ``task(shared, item)`` and items: :meth:`Backend.map` returns the results
in the items' order (the candidates of one tuning iteration, split into one chunk per worker);
:meth:`Backend.as_completed` yields ``(item, result)`` as each finishes (a sweep's units, which are
written as they come). Results never depend on the backend or the number of workers: a task's
numbers are those of the task alone.

Backends are registered by name in :data:`BACKENDS` (``local``, ``ray``:
:mod:`robotctl.execution.local`, :mod:`robotctl.execution.ray_cluster`); the command line's
``--backend`` choices are its names. A worker that dies or a task that fails for good is a
:class:`WorkLost`; the results already delivered stay delivered.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from robotctl.errors import RobotctlError, whole_number
from robotctl.registry import Registry

Item = TypeVar("Item")
Result = TypeVar("Result")

Task = Callable[[Any, Item], Result]
"""``task(shared, item) -> result``: a module-level function (Ray and worker processes find it by name)."""

IN_FLIGHT = 2
"""Items submitted per worker ahead of the results (:meth:`Backend.as_completed`): none waits idle."""


class WorkLost(RobotctlError):
    """Some items could not run: a worker process died or a task failed for good (``reason``).

    ``lost`` counts the items that did not finish (None when unknown); what finished before was delivered.
    """

    def __init__(self, reason: str, *, lost: int | None = None) -> None:
        self.reason, self.lost = reason, lost
        super().__init__(reason if lost is None else f"{reason}; {lost} tasks did not finish")


class ForkUnavailableError(RobotctlError):
    """Several local workers need the ``fork`` start method, which this platform lacks."""

    def __init__(self) -> None:
        super().__init__("backend local: more than one worker needs the fork start method, which this platform lacks")


def available_cores() -> int:
    """Cores this process may run on (the default number of local workers)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def checked_workers(workers: int | None) -> int:
    """``workers`` as a whole number >= 1; None means every available core."""
    return available_cores() if workers is None else whole_number(workers, what="workers", minimum=1)


class Backend(ABC):
    """Runs ``task(shared, item)`` for items on :attr:`workers` workers; see the module docstring.

    Use as a context manager (or call :meth:`close`): the workers are started when the backend is made.
    ``retries``: how often a task whose worker died is run again (Ray only; locally a dead worker
    is :class:`WorkLost` at once).
    """

    workers: int

    def __init__(self, shared: Any, *, workers: int | None = None, address: str | None = None, retries: int = 0):
        self.shared = shared

    @abstractmethod
    def map(self, task: Task, items: Sequence[Any]) -> list[Any]:
        """``[task(shared, item) for item in items]``, run on the workers, in the items' order."""

    @abstractmethod
    def as_completed(
        self, task: Task, items: Sequence[Any], *, submitted: Callable[[Any], None] | None = None
    ) -> Iterator[tuple[Any, Any]]:
        """``(item, task(shared, item))`` for every item, as each finishes (not in order).

        ``submitted(item)`` is called as each item is handed to a worker (in this process: just before it runs).
        """

    @abstractmethod
    def close(self) -> None:
        """Stop the workers (what is still running is dropped)."""

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


BACKENDS: Registry[type[Backend]] = Registry("backend")
"""Backends by name: ``local`` (processes on the local computer), ``ray`` (a Ray cluster)."""


def open_backend(
    name: str, shared: Any, *, workers: int | None = None, address: str | None = None, retries: int = 0
) -> Backend:
    """The backend ``name`` with its workers started, holding ``shared``; :class:`UnknownNameError` lists the names."""
    return BACKENDS.get(name)(shared, workers=workers, address=address, retries=retries)
