"""Spec validation: bad input is rejected before anything runs, with the field and the file named."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from robotctl.build import build
from robotctl.errors import SpecError
from robotctl.spec import load_spec, parse_number

from .conftest import CONFIGS


def write_variant(tmp_path: Path, edit, config: str = "compare_setpoint.yaml") -> Path:
    data = yaml.safe_load((CONFIGS / config).read_text())
    edit(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def check(path: Path) -> None:
    build(load_spec(path))


BAD = {
    "unknown key": (lambda d: d["sim"].update(dt=0.001), "sim.dt: unknown key; known: physics_dt, control_dt"),
    "unknown top-level key": (lambda d: d.update(gains=1), "gains: unknown key"),
    "wrong type": (lambda d: d["sim"].update(control_dt="fast"), "sim.control_dt"),
    "non-integer ratio": (lambda d: d["sim"].update(control_dt=0.0012), "integer multiple of physics_dt"),
    "negative gain": (lambda d: d["controllers"][0]["gains"].update(kp=[1, -2, 3]), "controllers[0].gains"),
    "wrong vector length": (
        lambda d: d["controllers"][1]["gains"].update(kv=[1, 2]),
        "controllers[1].gains.kv: expected 3 values",
    ),
    "unknown controller": (
        lambda d: d["controllers"][0].update(kind="lqr"),
        "known: asinh, atanh, computed_torque, osc, pd, pd_plus, pid",
    ),
    "missing gain": (lambda d: d["controllers"][0]["gains"].pop("kv"), "missing kv"),
    "unknown robot": (lambda d: d["robot"].update(model="ur5"), "robot.model: unknown robot 'ur5'"),
    "unknown task kind": (
        lambda d: d["task"].update(kind="spiral"),
        "task.kind: unknown kind 'spiral'; known: cartesian, ik_waypoints, random_setpoints, setpoint, trajectory",
    ),
    "duration off the tick grid": (
        lambda d: d["task"].update(duration=0.0113),
        "task.duration: 0.0113 s is not a whole",
    ),
    "negative error time": (lambda d: d["metrics"].update(error_times=[-0.5]), "metrics.error_times[0]"),
    "negative seed": (lambda d: d.update(seed=-1), "seed: expected a number >= 0, got -1"),
    "infinite duration": (lambda d: d["task"].update(duration=float("inf")), "task.duration: expected a finite number"),
    "name with a path": (lambda d: d.update(name="../escape"), "name: expected letters, digits and _ . + -"),
    "missing key": (lambda d: d.pop("robot"), "robot: required key is missing"),
    "duplicate labels": (lambda d: d["controllers"][1].update(kind="pd"), "labels must be unique"),
    "bad pi expression": (lambda d: d["task"].update(q_d="pi/0"), "task.q_d"),
    "q0 length": (lambda d: d["task"].update(q0=[0, 0, 0, 0]), "task.q0: expected 3 values"),
    "unknown keyframe": (
        lambda d: d["task"].update(q0="rest"),
        "task.q0: unknown keyframe of robot 'reyes_3dof' 'rest'; known: home",
    ),
    "set-point twice": (lambda d: d["task"].update(q_d_offset=[0.1]), "task: give exactly one of q_d"),
    "offset length": (
        lambda d: (d["task"].pop("q_d"), d["task"].update(q_d_offset=[0.1, 0.2])),
        "task.q_d_offset: expected 3 values",
    ),
    "torque limits length": (
        lambda d: d["robot"].update(torque_limits=[1, 2]),
        "robot.torque_limits: expected 3 values (one per joint of reyes_3dof: base, shoulder, elbow) or one for all",
    ),
    "negative torque limit": (lambda d: d["robot"].update(torque_limits=[-1]), "robot.torque_limits: torque limits"),
    "unknown site": (
        lambda d: d["robot"].update(end_effector="tool"),
        "robot.end_effector: robot 'reyes_3dof' has no site named 'tool'; its sites: end_effector",
    ),
    "unknown actuators mode": (lambda d: d["robot"].update(actuators="servo"), "robot.actuators: expected 'as_is'"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_specs_name_the_field_and_the_file(tmp_path: Path, case: str) -> None:
    edit, expected = BAD[case]
    path = write_variant(tmp_path, edit)
    with pytest.raises(SpecError) as info:
        check(path)
    message = str(info.value)
    assert expected in message
    assert message.startswith(str(path))
    assert "\n" not in message


def test_invalid_yaml_gives_the_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\nrobot: [unclosed\n")
    with pytest.raises(SpecError, match="not valid YAML at line"):
        load_spec(path)


def test_a_file_that_is_not_text(tmp_path: Path) -> None:
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"name: \xff\xfe\x00")
    with pytest.raises(SpecError, match="cannot read the spec file: UnicodeDecodeError"):
        load_spec(path)


def test_missing_file() -> None:
    with pytest.raises(SpecError, match="no such spec file"):
        load_spec("does/not/exist.yaml")


def test_pi_arithmetic_and_broadcast() -> None:
    assert parse_number("pi/4") == pytest.approx(0.7853981633974483)
    assert parse_number("-0.5*pi") == pytest.approx(-1.5707963267948966)
    with pytest.raises(ValueError):
        parse_number("__import__('os')")
    exp = build(load_spec(CONFIGS / "asinh.yaml"))
    assert exp.schedule.segments[0].q_d.tolist() == [0.7853981633974483] * 3


def test_resolved_spec_has_defaults_filled_in() -> None:
    spec = load_spec(CONFIGS / "asinh.yaml")
    data = yaml.safe_load(spec.to_yaml())
    assert data["sensors"]["encoder_counts"] == "robot"
    assert data["sim"] == {"physics_dt": 0.0005, "control_dt": 0.0025, "delay_ticks": 0}
    assert data["task"]["q_d"] == [0.7853981633974483]


def test_outside_joint_limits_is_rejected(tmp_path: Path) -> None:
    data = yaml.safe_load((CONFIGS / "pid_arm5.yaml").read_text())
    data["task"]["q_d"][1] = 3.0
    path = tmp_path / "limits.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(SpecError, match="joint joint2 = 3.0000 rad is outside its limits"):
        check(path)


@pytest.mark.parametrize("config", sorted(p.name for p in CONFIGS.glob("*.yaml")))
def test_every_shipped_experiment_spec_is_valid(config: str) -> None:
    data = yaml.safe_load((CONFIGS / config).read_text())
    if not (isinstance(data, dict) and "task" in data):
        pytest.skip("not an experiment spec (a data file such as a target list)")
    build(load_spec(CONFIGS / config))


def test_every_problem_is_listed_one_per_line(tmp_path: Path) -> None:
    def edit(d: dict) -> None:
        d["seed"] = -1
        d["sim"]["physics_dt"] = "fast"
        d["controllers"][0]["colour"] = "red"
        d["outputs"] = {"rerun": "maybe"}

    path = write_variant(tmp_path, edit)
    with pytest.raises(SpecError) as info:
        load_spec(path)
    lines = str(info.value).splitlines()
    assert lines[0] == f"{path}: 4 problems"
    assert lines[1:] == [
        "  seed: expected a number >= 0, got -1",
        "  sim.physics_dt: 'fast' is not a number (allowed: numbers, pi, + - * / and parentheses)",
        "  controllers[0].colour: unknown key; known: kind, label, gains, gravity_compensation",
        "  outputs.rerun: expected true or false, got 'maybe'",
    ]


def test_more_than_ten_problems_are_counted_not_listed(tmp_path: Path) -> None:
    path = write_variant(tmp_path, lambda d: d.update({f"extra{i}": i for i in range(13)}))
    with pytest.raises(SpecError) as info:
        load_spec(path)
    lines = str(info.value).splitlines()
    assert lines[0] == f"{path}: 13 problems"
    assert len(lines) == 1 + 10 + 1
    assert lines[-1] == "  and 3 more"


def write_spec(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return path


def problem_lines(path: Path) -> list[str]:
    """The lines of the one error ``robotctl run`` / ``check`` / ``tune`` / ``sweep`` would print for ``path``."""
    from robotctl.build import load

    with pytest.raises(SpecError) as info:
        build(load(path))
    return str(info.value).splitlines()


def test_schema_and_model_problems_come_in_one_pass(tmp_path: Path) -> None:
    """A wrong q_d length (the model's), a negative kv and a typo (the schema's): all three at once."""
    path = write_spec(
        tmp_path,
        "name: x\nrobot: reyes_3dof\ntask: {kind: setpoint, q_d: [0.5, 0.5], duration: 1}\ncontrollers:\n"
        "  - kind: pd\n    gains: {kp: [40, 50, 5], kv: [-1, 31, 2.8]}\n    gravity_compensaton: true\n",
    )
    assert problem_lines(path) == [
        f"{path}: 3 problems",
        "  task.q_d: expected 3 values (one per joint of reyes_3dof: base, shoulder, elbow) or one for all, got 2",
        "  controllers[0].gains: gain kv must be finite and non-negative, got [-1.0, 31.0, 2.8]",
        "  controllers[0].gravity_compensaton: unknown key; did you mean gravity_compensation? "
        "(known: kind, label, gains, gravity_compensation)",
    ]


def test_timing_gain_length_and_missing_gain_come_in_one_pass(tmp_path: Path) -> None:
    """A bad control_dt (the schema's), a 2-value kp and a PID without kd (the model's and the law's)."""
    path = write_spec(
        tmp_path,
        "name: x\nrobot: reyes_3dof\nsim: {control_dt: 0.0013}\ntask: {kind: setpoint, q_d: 0.5, duration: 1}\n"
        "controllers:\n  - kind: pid\n    gains: {kp: [40, 50], ki: [1, 1, 1]}\n",
    )
    assert problem_lines(path) == [
        f"{path}: 3 problems",
        "  sim: control_dt (0.0013 s) must be an integer multiple of physics_dt (0.0005 s); the ratio is 2.6",
        "  controllers[0].gains.kp: expected 3 values (one per joint of reyes_3dof: base, shoulder, elbow) or one "
        "for all, got 2",
        "  controllers[0].gains: PID needs gains kp, ki, kd; missing kd",
    ]


def test_every_check_against_the_model_reports_at_once(tmp_path: Path) -> None:
    """A valid schema with a problem in each section the model checks: lengths, keyframes, sites, gains."""
    path = write_spec(
        tmp_path,
        "name: x\nrobot: {model: reyes_3dof, damping: [1, 1], payload: {mass: 0.1, site: tool}}\n"
        "sensors: {noise_std: [0, 0]}\ntask: {kind: setpoint, q0: rest, q_d: [0.5, 0.5, 9], duration: 1}\n"
        "controllers:\n  - kind: pd\n    gains: {kp: [1, 2], kv: 1}\n  - kind: asinh\n    gains: {kp: 1}\n",
    )
    fields = [line.split(":")[0].strip() for line in problem_lines(path)]
    assert fields == [
        f"{path}",
        "robot.damping",
        "robot.payload.site",
        "sensors.noise_std",
        "task.q0",
        "controllers[0].gains.kp",
        "controllers[1].gains",
    ]


def test_an_unknown_key_names_the_nearest_known_one(tmp_path: Path) -> None:
    path = write_variant(tmp_path, lambda d: d["task"].update(duraton=1))
    with pytest.raises(SpecError, match=r"task.duraton: unknown key; did you mean duration\? \(known: kind, q0"):
        load_spec(path)


def test_a_bad_schema_with_an_ik_task_is_answered_without_solving(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The model's checks of a spec already known to be bad do not solve its IK targets (seconds of work)."""
    import robotctl.ik

    def solve(*args: object, **kwargs: object) -> None:
        raise AssertionError("the targets of a bad spec were solved")

    monkeypatch.setattr(robotctl.ik, "waypoint_schedule", solve)
    data = yaml.safe_load((CONFIGS / "ik_targets.yaml").read_text())
    data["task"]["q0"] = [0, 0]
    data["controllers"][0]["colour"] = "red"
    path = tmp_path / "ik.yaml"
    path.write_text(yaml.safe_dump(data))
    lines = problem_lines(path)
    assert [line.split(":")[0].strip() for line in lines[1:]] == ["task.q0", "controllers[0].colour"]


def test_a_bare_robot_name_is_short_for_its_model(tmp_path: Path) -> None:
    path = write_variant(tmp_path, lambda d: d.update(robot="reyes_3dof"))
    assert load_spec(path).robot.model == "reyes_3dof"


def test_a_robot_that_is_neither_name_nor_mapping_says_what_is_expected(tmp_path: Path) -> None:
    path = write_variant(tmp_path, lambda d: d.update(robot=["reyes_3dof"]))
    with pytest.raises(SpecError, match=r"robot: expected a mapping such as \{model: reyes_3dof\}, got a list of 1$"):
        load_spec(path)


WAYPOINTS = {"times": [0, 1, 2], "q": [[0, 0.5, 0.5], [0.3, 0.8, 0.2], [0, 0.5, 0.5]]}

BAD_TRAJECTORY = {
    "both references": (lambda t: t.update(waypoints=WAYPOINTS), "task: give exactly one of sine, waypoints"),
    "sine without duration": (lambda t: t.pop("duration"), "task: duration: required with sine"),
    "negative frequency": (lambda t: t["sine"].update(frequency=-1), "task.sine.frequency[0]: expected a number >= 0"),
    "amplitude length": (lambda t: t["sine"].update(amplitude=[1, 2]), "task.sine.amplitude: expected 3 values"),
    "times not rising": (
        lambda t: (t.pop("sine"), t.pop("duration"), t.update(waypoints={**WAYPOINTS, "times": [0, 2, 1]})),
        "task.waypoints: times: expected strictly rising times, got [0.0, 2.0, 1.0]",
    ),
    "times off the tick grid": (
        lambda t: (t.pop("sine"), t.pop("duration"), t.update(waypoints={**WAYPOINTS, "times": [0, 1.001, 2]})),
        "task.waypoints.times: 1.001 s is not a whole number of control periods",
    ),
    "a waypoint per time": (
        lambda t: (t.pop("sine"), t.pop("duration"), t.update(waypoints={**WAYPOINTS, "times": [0, 1]})),
        "task.waypoints: q: expected one waypoint per time (2), got 3",
    ),
    "waypoint length": (
        lambda t: (t.pop("sine"), t.pop("duration"), t.update(waypoints={**WAYPOINTS, "q": [[0, 0], [1], [2]]})),
        "task.waypoints.q[0]: expected 3 values",
    ),
}


@pytest.mark.parametrize("case", BAD_TRAJECTORY)
def test_bad_trajectory_tasks_name_the_field(tmp_path: Path, case: str) -> None:
    edit, expected = BAD_TRAJECTORY[case]
    path = write_variant(tmp_path, lambda d: edit(d["task"]), config="tracking_sine.yaml")
    with pytest.raises(SpecError) as info:
        check(path)
    message = str(info.value)
    assert expected in message and message.startswith(str(path)) and "\n" not in message


def test_waypoints_start_the_arm_on_the_reference(tmp_path: Path) -> None:
    path = write_variant(
        tmp_path, lambda d: (d["task"].pop("sine"), d["task"].pop("duration"), d["task"].update(waypoints=WAYPOINTS)),
        config="tracking_sine.yaml",
    )  # fmt: skip
    exp = build(load_spec(path))
    assert exp.schedule.q0.tolist() == [0, 0.5, 0.5] and exp.schedule.duration == 2.0
    assert len(exp.schedule.segments) == 2


def test_robotctl_list_describes_every_task_kind() -> None:
    from robotctl.cli.listing import TASKS
    from robotctl.spec import TASK_KINDS

    assert list(TASKS) == list(TASK_KINDS)


TWO_LINK = """<mujoco model="two_link">{compiler}
  <worldbody>
    <body name="l1" pos="0 0 0.5">
      <joint name="j1" type="hinge" axis="0 1 0" range="-3.14 3.14" limited="true"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
      <body name="l2" pos="0.3 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" range="-2.5 2.5" limited="true"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="0.5"/>
        <site name="end_effector" pos="0.3 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="j1" ctrlrange="-20 20"/><motor joint="j2" ctrlrange="-10 10"/></actuator>
</mujoco>
"""


@pytest.mark.parametrize(("compiler", "hint"), [("", True), ('\n  <compiler angle="radian"/>', False)])
def test_limits_that_look_like_radians_read_as_degrees_get_the_compiler_hint(
    tmp_path: Path, compiler: str, hint: bool
) -> None:
    """MuJoCo reads angles in degrees unless told: range="-3.14 3.14" is then +-3.14 degrees (+-0.0548 rad)."""
    (tmp_path / "arm.xml").write_text(TWO_LINK.format(compiler=compiler))
    q_d = "[0.5, 0.3]" if not compiler else "[3.5, 0.3]"
    path = write_spec(
        tmp_path,
        f"name: x\nrobot: arm.xml\ntask: {{kind: setpoint, q_d: {q_d}, duration: 1}}\n"
        "controllers:\n  - kind: pd\n    gains: {kp: 50, kv: 5}\n",
    )
    (line,) = problem_lines(path)
    assert "task.q_d: joint j1" in line and "is outside its limits" in line
    assert ('add <compiler angle="radian"/>' in line) is hint


def test_a_tune_box_of_the_wrong_length_is_reported_with_the_other_problems(tmp_path: Path) -> None:
    path = write_spec(
        tmp_path,
        "name: x\nrobot: reyes_3dof\ntask: {kind: setpoint, q_d: [0.5, 0.5], duration: 1}\ncontrollers:\n"
        "  - kind: pd\n    gains: {kp: 1, kv: 1}\ntune: {bounds: {kp: [[0, 0], [1, 1, 1]]}}\n",
    )
    fields = [line.split(":")[0].strip() for line in problem_lines(path)[1:]]
    assert fields == ["task.q_d", "tune.bounds.kp[0]"]
