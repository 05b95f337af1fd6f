"""``robotctl check`` (robotctl.analysis.check, .conditions, .arm): conditions with their numbers, before running."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.analysis.check import check
from robotctl.cli import app

from .conftest import CONFIGS, write_arm

runner = CliRunner()
G3_AT_REST = 0.0667  # the paper's g3(0) = 0.0667 cos(0), Nm: the elbow's gravity torque hanging down


def find(report, controller, name, joint=None):
    (c,) = [c for c in report.conditions if (c.controller, c.name, c.joint) == (controller, name, joint)]
    return c


@pytest.fixture(scope="module")
def compare():
    return check(CONFIGS / "compare_setpoint.yaml")


def test_the_l2_bounds_of_table_2_sit_above_the_papers_figures(compare) -> None:
    bounds = {b.controller: b for b in compare.bounds}
    for kind, bound, paper in (("pd", 18.84, 10.728), ("asinh", 12.43, 6.735), ("atanh", 21.77, 19.59)):
        assert bounds[kind].l2_deg == pytest.approx(bound, rel=5e-3)
        assert bounds[kind].paper_l2_deg == paper and bounds[kind].paper_below


def test_eq15_fails_with_its_numbers(compare) -> None:
    c = find(compare, "asinh", "eq15")
    assert not c.holds
    assert c.lhs == pytest.approx(0.1 / 4) and c.rhs == pytest.approx(13.2)  # the elbow's 0.1 Nm s/rad, Kv1
    assert "52.8 Nm s/rad" in c.note  # 4 x 13.2
    assert [x.name for x in compare.conditions if x.controller != "asinh" and x.name == "eq15"] == []


def test_the_elbow_saturates_at_the_first_tick_for_pd_and_atanh_and_asinh_exceeds_the_budget(compare) -> None:
    e0 = math.pi / 4
    expected = {"pd": 5.093 * e0, "asinh": 5.4352 * math.asinh(e0), "atanh": 3.7289 * math.atanh(e0)}
    for kind, control in expected.items():
        first = find(compare, kind, "first_tick_torque", "elbow")
        assert first.lhs == pytest.approx(control + G3_AT_REST, abs=2e-4) and first.rhs == 4.0
        assert first.holds == (kind == "asinh")  # asinh: 3.920 + 0.067 = 3.987 Nm, just inside
        budget = find(compare, kind, "control_budget", "elbow")
        assert budget.lhs == pytest.approx(control, rel=1e-9)
        assert budget.rhs == pytest.approx(4.0 - math.hypot(1.0938, 0.0667), abs=2e-3) and not budget.holds


def test_json_holds_the_same_numbers() -> None:
    result = runner.invoke(app, ["check", str(CONFIGS / "compare_setpoint.yaml"), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    bounds = {b["controller"]: b["l2_deg"] for b in data["l2_lower_bounds"]}
    assert bounds["asinh"] == pytest.approx(12.43, rel=5e-3)
    (eq15,) = [c for c in data["conditions"] if c["name"] == "eq15"]
    assert eq15["holds"] is False and eq15["lhs"] == pytest.approx(0.025)
    assert data["failed"] == 6


def test_pid_arm5_flags_joint1s_pi_d_loop_and_the_wrists_sampled_derivative() -> None:
    report = check(CONFIGS / "pid_arm5.yaml")
    routh = find(report, "pid", "pid_routh", "joint1")
    assert not routh.holds
    assert (routh.lhs / 295.5165) == pytest.approx(0.1196, rel=2e-3)  # needs I < 0.12 kg m^2
    assert report.facts.inertia_max[0] == pytest.approx(0.25, abs=0.01)
    assert "needs I < 0.1196" in routh.note
    wrist = find(report, "pid", "derivative_sampling", "joint5")
    assert not wrist.holds and wrist.lhs == pytest.approx(4.12 * 0.0025 / 0.00012, rel=1e-6)
    assert all(find(report, "pid", "pid_routh", f"joint{j}").holds for j in (2, 3, 4, 5))


def test_an_arm_the_project_did_not_write_gets_the_same_analysis(tmp_path: Path) -> None:
    spec = {
        "name": "foreign",
        "robot": {"model": str(write_arm(tmp_path))},
        "task": {"kind": "setpoint", "q0": 0.0, "q_d": [0.5, 0.4, -0.3], "duration": 1.0},
        "controllers": [
            {"kind": "asinh", "gains": {"kp": [20.0, 30.0, 4.0], "kv": [3.0, 4.0, 0.5]}},
            {"kind": "pid", "gains": {"kp": [20.0, 30.0, 4.0], "ki": [5.0, 5.0, 1.0], "kd": [3.0, 4.0, 0.5]}},
        ],
    }
    path = tmp_path / "foreign.yaml"
    path.write_text(yaml.safe_dump(spec))
    report = check(path)
    names = {(c.controller, c.name) for c in report.conditions}
    assert {("asinh", "eq15"), ("asinh", "derivative_sampling"), ("pid", "pid_routh")} <= names
    assert [b.controller for b in report.bounds] == ["asinh"] and report.bounds[0].paper_l2_deg is None
    np.testing.assert_allclose(report.facts.damping, [0.5, 0.5, 0.1])
    assert report.facts.torque_limits.tolist() == [30.0, 40.0, 8.0]


def test_cli_exit_codes_and_the_summary_line(tmp_path: Path) -> None:
    spec = str(CONFIGS / "compare_setpoint.yaml")
    plain = runner.invoke(app, ["check", spec])
    assert plain.exit_code == 0 and "eq15" in plain.output and "6 of 40 conditions fail" in plain.output
    assert runner.invoke(app, ["check", spec, "--strict", "-q"]).exit_code == 1
    missing = runner.invoke(app, ["check", str(tmp_path / "nope.yaml")])
    assert missing.exit_code == 2 and "no such spec file" in missing.output


def test_run_prints_the_failed_conditions_first_unless_quiet(tmp_path: Path) -> None:
    from .conftest import short_spec_file

    spec = short_spec_file(tmp_path, "compare_setpoint.yaml", duration=0.05)
    loud = runner.invoke(app, ["run", str(spec), "-o", str(tmp_path / "a"), "--no-rerun"])
    assert loud.exit_code == 0 and "conditions fail" in loud.output and "robotctl check SPEC" in loud.output
    quiet = runner.invoke(app, ["run", str(spec), "-o", str(tmp_path / "b"), "--no-rerun", "-q"])
    assert quiet.exit_code == 0 and "conditions fail" not in quiet.output


def test_a_tracking_task_gets_the_conditions_of_its_laws_and_no_step_bound() -> None:
    report = check(CONFIGS / "tracking_sine.yaml")
    assert not report.bounds  # the L2 bound is of set-point steps, not of a moving reference
    assert not report.unchecked
    for law in ("pd_plus", "computed_torque"):
        names = {c.name for c in report.conditions if c.controller == law}
        assert names == {"positive_gains", "derivative_sampling", "proportional_sampling"}
    ct = {c.name: c for c in report.conditions if c.controller == "computed_torque" and c.joint == "elbow"}
    assert ct["derivative_sampling"].lhs == pytest.approx(40 * 0.0025)  # Kv dt: per unit inertia
    assert ct["proportional_sampling"].lhs == pytest.approx(400 * 0.0025**2) and ct["proportional_sampling"].holds
