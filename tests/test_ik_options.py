"""Tests of robotctl.ik.options (each IK method's typed options, IK's set-3 defaults) and of the
package's lazy exports."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

import robotctl.ik as ik
from robotctl.errors import SpecError, UnknownNameError
from robotctl.ik import METHODS, SET3, DlsOptions, method_options, resolve_options
from robotctl.optim import CmaesOptions, GaOptions, GsoOptions, PsoOptions, UnknownOptionError


def test_set3_holds_the_second_papers_parameters() -> None:
    # Table 3, set 3: population 40; GSO = GA 300 then PSO 300, crossover 0.7, mutation 0.3; GA and PSO 400
    assert METHODS == ("gso", "ga", "pso", "cmaes", "dls", "auto")
    gso, ga, pso, cmaes, dls, _ = (SET3[m] for m in METHODS)
    assert isinstance(gso, GsoOptions) and (gso.population, gso.ga_iterations, gso.pso_iterations) == (40, 300, 300)
    assert (gso.crossover, gso.mutation, gso.total_iterations) == (0.7, 0.3, 600)
    assert isinstance(ga, GaOptions) and (ga.population, ga.iterations) == (40, 400)
    assert (ga.crossover, ga.mutation) == (0.7, 0.3)
    assert isinstance(pso, PsoOptions) and (pso.population, pso.iterations) == (40, 400)
    assert isinstance(cmaes, CmaesOptions) and (cmaes.population, cmaes.iterations) == (40, 400)  # not the paper's
    assert dls == DlsOptions(restarts=20, steps=60, damping=1e-4) == DlsOptions()
    assert dls.iterations is None and dls.total_iterations == 21 * 60
    with pytest.raises(TypeError):
        SET3["gso"] = GsoOptions()  # type: ignore[index]


def test_resolve_starts_from_set3_and_applies_the_budget() -> None:
    assert resolve_options("gso", None) == SET3["gso"]
    gso = resolve_options("gso", {"iterations": 21})
    assert (gso.population, gso.ga_iterations, gso.pso_iterations, gso.crossover) == (40, 10, 11, 0.7)
    assert resolve_options("gso", {"iterations": 21, "pso_iterations": 0}).total_iterations == 10
    assert resolve_options("ga", {"iterations": 7}) == GaOptions(population=40, iterations=7)
    dls = resolve_options("dls", {"iterations": 70, "restarts": 3})
    assert (dls.iterations, dls.restarts, dls.steps, dls.total_iterations) == (70, 3, 60, 70)
    given = PsoOptions(population=5)
    assert resolve_options("pso", given) is given  # an options object is used as it is
    with pytest.raises(SpecError, match="IK options of pso: expected PsoOptions, got GaOptions"):
        resolve_options("pso", GaOptions())


def test_an_unknown_option_names_the_method_and_lists_the_known_ones() -> None:
    known = "c1, c2, crossover, elite, ga_iterations, handover_radius, iterations, mutation, mutation_scale, "
    known += "population, pso_iterations, velocity_clamp, w, w_damp, w_min"
    with pytest.raises(UnknownOptionError) as info:
        resolve_options("gso", {"bogus": 1})
    assert str(info.value) == f"IK option 'bogus' is not an option of gso; known: {known}"
    assert isinstance(info.value, SpecError)
    with pytest.raises(UnknownOptionError, match=re.escape("IK option 'population' is not an option of dls; known: ")):
        resolve_options("dls", {"population": 4})
    assert method_options("dls") == {"restarts", "steps", "damping", "iterations", "creep"}
    assert method_options("auto") == method_options("dls") | {"swarm_population", "swarm_iterations"}
    pso = {"population", "iterations", "phi1", "phi2", "kappa", "w", "c1", "c2", "velocity_clamp"}
    assert method_options("pso") == pso
    assert method_options("cmaes") == {"population", "iterations", "sigma0", "active"}
    with pytest.raises(UnknownNameError, match="unknown IK method 'bfgs'; known: auto, cmaes, dls, ga, gso, pso"):
        method_options("bfgs")


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"restarts": True}, "IK option restarts of dls: expected an integer >= 0, got True"),
        ({"steps": 2.0}, "IK option steps of dls: expected an integer >= 1, got 2.0"),
        ({"damping": "1"}, "IK option damping of dls: expected a finite number > 0, got '1'"),
        ({"damping": float("inf")}, "IK option damping of dls: expected a finite number > 0, got inf"),
        ({"iterations": -1}, "IK option iterations of dls: expected an integer >= 0, got -1"),
    ],
)
def test_dls_options_check_their_values(values: dict, message: str) -> None:
    with pytest.raises(SpecError, match=re.escape(message)):
        DlsOptions(**values)


def test_dls_options_are_normalised() -> None:
    import numpy as np

    options = DlsOptions(restarts=np.int64(2), damping=1, iterations=np.int32(9))
    assert type(options.restarts) is int and type(options.iterations) is int and options.damping == 1.0
    assert type(options.damping) is float


def test_every_public_name_resolves_lazily() -> None:
    assert sorted(ik.__all__) == sorted(name for names in ik._EXPORTS.values() for name in names)
    for name in ik.__all__:
        assert getattr(ik, name) is not None
    assert set(ik.__all__) <= set(dir(ik))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        ik.nope  # noqa: B018


def test_importing_the_package_loads_no_submodule() -> None:
    code = (
        "import sys, robotctl.ik; "
        "print(sorted(m for m in sys.modules if m.startswith('robotctl.ik.'))); "
        "robotctl.ik.load_targets; "
        "print('robotctl.ik.solver' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[0] == "[]"  # nothing but the package's __init__
    assert out[1] == "False"  # the targets file reader does not need the solver


def optimisers_loaded(code: str) -> list[str]:
    """The optimiser modules (``robotctl.optim.<name>``) a fresh Python has loaded after ``code``."""
    names = [f"robotctl.optim.{n}" for n in ("cmaes", "ga", "gso", "pso")]
    script = f"import json, sys\n{code}\nprint(json.dumps([m for m in {names!r} if m in sys.modules]))"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_a_solve_loads_only_its_own_methods_optimiser() -> None:
    solve = "from robotctl.ik import solve_ik; solve_ik('amiri_5dof', [0.15, 0.10, 0.30], method={!r}, near=None)"
    assert optimisers_loaded(solve.format("auto")) == []
    assert optimisers_loaded("from robotctl.ik import SET3, method_options; method_options('ga')") == [
        "robotctl.optim.ga"
    ]
    assert optimisers_loaded("from robotctl.ik import resolve_options; resolve_options('gso', {'iterations': 4})") == [
        "robotctl.optim.ga",
        "robotctl.optim.gso",
        "robotctl.optim.pso",
    ]


def test_set3_is_read_only_and_builds_each_default_once() -> None:
    assert list(SET3) == list(METHODS) and len(SET3) == len(METHODS)
    assert SET3["ga"] is SET3["ga"]
    with pytest.raises(KeyError):
        SET3["nope"]
