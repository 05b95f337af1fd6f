"""IK statistics over runs (the second paper's Tables 3 and 4): every (target, run, method) solved.

Every method solves every target ``runs`` times, with the same seeds for every method: target k's
run seeds are ``SeedSequence(seed).spawn(len(targets))[k].generate_state(runs)``
(:func:`robotctl.seeds.spawned_seeds`). Per target and
method (and over all targets, when there are several): mean, max and variance (ddof 1) of the
residual, mean wall time, reached count, and the Kruskal-Wallis H and p across the methods
(``scipy.stats.kruskal``, through :mod:`robotctl.stats`; nan with one method, a method without runs,
or identical residuals).
Ctrl-C during the solves keeps the finished ones: their statistics are returned, marked
``interrupted``.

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

    def run(self, solver: IkSolver, *, progress: Progress | None = None) -> IkStatisticsResult:
        """Solve every (target, run, method) with ``solver``; Ctrl-C keeps the finished solves."""
        per_target = spawned_seeds(self.seed, len(self.points), self.runs)
        rows: list[dict[str, Any]] = []
        interrupted = False
        try:
            for (name, point), run_seeds in zip(self.points.items(), per_target, strict=True):
                for r, run_seed in enumerate(run_seeds):
                    for m in self.methods:
                        what = f"{name} run {r + 1}/{self.runs} {m}"
                        if progress is not None:
                            progress(what, len(rows))
                        res = solver.solve(
                            point,
                            method=m,
                            seed=int(run_seed),
                            tol=self.tol,
                            refine=self.refine,
                            attempts=self.attempts,
                            options=self.per_method[m],
                            diagnose=False,
                        )
                        rows.append(_run_row(name, point, r, res))
                        if progress is not None:
                            progress(what, len(rows))
        except KeyboardInterrupt:
            interrupted = True
        if not rows:
            return IkStatisticsResult(None, None, interrupted, self.total)
        raw = pd.DataFrame(rows)
        return IkStatisticsResult(statistics_table(raw, methods=self.methods), raw, interrupted, self.total)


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
