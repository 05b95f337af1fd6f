"""The one error hierarchy of robotctl.

Every planned failure (bad spec, unknown name, unreachable target, diverged run) raises a
:class:`RobotctlError` whose message is one line saying what was expected and what was found.
Errors carry their data (the field, the value, what was expected, the known names: see
:class:`BadValueError`, :class:`UnknownNameError`, :class:`ModelError` and the typed errors of the
modules that raise them) and never name a command-line flag: the CLI words them, flags included,
as that one line on stderr and exit code 2; nothing else is caught there.
"""

from __future__ import annotations

import numbers


class RobotctlError(Exception):
    """Base class of every error robotctl raises on purpose."""


class SpecError(RobotctlError):
    """A YAML spec (or a CLI option standing in for a spec field) is invalid."""


class BadValueError(SpecError):
    """A value of the wrong kind or out of range: ``what`` names it, ``value`` is what was given, ``expected``
    says what was expected (``"an integer >= 1"``)."""

    def __init__(self, what: str, value: object, expected: str) -> None:
        self.what, self.value, self.expected = what, value, expected
        super().__init__(f"{what}: expected {expected}, got {value!r}")


def whole_number(value: object, *, what: str, minimum: int = 0) -> int:
    """``value`` as an ``int`` when it is a whole number (numpy's too, not a bool) >= ``minimum``; else a
    :class:`BadValueError` naming ``what``. The one check of counts: workers, batch sizes, runs, repeats,
    iterations, populations, delays."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise BadValueError(what, value, f"an integer >= {minimum}")
    return int(value)


class UnknownNameError(RobotctlError, KeyError):
    """A name (controller, optimiser, robot, task kind, joint) is not registered.

    The message lists the known names, so the user can pick one.
    """

    def __init__(self, kind: str, name: str, known: list[str] | tuple[str, ...]) -> None:
        self.kind = kind
        self.name = name
        self.known = sorted(known)
        super().__init__(f"unknown {kind} {name!r}; known: {', '.join(self.known)}")

    def __str__(self) -> str:  # KeyError would otherwise quote the whole message
        return self.args[0]


class ModelError(RobotctlError):
    """An MJCF model cannot be used as a controlled arm (no torque actuators, bad file...).

    ``field`` names the spec field that can fix it (``robot.actuators``), when there is one.
    """

    def __init__(self, message: str, *, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


class RunFailedError(RobotctlError):
    """A run whose results the command needs failed: controller ``label``'s law raised or returned what cannot be
    applied (``message``, from :mod:`robotctl.sim.faults`). Not bad input: the CLI exits 1, not 2."""

    def __init__(self, label: str, message: str) -> None:
        self.label, self.message = label, message
        super().__init__(label, message)  # both, so that the error crosses to and from worker processes

    def __str__(self) -> str:
        return f"controller {self.label}: {self.message}"


def first_line(exc: BaseException, default: str = "") -> str:
    """The first non-empty line of an exception's message (for one-line errors), else ``default``."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else (default or type(exc).__name__)
