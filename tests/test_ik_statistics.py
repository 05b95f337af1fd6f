"""Tests of robotctl.ik.statistics: the plan's checks, the seeds, progress, Ctrl-C, and the table."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import kruskal

from robotctl.errors import SpecError, UnknownNameError
from robotctl.ik import STAT_COLUMNS, IkResult, IkSolver, IkStatistics, options_per_method, statistics_table
from robotctl.optim import GaOptions, UnknownOptionError
from robotctl.robot import Robot

POINTS = {"A": np.array([0.11, 0.25, 0.14]), "B": np.array([0.15, 0.10, 0.30])}


class FakeSolver:
    """Stands in for IkSolver.solve: a residual from the seed and method, no kinematics."""

    def __init__(self, interrupt_at: int | None = None) -> None:
        self.calls: list[dict] = []
        self.interrupt_at = interrupt_at

    def solve(self, point: np.ndarray, **kw: object) -> IkResult:
        self.calls.append(kw)
        if len(self.calls) == self.interrupt_at:
            raise KeyboardInterrupt
        seed, method = int(kw["seed"]), str(kw["method"])  # type: ignore[call-overload]
        residual = (seed % 1000) * 1e-12 * (1 + ["ga", "pso", "gso", "dls"].index(method))
        return IkResult(
            target=point,
            q=np.zeros(2),
            joint_names=("j1", "j2"),
            position=point,
            residual=residual,
            method=method,
            refined=False,
            seed=seed,
            tol=1e-9,
            time_s=0.001,
            nfev=10,
            iterations=1,
            verdict="reached" if residual <= 1e-9 else "not_converged",
            message="",
            distance=0.0,
            reach=1.0,
            centre=np.zeros(3),
        )


def test_the_plan_is_checked_before_any_solve() -> None:
    with pytest.raises(UnknownNameError, match="unknown IK method 'bfgs'"):
        IkStatistics(POINTS, ["ga", "bfgs"])
    with pytest.raises(SpecError, match="expected distinct methods"):
        IkStatistics(POINTS, ["ga", "ga"])
    with pytest.raises(SpecError, match="runs: expected an integer >= 1, got 0"):
        IkStatistics(POINTS, ["ga"], runs=0)
    with pytest.raises(UnknownOptionError) as info:
        IkStatistics(POINTS, ["ga", "pso"], options={"restarts": 3})
    assert str(info.value).startswith("IK option 'restarts' is an option of none of ga, pso; known: c1, c2, crossover")
    assert str(info.value.within("--option")).startswith("--option 'restarts' is an option of none of ga, pso")
    with pytest.raises(SpecError, match="IK option restarts of dls"):  # a bad value of one method
        IkStatistics(POINTS, ["ga", "dls"], options={"restarts": -1})


def test_each_method_takes_the_options_it_knows() -> None:
    per = options_per_method({"iterations": 40, "crossover": 0.5, "restarts": 2}, ["ga", "pso", "gso", "dls"])
    assert per["ga"] == GaOptions(population=40, iterations=40, crossover=0.5)
    assert (per["pso"].iterations, per["gso"].ga_iterations, per["gso"].crossover) == (40, 20, 0.5)
    assert (per["dls"].iterations, per["dls"].restarts) == (40, 2)


def test_every_method_solves_with_the_same_seeds_and_progress_is_reported() -> None:
    study = IkStatistics(POINTS, ["ga", "pso"], runs=3, seed=5, options={"iterations": 40})
    assert study.total == 2 * 3 * 2
    solver, seen = FakeSolver(), []
    result = study.run(solver, progress=lambda what, done: seen.append((what, done)))  # type: ignore[arg-type]
    assert not result.interrupted and result.done == result.total == 12
    assert seen[:4] == [("A run 1/3 ga", 0), ("A run 1/3 ga", 1), ("A run 1/3 pso", 1), ("A run 1/3 pso", 2)]
    assert seen[-1] == ("B run 3/3 pso", 12)
    children = np.random.SeedSequence(5).spawn(2)
    raw = result.runs
    for k, name in enumerate(POINTS):
        expected = [int(s) for s in children[k].generate_state(3)]
        for m in ("ga", "pso"):
            assert raw[(raw["target"] == name) & (raw["method"] == m)]["seed"].tolist() == expected
    assert all(c["diagnose"] is False and c["attempts"] == 1 for c in solver.calls)
    assert [c["options"].iterations for c in solver.calls[:2]] == [40, 40]
    assert list(raw.columns[:13]) == [
        *("target", "x", "y", "z", "method", "run", "seed", "residual_m", "time_s", "reached", "verdict"),
        *("attempts", "nfev"),
    ]
    assert list(raw.columns[13:]) == ["q.j1", "q.j2"]
    assert tuple(result.table.columns) == STAT_COLUMNS and len(result.table) == 3 * 2


def test_ctrl_c_keeps_the_finished_solves() -> None:
    study = IkStatistics(POINTS, ["ga", "pso", "gso"], runs=2)
    result = study.run(FakeSolver(interrupt_at=8))  # type: ignore[arg-type]
    assert result.interrupted and result.done == 7 and result.total == 12
    table = result.table.set_index(["target", "method"])
    assert table.loc[("A", "gso"), "runs"] == 2 and table.loc[("B", "ga"), "runs"] == 1
    assert table.loc[("B", "pso"), "runs"] == 0 and math.isnan(table.loc[("B", "pso"), "mean_residual_m"])
    nothing = study.run(FakeSolver(interrupt_at=1))  # type: ignore[arg-type]
    assert nothing.interrupted and nothing.done == 0 and nothing.table is None and nothing.runs is None


def test_the_table_is_the_statistics_of_the_runs() -> None:
    rng = np.random.default_rng(0)
    rows = [
        {"target": t, "method": m, "residual_m": float(rng.random()), "time_s": float(rng.random()), "reached": True}
        for t in ("A", "B")
        for m in ("ga", "pso")
        for _ in range(4)
    ]
    raw = pd.DataFrame(rows)
    table = statistics_table(raw, methods=["ga", "pso"]).set_index(["target", "method"])
    assert list(table.index) == [("A", "ga"), ("A", "pso"), ("B", "ga"), ("B", "pso"), ("all", "ga"), ("all", "pso")]
    for (target, method), row in table.iterrows():
        frame = raw if target == "all" else raw[raw["target"] == target]
        values = frame.loc[frame["method"] == method, "residual_m"]
        assert row["runs"] == len(values) and row["reached"] == len(values)
        assert row["mean_residual_m"] == pytest.approx(values.mean()) and row["max_residual_m"] == values.max()
        assert row["var_residual_m2"] == pytest.approx(values.var(ddof=1))
        groups = [frame.loc[frame["method"] == m, "residual_m"] for m in ("ga", "pso")]
        h, p = kruskal(*groups)
        assert row["kruskal_h"] == pytest.approx(h) and row["kruskal_p"] == pytest.approx(p)
    one = statistics_table(raw[raw["target"] == "A"], methods=["ga"])
    assert len(one) == 1 and math.isnan(one.loc[0, "kruskal_h"])  # one target: no "all" row; one method: no test


def test_a_real_study_on_the_arm() -> None:
    solver = IkSolver(Robot.load("amiri_5dof"))
    study = IkStatistics({"G": POINTS["B"]}, ["dls", "gso"], runs=2, options={"iterations": 30})
    result = study.run(solver)
    assert result.done == 4 and (result.runs["verdict"].isin(["reached", "not_converged"])).all()
    again = study.run(solver)
    pd.testing.assert_series_equal(result.runs["residual_m"], again.runs["residual_m"], check_exact=True)


def test_worker_processes_give_the_solves_of_one_process() -> None:
    solver = IkSolver(Robot.load("amiri_5dof"))
    study = IkStatistics(POINTS, ["dls", "pso"], runs=2, options={"iterations": 20})
    alone, spread = study.run(solver), study.run(solver, workers=2)
    pd.testing.assert_frame_equal(alone.runs.drop(columns="time_s"), spread.runs.drop(columns="time_s"))
    pd.testing.assert_frame_equal(alone.table.drop(columns="mean_time_s"), spread.table.drop(columns="mean_time_s"))
