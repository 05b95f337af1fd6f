"""The ``local`` backend: worker processes on the local computer, forked with the shared object.

One worker runs every task in this process. More are forked processes (``fork``: they inherit the
shared object, which is never pickled), one task each at a time, which ignore Ctrl-C (the caller's
to handle: it stops them on :meth:`LocalBackend.close`). A single item runs in this process too
(nothing to spread). A worker that dies (killed, out of memory) is a :class:`WorkLost`. Waiting for the
workers, the calling thread wakes every :data:`WAKE_S`: Python runs a signal's handler on the main thread only, and
a lock wait there ends only for a signal the kernel delivered to that thread, so a Ctrl-C that reached one of the
pool's own threads would otherwise leave the command waiting for work that never ends. And a Ctrl-C must not be lost:
twice in CI a sweep went on waiting after its SIGINT, its handler installed, until a second one came. Python can lose
one between its C handler and the ``KeyboardInterrupt`` (its handler runs only where the main thread notices the
signal; one raised inside a finaliser, which the garbage collector may run at any moment, is swallowed). So during a
wait, where SIGINT has Python's default handler, the signal also writes its number to a pipe (``signal.set_wakeup_fd``,
which the C handler does on whatever thread it runs), and a wake-up that finds it there while still waiting has the
main thread handle it (``_thread.interrupt_main``): one ``KeyboardInterrupt``, whatever became of the first.
``multiprocessing`` and
``concurrent.futures`` are imported when workers are forked (a command that only registers the backend, or runs
on one worker, never loads them).
"""

from __future__ import annotations

import _thread
import os
import signal
import threading
import warnings
from collections.abc import Callable, Collection, Iterator, Sequence
from contextlib import contextmanager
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

_WAKEUP = [-1]
"""The read end of the pipe SIGINT writes its number to during a wait for the workers, or -1 (:func:`_ctrl_c_pipe`)."""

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

        with _ctrl_c_pipe():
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
        with _ctrl_c_pipe():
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
    """The finished ones of ``futures`` once at least one is, waking every :data:`WAKE_S`; a Ctrl-C found in the pipe
    while waiting is handed to the main thread (the module docstring)."""
    from concurrent.futures import FIRST_COMPLETED, wait

    while True:
        _ctrl_c_not_lost()
        finished, _ = wait(futures, timeout=WAKE_S, return_when=FIRST_COMPLETED)
        if finished:
            return finished


def _ctrl_c_not_lost() -> None:
    """Where a SIGINT's number is in the pipe (so it came, and no ``KeyboardInterrupt`` has ended the wait), have the
    main thread run its handler now."""
    if _WAKEUP[0] < 0:
        return
    try:
        arrived = os.read(_WAKEUP[0], 512)
    except BlockingIOError:
        return
    if signal.SIGINT in arrived:
        _thread.interrupt_main(signal.SIGINT)


@contextmanager
def _ctrl_c_pipe() -> Iterator[None]:
    """Inside, SIGINT also writes its number to a pipe (``signal.set_wakeup_fd``) that :func:`_ctrl_c_not_lost`
    reads; only on the main thread, where SIGINT has Python's default handler (a handler of the caller's own, a
    tuning's guard, is left as it is) and no one else (an event loop) has a wake-up descriptor."""
    if threading.current_thread() is not threading.main_thread() or (
        signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    read, write = os.pipe()
    os.set_blocking(read, False)
    os.set_blocking(write, False)
    previous = signal.set_wakeup_fd(write, warn_on_full_buffer=False)
    if previous != -1:  # someone else's: theirs
        signal.set_wakeup_fd(previous)
        os.close(read)
        os.close(write)
        yield
        return
    _WAKEUP[0] = read
    try:
        yield
    finally:
        signal.set_wakeup_fd(-1)
        _WAKEUP[0] = -1
        os.close(read)
        os.close(write)
