"""Gains by PSO / GA / GSO under torque limits: batched rollouts -> fitness -> a tuned spec.

``tune(spec, method="pso")`` tunes one controller of a spec (its first, or ``controller=LABEL``)
on the spec's own robot, task, timing and sensors, and writes a run folder.

**Search space.** One dimension per (gain, joint), in the controller's gain order and joint order
(for kp/kv: ``kp_1 .. kp_n, kv_1 .. kv_n``, the first paper's particle layout). The box comes from
the spec's ``tune.bounds`` (``{gain: [[lower per joint], [upper per joint]]}``); a joint whose lower
equals its upper, and a gain left out of ``bounds``, stay fixed (at that value, resp. the starting
gain). Without ``bounds``: for ``reyes_3dof`` with a kp/kv controller, the first paper's box
(section 6.1, :data:`PAPER_BOX`); otherwise ``[0.1 x, 10 x]`` the starting gains
(:data:`DEFAULT_RULE`; a zero starting gain then needs explicit bounds). The starting gains are
injected into the initial population, so the best fitness never ends worse than theirs (unless
they lie outside the box and were clipped: the summary says so).

**Objectives** (lower is better; errors q~ = q_ref - q_true in degrees, as the papers quote them):

- ``l2`` (default): the L2 index (first paper, eq. 19) squared, i.e. (1/T) integral ||q~||^2 dt,
  trapezoid rule, per set-point segment exactly as :mod:`robotctl.metrics` computes it, averaged
  over segments (one segment: L2 squared);
- ``paper``: first paper eq. 18a + 18b over the whole task, sums over the samples t_k = k dt,
  k = 0..K, times dt: ``sigma_kp/T sum ||q~||^2 dt + sigma_kv/T sum_k sum_i
  [1 - 0.01 exp(-0.01 cosh(qdot_i))]^2 dt``, qdot the controller's backward-difference estimate in
  rad/s; sigma_kp = sigma_kv = 1 unless set (the paper does not give them);
- ``abs_error``: second paper eq. 42, the steady-state absolute error: the mean over the last
  ``steady_window`` (default 20 %) of each segment of sum_i |q~_i|, averaged over segments.

**Torque limits** (the first paper tunes "without saturating the servomotors"): a rollout in which
some commanded torque exceeded its actuator limit at some applied tick is infeasible. Its fitness
is ``J + penalty * (1 + s)``, J its objective, s the fraction of (tick, joint) samples that were
clipped, penalty = ``tune.penalty`` (default 1e6). Any feasible rollout (J < penalty) thus beats any
saturating one, and among saturating ones less saturation wins. A diverged rollout has fitness inf.

**Rollouts.** All candidates of an iteration run as one batch (:mod:`robotctl.sim.batch`), each
bit-identical to ``robotctl run`` of the same gains. ``backend="local"`` splits the batch into
``workers`` sub-batches (default: one per core), each run by its own process; ``backend="ray"``
splits it into ``workers`` chunks (default: the cluster's CPUs), one Ray task each. The same seed
gives the same result on either backend and any number of workers. A rollout counts once per
candidate evaluated (PSO 25 x 15: 25 for the initial swarm + 15 x 25 = 400).

**Outputs** (``experiments/<name>-tune-<method>/<stamp>/`` or ``out``): ``tuned.yaml`` (the input
spec with the best gains, named ``<name>-tuned``; its file paths (robot, targets, outputs.dir) made
absolute, so it runs from anywhere),
``history.csv`` (per iteration: best, mean and worst fitness, the best gains), ``convergence.png``,
``summary.json``. Ctrl-C stops after the current iteration; everything is still written.
"""

from __future__ import annotations

import inspect
import multiprocessing
import signal
import sys
import threading
import time as _time
import uuid
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from robotctl.build import Experiment, build, per_joint
from robotctl.control import CONTROLLERS, Controller, build_controller
from robotctl.errors import RobotctlError, SpecError, UnknownNameError, first_line
from robotctl.metrics import l2_index
from robotctl.optim import IterationRecord, OptimResult, get_optimizer
from robotctl.results import EXPERIMENTS_DIR, new_folder, versions, write_json
from robotctl.robot import BUILTIN_ROBOTS, Robot
from robotctl.sensors import Encoders
from robotctl.sim import Engine, Rollouts
from robotctl.workers import check_workers
from robotctl.spec import Spec, TuneSpec, load_spec
from robotctl.tasks import Schedule
from robotctl.trajectory import Status

CONFIGS_DIR = Path(__file__).resolve().parent.parent / "configs"
"""The repository's example specs (beside ``mjcf/``, like :data:`robotctl.robot.MJCF_DIR`)."""

DEFAULT_SPEC = CONFIGS_DIR / "asinh.yaml"
"""What ``robotctl tune`` tunes when no spec is given: the first paper's asinh experiment."""

PAPER_BOX = {
    "kp": ([0.5823, 1.7, 0.97], [83.19, 138.65, 5.54]),
    "kv": ([2.4, 3.1, 1.55], [28.4, 32.3, 3.1]),
}
"""The first paper's PSO search box (section 6.1), per joint base, shoulder, elbow: the default for
reyes_3dof with a kp/kv controller (pd, atanh, asinh)."""

PAPER_BOX_ROBOT = "reyes_3dof"

DEFAULT_RULE = (0.1, 10.0)
"""Default box elsewhere: [0.1 x, 10 x] the starting gain, per gain and joint."""

DEFAULT_POPULATION = 25
DEFAULT_ITERATIONS = 15
"""The first paper's PSO budget (25 particles, 15 iterations), the default for every method."""

BACKENDS = ("local", "ray")
OBJECTIVES = ("l2", "paper", "abs_error")


# --------------------------------------------------------------------------------------------
# The problem: gains <-> search vector, rollouts -> fitness
# --------------------------------------------------------------------------------------------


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
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in _SCORE_FIELDS))

    def row(self, i: int) -> dict[str, Any]:
        return {f: (str(v) if f == "status" else float(v)) for f in _SCORE_FIELDS for v in [getattr(self, f)[i]]}


_SCORE_FIELDS = ("fitness", "objective", "l2_deg", "saturated_fraction", "status")


@dataclass
class TuneProblem:
    """Everything a rollout needs, picklable (it is shipped once to each Ray worker).

    ``free`` lists the search dimensions as (gain, joint index); ``start`` holds every gain's
    starting (n,) vector, which also supplies the fixed dimensions.
    """

    robot: Robot
    schedule: Schedule
    encoders: Encoders
    control_dt: float
    kind: str
    gravity_compensation: bool | None
    start: dict[str, np.ndarray]
    free: list[tuple[str, int]]
    lower: np.ndarray
    upper: np.ndarray
    fixed: dict[str, np.ndarray]  # gain -> (n,) values of the dimensions not searched
    objective: str = "l2"
    penalty: float = 1e6
    sigma_kp: float = 1.0
    sigma_kv: float = 1.0
    steady_window: float = 0.2
    key: str = field(default_factory=lambda: uuid.uuid4().hex)

    @property
    def dim(self) -> int:
        return len(self.free)

    def x_start(self) -> np.ndarray:
        """The starting gains as a search vector, (dim,)."""
        return np.array([self.start[g][j] for g, j in self.free], dtype=float)

    def gains(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Search vectors (B, dim) -> per gain (B, n) arrays."""
        X = np.asarray(X, dtype=float)
        out = {g: np.repeat(v[None, :], X.shape[0], axis=0) for g, v in self.fixed.items()}
        for col, (g, j) in enumerate(self.free):
            out[g][:, j] = X[:, col]
        return out

    def controller(self, X: np.ndarray) -> Controller:
        return build_controller(self.kind, self.gains(X), gravity_compensation=self.gravity_compensation)

    def engine(self, size: int) -> Engine:
        """A one-thread engine for ``size`` rollouts of this problem's robot, timing and sensors."""
        return Engine(self.robot, control_dt=self.control_dt, size=size, sensors=self.encoders)

    def evaluate(self, X: np.ndarray, engine: Engine) -> Scores:
        """Roll out the candidates X (B, dim) on ``engine`` (size B) and score them."""
        return self.score(engine.run(self.controller(X), self.schedule))

    def score(self, res: Rollouts) -> Scores:
        """Objective, L2 index, saturated fraction and penalised fitness of every member."""
        time, q = res.time, res.q_true
        K = len(time) - 1
        ok = res.ok
        with np.errstate(all="ignore"):
            l2_segments = []
            for seg in self.schedule.segments:
                rows = seg.sample_rows(time)
                l2_segments.append(l2_index(time[rows], np.degrees(seg.q_d - q[rows])))  # (B,)
            l2_sq = np.square(l2_segments)  # (S, B)
            l2_deg = np.sqrt(l2_sq).mean(axis=0)
            if self.objective == "l2":
                J = l2_sq.mean(axis=0)
            elif self.objective == "paper":
                J = self._paper(res)
            else:
                J = self._abs_error(res)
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

    def _paper(self, res: Rollouts) -> np.ndarray:
        dt, T = self.control_dt, self.schedule.duration
        e2 = np.square(np.degrees(res.q_ref - res.q_true)).sum(axis=2)  # (K + 1, B)
        h = np.square(1.0 - 0.01 * np.exp(-0.01 * np.cosh(res.qdot_est))).sum(axis=2)
        return self.sigma_kp * e2.sum(axis=0) * dt / T + self.sigma_kv * h.sum(axis=0) * dt / T

    def _abs_error(self, res: Rollouts) -> np.ndarray:
        time, parts = res.time, []
        for seg in self.schedule.segments:
            rows = seg.sample_rows(time, start=max(seg.end - self.steady_window * seg.duration, seg.start))
            parts.append(np.abs(np.degrees(seg.q_d - res.q_true[rows])).sum(axis=2).mean(axis=0))
        return np.mean(parts, axis=0)


def make_problem(spec: Spec, exp: Experiment, label: str, settings: TuneSpec) -> TuneProblem:
    """The search box and objective for controller ``label`` of ``spec`` (SpecError if unusable)."""
    index = [c.name for c in spec.controllers].index(label)
    cspec = spec.controllers[index]
    robot = exp.robot
    n = robot.n_joints
    cls = CONTROLLERS.get(cspec.kind)
    where = f"{spec.where}: tune.bounds"
    start = {g: per_joint(cspec.gains[g], f"controllers[{index}].gains.{g}", robot, spec) for g in cls.gain_names}
    if settings.bounds is not None:
        unknown = sorted(set(settings.bounds) - set(cls.gain_names))
        if unknown:
            raise SpecError(f"{where}: {cspec.kind} has no gain {unknown[0]!r}; its gains: {', '.join(cls.gain_names)}")
        box = {
            g: (
                per_joint(lo, f"tune.bounds.{g}[0]", robot, spec),
                per_joint(hi, f"tune.bounds.{g}[1]", robot, spec),
            )
            for g, (lo, hi) in settings.bounds.items()
        }
    elif spec.robot.model == PAPER_BOX_ROBOT and set(cls.gain_names) == set(PAPER_BOX):
        box = {g: (np.array(lo), np.array(hi)) for g, (lo, hi) in PAPER_BOX.items()}
    else:
        lo_f, hi_f = DEFAULT_RULE
        zero = [g for g in cls.gain_names if np.any(start[g] == 0)]
        if zero:
            raise SpecError(
                f"{where}: required: gain {zero[0]} starts at 0, so the default box "
                f"[{lo_f:g} x, {hi_f:g} x] the starting gains is empty; give tune.bounds.{zero[0]}"
            )
        box = {g: (lo_f * start[g], hi_f * start[g]) for g in cls.gain_names}
    free, lower, upper = [], [], []
    fixed = {g: start[g].copy() for g in cls.gain_names}
    for g in cls.gain_names:
        if g not in box:
            continue
        lo, hi = box[g]
        for j in range(n):
            if hi[j] > lo[j]:
                free.append((g, j))
                lower.append(lo[j])
                upper.append(hi[j])
            else:
                fixed[g][j] = lo[j]
    if not free:
        raise SpecError(f"{where}: nothing to tune: every gain is fixed (lower == upper or not in bounds)")
    return TuneProblem(
        robot=robot,
        schedule=exp.schedule,
        encoders=exp.encoders,
        control_dt=exp.control_dt,
        kind=cspec.kind,
        gravity_compensation=cspec.gravity_compensation,
        start=start,
        free=free,
        lower=np.array(lower),
        upper=np.array(upper),
        fixed=fixed,
        objective=settings.objective,
        penalty=float(settings.penalty),
        sigma_kp=float(settings.sigma_kp),
        sigma_kv=float(settings.sigma_kv),
        steady_window=float(settings.steady_window),
    )


# --------------------------------------------------------------------------------------------
# Backends: where a batch of candidates is rolled out
# --------------------------------------------------------------------------------------------


_WORKER_SIMS: dict[tuple[str, int], Engine] = {}
"""Per worker process (local or Ray): batch simulators by (problem key, chunk size), reused."""

_WORKER_PROBLEM: list[TuneProblem] = []
"""The problem of a forked local worker process (inherited at fork, never pickled)."""


def _chunk(problem: TuneProblem, X: np.ndarray) -> Scores:
    """Roll out a chunk of candidates on this process's one-thread simulator of that size."""
    sim = _WORKER_SIMS.get((problem.key, X.shape[0]))
    if sim is None:
        if len(_WORKER_SIMS) > 16:
            _WORKER_SIMS.clear()
        sim = _WORKER_SIMS[(problem.key, X.shape[0])] = problem.engine(X.shape[0])
    return problem.evaluate(X, sim)


def _local_worker_init(problem: TuneProblem) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _WORKER_PROBLEM[:] = [problem]


def _local_chunk(X: np.ndarray) -> Scores:
    return _chunk(_WORKER_PROBLEM[0], X)


class LocalEvaluator:
    """A call's candidates split into ``workers`` sub-batches, each run by its own process.

    Each worker process (forked once, so the problem is inherited, not pickled) runs the whole
    tick loop of its sub-batch on a one-thread :class:`BatchSimulator`, so the sub-batches never
    wait for each other at a tick and never share a GIL. Measured on 2 cores, this beats one batch
    on a 2-thread pool (a barrier every tick) and threads per sub-batch (GIL hand-overs every
    tick) by 10-20 %. Where ``fork`` is unavailable (not Linux), threads per sub-batch are used.
    ``workers=1`` runs in this process.
    """

    def __init__(self, problem: TuneProblem, *, workers: int | None = None) -> None:
        self.problem = problem
        self.workers = check_workers(workers)
        self._sims: dict[int, Engine] = {}
        self._procs = None
        self._threads: ThreadPoolExecutor | None = None
        if self.workers > 1:
            if sys.platform.startswith("linux"):
                ctx = multiprocessing.get_context("fork")
                with warnings.catch_warnings():  # Python >= 3.12 warns when forking with threads alive
                    warnings.simplefilter("ignore", DeprecationWarning)
                    self._procs = ctx.Pool(self.workers, initializer=_local_worker_init, initargs=(problem,))
            else:  # pragma: no cover - not Linux
                self._threads = ThreadPoolExecutor(self.workers, thread_name_prefix="robotctl-rollout")

    def __call__(self, X: np.ndarray) -> Scores:
        parts = [X[p] for p in np.array_split(np.arange(X.shape[0]), self.workers) if p.size]
        if self._procs is not None and len(parts) > 1:
            return Scores.concat(self._procs.map(_local_chunk, parts, chunksize=1))
        if self._threads is not None and len(parts) > 1:
            futures = [
                self._threads.submit(self.problem.evaluate, part, self._sim(part.shape[0], i))
                for i, part in enumerate(parts)
            ]
            return Scores.concat([f.result() for f in futures])
        return self.problem.evaluate(X, self._sim(X.shape[0], 0))

    def _sim(self, size: int, slot: int) -> Engine:
        sim = self._sims.get(size * 1000 + slot)
        if sim is None:
            sim = self._sims[size * 1000 + slot] = self.problem.engine(size)
        return sim

    def close(self) -> None:
        if self._procs is not None:
            self._procs.terminate()
            self._procs.join()
            self._procs = None
        if self._threads is not None:
            self._threads.shutdown(wait=False, cancel_futures=True)
        self._sims.clear()


def _ray_chunk(problem: TuneProblem, X: np.ndarray) -> Scores:
    """One Ray task: roll out a chunk of candidates on one thread."""
    return _chunk(problem, X)


class RayEvaluator:
    """Each call's candidates split into ``workers`` chunks (default: the cluster's CPUs), one Ray task each.

    Uses the running Ray if ``ray.init`` was already called; otherwise starts one (``address``:
    an existing cluster, else a local Ray with ``workers`` CPUs) and shuts it down on ``close``.
    """

    def __init__(self, problem: TuneProblem, *, workers: int | None = None, address: str | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise RobotctlError(
                'backend ray: ray is not installed; install the extra: pip install -e ".[ray]"'
            ) from None
        self._ray = ray
        self._owns = not ray.is_initialized()
        if self._owns:
            kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": "WARNING", "log_to_driver": False}
            if address is None:
                kwargs["num_cpus"] = check_workers(workers)
            try:
                ray.init(address=address, **kwargs)
            except Exception as exc:  # ConnectionError, ValueError, RuntimeError from ray.init
                first = first_line(exc)
                raise RobotctlError(
                    f"backend ray: cannot start or reach Ray at {address or 'local'}: {first}"
                ) from None
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = check_workers(workers) if workers is not None else max(1, cpus)
        self._problem = ray.put(problem)
        self._task = ray.remote(num_cpus=1, max_retries=0)(_ray_chunk)

    def __call__(self, X: np.ndarray) -> Scores:
        parts = [p for p in np.array_split(np.arange(X.shape[0]), self.workers) if p.size]
        futures = [self._task.remote(self._problem, np.ascontiguousarray(X[p])) for p in parts]
        try:
            return Scores.concat(self._ray.get(futures))
        except self._ray.exceptions.RayError as exc:
            first = first_line(exc)
            raise RobotctlError(f"backend ray: a rollout task failed: {first}") from None

    def close(self) -> None:
        if self._owns and self._ray.is_initialized():
            self._ray.shutdown()


# --------------------------------------------------------------------------------------------
# tune()
# --------------------------------------------------------------------------------------------

Progress = Callable[[IterationRecord, int, int], None]
"""``progress(record, done_iterations, total_iterations)`` after every iteration (0 included)."""


@dataclass
class TuneResult:
    """What one tuning produced; ``history`` and ``summary`` are what was written to ``run_dir``."""

    spec: Spec
    tuned_spec: Spec
    controller: str
    method: str
    joint_names: tuple[str, ...]
    start: dict[str, Any]  # gains, fitness, objective, l2_deg, saturated_fraction, status
    best: dict[str, Any]
    history: pd.DataFrame
    records: list[IterationRecord]
    summary: dict[str, Any]
    optim: OptimResult | None = None
    run_dir: Path | None = None
    interrupted: bool = False

    @property
    def tuned_gains(self) -> dict[str, list[float]]:
        return self.best["gains"]

    def comparison(self) -> pd.DataFrame:
        """Starting vs tuned gains under the same objective: one row each."""
        rows = []
        for name, c in (("start", self.start), ("tuned", self.best)):
            row = {"gains": name}
            row.update({k: c[k] for k in _SCORE_FIELDS})
            for g, values in c["gains"].items():
                for j, v in zip(self.joint_names, values, strict=True):
                    row[f"{g}.{j}"] = v
            rows.append(row)
        return pd.DataFrame(rows)


class _Stop(Exception):
    """Raised inside the objective when a rollout was interrupted (second Ctrl-C)."""


@contextmanager
def _deferred_sigint(flag: threading.Event, enabled: bool, notify: Callable[[], None] | None):
    """First Ctrl-C sets ``flag`` (stop after this iteration); a second one interrupts at once."""
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        if flag.is_set():
            raise KeyboardInterrupt
        flag.set()
        if notify is not None:
            notify()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _method_kwargs(
    fn: Callable[..., OptimResult],
    method: str,
    population: int,
    iterations: int,
    seed: int,
    options: dict[str, Any],
    where: str,
) -> tuple[dict[str, Any], int]:
    kwargs: dict[str, Any] = {"population": population, "seed": seed}
    if method == "gso":  # the second paper: GA for the first half of the iterations, then PSO
        kwargs["ga_iterations"] = iterations // 2
        kwargs["pso_iterations"] = iterations - iterations // 2
    else:
        kwargs["iterations"] = iterations
    accepted = set(inspect.signature(fn).parameters) - {"objective", "lower", "upper", "initial", "callback"}
    bad = sorted(set(options) - accepted)
    if bad:
        raise SpecError(
            f"{where}: tune.options: {method} has no option {bad[0]!r}; known: {', '.join(sorted(accepted))}"
        )
    kwargs.update(options)
    total = (
        int(kwargs["ga_iterations"]) + int(kwargs["pso_iterations"]) if method == "gso" else int(kwargs["iterations"])
    )
    return kwargs, total


def tune(
    spec: Spec | str | Path | None = None,
    *,
    method: str | None = None,
    iterations: int | None = None,
    population: int | None = None,
    seed: int | None = None,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    controller: str | None = None,
    out: str | Path | None = None,
    write: bool = True,
    progress: Progress | None = None,
    stop: Callable[[], bool] | None = None,
    handle_sigint: bool = True,
    on_interrupt: Callable[[], None] | None = None,
) -> TuneResult:
    """Tune one controller of ``spec`` (a Spec, a YAML path, or None for :data:`DEFAULT_SPEC`).

    Arguments left ``None`` come from the spec's ``tune:`` section, then the defaults (method pso,
    25 candidates, 15 iterations, the spec's seed). ``stop()`` returning True, or Ctrl-C (with
    ``handle_sigint``), ends the run after the current iteration; the result is then marked
    ``interrupted`` and still written.
    """
    if spec is None:
        spec = DEFAULT_SPEC
    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    settings = spec.tune or TuneSpec()
    method = method or settings.method
    fn = get_optimizer(method)
    if backend not in BACKENDS:
        raise UnknownNameError("backend", backend, BACKENDS)
    workers_n = None if workers is None else check_workers(workers)
    exp = build(spec)
    label = controller or settings.controller or spec.controllers[0].name
    if label not in exp.controllers:
        raise UnknownNameError("controller", label, list(exp.controllers))
    problem = make_problem(spec, exp, label, settings)
    pop = population if population is not None else (settings.population or DEFAULT_POPULATION)
    its = iterations if iterations is not None else (settings.iterations or DEFAULT_ITERATIONS)
    seed = seed if seed is not None else spec.seed_of(settings.seed)
    kwargs, total = _method_kwargs(fn, method, pop, its, seed, settings.options, spec.where)

    x0 = problem.x_start()
    outside = bool(np.any(x0 < problem.lower) | np.any(x0 > problem.upper))
    evaluator: LocalEvaluator | RayEvaluator = (
        LocalEvaluator(problem, workers=workers_n)
        if backend == "local"
        else RayEvaluator(problem, workers=workers_n, address=address)
    )

    flag = threading.Event()
    records: list[IterationRecord] = []
    rows: list[dict[str, Any]] = []
    state: dict[str, Any] = {"rollouts": 0, "best": None, "best_x": None, "start": None, "rollout_s": 0.0}
    started = _time.perf_counter()

    def objective(X: np.ndarray) -> np.ndarray:
        t0 = _time.perf_counter()
        try:
            scores = evaluator(np.asarray(X, dtype=float))
        except RobotctlError:
            if flag.is_set():  # Ctrl-C reached the Ray workers too: stop, keep what was finished
                raise _Stop from None
            raise
        state["rollout_s"] += _time.perf_counter() - t0
        if np.any(scores.status == Status.INTERRUPTED):
            raise _Stop
        state["rollouts"] += X.shape[0]
        if state["start"] is None and not outside:
            state["start"] = scores.row(0)  # the injected starting gains are row 0 of iteration 0
        i = int(np.argmin(scores.fitness))
        if state["best"] is None or scores.fitness[i] < state["best"]["fitness"]:
            state["best"], state["best_x"] = scores.row(i), np.array(X[i], dtype=float)
        return scores.fitness

    def callback(rec: IterationRecord) -> bool:
        records.append(rec)
        row = {k: v for k, v in rec.as_dict().items() if not k.startswith("x")}
        row["rollouts"] = state["rollouts"]
        row["elapsed_s"] = _time.perf_counter() - started
        for g, values in problem.gains(np.asarray(rec.best_x)[None]).items():
            for j, name in enumerate(exp.robot.joint_names):
                row[f"{g}.{name}"] = float(values[0, j])
        rows.append(row)
        if progress is not None:
            progress(rec, len(records), total + 1)
        return flag.is_set() or bool(stop and stop())

    optim: OptimResult | None = None
    interrupted = False
    try:
        with _deferred_sigint(flag, handle_sigint, on_interrupt):
            if outside:  # clipped when injected: evaluate the starting gains as given, once more
                state["start"] = evaluator(x0[None]).row(0)
            try:
                optim = fn(objective, problem.lower, problem.upper, initial=x0[None], callback=callback, **kwargs)
            except (_Stop, KeyboardInterrupt):
                interrupted = True
    finally:
        evaluator.close()
    wall = _time.perf_counter() - started
    interrupted = interrupted or flag.is_set() or bool(optim is not None and optim.stopped_early)
    if state["best"] is None:
        raise RobotctlError("tune: interrupted before the first iteration finished; nothing to write")

    joint_names = exp.robot.joint_names
    best_gains = _gain_lists(problem, state["best_x"])
    start = {**state["start"], "gains": {g: v.tolist() for g, v in problem.start.items()}}
    best = {**state["best"], "gains": best_gains}
    tuned_spec = tuned_spec_of(spec, label, best_gains, method=method, objective=problem.objective)
    history = pd.DataFrame(rows)
    summary = {
        "name": spec.name,
        "versions": versions(),
        "spec_file": str(spec.source) if spec.source else None,
        "spec_sha256": spec.digest(),
        "robot": exp.robot.name,
        "controller": label,
        "kind": problem.kind,
        "method": method,
        "method_options": {k: v for k, v in kwargs.items()},
        "objective": problem.objective,
        "penalty": problem.penalty,
        "penalty_rule": "saturating rollout: J + penalty * (1 + saturated fraction); diverged: inf",
        "search_space": [
            {"gain": g, "joint": joint_names[j], "lower": float(lo), "upper": float(hi)}
            for (g, j), lo, hi in zip(problem.free, problem.lower, problem.upper, strict=True)
        ],
        "fixed_gains": {g: v.tolist() for g, v in problem.fixed.items()},
        "start_outside_box": outside,
        "backend": backend,
        "workers": evaluator.workers,
        "iterations_run": len(records) - 1,
        "rollouts": state["rollouts"],
        "simulated_time_per_rollout_s": exp.schedule.duration,
        "wall_time_s": wall,
        "rollout_wall_time_s": state["rollout_s"],
        "rollouts_per_s": state["rollouts"] / state["rollout_s"] if state["rollout_s"] > 0 else None,
        "interrupted": interrupted,
        "start": start,
        "best": best,
        "improved": bool(best["fitness"] < start["fitness"]),
    }
    result = TuneResult(
        spec=spec,
        tuned_spec=tuned_spec,
        controller=label,
        method=method,
        joint_names=joint_names,
        start=start,
        best=best,
        history=history,
        records=records,
        summary=summary,
        optim=optim,
        interrupted=interrupted,
    )
    if write:
        result.run_dir = write_tune_dir(result, out)
    return result


def _gain_lists(problem: TuneProblem, x: np.ndarray) -> dict[str, list[float]]:
    return {g: [float(v) for v in values[0]] for g, values in problem.gains(np.asarray(x)[None]).items()}


def tuned_spec_of(spec: Spec, label: str, gains: dict[str, list[float]], *, method: str, objective: str) -> Spec:
    """``spec`` with controller ``label``'s gains replaced, named ``<name>-tuned``, paths absolute."""
    data = spec.model_dump(mode="json")
    data["name"] = f"{spec.name}-tuned"
    note = f"gains of {label} tuned by {method} (objective {objective})"
    data["description"] = f"{spec.description}; {note}" if spec.description else note
    index = [c.name for c in spec.controllers].index(label)
    data["controllers"][index]["gains"] = {g: list(v) for g, v in gains.items()}
    if spec.robot.model not in BUILTIN_ROBOTS:
        data["robot"]["model"] = str(spec.resolve_path(spec.robot.model).resolve())
    if spec.outputs.dir is not None:
        data["outputs"]["dir"] = str(spec.resolve_path(spec.outputs.dir).resolve())
    targets = getattr(spec.task, "targets", None)  # ik_waypoints: a targets file relative to the spec
    if isinstance(targets, str):
        data["task"]["targets"] = str(spec.resolve_path(targets).resolve())
    from robotctl.spec import spec_from_dict

    return spec_from_dict(data)


def tune_dir(spec: Spec, method: str, out: str | Path | None = None) -> Path:
    """``out``, or ``experiments/<name>-tune-<method>/<stamp>/`` (a new folder)."""
    return new_folder(EXPERIMENTS_DIR / f"{spec.name}-tune-{method}", out)


def write_tune_dir(result: TuneResult, out: str | Path | None = None) -> Path:
    """Write tuned.yaml, history.csv, convergence.png and summary.json; returns the folder."""
    run_dir = tune_dir(result.spec, result.method, out)
    s = result.summary
    header = (
        f"# Tuned by robotctl tune --method {result.method} (objective {s['objective']}, seed "
        f"{s['method_options'].get('seed')}) from {s['spec_file'] or '<spec>'}\n"
        f"# controller {result.controller}: fitness {result.start['fitness']:.6g} -> {result.best['fitness']:.6g}, "
        f"L2 {result.start['l2_deg']:.4g} -> {result.best['l2_deg']:.4g} deg\n"
    )
    body = yaml.safe_dump(result.tuned_spec.model_dump(mode="json"), sort_keys=False)
    (run_dir / "tuned.yaml").write_text(header + body)
    result.history.to_csv(run_dir / "history.csv", index=False)
    _convergence_plot(result, run_dir / "convergence.png")
    summary = {**s, "run_dir": str(run_dir), "files": ["tuned.yaml", "history.csv", "convergence.png", "summary.json"]}
    write_json(run_dir / "summary.json", summary)
    result.summary = summary
    return run_dir


def _convergence_plot(result: TuneResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = result.history
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for col, style in (("best", "-o"), ("mean", "--"), ("worst", ":")):
        y = h[col].to_numpy(dtype=float)
        y = np.where(np.isfinite(y), y, np.nan)
        ax.plot(h["iteration"], y, style, label=col, markersize=3)
    finite = h[["best", "mean", "worst"]].to_numpy(dtype=float)
    finite = finite[np.isfinite(finite)]
    if finite.size and finite.min() > 0:
        ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_ylabel(f"fitness ({result.summary['objective']})")
    ax.set_title(f"{result.spec.name}: {result.method} on {result.controller}")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
