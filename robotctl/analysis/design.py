"""Gains designed from the model (``gains: auto``): each joint as fast as its torque and its sampled loop allow.

For a controller whose spec says ``gains: auto`` (or ``{auto: {bandwidth_hz: ..., damping_ratio: ...}}``),
the gains come from the resolved experiment, before it runs:

1. **The arm over the task.** The simulated arm's mass matrix at the poses the reference visits
   (:func:`robotctl.analysis.arm.task_poses`): each joint's largest diagonal entry (armature
   included) is the inertia m the design assumes; the torque left for control, the limit minus
   the largest |g| over those poses; each joint's largest step between set-points; its dry and
   viscous friction.
2. **A bandwidth per joint.** ``bandwidth_hz`` when given; else the highest of: the control rate
   over :data:`RATE_SHARE_INVERSE` (a loop sampled 20 times per period of its bandwidth), and, for
   a joint that steps, the bandwidth whose modelled step saturates the torque for no longer than
   :data:`SATURATION_S` (:func:`modelled_saturation`: the joint alone, m qddot = tau - b qdot, the
   law's own code every tick, the torque held and clipped to the control budget).
3. **Gains from the bandwidth.** The law's :meth:`~robotctl.control.Controller.design_gains`
   (a PD's Kp = m omega^2, Kv = 2 zeta m omega, per unit inertia for computed torque, a PID's poles
   at omega; a user's law may implement it, else ``gains: auto`` is refused).
4. **The sampled loop with margin.** The loop with every gain doubled (:data:`GAIN_MARGIN`) must be
   stable by ``stability`` (a :data:`Stability`; :func:`sampled_loop`, ``robotctl check``'s own
   spectral radius, unless another is given); if not, every joint's bandwidth is capped at the
   largest common value for which it is.
5. **The task on the simulated arm.** The experiment runs with the gains (the engine, MuJoCo):
   for a joint whose torque clips later than :data:`SATURATION_S` after a segment's start, the
   joint that drives it most (the joints drive each other: the model of step 2 leaves that out)
   has its bandwidth lowered by :data:`BACKOFF`; while none clips that long, the joints step 2 set
   are raised by 1 / BACKOFF while the loop stays stable with margin; the task runs again,
   :data:`REFINEMENTS` times at most; a run that diverges lowers every joint's. Skipped when
   ``bandwidth_hz`` is given.
6. **What friction leaves.** Where dry friction F_s lets each joint stop (the error at which the
   law's steady torque equals F_s): a joint whose rest band exceeds half the settling band is
   named, with what limited its gains (the torque limit, the sampled loop, the given bandwidth).

The stability test is the check's: the spectral radius of the tick map the engine runs, at the poses
``robotctl check`` reads, so that the check predicts the designed loop stable with a gain margin of 2.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from robotctl.analysis.arm import joint_inertia, mass_matrices, task_poses
from robotctl.analysis.check import modelled_segments
from robotctl.analysis.law import OperatingPoint
from robotctl.analysis.loop import tick_map
from robotctl.analysis.prediction import LoopAnalysis
from robotctl.analysis.prediction import task_poses as check_poses
from robotctl.build import Experiment, build
from robotctl.control import ControlContext, Controller, DesignTarget, GainDesignError
from robotctl.control.loading import controller_class
from robotctl.errors import SpecError
from robotctl.logs import Status
from robotctl.sim.faults import evaluating
from robotctl.spec import AutoGains, AutoGainsOptions, Spec, spec_from_dict

Stability = Callable[[Experiment], Callable[[Controller], float]]
"""``stability(experiment)(controller)``: a measure of the controller's loop on the experiment's arm and task,
below 1 when stable (:func:`sampled_loop`: the check's spectral radius)."""

RATE_SHARE_INVERSE = 20
"""A joint's bandwidth is at most the control rate over this (rad/s: 2 pi / (20 T))."""

SATURATION_S = 0.05
"""s: a modelled step may clip the torque up to this long (the first ticks of a step from rest)."""

GAIN_MARGIN = 2.0
"""The designed loop stays stable with every gain multiplied by this."""

FRICTION_SHARE = 0.5
"""A joint whose dry friction rest band exceeds this share of the settling band is named."""

MODEL_HORIZON_S = 0.5
"""s: how long :func:`modelled_saturation` runs a step."""

LOWEST_OMEGA = 0.05
"""rad/s: the low end of the bandwidth searches."""

BISECTIONS = 20
"""Halvings (in log scale) of each bandwidth search."""

BACKOFF = 0.8
"""Factor on the bandwidth of a joint that clips too long in the run of the task (step 5)."""

REFINEMENTS = 12
"""Runs of the task at most in step 5."""

SIGNIFICANT = 3
"""Significant figures (Hz) the searched bandwidths are rounded down to before the runs of step 5."""

LIMITED_BY = ("control rate", "torque limit", "sampled loop", "bandwidth_hz")
"""What sets a joint's designed bandwidth."""


@dataclass(frozen=True)
class JointDesign:
    """One joint's design: its bandwidth and what set it, and what the model says of it."""

    joint: str
    bandwidth_hz: float
    limited_by: str  # one of LIMITED_BY
    inertia: float  # kg m^2, the largest diagonal entry of M(q) over the task
    budget: float  # Nm: the torque limit minus the largest |g| over the task
    step: float  # rad: the joint's largest step between set-points
    saturation_ms: float  # how long the torque clips after a segment's start at most: in the run (or the model)
    rest_band_deg: float  # where dry friction lets the joint stop at best
    band_deg: float  # the settling band

    def as_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class GainDesign:
    """The designed gains of one controller (``label``, law ``kind``) and what the design found."""

    label: str
    kind: str
    gains: dict[str, list[float]]
    joints: tuple[JointDesign, ...]
    stability: float  # the stability measure with every gain times GAIN_MARGIN (below 1: stable)
    notes: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        """Plain-JSON form (``summary.json``'s ``designed_gains``, ``robotctl check --design --json``)."""
        return {
            "controller": self.label,
            "kind": self.kind,
            "gains": self.gains,
            "joints": [j.as_dict() for j in self.joints],
            "stability_with_margin": self.stability,
            "gain_margin": GAIN_MARGIN,
            "notes": list(self.notes),
        }


def summary_line(design: Mapping[str, Any]) -> str:
    """One line of a design (:meth:`GainDesign.as_dict`): the gains, the bandwidths and how many notes (what
    ``robotctl run`` prints before running)."""
    gains = "; ".join(f"{g} " + " ".join(f"{v:.4g}" for v in values) for g, values in design["gains"].items())
    hz = " ".join(f"{j['bandwidth_hz']:.3g}" for j in design["joints"])
    notes = design["notes"]
    said = f"; {len(notes)} note{'s' * (len(notes) != 1)}: `robotctl check --design SPEC`" if notes else ""
    return f"designed gains of {design['controller']}: {gains} (bandwidths {hz} Hz){said}"


@dataclass(frozen=True)
class ArmOverTask:
    """What the design reads of the simulated arm over the task, per controlled joint ``(n,)``."""

    inertia: np.ndarray  # kg m^2, the largest diagonal entry of M(q) over the task's poses
    coupling: np.ndarray  # (n, n) kg m^2, the largest |M_ij(q)| over those poses
    budget: np.ndarray  # Nm, the torque limit minus the largest |g| over those poses (at least 1 % of the limit)
    steps: np.ndarray  # rad, the largest step between set-points
    frictionloss: np.ndarray  # Nm
    damping: np.ndarray  # Nm s/rad
    band: float  # rad, the settling band
    holds: np.ndarray  # bool: the limit exceeds the largest |g|


def arm_over_task(exp: Experiment) -> ArmOverTask:
    """The simulated arm of ``exp`` over its task."""
    plant, schedule = exp.plant, exp.schedule
    poses = task_poses(schedule, exp.control_dt)
    coupling = np.abs(mass_matrices(plant, poses)).max(axis=0)
    diagonal = joint_inertia(plant, poses).max(axis=0)
    limits = plant.torque_limits
    gravity = np.abs(plant.gravity_torque(poses)).max(axis=0)
    steps, start = np.zeros(plant.n_joints), schedule.q0
    for seg in schedule.segments:
        if seg.motion is None:
            steps = np.maximum(steps, np.abs(seg.q_d - start))
        start = seg.q_d
    return ArmOverTask(
        inertia=diagonal,
        coupling=coupling,
        budget=np.maximum(limits - gravity, 0.01 * limits),
        steps=steps,
        frictionloss=plant.frictionloss,
        damping=plant.damping,
        band=math.radians(exp.spec.metrics.settling_band_deg),
        holds=limits > gravity,
    )


def _context(controller: Controller, inertia: np.ndarray, dt: float) -> ControlContext:
    """A ``(1, n)`` context for the law alone: no gravity, M = diag(inertia) and no bias for a law that asks."""
    n = inertia.size
    ctx = ControlContext((1, n), dt=dt)
    if "mass_matrix" in controller.needs:
        ctx.mass_matrix = np.diag(inertia)[None]
    if "bias" in controller.needs:
        ctx.bias = np.zeros((1, n))
    return ctx


def modelled_saturation(controller: Controller, arm: ArmOverTask, *, control_dt: float, substeps: int) -> np.ndarray:
    """Per joint, how long a step from rest clips the torque, s: the end of the last clipped tick within
    :data:`MODEL_HORIZON_S`.

    Each joint alone: inertia ``arm.inertia``, viscous damping, no gravity (a compensating law
    cancels it; the budget is what is left of the limit), stepping ``arm.steps`` from rest. Every
    tick the law's own :meth:`~Controller.torque` on the exact position and the backward-difference
    velocity; the torque held over ``substeps`` semi-implicit steps, clipped to ``arm.budget``.
    """
    m, b, budget, goal = arm.inertia, arm.damping, arm.budget, arm.steps
    ctx = _context(controller, m, control_dt)
    ctx.q_ref[0] = goal
    controller.reset(ctx)
    x, v, previous = np.zeros(m.size), np.zeros(m.size), np.zeros(m.size)
    clipped_until = np.zeros(m.size)
    h = control_dt / substeps
    for k in range(round(MODEL_HORIZON_S / control_dt)):
        ctx.t = k * control_dt
        ctx.q_meas[0] = x
        ctx.qdot_est[0] = (x - previous) / control_dt
        ctx.error[0] = goal - x
        previous = x.copy()
        tau = np.array(controller.torque(ctx)[0])
        clipped_until[np.abs(tau) > budget] = (k + 1) * control_dt
        u = np.clip(tau, -budget, budget)
        for _ in range(substeps):
            v = (v + h * u / m) / (1.0 + h * b / m)
            x = x + h * v
    return clipped_until


def rest_band(controller: Controller, arm: ArmOverTask, *, control_dt: float) -> np.ndarray:
    """Per joint, rad: the error at which the law's steady torque (at rest, its first tick) equals the joint's dry
    friction: dry friction can hold the joint anywhere within it. 0 without dry friction, and for a joint whose
    torque at rest grows tick by tick (an integrator pushes through friction in the end)."""
    ctx = _context(controller, arm.inertia, control_dt)

    def steady(e: np.ndarray, ticks: int = 1) -> np.ndarray:
        ctx.error[0], ctx.qdot_est[0] = e, 0.0
        controller.reset(ctx)
        for _ in range(ticks):
            tau = np.abs(np.array(controller.torque(ctx)[0]))
        return tau

    probe = np.full(arm.inertia.size, arm.band)
    integrates = steady(probe, ticks=2) > steady(probe) * (1.0 + 1e-9)

    lo, hi = np.zeros(arm.inertia.size), np.full(arm.inertia.size, math.pi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        below = steady(mid) < arm.frictionloss
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return np.where((arm.frictionloss > 0) & ~integrates, hi, 0.0)


def sampled_loop(exp: Experiment) -> Callable[[Controller], float]:
    """The check's own stability test of the experiment's loop (:mod:`robotctl.analysis.prediction`): for a
    controller, the largest spectral radius of the tick map the engine runs (MuJoCo's transition Jacobians of
    a tick's physics steps, zero-order hold, encoders, backward-difference velocity, delay, the law's own
    Jacobian) over the poses ``robotctl check`` reads (q0, a third and two thirds of the way and the goal of
    each modelled segment; a moving reference at six times). Below 1: stable. The arm's side is linearised
    once per pose; each call linearises the law."""
    analysis = LoopAnalysis(exp.robot, exp.plant, control_dt=exp.control_dt, substeps=exp.substeps,
                            delay_ticks=exp.delay_ticks, encoders=exp.encoders)  # fmt: skip
    poses = check_poses(exp.schedule, modelled_segments(exp.schedule))
    plants = [analysis.arm.at(p.q, p.qdot, p.qddot) for p in poses]
    limits, names = analysis.plant.torque_limits, exp.robot.joint_names

    def radius(controller: Controller) -> float:
        lineariser = analysis.lineariser(controller, exp.schedule)
        worst = 0.0
        for pose, plant in zip(poses, plants, strict=True):
            law = lineariser.linearise(OperatingPoint(pose.t, pose.q, pose.qdot, pose.qddot, pose.q, pose.qdot))
            loop = tick_map(plant, law, limits=limits, delay_ticks=exp.delay_ticks, control_dt=exp.control_dt,
                            joint_names=names)  # fmt: skip
            worst = max(worst, float(loop.spectral_radius()))
        return worst

    return radius


class _Designer:
    """The design of one controller of ``exp``: gains of a bandwidth vector, and the model's figures of them."""

    def __init__(self, exp: Experiment, label: str, options: AutoGainsOptions, stability: Stability) -> None:
        self.exp, self.label, self.options, self.radius = exp, label, options, stability(exp)
        self.cls = type(exp.controllers[label])
        if not self.cls.designable():
            raise GainDesignError(self.cls.__name__)
        self.gravity = exp.controllers[label].gravity_option
        self.arm = arm_over_task(exp)
        self.field = f"controllers[{list(exp.controllers).index(label)}].gains: auto"  # the spec's, in errors

    def controller(self, omega: np.ndarray, scale: float = 1.0) -> Controller:
        arm = self.arm
        target = DesignTarget(omega, float(self.options.damping_ratio), arm.inertia, arm.budget, self.exp.control_dt)
        gains = self.cls.design_gains(target)
        return self.cls({k: scale * np.asarray(v, dtype=float) for k, v in gains.items()},
                        gravity_compensation=self.gravity)  # fmt: skip

    def measure(self, omega: np.ndarray) -> float:
        """The stability measure with every gain times :data:`GAIN_MARGIN`."""
        return self.radius(self.controller(omega, GAIN_MARGIN))

    def saturation(self, omega: np.ndarray) -> np.ndarray:
        return modelled_saturation(self.controller(omega), self.arm, control_dt=self.exp.control_dt,
                                   substeps=self.exp.substeps)  # fmt: skip

    def unsaturated(self, top: np.ndarray) -> np.ndarray:
        """Per joint, the highest bandwidth (rad/s, at most ``top``) whose modelled step clips no longer than
        :data:`SATURATION_S` (bisection in log scale, every joint at once)."""
        ok = self.saturation(top) <= SATURATION_S
        lo, hi = np.full(top.size, math.log(LOWEST_OMEGA)), np.log(top)
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            fits = self.saturation(np.exp(mid)) <= SATURATION_S
            lo, hi = np.where(fits, mid, lo), np.where(fits, hi, mid)
        return np.where(ok, top, np.exp(lo))

    def capped(self, omega: np.ndarray) -> tuple[np.ndarray, float]:
        """``omega`` capped at the largest common bandwidth whose loop :meth:`measure` calls stable, and its measure."""
        measure = self.measure(omega)
        if measure < 1.0:
            return omega, measure
        lo, hi = math.log(LOWEST_OMEGA), math.log(float(omega.max()))
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            if self.measure(np.minimum(omega, math.exp(mid))) < 1.0:
                lo = mid
            else:
                hi = mid
        capped = np.minimum(omega, math.exp(lo))
        return capped, self.measure(capped)

    def clipping(self, omega: np.ndarray) -> np.ndarray:
        """Per joint, s: how long after a segment's start the torque still clips, at most over the segments, in the
        run of the task on the simulated arm (the engine); infinite when the run diverges."""
        exp = self.exp
        traj = exp.engine().run(self.controller(omega), exp.schedule).trajectory(0)
        if traj.status == Status.FAILED:  # a user law's fault: no gains make it run
            raise SpecError(f"{exp.spec.where}: {self.field}: the design's run of the task failed: {traj.message}")
        if traj.status != Status.OK:
            return np.full(omega.size, math.inf)
        clipped = traj.tau_cmd != traj.tau_applied
        late = np.zeros(omega.size)
        for seg in exp.schedule.segments:
            rows = np.flatnonzero((traj.time >= seg.start - 1e-12) & (traj.time < seg.end - 1e-12))
            hit = clipped[rows]
            for j in np.flatnonzero(hit.any(axis=0)):
                last = traj.time[rows[np.flatnonzero(hit[:, j])[-1]]] + exp.control_dt
                late[j] = max(late[j], last - seg.start)
        return late

    def refined(
        self, omega: np.ndarray, *, raisable: np.ndarray, ceiling: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Step 5 on the run of the task: for a joint that clips too long, the joint that drives it most is
        lowered by :data:`BACKOFF` (and stays at most there): of its own step and the others' moves, the largest
        |M_ij| omega_j^2 step_j (inertia times the acceleration a step asks of joint j); while none clips too
        long, the ``raisable`` ones (set by the joint-alone model's torque limit) are raised by 1 / BACKOFF up
        to ``ceiling`` (rad/s), as long as :meth:`measure` keeps the loop stable.
        Returns (omega, how long each joint clips in the run of it, s, which joints the run held down, the
        measure of omega)."""
        held = np.zeros(omega.size, dtype=bool)
        measure = self.measure(omega)
        late = self.clipping(omega)
        for _ in range(REFINEMENTS):
            over = late > SATURATION_S + 1e-12 if np.isfinite(late).all() else np.ones(omega.size, dtype=bool)
            if over.any():
                drive = self.arm.coupling * (omega**2 * np.maximum(self.arm.steps, 0.0))[None, :]
                lower = np.zeros(omega.size, dtype=bool)
                lower[[int(np.argmax(drive[i])) if drive[i].max() > 0 else i for i in np.flatnonzero(over)]] = True
                omega, held = np.where(lower, BACKOFF * omega, omega), held | lower
            else:
                up = raisable & ~held & (omega / BACKOFF <= ceiling)
                if not up.any():
                    break
                trial = np.where(up, omega / BACKOFF, omega)
                trial_measure = self.measure(trial)
                if trial_measure >= 1.0:
                    break
                omega, measure = trial, trial_measure
            late = self.clipping(omega)
        if (late > SATURATION_S + 1e-12).any() or not np.isfinite(late).all():
            measure = self.measure(omega)  # the last lowering was not run again: measured as it is
        return omega, late, held, measure

    def design(self) -> GainDesign:
        exp, arm = self.exp, self.arm
        n = arm.inertia.size
        if self.options.bandwidth_hz is not None:
            omega = np.full(n, 2.0 * math.pi * float(self.options.bandwidth_hz))
            limited = np.full(n, "bandwidth_hz", dtype=object)
            measure = self.measure(omega)
            saturation = self.saturation(omega)
        else:
            top = np.full(n, 2.0 * math.pi / (RATE_SHARE_INVERSE * exp.control_dt))
            unsaturated = np.where(arm.steps > 0, self.unsaturated(top), top)
            capped = rounded_down(self.capped(unsaturated)[0])
            ceiling = np.minimum(top, capped.max())
            omega, saturation, held, measure = self.refined(capped, raisable=unsaturated < ceiling, ceiling=ceiling)
            limited = np.where(omega >= top * (1 - 1e-9), "control rate", "sampled loop").astype(object)
            limited[held | (unsaturated < capped.max()) & (omega < ceiling * BACKOFF)] = "torque limit"
        controller = self.controller(omega)
        rest = rest_band(controller, arm, control_dt=exp.control_dt)
        names = exp.robot.joint_names
        joints = tuple(
            JointDesign(name, float(omega[j] / (2 * math.pi)), str(limited[j]), float(arm.inertia[j]),
                        float(arm.budget[j]), float(arm.steps[j]), float(1e3 * saturation[j]),
                        float(math.degrees(rest[j])), float(math.degrees(arm.band)))
            for j, name in enumerate(names)
        )  # fmt: skip
        notes = self.notes(joints, measure)
        gains = {k: [float(x) for x in np.broadcast_to(v, (n,))] for k, v in controller.gains.items()}
        return GainDesign(self.label, self.cls.__name__, gains, joints, float(measure), tuple(notes))

    def notes(self, joints: tuple[JointDesign, ...], measure: float) -> list[str]:
        """What the design could not give: the goal held against gravity, the rest band, the stable loop."""
        out = []
        for j, joint in zip(range(len(joints)), joints, strict=True):
            if not self.arm.holds[j]:
                out.append(f"{joint.joint}: gravity needs more than its torque limit somewhere on the task")
            if joint.rest_band_deg > FRICTION_SHARE * joint.band_deg:
                out.append(
                    f"{joint.joint}: dry friction {self.arm.frictionloss[j]:.3g} Nm stops it within "
                    f"{joint.rest_band_deg:.3g} deg of the goal at best, against a {joint.band_deg:.3g} deg band: "
                    f"the {joint.limited_by} allows no stiffer gains"
                )
            if joint.limited_by == "bandwidth_hz" and joint.saturation_ms > 1e3 * SATURATION_S:
                out.append(f"{joint.joint}: its modelled step clips the torque for {joint.saturation_ms:.3g} ms")
        if measure >= 1.0:
            out.append(f"the loop with every gain doubled is outside the stable region (measure {measure:.3g} >= 1)")
        return out


def rounded_down(omega: np.ndarray) -> np.ndarray:
    """rad/s: each bandwidth rounded down to :data:`SIGNIFICANT` significant figures in Hz, so that the design
    does not hang on the last bits of the searches (a search's end moves with rounding; its figures do not)."""
    hz = np.asarray(omega, dtype=float) / (2.0 * math.pi)
    scale = 10.0 ** (np.floor(np.log10(hz)) - (SIGNIFICANT - 1))
    return 2.0 * math.pi * np.floor(hz / scale) * scale


def design(
    exp: Experiment, label: str, options: AutoGainsOptions, *, stability: Stability = sampled_loop
) -> GainDesign:
    """The designed gains of controller ``label`` of ``exp`` (its own gains are not read); see the module docstring."""
    return _Designer(exp, label, options, stability).design()


def designed_spec(spec: Spec, *, stability: Stability = sampled_loop) -> tuple[Spec, dict[str, GainDesign]]:
    """``spec`` with every ``gains: auto`` replaced by designed gains, and the designs by controller label.

    A spec without ``auto`` comes back as it is. The experiment is built once with placeholder
    gains (ones) for the designed controllers, which the design does not read; a law that cannot be
    designed keeps its ``auto``, so that :func:`~robotctl.build.build` reports it with every other
    problem of the spec.
    """
    designed = [i for i, c in enumerate(spec.controllers) if c.designed]
    if not designed:
        return spec, {}
    data = spec.model_dump(mode="json")
    for i in designed:
        try:
            cls = controller_class(spec.controllers[i].kind, base_dir=spec.folder)
        except (SpecError, KeyError):  # the kind's own error, worded by build with the others
            continue
        if cls.designable():
            data["controllers"][i]["gains"] = {g: [1.0] for g in cls.gain_names}
    exp = build(spec_from_dict(data, source=spec.source))
    designs = {}
    for i in designed:
        c = spec.controllers[i]
        options = c.gains.auto if isinstance(c.gains, AutoGains) else AutoGainsOptions()
        law = type(exp.controllers[c.name])  # designable: build refused any other
        where = f"{spec.where}: controllers[{i}].gains: auto: the design could not evaluate {law.__name__}"
        with evaluating(law, error=partial(_design_fault, where)):
            designs[c.name] = design(exp, c.name, options, stability=stability)
        data["controllers"][i]["gains"] = designs[c.name].gains
    return spec_from_dict(data, source=spec.source), designs


def _design_fault(where: str, why: str) -> SpecError:
    return SpecError(f"{where}: {why}")


def build_designed(spec: Spec, *, stability: Stability = sampled_loop) -> Experiment:
    """:func:`designed_spec`, then :func:`~robotctl.build.build`: the experiment, its designs attached
    (:attr:`~robotctl.build.Experiment.designs`, as plain mappings)."""
    resolved, designs = designed_spec(spec, stability=stability)
    exp = build(resolved)
    return dataclasses.replace(exp, designs={label: d.as_dict() for label, d in designs.items()}) if designs else exp
