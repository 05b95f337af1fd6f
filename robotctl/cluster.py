"""A Ray session for the commands that spread work over a cluster (``tune``, ``sweep``: ``--backend ray``).

:func:`ray_session` uses a running Ray (``ray.init`` called before), connects to a cluster at
``address``, or starts a local Ray for the job and shuts it down after; it reports the failures a
user can act on as one-line :class:`~robotctl.errors.RobotctlError`. Ray is an optional extra
(``pip install -e ".[ray]"``).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from robotctl.errors import RobotctlError, first_line
from robotctl.workers import check_workers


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
        kwargs["num_cpus"] = check_workers(workers)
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


@contextmanager
def ray_session(address: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """The ``ray`` module, connected for the ``with`` block (see the module docstring)."""
    ray = import_ray()
    owns = start_ray(address, workers)
    try:
        yield ray
    finally:
        if owns and ray.is_initialized():
            ray.shutdown()
