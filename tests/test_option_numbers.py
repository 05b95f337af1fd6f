"""Numbers that are not finite, overflow, or ask for more than can be allocated are refused before use, in one line."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.ik.solver import goal_quaternion
from robotctl.notation import parse_number

from .conftest import CONFIGS
from .refusals import assert_refused

runner = CliRunner()
TARGET = ["--target", "0.1", "0.2", "0.3"]


@pytest.mark.parametrize("text", ["1e309", "2*1e308", "1e308*10-1e308*10", "1" + "0" * 400])
def test_a_number_that_overflows_is_not_a_number(text: str) -> None:
    with pytest.raises(ValueError, match="is not a finite number"):
        parse_number(text)


REFUSED = {
    "a target beyond floating point's squares": (
        ["--target", "1e308", "0", "0"],
        "IK target: expected three numbers within +-1e+06 m (x, y, z), got [1e+308, 0.0, 0.0]",
    ),
    "an infinite target": (["--target", "inf", "0", "0"], "--target inf 0 0: expected three finite numbers"),
    "a NaN tolerance": ([*TARGET, "--tol", "nan"], "--tol: expected a finite number >= 0, got nan"),
    "an orientation that overflows": (
        [*TARGET, "-m", "dls", "--orientation", "2*1e308,0,0"],
        "--orientation '2*1e308,0,0': '2*1e308' is not a finite number (it overflows floating point)",
    ),
    "a held joint that overflows": ([*TARGET, "--fix", "joint5=1e999"], "'1e999' is not a finite number"),
    "a budget no memory holds": (
        [*TARGET, "--option", f"iterations={10**50}"],
        f"optimiser option iterations: expected an integer from 0 to 1,000,000, got {10**50}",
    ),
    "a population no memory holds": (
        [*TARGET, "-m", "pso", "--option", "population=1000000000"],
        "optimiser option population: expected an integer from 2 to 1,000,000, got 1000000000",
    ),
}


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_ik_refuses_numbers_it_cannot_use(case: str) -> None:
    options, says = REFUSED[case]
    assert_refused(runner.invoke(app, ["ik", *options]), says=says)


def test_a_huge_but_finite_quaternion_is_a_direction_and_raises_no_overflow() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quat = goal_quaternion([1e308, 1e308, 0.0, 0.0], "dls")
    np.testing.assert_allclose(quat, [2**-0.5, 2**-0.5, 0.0, 0.0])


def test_a_targets_file_with_a_number_that_overflows_is_one_line(tmp_path: Path) -> None:
    path = tmp_path / "targets.yaml"
    path.write_text(f"targets:\n  A: [{10**400}, 0, 0]\n")
    assert_refused(runner.invoke(app, ["ik", "--targets", str(path)]), says="targets.A: int too large")


def test_a_spec_number_that_overflows_is_one_line_naming_the_field(tmp_path: Path) -> None:
    data = yaml.safe_load((CONFIGS / "pd.yaml").read_text())
    data["task"]["duration"] = "1e308*10"
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    result = runner.invoke(app, ["run", str(path), "-o", str(tmp_path / "run")])
    assert_refused(result, says="task.duration: '1e308*10' is not a finite number", absent=[tmp_path / "run"])


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (
            {"task": {"kind": "setpoint", "q0": 0, "q_d": 0.1, "duration": 1e30}},
            "task.duration: a task of 1e+30 s is 4e+32",
        ),
        (
            {"task": {"kind": "random_setpoints", "count": 10**12, "hold": 1.0}},
            "task.count x task.hold: a task of 1e+12 s is 4e+14 control ticks of 0.0025 s; at most 2,000,000",
        ),
        ({"sim": {"physics_dt": 1e-300, "control_dt": 0.0025}}, "at most 100,000 physics steps per control tick"),
    ],
)
def test_a_task_too_long_to_log_is_refused_before_anything_is_allocated(
    tmp_path: Path, change: dict, says: str
) -> None:
    data = yaml.safe_load((CONFIGS / "pd.yaml").read_text()) | change
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    assert_refused(runner.invoke(app, ["run", str(path), "-o", str(tmp_path / "run")]), says=says,
                   absent=[tmp_path / "run"])  # fmt: skip


def test_a_sweep_batch_too_large_to_log_is_refused_naming_the_batch(tmp_path: Path) -> None:
    data = yaml.safe_load((CONFIGS / "pd.yaml").read_text())
    data["task"]["duration"] = 4000.0  # 1,600,000 ticks
    data["sweep"] = {"vary": {"seed": {"values": list(range(30))}}, "batch": 30}
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    result = runner.invoke(app, ["sweep", str(path), "-o", str(tmp_path / "sw")])
    assert_refused(result, says="sweep.batch: 30 samples of 1,600,001 ticks x 3 joints log 432,000,270 numbers at once",
                   absent=[tmp_path / "sw"])  # fmt: skip


def test_a_targets_files_coordinates_may_be_written_as_arithmetic(tmp_path: Path) -> None:
    from robotctl.ik.targets import parse_targets

    points = parse_targets({"A": ["0.1", "pi/20", "2*0.07"], "B": [0.1, 0.2, 0.3]}, where="targets")
    np.testing.assert_array_equal(points["A"], [0.1, np.pi / 20, 2 * 0.07])
    np.testing.assert_array_equal(points["B"], [0.1, 0.2, 0.3])
