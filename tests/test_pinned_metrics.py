"""Every shipped experiment's metrics, pinned: a run today agrees with the stored table to a stated tolerance.

On one machine with one dependency set (``constraints.txt``) a spec and its seed give identical
bytes; across releases of MuJoCo, numpy and their BLAS the last bits move (measured: 2e-14
relative). So the stored tables in ``tests/pinned/`` are compared at :data:`RTOL` relative
(:data:`ATOL` absolute, in each column's unit, for values at rounding level such as an IK residual
of 1e-16 m); text columns (statuses, verdicts, targets) and tick counts exactly. Wall-clock columns
(``ik_time_s``) are left out.

When a change alters numbers on purpose, regenerate the tables and say why in the commit:
``python -m tests.test_pinned_metrics``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import robotctl
from robotctl.resources import built_in_experiments

from .conftest import ROOT

RTOL, ATOL = 1e-9, 1e-12
"""Across dependency releases a pinned metric must agree to RTOL relative or ATOL absolute."""

WALL_CLOCK = ("ik_time_s",)
"""Columns that measure the machine, not the experiment."""

PINNED = Path(__file__).resolve().parent / "pinned"
EXPERIMENTS = {**built_in_experiments(), "my_controller": ROOT / "examples" / "my_controller.yaml"}


def metrics_of(spec: Path) -> pd.DataFrame:
    """The experiment's metrics table as ``metrics.csv`` has it, minus the wall-clock columns."""
    metrics = robotctl.run(spec, write=False).metrics
    return metrics.drop(columns=[c for c in WALL_CLOCK if c in metrics.columns]).reset_index(drop=True)


@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_the_shipped_experiment_gives_its_pinned_metrics(name: str) -> None:
    pinned = pd.read_csv(PINNED / f"{name}.csv")
    today = pd.read_csv(_csv(metrics_of(EXPERIMENTS[name])))  # through CSV, as the run folder stores it
    assert list(today.columns) == list(pinned.columns)
    assert len(today) == len(pinned)
    for column in pinned.columns:
        if pd.api.types.is_float_dtype(pinned[column]) and pd.api.types.is_numeric_dtype(today[column]):
            np.testing.assert_allclose(today[column], pinned[column], rtol=RTOL, atol=ATOL, err_msg=column)
        else:
            pd.testing.assert_series_equal(today[column], pinned[column], check_dtype=False, obj=column)


def _csv(frame: pd.DataFrame) -> Path:
    import tempfile

    path = Path(tempfile.mkdtemp()) / "metrics.csv"
    frame.to_csv(path, index=False, float_format="%.17g")
    return path


if __name__ == "__main__":  # python -m tests.test_pinned_metrics: store today's tables
    PINNED.mkdir(exist_ok=True)
    for name, spec in sorted(EXPERIMENTS.items()):
        metrics_of(spec).to_csv(PINNED / f"{name}.csv", index=False, float_format="%.17g")
        print(f"pinned {name}", file=sys.stderr)
