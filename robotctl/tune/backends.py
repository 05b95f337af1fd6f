"""Where a batch of candidates is rolled out: worker processes on this machine, or a Ray cluster.

A backend is made from a :class:`~robotctl.tune.problem.TuneProblem` and a number of workers; called
with candidates ``X`` ``(B, dim)`` it splits them into one contiguous sub-batch per worker, rolls
each out on a one-thread :class:`~robotctl.sim.Engine` in its own process, and returns the
:class:`~robotctl.tune.problem.Scores` of all B in order. Results never depend on the backend or
the number of workers: every rollout's numbers are those of the engine alone. Registered in
:data:`BACKENDS` (``robotctl tune --backend``).

``local``: ``workers`` forked processes (default: one per core), each running the whole tick loop
of its sub-batch, so sub-batches never wait for each other at a tick and never share a GIL; the
problem is inherited at the fork, never pickled. ``workers=1`` runs in this process.

``ray``: ``workers`` chunks (default: the cluster's CPUs), one Ray task each, on a running Ray
(``ray.init`` called before), a cluster at ``address``, or a local Ray started for the tuning and
shut down after it.
"""

from __future__ import annotations

import multiprocessing
import signal
import warnings
from typing import Protocol

import numpy as np

from robotctl.errors import RobotctlError, first_line
from robotctl.registry import Registry
from robotctl.sim import Engine
from robotctl.tune.problem import Scores, TuneProblem
from robotctl.workers import check_workers


class Backend(Protocol):
    """Rolls out batches of candidates; ``workers`` says how many run at once."""

    workers: int

    def __call__(self, X: np.ndarray) -> Scores:
        """Scores of the candidates ``X`` (B, dim), in order."""

    def close(self) -> None:
        """Release the workers."""


BACKENDS: Registry[type[Backend]] = Registry("backend")
"""Backends by name: ``local``, ``ray``."""

_ENGINES: dict[tuple[str, int], Engine] = {}
"""Per process (this one, a local worker, a Ray worker): engines by (problem key, batch size), reused."""

_PROBLEM: list[TuneProblem] = []
"""The problem of a forked local worker process (inherited at the fork)."""


def split(X: np.ndarray, parts: int) -> list[np.ndarray]:
    """``X`` (B, dim) as up to ``parts`` contiguous, non-empty sub-batches of near-equal size."""
    return [np.ascontiguousarray(X[p]) for p in np.array_split(np.arange(X.shape[0]), parts) if p.size]


def evaluate_chunk(problem: TuneProblem, X: np.ndarray) -> Scores:
    """Roll out one sub-batch on this process's one-thread engine of that size."""
    key = (problem.key, X.shape[0])
    engine = _ENGINES.get(key)
    if engine is None:
        if len(_ENGINES) > 16:
            _ENGINES.clear()
        engine = _ENGINES[key] = problem.engine(X.shape[0])
    return problem.evaluate(X, engine)


def _local_worker_init(problem: TuneProblem) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _PROBLEM[:] = [problem]


def _local_chunk(X: np.ndarray) -> Scores:
    return evaluate_chunk(_PROBLEM[0], X)


@BACKENDS.register("local")
class LocalBackend:
    """``workers`` forked processes on this machine (see the module docstring); ``address`` is unused."""

    def __init__(self, problem: TuneProblem, *, workers: int | None = None, address: str | None = None) -> None:
        self.problem = problem
        self.workers = check_workers(workers)
        self._pool = None
        if self.workers > 1:
            if "fork" not in multiprocessing.get_all_start_methods():  # pragma: no cover - Windows
                raise RobotctlError("backend local: more than one worker needs fork; use --workers 1 or --backend ray")
            with warnings.catch_warnings():  # Python >= 3.12 warns when forking with threads alive
                warnings.simplefilter("ignore", DeprecationWarning)
                ctx = multiprocessing.get_context("fork")
                self._pool = ctx.Pool(self.workers, initializer=_local_worker_init, initargs=(problem,))

    def __call__(self, X: np.ndarray) -> Scores:
        parts = split(X, self.workers)
        if self._pool is not None and len(parts) > 1:
            return Scores.concat(self._pool.map(_local_chunk, parts, chunksize=1))
        return evaluate_chunk(self.problem, np.ascontiguousarray(X))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None


@BACKENDS.register("ray")
class RayBackend:
    """One Ray task per chunk (see the module docstring)."""

    def __init__(self, problem: TuneProblem, *, workers: int | None = None, address: str | None = None) -> None:
        from robotctl.cluster import cluster_cpus, import_ray, start_ray

        ray = self._ray = import_ray()
        self._owns = start_ray(address, workers)
        self.workers = check_workers(workers) if workers is not None else cluster_cpus()
        self._problem = ray.put(problem)
        self._task = ray.remote(num_cpus=1, max_retries=0)(evaluate_chunk)

    def __call__(self, X: np.ndarray) -> Scores:
        futures = [self._task.remote(self._problem, part) for part in split(X, self.workers)]
        try:
            return Scores.concat(self._ray.get(futures))
        except self._ray.exceptions.RayError as exc:
            raise RobotctlError(f"backend ray: a rollout task failed: {first_line(exc)}") from None

    def close(self) -> None:
        if self._owns and self._ray.is_initialized():
            self._ray.shutdown()
