"""Conditions on a controller's gains and an arm, each with the numbers on both sides.

Every condition is a :class:`Condition`: ``lhs relation rhs``, whether it holds, and one line that
says it in the arm's numbers. Which conditions apply depends on the law's structure:

- shaped regulators tau = Kp f(q~) - Kv f(qdot) + g (:class:`~robotctl.control.ShapedPD`: pd,
  asinh, atanh, and any subclass): positive gains; for asinh the first paper's eq. 15,
  lambda_min(B) / (delta_v + 1) > lambda_max(Kv), stated as printed with delta_v at its least
  (3, the Shafer-Fink constant as the velocity range shrinks to 0: the proof asks at least this);
- every law with a proportional gain: the torque of the first tick of each segment, at rest at
  the previous set-point (q0 for the first), |Kp f(q~0) + g(q_start)| (g only when compensated;
  PID adds its first integral step), against the actuator's limit; and the paper's own budget:
  the largest |Kp f(q~0)| over the segments against the limit minus the largest |g| over the
  joint ranges (the torque left for control where gravity is worst);
- the sampled-data limits of a control period dt on the smallest joint inertia m of the task
  (armature included): the derivative term Kv dt / m < 2 (Kd for PID; the damping pole of the
  backward-difference velocity leaves the unit circle beyond), and the proportional term
  Kp dt^2 / m < 4 (f's slope at 0 times Kp: the discrete oscillator's limit); for any law that
  declares its proportional or damping gain (:attr:`~robotctl.control.Controller.proportional_gain`,
  :attr:`~robotctl.control.Controller.damping_gain`: pd_plus, a user's law), these and positive gains
  (computed torque's gains are per unit inertia: Kv dt < 2, Kp dt^2 < 4);
- PI-D loops (pid): Routh-Hurwitz of I s^3 + (Kd + b) s^2 + Kp s + Ki, i.e. (Kd + b) Kp > I Ki,
  with the largest inertia I of the task (the hardest case).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from robotctl.analysis.arm import ArmFacts
from robotctl.control import PID, Controller, ShapedPD
from robotctl.control.regulators import ASINH
from robotctl.robot import Robot
from robotctl.tasks import Schedule

EQ15_DELTA = 3.0
"""The least delta_v^u of the first paper's Property 3.2 (gamma^u >= 2 as the range shrinks to 0)."""

DERIVATIVE_LIMIT = 2.0
PROPORTIONAL_LIMIT = 4.0


@dataclass(frozen=True)
class Condition:
    """``lhs relation rhs`` for one controller (and one joint, or all: ``joint`` None).

    ``quantity`` and ``bound`` say what the two sides are, ``note`` what the condition asks of this
    arm in its own numbers, ``source`` where the condition comes from.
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

    @property
    def text(self) -> str:
        """One line: the comparison, whether it holds, and the note."""
        verdict = "holds" if self.holds else "FAILS"
        where = f" [{self.joint}]" if self.joint else ""
        return (
            f"{self.controller}{where} {self.name}: {self.quantity} = {self.lhs:.4g} {self.relation} "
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
) -> Condition:
    """A condition, evaluated; ``sides`` is (quantity, lhs, relation, rhs, bound)."""
    quantity, lhs, relation, rhs, bound = sides
    lhs, rhs = float(lhs), float(rhs)
    return Condition(
        controller, name, joint, quantity, lhs, relation, rhs, bound, _compare(lhs, relation, rhs), note, source
    )


def segment_starts(schedule: Schedule) -> list[tuple[np.ndarray, np.ndarray]]:
    """(start, step) of every segment, rad: at rest at the previous set-point (q0 for the first)."""
    out, start = [], schedule.q0
    for seg in schedule.segments:
        out.append((start, seg.q_d - start))
        start = seg.q_d
    return out


def proportional_torque(controller: Controller, step: np.ndarray, dt: float) -> np.ndarray:
    """The law's torque (Nm) at the first tick of a step ``step`` (rad) from rest, gravity left out."""
    g = controller.gains
    if isinstance(controller, ShapedPD):
        return g["kp"] * controller.shaping.f(step)
    if isinstance(controller, PID):
        return g["kp"] * step + g["ki"] * step * dt
    raise TypeError(type(controller).__name__)


def first_tick_torque(
    label: str, controller: Controller, robot: Robot, schedule: Schedule, facts: ArmFacts
) -> list[Condition]:
    """Per joint: the worst first-tick torque over the segments against the limit, and the paper's budget."""
    out = []
    torques, controls = [], []
    for start, step in segment_starts(schedule):
        p = proportional_torque(controller, step, facts.control_dt)
        g = robot.gravity_torque(start) if controller.gravity_compensation else np.zeros_like(p)
        torques.append(np.abs(p + g))
        controls.append(np.abs(p))
    torques, controls = np.max(torques, axis=0), np.max(controls, axis=0)
    budget = facts.torque_limits - facts.gravity_max
    where = "first tick" if len(schedule.segments) == 1 else "worst first tick"
    gravity = " + g(q0)" if controller.gravity_compensation else ""
    for j, name in enumerate(facts.joint_names):
        limit = facts.torque_limits[j]
        sides = (f"|Kp f(q~0){gravity}| at the {where}, Nm", torques[j], "<=", limit, "torque limit")
        out.append(condition(label, "first_tick_torque", name, sides, source="saturation"))
        sides = ("|Kp f(q~0)|, Nm", controls[j], "<=", budget[j], "limit - max|g|")
        note = f"|g| up to {facts.gravity_max[j]:.4g} Nm over the joint ranges"
        out.append(condition(label, "control_budget", name, sides, note=note, source="the first paper's torque budget"))
    return out


def sampling_limits(label: str, controller: Controller, facts: ArmFacts) -> list[Condition]:
    """Per joint: Kv dt / m < 2 and Kp f'(0) dt^2 / m < 4, m the smallest joint inertia of the task.

    Kv and Kp are the law's declared :attr:`~Controller.damping_gain` and
    :attr:`~Controller.proportional_gain` (each condition only when the law declares that gain); for
    gains per unit inertia (:attr:`~Controller.gains_per_unit_inertia`: computed torque) m is 1.
    """
    g, dt = controller.gains, facts.control_dt
    unit = controller.gains_per_unit_inertia
    m = np.ones_like(facts.inertia_min) if unit else facts.inertia_min
    per = "" if unit else " / m"
    slope = _slope_at_zero(controller) if isinstance(controller, ShapedPD) else 1.0
    damping, proportional = controller.damping_gain, controller.proportional_gain
    out = []
    for j, name in enumerate(facts.joint_names):
        note = f"m = {m[j]:.4g} kg m^2 (smallest over the task)" if not unit else "gains per unit inertia"
        if damping is not None:
            d_value = np.broadcast_to(g[damping], m.shape)[j] * dt / m[j]
            sides = (f"{damping.capitalize()} dt{per}", d_value, "<", DERIVATIVE_LIMIT, "limit")
            out.append(condition(label, "derivative_sampling", name, sides, note=note, source="sampled-data limit"))
        if proportional is not None:
            p_value = np.broadcast_to(g[proportional], m.shape)[j] * slope * dt**2 / m[j]
            sides = (f"{proportional.capitalize()} dt^2{per}", p_value, "<", PROPORTIONAL_LIMIT, "limit")
            out.append(condition(label, "proportional_sampling", name, sides, note=note, source="sampled-data limit"))
    return out


def _slope_at_zero(controller: ShapedPD, h: float = 1e-6) -> float:
    f = controller.shaping.f
    return float((f(np.array(h)) - f(np.array(-h))) / (2 * h))


def positive_gains(label: str, controller: Controller) -> Condition:
    """Every gain of every joint positive (the laws' diagonal gain matrices positive definite)."""
    smallest = min(float(np.min(v)) for v in controller.gains.values())
    sides = (f"smallest of {', '.join(controller.gain_names)}", smallest, ">", 0.0, "zero")
    return condition(label, "positive_gains", None, sides, source="gains positive definite")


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
    note = f"needs viscous friction above {need:.4g} Nm s/rad on every joint (this arm: {damping} Nm s/rad)"
    return condition(label, "eq15", None, sides, note=note, source="first paper, eq. 15 (delta_v at its least, 3)")


def pid_routh(label: str, controller: PID, facts: ArmFacts) -> list[Condition]:
    """Per joint: (Kd + b) Kp > I Ki with the largest inertia of the task."""
    g, out = controller.gains, []
    n = facts.inertia_max.shape
    kp, ki, kd = (np.broadcast_to(g[k], n) for k in ("kp", "ki", "kd"))
    for j, name in enumerate(facts.joint_names):
        lhs = (kd[j] + facts.damping[j]) * kp[j]
        need = lhs / ki[j] if ki[j] > 0 else np.inf
        sides = ("(Kd + b) Kp", lhs, ">", facts.inertia_max[j] * ki[j], f"I Ki, I = {facts.inertia_max[j]:.4g} kg m^2")
        note = f"needs I < {need:.4g} kg m^2 (I: the largest over the task)"
        out.append(condition(label, "pid_routh", name, sides, note=note, source="Routh-Hurwitz of the PI-D loop"))
    return out


def conditions_of(
    label: str, controller: Controller, robot: Robot, schedule: Schedule, facts: ArmFacts
) -> list[Condition]:
    """Every condition that applies to ``controller``'s structure (none for a law that declares nothing).

    Shaped regulators and PID get them all; any other law with a declared proportional or damping
    gain (:attr:`~Controller.proportional_gain`, :attr:`~Controller.damping_gain`) gets positive
    gains and the sampled-data limits of the gains it declares.
    """
    shaped_or_pid = isinstance(controller, ShapedPD | PID)
    if not shaped_or_pid and controller.proportional_gain is None and controller.damping_gain is None:
        return []
    out = [positive_gains(label, controller)]
    if isinstance(controller, ShapedPD) and controller.shaping is ASINH:
        out.append(eq15(label, controller, facts))
    if shaped_or_pid:
        out += first_tick_torque(label, controller, robot, schedule, facts)
    out += sampling_limits(label, controller, facts)
    if isinstance(controller, PID):
        out += pid_routh(label, controller, facts)
    return out
