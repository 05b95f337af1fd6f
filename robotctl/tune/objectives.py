"""What tuning minimises: objectives by name, each a batched function of B rollouts.

An objective maps the :class:`~robotctl.sim.Rollouts` of B candidates (and the task's schedule)
to ``(B,)`` values, lower is better; errors q~ = q_ref - q_true in degrees, as the papers quote
them. Registered in :data:`OBJECTIVES` (``tune.objective`` in a spec names one):

- ``l2`` (default): the L2 index (first paper, eq. 19) squared, i.e. (1/T) integral ||q~||^2 dt,
  trapezoid rule, per set-point segment exactly as :mod:`robotctl.metrics` computes it, averaged
  over segments (one segment: L2 squared); on a segment that follows a motion (``trajectory``)
  q~ is the error to the moving reference, as the metrics measure it there (so is ``abs_error``'s);
- ``paper``: first paper eq. 18a + 18b over the whole task, sums over the samples t_k = k dt,
  k = 0..K, times dt: ``sigma_kp/T sum ||q~||^2 dt + sigma_kv/T sum_k sum_i
  [1 - 0.01 exp(-0.01 cosh(qdot_i))]^2 dt``, qdot the controller's backward-difference estimate in
  rad/s; sigma_kp = sigma_kv = 1 unless set (the paper does not give them);
- ``abs_error``: second paper eq. 42, the steady-state absolute error: the mean over the last
  ``steady_window`` (default 20 %) of each segment of sum_i |q~_i|, averaged over segments;
- ``position`` (a ``cartesian`` task): the end effector's distance from its Cartesian reference,
  ||x_ref - x||, its RMS over each segment as :mod:`robotctl.metrics` computes
  ``rms_position_error_m``, squared (mm^2) and averaged over segments: the task-space error,
  whichever law (through IK or in task space) is tuned.

:data:`READINGS` says how each objective's value is read by a person (the convergence plot): ``l2``
as its square root, the L2 index in deg (over several set-points: the root mean square of their
L2 indices); ``paper`` as it is, deg^2 from eq. 18a (times sigma_kp) plus the dimensionless eq. 18b
(times sigma_kv); ``abs_error`` as it is, deg; ``position`` as its square root, the RMS position
error in mm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from robotctl.errors import RobotctlError
from robotctl.metrics import l2_index
from robotctl.registry import Registry
from robotctl.sim import Rollouts
from robotctl.tasks import Schedule


@dataclass(frozen=True)
class ObjectiveSettings:
    """The weights and windows objectives read (the spec's ``tune:`` section)."""

    sigma_kp: float = 1.0
    sigma_kv: float = 1.0
    steady_window: float = 0.2


class Evaluated:
    """B rollouts on a task, with the figures that more than one objective or score reads computed once.

    ``ee_pose`` (:func:`~robotctl.end_effector.ee_pose_function`) gives the end effector's poses for the
    task-space objective; None on a task that is not Cartesian.
    """

    def __init__(
        self,
        res: Rollouts,
        schedule: Schedule,
        *,
        ee_pose: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
    ) -> None:
        self.res, self.schedule, self.ee_pose = res, schedule, ee_pose

    @cached_property
    def l2_segments(self) -> np.ndarray:
        """The L2 index (deg) of every rollout on every segment, ``(S, B)``, as the run metrics compute it."""
        time, q = self.res.time, self.res.q_true
        out = []
        for seg in self.schedule.segments:
            rows = seg.sample_rows(time)
            out.append(l2_index(time[rows], np.degrees(seg.reference_of(self.res.q_ref[rows]) - q[rows])))  # (B,)
        return np.array(out)


@dataclass(frozen=True)
class Reading:
    """How a person reads an objective's value J: as ``name`` in ``unit``, after a square root if ``root``."""

    name: str
    unit: str
    root: bool = False

    def of(self, values: np.ndarray) -> np.ndarray:
        """Values J of the objective as this reading (same shape)."""
        values = np.asarray(values, dtype=float)
        return np.sqrt(values) if self.root else values


READINGS = {
    "l2": Reading("L2 index", "deg", root=True),
    "paper": Reading("eq. 18a + 18b", "deg^2 + dimensionless"),
    "abs_error": Reading("steady-state sum |q~_i|", "deg"),
    "position": Reading("RMS position error", "mm", root=True),
}
"""Per objective name, how its value is read (see the module docstring); one entry per objective."""

Objective = Callable[[Evaluated, ObjectiveSettings], np.ndarray]
"""``objective(evaluated, settings) -> (B,)``, lower is better."""

OBJECTIVES: Registry[Objective] = Registry("objective")
"""Tuning objectives by spec name."""


@OBJECTIVES.register("l2")
def l2_squared(ev: Evaluated, settings: ObjectiveSettings) -> np.ndarray:
    """The L2 index squared, averaged over segments, deg^2."""
    return np.square(ev.l2_segments).mean(axis=0)


@OBJECTIVES.register("paper")
def paper(ev: Evaluated, settings: ObjectiveSettings) -> np.ndarray:
    """First paper, eq. 18a + 18b over the whole task."""
    res = ev.res
    dt, T = res.control_dt, ev.schedule.duration
    e2 = np.square(np.degrees(res.q_ref - res.q_true)).sum(axis=2)  # (K + 1, B)
    h = np.square(1.0 - 0.01 * np.exp(-0.01 * np.cosh(res.qdot_est))).sum(axis=2)
    return settings.sigma_kp * e2.sum(axis=0) * dt / T + settings.sigma_kv * h.sum(axis=0) * dt / T


@OBJECTIVES.register("abs_error")
def abs_error(ev: Evaluated, settings: ObjectiveSettings) -> np.ndarray:
    """Second paper, eq. 42: mean steady-state sum of |q~_i| over each segment's last window, deg."""
    res, parts = ev.res, []
    for seg in ev.schedule.segments:
        rows = seg.sample_rows(res.time, start=max(seg.end - settings.steady_window * seg.duration, seg.start))
        error = seg.reference_of(res.q_ref[rows]) - res.q_true[rows]
        parts.append(np.abs(np.degrees(error)).sum(axis=2).mean(axis=0))
    return np.mean(parts, axis=0)


@OBJECTIVES.register("position")
def position(ev: Evaluated, settings: ObjectiveSettings) -> np.ndarray:
    """The end effector's RMS distance from its Cartesian reference, squared and averaged over segments, mm^2."""
    res, schedule = ev.res, ev.schedule
    reference = schedule.cartesian_at(res.time)
    if reference is None or ev.ee_pose is None:
        raise RobotctlError("the position objective needs a cartesian task")
    error = np.full(res.q_true.shape[:2], np.nan)  # (K + 1, B) m
    for b in range(error.shape[1]):
        rows = int(res.rows[b])  # a diverged rollout: its rows up to the failure (its fitness is inf anyway)
        error[:rows, b] = np.linalg.norm(ev.ee_pose(res.q_true[:rows, b])[0] - reference.position[:rows], axis=1)
    parts = []
    for seg in schedule.segments:
        rows = seg.sample_rows(res.time)
        t = res.time[rows] - seg.start
        parts.append(np.trapezoid(np.square(1e3 * error[rows]), t, axis=0) / (t[-1] - t[0]))
    return np.mean(parts, axis=0)
