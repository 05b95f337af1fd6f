"""Tests of robotctl.cli.ik_options (``--method``, ``--fix``, ``--option`` parsing) and of the CLI's wording."""

from __future__ import annotations

import json
import math

import pytest
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.cli.ik_options import fixed_joints, parse_fix, parse_methods, parse_options
from robotctl.errors import SpecError, UnknownNameError
from robotctl.ik import IkSolver
from robotctl.robot import Robot

runner = CliRunner()


def test_methods() -> None:
    assert parse_methods(" gso , dls") == ["gso", "dls"]
    with pytest.raises(SpecError, match=r"--method ',': expected one or more of gso, ga, pso, cmaes, dls, auto"):
        parse_methods(",")
    with pytest.raises(SpecError, match="--method 'ga,ga': 'ga' is named twice"):
        parse_methods("ga,ga")
    with pytest.raises(UnknownNameError, match="unknown IK method 'bfgs'"):
        parse_methods("bfgs")


def test_fix() -> None:
    assert parse_fix(["joint5=pi/2", " joint3 = -1 "]) == {"joint5": math.pi / 2, "joint3": -1.0}
    for bad in ("joint5", "=1", "joint5= "):
        with pytest.raises(SpecError, match=f"--fix '{bad}': expected joint=value, e.g. joint5=1.57"):
            parse_fix([bad])
    with pytest.raises(SpecError, match=r"--fix 'joint5=abc': 'abc' is not a number"):
        parse_fix(["joint5=abc"])
    amiri, reyes = Robot.load("amiri_5dof").ik_held_joints, Robot.load("reyes_3dof").ik_held_joints
    assert fixed_joints([], amiri) is None  # the solver's default
    assert fixed_joints(["joint3=-1"], amiri) == {"joint5": 1.57, "joint3": -1.0}
    assert fixed_joints(["none", "joint3=-1"], amiri) == {"joint3": -1.0}
    assert fixed_joints(["None"], reyes) == {}


def test_options() -> None:
    options = parse_options(["iterations=40", "crossover=0.5", "w=pi/4", "elite=-1"])
    assert options == {"iterations": 40, "crossover": 0.5, "w": math.pi / 4, "elite": -1}
    assert type(options["iterations"]) is int and type(options["crossover"]) is float
    with pytest.raises(SpecError, match="--option 'bogus': expected key=value, e.g. iterations=100"):
        parse_options(["bogus"])
    with pytest.raises(SpecError, match=r"--option 'w=x': 'x' is not a number"):
        parse_options(["w=x"])


def test_the_library_speaks_of_values_the_cli_of_flags() -> None:
    solver = IkSolver(Robot.load("amiri_5dof"))
    res = solver.solve((0.15, 0.10, 0.30), method="gso", attempts=1, options={"iterations": 10}, diagnose=False)
    assert res.verdict == "not_converged" and "--" not in res.message  # what the method alone reached
    result = runner.invoke(
        app, ["ik", "--target", "0.15", "0.10", "0.30", "--attempts", "1", "-O", "iterations=10", "--json"]
    )
    answer = json.loads(result.output)  # one solve keeps what its search found after the method fell short
    assert result.exit_code == 0 and answer["verdict"] == "reached"
    assert answer["found_by"] == "a damped least-squares search after every run of gso ended above tol"
    assert "--" not in answer["message"]
    result = runner.invoke(app, ["ik", "--target", "0.1", "0.1", "0.1", "--runs", "1", "-O", "restarts=1"])
    assert result.exit_code == 2
    assert "--option 'restarts' is an option of none of gso; known: c1, c2" in " ".join(result.output.split())
