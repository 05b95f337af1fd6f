"""The conditions ``robotctl check`` shows, each with the numbers on both sides and what kind of statement it is.

Every condition is a :class:`Condition` ``lhs relation rhs``, whether it holds, a note in the arm's
numbers, and its ``kind``:

- ``prediction``: what the prediction (:mod:`robotctl.analysis.prediction`) rests on, for the
  simulated arm as the engine runs it: the spectral radius of the tick map at each goal (at each pose
  of a moving reference), whether the actuator can hold each goal, whether the modelled run settles
  in the verdict's window. A failing one is why a controller is predicted not to settle;
- ``information``: true and worth knowing, but no verdict on its own: the radius at poses on the way
  (where the arm passes, unless the modelled run is caught there), the torque at the first tick
  (clipping there is how a large step starts: "clips for the first N ms" of the modelled run), the
  first paper's torque budget (|Kp f(q~0)| against the limit less the largest |g| over the joint
  ranges), positive gains;
- ``explanation``: formulas of a continuous or idealised arm, shown for what they explain, labelled
  with their region: the sampled-data limits of a unit inertia under zero-order hold, a = T^2 lambda
  and b = T lambda of M^-1 K and M^-1 D (the law's own stiffness and damping at the pose, coupled by
  the mass matrix, the largest over the task's poses): with the true velocity the loop is stable iff
  0 < a < 2 b and b < 2, with the backward-difference velocity iff b < 2 and a < 2 b (2 - b) / (2 + b)
  (at most 12 - 8 sqrt 2 = 0.686), and MuJoCo's substeps within a tick make the simulated plant more
  stable than either (b up to about 2.5 at 5 substeps); where dry friction stops a joint sliding
  (f^-1(F_s / Kp) for a shaped regulator; MuJoCo's soft friction then lets it creep); the first
  paper's eq. 15 as printed (delta_v at its least, 3); Routh-Hurwitz of the PI-D loop of one
  joint with the largest inertia of the task, (Kd + b) Kp > I Ki.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from robotctl.analysis.arm import ArmFacts
from robotctl.analysis.friction import RestBand
from robotctl.analysis.loop import INVOLVED
from robotctl.analysis.prediction import PoseLoop, Prediction, SegmentModel
from robotctl.control import PID, Controller, ShapedPD
from robotctl.control.regulators import ASINH

EQ15_DELTA = 3.0
"""The least delta_v^u of the first paper's Property 3.2 (gamma^u >= 2 as the range shrinks to 0)."""

DERIVATIVE_LIMIT = 2.0
"""b = T lambda(M^-1 D) below this: the damping pole of a unit inertia under zero-order hold stays inside the circle."""


@dataclass(frozen=True)
class Condition:
    """``lhs relation rhs`` for one controller (and one joint, or all: ``joint`` None); see the module docstring.

    ``quantity`` and ``bound`` say what the two sides are, ``note`` what the condition means for this
    arm, ``source`` where it comes from, ``kind`` what sort of statement it is.
    """

    controller: str
    name: str
    joint: str | None
    quantity: str
    lhs: float
    relation: str
    rhs: float
    bound: str
    holds: bool
    note: str
    source: str
    kind: str

    @property
    def text(self) -> str:
        """One line: the comparison, whether it holds, and the note."""
        verdict = "holds" if self.holds else "FAILS"
        where = f" [{self.joint}]" if self.joint else ""
        return (
            f"{self.controller}{where} {self.name} ({self.kind}): {self.quantity} = {self.lhs:.4g} {self.relation} "
            f"{self.bound} = {self.rhs:.4g}: {verdict}" + (f"; {self.note}" if self.note else "")
        )

    def as_dict(self) -> dict[str, object]:
        """Plain-JSON form."""
        return asdict(self)


def _compare(lhs: float, relation: str, rhs: float) -> bool:
    return {"<": lhs < rhs, "<=": lhs <= rhs, ">": lhs > rhs, ">=": lhs >= rhs}[relation]


def condition(
    controller: str,
    name: str,
    joint: str | None,
    sides: tuple[str, float, str, float, str],
    *,
    note: str = "",
    source: str,
    kind: str,
) -> Condition:
    """A condition, evaluated; ``sides`` is (quantity, lhs, relation, rhs, bound)."""
    quantity, lhs, relation, rhs, bound = sides
    lhs, rhs = float(lhs), float(rhs)
    return Condition(
        controller, name, joint, quantity, lhs, relation, rhs, bound, _compare(lhs, relation, rhs), note, source, kind
    )


def loop_conditions(label: str, prediction: Prediction, *, moving: bool) -> list[Condition]:
    """The spectral radius at every pose: a prediction at the goals (at every pose of a moving reference)."""
    out = []
    for p in prediction.poses:
        decisive = moving or p.pose.goal
        modes = p.growing[:2] or [p.slowest]
        note = "; ".join(m.describe() for m in modes)
        damped = p.least_damped
        if damped is not None and damped not in modes:
            note += f"; least damped {damped.describe()}"
        if not decisive and p.radius > 1.0:
            note += "; on the way: the arm passes it"
        sides = (f"spectral radius at {p.pose.name}", p.radius, "<", 1.0, "unit circle")
        out.append(condition(label, "loop_radius", None, sides, note=note, source="tick map (mjd_transitionFD)",
                             kind="prediction" if decisive else "information"))  # fmt: skip
    return out


def settling_conditions(label: str, prediction: Prediction, facts: ArmFacts, *, band: float) -> list[Condition]:
    """Per set-point segment (the worst of several): the modelled run settles; each joint's goal can be held;
    the first tick's torque, the paper's budget and where dry friction stops each joint."""
    if not prediction.segments:
        return []
    segments = prediction.segments
    out = []
    modelled = [s for s in segments if s.response is not None]
    if modelled:
        worst = max(modelled, key=lambda s: float(np.max(s.figures.max_error / s.figures.limit)))
        f = worst.figures
        j = int(np.argmax(f.max_error / f.limit))
        where = f" (segment {worst.index})" if len(segments) > 1 else ""
        sides = ("largest |error| of the modelled run in the window, deg", np.degrees(f.max_error[j]), "<=",
                 np.degrees(f.limit[j]), "settling band")  # fmt: skip
        note = f"the modelled run's verdict: {worst.verdict}{where}, window from {f.start:.3g} s"
        out.append(condition(label, "settles", facts.joint_names[j], sides, note=note,
                             source="the modelled run (linearised loop, clipping, dry friction)",
                             kind="prediction"))  # fmt: skip
    for j, name in enumerate(facts.joint_names):
        hold = max(segments, key=lambda s: abs(s.bands[j].hold) - s.bands[j].limit)
        b = hold.bands[j]
        sides = ("|torque holding the goal|, Nm", abs(b.hold), "<=", b.limit + b.frictionloss, "limit + dry friction")
        note = f"{b.limit - abs(b.hold):.4g} Nm of the {b.limit:.4g} Nm left for control at the goal"
        out.append(condition(label, "holds_goal", name, sides, note=note, source="mj_inverse at the goal",
                             kind="prediction"))  # fmt: skip
        out.append(_first_tick(label, j, name, segments, facts))
        out.append(_budget(label, j, name, segments, facts))
        rest = max(segments, key=lambda s: s.bands[j].worst)
        out.append(_rest(label, name, rest.bands[j], band))
    return out


def _first_tick(label: str, j: int, name: str, segments: list[SegmentModel], facts: ArmFacts) -> Condition:
    s = max(segments, key=lambda s: abs(s.first_torque[j]))
    where = "first tick" if len(segments) == 1 else f"first tick of segment {s.index} (the largest)"
    clip = s.clipping_ms()
    if clip is None:
        note = "the loop is unstable at the goal: not modelled"
    elif clip[j] > 0:
        note = f"clips for the first {clip[j]:.4g} ms of the modelled run"
    else:
        note = "the modelled run never clips"
    sides = (f"|law's torque| at the {where}, Nm", abs(s.first_torque[j]), "<=", facts.torque_limits[j], "torque limit")
    return condition(label, "first_tick_torque", name, sides, note=note, source="the law's own code",
                     kind="information")  # fmt: skip


def _budget(label: str, j: int, name: str, segments: list[SegmentModel], facts: ArmFacts) -> Condition:
    control = max(abs(s.first_torque[j] - s.rest_torque[j]) for s in segments)
    budget = facts.torque_limits[j] - facts.gravity_max[j]
    sides = ("|law's torque less its torque at rest on the start|, Nm", control, "<=", budget, "limit - max|g|")
    note = f"|g| up to {facts.gravity_max[j]:.4g} Nm over the joint ranges"
    return condition(label, "control_budget", name, sides, note=note, source="the first paper's torque budget",
                     kind="information")  # fmt: skip


def _rest(label: str, name: str, b: RestBand, band: float) -> Condition:
    if b.integrates:
        note = "the law integrates the error: its torque grows until the joint slips (it may stick and slip)"
    elif not np.isfinite(b.worst):
        note = "the law's torque does not overcome dry friction and gravity within pi rad: not held near the goal"
    else:
        note = (f"sliding stops between {np.degrees(b.lower):.3g} and {np.degrees(b.upper):.3g} deg of the goal; "
                "MuJoCo's soft friction then lets the joint creep")  # fmt: skip
    sides = ("farthest rest from the goal, deg", np.degrees(b.worst), "<=", np.degrees(band), "settling band")
    return condition(label, "rest_band", name, sides, note=note, source="dry friction against the law's steady torque",
                     kind="explanation")  # fmt: skip


def sampling_conditions(label: str, prediction: Prediction, *, control_dt: float) -> list[Condition]:
    """The unit-inertia regions with the coupled a and b over the task's poses (explanations).

    b: for each set of joints a mode of T M^-1 D moves, its largest over the poses, those at or beyond the
    limit 2 (else the largest); a: the largest mode of T^2 M^-1 K against 2 b (2 - b) / (2 + b), at the
    pose nearest the region's edge.
    """
    T, out = control_dt, []
    largest: dict[tuple[str, ...], tuple[float, str]] = {}
    for p in prediction.poses:
        for value, joints in _modes(p, p.law.damping):
            if value > largest.get(joints, (-np.inf, ""))[0]:
                largest[joints] = (value, p.pose.name)
    ranked = sorted(largest.items(), key=lambda item: -item[1][0])
    for joints, (value, pose) in [r for r in ranked if T * r[1][0] >= DERIVATIVE_LIMIT] or ranked[:1]:
        sides = (f"b = T lambda(M^-1 D) at {pose}", T * value, "<", DERIVATIVE_LIMIT, "unit-inertia limit")
        note = f"on {'+'.join(joints)}; a unit inertia under zero-order hold (the tick map decides)"
        out.append(condition(label, "derivative_sampling", None, sides, note=note,
                             source="unit inertia, zero-order hold", kind="explanation"))  # fmt: skip
    worst_a = max(prediction.poses, key=lambda p: _a_margin(p, T))
    a, joints = _modes(worst_a, worst_a.law.stiffness)[0]
    b = T * _modes(worst_a, worst_a.law.damping)[0][0]
    bound = 2 * b * (2 - b) / (2 + b)
    sides = (f"a = T^2 lambda(M^-1 K) at {worst_a.pose.name}", T * T * a, "<", bound, "2 b (2 - b) / (2 + b)")
    note = (f"on {'+'.join(joints)}, b = {b:.4g}; a unit inertia under zero-order hold with the backward-difference "
            "velocity (true velocity: a < 2 b); the tick map decides")  # fmt: skip
    out.append(condition(label, "proportional_sampling", None, sides, note=note,
                         source="unit inertia, zero-order hold, backward difference", kind="explanation"))  # fmt: skip
    return out


def _modes(p: PoseLoop, gain: np.ndarray) -> list[tuple[float, tuple[str, ...]]]:
    """Eigenvalues of M^-1 ``gain`` at pose ``p`` (the largest first), with the joints of each eigenvector."""
    values, vectors = np.linalg.eig(np.linalg.solve(p.inertia, gain))
    out = []
    for i in np.argsort(-values.real):
        share = np.abs(vectors[:, i])
        joints = tuple(nm for nm, s in zip(p.joint_names, share, strict=True) if s >= INVOLVED * share.max())
        out.append((float(values[i].real), joints))
    return out


def _a_margin(p: PoseLoop, T: float) -> float:
    a = T * T * _modes(p, p.law.stiffness)[0][0]
    b = T * _modes(p, p.law.damping)[0][0]
    bound = 2 * b * (2 - b) / (2 + b)
    return a / bound if bound > 0 else np.inf


def positive_gains(label: str, controller: Controller) -> Condition:
    """Every gain of every joint positive."""
    smallest = min(float(np.min(v)) for v in controller.gains.values())
    sides = (f"smallest of {', '.join(controller.gain_names) or 'no gains'}", smallest, ">", 0.0, "zero")
    return condition(label, "positive_gains", None, sides, source="gains positive definite", kind="information")


def eq15(label: str, controller: ShapedPD, facts: ArmFacts) -> Condition:
    """The first paper's eq. 15 for asinh: lambda_min(B) / (delta_v + 1) > lambda_max(Kv)."""
    b_min, kv_max = float(facts.damping.min()), float(np.max(controller.gains["kv"]))
    need = (EQ15_DELTA + 1.0) * kv_max
    damping = ", ".join(f"{v:.3g}" for v in facts.damping)
    sides = (
        f"lambda_min(B) / (delta_v + 1) = {b_min:.4g} / {EQ15_DELTA + 1:g}",
        b_min / (EQ15_DELTA + 1.0),
        ">",
        kv_max,
        "lambda_max(Kv)",
    )
    note = (f"a sufficient condition of the continuous arm: viscous friction above {need:.4g} Nm s/rad on every "
            f"joint (this arm: {damping} Nm s/rad)")  # fmt: skip
    return condition(label, "eq15", None, sides, note=note, source="first paper, eq. 15 (delta_v at its least, 3)",
                     kind="explanation")  # fmt: skip


def pid_routh(label: str, controller: PID, facts: ArmFacts) -> list[Condition]:
    """Per joint: (Kd + b) Kp > I Ki with the largest inertia of the task (one continuous joint)."""
    g, out = controller.gains, []
    n = facts.inertia_max.shape
    kp, ki, kd = (np.broadcast_to(g[k], n) for k in ("kp", "ki", "kd"))
    for j, name in enumerate(facts.joint_names):
        lhs = (kd[j] + facts.damping[j]) * kp[j]
        need = lhs / ki[j] if ki[j] > 0 else np.inf
        sides = ("(Kd + b) Kp", lhs, ">", facts.inertia_max[j] * ki[j], f"I Ki, I = {facts.inertia_max[j]:.4g} kg m^2")
        note = f"one continuous joint: needs I < {need:.4g} kg m^2 (I: the largest over the task)"
        out.append(condition(label, "pid_routh", name, sides, note=note, source="Routh-Hurwitz of the PI-D loop",
                             kind="explanation"))  # fmt: skip
    return out


def conditions_of(
    label: str, controller: Controller, prediction: Prediction, facts: ArmFacts, *, band: float, moving: bool
) -> list[Condition]:
    """Every condition of one controller: the prediction's, the information, the explanations that apply."""
    out = loop_conditions(label, prediction, moving=moving)
    out += settling_conditions(label, prediction, facts, band=band)
    out.append(positive_gains(label, controller))
    out += sampling_conditions(label, prediction, control_dt=facts.control_dt)
    if isinstance(controller, ShapedPD) and controller.shaping is ASINH:
        out.append(eq15(label, controller, facts))
    if isinstance(controller, PID):
        out += pid_routh(label, controller, facts)
    return out
