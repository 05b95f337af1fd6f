"""Where a sweep's units run: worker processes on this machine, or tasks on a Ray cluster.

:func:`run_units` calls ``run_unit(plan, unit)`` for every unit and yields ``(unit, rows)`` as each
finishes (not in order), so the caller writes results as they come. Nothing depends on where a
unit ran: a unit's rows are those of the engine alone.

- ``local``: one unit in this process after the other (``workers=1``), or ``workers`` forked
  processes (the plan inherited at the fork, never pickled), one unit each at a time. Workers
  ignore Ctrl-C (the caller's to handle); a worker that dies (killed, out of memory) ends the run
  with :class:`UnitsLost`, the finished units kept.
- ``ray``: one Ray task per unit, at most ``2 x workers`` in flight (workers: the cluster's CPUs by
  default); Ray re-runs a task whose worker or node was lost (``max_retries``), and one that fails
  for good ends the run with :class:`UnitsLost`.
"""

from __future__ import annotations

import multiprocessing
import signal
import warnings
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from robotctl.errors import RobotctlError, first_line
from robotctl.sweep.plan import SweepPlan, Unit
from robotctl.workers import check_workers

RunUnit = Callable[[SweepPlan, Unit], Any]

BACKEND_NAMES = ("local", "ray")
"""The backends a sweep runs on (``robotctl sweep --backend``)."""

RAY_RETRIES = 2
"""Times Ray re-runs a unit whose worker process or node died."""

_PLAN: list[SweepPlan] = []
"""The plan of a forked local worker (inherited at the fork)."""


class UnitsLost(RobotctlError):
    """Some units could not run (a worker died, a task failed); the finished ones are kept."""


def run_units(
    run_unit: RunUnit,
    plan: SweepPlan,
    units: Sequence[Unit],
    *,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
) -> Iterator[tuple[Unit, Any]]:
    """``(unit, run_unit(plan, unit))`` for every unit, as each finishes (see the module docstring)."""
    if backend not in BACKEND_NAMES:
        raise RobotctlError(f"unknown backend {backend!r}; known: {', '.join(BACKEND_NAMES)}")
    if backend == "ray":
        yield from _on_ray(run_unit, plan, units, workers, address)
        return
    count = min(check_workers(workers), max(1, len(units)))
    if count == 1:
        for unit in units:
            yield unit, run_unit(plan, unit)
        return
    yield from _on_processes(run_unit, plan, units, count)


def _worker_init(plan: SweepPlan) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _PLAN[:] = [plan]


def _in_worker(run_unit: RunUnit, unit: Unit) -> Any:
    return run_unit(_PLAN[0], unit)


def _on_processes(run_unit: RunUnit, plan: SweepPlan, units: Sequence[Unit], count: int) -> Iterator[tuple[Unit, Any]]:
    if "fork" not in multiprocessing.get_all_start_methods():  # pragma: no cover - Windows
        raise RobotctlError("backend local: more than one worker needs fork; use --workers 1 or --backend ray")
    with warnings.catch_warnings():  # Python >= 3.12 warns when forking with threads alive
        warnings.simplefilter("ignore", DeprecationWarning)
        pool = ProcessPoolExecutor(count, mp_context=multiprocessing.get_context("fork"), initializer=_worker_init,
                                   initargs=(plan,))  # fmt: skip
    pending: dict[Future, Unit] = {}
    todo = list(units)
    try:
        while todo or pending:
            while todo and len(pending) < 2 * count:
                unit = todo.pop(0)
                pending[pool.submit(_in_worker, run_unit, unit)] = unit
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                unit = pending.pop(future)
                try:
                    rows = future.result()
                except BrokenProcessPool:
                    lost = len(pending) + len(todo) + 1
                    raise UnitsLost(f"a worker process died; {lost} units did not finish") from None
                yield unit, rows
    finally:
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()  # at once, also on Ctrl-C: what finished was yielded
        pool.shutdown(wait=True, cancel_futures=True)


def _on_ray(
    run_unit: RunUnit, plan: SweepPlan, units: Sequence[Unit], workers: int | None, address: str | None
) -> Iterator[tuple[Unit, Any]]:
    from robotctl.cluster import cluster_cpus, ray_session

    with ray_session(address, workers) as ray:
        count = check_workers(workers) if workers is not None else cluster_cpus()
        task = ray.remote(num_cpus=1, max_retries=RAY_RETRIES)(run_unit)
        shared = ray.put(plan)
        todo, pending = list(units), {}
        try:
            while todo or pending:
                while todo and len(pending) < 2 * count:
                    unit = todo.pop(0)
                    pending[task.remote(shared, unit)] = unit
                finished, _ = ray.wait(list(pending), num_returns=1)
                for ref in finished:
                    unit = pending.pop(ref)
                    try:
                        rows = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        raise UnitsLost(f"backend ray: unit {unit.index} failed: {first_line(exc)}") from None
                    yield unit, rows
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
