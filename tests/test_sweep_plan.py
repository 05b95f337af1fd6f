"""What a sweep's plan promises, each checked against an independent oracle: a linspace's endpoints, one random
stream per parameter, a fingerprint that changes with any sample's value, each sample run with its own gains."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

import robotctl
from robotctl.seeds import SWEEP, generator
from robotctl.spec import load_spec
from robotctl.sweep import plan_sweep, sweep
from robotctl.sweep.plan import SweepFolderError, check_resumable

from .conftest import CONFIGS


def spec_with(tmp_path: Path, vary: dict, *, count: int = 1, name: str = "plan") -> Path:
    data = yaml.safe_load((CONFIGS / "pd.yaml").read_text())
    data["task"]["duration"] = 0.1
    data["sweep"] = {"vary": vary, "count": count, "record": False}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_linspace_holds_both_of_its_ends(tmp_path: Path) -> None:
    plan = plan_sweep(load_spec(spec_with(tmp_path, {"robot.payload.mass": {"linspace": [0.0, 0.5, 3]}})))
    assert [v["robot.payload.mass"] for v in plan.values] == [0.0, 0.25, 0.5]


def test_each_random_parameter_draws_from_the_one_sweep_stream_in_turn(tmp_path: Path) -> None:
    """Two parameters with the same distribution get different draws: the second continues the stream."""
    vary = {"robot.payload.mass": {"uniform": [0.0, 1.0]}, "sensors.noise_std": {"uniform": [0.0, 1.0]}}
    plan = plan_sweep(load_spec(spec_with(tmp_path, vary, count=4)))
    rng = generator(0, SWEEP)  # pd.yaml's seed 0; the module docstring's order: one parameter, then the next
    first, second = rng.uniform(0.0, 1.0, size=(4, 1)), rng.uniform(0.0, 1.0, size=(4, 1))
    assert [v["robot.payload.mass"] for v in plan.values] == first[:, 0].tolist()
    assert [v["sensors.noise_std"] for v in plan.values] == second[:, 0].tolist()
    assert first.tolist() != second.tolist()


def test_the_fingerprint_changes_with_a_samples_value_alone(tmp_path: Path) -> None:
    one = plan_sweep(load_spec(spec_with(tmp_path, {"robot.payload.mass": {"values": [0.0, 0.1]}}, name="one")))
    two = plan_sweep(load_spec(spec_with(tmp_path, {"robot.payload.mass": {"values": [0.0, 0.2]}}, name="two")))
    assert one.base == two.base and [u.samples for u in one.units] == [u.samples for u in two.units]
    assert one.fingerprint() != two.fingerprint()
    with pytest.raises(SweepFolderError, match="the folder holds another sweep"):
        check_resumable(two, tmp_path, one.fingerprint())


def test_each_sample_runs_with_its_own_gains(tmp_path: Path) -> None:
    path = spec_with(tmp_path, {"controllers.pd.gains.kp": {"values": [[10.0, 20.0, 3.0], [40.107, 50.0383, 5.093]]}})
    result = sweep(path, out=tmp_path / "s", outputs=False, workers=1)
    assert len(result.plan.units) == 1  # both samples in one batch of the engine
    l2 = []
    for i in (0, 1):
        alone = robotctl.run(result.plan.sample_spec(i), write=False).metrics
        mine = result.rows[result.rows["sample"] == i][list(alone.columns)].reset_index(drop=True)
        pd.testing.assert_frame_equal(alone, mine, check_dtype=False, rtol=0, atol=0)
        l2.append(float(alone["l2_deg"].iloc[0]))
    assert not np.isclose(l2[0], l2[1])
