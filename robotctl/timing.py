"""The timing of the sampled-data loop: physics steps per control tick, decided in one place."""

from __future__ import annotations

from robotctl.errors import SpecError

MAX_SUBSTEPS = 100_000
"""Physics steps per control tick at most (``control_dt / physics_dt``)."""

MAX_TICKS = 2_000_000
"""Control ticks a task may last at most (5,000 s at 2.5 ms): its logs are allocated before the first tick."""


class TimingError(SpecError):
    """``control_dt`` (s) is not a whole number of physics steps ``physics_dt`` (s); ``ratio`` is their quotient."""

    def __init__(self, control_dt: float, physics_dt: float, limit: str = "") -> None:
        self.control_dt, self.physics_dt, self.ratio = control_dt, physics_dt, control_dt / physics_dt
        super().__init__(
            f"control_dt ({control_dt:g} s) must be an integer multiple of physics_dt ({physics_dt:g} s); "
            f"the ratio is {self.ratio:g}{limit}"
        )


def substeps_of(control_dt: float, physics_dt: float) -> int:
    """Physics steps per control tick, ``control_dt / physics_dt`` when it is a whole number >= 1 (to 1e-9 of it);
    else a :class:`TimingError`: a period is never silently truncated."""
    ratio = control_dt / physics_dt
    if not ratio <= MAX_SUBSTEPS:
        raise TimingError(control_dt, physics_dt, f"; at most {MAX_SUBSTEPS:,} physics steps per control tick")
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise TimingError(control_dt, physics_dt)
    return round(ratio)


class TaskLengthError(SpecError):
    """A task of ``duration`` s at ``control_dt`` s would last more than :data:`MAX_TICKS` ticks; ``field`` says
    which spec field makes it that long."""

    def __init__(self, field: str, duration: float, control_dt: float) -> None:
        self.field, self.duration, self.control_dt = field, duration, control_dt
        super().__init__(
            f"{field}: a task of {duration:g} s is {duration / control_dt:.3g} control ticks of {control_dt:g} s; "
            f"at most {MAX_TICKS:,}"
        )


def check_task_length(duration: float, control_dt: float, *, field: str) -> None:
    """:class:`TaskLengthError` when ``duration`` (s) is more than :data:`MAX_TICKS` ticks of ``control_dt`` (s)."""
    if not duration / control_dt <= MAX_TICKS:
        raise TaskLengthError(field, duration, control_dt)
