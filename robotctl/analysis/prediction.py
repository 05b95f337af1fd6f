"""What a controller will do on a task, predicted before it runs: unstable, will not settle, can settle.

For one controller (any law) on the simulated arm:

1. **The loop at the task's poses.** The tick map (:mod:`robotctl.analysis.loop`) at q0, at each
   set-point segment's start, at two points on the way and at its goal, or at a few times along a
   moving reference (:func:`task_poses`), each linearised as if the arm were held there on the
   reference. The spectral radius says whether a deviation grows (> 1) or dies out there, and how fast.
2. **Holding and resting** (set-points). At each goal, whether the actuator can hold the arm there
   and where dry friction lets each joint come to rest (:mod:`robotctl.analysis.friction`).
3. **The modelled run** (set-points). The segment as the linearised loop runs it, with the torque
   clipped and dry friction (:mod:`robotctl.analysis.response`), read by the verdicts' own rules over
   their final window (:mod:`robotctl.analysis.verdicts`).

The outcome: ``unstable`` when the loop is unstable at a goal (for a moving reference: at any of its
poses), or when the modelled run chatters or oscillates in the window at a pose where the loop is
unstable (it is caught there on its way); ``can_settle`` when the modelled run settles;
``will_not_settle`` otherwise, with the reasons (the goal cannot be held, the joints the model
leaves outside the band, how far friction lets them rest). A moving reference gets ``stable`` or
``unstable``: its tracking is not modelled.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from robotctl.analysis.friction import RestBand, rest_bands
from robotctl.analysis.law import LawLineariser, LinearLaw, OperatingPoint
from robotctl.analysis.loop import ArmLinearisation, Mode, PlantPoint, TickMap, tick_map
from robotctl.analysis.response import ANCHOR_SPACING, StepResponse, step_response
from robotctl.analysis.verdicts import VerdictRules, WindowFigures, segment_verdict, window_figures
from robotctl.control import Controller
from robotctl.robot import Robot
from robotctl.sensors import Encoders
from robotctl.tasks import Schedule

PATH_POINTS = (1.0 / 3.0, 2.0 / 3.0)
"""Fractions of the way from a segment's start to its set-point where the loop is also linearised."""

MOVING_POINTS = 6
"""Times at which the loop is linearised along a moving segment's reference."""

UNSTABLE, WILL_NOT_SETTLE, CAN_SETTLE, STABLE = "unstable", "will_not_settle", "can_settle", "stable"
OUTCOMES = (CAN_SETTLE, WILL_NOT_SETTLE, UNSTABLE, STABLE)


@dataclass(frozen=True)
class Pose:
    """A pose the loop is linearised at: a name, the time (s), the reference and its rates (rad, ``(n,)``)."""

    name: str
    t: float
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    goal: bool = False


@dataclass(frozen=True)
class PoseLoop:
    """The loop at one pose: its spectral radius and its modes (the largest |lambda| first)."""

    pose: Pose
    radius: float
    modes: tuple[Mode, ...]
    law: LinearLaw  # the law linearised there
    inertia: np.ndarray  # the simulated arm's mass matrix there, (n, n) kg m^2 (armature included)
    joint_names: tuple[str, ...]

    @property
    def growing(self) -> list[Mode]:
        """The modes beyond the unit circle (one of each complex pair)."""
        return [m for m in self.modes if m.magnitude > 1.0 and m.value.imag >= 0]

    @property
    def slowest(self) -> Mode:
        """The mode that decays last (the largest |lambda|)."""
        return self.modes[0]

    @property
    def least_damped(self) -> Mode | None:
        """The oscillating mode of the smallest damping ratio, if any."""
        oscillating = [m for m in self.modes if m.frequency_hz > 0]
        return min(oscillating, key=lambda m: m.damping_ratio) if oscillating else None


@dataclass(frozen=True)
class SegmentModel:
    """One set-point segment: where its joints can rest at the goal, the modelled run and what its window says."""

    index: int
    start: np.ndarray
    goal: np.ndarray
    bands: list[RestBand]
    limits: np.ndarray  # the torque limits, Nm
    first_torque: np.ndarray  # the law's torque at the segment's first tick, Nm
    rest_torque: np.ndarray  # the law's torque at rest at the segment's start with the reference there, Nm
    response: StepResponse | None  # None where the loop is unstable at the goal
    figures: WindowFigures | None
    verdict: str  # the verdict rules read over the modelled run ("" without a response)
    caught: PoseLoop | None  # the loop where the modelled run is at the window's start, if not at the goal

    def clipping_ms(self) -> np.ndarray | None:
        """Per joint, how long the modelled run's torque lies beyond the limit from the start, ms (None: no model)."""
        return None if self.response is None else 1e3 * self.response.clipping_time(self.limits)


@dataclass(frozen=True)
class Prediction:
    """The prediction for one controller; ``reasons`` say why, in the arm's numbers."""

    controller: str
    outcome: str
    reasons: list[str]
    poses: list[PoseLoop]
    segments: list[SegmentModel] = field(default_factory=list)

    @property
    def radius(self) -> float:
        """The largest spectral radius over the poses."""
        return max(p.radius for p in self.poses)


def task_poses(schedule: Schedule, modelled: Sequence[int] | None = None) -> list[Pose]:
    """q0, and per segment :data:`PATH_POINTS` of the way from its start and its set-point (the way only for the
    ``modelled`` segments, None: all); a moving segment's reference at :data:`MOVING_POINTS` times (with its rates)."""
    zeros = np.zeros(schedule.q0.size)
    out = [Pose("q0", 0.0, schedule.q0, zeros, zeros)]
    start = schedule.q0
    for i, seg in enumerate(schedule.segments):
        tag = f"segment {i} " if len(schedule.segments) > 1 else ""
        if seg.motion is not None:
            for t in np.linspace(seg.start, seg.end, MOVING_POINTS):
                q, qd, qdd = (a[0] for a in seg.motion.at(np.array([t])))
                out.append(Pose(f"{tag}reference at {t:.3g} s", float(t), q, qd, qdd))
        else:
            for f in PATH_POINTS if modelled is None or i in modelled else ():
                out.append(Pose(f"{tag}{f:.0%} of the way", seg.start, start + f * (seg.q_d - start), zeros, zeros))
            out.append(Pose(f"{tag}goal", seg.start, seg.q_d, zeros, zeros, goal=True))
        start = seg.q_d
    return out


class LoopAnalysis:
    """The linearised loops of one experiment's arm: the simulated arm without dry friction, its timing.

    ``robot`` is the arm the controllers know (their g, M, bias), ``plant`` the simulated one,
    ``encoders`` what the controllers measure with (None: exact).
    """

    def __init__(
        self, robot: Robot, plant: Robot, *, control_dt: float, substeps: int, delay_ticks: int,
        encoders: Encoders | None = None,
    ) -> None:  # fmt: skip
        self.robot, self.plant, self.encoders = robot, plant, encoders
        self.control_dt, self.delay_ticks = float(control_dt), int(delay_ticks)
        self.arm = ArmLinearisation(plant, substeps=substeps)

    def lineariser(self, controller: Controller) -> LawLineariser:
        """The law's lineariser on this arm."""
        return LawLineariser(controller, self.robot, control_dt=self.control_dt)

    def at(self, lineariser: LawLineariser, pose: Pose) -> tuple[LinearLaw, PlantPoint, TickMap]:
        """The law, the arm and the closed loop linearised at ``pose`` (the arm held on the reference)."""
        law = lineariser.linearise(OperatingPoint(pose.t, pose.q, pose.qdot, pose.qddot, pose.q, pose.qdot))
        plant = self.arm.at(pose.q, pose.qdot, pose.qddot)
        loop = tick_map(plant, law, limits=self.plant.torque_limits, delay_ticks=self.delay_ticks,
                        control_dt=self.control_dt, joint_names=self.robot.joint_names)  # fmt: skip
        return law, plant, loop

    def pose_loop(self, lineariser: LawLineariser, pose: Pose) -> tuple[PoseLoop, LinearLaw]:
        """The loop at ``pose`` with its modes, and the law linearised there."""
        law, _, loop = self.at(lineariser, pose)
        inertia = self.arm.mass_matrix(pose.q)
        return PoseLoop(pose, loop.spectral_radius(), tuple(loop.modes()), law, inertia, self.robot.joint_names), law


def predict(label: str, controller: Controller, analysis: LoopAnalysis, schedule: Schedule, *,
            rules: VerdictRules, modelled: Sequence[int] | None = None) -> Prediction:  # fmt: skip
    """The prediction for ``controller`` (labelled ``label``) on ``schedule``, read by the verdict ``rules``;
    the run is modelled on the set-point segments ``modelled`` (None: all)."""
    lineariser = analysis.lineariser(controller)
    poses, laws = [], []
    for pose in task_poses(schedule, modelled):
        loop, law = analysis.pose_loop(lineariser, pose)
        poses.append(loop)
        if pose.goal:
            laws.append((law, loop))
    moving = any(seg.motion is not None for seg in schedule.segments)
    segments = [] if moving else _segments(controller, lineariser, laws, analysis, schedule, rules, modelled)
    unheld = [_unheld_reason(s, b, schedule) for s in segments for b in s.bands if not b.holds_goal]
    if unheld:  # the loop cannot be at that goal: its radius there says nothing
        return Prediction(label, WILL_NOT_SETTLE, unheld, poses, segments)
    decisive = poses if moving else [p for p in poses if p.pose.goal]
    unstable = [p for p in decisive if p.radius > 1.0]
    reasons = [_unstable_reason(unstable)] if unstable else []
    if moving:
        return Prediction(label, UNSTABLE if unstable else STABLE, reasons, poses)
    caught = [s for s in segments if s.caught is not None and s.caught.radius > 1.0]
    if caught and not unstable:
        s = caught[0]
        grow = "; ".join(m.describe() for m in s.caught.growing[:2])
        reasons.append(
            f"{_tag(s, schedule)}the modelled run is still on its way in the verdict's window, where the loop is "
            f"unstable (spectral radius {s.caught.radius:.5f}: {grow}): it chatters there once it slides"
        )
    if unstable or caught:
        return Prediction(label, UNSTABLE, reasons, poses, segments)
    for s in segments:
        reasons += _unsettled_reasons(s, schedule)
    return Prediction(label, WILL_NOT_SETTLE if reasons else CAN_SETTLE, reasons, poses, segments)


def _unheld_reason(s: SegmentModel, b: RestBand, schedule: Schedule) -> str:
    return f"{_tag(s, schedule)}{b.joint} needs {abs(b.hold):.4g} Nm to hold the goal, its limit is {b.limit:.4g} Nm"


def _tag(s: SegmentModel, schedule: Schedule) -> str:
    return f"segment {s.index}: " if len(schedule.segments) > 1 else ""


def _unstable_reason(unstable: list[PoseLoop]) -> str:
    worst = max(unstable, key=lambda p: p.radius)
    grow = "; ".join(m.describe() for m in worst.growing[:3])
    also = f" (and {len(unstable) - 1} more poses)" if len(unstable) > 1 else ""
    return f"the tick map's spectral radius is {worst.radius:.5f} > 1 at {worst.pose.name}{also}: {grow}"


def _unsettled_reasons(s: SegmentModel, schedule: Schedule) -> list[str]:
    """Why a stable segment will not settle: the modelled run's verdict in its window, and the joints outside."""
    tag, out, f = _tag(s, schedule), [], s.figures
    if s.verdict in ("settled", "") or f is None:
        return out
    outside = [
        f"{b.joint} up to {np.degrees(e):.3g} deg{_rest_note(b, lim)}"
        for b, e, lim in zip(s.bands, f.max_error, f.limit, strict=True) if e > lim
    ]  # fmt: skip
    what = {"not_settled": "is outside the band", "saturated": "is saturated", "chattering": "chatters",
            "oscillating": "oscillates"}[s.verdict]  # fmt: skip
    detail = f": {', '.join(outside)}" if outside else ""
    out.append(f"{tag}the modelled run {what} in the verdict's window (from {f.start:.3g} s){detail}")
    return out


def _rest_note(b: RestBand, band: float) -> str:
    if b.integrates or b.worst <= band:
        return ""
    return (f" (dry friction {b.frictionloss:.3g} Nm stops it sliding between {np.degrees(b.lower):.3g} and "
            f"{np.degrees(b.upper):.3g} deg; MuJoCo's soft friction then lets it creep)")  # fmt: skip


def _segments(
    controller: Controller,
    lineariser: LawLineariser,
    laws: list[tuple[LinearLaw, PoseLoop]],
    analysis: LoopAnalysis,
    schedule: Schedule,
    rules: VerdictRules,
    modelled: Sequence[int] | None,
) -> list[SegmentModel]:
    """Rest bands, first-tick torque and the modelled run of the ``modelled`` set-point segments (None: all)."""
    out = []
    zeros = np.zeros(schedule.q0.size)
    limits = analysis.plant.torque_limits
    starts = [schedule.q0, *[s.q_d for s in schedule.segments[:-1]]]
    for i, (seg, start, (law, goal_loop)) in enumerate(zip(schedule.segments, starts, laws, strict=True)):
        if modelled is not None and i not in modelled:
            continue
        bands = rest_bands(controller, law, robot=analysis.robot, arm=analysis.arm, goal=seg.q_d,
                           control_dt=analysis.control_dt)  # fmt: skip
        first, _ = lineariser.direct(OperatingPoint(seg.start, seg.q_d, zeros, zeros, start, zeros))
        rest, _ = lineariser.direct(OperatingPoint(seg.start, start, zeros, zeros, start, zeros))
        response, figures, verdict, caught = None, None, "", None
        if goal_loop.radius <= 1.0:
            ticks = round(seg.duration / analysis.control_dt)
            response = step_response(
                analysis.arm, lineariser, law, start=start, goal=seg.q_d, t0=seg.start, ticks=ticks,
                delay_ticks=analysis.delay_ticks, encoders=analysis.encoders,
            )  # fmt: skip
            reference = np.broadcast_to(seg.q_d, response.error.shape)
            clipped = np.abs(response.torque) > limits
            figures = window_figures(response.time, response.error, reference, response.applied[:-1],
                                     clipped[:-1], limits, rules)  # fmt: skip
            verdict = segment_verdict("ok", figures, rules)
            k = int(np.searchsorted(response.time, figures.start))
            there = seg.q_d - response.error[k]  # where the modelled arm is as the window opens
            if np.abs(there - seg.q_d).max() > 0.5 * ANCHOR_SPACING:  # not at the goal: is the loop stable there?
                where = Pose("the modelled run's pose in the window", seg.start, there, zeros, zeros)
                caught = analysis.pose_loop(lineariser, where)[0]
        out.append(SegmentModel(i, start, seg.q_d, bands, limits, first, rest, response, figures, verdict, caught))
    return out
