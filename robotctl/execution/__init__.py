"""The one execution layer: where the many rollouts of tuning, sweeps, optimiser studies and IK statistics run.

- :mod:`~robotctl.execution.base`: :class:`Backend` (a task function over items, on workers holding
  one shared object), :data:`BACKENDS`, :func:`open_backend`, :class:`WorkLost`;
- :mod:`~robotctl.execution.local`: ``local``, forked worker processes on the local computer;
- :mod:`~robotctl.execution.ray_cluster`: ``ray``, tasks on a Ray cluster.

Importing this package registers both backends, ``local`` first (the default); neither imports Ray until it
is used.
"""

from robotctl.execution.base import (
    BACKENDS,
    Backend,
    ForkUnavailableError,
    WorkLost,
    available_cores,
    checked_workers,
    open_backend,
)
from robotctl.execution.local import LocalBackend
from robotctl.execution.ray_cluster import RayBackend

__all__ = [
    "BACKENDS",
    "Backend",
    "ForkUnavailableError",
    "LocalBackend",
    "RayBackend",
    "WorkLost",
    "available_cores",
    "checked_workers",
    "open_backend",
]
