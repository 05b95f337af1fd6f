"""A user law's faults: what the engine checks of a law robotctl does not ship, and how it says what was wrong.

A law from a file, a module or an entry point (:mod:`robotctl.control.loading`) is code robotctl
has never seen. Its :meth:`~robotctl.control.Controller.reset` or
:meth:`~robotctl.control.Controller.torque` may raise, return ``None``, a list, an array of the
wrong shape or of a dtype that is not a real number, or a torque that is not finite. Any of these
stops that law's rollouts at the tick it happened (status ``failed``), with one line naming the
law's file, its class, the tick and its time, and what was wrong (the exception and the line of
the law's file that raised it; for a wrong shape, the expected and the returned one).

The laws robotctl ships (:func:`is_built_in`) are not checked per tick: their output is an
array of the context's shape by construction, so the engine's hot loop costs them nothing more
(a non-finite torque of theirs is a divergence, found once per chunk of ticks). A user law's torque
goes through :func:`checked_torque`, a check of its type, shape and dtype per tick; its non-finite
torques are found by the same per-chunk check as a divergence, and reported as its fault.
"""

from __future__ import annotations

import inspect
import sys
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from robotctl.control import ControlContext, Controller
from robotctl.errors import RobotctlError

REAL_KINDS = "fiu"
"""numpy dtype kinds a torque may have: floating, signed and unsigned integers (cast to float exactly)."""


class LawFault(Exception):
    """The law's ``method`` raised or returned what the engine cannot apply; ``problem`` says what (one line).

    Raised inside the tick loop by :func:`checked_torque` and caught there, never outside the engine.
    """

    def __init__(self, method: str, problem: str) -> None:
        self.method, self.problem = method, problem
        super().__init__(f"{method} {problem}")


def is_built_in(controller: Controller | type[Controller]) -> bool:
    """Whether the law is one robotctl ships (its class is defined in the ``robotctl`` package)."""
    cls = controller if isinstance(controller, type) else type(controller)
    module = cls.__module__ or ""
    return module == "robotctl" or module.startswith("robotctl.")


def law_file(controller: Controller | type[Controller]) -> str:
    """The file the law's class is defined in (``<unknown file>`` when Python cannot say)."""
    cls = controller if isinstance(controller, type) else type(controller)
    try:
        found = inspect.getsourcefile(cls) or inspect.getfile(cls)
    except (TypeError, OSError):
        found = getattr(sys.modules.get(cls.__module__), "__file__", None)
    return str(found) if found else "<unknown file>"


def raised(exc: BaseException, controller: Controller | type[Controller]) -> str:
    """``raised RuntimeError: boom (line 12 of laws.py)``: the exception and the deepest line of the law's file."""
    text = str(exc).strip().splitlines()
    what = f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
    file = law_file(controller)
    lines = [f.lineno for f in traceback.extract_tb(exc.__traceback__) if f.filename == file]
    return f"raised {what}" + (f" (line {lines[-1]} of {Path(file).name})" if lines else "")


@contextmanager
def evaluating(controller: Controller | type[Controller], *, error: Callable[[str], RobotctlError]) -> Iterator[None]:
    """Code that calls a law outside the engine (the check's linearisation, the gains' design): an exception a user
    law's own code raised inside becomes ``error(raised(...))``, one line naming it and its line; a built-in law's
    exceptions and robotctl's own errors pass as they are."""
    try:
        yield
    except Exception as exc:
        if isinstance(exc, RobotctlError) or is_built_in(controller):
            raise
        raise error(raised(exc, controller)) from None


def output_problem(tau: object, shape: tuple[int, int]) -> str | None:
    """What is wrong with a law's returned torque for rollouts of ``shape`` ``(B, n)``, or None when it can be used."""
    expected = f"expected a float array of shape {shape} (rollouts x joints)"
    if tau is None:
        return f"returned None; {expected}"
    if not isinstance(tau, np.ndarray):
        return f"returned a {type(tau).__name__}; {expected}"
    if tau.shape != shape:
        return f"returned an array of shape {tau.shape}; {expected}"
    if tau.dtype.kind not in REAL_KINDS:
        return f"returned an array of dtype {tau.dtype}; {expected}"
    return None


def checked_torque(controller: Controller, shape: tuple[int, int]) -> Callable[[ControlContext], np.ndarray]:
    """The law's ``torque`` with its output checked (:func:`output_problem`); a fault is a :class:`LawFault`."""
    torque = controller.torque

    def checked(ctx: ControlContext) -> np.ndarray:
        try:
            tau = torque(ctx)
        except Exception as exc:
            raise LawFault("torque", raised(exc, controller)) from exc
        problem = output_problem(tau, shape)
        if problem is not None:
            raise LawFault("torque", problem)
        return tau  # type: ignore[return-value]

    return checked


def checked_reset(controller: Controller, ctx: ControlContext) -> None:
    """The law's ``reset(ctx)``; an exception is a :class:`LawFault`."""
    try:
        controller.reset(ctx)
    except Exception as exc:
        raise LawFault("reset", raised(exc, controller)) from exc


def non_finite(tau: np.ndarray) -> str:
    """The kinds of the values of ``tau`` that are not finite, as a message says them: ``inf``, ``-inf``, ``nan``."""
    bad = tau[~np.isfinite(tau)]
    kinds = [name for name, hit in (("nan", np.isnan(bad)), ("inf", bad == np.inf), ("-inf", bad == -np.inf))
             if hit.any()]  # fmt: skip
    return ", ".join(kinds) or "nan"


def failure_message(controller: Controller, fault: LawFault, *, tick: int, t: float) -> str:
    """One line: ``failed at tick 3 (t = 0.0075 s): laws.py: MyLaw.torque returned ...``."""
    return f"failed at tick {tick} (t = {t:.4f} s): {law_file(controller)}: {type(controller).__name__}.{fault}"
