"""The ``ray`` backend: one Ray task per item on a running Ray, a cluster at ``address``, or a local Ray.

The backend uses a running Ray (``ray.init`` called before), connects to a cluster at ``address``,
or starts a local Ray for the job (``workers`` CPUs) and shuts it down on
:meth:`RayBackend.close`. The shared object is put in Ray's object store once; ``workers``
(default: the cluster's CPUs) sets how many tasks run at once. Ray runs a task again when its
worker or node died (``retries``); one that fails for good is a :class:`WorkLost`. Ray is an
optional extra (``pip install -e ".[ray]"``); every failure a user can act on is one line.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any

from robotctl.errors import RobotctlError, first_line
from robotctl.execution.base import BACKENDS, IN_FLIGHT, Backend, Task, WorkLost, checked_workers


def import_ray() -> Any:
    """The ``ray`` module, or a one-line error saying how to install it."""
    try:
        import ray
    except ImportError:
        raise RobotctlError('backend ray: ray is not installed; install the extra: pip install -e ".[ray]"') from None
    return ray


def start_ray(address: str | None, workers: int | None) -> bool:
    """Connect to (or start) Ray unless it runs already; True when this call started it (then shut it down)."""
    ray = import_ray()
    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": "WARNING", "log_to_driver": False}
    if address is None:
        kwargs["num_cpus"] = checked_workers(workers)
    try:
        ray.init(address=address, **kwargs)
    except Exception as exc:  # ConnectionError, ValueError, RuntimeError from ray.init
        raise RobotctlError(
            f"backend ray: cannot start or reach Ray at {address or 'local'}: {first_line(exc)}"
        ) from None
    return True


def cluster_cpus() -> int:
    """CPUs of the running Ray cluster (at least 1)."""
    return max(1, int(import_ray().cluster_resources().get("CPU", 1)))


@BACKENDS.register("ray")
class RayBackend(Backend):
    """One Ray task per item (see the module docstring)."""

    def __init__(self, shared: Any, *, workers: int | None = None, address: str | None = None, retries: int = 0):
        super().__init__(shared)
        self._ray = import_ray()
        self._owns = start_ray(address, workers)
        self.workers = checked_workers(workers) if workers is not None else cluster_cpus()
        self._shared = self._ray.put(shared)
        self._retries = retries
        self._remote: dict[Task, Any] = {}

    def _task(self, task: Task) -> Any:
        if task not in self._remote:
            self._remote[task] = self._ray.remote(num_cpus=1, max_retries=self._retries)(task)
        return self._remote[task]

    def _failed(self, exc: Exception, lost: int) -> WorkLost:
        return WorkLost(f"backend ray: a task failed: {first_line(exc)}", lost=lost)

    def map(self, task: Task, items: Sequence[Any]) -> list[Any]:
        remote = self._task(task)
        futures = [remote.remote(self._shared, item) for item in items]
        try:
            return self._ray.get(futures)
        except self._ray.exceptions.RayError as exc:
            raise self._failed(exc, len(futures)) from None

    def as_completed(
        self, task: Task, items: Sequence[Any], *, submitted: Callable[[Any], None] | None = None
    ) -> Iterator[tuple[Any, Any]]:
        ray, remote = self._ray, self._task(task)
        todo, pending = list(items), {}
        try:
            while todo or pending:
                while todo and len(pending) < IN_FLIGHT * self.workers:
                    item = todo.pop(0)
                    pending[remote.remote(self._shared, item)] = item
                    if submitted is not None:
                        submitted(item)
                finished, _ = ray.wait(list(pending), num_returns=1)
                for ref in finished:
                    item = pending.pop(ref)
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        raise self._failed(exc, len(pending) + len(todo) + 1) from None
                    yield item, result
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        if self._owns and self._ray.is_initialized():
            self._ray.shutdown()
        self._owns = False
