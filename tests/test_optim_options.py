"""Tests of robotctl.optim.options: the typed options of every optimiser, from_mapping, the budget rule."""

from __future__ import annotations

import dataclasses
import inspect
import pickle
import re

import numpy as np
import pytest

from robotctl.errors import RobotctlError, SpecError
from robotctl.optim import (
    OPTIMISERS,
    GaOptions,
    GsoOptions,
    Optimiser,
    PsoOptions,
    UnknownOptionError,
    optimiser_options,
    run_optimiser,
)

from .test_optim import history_bytes, rastrigin, small

METHODS = OPTIMISERS.names()
RUN_ARGUMENTS = {"seed", "initial", "callback", "tol"}

# A valid value other than the default for every option of every method.
NON_DEFAULT = {
    "cmaes": dict(population=9, iterations=6, sigma0=0.4, active=False),
    "pso": dict(population=9, iterations=6, phi1=2.2, phi2=2.1, kappa=0.9, w=0.6, c1=1.2, c2=1.7, velocity_clamp=0.3),
    "ga": dict(population=9, iterations=6, crossover=0.5, mutation=0.2, elite=1, mutation_scale=(0.2, 1e-3)),
    "gso": dict(
        population=9,
        ga_iterations=4,
        pso_iterations=5,
        crossover=0.5,
        mutation=0.2,
        elite=1,
        mutation_scale=(0.2, 1e-3),
        w=1.0,
        w_damp=0.9,
        w_min=0.2,
        c1=(3.0, 2.0),
        c2=(0.2, 1.5),
        velocity_clamp=0.3,
        handover_radius=0.2,
    ),
}


@pytest.mark.parametrize("method", METHODS)
def test_options_are_the_keyword_forms_options_with_the_same_defaults(method: str) -> None:
    record = OPTIMISERS.get(method)
    assert record.options.method == method
    params = inspect.signature(record.function).parameters
    keywords = {n: p.default for n, p in params.items() if p.kind == p.KEYWORD_ONLY and n not in RUN_ARGUMENTS}
    fields = {f.name: f.default for f in dataclasses.fields(record.options)}
    assert keywords == fields  # same names, same defaults: the keyword form cannot drift from the options
    assert set(params) == {"objective", "lower", "upper", *RUN_ARGUMENTS, *fields}  # nothing else to forward
    assert record.options.names() == tuple(sorted({*fields, "iterations"}))


@pytest.mark.parametrize("method", METHODS)
def test_the_keyword_form_forwards_every_option(method: str, monkeypatch: pytest.MonkeyPatch) -> None:
    record = OPTIMISERS.get(method)
    values = NON_DEFAULT[method]
    assert set(values) == {f.name for f in dataclasses.fields(record.options)}, "add the new option to NON_DEFAULT"
    defaults = record.options()
    assert all(getattr(defaults, k) != v for k, v in values.items())
    seen = []
    monkeypatch.setattr(
        Optimiser, "run", lambda self, objective, lower, upper, options, **kw: seen.append((options, kw))
    )
    record.function(rastrigin, [-1, -1], [1, 1], seed=7, tol=0.5, **values)
    ((options, kw),) = seen
    assert options == record.options(**values)
    assert kw == {"seed": 7, "initial": None, "callback": None, "tol": 0.5}


@pytest.mark.parametrize("method", METHODS)
def test_options_are_frozen(method: str) -> None:
    options = OPTIMISERS.get(method).options()
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.population = 3  # type: ignore[misc]


@pytest.mark.parametrize("method", METHODS)
def test_run_with_options_is_the_keyword_form_bit_for_bit(method: str) -> None:
    record = OPTIMISERS.get(method)
    lower, upper = -2 * np.ones(3), 2 * np.ones(3)
    kw = small(method)
    options = record.options(**kw)
    for tol in (None, 1.0):
        a = record.run(rastrigin, lower, upper, options, seed=4, initial=[[0.1, 0.2, 0.3]], tol=tol)
        b = record.function(rastrigin, lower, upper, seed=4, initial=[[0.1, 0.2, 0.3]], tol=tol, **kw)
        c = run_optimiser(method, rastrigin, lower, upper, options, seed=4, initial=[[0.1, 0.2, 0.3]], tol=tol)
        assert history_bytes(a) == history_bytes(b) == history_bytes(c)
        assert a.x.tobytes() == b.x.tobytes() and a.fun == b.fun and a.nfev == b.nfev and a.method == method


@pytest.mark.parametrize("method", METHODS)
def test_from_mapping_rejects_an_unknown_option_naming_the_known_ones(method: str) -> None:
    options_type = OPTIMISERS.get(method).options
    with pytest.raises(UnknownOptionError) as info:
        options_type.from_mapping({"iterations": 5, "generations": 5})
    error = info.value
    assert isinstance(error, SpecError)
    assert error.option == "generations" and error.method == method
    assert error.known == options_type.names()
    message = str(error)
    assert message.startswith(f"optimiser option 'generations' is not an option of {method}; known: ")
    assert message.endswith(", ".join(options_type.names()))
    assert "iterations" in error.known and "population" in error.known
    reworded = str(error.within("tune.options: option"))
    assert reworded.startswith(f"tune.options: option 'generations' is not an option of {method}; known: ")
    with pytest.raises(UnknownOptionError, match="seed"):  # a run argument, not an option
        optimiser_options(method, {"seed": 3})


def test_an_option_of_another_method_is_unknown() -> None:
    with pytest.raises(UnknownOptionError, match="'crossover' is not an option of pso; known: c1, c2, iterations"):
        PsoOptions.from_mapping({"crossover": 0.5})
    several = UnknownOptionError("foo", ("ga", "pso"), ["w", "elite", "w"], context="--option")
    assert str(several) == "--option 'foo' is an option of none of ga, pso; known: elite, w"
    copy = pickle.loads(pickle.dumps(several))
    assert str(copy) == str(several) and (copy.option, copy.method, copy.known) == (
        "foo",
        ("ga", "pso"),
        ("elite", "w"),
    )


@pytest.mark.parametrize("n", [0, 1, 2, 21, 300, 601])
def test_the_gso_budget_is_half_ga_and_the_rest_pso(n: int) -> None:
    options = GsoOptions.from_mapping(iterations=n)
    assert (options.ga_iterations, options.pso_iterations) == (n // 2, n - n // 2)
    assert options.total_iterations == n
    assert GsoOptions.from_mapping({"iterations": n}) == options  # the mapping's budget is the same rule
    assert GsoOptions.split_budget(n) == {"ga_iterations": n // 2, "pso_iterations": n - n // 2}


def test_an_explicit_field_wins_over_the_budget_and_the_population() -> None:
    options = GsoOptions.from_mapping({"pso_iterations": 0}, iterations=21)
    assert (options.ga_iterations, options.pso_iterations, options.total_iterations) == (10, 0, 10)
    assert GsoOptions.from_mapping({"iterations": 10}, iterations=50).total_iterations == 10  # the mapping's budget
    assert GsoOptions.from_mapping({"population": 12}, population=30).population == 12
    assert GsoOptions.from_mapping(population=30).population == 30
    assert GsoOptions.from_mapping() == GsoOptions()


@pytest.mark.parametrize(("options_type", "default"), [(PsoOptions, 15), (GaOptions, 300)])
def test_the_ga_and_pso_budget_is_their_iterations(options_type: type, default: int) -> None:
    assert options_type().total_iterations == default
    options = options_type.from_mapping(population=12, iterations=7)
    assert (options.population, options.iterations, options.total_iterations) == (12, 7, 7)


def test_from_mapping_starts_from_given_defaults() -> None:
    base = GsoOptions(population=12, crossover=0.9)
    options = GsoOptions.from_mapping({"mutation": 0.1}, iterations=40, defaults=base)
    assert (options.population, options.crossover, options.mutation) == (12, 0.9, 0.1)
    assert (options.ga_iterations, options.pso_iterations) == (20, 20)
    assert base.ga_iterations == 300  # the defaults are not changed
    with pytest.raises(RobotctlError, match="defaults must be GaOptions"):
        GaOptions.from_mapping(defaults=base)


@pytest.mark.parametrize(
    ("method", "mapping", "message"),
    [
        ("pso", {"population": 1}, "optimiser option population: expected an integer >= 2, got 1"),
        ("ga", {"iterations": -1}, "optimiser option iterations: expected an integer >= 0, got -1"),
        ("gso", {"iterations": -1}, "optimiser option iterations: expected an integer >= 0, got -1"),
        ("gso", {"iterations": 2.5}, "optimiser option iterations: expected an integer >= 0, got 2.5"),
        ("ga", {"crossover": 1.5}, "optimiser option crossover: expected a number in [0.0, 1.0], found 1.5"),
        ("gso", {"elite": 40}, "ga option elite: expected fewer than population=40, found 40"),
        ("gso", {"c1": 3.0}, "optimiser option c1: expected a (start, end) pair, found 3.0"),
        ("pso", {"phi1": 1.0}, "pso constriction: expected phi1 + phi2 > 4"),
        ("pso", {"w": -1}, "optimiser option w: expected a number in [0.0, inf], found -1"),
        ("gso", {"handover_radius": 0}, "optimiser option handover_radius: expected a number in (0.0, inf]"),
    ],
)
def test_values_are_checked_as_the_keyword_forms_check_them(method: str, mapping: dict, message: str) -> None:
    with pytest.raises(RobotctlError, match=re.escape(message)):
        optimiser_options(method, mapping)
    if not (method == "gso" and "iterations" in mapping):  # the budget of gso is not one of its keywords
        with pytest.raises(RobotctlError, match=re.escape(message)):
            OPTIMISERS.get(method).function(rastrigin, [-1, -1], [1, 1], **mapping)


def test_values_are_normalised() -> None:
    options = GsoOptions(population=np.int64(12), c1=[3, 2], crossover=1)
    assert type(options.population) is int and options.c1 == (3.0, 2.0) and options.crossover == 1.0
    assert PsoOptions(w=1).coefficients()[0] == 1.0
    w, c1, c2 = PsoOptions().coefficients()
    assert w == pytest.approx(0.7298, abs=1e-4) and c1 == c2 == pytest.approx(1.4962, abs=1e-4)
    assert GaOptions().as_dict()["mutation_scale"] == (0.1, 1e-4)


def test_run_checks_the_options_type() -> None:
    with pytest.raises(RobotctlError, match="optimiser pso: expected PsoOptions, found GaOptions"):
        run_optimiser("pso", rastrigin, [-1, -1], [1, 1], GaOptions(), seed=0)
