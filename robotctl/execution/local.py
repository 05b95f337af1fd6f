"""The ``local`` backend: worker processes on the local computer, forked with the shared object.

One worker runs every task in this process. More are forked processes (``fork``: they inherit the
shared object, which is never pickled), one task each at a time, which ignore Ctrl-C (the caller's
to handle: it stops them on :meth:`LocalBackend.close`). A single item runs in this process too
(nothing to spread). A worker that dies (killed, out of memory) is a :class:`WorkLost`. Waiting for the
workers, the calling thread wakes every :data:`WAKE_S`: Python runs a signal's handler on the main thread only, and
a lock wait there ends only for a signal the kernel delivered to that thread, so a Ctrl-C that reached one of the
pool's own threads would otherwise leave the command waiting for work that never ends. ``multiprocessing`` and
``concurrent.futures`` are imported when workers are forked (a command that only registers the backend, or runs
on one worker, never loads them).
"""

from __future__ import annotations

import signal
import warnings
from collections.abc import Callable, Collection, Iterator, Sequence
from typing import TYPE_CHECKING, Any

from robotctl.execution.base import (
    BACKENDS,
    IN_FLIGHT,
    Backend,
    ForkUnavailableError,
    Task,
    WorkLost,
    checked_workers,
)

if TYPE_CHECKING:
    from concurrent.futures import Future, ProcessPoolExecutor

WAKE_S = 0.1
"""Seconds between the wake-ups of a wait for the workers (a Ctrl-C is handled within this long)."""

_SHARED: list[Any] = []
"""The shared object of a forked worker (inherited at the fork)."""


def _worker_starts(shared: Any) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _SHARED[:] = [shared]


def _in_worker(task: Task, item: Any) -> Any:
    return task(_SHARED[0], item)


@BACKENDS.register("local")
class LocalBackend(Backend):
    """``workers`` processes on the local computer (default: one per core); see the module docstring."""

    def __init__(self, shared: Any, *, workers: int | None = None, address: str | None = None, retries: int = 0):
        super().__init__(shared)
        self.workers = checked_workers(workers)
        self._pool: ProcessPoolExecutor | None = None
        if self.workers > 1:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            if "fork" not in multiprocessing.get_all_start_methods():  # pragma: no cover - Windows
                raise ForkUnavailableError()
            with warnings.catch_warnings():  # Python >= 3.12 warns when forking with threads alive
                warnings.simplefilter("ignore", DeprecationWarning)
                context = multiprocessing.get_context("fork")
                self._pool = ProcessPoolExecutor(
                    self.workers, mp_context=context, initializer=_worker_starts, initargs=(shared,)
                )

    def map(self, task: Task, items: Sequence[Any]) -> list[Any]:
        if self._pool is None or len(items) <= 1:
            return [task(self.shared, item) for item in items]
        from concurrent.futures.process import BrokenProcessPool

        futures = [self._pool.submit(_in_worker, task, item) for item in items]
        try:
            return [_first_done([future]).pop().result() for future in futures]
        except BrokenProcessPool:
            raise WorkLost("a worker process died", lost=sum(not f.done() for f in futures) + 1) from None

    def as_completed(
        self, task: Task, items: Sequence[Any], *, submitted: Callable[[Any], None] | None = None
    ) -> Iterator[tuple[Any, Any]]:
        if self._pool is None or len(items) <= 1:
            for item in items:
                if submitted is not None:
                    submitted(item)
                yield item, task(self.shared, item)
            return
        from concurrent.futures.process import BrokenProcessPool

        pending: dict[Future, Any] = {}
        todo = list(items)
        while todo or pending:
            while todo and len(pending) < IN_FLIGHT * self.workers:
                item = todo.pop(0)
                pending[self._pool.submit(_in_worker, task, item)] = item
                if submitted is not None:
                    submitted(item)
            finished = _first_done(pending)
            for future in finished:
                item = pending.pop(future)
                try:
                    result = future.result()
                except BrokenProcessPool:
                    raise WorkLost("a worker process died", lost=len(pending) + len(todo) + 1) from None
                yield item, result

    def close(self) -> None:
        if self._pool is None:
            return
        for process in list(getattr(self._pool, "_processes", {}).values()):
            process.terminate()  # at once, also on Ctrl-C: what finished was delivered
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None


def _first_done(futures: Collection[Future]) -> set[Future]:
    """The finished ones of ``futures`` once at least one is, waking every :data:`WAKE_S` (the module docstring)."""
    from concurrent.futures import FIRST_COMPLETED, wait

    while True:
        finished, _ = wait(futures, timeout=WAKE_S, return_when=FIRST_COMPLETED)
        if finished:
            return finished
