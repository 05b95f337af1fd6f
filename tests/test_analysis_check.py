"""``robotctl check`` (robotctl.analysis.check, .conditions, .prediction): predictions with their numbers."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import robotctl
from robotctl.analysis.check import check
from robotctl.cli import app

from .conftest import CONFIGS, write_arm
from .test_analysis_loop import UNIT_JOINT

runner = CliRunner()
G3_AT_REST = 0.0667  # the paper's g3(0) = 0.0667 cos(0), Nm: the elbow's gravity torque hanging down


def find(report, controller, name, joint=None, *, pose=None):
    found = [c for c in report.conditions if (c.controller, c.name, c.joint) == (controller, name, joint)]
    if pose is not None:
        found = [c for c in found if c.quantity.endswith(f"at {pose}")]
    (c,) = found
    return c


@pytest.fixture(scope="module")
def compare():
    return check(CONFIGS / "compare_setpoint.yaml")


def test_the_predictions_of_compare_setpoint_are_what_its_run_does(compare) -> None:
    outcomes = {label: p.outcome for label, p in compare.predictions.items()}
    assert outcomes == {"pd": "will_not_settle", "asinh": "can_settle", "atanh": "will_not_settle"}
    # the run's verdicts (tests/test_analysis_verdicts.py runs it): not_settled, settled, not_settled
    for label in ("pd", "atanh"):
        assert any("outside the band in the verdict's window" in r for r in compare.predictions[label].reasons)
    for label, p in compare.predictions.items():
        goal = [x for x in p.poses if x.pose.goal]
        assert len(goal) == 1 and goal[0].radius < 1.0, label
        assert find(compare, label, "loop_radius", pose="goal").kind == "prediction"


def test_the_massless_figures_of_table_2_beside_the_papers(compare) -> None:
    figures = {b.controller: b for b in compare.massless}
    for kind, figure, paper in (("pd", 18.84, 10.728), ("asinh", 12.43, 6.735), ("atanh", 21.77, 19.59)):
        assert figures[kind].l2_deg == pytest.approx(figure, rel=5e-3)
        assert figures[kind].paper_l2_deg == paper and figures[kind].paper_below


def test_eq15_is_an_explanation_that_fails_with_its_numbers(compare) -> None:
    c = find(compare, "asinh", "eq15")
    assert not c.holds and c.kind == "explanation"
    assert c.lhs == pytest.approx(0.1 / 4) and c.rhs == pytest.approx(13.2)  # the elbow's 0.1 Nm s/rad, Kv1
    assert "52.8 Nm s/rad" in c.note  # 4 x 13.2
    assert [x.name for x in compare.conditions if x.controller != "asinh" and x.name == "eq15"] == []


def test_the_first_tick_is_information_and_says_how_long_it_clips(compare) -> None:
    e0 = math.pi / 4
    expected = {"pd": 5.093 * e0, "asinh": 5.4352 * math.asinh(e0), "atanh": 3.7289 * math.atanh(e0)}
    for kind, control in expected.items():
        first = find(compare, kind, "first_tick_torque", "elbow")
        assert first.kind == "information" and first.rhs == 4.0
        assert first.lhs == pytest.approx(control + G3_AT_REST, abs=2e-4)
        assert first.holds == (kind == "asinh")  # asinh: 3.920 + 0.067 = 3.987 Nm, just inside
        assert "clips for the first" in first.note  # asinh clips from the second tick on, as the shoulder rises
        budget = find(compare, kind, "control_budget", "elbow")
        assert budget.kind == "information" and budget.lhs == pytest.approx(control, rel=1e-6)
        assert budget.rhs == pytest.approx(4.0 - math.hypot(1.0938, 0.0667), abs=2e-3) and not budget.holds
        holds = find(compare, kind, "holds_goal", "elbow")
        assert holds.kind == "prediction" and holds.holds and holds.lhs == pytest.approx(1.094, abs=1e-3)


def test_dry_friction_gives_each_joint_its_rest_band(compare) -> None:
    for kind, kp in (("pd", 50.0383), ("atanh", 67.5914)):
        rest = find(compare, kind, "rest_band", "shoulder")
        assert rest.kind == "explanation"
        # PD: F_s / Kp; atanh: tanh(F_s / Kp); the shoulder's dry friction is 0.5 Nm
        assert rest.lhs == pytest.approx(math.degrees(0.5 / kp if kind == "pd" else math.tanh(0.5 / kp)), rel=1e-6)
    assert "creep" in find(compare, "pd", "rest_band", "shoulder").note


def test_json_holds_the_same_numbers() -> None:
    result = runner.invoke(app, ["check", str(CONFIGS / "compare_setpoint.yaml"), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert {p["controller"]: p["outcome"] for p in data["predictions"]}["asinh"] == "can_settle"
    figures = {b["controller"]: b["l2_deg"] for b in data["massless_l2"]}
    assert figures["asinh"] == pytest.approx(12.43, rel=5e-3)
    (eq15,) = [c for c in data["conditions"] if c["name"] == "eq15"]
    assert eq15["holds"] is False and eq15["lhs"] == pytest.approx(0.025) and eq15["kind"] == "explanation"
    assert data["failed"] == sum(c["kind"] == "prediction" and not c["holds"] for c in data["conditions"]) == 2


def test_pid_arm5_is_unstable_and_its_joint_3_4_mode_is_named() -> None:
    report = check(CONFIGS / "pid_arm5.yaml")
    p = report.predictions["pid"]
    assert p.outcome == "unstable" and p.radius == pytest.approx(4.776, abs=1e-3)
    q0 = next(x for x in p.poses if x.pose.name == "q0")
    joints = [m.joints for m in q0.growing]
    assert ("joint5",) in joints and ("joint3", "joint4") in joints  # the wrist and the coupled 3-4 mode
    # the continuous-arm explanation: T lambda(M^-1 Kd) with the coupled mass matrix at q0
    b = {c.note.split(";")[0]: c.lhs for c in report.conditions if c.name == "derivative_sampling"}
    assert b["on joint5"] == pytest.approx(4.12 * 0.0025 / 0.00012, rel=1e-3)
    assert b["on joint3+joint4"] == pytest.approx(8.935, abs=2e-3)
    routh = find(report, "pid", "pid_routh", "joint1")
    assert not routh.holds and routh.kind == "explanation" and "needs I < 0.1196" in routh.note
    assert report.facts.inertia_max[0] == pytest.approx(0.25, abs=0.01)


def test_a_unit_inertia_at_a_2_b_1_is_predicted_unstable(tmp_path: Path) -> None:
    """Kp T^2 / m = 2 and Kd T / m = 1 on a unit inertia: inside the true velocity's region (a < 2 b) and outside
    the backward difference's (a < 0.667 at b = 1); the simulated loop grows 1.27x per tick and diverges."""
    T = 0.0025
    (tmp_path / "unit.xml").write_text(UNIT_JOINT.format(step=T / 5))
    spec = {
        "name": "unit_joint",
        "robot": {"model": str(tmp_path / "unit.xml")},
        "sensors": {"encoder_counts": "exact"},
        "task": {"kind": "setpoint", "q0": 0.0, "q_d": 0.1, "duration": 2.0},
        "controllers": [{"kind": "pd", "gains": {"kp": 2 / T**2, "kv": 1 / T}, "label": "a2b1"},
                        {"kind": "pd", "gains": {"kp": 0.5 / T**2, "kv": 1 / T}, "label": "a05b1"}],
    }  # fmt: skip
    path = tmp_path / "unit.yaml"
    path.write_text(yaml.safe_dump(spec))
    report = check(path)
    assert report.predictions["a2b1"].outcome == "unstable"
    assert report.predictions["a2b1"].radius == pytest.approx(1.2696, abs=1e-4)
    assert report.predictions["a05b1"].outcome == "can_settle"
    a = find(report, "a2b1", "proportional_sampling")
    assert a.lhs == pytest.approx(2.0, rel=1e-6) and a.rhs == pytest.approx(2 / 3, rel=1e-6) and not a.holds
    r = robotctl.run(path, write=False)
    verdicts = dict(zip(r.metrics["controller"], r.metrics["verdict"], strict=True))
    assert verdicts["a05b1"] == "settled"
    assert verdicts["a2b1"] in ("saturated", "chattering", "diverged")  # driven to its limits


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
    assert {("asinh", "eq15"), ("asinh", "derivative_sampling"), ("pid", "pid_routh"), ("pid", "loop_radius")} <= names
    assert set(report.predictions) == {"asinh", "pid"}
    assert [b.controller for b in report.massless] == ["asinh"] and report.massless[0].paper_l2_deg is None
    np.testing.assert_allclose(report.facts.damping, [0.5, 0.5, 0.1])
    assert report.facts.torque_limits.tolist() == [30.0, 40.0, 8.0]


def test_cli_exit_codes_and_the_summary_line(tmp_path: Path) -> None:
    spec = str(CONFIGS / "compare_setpoint.yaml")
    plain = runner.invoke(app, ["check", spec])
    assert plain.exit_code == 0 and "eq15" in plain.output
    assert "asinh can settle" in plain.output and "pd will not settle" in plain.output
    assert runner.invoke(app, ["check", spec, "--strict", "-q"]).exit_code == 1
    assert runner.invoke(app, ["check", str(CONFIGS / "asinh.yaml"), "--strict", "-q"]).exit_code == 0
    missing = runner.invoke(app, ["check", str(tmp_path / "nope.yaml")])
    assert missing.exit_code == 2 and "no such spec file" in missing.output


def test_run_prints_the_predictions_first_unless_quiet(tmp_path: Path) -> None:
    from .conftest import short_spec_file

    spec = short_spec_file(tmp_path, "compare_setpoint.yaml", duration=0.05)
    loud = runner.invoke(app, ["run", str(spec), "-o", str(tmp_path / "a"), "--no-rerun"])
    assert loud.exit_code == 0 and "check: pd" in loud.output and "robotctl check SPEC" in loud.output
    quiet = runner.invoke(app, ["run", str(spec), "-o", str(tmp_path / "b"), "--no-rerun", "-q"])
    assert quiet.exit_code == 0 and "check:" not in quiet.output


def test_a_tracking_task_gets_the_loop_along_its_reference_and_no_massless_figure() -> None:
    report = check(CONFIGS / "tracking_sine.yaml")
    assert not report.massless  # the figure is of set-point steps, not of a moving reference
    assert {p.outcome for p in report.predictions.values()} == {"stable"}
    for label in report.predictions:
        loops = [c for c in report.conditions if c.controller == label and c.name == "loop_radius"]
        assert len(loops) == 7 and all(c.kind == "prediction" for c in loops)  # q0 and six times along it
    ct = {c.name: c for c in report.conditions if c.controller == "computed_torque"}
    assert ct["derivative_sampling"].lhs == pytest.approx(40 * 0.0025, rel=1e-3)  # M^-1 (M Kv): per unit inertia
    assert ct["proportional_sampling"].lhs == pytest.approx(400 * 0.0025**2, rel=2e-2)  # (the bias forces' gradient)
