"""The first paper's reported numbers, and which runs reproduce which of its experiments.

Reyes-Cortes & Al-Hadithi (2020), sections 6.2-6.5 (the numbers are also in DESIGN.md, "Numbers
the papers report"). A run is compared with the paper when its spec *is* one of the paper's
experiments, recognised by what was run rather than by the spec's name (a copied or renamed spec is
still recognised, a spec named ``asinh`` that does something else is not):

- the robot is ``reyes_3dof``;
- the task is either the fixed set-point ``q0 = 0``, ``q_d = (pi/4, pi/4, pi/4)`` rad, ``T = 5 s``
  (:data:`FIXED_SETPOINT`, sections 6.2-6.5), or 20 random set-points of 5 s drawn in
  ``[0, pi/4]`` per joint from ``q0 = 0`` (:data:`RANDOM_SETPOINTS`, section 6.5; the seed is free,
  since the paper's draw is unknown);
- each controller is compared with the paper's controller of the same *kind* (``pd``, ``asinh``,
  ``atanh``), whatever its label. When its gains are not Table 2's, when gravity compensation is off
  or the control period is not 2.5 ms, the row still appears but its note says so: the paper's
  number is then a yardstick, not a reproduction target.

``configs/pd.yaml``, ``asinh.yaml``, ``atanh.yaml`` and ``compare_setpoint.yaml`` are the fixed
set-point experiment, ``configs/random_setpoints.yaml`` the random one; ``pid_arm5.yaml`` is not.

The first paper's claim that no experiment saturated is :data:`SATURATED_TICKS` (section 6.5).
The second paper's (Soleimani Amiri & Ramli 2021) figures robotctl compares with are at the end:
Table 3's IK residuals of parameter set 3 (:data:`IK_TABLE3`) and Table 7's joint errors
(:data:`TABLE7_MEAN_ABS_ERROR_RAD`); Table 4's solve times are wall-clock figures, compared with none.

"Mean error norm" of the random experiment is read as the mean over set-points of the error norm at
the end of each 5 s hold (``final_error_deg`` of the ``mean`` row): the paper only says "the average
of the error norms", and the end of a hold is where its fixed set-point numbers are steady state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from robotctl.spec import RandomSetpointsTask, SetpointTask, Spec

ROBOT = "reyes_3dof"
CONTROL_DT = 0.0025
"""The paper's sampling period, s."""

TABLE2_GAINS: dict[str, dict[str, tuple[float, ...]]] = {
    "pd": {"kp": (40.107, 50.0383, 5.093), "kv": (22.46, 31.5, 2.87)},
    "asinh": {"kp": (37.6027, 62.8375, 5.4352), "kv": (13.2, 11.5, 2.64)},
    "atanh": {"kp": (40.0262, 67.5914, 3.7289), "kv": (25.612, 29.84, 3.62)},
}
"""Table 2: the PSO-tuned gains of each regulator (kp in Nm/rad, kv in Nm s/rad)."""


@dataclass(frozen=True)
class Number:
    """One number the paper reports for one controller kind.

    ``column`` is the metrics column holding this run's value (read from the single segment's row,
    or the ``mean`` row of a multi-segment task); ``at_s`` with ``joint`` set means |q~_joint(at_s)|
    in deg, read from the time series.
    """

    kind: str
    quantity: str
    value: float
    source: str
    column: str | None = None
    at_s: float | None = None
    joint: int | None = None


@dataclass(frozen=True)
class PaperExperiment:
    """One experiment of the paper: its description and the numbers it reports."""

    key: str
    title: str
    numbers: tuple[Number, ...] = field(repr=False)

    def for_kind(self, kind: str) -> list[Number]:
        """The numbers reported for controllers of ``kind``."""
        return [n for n in self.numbers if n.kind == kind]


def _steady(kind: str, at: float, norm: float, joints: Sequence[float], section: str) -> list[Number]:
    col = f"error_at_{at:g}s_deg"
    out = [Number(kind, f"||q~({at:g} s)|| (deg)", norm, section, column=col, at_s=at)]
    for j, v in enumerate(joints):
        out.append(Number(kind, f"|q~{j + 1}({at:g} s)| (deg)", v, section, at_s=at, joint=j))
    return out


FIXED_SETPOINT = PaperExperiment(
    key="fixed_setpoint",
    title="fixed set-point q_d = (pi/4, pi/4, pi/4) rad from rest, T = 5 s (sections 6.2-6.5)",
    numbers=(
        Number("pd", "L2 index (deg)", 10.728, "6.5, eq. 19", column="l2_deg"),
        Number("asinh", "L2 index (deg)", 6.735, "6.5, eq. 19", column="l2_deg"),
        Number("atanh", "L2 index (deg)", 19.59, "6.5, eq. 19", column="l2_deg"),
        *_steady("pd", 0.6, 0.4448, (0.127, 0.233, 0.357), "6.2"),
        *_steady("asinh", 0.8, 0.0206, (0.01, 0.01, 0.015), "6.3"),
        *_steady("atanh", 2.6, 3.9668, (1.876, 1.876, 2.949), "6.4"),
    ),
)

RANDOM_SETPOINTS = PaperExperiment(
    key="random_setpoints",
    title="20 random set-points q_di = (pi/4) U(0, 1), 5 s each, 100 s (section 6.5)",
    numbers=(
        Number("pd", "mean error norm (deg)", 0.63, "6.5", column="final_error_deg"),
        Number("asinh", "mean error norm (deg)", 0.031, "6.5", column="final_error_deg"),
        Number("atanh", "mean error norm (deg)", 4.93, "6.5", column="final_error_deg"),
        Number("pd", "mean L2 index (deg)", 11.55, "6.5", column="l2_deg"),
        Number("asinh", "mean L2 index (deg)", 7.14, "6.5", column="l2_deg"),
        Number("atanh", "mean L2 index (deg)", 21.42, "6.5", column="l2_deg"),
    ),
)


def _all(values: Sequence[float] | str | None, target: float) -> bool:
    if values is None or isinstance(values, str):  # unset, or a keyframe's name
        return False
    return len(values) > 0 and all(math.isclose(v, target, rel_tol=1e-9, abs_tol=1e-9) for v in values)


def recognise(spec: Spec) -> PaperExperiment | None:
    """The paper experiment ``spec`` runs, or None (see the module docstring for the rule)."""
    if spec.robot.model != ROBOT:
        return None
    task = spec.task
    if isinstance(task, SetpointTask):
        if _all(task.q0, 0.0) and _all(task.q_d, math.pi / 4) and math.isclose(task.duration, 5.0):
            return FIXED_SETPOINT
    elif isinstance(task, RandomSetpointsTask) and (
        task.count == 20
        and math.isclose(task.hold, 5.0)
        and _all(task.q0, 0.0)
        and _all(task.low, 0.0)
        and _all(task.high, math.pi / 4)
    ):
        return RANDOM_SETPOINTS
    return None


def _gains_note(spec: Spec, index: int) -> str:
    c = spec.controllers[index]
    notes = []
    table = TABLE2_GAINS.get(c.kind)
    if table is not None:
        same = set(c.gains) == set(table) and all(
            len(c.gains[k]) == len(v)
            and all(math.isclose(a, b, rel_tol=1e-6) for a, b in zip(c.gains[k], v, strict=True))
            for k, v in table.items()
        )
        if not same:
            notes.append("gains differ from Table 2")
    if c.gravity_compensation is False:
        notes.append("no gravity compensation")
    if not math.isclose(spec.sim.control_dt, CONTROL_DT):
        notes.append(f"control period {spec.sim.control_dt * 1e3:g} ms, not 2.5 ms")
    return "; ".join(notes)


def _row(metrics: pd.DataFrame, label: str) -> pd.Series | None:
    rows = metrics[metrics["controller"] == label]
    if rows.empty:
        return None
    if (rows["segment"] == "mean").any():
        rows = rows[rows["segment"] == "mean"]
    return rows.iloc[0]


def _run_value(number: Number, row: pd.Series | None, frame: pd.DataFrame | None, joints: Sequence[str]) -> float:
    if number.joint is None and number.column is not None and row is not None and number.column in row.index:
        return float(row[number.column])
    if number.at_s is None or frame is None or frame.empty:
        return float("nan")
    t = frame["time"].to_numpy()
    k = int(np.argmin(np.abs(t - number.at_s)))
    if abs(t[k] - number.at_s) > 1e-6 + 0.5 * (t[1] - t[0] if len(t) > 1 else 0):
        return float("nan")
    err = frame[[f"error_deg.{j}" for j in joints]].to_numpy()[k]
    return float(abs(err[number.joint])) if number.joint is not None else float(np.linalg.norm(err))


def comparison(
    spec: Spec,
    metrics: pd.DataFrame,
    *,
    timeseries: pd.DataFrame | None = None,
    joint_names: Sequence[str] = ("base", "shoulder", "elbow"),
) -> pd.DataFrame | None:
    """This run against the paper: one row per (controller, number), or None if not a paper experiment.

    Columns: ``controller``, ``quantity``, ``paper``, ``run``, ``ratio`` (run / paper), ``source``
    (section of the paper), ``note`` (why the run is not an exact reproduction, if it is not).
    """
    experiment = recognise(spec)
    if experiment is None:
        return None
    rows = []
    for i, c in enumerate(spec.controllers):
        numbers = experiment.for_kind(c.kind)
        if not numbers:
            continue
        row = _row(metrics, c.name)
        frame = None
        if timeseries is not None and any(n.at_s is not None for n in numbers):
            frame = timeseries[timeseries["controller"] == c.name]
        note = _gains_note(spec, i)
        for n in numbers:
            value = _run_value(n, row, frame, joint_names)
            rows.append(
                {
                    "controller": c.name,
                    "quantity": n.quantity,
                    "paper": n.value,
                    "run": value,
                    "ratio": value / n.value if n.value else float("nan"),
                    "source": n.source,
                    "note": note,
                }
            )
    if not rows:
        return None
    return pd.DataFrame(rows)


def reference_l2(spec: Spec) -> dict[str, float] | None:
    """The paper's L2 index (or mean L2 index) per controller label of ``spec``, if it is a paper experiment."""
    experiment = recognise(spec)
    if experiment is None:
        return None
    out = {}
    for c in spec.controllers:
        for n in experiment.for_kind(c.kind):
            if n.column == "l2_deg":
                out[c.name] = n.value
    return out or None


SATURATED_TICKS = 0
"""Saturated joint-ticks the first paper reports for its experiments: none ("The control objective is
achieved avoiding input saturation in all experiments", section 6.5; gains tuned "without saturating the
servomotors", abstract)."""


# The second paper: M. Soleimani Amiri, R. Ramli, Sensors 21(9):3171, 2021.


@dataclass(frozen=True)
class IkRuns:
    """One column of the second paper's Table 3: ten IK runs of one method at one parameter set.

    ``residuals`` is f_obj (eq. 17, the end-effector's distance from the target, m) of each run as
    printed; ``mean``, ``max`` and ``variance`` are the table's own summary rows (m, m, m^2), and
    ``h`` is the Kruskal-Wallis H the paper gives across the method's three parameter sets.
    """

    method: str
    parameter_set: str
    residuals: tuple[float, ...]
    mean: float
    max: float
    variance: float
    h: float


IK_TABLE3: dict[str, IkRuns] = {
    "ga": IkRuns(
        "ga",
        "set 3: crossover 0.7, mutation 0.3, population 40, 400 generations",
        (6.12e-7, 1.6e-5, 5.23e-8, 2.96e-7, 1.76e-5, 3.6e-5, 7.5e-5, 6.65e-5, 1.75e-6, 6.96e-5),
        mean=2.83e-5,
        max=7.5e-5,
        variance=9.69e-10,
        h=0.03,
    ),
    "pso": IkRuns(
        "pso",
        "set 3: 40 particles, 400 generations",
        (6.20e-17, 9.41e-14, 6.79e-17, 1.99e-14, 6.2e-17, 6.2e-17, 1.0e-16, 5.66e-13, 6.2e-17, 6.2e-17),
        mean=6.8e-14,
        max=5.66e-13,
        variance=3.14e-26,
        h=16.07,
    ),
    "gso": IkRuns(
        "gso",
        "set 3: crossover 0.7, mutation 0.3, population 40, 300 GA generations then 300 PSO iterations",
        (6.2e-17, 2.37e-16, 1.54e-15, 6.2e-17, 2.02e-16, 6.2e-17, 2.02e-16, 5.49e-17, 2.67e-14, 4.99e-14),
        mean=7.9e-15,
        max=4.99e-14,
        variance=2.86e-28,
        h=15.84,
    ),
}
"""Table 3, the set-3 column of each method (the set ``robotctl ik`` runs): ten runs per method, one target."""

TABLE7_MEAN_ABS_ERROR_RAD: dict[str, tuple[float, float, float, float]] = {
    "ga": (0.0561, 0.0348, 0.0728, 0.0621),
    "pso": (0.05871, 0.0313, 0.0794, 0.0605),
    "gso": (0.5407, 0.0304, 0.0675, 0.0488),
}
"""Table 7: the average error of joints 1-4 (rad) while the end-effector visits the Table 5 points, with the
PID tuned by each method (Table 6's gains). The GSO joint-1 figure is printed as 0.5407, ten times the
others; kept as printed."""
