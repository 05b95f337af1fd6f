"""``check(spec)``: before anything runs, what the gains and the arm allow (``robotctl check``).

For every controller of the spec: the conditions of :mod:`robotctl.analysis.conditions` with the
numbers on both sides, and for shaped regulators the L2 lower bound of :mod:`robotctl.analysis.bounds`
beside the paper's figure when the spec is one of its experiments (not on a ``trajectory`` task: the
bound is of steps between set-points, not of a moving reference). Nothing is simulated: the arm's
facts come from the loaded MuJoCo model (:mod:`robotctl.analysis.arm`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from robotctl.analysis.arm import ArmFacts, arm_facts
from robotctl.analysis.bounds import task_l2_lower_bound
from robotctl.analysis.conditions import Condition, conditions_of
from robotctl.build import Experiment, build, load
from robotctl.control import ShapedPD
from robotctl.spec import Spec


@dataclass(frozen=True)
class Bound:
    """The L2 index (deg) no arm can beat with one controller's gains on the task, and the paper's figure."""

    controller: str
    l2_deg: float
    paper_l2_deg: float | None

    @property
    def paper_below(self) -> bool:
        """The paper reports less than the bound allows."""
        return self.paper_l2_deg is not None and self.paper_l2_deg < self.l2_deg


@dataclass(frozen=True)
class CheckReport:
    """Every condition and bound of one spec."""

    spec: Spec
    facts: ArmFacts
    conditions: list[Condition]
    bounds: list[Bound]
    unchecked: list[str] = field(default_factory=list)  # controllers of a structure with no known conditions

    @property
    def failed(self) -> list[Condition]:
        """The conditions that do not hold."""
        return [c for c in self.conditions if not c.holds]

    def summary_line(self) -> str:
        """One line: how many conditions failed, and which (what ``robotctl run`` prints before running)."""
        failed = self.failed
        if not failed:
            return f"check: all {len(self.conditions)} conditions hold"
        joints: dict[str, dict[str, list[str]]] = {}
        for c in failed:
            joints.setdefault(c.controller, {}).setdefault(c.name, []).append(c.joint or "all")
        parts = "; ".join(
            f"{label}: " + ", ".join(f"{name} ({' '.join(js)})" for name, js in names.items())
            for label, names in joints.items()
        )
        return (
            f"check: {len(failed)} of {len(self.conditions)} conditions fail: {parts}; `robotctl check SPEC` says why"
        )

    def as_dict(self) -> dict[str, object]:
        """Plain-JSON form (``robotctl check --json``)."""
        return {
            "spec": self.spec.name,
            "spec_file": str(self.spec.source) if self.spec.source else None,
            "robot": self.spec.robot.model,
            "arm": self.facts.as_dict(),
            "conditions": [c.as_dict() for c in self.conditions],
            "l2_lower_bounds": [
                {"controller": b.controller, "l2_deg": b.l2_deg, "paper_l2_deg": b.paper_l2_deg} for b in self.bounds
            ],
            "unchecked_controllers": self.unchecked,
            "failed": len(self.failed),
        }


def check_experiment(exp: Experiment) -> CheckReport:
    """The report of a built experiment."""
    from robotctl.paper import reference_l2

    spec, robot, schedule = exp.spec, exp.robot, exp.schedule
    facts = arm_facts(robot, schedule, control_dt=exp.control_dt, seed=exp.seeds.spec)
    paper = reference_l2(spec) or {}
    conditions, bounds, unchecked = [], [], []
    steps = all(seg.motion is None for seg in schedule.segments)  # the bound is of steps between set-points
    for label, controller in exp.controllers.items():
        found = conditions_of(label, controller, robot, schedule, facts)
        if not found:
            unchecked.append(label)
        conditions += found
        if isinstance(controller, ShapedPD) and steps:
            g = controller.gains
            l2 = task_l2_lower_bound(controller.shaping, g["kp"], g["kv"], schedule)
            bounds.append(Bound(label, l2, paper.get(label)))
    return CheckReport(spec, facts, conditions, bounds, unchecked)


def check(spec: Spec | str | Path) -> CheckReport:
    """Check a spec (a :class:`Spec` or a YAML path): load the robot, build the task, run nothing."""
    return check_experiment(build(load(spec)))
