"""The tuning problem: gains <-> search vectors, the search box, and rollouts -> penalised fitness.

**Search space.** One dimension per (gain, joint), in the controller's gain order and joint order
(for kp/kv: ``kp_1 .. kp_n, kv_1 .. kv_n``, the first paper's particle layout); one for a gain that is
one number for the whole law (``osc``'s kp, ko, zeta: :attr:`~robotctl.control.Controller.scalar_gains`).
The box comes from the spec's ``tune.bounds`` (``{gain: [[lower per joint], [upper per joint]]}``); a
joint whose lower equals its upper, and a gain left out of ``bounds``, stay fixed (at that value, resp.
the starting gain). Without ``bounds``: for ``reyes_3dof`` with the asinh controller, the first paper's box
(section 6.1, :data:`PAPER_BOX`); for every other robot and controller kind (pd and atanh on
reyes_3dof included) ``[0.1 x, 10 x]`` the starting gains (:data:`DEFAULT_RULE`; a zero starting
gain then needs explicit bounds).

Why the paper's box is asinh's only: section 6.1 gives one x_min / x_max for "the proportional
and derivative particles" without naming a controller, then says Table 2's gains of all three
laws were selected by PSO. The box cannot be the one atanh's gains came from: Table 2's atanh
elbow Kv = 3.62 lies above its kv_3 upper bound 3.1 (tuned inside it, atanh starts outside and
is clipped). PD's Table 2 gains lie inside it, but nothing says PD was searched there, and the
units differ (Table 2 gives PD's Kp in Nm/rad, asinh's in Nm: the laws scale q~ differently). The
paper is about the asinh law, so the box is read as the one of its asinh tuning; the other laws
get the rule that follows their own starting gains.

**Torque limits** (the first paper tunes "without saturating the servomotors"): a rollout in which
some commanded torque exceeded its actuator limit at some applied tick is infeasible. Its fitness
is ``J + penalty * (1 + s)``, J its objective, s the fraction of (tick, joint) samples that were
clipped, penalty = ``tune.penalty`` (default 1e6). Any feasible rollout (J < penalty) thus beats any
saturating one, and among saturating ones less saturation wins. A diverged rollout has fitness inf.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robotctl.build import Experiment, per_joint
from robotctl.control import Controller
from robotctl.end_effector import ee_pose_function
from robotctl.errors import RunFailedError, SpecError
from robotctl.execution import Backend
from robotctl.logs import Status
from robotctl.sim import Engine, Rollouts
from robotctl.spec import Spec, TuneSpec
from robotctl.tasks import Schedule
from robotctl.tune.objectives import OBJECTIVES, Evaluated, ObjectiveSettings

PAPER_BOX = {
    "kp": ([0.5823, 1.7, 0.97], [83.19, 138.65, 5.54]),
    "kv": ([2.4, 3.1, 1.55], [28.4, 32.3, 3.1]),
}
"""The first paper's PSO search box (section 6.1), per joint base, shoulder, elbow, Nm: the default
for :data:`PAPER_BOX_KIND` on :data:`PAPER_BOX_ROBOT` (why that kind only: the module docstring)."""

PAPER_BOX_ROBOT = "reyes_3dof"
PAPER_BOX_KIND = "asinh"

DEFAULT_RULE = (0.1, 10.0)
"""Default box elsewhere: [0.1 x, 10 x] the starting gain, per gain and joint."""

SCORE_FIELDS = ("fitness", "objective", "l2_deg", "saturated_fraction", "status")


@dataclass
class Scores:
    """Per-candidate figures of one batch, each ``(B,)``; ``status`` holds ok/diverged/interrupted."""

    fitness: np.ndarray
    objective: np.ndarray
    l2_deg: np.ndarray
    saturated_fraction: np.ndarray
    status: np.ndarray

    @classmethod
    def concat(cls, parts: list[Scores]) -> Scores:
        """The scores of consecutive sub-batches as one."""
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in SCORE_FIELDS))

    @property
    def feasible(self) -> np.ndarray:
        """``(B,)`` bool: the rollout ran to the end (not diverged) and clipped no torque."""
        return (self.status == Status.OK.value) & (self.saturated_fraction == 0)

    def row(self, i: int) -> dict[str, Any]:
        """Candidate ``i`` as plain floats and a status string."""
        return {f: (str(v) if f == "status" else float(v)) for f in SCORE_FIELDS for v in [getattr(self, f)[i]]}


@dataclass
class TuneProblem:
    """Everything a rollout needs, picklable (it is shipped once to each worker).

    ``experiment`` is the resolved experiment whose controller ``label`` is tuned: a batch of
    candidates is that experiment with the controller's gains replaced, one row per candidate
    (:meth:`controller`). ``free`` lists the search dimensions as (gain, joint index; None for a gain that
    is one number for the whole law, :attr:`~robotctl.control.Controller.scalar_gains`); ``start`` holds
    every gain's starting (n,) vector; ``fixed`` the values of the dimensions not searched.
    """

    experiment: Experiment
    label: str
    start: dict[str, np.ndarray]
    free: list[tuple[str, int | None]]
    lower: np.ndarray
    upper: np.ndarray
    fixed: dict[str, np.ndarray]
    objective: str = "l2"
    settings: ObjectiveSettings = field(default_factory=ObjectiveSettings)
    penalty: float = 1e6
    key: str = field(default_factory=lambda: uuid.uuid4().hex)

    @property
    def kind(self) -> str:
        """The tuned controller's kind (a file's path absolute)."""
        return self.experiment.kinds[self.label]

    @property
    def schedule(self) -> Schedule:
        """The task's reference."""
        return self.experiment.schedule

    @property
    def ee_pose(self) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None:
        """The end effector's poses for the task-space objective (a new evaluator each time: nothing to pickle)."""
        return ee_pose_function(self.experiment.robot, [self.schedule])

    @property
    def dim(self) -> int:
        """Number of search dimensions."""
        return len(self.free)

    def x_start(self) -> np.ndarray:
        """The starting gains as a search vector, (dim,)."""
        return np.array([self.start[g][j or 0] for g, j in self.free], dtype=float)

    def gains(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Search vectors (B, dim) -> per gain (B, n) arrays."""
        X = np.asarray(X, dtype=float)
        out = {g: np.repeat(v[None, :], X.shape[0], axis=0) for g, v in self.fixed.items()}
        for col, (g, j) in enumerate(self.free):
            if j is None:  # a scalar gain: every joint's entry
                out[g][:, :] = X[:, col, None]
            else:
                out[g][:, j] = X[:, col]
        return out

    def gain_lists(self, x: np.ndarray) -> dict[str, list[float]]:
        """One search vector (dim,) as per-gain lists of floats (for specs and summaries)."""
        return {g: [float(v) for v in values[0]] for g, values in self.gains(np.asarray(x)[None]).items()}

    def controller(self, X: np.ndarray) -> Controller:
        """The controller with one candidate's gains per rollout, (B, dim) -> gains (B, n)."""
        return self.experiment.controllers[self.label].with_gains(self.gains(X))

    def engine(self, size: int) -> Engine:
        """A one-thread engine for ``size`` rollouts of the experiment."""
        return self.experiment.engine(size)

    def evaluate(self, X: np.ndarray, engine: Engine) -> Scores:
        """Roll out the candidates X (B, dim) on ``engine`` (size B) and score them.

        A rollout whose law failed (:data:`~robotctl.logs.Status.FAILED`: it raised or returned what cannot be
        applied) is no candidate to score but a fault of the law: :class:`~robotctl.errors.RunFailedError`.
        """
        res = engine.run(self.controller(X), self.schedule)
        failed = np.flatnonzero(res.status == Status.FAILED)
        if failed.size:
            raise RunFailedError(self.label, res.messages[int(failed[0])])
        return self.score(res)

    def score(self, res: Rollouts) -> Scores:
        """Objective, L2 index, saturated fraction and penalised fitness of every rollout."""
        ok, K = res.ok, len(res.time) - 1
        evaluated = Evaluated(res, self.schedule, ee_pose=self.ee_pose)
        with np.errstate(all="ignore"):
            l2_deg = np.sqrt(np.square(evaluated.l2_segments)).mean(axis=0)
            J = OBJECTIVES.get(self.objective)(evaluated, self.settings)
            saturated = np.abs(res.tau_cmd[:K]) > res.torque_limits  # applied ticks only
            frac = saturated.mean(axis=(0, 2))
            fitness = np.where(frac > 0, J + self.penalty * (1.0 + frac), J)
        fitness = np.where(ok & np.isfinite(fitness), fitness, np.inf)
        nan = np.full(ok.shape, np.nan)
        return Scores(
            fitness=fitness,
            objective=np.where(ok, J, nan),
            l2_deg=np.where(ok, l2_deg, nan),
            saturated_fraction=np.where(ok, frac, nan),
            status=res.status.astype(str),
        )


def search_box(
    exp: Experiment, label: str, settings: TuneSpec, start: dict[str, np.ndarray]
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per gain, (lower, upper) ``(n,)`` bounds for controller ``label`` of ``exp`` starting at ``start``.

    The rules are in the module docstring.
    """
    spec, robot = exp.spec, exp.robot
    cspec = spec.controllers[[c.name for c in spec.controllers].index(label)]
    gain_names = exp.controllers[label].gain_names
    where = f"{spec.where}: tune.bounds"
    if settings.bounds is not None:
        unknown = sorted(set(settings.bounds) - set(gain_names))
        if unknown:
            raise SpecError(f"{where}: {cspec.kind} has no gain {unknown[0]!r}; its gains: {', '.join(gain_names)}")
        return {
            g: (per_joint(lo, f"tune.bounds.{g}[0]", robot, spec), per_joint(hi, f"tune.bounds.{g}[1]", robot, spec))
            for g, (lo, hi) in settings.bounds.items()
        }
    if spec.robot.model == PAPER_BOX_ROBOT and cspec.kind == PAPER_BOX_KIND:
        return {g: (np.array(lo), np.array(hi)) for g, (lo, hi) in PAPER_BOX.items()}
    lo_f, hi_f = DEFAULT_RULE
    zero = [g for g in gain_names if np.any(start[g] == 0)]
    if zero:
        raise SpecError(
            f"{where}: required: gain {zero[0]} starts at 0, so the default box "
            f"[{lo_f:g} x, {hi_f:g} x] the starting gains is empty; give tune.bounds.{zero[0]}"
        )
    return {g: (lo_f * start[g], hi_f * start[g]) for g in gain_names}


def make_problem(spec: Spec, exp: Experiment, label: str, settings: TuneSpec) -> TuneProblem:
    """The search box and objective for controller ``label`` of ``spec`` (SpecError if unusable)."""
    robot, controller = exp.robot, exp.controllers[label]
    gain_names = controller.gain_names
    start = {g: controller.gains[g].copy() for g in gain_names}  # (n,) each: the spec's, checked per joint
    box = search_box(exp, label, settings, start)
    free, lower, upper = [], [], []
    fixed = {g: start[g].copy() for g in gain_names}
    for g in gain_names:
        if g not in box:
            continue
        joints: list[int | None] = list(range(robot.n_joints))
        if g in controller.scalar_gains:  # one number for the whole law: one dimension
            if np.ptp(box[g][0]) > 0 or np.ptp(box[g][1]) > 0:
                raise SpecError(f"{spec.where}: tune.bounds.{g}: {g} is one number for the whole law; give one bound")
            joints = [None]
        for j in joints:
            lo, hi = box[g][0][j or 0], box[g][1][j or 0]
            if hi > lo:
                free.append((g, j))
                lower.append(lo)
                upper.append(hi)
            else:
                fixed[g][slice(None) if j is None else j] = lo
    if not free:
        raise SpecError(
            f"{spec.where}: tune.bounds: nothing to tune: every gain is fixed (lower == upper or not in bounds)"
        )
    if settings.objective == "position" and exp.schedule.conversion is None:
        raise SpecError(f"{spec.where}: tune.objective: position needs a cartesian task (task.kind: {spec.task.kind})")
    return TuneProblem(
        experiment=exp,
        label=label,
        start=start,
        free=free,
        lower=np.array(lower),
        upper=np.array(upper),
        fixed=fixed,
        objective=settings.objective,
        settings=ObjectiveSettings(float(settings.sigma_kp), float(settings.sigma_kv), float(settings.steady_window)),
        penalty=float(settings.penalty),
    )


_ENGINES: dict[tuple[str, int], Engine] = {}
"""Per process (this one, a local worker, a Ray worker): engines by (problem key, batch size), reused."""


def score_chunk(problem: TuneProblem, X: np.ndarray) -> Scores:
    """Roll out one chunk of candidates ``X`` (B, dim) on this process's one-thread engine of that size.

    The task every worker of the execution layer runs for a tuning (:class:`CandidateRollouts`).
    """
    key = (problem.key, X.shape[0])
    engine = _ENGINES.get(key)
    if engine is None:
        if len(_ENGINES) > 16:
            _ENGINES.clear()
        engine = _ENGINES[key] = problem.engine(X.shape[0])
    return problem.evaluate(X, engine)


def split(X: np.ndarray, parts: int) -> list[np.ndarray]:
    """``X`` (B, dim) as up to ``parts`` contiguous, non-empty chunks of near-equal size."""
    return [np.ascontiguousarray(X[p]) for p in np.array_split(np.arange(X.shape[0]), parts) if p.size]


class CandidateRollouts:
    """Batches of candidates rolled out on an execution backend (:mod:`robotctl.execution`) holding the problem.

    Called with candidates ``X`` (B, dim) it splits them into one contiguous chunk per worker, each
    rolled out on a one-thread :class:`~robotctl.sim.Engine` in its own process (:func:`score_chunk`),
    and returns the :class:`Scores` of all B in order; ``workers`` says how many run at once.
    """

    def __init__(self, backend: Backend) -> None:
        self.backend, self.workers = backend, backend.workers

    def __call__(self, X: np.ndarray) -> Scores:
        return Scores.concat(self.backend.map(score_chunk, split(np.asarray(X, dtype=float), self.workers)))

    def close(self) -> None:
        """Stop the backend's workers."""
        self.backend.close()
