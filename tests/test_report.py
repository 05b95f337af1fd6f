"""report.md and the paper table: the paper's numbers for its own experiments, and only for those."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest
import yaml

from robotctl import paper
from robotctl.report import REPORT_FILE, markdown_table, render_report
from robotctl.runner import run
from robotctl.spec import load_spec, spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def spec_data(name: str) -> dict:
    return yaml.safe_load((CONFIGS / f"{name}.yaml").read_text())


@pytest.mark.parametrize(
    ("config", "experiment"),
    [
        ("pd", paper.FIXED_SETPOINT),
        ("asinh", paper.FIXED_SETPOINT),
        ("atanh", paper.FIXED_SETPOINT),
        ("compare_setpoint", paper.FIXED_SETPOINT),
        ("random_setpoints", paper.RANDOM_SETPOINTS),
        ("pid_arm5", None),
    ],
)
def test_the_papers_configs_are_recognised(config, experiment):
    assert paper.recognise(load_spec(CONFIGS / f"{config}.yaml")) is experiment


def test_recognition_is_by_task_not_by_name():
    data = spec_data("asinh")
    data["name"] = "my_copy"
    assert paper.recognise(spec_from_dict(data)) is paper.FIXED_SETPOINT
    data["task"]["q_d"] = [0.5, 0.5, 0.5]
    assert paper.recognise(spec_from_dict(data)) is None
    data = spec_data("asinh")
    data["task"]["duration"] = 2.0
    assert paper.recognise(spec_from_dict(data)) is None
    data = spec_data("random_setpoints")
    data["task"]["count"] = 5
    assert paper.recognise(spec_from_dict(data)) is None


@pytest.fixture(scope="module")
def compare_run(tmp_path_factory):
    """The real 5 s comparison of the paper (fast: ~0.3 s), with the report only."""
    data = spec_data("compare_setpoint")
    data["outputs"] = {"rerun": False, "figures": False}
    spec = spec_from_dict(data, source=CONFIGS / "compare_setpoint.yaml")
    return run(spec, out=tmp_path_factory.mktemp("compare"))


def test_report_of_a_paper_experiment_holds_the_papers_numbers(compare_run):
    text = (compare_run.run_dir / REPORT_FILE).read_text()
    assert "## Against the paper" in text
    for number in ("10.728", "6.735", "19.59", "0.4448", "0.0206", "3.9668"):
        assert f"| {number} |" in text, number
    table = paper.comparison(compare_run.spec, compare_run.metrics, timeseries=compare_run.timeseries)
    assert table is not None
    row = table[(table["controller"] == "asinh") & (table["quantity"] == "L2 index (deg)")].iloc[0]
    l2 = compare_run.metrics.set_index("controller").loc["asinh", "l2_deg"]
    assert row["run"] == l2 and math.isclose(row["ratio"], l2 / 6.735)
    # the norm at the paper's time comes from the metrics column, the joints from the time series
    norm = table[(table["controller"] == "pd") & (table["quantity"] == "||q~(0.6 s)|| (deg)")].iloc[0]["run"]
    assert norm == compare_run.metrics.set_index("controller").loc["pd", "error_at_0.6s_deg"]
    joints = table[(table["controller"] == "pd") & table["quantity"].str.startswith("|q~")]["run"].to_numpy()
    assert math.isclose(math.sqrt((joints**2).sum()), norm, rel_tol=1e-12)
    assert (table["note"] == "").all()  # Table 2 gains, 2.5 ms: a reproduction


def test_report_sections(compare_run):
    text = (compare_run.run_dir / REPORT_FILE).read_text()
    for heading in ("# compare_setpoint", "## Spec", "## Results", "## Files"):
        assert heading in text
    assert "## Figures" not in text  # figures were off
    assert "[metrics.csv](metrics.csv)" in text
    assert "| pd | 19" in text or "| pd |" in text
    assert "kp = (40.107, 50.0383, 5.093)" in text


def test_report_links_the_figures(tmp_path):
    data = spec_data("asinh")
    data["task"]["duration"] = 0.3
    data["outputs"] = {"rerun": False}
    result = run(spec_from_dict(data), out=tmp_path)
    text = (result.run_dir / REPORT_FILE).read_text()
    for name in ("errors_asinh.png", "torques_asinh.png", "l2_index.png"):
        assert f"]({name})" in text
        assert (result.run_dir / name).is_file()
    assert "## Against the paper" not in text  # 0.3 s is not the paper's experiment


def test_other_runs_get_no_paper_numbers(tmp_path):
    data = spec_data("compare_setpoint")
    data["task"]["q_d"] = 0.5
    data["task"]["duration"] = 0.2
    data["outputs"] = {"rerun": False, "figures": False}
    result = run(spec_from_dict(data), out=tmp_path)
    text = (result.run_dir / REPORT_FILE).read_text()
    assert "Against the paper" not in text
    assert "10.728" not in text and "6.735" not in text


def _random_metrics(labels=("pd", "asinh", "atanh")) -> pd.DataFrame:
    same = {"l2_deg": 8.0, "final_error_deg": 0.5, "saturated_ticks": 0, "atanh_clipped_ticks": 0, "status": "ok"}
    rows = []
    for label in labels:
        rows += [{"controller": label, "segment": str(s), "t_start": 5.0 * s, **same} for s in range(20)]
        rows.append({"controller": label, "segment": "mean", "t_start": float("nan"), **same})
    return pd.DataFrame(rows)


def test_random_setpoints_report_uses_the_mean_rows():
    spec = load_spec(CONFIGS / "random_setpoints.yaml")
    metrics = _random_metrics()
    table = paper.comparison(spec, metrics)
    assert table is not None
    assert set(table["paper"]) == {0.63, 0.031, 4.93, 11.55, 7.14, 21.42}
    pd_l2 = table[(table["controller"] == "pd") & (table["quantity"] == "mean L2 index (deg)")].iloc[0]
    assert pd_l2["run"] == 8.0 and math.isclose(pd_l2["ratio"], 8.0 / 11.55)
    text = render_report(
        spec=spec,
        metrics=metrics,
        summary={"status": {"pd": "ok"}, "simulated_time_s": 100.0},
        joint_names=("base", "shoulder", "elbow"),
    )
    assert "Means over the 20 set-points" in text
    assert "<details>" in text
    for number in ("0.63", "0.031", "4.93", "11.55", "7.14", "21.42"):
        assert f"| {number} |" in text, number


def test_gains_other_than_table2_are_flagged():
    data = spec_data("asinh")
    data["controllers"][0]["gains"]["kp"] = [30.0, 60.0, 5.0]
    data["controllers"][0]["label"] = "asinh_tuned"
    spec = spec_from_dict(data)
    metrics = pd.DataFrame([{"controller": "asinh_tuned", "segment": "0", "l2_deg": 7.0, "error_at_0.8s_deg": 0.1}])
    table = paper.comparison(spec, metrics)
    assert table is not None and (table["controller"] == "asinh_tuned").all()
    assert (table["note"] == "gains differ from Table 2").all()
    assert paper.reference_l2(spec) == {"asinh_tuned": 6.735}


def test_markdown_table():
    text = markdown_table([("a|b", 1.23456789, float("nan"))], ["name", "x", "y"])
    lines = text.splitlines()
    assert lines[0] == "| name | x | y |"
    assert lines[1] == "| :--- | ---: | ---: |"
    assert lines[2] == "| a\\|b | 1.235 | – |"
