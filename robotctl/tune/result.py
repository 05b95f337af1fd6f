"""What a tuning returns: the starting and the best gains, the history and the summary."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from robotctl.optim import IterationRecord, OptimResult
from robotctl.spec import Spec
from robotctl.tune.problem import SCORE_FIELDS

if TYPE_CHECKING:
    import pandas as pd


@dataclass
class TuneResult:
    """What one tuning produced; ``history`` and ``summary`` are what was written to ``run_dir``."""

    spec: Spec
    tuned_spec: Spec
    controller: str
    method: str
    joint_names: tuple[str, ...]
    start: dict[str, Any]  # gains, fitness, objective, l2_deg, saturated_fraction, status
    best: dict[str, Any]
    history: pd.DataFrame
    records: list[IterationRecord]
    summary: dict[str, Any]
    optim: OptimResult | None = None
    run_dir: Path | None = None
    interrupted: bool = False

    @property
    def warnings(self) -> list[str]:
        """What makes the tuned gains less than they seem: the best candidate still saturates the actuators, or
        did not run to the end (then no candidate did: a feasible one would have won)."""
        best, out = self.best, []
        if best["status"] != "ok":
            out.append(f"the best candidate did not run to the end ({best['status']}): no feasible gains were found")
        elif best["saturated_fraction"] > 0:
            out.append(
                f"the tuned gains still saturate {100 * best['saturated_fraction']:.1f} % of joint-ticks: no "
                "candidate without clipping was found, so they are the least-penalised, not a feasible tuning"
            )
        return out

    @property
    def tuned_gains(self) -> dict[str, list[float]]:
        """The best gains, per gain a list over the joints."""
        return self.best["gains"]

    def comparison(self) -> pd.DataFrame:
        """Starting vs tuned gains under the same objective: one row each."""
        rows = []
        for name, c in (("start", self.start), ("tuned", self.best)):
            row = {"gains": name, **{k: c[k] for k in SCORE_FIELDS}}
            for g, values in c["gains"].items():
                row.update({f"{g}.{j}": v for j, v in zip(self.joint_names, values, strict=True)})
            rows.append(row)
        return pd.DataFrame(rows)
