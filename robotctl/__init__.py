"""robotctl: a MuJoCo experiment harness for joint-space control of robot arms.

The commands as calls, with the commands' options and defaults, giving the commands' answers:
:func:`run` (``robotctl run``), :func:`check` (``robotctl check``), :func:`tune`
(``robotctl tune``: one tuning or a study), :func:`sweep` (``robotctl sweep``) and
:func:`solve_ik` (``robotctl ik --target``). ``robotctl.tune`` and ``robotctl.sweep`` are also the
packages of those jobs: calling them calls the command's function.

Examples:
    >>> import robotctl
    >>> result = robotctl.run("configs/asinh.yaml", write=False)
    >>> result.metrics[["controller", "l2_deg", "final_error_deg"]]
    >>> robotctl.solve_ik("amiri_5dof", [0.15, 0.10, 0.30]).q  # as robotctl ik --target 0.15 0.10 0.30

Names resolve on first use: ``import robotctl`` (or ``import robotctl.control``) loads neither
MuJoCo nor pandas nor pydantic until something needs them.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from robotctl.version import __version__

if TYPE_CHECKING:
    from robotctl.analysis.check import check
    from robotctl.build import load as load_spec
    from robotctl.errors import RobotctlError
    from robotctl.ik import solve_ik
    from robotctl.runner import RunResult, run
    from robotctl.spec import Spec

_EXPORTS = {
    "RobotctlError": ("robotctl.errors", "RobotctlError"),
    "RunResult": ("robotctl.runner", "RunResult"),
    "run": ("robotctl.runner", "run"),
    "check": ("robotctl.analysis.check", "check"),
    "solve_ik": ("robotctl.ik", "solve_ik"),
    "Spec": ("robotctl.spec", "Spec"),
    "load_spec": ("robotctl.build", "load"),
}
"""Public name -> (module, attribute), imported on first use."""

_CALLABLE_PACKAGES = ("tune", "sweep")
"""Packages that are also the command's function (calling ``robotctl.tune(...)`` runs ``robotctl tune``)."""

__all__ = [
    "RobotctlError",
    "RunResult",
    "Spec",
    "check",
    "load_spec",
    "run",
    "solve_ik",
    "sweep",
    "tune",
    "__version__",
]


def __getattr__(name: str) -> Any:
    if name in _CALLABLE_PACKAGES:
        return import_module(f"robotctl.{name}")
    if name not in _EXPORTS:
        raise AttributeError(f"module 'robotctl' has no attribute {name!r}")
    module, attribute = _EXPORTS[name]
    return getattr(import_module(module), attribute)
