"""``gains: auto`` on every test arm and every built-in law: the design, the run, and what ``robotctl check`` said.

Each arm takes one set-point step from its home keyframe (the offsets below, rad; 3 s), every
built-in law with ``gains: auto``. Printed per (arm, law): the design's time, its bandwidths (Hz,
smallest and largest), the run's verdict, the largest final error (deg) against the 0.5 deg band,
the joints whose torque still clips after 100 ms, the joints the design named (dry friction
against what the torque limits allow), and ``robotctl check``'s summary of the designed spec.

Usage: ``python benchmarks/gains_auto.py [--arms ...] [--laws pd,asinh] [--duration 3]``. The table of
``docs/guide/gains-auto.md`` is ``tests/docs_tables.py``'s ``gains_auto``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import robotctl
from robotctl.analysis.check import check_experiment
from robotctl.analysis.design import build_designed
from robotctl.spec import spec_from_dict

OFFSETS = {
    "servo_arm_6dof": [0.3, -0.2, 0.3, 0.5, -0.3, 0.5],
    "redundant_arm_7dof": [0.3, -0.2, 0.3, -0.3, 0.5, -0.3, 0.5],
    "gripper_arm_6dof": [0.3, 0.2, -0.3, 0.3, 0.5, -0.5],
}
"""The step of each test arm from its home keyframe, rad per joint."""

LAWS = ("pd", "asinh", "atanh", "pid", "pd_plus", "computed_torque")


def spec_of(arm: str, law: str, duration: float) -> dict:
    """The step on ``arm`` with ``law``'s gains designed."""
    robot = {"model": arm} if arm == "gripper_arm_6dof" else {"model": arm, "actuators": "torque"}
    return {"name": f"{arm}_{law}", "robot": robot,
            "task": {"kind": "setpoint", "q0": "home", "q_d_offset": OFFSETS[arm], "duration": duration},
            "controllers": [{"kind": law, "gains": "auto"}],
            "outputs": {"rerun": False, "figures": False, "report": False}}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", default=",".join(OFFSETS), help="comma list of test arms")
    parser.add_argument("--laws", default=",".join(LAWS), help="comma list of built-in laws")
    parser.add_argument("--duration", type=float, default=3.0, help="s")
    args = parser.parse_args()
    header = (
        f"{'arm':<20}{'law':<17}{'design s':>9}{'Hz':>12}  {'verdict':<13}{'final deg':>10}  "
        f"{'clips > 100 ms':<16}{'named by the design':<22}check"
    )
    print(header)
    print("-" * len(header))
    for arm in args.arms.split(","):
        for law in args.laws.split(","):
            t0 = time.perf_counter()
            exp = build_designed(spec_from_dict(spec_of(arm, law, args.duration)))
            elapsed = time.perf_counter() - t0
            design = exp.designs[law]
            result = robotctl.run(exp, write=False)
            traj = next(iter(result.trajectories.values()))
            late = traj.time > 0.1
            names = np.array(exp.robot.joint_names)
            clips = names[(traj.tau_cmd[late] != traj.tau_applied[late]).any(axis=0)]
            named = [note.split(":")[0] for note in design["notes"] if "dry friction" in note]
            hz = [j["bandwidth_hz"] for j in design["joints"]]
            final = math.degrees(float(np.abs(traj.error[-1]).max()))
            print(
                f"{arm:<20}{law:<17}{elapsed:>9.2f}{f'{min(hz):.3g}-{max(hz):.3g}':>12}  "
                f"{result.metrics.iloc[0]['verdict']:<13}{final:>10.3g}  {','.join(clips) or '-':<16}"
                f"{','.join(named) or '-':<22}{check_experiment(exp).summary_line()}"
            )


if __name__ == "__main__":
    main()
