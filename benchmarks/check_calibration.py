"""How often ``robotctl check`` is right: its prediction against the run's verdict on random gains.

For each arm, ``--n`` gain sets (default 200) are drawn: every gain of every joint of a base law is
multiplied by 10^U(-1, 1) (log-uniform over 0.1x-10x), the laws taking turns; the draws come from
``numpy.random.default_rng([seed, arm index])``. Each gain set is predicted
(:func:`robotctl.analysis.prediction.predict`: unstable, will not settle, can settle) and run on the
arm's set-point task (5 s; every gain set of a law in one batched engine), and the run's verdict is
the one its ``metrics.csv`` would hold (:func:`robotctl.metrics.run_metrics`). Arms and base laws:

- ``reyes_3dof``: ``configs/compare_setpoint.yaml``: PD, asinh and atanh with the first paper's Table 2 gains;
- ``amiri_5dof``: ``configs/pid_arm5.yaml``'s set-point: PID with Table 6's GSO gains (no gravity
  compensation) and ``configs/ik_targets.yaml``'s PD with gravity compensation;
- ``servo_arm_6dof`` (the test arm, servos as torque motors): from ``home`` by (0.3, -0.2, 0.3, 0.5,
  -0.3, 0.5) rad, the PD and asinh gains of its test.

Printed per arm: the confusion table (prediction x verdict), the three targets (no run predicted
stable that diverges, chatters or oscillates; of the runs predicted to settle, >= 90 % settle; of
the runs that settle, >= 90 % were predicted to), the cases that disagree with their reasons, the
mean time of a prediction, and how many runs of a shaped regulator come in below the massless L2
figure (:mod:`robotctl.analysis.massless`).

Usage: ``python benchmarks/check_calibration.py [--n 200] [--seed 0] [--arms reyes_3dof,amiri_5dof,servo_arm_6dof]
[--show 10]``.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from dataclasses import dataclass

import numpy as np

from robotctl.analysis.check import modelled_segments
from robotctl.analysis.massless import task_massless_l2
from robotctl.analysis.prediction import CAN_SETTLE, OUTCOMES, UNSTABLE, LoopAnalysis, Prediction, predict
from robotctl.analysis.verdicts import SEVERITY
from robotctl.build import Experiment, build
from robotctl.control import Controller, ShapedPD
from robotctl.metrics import MetricsSettings, run_metrics, verdict_rules
from robotctl.resources import CONFIGS_DIR, MJCF_DIR
from robotctl.sim.engine import substeps_of
from robotctl.spec import load_spec, spec_from_dict

FAILURES = ("diverged", "chattering", "oscillating")
"""Verdicts no run predicted stable may end with."""


def reyes() -> Experiment:
    return build(load_spec(CONFIGS_DIR / "compare_setpoint.yaml"))


def amiri() -> Experiment:
    pid = load_spec(CONFIGS_DIR / "pid_arm5.yaml").portable()
    pd = load_spec(CONFIGS_DIR / "ik_targets.yaml").portable()["controllers"][1]
    pid["controllers"].append(pd)
    return build(spec_from_dict(pid))


def servo() -> Experiment:
    spec = {
        "name": "servo_arm_6dof_calibration",
        "robot": {"model": str(MJCF_DIR / "servo_arm_6dof" / "scene.xml"), "actuators": "torque"},
        "task": {"kind": "setpoint", "q0": "home", "q_d_offset": [0.3, -0.2, 0.3, 0.5, -0.3, 0.5], "duration": 5.0},
        "controllers": [
            {"kind": "pd", "gains": {"kp": [200, 300, 150, 20, 20, 20], "kv": [20, 30, 15, 1, 1, 1]}},
            {"kind": "asinh", "gains": {"kp": [40, 60, 30, 4, 4, 4], "kv": [10, 15, 8, 1, 1, 1]}},
        ],
    }
    return build(spec_from_dict(spec))


ARMS = {"reyes_3dof": reyes, "amiri_5dof": amiri, "servo_arm_6dof": servo}


@dataclass
class Case:
    """One gain set: its law, gains, prediction, the run's verdict, L2 and the massless L2 figure (deg, or None)."""

    index: int
    label: str
    gains: dict[str, np.ndarray]
    prediction: Prediction | None = None
    verdict: str = ""
    figures: dict[str, float] | None = None
    l2: float = float("nan")
    massless: float | None = None


def draw(exp: Experiment, n: int, rng: np.random.Generator) -> list[Case]:
    """``n`` gain sets, the laws of ``exp`` taking turns, each gain times 10^U(-1, 1)."""
    labels = list(exp.controllers)
    cases = []
    for i in range(n):
        label = labels[i % len(labels)]
        gains = {k: v * 10.0 ** rng.uniform(-1.0, 1.0, v.shape) for k, v in exp.controllers[label].gains.items()}
        cases.append(Case(i, label, gains))
    return cases


def with_gains(base: Controller, gains: dict[str, np.ndarray]) -> Controller:
    """A controller of ``base``'s class and gravity option with ``gains`` (``(n,)`` or ``(B, n)`` each)."""
    option = base.gravity_compensation if type(base).gravity_compensation_default is not None else None
    return type(base)(gains, gravity_compensation=option)


def predict_all(exp: Experiment, cases: list[Case]) -> float:
    """Fill each case's prediction; returns the mean time of one, s."""
    spec = exp.spec
    analysis = LoopAnalysis(exp.robot, exp.plant, control_dt=exp.control_dt,
                            substeps=substeps_of(exp.control_dt, exp.robot.model.opt.timestep),
                            delay_ticks=spec.sim.delay_ticks, encoders=exp.encoders)  # fmt: skip
    rules, modelled = verdict_rules(spec.metrics), modelled_segments(exp.schedule)
    started = time.perf_counter()
    for case in cases:
        controller = with_gains(exp.controllers[case.label], case.gains)
        case.prediction = predict(case.label, controller, analysis, exp.schedule, rules=rules, modelled=modelled)
    return (time.perf_counter() - started) / max(1, len(cases))


def run_all(exp: Experiment, cases: list[Case]) -> None:
    """Run every case (one batched engine per law) and read its verdict and L2 as its metrics would."""
    for label, base in exp.controllers.items():
        mine = [c for c in cases if c.label == label]
        if not mine:
            continue
        stacked = {k: np.stack([c.gains[k] for c in mine]) for k in base.gains}
        rollouts = exp.engine(len(mine)).run(with_gains(base, stacked), exp.schedule)
        for b, case in enumerate(mine):
            single = with_gains(base, case.gains)
            ms = MetricsSettings(single, exp.robot.torque_limits, exp.robot.joint_names, exp.spec.metrics)
            row = run_metrics(rollouts.trajectory(b), exp.schedule, label=label, ms=ms).iloc[-1]
            case.verdict, case.l2 = str(row["verdict"]), float(row["l2_deg"])
            case.figures = {k: row[k] for k in row.index if k.startswith(("window_max_error_deg.", "chatter_share."))}
            if isinstance(base, ShapedPD):
                case.massless = task_massless_l2(base.shaping, case.gains["kp"], case.gains["kv"], exp.schedule)


def disagrees(case: Case) -> bool:
    """Whether the prediction and the verdict disagree (by the targets' reading)."""
    outcome = case.prediction.outcome
    if outcome != UNSTABLE and case.verdict in FAILURES:
        return True
    return (outcome == CAN_SETTLE) != (case.verdict == "settled")


def report(arm: str, cases: list[Case], *, seed: int, per_check: float, show: int) -> None:
    """Print the confusion table, the targets, the disagreements and the massless figure's record."""
    table = Counter((c.prediction.outcome, c.verdict) for c in cases)
    verdicts = [v for v in SEVERITY if any(c.verdict == v for c in cases)]
    outcomes = [o for o in OUTCOMES if any(c.prediction.outcome == o for c in cases)]
    print(
        f"\n## {arm}: {len(cases)} gain sets, seed {seed}; one prediction takes {per_check * 1e3:.0f} ms on average\n"
    )
    print("| prediction \\ verdict | " + " | ".join(verdicts) + " | total |")
    print("|---|" + "---|" * (len(verdicts) + 1))
    for o in outcomes:
        row = [table[(o, v)] for v in verdicts]
        print(f"| {o} | " + " | ".join(str(x) for x in row) + f" | {sum(row)} |")
    stable = [c for c in cases if c.prediction.outcome != UNSTABLE]
    failing = [c for c in stable if c.verdict in FAILURES]
    to_settle = [c for c in cases if c.prediction.outcome == CAN_SETTLE]
    settled = [c for c in cases if c.verdict == "settled"]
    hit = sum(c.verdict == "settled" for c in to_settle)
    caught = sum(c.prediction.outcome == CAN_SETTLE for c in settled)
    print()
    print(f"- predicted stable that diverge, chatter or oscillate: {len(failing)} of {len(stable)} (target 0)")
    print(
        f"- predicted to settle that settle: {hit} of {len(to_settle)} = {_pct(hit, len(to_settle))} (target >= 90 %)"
    )
    print(
        f"- settled that were predicted to: {caught} of {len(settled)} = {_pct(caught, len(settled))} (target >= 90 %)"
    )
    shaped = [c for c in cases if c.massless is not None and np.isfinite(c.l2)]
    below = [c for c in shaped if c.l2 < c.massless]
    if shaped:
        line = f"- runs of shaped regulators below the massless L2 figure: {len(below)} of {len(shaped)}"
        if below:
            most = max(below, key=lambda c: 1.0 - c.l2 / c.massless)
            line += (f"; the most: #{most.index} {most.label} {most.l2:.4g} deg against {most.massless:.4g} "
                     f"({100.0 * (1.0 - most.l2 / most.massless):.2g} % below)")  # fmt: skip
        print(line)
    wrong = [c for c in cases if disagrees(c)]
    if wrong:
        print(f"\ndisagreements ({len(wrong)}; the first {min(show, len(wrong))}):")
    for c in wrong[:show]:
        gains = "; ".join(f"{k} {np.array2string(v, precision=4, separator=', ')}" for k, v in c.gains.items())
        print(f"- #{c.index} {c.label} ({gains}): predicted {c.prediction.outcome}, verdict {c.verdict}")
        for reason in c.prediction.reasons:
            print(f"    - {reason}")
        figures = ", ".join(f"{k} {v:.3g}" for k, v in (c.figures or {}).items() if v)
        print(f"    - the run's window: {figures or 'all zero'}")


def _pct(a: int, b: int) -> str:
    return f"{100.0 * a / b:.1f} %" if b else "n/a"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=200, help="gain sets per arm")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--arms", default=",".join(ARMS), help=f"comma list of {', '.join(ARMS)}")
    parser.add_argument("--show", type=int, default=10, help="disagreements printed per arm")
    args = parser.parse_args()
    for index, arm in enumerate(ARMS):
        if arm not in args.arms.split(","):
            continue
        exp = ARMS[arm]()
        cases = draw(exp, args.n, np.random.default_rng([args.seed, index]))
        per_check = predict_all(exp, cases)
        run_all(exp, cases)
        report(arm, cases, seed=args.seed, per_check=per_check, show=args.show)


if __name__ == "__main__":
    main()
