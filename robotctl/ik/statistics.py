"""IK statistics over runs (the second paper's Tables 3 and 4): every (target, run, method) solved.

Every method solves every target ``runs`` times, with the same seeds for every method: target k's
run seeds are ``SeedSequence(seed).spawn(len(targets))[k].generate_state(runs)``
(:func:`robotctl.seeds.spawned_seeds`). Per target and
method (and over all targets, when there are several): mean, max and variance (ddof 1) of the
residual, mean wall time, reached count, and the Kruskal-Wallis H and p across the methods
(``scipy.stats.kruskal``, through :mod:`robotctl.stats`; nan with one method, a method without runs,
or identical residuals).
The solves run on the execution layer (:mod:`robotctl.execution`; by default one after the other in
this process, so that each one's time is its own). Ctrl-C during the solves keeps the finished
ones: their statistics are returned, marked ``interrupted``.

Usage::

    study = IkStatistics(points, methods=["ga", "pso", "gso"], runs=10, options={"iterations": 40})
    result = study.run(IkSolver(robot), progress=lambda what, done: ...)
    result.table, result.runs, result.interrupted
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from robotctl.errors import SpecError, whole_number
from robotctl.execution import open_backend
from robotctl.ik.options import IK_OPTION, check_method, method_options, resolve_options
from robotctl.ik.result import DEFAULT_TOL, IkResult
from robotctl.optim import MethodOptions
from robotctl.optim.options import split_options
from robotctl.seeds import spawned_seeds
from robotctl.stats import describe, kruskal_wallis

if TYPE_CHECKING:
    from robotctl.ik.solver import IkSolver

STAT_COLUMNS = (
    "target",
    "method",
    "runs",
    "mean_residual_m",
    "max_residual_m",
    "var_residual_m2",
    "mean_time_s",
    "reached",
    "kruskal_h",
    "kruskal_p",
)
"""Columns of the statistics table, in order."""

Progress = Callable[[str, int], None]
"""``progress(what, done)``: called before each solve (``what`` = "A run 1/10 gso", ``done`` the solves
finished so far) and after it (the same ``what``, ``done`` + 1)."""


def options_per_method(options: Mapping[str, Any] | None, methods: Sequence[str]) -> dict[str, MethodOptions]:
    """One shared ``options`` mapping -> each method's checked options (the names it takes, on set 3).

    A name that none of ``methods`` takes is an :class:`~robotctl.optim.UnknownOptionError`
    ("IK option 'x' is an option of none of ga, pso; known: ..."); bad values fail here, before
    any solve.
    """
    parts = split_options(options, {m: method_options(m) for m in methods}, context=IK_OPTION)
    return {m: resolve_options(m, parts[m]) for m in methods}


@dataclass(frozen=True)
class IkStatisticsResult:
    """What :meth:`IkStatistics.run` computed.

    Attributes:
        table: the :data:`STAT_COLUMNS` table (None if no solve finished).
        runs: one row per finished solve: target, x, y, z (m), method, run, seed, residual_m,
            time_s, reached, verdict, attempts, nfev, ``q.<joint>`` (rad) (None if none finished).
        interrupted: Ctrl-C stopped the solves.
        total: the solves planned.
    """

    table: pd.DataFrame | None
    runs: pd.DataFrame | None
    interrupted: bool
    total: int

    @property
    def done(self) -> int:
        """Solves finished."""
        return 0 if self.runs is None else len(self.runs)


@dataclass(frozen=True)
class IkStatistics:
    """A checked statistics plan: which targets, methods, runs, seed and solve settings.

    Building it checks the methods, ``runs`` and the options (so those errors come before any
    solve); :meth:`run` solves. ``options`` is one mapping for every method: each takes the names
    it knows (:func:`options_per_method`).
    """

    points: Mapping[str, np.ndarray]
    methods: Sequence[str]
    runs: int = 10
    seed: int = 0
    tol: float = DEFAULT_TOL
    refine: bool = False
    attempts: int = 1
    options: Mapping[str, Any] | None = None
    per_method: dict[str, MethodOptions] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for m in self.methods:
            check_method(m)
        if len(set(self.methods)) != len(self.methods) or not self.methods:
            raise SpecError(f"IK statistics: expected distinct methods, got {list(self.methods)}")
        whole_number(self.runs, what="IK statistics runs", minimum=1)
        object.__setattr__(self, "per_method", options_per_method(self.options, self.methods))

    @property
    def total(self) -> int:
        """Solves planned: targets x runs x methods."""
        return len(self.points) * self.runs * len(self.methods)

    def solves(self) -> list[Solve]:
        """Every (target, run, method) to solve, in the order the tables list them."""
        per_target = spawned_seeds(self.seed, len(self.points), self.runs)
        out = []
        for (name, point), run_seeds in zip(self.points.items(), per_target, strict=True):
            for r, run_seed in enumerate(run_seeds):
                out += [Solve(len(out) + k, name, point, r, run_seed, m) for k, m in enumerate(self.methods)]
        return out

    def run(
        self,
        solver: IkSolver,
        *,
        progress: Progress | None = None,
        backend: str = "local",
        workers: int | None = 1,
        address: str | None = None,
    ) -> IkStatisticsResult:
        """Solve every (target, run, method) with ``solver`` on the execution layer; Ctrl-C keeps the finished solves.

        ``backend``, ``workers``, ``address``: where the solves run (:mod:`robotctl.execution`; default one
        solve after the other in this process, so that each one's time is its own). The tables are in
        the order of :meth:`solves` whatever order the solves finish in.
        """
        todo = self.solves()
        rows: dict[int, dict[str, Any]] = {}
        interrupted = False

        def submitted(solve: Solve) -> None:
            if progress is not None:
                progress(solve.what(self.runs), len(rows))

        try:
            with open_backend(backend, (self, solver), workers=workers, address=address) as pool:
                for solve, row in pool.as_completed(solve_one, todo, submitted=submitted):
                    rows[solve.index] = row
                    if progress is not None:
                        progress(solve.what(self.runs), len(rows))
        except KeyboardInterrupt:
            interrupted = True
        if not rows:
            return IkStatisticsResult(None, None, interrupted, self.total)
        raw = pd.DataFrame([rows[i] for i in sorted(rows)])
        return IkStatisticsResult(statistics_table(raw, methods=self.methods), raw, interrupted, self.total)


@dataclass(frozen=True)
class Solve:
    """One solve of a statistics plan: its place in the tables, the target, the run and its seed, the method."""

    index: int
    target: str
    point: np.ndarray
    run: int
    seed: int
    method: str

    def what(self, runs: int) -> str:
        """How progress names it: ``A run 1/10 gso``."""
        return f"{self.target} run {self.run + 1}/{runs} {self.method}"


def solve_one(shared: tuple[IkStatistics, IkSolver], solve: Solve) -> dict[str, Any]:
    """The runs-table row of one solve (the execution layer's task; ``shared`` is the plan and the solver)."""
    study, solver = shared
    res = solver.solve(
        solve.point,
        method=solve.method,
        seed=int(solve.seed),
        tol=study.tol,
        refine=study.refine,
        attempts=study.attempts,
        options=study.per_method[solve.method],
        diagnose=False,
    )
    return _run_row(solve.target, solve.point, solve.run, res)


def _run_row(name: str, point: np.ndarray, run: int, res: IkResult) -> dict[str, Any]:
    """One row of the runs table."""
    row = {
        "target": name,
        "x": point[0],
        "y": point[1],
        "z": point[2],
        "method": res.method,
        "run": run,
        "seed": res.seed,
        "residual_m": res.residual,
        "time_s": res.time_s,
        "reached": res.reached,
        "verdict": res.verdict,
        "attempts": res.attempts,
        "nfev": res.nfev,
    }
    row.update({f"q.{j}": v for j, v in zip(res.joint_names, res.q.tolist(), strict=True)})
    return row


def statistics_table(raw: pd.DataFrame, *, methods: Sequence[str]) -> pd.DataFrame:
    """Per target and method (and over all targets): the columns of :data:`STAT_COLUMNS`.

    A method with no runs of a target (statistics cut short by Ctrl-C) gets ``runs`` 0 and nan.
    The figures are :func:`robotctl.stats.describe` and :func:`robotctl.stats.kruskal_wallis`.
    """
    out = []
    groups = [(name, raw[raw["target"] == name]) for name in raw["target"].unique()]
    if len(groups) > 1:
        groups.append(("all", raw))
    for name, frame in groups:
        samples = [frame.loc[frame["method"] == m, "residual_m"].to_numpy() for m in methods]
        h, p = kruskal_wallis(samples) if len(methods) > 1 else (math.nan, math.nan)
        for m, values in zip(methods, samples, strict=True):
            sub = frame[frame["method"] == m]
            d = describe(values)
            out.append(
                {
                    "target": name,
                    "method": m,
                    "runs": len(values),
                    "mean_residual_m": d["mean"],
                    "max_residual_m": d["max"],
                    "var_residual_m2": d["var"],
                    "mean_time_s": float(sub["time_s"].mean()) if len(values) else math.nan,
                    "reached": int(sub["reached"].sum()),
                    "kruskal_h": h,
                    "kruskal_p": p,
                }
            )
    return pd.DataFrame(out, columns=list(STAT_COLUMNS))
