"""The one divergence rule of the engine: where a rollout stopped being trustworthy.

A rollout diverges at the first tick whose commanded torque is not finite (the message says which
values: ``inf``, ``-inf``, ``nan``), or during whose
physics steps MuJoCo raised a warning (bad position, velocity or acceleration, after which it
resets the state; a full contact or constraint buffer; a bad control). The check runs once per
chunk of ticks, never inside the tick loop: a chunk with no new warning and only finite torques
is clean (one comparison of counters, one ``isfinite`` over the chunk's torques). When a
simulation's counters rose, its physics is replayed from the state saved at the chunk's start
under the torques it was applied (bit-identical, so the warning reappears at the same tick) to find
the exact tick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robotctl.sim.faults import non_finite
from robotctl.sim.physics import Physics, warning_names


@dataclass(frozen=True)
class Divergence:
    """Rollout ``member`` diverged at tick ``tick``; ``rows`` of its log are valid; ``message`` says when and why.

    ``non_finite``: the values of the torque that was not finite at ``tick`` (``inf``, ``nan``...) when
    that was the cause, None when a MuJoCo warning was.
    """

    member: int
    rows: int
    message: str
    tick: int = 0
    non_finite: str | None = None


class DivergenceCheck:
    """Finds the rollouts that diverged in a chunk ``[start, stop)`` of ticks (``time``: every tick's, s)."""

    def __init__(self, physics: Physics, *, time: np.ndarray, substeps: int, applied: np.ndarray) -> None:
        """``applied``: the torques the physics received, ``(K + 1, B, n)`` Nm (the commands, or with a
        control delay the commands of ``d`` ticks before), filled as the run goes: what a replay applies."""
        self.physics, self.time, self.substeps, self.applied = physics, time, substeps, applied
        self.baseline = physics.warnings()  # after the initial forward
        self._counts = self.baseline.sum(axis=1)
        self._state: np.ndarray | None = None  # saved by chunk_starts

    def chunk_starts(self) -> None:
        """Save the integration states a replay of the coming chunk starts from."""
        self._state = self.physics.state()

    def check(
        self, start: int, stop: int, tau_cmd: np.ndarray, active: np.ndarray, *, interrupted: bool = False
    ) -> list[Divergence]:
        """The active rollouts that diverged in ticks ``[start, stop)``; ``tau_cmd`` is ``(K + 1, B, n)``.

        ``interrupted``: Ctrl-C stopped the chunk at ``stop``, perhaps after the physics of tick
        ``stop`` had run: a warning the replay of ``[start, stop)`` does not meet came in that
        unkept tick, and is no divergence of the kept ones.
        """
        if stop <= start:
            return []
        finite = np.isfinite(tau_cmd[start:stop]).all(axis=2)  # (ticks, B)
        warnings = self.physics.warnings()
        suspect = active & ((warnings.sum(axis=1) != self._counts) | ~finite.all(axis=0))
        found = [
            self._locate(int(i), start, stop, finite[:, i], tau_cmd, warnings[i], interrupted)
            for i in np.flatnonzero(suspect)
        ]
        return [d for d in found if d is not None]

    def _locate(
        self,
        i: int,
        start: int,
        stop: int,
        finite: np.ndarray,
        tau_cmd: np.ndarray,
        warnings: np.ndarray,
        interrupted: bool,
    ) -> Divergence | None:
        not_finite = np.flatnonzero(~finite)
        end = start + int(not_finite[0]) if not_finite.size else stop  # ticks before the first non-finite torque
        raised = warnings - self.baseline[i]
        bad, cause = end, None
        if raised.any() and end > start:
            hit = self.physics.replay(i, self._state[i], self.applied[start:end, i], self.substeps)
            if hit is not None:
                bad, cause = start + hit[0], ", ".join(warning_names(hit[1]))
        if bad >= stop:  # counters rose, yet the replay saw nothing in the kept ticks
            if interrupted:
                return None
            bad, cause = stop - 1, ", ".join(warning_names(raised))
        torque = tau_cmd[bad, i]
        rows = bad + int(np.isfinite(torque).all())  # a tick with a non-finite torque is not kept
        values = None if cause is not None else non_finite(torque)
        cause = cause if cause is not None else f"non-finite torque: {values}"
        return Divergence(i, rows, f"diverged at t = {self.time[bad]:.4f} s ({cause})", tick=bad, non_finite=values)
