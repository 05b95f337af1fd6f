"""Tests of robotctl.optim: every registered optimiser on the same contract and benchmarks."""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pytest

from robotctl.errors import RobotctlError, UnknownNameError
from robotctl.optim import OPTIMISERS, IterationRecord, Optimiser, OptimResult, get_optimiser
from robotctl.optim.base import PENDING_RECORDS
from robotctl.optim.gso import tvac_schedule
from robotctl.optim.pso import constriction

METHODS = OPTIMISERS.names()

# A small budget per method for the contract tests (fast; not about accuracy).
SMALL = {
    "pso": dict(population=12, iterations=20),
    "ga": dict(population=12, iterations=20),
    "gso": dict(population=12, ga_iterations=10, pso_iterations=10),
    "cmaes": dict(population=12, iterations=20),
}


def small(method: str) -> dict:
    """The contract-test budget of ``method`` (every registered method must have one)."""
    assert method in SMALL, f"add a small budget for the new optimiser {method!r} to SMALL"
    return dict(SMALL[method])


def budget_iterations(method: str, kw: dict) -> int:
    return kw["iterations"] if "iterations" in kw else kw["ga_iterations"] + kw["pso_iterations"]


def sphere(X: np.ndarray) -> np.ndarray:
    return np.sum(X**2, axis=1)


def rosenbrock(X: np.ndarray) -> np.ndarray:
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2, axis=1)


def rastrigin(X: np.ndarray) -> np.ndarray:
    return 10.0 * X.shape[1] + np.sum(X**2 - 10.0 * np.cos(2.0 * np.pi * X), axis=1)


# Benchmarks: objective, box, minimiser, tolerance on f and the budget of each method.
# Budgets and tolerances were chosen from seeds 0-19 (worst successful run in brackets):
# - sphere 6-D: pso 2e-12, ga 3e-7, gso 1e-18 - all 20 seeds pass.
# - Rosenbrock 6-D: pso 5e-2, ga 9e-2, gso 8e-2; 1-2 seeds in 20 end in the local minimum near
#   (-1, 1, 1, 1, 1, 1) at f = 3.97 (pso: seed 6; ga and gso share their GA stream: seeds 6, 12).
#   The tolerance 0.2 is far below that basin, so passing means the global valley was found.
# - Rastrigin 2-D: pso 1e-7, ga 4e-7, gso 0 - all 20 seeds pass.
# - cmaes: sphere 2e-12, Rosenbrock 4e-10, Rastrigin 0 - all 20 seeds pass. CMA-ES is a local method on
#   Rastrigin: with population 20 it ends in a neighbouring minimum (f = 0.995) in 11 seeds of 20; population 100
#   and sigma0 = 0.5 of the box pass all 20.
class Bench(NamedTuple):
    objective: Callable[[np.ndarray], np.ndarray]
    dim: int
    half_width: float  # box [-half_width, half_width]^dim
    x_star: np.ndarray
    tol_f: float  # pass: f(result) <= tol_f
    budgets: dict[str, dict]


BENCHMARKS = {
    "sphere": Bench(
        sphere,
        dim=6,
        half_width=5.0,
        x_star=np.zeros(6),
        tol_f=1e-5,
        budgets={
            "pso": dict(population=30, iterations=200),
            "ga": dict(population=40, iterations=300),
            "gso": dict(population=40, ga_iterations=150, pso_iterations=150),
            "cmaes": dict(population=20, iterations=100),
        },
    ),
    "rosenbrock": Bench(
        rosenbrock,
        dim=6,
        half_width=2.0,
        x_star=np.ones(6),
        tol_f=0.2,
        budgets={
            "pso": dict(population=60, iterations=1000),
            "ga": dict(population=60, iterations=1500),
            "gso": dict(population=60, ga_iterations=1500, pso_iterations=500),
            "cmaes": dict(population=20, iterations=200),
        },
    ),
    "rastrigin": Bench(
        rastrigin,
        dim=2,
        half_width=5.12,
        x_star=np.zeros(2),
        tol_f=1e-5,
        budgets={
            "pso": dict(population=30, iterations=100),
            "ga": dict(population=40, iterations=200),
            "gso": dict(population=40, ga_iterations=100, pso_iterations=100),
            "cmaes": dict(population=100, iterations=50, sigma0=0.5),
        },
    ),
}


def in_box(objective, lower, upper, seen: list | None = None):
    """Wrap ``objective``: every evaluated row must lie inside [lower, upper] (and be read-only)."""
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)

    def wrapped(rows: np.ndarray) -> np.ndarray:
        assert rows.ndim == 2 and rows.shape[1] == lo.size
        assert not rows.flags.writeable
        assert np.all(rows >= lo) and np.all(rows <= hi), "an evaluated row left the box"
        if seen is not None:
            seen.append(rows.copy())
        return objective(rows)

    return wrapped


def test_registry_holds_the_four_methods():
    assert set(METHODS) == {"pso", "ga", "gso", "cmaes"}
    for name in METHODS:
        record = OPTIMISERS.get(name)
        assert isinstance(record, Optimiser) and record.name == name
        assert get_optimiser(name) is record.function


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(UnknownNameError) as info:
        get_optimiser("simplex")
    message = str(info.value)
    assert "simplex" in message and "optimiser" in message
    for name in METHODS:
        assert name in message


def test_constriction_matches_the_first_paper():
    w, c1, c2 = constriction()
    assert w == pytest.approx(0.7298, abs=1e-4)
    assert c1 == pytest.approx(1.4962, abs=1e-4) and c2 == c1


def test_gso_schedule_is_eq_34_to_38():
    n = 300
    ws, c1, c2 = tvac_schedule(n, w=1.2, w_damp=0.95, c1=(3.9, 2.1), c2=(0.1, 1.9))
    a = np.arange(1, n + 1) / n
    np.testing.assert_allclose(c1, 1.8 * (1 - a) + 2.1)  # eq. 35
    np.testing.assert_allclose(c2, 1.8 * a + 0.1)  # eq. 36
    np.testing.assert_allclose(np.add(c1, c2), 4.0)
    np.testing.assert_allclose(ws, 1.2 * 0.95 ** np.arange(n))  # eq. 34, w_damp = 0.95, no floor
    floored, _, _ = tvac_schedule(n, w=1.2, w_damp=0.95, w_min=0.3, c1=(3.9, 2.1), c2=(0.1, 1.9))
    np.testing.assert_allclose(floored, np.maximum(ws, 0.3))


@pytest.mark.parametrize("problem", list(BENCHMARKS))
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_finds_the_minimum(method, problem, seed):
    objective, dim, half, x_star, tol_f, budgets = BENCHMARKS[problem]
    assert method in budgets, f"add a {problem} budget for the new optimiser {method!r}"
    lower, upper = -half * np.ones(dim), half * np.ones(dim)
    res = get_optimiser(method)(objective, lower, upper, seed=seed, **budgets[method])
    assert res.fun <= tol_f, f"{method} on {problem}, seed {seed}: f = {res.fun:.3g} > {tol_f}"
    assert res.fun == pytest.approx(float(objective(res.x[None])[0]), abs=0.0)
    if problem == "rosenbrock":
        assert np.max(np.abs(res.x - x_star)) < 0.5  # the global valley, not the (-1, 1, ...) one
    else:
        assert np.max(np.abs(res.x - x_star)) < 1e-2


@pytest.mark.parametrize("method", METHODS)
def test_bounds_are_never_left(method):
    # optimum outside an asymmetric box: the swarm / population is pushed against the walls
    lower, upper = np.array([-1.0, 0.5, -3.0, 2.0]), np.array([1.0, 0.75, 4.0, 2.5])
    centre = np.array([3.0, -3.0, 0.3, 5.0])

    def shifted(X):
        return np.sum((X - centre) ** 2, axis=1)

    seen: list[np.ndarray] = []
    kw = {**small(method), "population": 20}
    kw.update({k: 3 * v for k, v in kw.items() if k.endswith("iterations")})
    initial = [[50.0, -50.0, 0.0, 0.0], [-50.0, 50.0, 9.0, -9.0]]  # far outside: clipped in
    res = get_optimiser(method)(in_box(shifted, lower, upper, seen), lower, upper, seed=3, initial=initial, **kw)
    rows = np.concatenate(seen)
    assert rows.shape[0] == res.nfev
    assert np.all(rows >= lower) and np.all(rows <= upper)
    assert np.all(res.x >= lower) and np.all(res.x <= upper)
    # the walls were reached (clipped rows sit exactly on them; cmaes's BoundTransform approaches a wall
    # smoothly, to within ~1e-12 of the width) and the best point is near the corner nearest `centre`
    gap = 1e-9 * (upper - lower) if method == "cmaes" else 0.0 * upper
    assert np.any(rows[:, 0] >= upper[0] - gap[0]) and np.any(rows[:, 1] <= lower[1] + gap[1])
    assert np.any(rows[:, 3] >= upper[3] - gap[3])
    np.testing.assert_allclose(res.x[[0, 1, 3]], [1.0, 0.5, 2.5], atol=0.05)


def history_bytes(res: OptimResult) -> bytes:
    parts = []
    for r in res.history:
        parts.append(np.array([r.iteration, r.best, r.mean, r.worst], dtype=float).tobytes())
        parts.append(r.best_x.tobytes())
        parts.append(r.phase.encode())
    return b"".join(parts)


@pytest.mark.parametrize("method", METHODS)
def test_same_seed_same_history_different_seed_differs(method):
    opt = get_optimiser(method)
    kw = small(method)
    lower, upper = -2 * np.ones(3), 2 * np.ones(3)
    a = opt(rastrigin, lower, upper, seed=11, **kw)
    b = opt(rastrigin, lower, upper, seed=11, **kw)
    c = opt(rastrigin, lower, upper, seed=12, **kw)
    assert history_bytes(a) == history_bytes(b)
    assert a.x.tobytes() == b.x.tobytes() and a.fun == b.fun and a.nfev == b.nfev
    assert history_bytes(a) != history_bytes(c)


@pytest.mark.parametrize("method", ["gso", "pso"])
def test_history_is_the_same_with_and_without_a_callback(method):
    # without a callback the records' statistics are computed in blocks after the iterations: the same
    # numbers (infeasible rows and a run longer than one block included) as one record at a time
    def partly_infeasible(X):
        f = rastrigin(X)
        f[X[:, 0] > 1.5] = np.inf
        return f

    kw = {
        "gso": {"population": 6, "ga_iterations": 700, "pso_iterations": 700},
        "pso": {"population": 6, "iterations": 1400},
    }
    opt = get_optimiser(method)
    lower, upper = -2 * np.ones(3), 2 * np.ones(3)
    seen: list[IterationRecord] = []
    quiet = opt(partly_infeasible, lower, upper, seed=4, **kw[method])
    watched = opt(partly_infeasible, lower, upper, seed=4, callback=seen.append, **kw[method])
    assert len(quiet.history) == 1401 > PENDING_RECORDS
    assert history_bytes(quiet) == history_bytes(watched)
    assert [r.iteration for r in seen] == list(range(1401))


@pytest.mark.parametrize("method", METHODS)
def test_never_worse_than_the_injected_rows(method):
    opt = get_optimiser(method)
    lower, upper = -5 * np.ones(6), 5 * np.ones(6)
    rng = np.random.default_rng(0)
    for trial in range(3):
        initial = rng.uniform(-1, 1, size=(3, 6)) * [[1.0], [0.1], [0.01]]
        best_injected = float(np.min(rosenbrock(initial)))
        for kw in (small(method), {**small(method), "callback": lambda r: True}):
            res = opt(rosenbrock, lower, upper, seed=trial, initial=initial, **kw)
            assert res.fun <= best_injected
            assert res.history[0].best <= best_injected
    # an exact optimum among the rows is kept (and a single row may be given as (dim,))
    res = opt(sphere, lower, upper, seed=0, initial=np.zeros(6), **small(method))
    assert res.fun == 0.0 and np.all(res.x == 0.0)


@pytest.mark.parametrize("method", METHODS)
def test_callback_true_stops_after_that_iteration(method):
    seen: list[IterationRecord] = []

    def stop_at_3(record: IterationRecord) -> bool:
        seen.append(record)
        return record.iteration == 3

    kw = small(method)
    res = get_optimiser(method)(sphere, [-1, -1], [1, 1], seed=0, callback=stop_at_3, **kw)
    assert res.stopped_early and not res.converged
    assert [r.iteration for r in res.history] == [0, 1, 2, 3]
    assert res.iterations == 3
    assert seen == res.history  # called once per iteration, iteration 0 included, same records

    calls: list[int] = []
    full = get_optimiser(method)(sphere, [-1, -1], [1, 1], seed=0, callback=lambda r: calls.append(r.iteration), **kw)
    n = budget_iterations(method, kw)
    assert not full.stopped_early and full.iterations == n and len(full.history) == n + 1
    assert calls == list(range(n + 1))


@pytest.mark.parametrize("method", METHODS)
def test_tol_stops_with_converged(method):
    kw = {**small(method), "population": 20}
    n = budget_iterations(method, kw)
    res = get_optimiser(method)(sphere, -np.ones(2), np.ones(2), seed=0, tol=1e-2, **kw)
    assert res.converged and not res.stopped_early
    assert res.fun <= 1e-2
    assert res.iterations < n and len(res.history) == res.iterations + 1
    assert all(r.best > 1e-2 for r in res.history[:-1])
    never = get_optimiser(method)(sphere, -np.ones(2), np.ones(2), seed=0, tol=-1.0, **kw)
    assert not never.converged and never.iterations == n


@pytest.mark.parametrize("method", METHODS)
def test_history_and_counts(method):
    kw = small(method)
    pop = kw["population"]
    res = get_optimiser(method)(rastrigin, -np.ones(3), np.ones(3), seed=5, **kw)
    assert isinstance(res, OptimResult) and res.method == method
    assert res.x.shape == (3,) and isinstance(res.fun, float)
    bests = [r.best for r in res.history]
    assert all(b1 <= b0 for b0, b1 in zip(bests, bests[1:], strict=False))
    assert res.fun == bests[-1] and np.array_equal(res.x, res.history[-1].best_x)
    for r in res.history:
        assert r.best <= r.mean <= r.worst
    if method == "pso":
        assert res.nfev == pop * (kw["iterations"] + 1)
        assert {r.phase for r in res.history} == {"pso"}
    elif method == "ga":
        assert res.nfev == pop + kw["iterations"] * (pop - 2)
        assert {r.phase for r in res.history} == {"ga"}
    elif method == "gso":
        g, p = kw["ga_iterations"], kw["pso_iterations"]
        assert res.nfev == pop * (1 + p) + g * (pop - 2)
        assert [r.phase for r in res.history] == ["ga"] * (g + 1) + ["pso"] * p
    elif method == "cmaes":
        assert res.nfev == pop * (kw["iterations"] + 1)
        assert {r.phase for r in res.history} == {"cmaes"}
    assert res.nfev == OPTIMISERS.get(method).options(**kw).evaluations  # the budget the options announce
    row = res.history[-1].as_dict()
    assert list(row) == ["iteration", "phase", "best", "mean", "worst", "x0", "x1", "x2"]
    assert row["x2"] == res.history[-1].best_x[2]


@pytest.mark.parametrize("method", METHODS)
def test_infeasible_candidates(method):
    # inf (and nan, read as inf) marks infeasible rows; statistics use the finite ones only
    def half_infeasible(X):
        f = sphere(X - 0.5)
        f[X[:, 0] < 0.0] = np.inf
        f[X[:, 1] < -0.5] = np.nan
        return f

    res = get_optimiser(method)(half_infeasible, -np.ones(2), np.ones(2), seed=1, **small(method))
    assert math.isfinite(res.fun) and res.x[0] >= 0.0 and res.x[1] >= -0.5
    assert all(math.isfinite(r.mean) and math.isfinite(r.worst) for r in res.history)

    nothing = get_optimiser(method)(lambda X: np.full(len(X), np.inf), -np.ones(2), np.ones(2), seed=1, **small(method))
    assert nothing.fun == math.inf and nothing.x.shape == (2,)
    assert all(math.isnan(r.mean) and math.isnan(r.worst) for r in nothing.history)


BAD_BOUNDS = {
    "lower above upper": ([0.0, 2.0], [1.0, 1.0]),
    "lower equals upper": ([0.0, 1.0], [1.0, 1.0]),
    "nan": ([0.0, np.nan], [1.0, 1.0]),
    "inf": ([0.0, -np.inf], [1.0, 1.0]),
    "length mismatch": ([0.0, 0.0], [1.0, 1.0, 1.0]),
    "2-D": ([[0.0, 0.0]], [[1.0, 1.0]]),
    "empty": ([], []),
    "not numbers": (["a", "b"], [1.0, 1.0]),
}


@pytest.mark.parametrize("case", list(BAD_BOUNDS))
@pytest.mark.parametrize("method", METHODS)
def test_bad_bounds_raise(method, case):
    lower, upper = BAD_BOUNDS[case]
    calls = []
    with pytest.raises(RobotctlError, match="optimiser bounds") as info:
        get_optimiser(method)(lambda X: calls.append(1) or sphere(X), lower, upper, **small(method))
    assert "\n" not in str(info.value) and not calls


@pytest.mark.parametrize("method", METHODS)
def test_bad_options_raise(method):
    opt = get_optimiser(method)
    box = (-np.ones(2), np.ones(2))
    with pytest.raises(RobotctlError, match="population"):
        opt(sphere, *box, **{**small(method), "population": 1})
    with pytest.raises(RobotctlError, match="seed"):
        opt(sphere, *box, **{**small(method), "seed": -1})
    with pytest.raises(RobotctlError, match="initial"):
        opt(sphere, *box, initial=np.zeros((2, 3)), **small(method))
    with pytest.raises(RobotctlError, match="initial"):
        opt(sphere, *box, initial=np.zeros((13, 2)), **small(method))  # more rows than population
    with pytest.raises(RobotctlError, match="tol"):
        opt(sphere, *box, tol=float("nan"), **small(method))
    with pytest.raises(RobotctlError, match="objective"):
        opt(lambda X: np.zeros(len(X) + 1), *box, **small(method))
    if method in ("ga", "gso"):
        with pytest.raises(RobotctlError, match="crossover"):
            opt(sphere, *box, crossover=1.5, **small(method))
        with pytest.raises(RobotctlError, match="elite"):
            opt(sphere, *box, elite=12, **small(method))
    if method == "cmaes":
        for bad in (0.0, 1.5, float("nan")):
            with pytest.raises(RobotctlError, match="sigma0"):
                opt(sphere, *box, sigma0=bad, **small(method))
        with pytest.raises(RobotctlError, match="active"):
            opt(sphere, *box, active="yes", **small(method))


def test_cmaes_draws_only_from_its_seed_and_writes_no_files(tmp_path, monkeypatch):
    """cma seeds numpy's global generator unless told not to, and logs to outcmaes/ by default: neither here."""
    monkeypatch.chdir(tmp_path)
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    a = get_optimiser("cmaes")(rastrigin, -np.ones(3), np.ones(3), seed=4, **small("cmaes"))
    np.testing.assert_array_equal(np.random.get_state()[1], before)
    np.random.seed(999)  # another global state: the same run
    b = get_optimiser("cmaes")(rastrigin, -np.ones(3), np.ones(3), seed=4, **small("cmaes"))
    assert history_bytes(a) == history_bytes(b)
    assert list(tmp_path.iterdir()) == []


def test_cmaes_starts_at_the_best_of_the_initial_population():
    """The strategy's first mean is the best row of iteration 0 (the injected start, when it is the best)."""
    start = np.array([0.3, -0.2, 0.1])
    seen: list[np.ndarray] = []
    kw = {"population": 200, "iterations": 1, "sigma0": 0.01}

    def bowl(X):  # its minimum is the injected start: no random row beats it
        return sphere(X - start)

    get_optimiser("cmaes")(in_box(bowl, -np.ones(3), np.ones(3), seen), -np.ones(3), np.ones(3), initial=start,
                           seed=0, **kw)  # fmt: skip
    first = seen[1]  # the first generation: sigma = 0.01 * width = 0.02 around the start
    np.testing.assert_allclose(first.mean(axis=0), start, atol=0.01)
    assert np.all(np.abs(first - start) < 0.02 * 6)


def test_the_registry_knows_every_optimiser_before_loading_it() -> None:
    code = (
        "import sys; from robotctl.optim import OPTIMISERS; "
        "print(OPTIMISERS.names(), 'pso' in OPTIMISERS, 'robotctl.optim.pso' in sys.modules); "
        "OPTIMISERS.get('pso'); print('robotctl.optim.pso' in sys.modules, 'robotctl.optim.ga' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out == ["['cmaes', 'ga', 'pso', 'gso'] True False", "True False"]
    assert list(OPTIMISERS) == ["cmaes", "ga", "pso", "gso"]
    with pytest.raises(UnknownNameError, match="known: cmaes, ga, gso, pso"):
        OPTIMISERS.get("nope")
