"""The ``ik_waypoints`` task: Cartesian targets -> IK set-points -> tracked and held; its metrics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from robotctl.build import build
from robotctl.errors import SpecError
from robotctl.ik import IkSolver
from robotctl.runner import run
from robotctl.spec import load_spec, spec_from_dict
from robotctl.tasks import minimum_jerk, setpoint, waypoints

from .conftest import CONFIGS

CARTESIAN_TOL = 2e-3
"""m: the end-effector is within this of every reachable target at the end of a 1 s hold."""


def _ik_spec(**task: object) -> dict:
    data = yaml.safe_load((CONFIGS / "ik_targets.yaml").read_text())
    data["task"].update(task)
    data["outputs"] = {"timeseries": False, "rerun": False, "figures": False, "report": False}
    return data


def test_the_config_solves_all_nine_table5_targets() -> None:
    exp = build(load_spec(CONFIGS / "ik_targets.yaml"))
    sched = exp.schedule
    assert [s.info["target"] for s in sched.segments] == list("ABCDEFGHI")
    assert not sched.warnings and not sched.skipped
    solver = IkSolver(exp.robot)
    for seg in sched.segments:
        assert seg.info["ik_residual_m"] <= 1e-9
        assert seg.q_d[4] == 1.57  # joint 5 held (eq. 25)
        assert np.linalg.norm(solver.position(seg.q_d[:4]) - seg.target) <= 1e-9
        assert seg.duration == pytest.approx(3.0)
    assert sched.duration == pytest.approx(27.0)


def test_ik_waypoints_are_seeded_from_the_spec() -> None:
    a = build(spec_from_dict(_ik_spec(targets={"A": [0.11, 0.25, 0.14]}), source=CONFIGS / "ik_targets.yaml"))
    b = build(spec_from_dict(_ik_spec(targets={"A": [0.11, 0.25, 0.14]}), source=CONFIGS / "ik_targets.yaml"))
    np.testing.assert_array_equal(a.schedule.q_d_matrix(), b.schedule.q_d_matrix())


def test_shortened_run_reaches_every_reachable_target_and_skips_the_rest(tmp_path: Path) -> None:
    # Three targets (one 2 m away), 0.5 s minimum-jerk transitions, 1 s holds. Table 6's PID gains do
    # not hold this arm (joint 1's PI loop is unstable), so the test tracks with PD + gravity compensation.
    data = _ik_spec(
        targets={"A": [0.11, 0.25, 0.14], "far": [2.0, 0.0, 0.3], "G": [0.15, 0.10, 0.30]},
        hold=1.0,
        transition=0.5,
    )
    data["task"]["ik"] = {"method": "gso", "refine": True}
    data["controllers"] = [
        {"kind": "pd", "gains": {"kp": [150, 200, 80, 30, 5], "kv": [8, 10, 4, 1.5, 0.3]}, "gravity_compensation": True}
    ]
    result = run(spec_from_dict(data, source=CONFIGS / "ik_targets.yaml"), write=False)
    assert result.ok
    assert result.experiment.schedule.skipped == ("far",)
    assert "target far skipped, unreachable" in result.summary["warnings"][0]
    assert "task" in result.summary["messages"]
    m = result.metrics
    segs = m[m["segment"] != "mean"]
    assert list(segs["target"]) == ["A", "G"]
    assert (segs["ik_residual_m"] < 1e-12).all()
    assert (segs["cartesian_error_m"] < CARTESIAN_TOL).all(), segs["cartesian_error_m"].tolist()
    mean = m[m["segment"] == "mean"].iloc[0]
    assert mean["max_cartesian_error_m"] == pytest.approx(segs["cartesian_error_m"].max())
    joints = result.experiment.robot.joint_names
    for j in joints:  # Table 7's measure, per joint
        assert (segs[f"mean_abs_error_rad.{j}"] >= 0).all()
    assert (m["skipped_targets"] == "far").all()
    # the reference moved smoothly: no jump larger than the minimum-jerk profile allows
    traj = result.trajectories["pd"]
    assert np.abs(np.diff(traj.q_ref, axis=0)).max() < 0.05


def test_no_reachable_target_is_a_spec_error() -> None:
    data = _ik_spec(targets=[[2.0, 0.0, 0.3]])
    with pytest.raises(SpecError, match="no target can be reached"):
        build(spec_from_dict(data, source=CONFIGS / "ik_targets.yaml"))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"ik": {"method": "bfgs"}}, "task.ik.method"),
        ({"ik": {"iterations": 3}}, "task.ik.iterations: unknown key"),
        ({"hold": 0}, "task.hold"),
        ({"transition": -1}, "task.transition"),
        ({"targets": {"A": [0.1, 0.2]}}, "task.targets.A"),
        ({"ik": {"fix": {"wrist": 1.0}}}, "task.ik.fix: unknown joint 'wrist'"),
        ({"ik": {"options": {"generations": 5}}}, "not an option of gso"),
    ],
)
def test_bad_ik_task_is_a_spec_error(change: dict, message: str) -> None:
    with pytest.raises(SpecError, match=message.replace("(", r"\(")):
        build(spec_from_dict(_ik_spec(**change), source=CONFIGS / "ik_targets.yaml"))


def test_minimum_jerk_transitions_and_constant_segments() -> None:
    q0 = np.zeros(2)
    points = np.array([[1.0, -1.0], [2.0, 0.0]])
    s = waypoints(q0, points, hold=1.0, transition=0.5)
    ref = s.reference(0.01)  # samples at 0, 0.01, ..., 3.0
    t = np.arange(ref.shape[0]) * 0.01
    first = t < 0.5 - 1e-9
    np.testing.assert_allclose(ref[first], np.outer(minimum_jerk(t[first] / 0.5), points[0]), atol=1e-15)
    np.testing.assert_array_equal(ref[(t >= 0.5 - 1e-9) & (t < 1.5 - 1e-9)], np.tile(points[0], (100, 1)))
    second = (t >= 1.5 - 1e-9) & (t < 2.0 - 1e-9)
    blend = minimum_jerk((t[second] - 1.5) / 0.5)
    np.testing.assert_allclose(ref[second], points[0] + np.outer(blend, points[1] - points[0]), atol=1e-15)
    np.testing.assert_array_equal(ref[-1], points[1])
    assert minimum_jerk(np.array([0.0]))[0] == 0.0 and minimum_jerk(np.array([1.0]))[0] == 1.0
    h = 1e-6  # zero velocity at both ends
    assert minimum_jerk(np.array([h]))[0] < 1e-16 and 1 - minimum_jerk(np.array([1 - h]))[0] < 1e-16
    # without a transition a segment is the constant set-point it always was
    np.testing.assert_array_equal(setpoint(q0, points[0], 1.0).reference(0.01), np.tile(points[0], (101, 1)))


def test_the_recording_of_an_ik_run_shows_the_targets_as_points(tmp_path: Path) -> None:
    from rerun.chunk import RrdReader

    data = _ik_spec(targets={"A": [0.11, 0.25, 0.14], "G": [0.15, 0.10, 0.30]}, hold=0.1)
    data["outputs"]["rerun"] = True
    result = run(spec_from_dict(data, source=CONFIGS / "ik_targets.yaml"), out=tmp_path / "run")
    store = RrdReader(result.run_dir / "run.rrd").stream().collect()
    table = store.reader(index=None, contents="/targets").to_arrow_table()
    positions = table.column("/targets:Points3D:positions").combine_chunks().flatten().flatten().to_numpy()
    np.testing.assert_allclose(positions.reshape(-1, 3), [[0.11, 0.25, 0.14], [0.15, 0.10, 0.30]], atol=1e-6)
    assert table.column("/targets:Points3D:labels").to_pylist()[0] == ["A", "G"]


def test_a_transition_is_tracked_with_its_rates_and_its_cartesian_path_error() -> None:
    spec = spec_from_dict(
        _ik_spec(targets={"A": [0.11, 0.25, 0.14], "G": [0.15, 0.10, 0.30]}, hold=0.5, transition=0.5),
        source=CONFIGS / "ik_targets.yaml",
    )
    result = run(spec, write=False)
    exp = result.experiment
    velocity, _ = exp.schedule.reference_rates(exp.control_dt)
    assert np.abs(velocity).max() > 0  # the controllers were handed the transition's velocity
    rows = result.metrics[result.metrics["segment"] != "mean"]
    assert (rows["max_path_error_m"] >= rows["rms_path_error_m"]).all() and (rows["rms_path_error_m"] > 0).all()
    mean = result.metrics[result.metrics["segment"] == "mean"].set_index("controller")
    # the PD with gravity compensation follows the moving reference better than Table 6's PID, whose joint 1 is unstable
    assert mean.loc["pd_gravity", "rms_path_error_m"] < mean.loc["pid_gso", "rms_path_error_m"]
    assert mean.loc["pd_gravity", "tracking_l2_deg"] < mean.loc["pid_gso", "tracking_l2_deg"]


def test_a_target_reached_only_in_collision_is_skipped_and_each_solution_is_near_the_last() -> None:
    targets = {"A": [0.11, 0.25, 0.14], "inside": [0.0, 0.0, 0.05], "C": [0.12, 0.14, 0.12]}
    exp = build(spec_from_dict(_ik_spec(targets=targets), source=CONFIGS / "ik_targets.yaml"))
    sched = exp.schedule
    assert sched.skipped == ("inside",)
    assert "target inside skipped, in collision: every pose found that reaches the target collides" in sched.warnings[0]
    a, c = (seg.q_d for seg in sched.segments)
    solver = IkSolver(exp.robot)
    plain = solver.solve(targets["C"], method="gso").q  # no preference: the method's own answer
    assert np.linalg.norm(c - a) <= np.linalg.norm(plain - a)  # C's answer is the one nearer A's
