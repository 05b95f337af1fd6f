"""Shared fixtures: the repository's paths and shortened copies of the paper configs."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
"""The pages a user reads: the README and the documentation site's sources."""

TABLE5 = {
    "A": (0.11, 0.25, 0.14),
    "B": (0.21, 0.32, 0.22),
    "C": (0.12, 0.14, 0.12),
    "D": (0.19, 0.14, 0.05),
    "E": (0.19, -0.10, 0.50),
    "F": (0.21, -0.16, 0.70),
    "G": (0.15, 0.10, 0.30),
    "H": (0.14, -0.11, 0.14),
    "I": (0.12, 0.15, 0.05),
}
"""The second paper's Table 5 target coordinates (world frame, m), the tests' oracle for the targets file."""


@pytest.fixture(autouse=True)
def _no_inherited_columns(monkeypatch: pytest.MonkeyPatch) -> None:
    """The commands honour ``COLUMNS``; a test runner may set it (pytest-xdist's workers get 80), so the tests
    start without it: the width of piped output unless a test sets its own."""
    monkeypatch.delenv("COLUMNS", raising=False)


def short_spec_file(tmp_path: Path, config: str, *, duration: float = 0.5, **changes: object) -> Path:
    """Copy ``configs/<config>`` into ``tmp_path`` with a shorter task and optional top-level changes."""
    data = yaml.safe_load((CONFIGS / config).read_text())
    task = data["task"]
    if task["kind"] == "random_setpoints":
        task["count"], task["hold"] = 3, duration
    else:
        task["duration"] = duration
    data.update(changes)
    path = tmp_path / config
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture
def short_compare(tmp_path: Path) -> Path:
    """configs/compare_setpoint.yaml shortened to 0.5 s."""
    return short_spec_file(tmp_path, "compare_setpoint.yaml")


ARM_XML = """
<mujoco model="{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005"/>
  <worldbody>
    <body name="l1" pos="0 0 1">
      <joint name="j1" axis="0 0 1" damping="0.5" armature="0.01"/>
      <inertial pos="0 0 0" mass="3" diaginertia="0.05 0.05 0.03"/>
      <body name="l2">
        <joint name="j2" axis="0 1 0" damping="0.5" armature="0.01"/>
        <inertial pos="0.01 0 -0.2" mass="1.5" diaginertia="0.02 0.02 0.002"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.02" contype="0" conaffinity="0"/>
        <body name="l3" pos="0 0 -0.4">
          {passive}
          <joint name="j3" axis="0 1 0" damping="0.1" armature="0.005"/>
          <inertial pos="0 0 -0.15" mass="0.5" diaginertia="0.005 0.005 0.0005"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.015" contype="0" conaffinity="0"/>
          <site name="end_effector" pos="0 0 -0.3"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    {actuators}
  </actuator>
</mujoco>
"""

MOTORS = {
    "j1": '<motor name="m1" joint="j1" ctrlrange="-30 30"/>',
    "j2": '<motor name="m2" joint="j2" ctrlrange="-40 40"/>',
    "j3": '<motor name="m3" joint="j3" ctrlrange="-8 8"/>',
}


def write_arm(tmp_path: Path, *, name: str = "arm3", order=("j1", "j2", "j3"), passive: bool = False) -> Path:
    """A 3-joint test arm written for the tests; ``order`` lists the motors. ``passive`` puts a hinge
    before j3 that no motor drives (the controlled joints are then not contiguous in qpos), held by a
    position servo listed between the motors (so the motors are not contiguous either)."""
    motors = [MOTORS[j] for j in order]
    if passive:
        motors.insert(2, '<position name="hold" joint="slack" kp="20" ctrlrange="-1 1"/>')
    hinge = '<joint name="slack" axis="1 0 0" damping="2"/>' if passive else ""
    path = tmp_path / f"{name}.xml"
    path.write_text(ARM_XML.format(name=name, passive=hinge, actuators="\n    ".join(motors)))
    return path


def arm_spec(name: str, kind: str = "pd", gains: object = "auto", *, duration: float = 2.0) -> dict:
    """A set-point step from the home keyframe on a test arm."""
    offsets = {
        "servo_arm_6dof": [0.3, -0.2, 0.3, 0.5, -0.3, 0.5],
        "redundant_arm_7dof": [0.3, -0.2, 0.3, -0.3, 0.5, -0.3, 0.5],
        "gripper_arm_6dof": [0.3, 0.2, -0.3, 0.3, 0.5, -0.5],
    }
    robot = {"model": name} if name == "gripper_arm_6dof" else {"model": name, "actuators": "torque"}
    return {"name": f"{name}_{kind}", "robot": robot,
            "task": {"kind": "setpoint", "q0": "home", "q_d_offset": offsets[name], "duration": duration},
            "controllers": [{"kind": kind, "gains": gains}],
            "outputs": {"rerun": False, "figures": False, "report": False}}  # fmt: skip
