"""``check(spec)``: before anything runs, what each controller will do on the simulated arm (``robotctl check``).

For every controller of the spec: the prediction of :mod:`robotctl.analysis.prediction` (unstable,
will not settle, can settle; stable or unstable on a moving reference) with its reasons, the
conditions of :mod:`robotctl.analysis.conditions` with the numbers on both sides (what the
prediction rests on, information, and the continuous-arm explanations), and for shaped regulators
on set-points the massless L2 figure of :mod:`robotctl.analysis.massless` beside the paper's figure
when the spec is one of its experiments. The run itself is not simulated: the arm's facts and its
linearisations come from the loaded MuJoCo model.

:func:`check_loop` takes plain arguments (the arms, the controllers, the schedule, the timing,
the sensors, the verdict rules); :func:`check_experiment` reads them off a built experiment.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robotctl.analysis.arm import ArmFacts, arm_facts
from robotctl.analysis.conditions import Condition, conditions_of
from robotctl.analysis.loop import Mode
from robotctl.analysis.massless import task_massless_l2
from robotctl.analysis.prediction import CAN_SETTLE, STABLE, LoopAnalysis, Prediction, predict
from robotctl.analysis.verdicts import VerdictRules
from robotctl.build import Experiment, load
from robotctl.control import Controller, ShapedPD
from robotctl.errors import RunFailedError
from robotctl.robot import Robot
from robotctl.sensors import Encoders
from robotctl.sim.faults import evaluating, law_file
from robotctl.spec import Spec
from robotctl.tasks import Schedule

MODELLED_SEGMENTS = 3
"""A task of more set-point segments has its loop modelled on this many (the first and the largest steps)."""


@dataclass(frozen=True)
class MasslessFigure:
    """The massless L2 figure (deg) of one controller's gains on the task, and the paper's L2 index."""

    controller: str
    l2_deg: float
    paper_l2_deg: float | None

    @property
    def paper_below(self) -> bool:
        """The paper reports less than the massless figure."""
        return self.paper_l2_deg is not None and self.paper_l2_deg < self.l2_deg


@dataclass(frozen=True)
class CheckReport:
    """Every prediction, condition and massless figure of one spec."""

    spec: Spec
    facts: ArmFacts
    predictions: dict[str, Prediction]
    conditions: list[Condition]
    massless: list[MasslessFigure]

    @property
    def failed(self) -> list[Condition]:
        """The prediction's conditions that do not hold."""
        return [c for c in self.conditions if c.kind == "prediction" and not c.holds]

    @property
    def doubtful(self) -> list[Prediction]:
        """The controllers not predicted to do their job (settle, or stay stable on a moving reference)."""
        return [p for p in self.predictions.values() if p.outcome not in (CAN_SETTLE, STABLE)]

    def summary_line(self) -> str:
        """One line: each controller's prediction (what ``robotctl run`` prints before running)."""
        parts = []
        for label, p in self.predictions.items():
            parts.append(f"{label} {p.outcome.replace('_', ' ')} (spectral radius {_radius(p)})")
        tail = "; `robotctl check SPEC` says why" if self.doubtful else ""
        return "check: " + "; ".join(parts) + tail

    def as_dict(self) -> dict[str, object]:
        """Plain-JSON form (``robotctl check --json``)."""
        return {
            "spec": self.spec.name,
            "spec_file": str(self.spec.source) if self.spec.source else None,
            "robot": self.spec.robot.model,
            "arm": self.facts.as_dict(),
            "predictions": [prediction_dict(p) for p in self.predictions.values()],
            "conditions": [c.as_dict() for c in self.conditions],
            "massless_l2": [
                {"controller": b.controller, "l2_deg": b.l2_deg, "paper_l2_deg": b.paper_l2_deg} for b in self.massless
            ],
            "failed": len(self.failed),
        }


def _radius(p: Prediction) -> str:
    goals = [x for x in p.poses if x.pose.goal] or p.poses
    return f"{max(x.radius for x in goals):.5f}"


def prediction_dict(p: Prediction) -> dict[str, object]:
    """One prediction as plain JSON: the outcome, its reasons, each pose's loop and each segment's model."""
    return {
        "controller": p.controller,
        "outcome": p.outcome,
        "reasons": p.reasons,
        "poses": [
            {
                "pose": x.pose.name,
                "q": x.pose.q.tolist(),
                "spectral_radius": x.radius,
                "slowest": _mode_dict(x.slowest),
                "least_damped": None if x.least_damped is None else _mode_dict(x.least_damped),
                "growing": [_mode_dict(m) for m in x.growing],
            }
            for x in p.poses
        ],
        "segments": [
            {
                "segment": s.index,
                "modelled_verdict": s.verdict or None,
                "window_max_error_deg": None if s.figures is None else np.degrees(s.figures.max_error).tolist(),
                "clipping_ms": None if s.clipping_ms() is None else s.clipping_ms().tolist(),
                "first_tick_torque": s.first_torque.tolist(),
                "rest_band_deg": [[float(np.degrees(b.lower)), float(np.degrees(b.upper))] for b in s.bands],
            }
            for s in p.segments
        ],
    }


def _mode_dict(m: Mode) -> dict[str, object]:
    return {"magnitude": m.magnitude, "frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio,
            "decay_s": m.decay_s, "joints": list(m.joints)}  # fmt: skip


def modelled_segments(schedule: Schedule) -> list[int]:
    """The set-point segments whose run is modelled: all, or :data:`MODELLED_SEGMENTS` (the first and the largest
    steps) of a longer task."""
    segments = schedule.segments
    if len(segments) <= MODELLED_SEGMENTS:
        return list(range(len(segments)))
    starts = [schedule.q0, *[s.q_d for s in segments[:-1]]]
    steps = [float(np.abs(s.q_d - a).max()) for s, a in zip(segments, starts, strict=True)]
    return sorted({0, *np.argsort(steps)[::-1][: MODELLED_SEGMENTS - 1].tolist()})


def check_loop(
    controllers: dict[str, Controller],
    *,
    robot: Robot,
    plant: Robot,
    schedule: Schedule,
    control_dt: float,
    substeps: int,
    delay_ticks: int,
    encoders: Encoders | None,
    rules: VerdictRules,
) -> tuple[dict[str, Prediction], LoopAnalysis]:
    """The prediction of every controller (see :mod:`robotctl.analysis.prediction`); ``robot`` is the arm the
    controllers know, ``plant`` the simulated one, ``rules`` the verdicts' (their window and band)."""
    analysis = LoopAnalysis(robot, plant, control_dt=control_dt, substeps=substeps, delay_ticks=delay_ticks,
                            encoders=encoders)  # fmt: skip
    modelled = modelled_segments(schedule)
    predictions = {}
    for label, c in controllers.items():
        with evaluating(c, error=_law_fault(label, c)):
            predictions[label] = predict(label, c, analysis, schedule, rules=rules, modelled=modelled)
    return predictions, analysis


def _law_fault(label: str, controller: Controller) -> Callable[[str], RunFailedError]:
    """The error of a user law that raised where the check evaluated it: its run would fail there (exit code 1)."""

    def error(why: str) -> RunFailedError:
        where = f"{law_file(controller)}: {type(controller).__name__}"
        return RunFailedError(label, f"{where} {why} where the check evaluated it (a run fails there too)")

    return error


def check_experiment(exp: Experiment) -> CheckReport:
    """The report of a built experiment."""
    from robotctl.metrics import verdict_rules
    from robotctl.paper import reference_l2

    spec, robot, schedule = exp.spec, exp.robot, exp.schedule
    facts = arm_facts(robot, schedule, control_dt=exp.control_dt, seed=exp.seeds.spec)
    rules = verdict_rules(spec.metrics)
    predictions, _ = check_loop(
        exp.controllers, robot=robot, plant=exp.plant, schedule=schedule, control_dt=exp.control_dt,
        substeps=exp.substeps, delay_ticks=exp.delay_ticks, encoders=exp.encoders, rules=rules,
    )  # fmt: skip
    moving = any(seg.motion is not None for seg in schedule.segments)
    paper = reference_l2(spec) or {}
    conditions, massless = [], []
    for label, controller in exp.controllers.items():
        conditions += conditions_of(label, controller, predictions[label], facts, band=rules.band, moving=moving)
        if isinstance(controller, ShapedPD) and not moving:
            g = controller.gains
            l2 = task_massless_l2(controller.shaping, g["kp"], g["kv"], schedule)
            massless.append(MasslessFigure(label, l2, paper.get(label)))
    return CheckReport(spec, facts, predictions, conditions, massless)


def check(spec: Spec | str | Path) -> CheckReport:
    """Check a spec (a :class:`Spec`, a YAML path or a built-in experiment's name): load the robot, build the task,
    design ``gains: auto`` (:func:`robotctl.analysis.design.build_designed`: the design runs the task), simulate
    nothing else: what ``robotctl check`` reports (a bad spec: all its problems, :func:`robotctl.build.load`)."""
    from robotctl.analysis.design import build_designed

    return check_experiment(build_designed(load(spec)))
