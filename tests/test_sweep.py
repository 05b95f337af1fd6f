"""Sweeps (robotctl.sweep): the samples, their rows against runs alone, workers and resume give the same table."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pandas as pd
import pytest
import yaml

import robotctl
from robotctl.errors import SpecError
from robotctl.spec import load_spec
from robotctl.sweep import plan_sweep, store, sweep
from robotctl.sweep.execute import run_unit

from .conftest import CONFIGS

SWEEP = {
    "count": 2,
    "batch": 3,
    "vary": {
        "robot.payload.mass": {"values": [0.0, 0.3]},
        "robot.scale.damping": {"uniform": [[0.5, 0.5, 0.5], [1.5, 1.5, 1.5]]},
        "sensors.noise_std": {"values": [0.0, 1e-4]},
    },
}


def sweep_spec(tmp_path: Path, sweep_section: dict = SWEEP, duration: float = 0.25) -> Path:
    data = yaml.safe_load((CONFIGS / "compare_setpoint.yaml").read_text())
    data["task"]["duration"] = duration
    data["sweep"] = sweep_section
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_samples_are_the_grid_times_the_draws_seeded(tmp_path: Path) -> None:
    plan = plan_sweep(load_spec(sweep_spec(tmp_path)))
    assert plan.size == 2 * 2 * 2
    assert [v["robot.payload.mass"] for v in plan.values] == [0.0] * 4 + [0.3] * 4  # the first key slowest
    assert [v["sensors.noise_std"] for v in plan.values] == [0.0, 0.0, 1e-4, 1e-4] * 2
    damping = [v["robot.scale.damping"] for v in plan.values]
    assert len({tuple(d) for d in damping}) == 8 and all(0.5 <= x <= 1.5 for d in damping for x in d)
    assert plan_sweep(load_spec(sweep_spec(tmp_path))).values == plan.values  # same seed, same draws
    assert [u.samples for u in plan.units] == [(0, 1, 2), (3, 4, 5), (6, 7)]
    assert plan.sample_spec(5).robot.payload.mass == 0.3


@pytest.mark.parametrize(
    ("vary", "message"),
    [
        ({"robot.weight": {"values": [1]}}, "sweep: sample 0 (robot.weight = 1): robot.weight: unknown key"),
        ({"controllers.lqr.gains.kp": {"values": [1]}}, "sweep.vary.controllers.lqr.gains.kp: no controller 'lqr'"),
        ({"task.duration": {"values": [-1]}}, "task.duration: expected a number > 0, got -1"),
        ({"robot.payload.mass": {"linspace": [0, 1, 3], "normal": [0, 1]}}, "give exactly one of values"),
        ({"task.q_d": {"values": [1], "scale": True}, "seed": {"values": [1]}}, None),
    ],
)
def test_a_bad_sweep_is_one_line_naming_the_field(tmp_path: Path, vary: dict, message: str | None) -> None:
    path = sweep_spec(tmp_path, {"vary": vary})
    if message is None:
        plan_sweep(load_spec(path))
        return
    with pytest.raises(SpecError) as info:
        plan_sweep(load_spec(path))
    assert message in str(info.value) and "\n" not in str(info.value)


def test_count_needs_something_random(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="sweep.count: 3 draws of nothing random"):
        plan_sweep(load_spec(sweep_spec(tmp_path, {"count": 3, "vary": {"seed": {"values": [1, 2]}}})))


def test_a_row_is_the_metrics_of_its_sample_run_alone(tmp_path: Path) -> None:
    result = sweep(sweep_spec(tmp_path), out=tmp_path / "s", outputs=False, workers=1)
    assert len(result.rows) == 8 * 3 and not result.interrupted
    for i in (0, 5, 7):
        alone = robotctl.run(result.plan.sample_spec(i), write=False).metrics
        mine = result.rows[result.rows["sample"] == i][list(alone.columns)].reset_index(drop=True)
        pd.testing.assert_frame_equal(alone, mine, check_dtype=False, rtol=0, atol=0)
    assert result.rows.loc[result.rows["sample"] == 7, "robot.scale.damping.elbow"].nunique() == 1


def test_workers_and_resume_give_identical_rows(tmp_path: Path) -> None:
    path = sweep_spec(tmp_path)
    one = sweep(path, out=tmp_path / "one", outputs=False, workers=1).rows
    two = sweep(path, out=tmp_path / "two", outputs=False, workers=2).rows
    pd.testing.assert_frame_equal(one, two)
    store.part_path(tmp_path / "two", 1).unlink()  # as if the sweep had been cut short there
    resumed = sweep(path, resume=tmp_path / "two", outputs=False, workers=1)
    assert resumed.facts["units_run_now"] == 1
    pd.testing.assert_frame_equal(one, resumed.rows)
    (tmp_path / "x").mkdir()
    other = sweep_spec(tmp_path / "x", duration=0.5)
    with pytest.raises(robotctl.errors.RobotctlError, match="the folder holds another sweep"):
        sweep(other, resume=tmp_path / "two", outputs=False)


def killed_on_unit_1(plan, unit):  # noqa: ANN001, ANN201 - a worker that dies there (out of memory, killed)
    if unit.index == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return run_unit(plan, unit)


@pytest.mark.processes
def test_a_killed_worker_keeps_the_finished_units_and_resume_runs_the_rest(tmp_path: Path, monkeypatch) -> None:
    from robotctl.sweep import driver
    from robotctl.sweep.driver import UnitsLost

    path = sweep_spec(tmp_path, duration=0.1)
    whole = sweep(path, out=tmp_path / "whole", outputs=False, workers=1).rows

    monkeypatch.setattr(driver, "run_unit", killed_on_unit_1)
    lost = r"a worker process died; \d+ units did not finish; the finished units are kept in .*cut"
    with pytest.raises(UnitsLost, match=lost):
        sweep(path, out=tmp_path / "cut", outputs=False, workers=2)
    assert 1 not in store.done_units(tmp_path / "cut")
    monkeypatch.undo()
    resumed = sweep(path, resume=tmp_path / "cut", outputs=False, workers=2)
    pd.testing.assert_frame_equal(resumed.rows, whole)


def test_the_best_and_worst_samples_are_recorded_and_their_metrics_are_their_rows(tmp_path: Path) -> None:
    result = sweep(sweep_spec(tmp_path, duration=0.1), out=tmp_path / "s", workers=1)
    rows = result.rows
    for label in ("pd", "asinh", "atanh"):
        mine = rows[rows["controller"] == label]
        for which, l2 in (("best", mine["l2_deg"].min()), ("worst", mine["l2_deg"].max())):
            folder = tmp_path / "s" / "recordings" / f"{label}-{which}"
            assert (folder / "run.rrd").stat().st_size > 0
            assert pd.read_csv(folder / "metrics.csv")["l2_deg"].iloc[0] == l2
    assert len(pd.read_csv(tmp_path / "s" / "rows.csv")) == len(rows)


def test_a_local_ray_gives_the_same_rows(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    path = sweep_spec(tmp_path, duration=0.1)
    local = sweep(path, out=tmp_path / "local", outputs=False, workers=1).rows
    on_ray = sweep(path, out=tmp_path / "ray", outputs=False, backend="ray", workers=2).rows
    pd.testing.assert_frame_equal(local, on_ray)


@pytest.mark.parametrize(
    ("config", "samples", "keys"),
    [
        ("robustness_payload.yaml", 21 * 20, ["robot.payload.mass", "robot.scale.damping", "robot.scale.frictionloss"]),
        ("robustness_noise_delay.yaml", 6 * 2 * 10, ["sensors.noise_std", "sim.delay_ticks", "sensors.noise_seed"]),
    ],
)
def test_the_shipped_studies_plan_what_their_comments_say(config: str, samples: int, keys: list[str]) -> None:
    plan = plan_sweep(load_spec(CONFIGS / config))
    assert plan.size == samples and [p.key for p in plan.parameters] == keys
    assert [c.name for c in plan.spec.controllers] == ["pd", "asinh", "atanh"]
    assert plan.sample_spec(0).task.duration == 5.0


def test_a_scale_on_every_controller_multiplies_each_ones_own_gains(tmp_path: Path) -> None:
    vary = {"controllers.*.gains.kp": {"values": [0.5, 2.0], "scale": True}}
    plan = plan_sweep(load_spec(sweep_spec(tmp_path, {"vary": vary})))
    own = {c.name: c.gains["kp"] for c in load_spec(CONFIGS / "compare_setpoint.yaml").controllers}
    for i, factor in enumerate([0.5, 2.0]):
        assert plan.values[i] == {"controllers.*.gains.kp": factor}  # the column holds the factor
        for c in plan.sample_spec(i).controllers:
            assert c.gains["kp"] == pytest.approx([factor * k for k in own[c.name]], rel=1e-15)
