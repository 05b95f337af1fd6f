"""The timing of the sampled-data loop: physics steps per control tick, decided in one place."""

from __future__ import annotations

from robotctl.errors import SpecError


class TimingError(SpecError):
    """``control_dt`` (s) is not a whole number of physics steps ``physics_dt`` (s); ``ratio`` is their quotient."""

    def __init__(self, control_dt: float, physics_dt: float) -> None:
        self.control_dt, self.physics_dt, self.ratio = control_dt, physics_dt, control_dt / physics_dt
        super().__init__(
            f"control_dt ({control_dt:g} s) must be an integer multiple of physics_dt ({physics_dt:g} s); "
            f"the ratio is {self.ratio:g}"
        )


def substeps_of(control_dt: float, physics_dt: float) -> int:
    """Physics steps per control tick, ``control_dt / physics_dt`` when it is a whole number >= 1 (to 1e-9 of it);
    else a :class:`TimingError`: a period is never silently truncated."""
    ratio = control_dt / physics_dt
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise TimingError(control_dt, physics_dt)
    return round(ratio)
