"""robotctl: a MuJoCo experiment harness for joint-space control of robot arms.

Examples:
    >>> import robotctl
    >>> result = robotctl.run("configs/asinh.yaml", write=False)
    >>> result.metrics[["controller", "l2_deg", "final_error_deg"]]

Names resolve on first use: ``import robotctl`` (or ``import robotctl.control``) loads neither
MuJoCo nor pandas nor pydantic until something needs them.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from robotctl.version import __version__

if TYPE_CHECKING:
    from robotctl.errors import RobotctlError
    from robotctl.runner import RunResult, run
    from robotctl.spec import Spec, load_spec

_EXPORTS = {
    "RobotctlError": "robotctl.errors",
    "RunResult": "robotctl.runner",
    "run": "robotctl.runner",
    "Spec": "robotctl.spec",
    "load_spec": "robotctl.spec",
}

__all__ = ["RobotctlError", "RunResult", "Spec", "load_spec", "run", "__version__"]


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'robotctl' has no attribute {name!r}")
    return getattr(import_module(_EXPORTS[name]), name)
