"""Every table fits 80 columns: COLUMNS=80 runs of the commands print no truncated cell and no line wider.

The lines a command prints whole on purpose (a path, a command to copy, the check's one-line
summary) are the ones a terminal wraps itself; every other line fits.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

import robotctl
from robotctl.cli import app
from robotctl.cli.app import Column, table
from robotctl.cli.progress import LINE as PROGRESS_LINE

from .conftest import CONFIGS, short_spec_file

runner = CliRunner()

WHOLE = ("check: ", "run folder: ", "tuned spec: ", "sweep folder: ", "study folder: ", "statistics: ")
"""Lines printed whole on purpose (soft-wrapped: a terminal breaks them, robotctl does not)."""


def assert_fits(output: str, width: int = 80) -> None:
    assert "…" not in output, output  # rich's mark of a cell cut short
    for line in output.splitlines():
        if line.startswith(WHOLE) or PROGRESS_LINE.match(line):
            continue
        assert len(line.rstrip()) <= width, f"{len(line.rstrip())} columns: {line!r}\n{output}"


def at_80(args: list[str]) -> str:
    result = runner.invoke(app, args, env={"COLUMNS": "80"})
    assert result.exit_code in (0, 1), result.output
    return result.output


def test_run_of_the_first_papers_comparison_fits_80_columns(tmp_path: Path) -> None:
    output = at_80(["run", str(CONFIGS / "compare_setpoint.yaml"), "--out", str(tmp_path / "r"), "--no-rerun"])
    assert "not_settled" in output and "0.7162" in output  # the cells the issue saw cut: whole
    assert_fits(output)


def test_check_of_the_first_papers_comparison_fits_80_columns() -> None:
    output = at_80(["check", str(CONFIGS / "compare_setpoint.yaml")])
    assert "positive_gains" in output and "proportional_sampling" in output
    assert_fits(output)


def test_tune_sweep_ik_statistics_and_list_fit_80_columns(tmp_path: Path) -> None:
    no_files = {"timeseries": False, "rerun": False, "figures": False, "report": False}
    spec = short_spec_file(tmp_path, "compare_setpoint.yaml", duration=0.2, outputs=no_files)
    tiny = ["--population", "3", "--iterations", "1"]
    outputs = [
        at_80(["tune", str(spec), "-c", "asinh", *tiny, "--out", str(tmp_path / "t")]),
        at_80(["tune", str(spec), "-c", "asinh", "-m", "pso,ga", "--repeats", "2", *tiny, "-o", str(tmp_path / "s")]),
        at_80(["sweep", str(spec), "-V", "robot.payload.mass=[0, 0.1]", "--out", str(tmp_path / "w")]),
        at_80(["ik", "--target", "0.15", "0.10", "0.30", "--runs", "2", "-m", "ga,pso", "-O", "iterations=5"]),
        at_80(["list"]),
        at_80(["list", "--robot", "servo_arm_6dof"]),
    ]
    for output in outputs:
        assert_fits(output)


def test_a_cell_too_wide_for_the_terminal_wraps_and_is_never_cut() -> None:
    console = Console(width=40, record=True)
    columns = [Column("name", justify="left"), Column("value")]
    console.print(table(columns, [["a_label_far_longer_than_forty_columns_can_hold", "123456.789"]]))
    text = console.export_text()
    assert "…" not in text and all(len(line) <= 40 for line in text.splitlines())
    assert "123456.789" in text


def test_wide_shows_every_column_and_columns_is_honoured() -> None:
    args = ["check", str(CONFIGS / "compare_setpoint.yaml")]
    short = runner.invoke(app, args, env={"COLUMNS": "200"}).output
    wide = runner.invoke(app, [*args, "--wide"], env={"COLUMNS": "200"}).output
    assert "quantity" not in short and "quantity" in wide and "information" in wide
    assert max(len(line) for line in wide.splitlines() if "quantity" in line) > 80  # 200 columns were used
    narrow = runner.invoke(app, [*args, "--wide"], env={"COLUMNS": "60"}).output
    assert_fits(narrow, 60)


def test_the_run_table_shows_its_long_headers_and_the_status_with_wide() -> None:
    from robotctl.cli.run import metrics_table

    frame = robotctl.run(CONFIGS / "pd.yaml", write=False).metrics
    console = Console(width=200, record=True)
    console.print(metrics_table(frame, title="t", wide=True))
    wide = console.export_text()
    console.print(metrics_table(frame, title="t"))
    short = console.export_text()
    assert "L2 (deg)" in wide and "status" in wide
    assert "L2 (deg)" not in short and "status" not in short and "L2: L2 index (eq. 19), deg" in short


@pytest.mark.parametrize("columns", ["", "0", "wide"])
def test_without_a_usable_columns_piped_output_is_wide(columns: str, monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    from robotctl.cli.app import PIPED_WIDTH, console_width

    monkeypatch.setenv("COLUMNS", columns)
    assert console_width(sys.stdout) == PIPED_WIDTH or sys.stdout.isatty()
