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
from collections.abc import Iterator
from contextlib import contextmanager


class RobotctlError(Exception):
    """Base class of every error robotctl raises on purpose."""


class SpecError(RobotctlError):
    """A YAML spec (or a CLI option standing in for a spec field) is invalid."""


MAX_LISTED_PROBLEMS = 10
"""A spec with more problems than this lists the first ones and says how many more."""


class SpecProblems(SpecError):
    """Every problem found in one spec: ``where`` (its file, or ``<spec>``) and ``problems``, each
    ``<field>: <what is wrong>``.

    One problem reads ``<file>: <field>: <what>``; several read ``<file>: N problems`` and one
    indented line each (the first :data:`MAX_LISTED_PROBLEMS`, then ``and N more``). ``partial``:
    what of the spec was valid when its schema was not (:class:`robotctl.spec.PartialSpec`), so that
    the checks against the model can still look at it (:func:`robotctl.build.load`); else None.
    """

    def __init__(self, where: str, problems: list[str], *, partial: object = None) -> None:
        self.where, self.problems, self.partial = where, list(dict.fromkeys(problems)), partial
        shown = self.problems
        if len(shown) == 1:
            message = f"{where}: {shown[0]}"
        else:
            lines = [f"{where}: {len(shown)} problems"] + [f"  {p}" for p in shown[:MAX_LISTED_PROBLEMS]]
            if len(shown) > MAX_LISTED_PROBLEMS:
                lines.append(f"  and {len(shown) - MAX_LISTED_PROBLEMS} more")
            message = "\n".join(lines)
        super().__init__(message)


class Problems:
    """The problems of one spec, collected while it is checked and raised together as one :class:`SpecProblems`.

    Each independent check runs in its own ``with problems.check():`` block: a :class:`SpecError` raised
    inside is recorded (without the ``<file>: `` its message starts with) and the block ends there, the
    checks after it still run. A :class:`SpecProblems` raised inside adds all of its problems.
    :meth:`raise_if_any` raises what was collected. ``order`` sorts the problems by the spec section
    they name (its first word), in that order, before they are raised.
    """

    def __init__(self, where: str, *, order: tuple[str, ...] = ()) -> None:
        self.where, self.order = where, order
        self.problems: list[str] = []

    def __bool__(self) -> bool:
        return bool(self.problems)

    def add(self, problem: str | SpecError) -> None:
        """Record a problem: a ``<field>: <what>`` line, or a SpecError (all of a SpecProblems' lines)."""
        if isinstance(problem, SpecProblems):
            self.problems += problem.problems
            return
        text = str(problem)
        prefix = f"{self.where}: "
        self.problems.append(text[len(prefix) :] if text.startswith(prefix) else text)

    @contextmanager
    def check(self) -> Iterator[None]:
        """Run one check: a SpecError inside is recorded instead of raised."""
        try:
            yield
        except SpecError as exc:
            self.add(exc)

    def raise_if_any(self, *, partial: object = None) -> None:
        """Raise the problems collected as one :class:`SpecProblems` (nothing when there are none)."""
        if self.problems:
            raise SpecProblems(self.where, self.sorted(), partial=partial)

    def sorted(self) -> list[str]:
        """The problems, those of earlier sections of :attr:`order` first (stable within a section)."""
        rank = {name: i for i, name in enumerate(self.order)}

        def key(problem: str) -> int:
            head = problem.split(":", 1)[0].split(".", 1)[0].split("[", 1)[0]
            return rank.get(head, -1 if head == "(top level)" else len(rank))

        return sorted(dict.fromkeys(self.problems), key=key)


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
