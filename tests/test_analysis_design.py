"""Gains designed from the model (``gains: auto``): each law's gains give the poles it promises, the design's
stability test is the check's spectral radius, designed gains run, are written and reported, a law without a
design is refused, and a tuning starts from them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.analysis.check import check_experiment
from robotctl.analysis.design import build_designed, designed_spec, sampled_loop
from robotctl.build import build
from robotctl.cli import app
from robotctl.control import CONTROLLERS, DesignTarget
from robotctl.errors import SpecError
from robotctl.spec import spec_from_dict

from .conftest import ROOT, arm_spec

runner = CliRunner()

TARGET = DesignTarget(
    omega=np.array([3.0, 20.0, 70.0]), damping_ratio=0.7, inertia=np.array([2.0, 0.3, 0.01]),
    budget=np.array([50.0, 20.0, 2.0]), control_dt=0.0025,
)  # fmt: skip


def closed_loop_poles(kind: str, gains: dict[str, np.ndarray], j: int) -> np.ndarray:
    """The poles of joint j's loop linearised at rest on the goal, of inertia TARGET.inertia[j] (1 per unit inertia)."""
    m = 1.0 if kind == "computed_torque" else TARGET.inertia[j]
    if kind == "pid":
        return np.roots([m, gains["kd"][j], gains["kp"][j], gains["ki"][j]])
    return np.roots([m, gains["kv"][j], gains["kp"][j]])


JOINT_SPACE_LAWS = ("asinh", "atanh", "computed_torque", "pd", "pd_plus", "pid")
"""The built-in laws gains: auto designs (osc's gains are task-space ones: it says no, as a user's law may)."""


def test_the_joint_space_laws_are_designable_and_osc_is_not() -> None:
    assert sorted(k for k in CONTROLLERS.names() if CONTROLLERS.get(k).designable()) == list(JOINT_SPACE_LAWS)


@pytest.mark.parametrize("kind", JOINT_SPACE_LAWS)
def test_every_built_in_law_designs_the_poles_it_promises(kind: str) -> None:
    gains = CONTROLLERS.get(kind).design_gains(TARGET)
    assert set(gains) == set(CONTROLLERS.get(kind).gain_names)
    for j, w in enumerate(TARGET.omega):
        poles = closed_loop_poles(kind, gains, j)
        pair = poles[np.argsort(-np.abs(poles.imag))[:2]]  # the oscillating pair
        np.testing.assert_allclose(np.abs(pair), w, rtol=1e-9)  # natural frequency omega ...
        np.testing.assert_allclose(-pair.real / np.abs(pair), TARGET.damping_ratio, rtol=1e-9)  # ... and zeta
        if kind == "pid":
            assert np.min(np.abs(poles.imag)) < 1e-9 and np.real(poles).max() < 0  # and a real pole at -omega


ONE_JOINT = """
<mujoco>
  <option timestep="0.0005" gravity="0 0 0"/>
  <worldbody>
    <body name="disc"><joint name="j" axis="0 0 1" damping="0"/>
      <geom type="cylinder" size="0.2 0.02" mass="5"/><site name="end_effector" pos="0.2 0 0"/>
    </body>
  </worldbody>
  <actuator><motor joint="j" ctrlrange="-1000 1000"/></actuator>
</mujoco>
"""


def one_joint_spec(tmp_path: Path, gains: dict) -> dict:
    (tmp_path / "disc.xml").write_text(ONE_JOINT)
    return {"name": "disc", "robot": str(tmp_path / "disc.xml"), "sensors": {"encoder_counts": "exact"},
            "task": {"kind": "setpoint", "q_d": [0.1], "duration": 0.5},
            "controllers": [{"kind": "pd", "gains": gains}],
            "outputs": {"rerun": False, "figures": False, "report": False}}  # fmt: skip


@pytest.mark.parametrize(("a", "b", "stable"), [(0.3, 1.0, True), (1.5, 1.0, False), (0.01, 1.9, True)])
def test_the_design_reads_the_checks_spectral_radius_on_one_joint(tmp_path: Path, a: float, b: float,
                                                                   stable: bool) -> None:  # fmt: skip
    """A disc on a vertical axis, a = Kp T^2 / I and b = Kv T / I: the design's measure is the check's radius
    (at b = 1 the largest stable a is near 2/3, that of zero-order hold with the backward-difference velocity)."""
    exp = build(spec_from_dict(one_joint_spec(tmp_path, {"kp": 1.0, "kv": 1.0})))
    inertia, dt = float(exp.robot.model.body_inertia[1, 2]), exp.control_dt  # about the joint's axis
    exp = build(spec_from_dict(one_joint_spec(tmp_path, {"kp": a * inertia / dt**2, "kv": b * inertia / dt})))
    radius = sampled_loop(exp)(exp.controllers["pd"])
    assert radius == check_experiment(exp).predictions["pd"].radius
    assert (radius < 1.0) == stable


def test_the_design_reads_the_checks_spectral_radius_on_a_coupled_arm() -> None:
    """The 7-DOF arm with designed gains: the design's radius of them is the check's over the same poses, and
    the check predicts the designed loop stable with every gain doubled."""
    exp = build_designed(spec_from_dict(arm_spec("redundant_arm_7dof", duration=1.0)))
    radius = sampled_loop(exp)(exp.controllers["pd"])
    assert radius == check_experiment(exp).predictions["pd"].radius < 1.0
    assert exp.designs["pd"]["stability_with_margin"] < 1.0


def test_designed_gains_are_printed_written_into_spec_yaml_and_kept_in_summary(tmp_path: Path) -> None:
    path = tmp_path / "auto.yaml"
    path.write_text(yaml.safe_dump(arm_spec("servo_arm_6dof", duration=1.0)))
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "designed gains of pd: kp " in result.output
    written = yaml.safe_load((out / "spec.yaml").read_text())["controllers"][0]["gains"]
    summary = json.loads((out / "summary.json").read_text())
    assert written == summary["designed_gains"]["pd"]["gains"] and set(written) == {"kp", "kv"}
    again = runner.invoke(app, ["run", str(out / "spec.yaml"), "--out", str(tmp_path / "again")])
    assert again.exit_code == 0, again.output  # the written spec runs the same gains, not a new design
    assert (tmp_path / "again" / "metrics.csv").read_text() == (out / "metrics.csv").read_text()
    assert "designed gains" not in again.output


def test_check_design_prints_the_design_and_runs_nothing(tmp_path: Path) -> None:
    path = tmp_path / "auto.yaml"
    path.write_text(yaml.safe_dump(arm_spec("redundant_arm_7dof", "asinh", {"auto": {"damping_ratio": 0.9}})))
    table = runner.invoke(app, ["check", "--design", str(path)])
    assert table.exit_code == 0, table.output
    assert "gains designed from the model" in table.output and "rest deg" in table.output
    designs = json.loads(runner.invoke(app, ["check", "--design", str(path), "--json"]).output)
    assert [d["controller"] for d in designs] == ["asinh"] and len(designs[0]["joints"]) == 7
    assert designs[0]["stability_with_margin"] < 1.0


def test_a_given_bandwidth_is_every_joints(tmp_path: Path) -> None:
    spec = spec_from_dict(arm_spec("gripper_arm_6dof", "pd", {"auto": {"bandwidth_hz": 2.0, "damping_ratio": 1.0}}))
    designed, designs = designed_spec(spec)
    d = designs["pd"]
    m = np.array([j.inertia for j in d.joints])
    w = 2 * math.pi * 2.0
    np.testing.assert_allclose(designed.controllers[0].gains["kp"], m * w**2, rtol=1e-12)
    np.testing.assert_allclose(designed.controllers[0].gains["kv"], 2 * m * w, rtol=1e-12)
    assert {j.limited_by for j in d.joints} == {"bandwidth_hz"}


def plain_law(folder: Path) -> Path:
    """A user's law file whose class ``Plain`` does not say how to design its gains."""
    law = folder / "law.py"
    law.write_text(
        "from robotctl.control import Controller\n"
        "class Plain(Controller):\n"
        "    gain_names = ('k',)\n"
        "    def torque(self, ctx):\n"
        "        return self.gains['k'] * ctx.error\n"
    )
    return law


def test_a_law_without_a_design_is_refused_and_one_with_a_design_is_designed(tmp_path: Path) -> None:
    law = plain_law(tmp_path)
    data = {**arm_spec("gripper_arm_6dof"), "controllers": [{"kind": f"{law}:Plain", "gains": "auto"}]}
    with pytest.raises(SpecError, match=r"controllers\[0\]\.gains: auto: Plain does not say how to design its gains"):
        designed_spec(spec_from_dict(data))
    kind = f"{ROOT / 'examples' / 'my_controller.py'}:SaturatedPD"
    data["controllers"] = [{"kind": kind, "label": "saturated", "gains": "auto"}]
    exp = build_designed(spec_from_dict(data))  # examples/my_controller.py says how: a PD's, s the torque budget
    budget = [j["budget"] for j in exp.designs["saturated"]["joints"]]
    np.testing.assert_allclose(exp.controllers["saturated"].gains["s"], budget)


def test_build_alone_refuses_gains_it_has_not_designed() -> None:
    with pytest.raises(SpecError, match=r"controllers\[0\]\.gains: auto: designed gains are made before"):
        build(spec_from_dict(arm_spec("servo_arm_6dof")))


def test_a_tuning_starts_from_the_designed_gains_in_a_box_around_them() -> None:
    from robotctl.tune.driver import plan

    tuning = plan(spec_from_dict(arm_spec("servo_arm_6dof", duration=0.5)), method="pso")
    _, designs = designed_spec(spec_from_dict(arm_spec("servo_arm_6dof", duration=0.5)))
    start = {g: np.array(v) for g, v in designs["pd"].gains.items()}
    for g, values in start.items():
        np.testing.assert_array_equal(tuning.problem.start[g], values)
    np.testing.assert_allclose(tuning.problem.lower, 0.1 * np.concatenate([start["kp"], start["kv"]]))
    np.testing.assert_allclose(tuning.problem.upper, 10 * np.concatenate([start["kp"], start["kv"]]))


def test_gains_auto_goes_through_the_specs_problems_in_one_pass(tmp_path: Path) -> None:
    """A law that cannot be designed is one of the spec's problems, listed with the others; a designable auto is
    no problem of a spec whose schema fails elsewhere (its design comes once the spec is whole)."""
    law = plain_law(tmp_path)
    data = arm_spec("gripper_arm_6dof")
    data["task"]["q_d_offset"] = [0.1, 0.2]  # 6 joints
    data["controllers"] = [{"kind": f"{law}:Plain", "gains": "auto"}, {"kind": "pd", "gains": "auto"}]
    path = tmp_path / "two.yaml"
    path.write_text(yaml.safe_dump(data))
    for args in (["check", str(path)], ["run", str(path), "--out", str(tmp_path / "run")], ["check", "--design",
                                                                                              str(path)]):  # fmt: skip
        result = runner.invoke(app, args)
        assert result.exit_code == 2, result.output
        assert "2 problems" in result.output and "task.q_d_offset" in result.output, result.output
        assert "controllers[0].gains: auto: Plain does not say how to design its gains" in result.output
        assert "controllers[1]" not in result.output and "Traceback" not in result.output
    assert not (tmp_path / "run").exists()
    data = arm_spec("gripper_arm_6dof")
    data["task"]["durtion"] = 1.0
    path.write_text(yaml.safe_dump(data))
    result = runner.invoke(app, ["check", str(path)])
    assert result.exit_code == 2 and "task.durtion" in result.output and "duration" in result.output, result.output
    assert "controllers" not in result.output, result.output


def test_a_user_law_that_faults_in_the_designs_run_is_named_and_nothing_runs(tmp_path: Path) -> None:
    """The design calls the law's own code (its model of a step, the sampled loop, runs of the task): a law that
    raises there is named, with its exception and line, and nothing runs."""
    law = tmp_path / "law.py"
    law.write_text(
        "import numpy as np\n"
        "from robotctl.control.regulators import PD\n"
        "class Fragile(PD):\n"
        "    def torque(self, ctx):\n"
        "        if np.abs(ctx.error).max() > 0.1:\n"
        "            raise RuntimeError('too far from the goal')\n"
        "        return super().torque(ctx)\n"
    )
    data = {**arm_spec("gripper_arm_6dof"), "controllers": [{"kind": f"{law}:Fragile", "gains": "auto"}]}
    path = tmp_path / "fragile.yaml"
    path.write_text(yaml.safe_dump(data))
    result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "run")])
    assert result.exit_code == 2, result.output
    said = "controllers[0].gains: auto: the design could not evaluate Fragile: raised RuntimeError: too far from"
    assert said in result.output and "line 6 of law.py" in result.output, result.output
    assert "Traceback" not in result.output
    listing = tmp_path / "listing.py"
    listing.write_text(
        "from robotctl.control.regulators import PD\n"
        "class Fragile(PD):\n"
        "    def torque(self, ctx):\n"
        "        return super().torque(ctx).tolist()  # numbers, but not the array the engine applies\n"
    )
    data["controllers"][0]["kind"] = f"{listing}:Fragile"
    path.write_text(yaml.safe_dump(data))
    result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "run")])
    assert result.exit_code == 2, result.output
    assert "controllers[0].gains: auto: the design's run of the task failed: failed at tick 0" in result.output
    assert "Fragile.torque returned a list" in result.output and "Traceback" not in result.output, result.output
    assert not (tmp_path / "run").exists()
