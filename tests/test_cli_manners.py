"""The CLI's manners: version and help, choices, --json and -q everywhere, and --out checked before any work."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.version import __version__

from .conftest import ROOT, short_spec_file

runner = CliRunner()

COMMANDS = ("run", "tune", "ik", "check", "list", "view", "sweep", "init")


def words(output: str) -> str:
    """Output with rich's box drawing and line wrapping taken out."""
    return " ".join(output.replace("│", " ").split())


def loaded_after(code: str, modules: list[str]) -> tuple[list[str], list[str]]:
    """Which of ``modules`` a fresh Python has loaded after running ``code``, and the lines ``code`` printed."""
    script = f"{code}\nimport json, sys\nprint(json.dumps([m for m in {modules!r} if m in sys.modules]))"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    *printed, loaded = out.strip().splitlines()
    return json.loads(loaded), printed


def test_the_command_line_starts_without_the_libraries_only_some_commands_need() -> None:
    """Loading every command (what ``robotctl --help`` and ``robotctl ik`` do before parsing) leaves the spec's
    models, pydantic, pandas, PyYAML and MuJoCo unloaded: each command loads what it uses when it runs."""
    heavy = ["robotctl.spec", "pydantic", "pandas", "yaml", "mujoco", "matplotlib"]
    assert loaded_after("import robotctl.cli", heavy) == ([], [])


PARSED_ALONE = {
    "run": ["asinh", "-o", "out", "-q"],
    "tune": ["asinh", "--method", "pso", "--iterations", "3", "--population", "4", "--backend", "local"],
    "sweep": ["asinh", "-V", "seed=[1, 2]", "--count", "2", "--workers", "1"],
    "check": ["asinh", "--json"],
    "view": ["x.rrd", "--port", "9000"],
    "list": ["--robot", "amiri_5dof"],
    "init": ["study"],
    "ik": ["--target", "0.1", "0.2", "0.3", "--seed", "1", "--tol", "1e-6", "--fix", "joint5=0"],
}
"""Arguments of every command, parsed in one process."""


def test_no_command_loads_pydantic_to_parse() -> None:
    """Every command parses its arguments (a spec, numbers, a choice, the defaults of the rest) before loading
    pydantic (typer would, for every option's value): a command loads it when it reads a spec."""
    code = (
        "from typer.main import get_command\nfrom robotctl.cli import app\ngroup = get_command(app)\n"
        f"for name, args in {PARSED_ALONE!r}.items():\n"
        "    group.commands[name].make_context(name, args)"
    )
    assert loaded_after(code, ["pydantic", "yaml", "robotctl.spec"]) == ([], [])


def test_ik_parses_and_solves_without_pydantic_or_pyyaml() -> None:
    """``robotctl ik`` reads every kind of option it has (numbers, three numbers, text, repeated text, a choice, a
    path) and solves one target with ``-m auto`` without loading pydantic or PyYAML (the arm's defaults file is
    flat), an optimiser (``auto`` has its own descents) or the results and resume modules (it writes no folder)."""
    args = ["ik", "--target", "0.15", "0.10", "0.30", "-m", "auto", "--seed", "3", "--tol", "1e-9", "--attempts", "2",
            "--fix", "joint5=1.57", "--near", "home", "--backend", "local", "--workers", "1", "-q"]  # fmt: skip
    code = f"from robotctl.cli import app\ntry: app({args!r})\nexcept SystemExit as exc: assert exc.code == 0, exc.code"
    optimisers = [f"robotctl.optim.{name}" for name in ("cmaes", "ga", "gso", "pso")]
    loaded, printed = loaded_after(code, ["pydantic", "yaml", *optimisers, "robotctl.results", "robotctl.resume"])
    assert loaded == [] and len(printed) == 1 and len(printed[0].split()) == 5  # the five angles


def test_version() -> None:
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output.strip() == f"robotctl {__version__}"


@pytest.mark.parametrize("command", [None, *COMMANDS])
def test_h_is_help_and_every_command_takes_q(command: str | None) -> None:
    args = [] if command is None else [command]
    short, long = runner.invoke(app, [*args, "-h"]), runner.invoke(app, [*args, "--help"])
    assert short.exit_code == long.exit_code == 0
    assert short.output == long.output and "Usage: robotctl" in short.output
    if command is not None:
        assert "--quiet" in short.output and "-q" in short.output


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["tune", "--population", "-1"], "'--population'"),
        (["view", "x.rrd", "--port", "70000"], "'--port'"),
        (["sweep", "asinh", "--backend", "slurm"], "'slurm'"),
        (["run"], "Missing argument"),
        (["nosuch"], "No such command 'nosuch'"),
    ],
)
def test_a_bad_option_is_one_error_line_as_a_bad_spec_is(args: list[str], said: str) -> None:
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and said in lines[0], result.output


def test_shell_completion_is_offered() -> None:
    assert "--install-completion" in runner.invoke(app, ["--help"]).output


@pytest.mark.parametrize("command", ["run", "tune", "list", "check", "ik", "sweep"])
def test_json_is_offered(command: str) -> None:
    assert "--json" in runner.invoke(app, [command, "--help"]).output


def test_list_help_says_everything_list_prints() -> None:
    rows = json.loads(runner.invoke(app, ["list", "--json"]).output)
    help_text = words(runner.invoke(app, ["list", "--help"]).output)
    kinds = {row["kind"] for row in rows}
    assert kinds == {"robot", "experiment", "controller", "task", "optimiser", "ik method"}
    for kind in kinds:
        assert kind.split()[0] in help_text.lower()  # "robots", "experiments", ..., "IK methods"
    names = {row["name"] for row in rows if row["kind"] == "experiment"}
    assert {"compare_setpoint", "asinh", "random_setpoints", "ik_targets"} <= names


def test_list_q_prints_kind_and_name_lines() -> None:
    result = runner.invoke(app, ["list", "-q"])
    assert result.exit_code == 0
    lines = result.output.splitlines()
    assert "robot\treyes_3dof" in lines and "experiment\tcompare_setpoint" in lines
    assert all(len(line.split("\t")) == 2 for line in lines)


def test_run_json_has_the_tables_facts(short_compare: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(short_compare), "--out", str(out), "--json", "--no-rerun"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    metrics = pd.read_csv(out / "metrics.csv")
    assert [row["controller"] for row in data["metrics"]] == list(metrics["controller"])
    assert [row["l2_deg"] for row in data["metrics"]] == list(metrics["l2_deg"])
    assert data["verdict"].keys() == data["status"].keys() == {"pd", "asinh", "atanh"}
    assert data["run_dir"] == str(out)


def test_run_q_prints_only_the_run_folder(short_compare: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(short_compare), "--out", str(out), "-q", "--no-rerun"])
    assert result.exit_code == 0
    assert result.output.strip() == f"run folder: {out}"


def test_tune_json_and_q(tmp_path: Path) -> None:
    spec = short_spec_file(tmp_path, "asinh.yaml", duration=0.25)
    budget = ["--population", "3", "--iterations", "1"]
    result = runner.invoke(app, ["tune", str(spec), *budget, "--out", str(tmp_path / "a"), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["tuned"]["fitness"] <= data["start"]["fitness"]
    assert set(data["tuned"]["gains"]) == {"kp", "kv"}
    assert Path(data["tuned_spec"]) == tmp_path / "a" / "tuned.yaml"
    quiet = runner.invoke(app, ["tune", str(spec), *budget, "--out", str(tmp_path / "b"), "-q"])
    assert quiet.exit_code == 0
    assert quiet.output.splitlines() == [
        f"tuned spec: {tmp_path / 'b' / 'tuned.yaml'}",
        f"run folder: {tmp_path / 'b'}",
    ]


def test_ik_q_prints_the_angles_alone() -> None:
    result = runner.invoke(app, ["ik", "--target", "0.15", "0.10", "0.30", "-q"])
    assert result.exit_code == 0
    angles = [float(v) for v in result.output.split()]
    assert len(angles) == 5 and angles[-1] == 1.57  # joint5 held at its default


def test_check_q_prints_one_line(short_compare: Path) -> None:
    result = runner.invoke(app, ["check", str(short_compare), "-q"])
    assert len(result.output.strip().splitlines()) == 1


# --- --out: found before any work, one line, exit 2 ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda d: d / "a_file", "a file is in the way (expected a folder)"),
        (lambda d: d / "a_file" / "below", "cannot create or write the folder"),
        (lambda d: Path("/proc/robotctl-x"), "cannot create or write the folder"),
        (lambda d: d / "full", "the folder already holds files; --force writes into it"),
    ],
)
def test_run_out_problems_are_one_line_and_exit_2(short_compare: Path, tmp_path: Path, make, expected: str) -> None:
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("mine")
    out = make(tmp_path)
    result = runner.invoke(app, ["run", str(short_compare), "--out", str(out)])
    assert result.exit_code == 2
    assert result.output.strip().startswith(f"error: --out {out}: {expected}")
    assert len(result.output.strip().splitlines()) == 1
    assert "check:" not in result.output  # found before the spec was built or checked
    assert (tmp_path / "full" / "keep.txt").read_text() == "mine"
    assert sorted(p.name for p in (tmp_path / "full").iterdir()) == ["keep.txt"]


def test_run_force_writes_into_a_folder_that_holds_files(short_compare: Path, tmp_path: Path) -> None:
    out = tmp_path / "full"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    result = runner.invoke(app, ["run", str(short_compare), "--out", str(out), "--force", "-q", "--no-rerun"])
    assert result.exit_code == 0
    assert (out / "metrics.csv").is_file() and (out / "keep.txt").read_text() == "mine"


def test_a_spec_outputs_dir_that_holds_files_is_refused_with_its_field(tmp_path: Path) -> None:
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "x").write_text("")
    spec = short_spec_file(tmp_path, "pd.yaml", outputs={"dir": "taken"})
    result = runner.invoke(app, ["run", str(spec)])
    assert result.exit_code == 2
    assert (
        words(result.output)
        == f"error: {spec}: outputs.dir {tmp_path / 'taken'}: the folder already holds files; --force writes into it"
    )


def test_tune_out_is_checked_before_the_first_rollout(tmp_path: Path) -> None:
    spec = short_spec_file(tmp_path, "asinh.yaml", duration=0.25)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    result = runner.invoke(app, ["tune", str(spec), "--out", str(tmp_path / "full")])
    assert result.exit_code == 2
    assert (
        words(result.output)
        == f"error: --out {tmp_path / 'full'}: the folder already holds files; --force writes into it"
    )


def test_ik_out_is_checked_before_any_solve(tmp_path: Path) -> None:
    targets = ["--targets", str(ROOT / "configs" / "table5_targets.yaml"), "--runs", "50"]
    result = runner.invoke(app, ["ik", *targets, "--out", "/proc/robotctl-z.csv"])
    assert result.exit_code == 2  # at once: 9 targets x 50 runs would take minutes
    assert result.output.strip().startswith("error: --out /proc/robotctl-z.csv: its folder: cannot create or write")
    (tmp_path / "stats.csv").write_text("old")
    result = runner.invoke(app, ["ik", *targets, "--out", str(tmp_path / "stats.csv")])
    assert result.exit_code == 2
    assert result.output.strip() == f"error: --out {tmp_path / 'stats.csv'}: the file exists; --force overwrites it"
    assert (tmp_path / "stats.csv").read_text() == "old"


def test_a_late_write_failure_leaves_no_half_written_file(tmp_path: Path) -> None:
    from robotctl.results import OutputError, write_atomic

    target = tmp_path / "table.csv"
    target.write_text("the old table")

    def half_then_fail(path: Path) -> None:
        path.write_text("half of the new")
        raise OSError(28, "No space left on device")

    with pytest.raises(OutputError, match="table.csv: cannot write it \\(No space left on device\\)"):
        write_atomic(target, half_then_fail)
    assert target.read_text() == "the old table"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]


# --- built-in experiments by name; the run folder's spec.yaml -----------------------------------------------------


def test_built_in_experiments_run_by_name_from_any_folder(tmp_path: Path, monkeypatch) -> None:
    from robotctl.errors import SpecError
    from robotctl.resources import CONFIGS_DIR, spec_path
    from robotctl.spec import load_spec

    monkeypatch.chdir(tmp_path)
    assert spec_path("compare_setpoint") == CONFIGS_DIR / "compare_setpoint.yaml"
    assert load_spec("compare_setpoint").name == "compare_setpoint"
    with pytest.raises(SpecError, match="compare: no such spec file, nor a built-in experiment; built-in: asinh, "):
        spec_path("compare")
    assert runner.invoke(app, ["check", "compare_setpoint", "-q"]).exit_code == 0


def test_the_run_folders_spec_has_every_default_and_runs_the_same(tmp_path: Path) -> None:
    spec = short_spec_file(tmp_path, "compare_setpoint.yaml")
    first, again = tmp_path / "first", tmp_path / "again"
    assert runner.invoke(app, ["run", str(spec), "--out", str(first), "-q", "--no-rerun"]).exit_code == 0
    written = yaml.safe_load((first / "spec.yaml").read_text())
    assert [c["label"] for c in written["controllers"]] == ["pd", "asinh", "atanh"]
    assert [c["gravity_compensation"] for c in written["controllers"]] == [True, True, True]
    assert written["robot"]["damping"] == [1.0, 1.0, 0.1] and len(written["sensors"]["encoder_counts"]) == 3
    assert runner.invoke(app, ["run", str(first / "spec.yaml"), "--out", str(again), "-q", "--no-rerun"]).exit_code == 0
    assert (first / "metrics.csv").read_bytes() == (again / "metrics.csv").read_bytes()


def test_the_readmes_results_folder_is_git_ignored() -> None:
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    ignored = subprocess.run(["git", "-C", str(ROOT), "check-ignore", "-q", "results/try1/metrics.csv"], check=False)
    assert ignored.returncode == 0


# --- the ik_waypoints table -----------------------------------------------------------------------------------------


def test_the_metrics_table_shows_cartesian_error_and_leaves_out_what_does_not_apply() -> None:
    from rich.console import Console

    from robotctl.cli.run import metrics_table

    frame = pd.DataFrame(
        {
            "controller": ["pid"] * 3,
            "segment": ["0", "1", "mean"],
            "l2_deg": [1.0, 2.0, 1.5],
            "final_error_deg": [0.1, 0.2, 0.15],
            "cartesian_error_m": [0.01, 0.03, 0.02],
            "max_cartesian_error_m": [float("nan"), float("nan"), 0.03],
            "saturated_ticks": [18292.0, 18292.0, 36584.0],
            "atanh_clipped_ticks": [0, 0, 0],
            "status": ["ok"] * 3,
            "verdict": ["saturated"] * 3,
        }
    )
    console = Console(width=200, record=True)
    console.print(metrics_table(frame, title="t", clipping=False, wide=True))
    text = console.export_text()
    assert "Cartesian (m)" in text and "max Cartesian (m)" in text and "0.02" in text
    assert "atanh clip" not in text
    assert "36584" in text and "e+04" not in text
    console.print(metrics_table(frame, title="t", clipping=True, wide=True))
    assert "atanh clip" in console.export_text()
    console.print(metrics_table(frame, title="t", clipping=True))
    short = " ".join(console.export_text().split())
    assert "cart: end effector to target at the end, m" in short and "clip: joint-ticks" in short


MANY_MISTAKES = (
    "name: x\nrobot: reyes_3dof\ntask: {kind: setpoint, q_d: [0.5, 0.5], duration: 1}\ncontrollers:\n"
    "  - kind: pd\n    gains: {kp: [40, 50, 5], kv: [-1, 31, 2.8]}\n    gravity_compensaton: true\n"
)


@pytest.mark.parametrize("command", ["run", "check", "tune", "sweep"])
def test_every_command_that_reads_a_spec_lists_all_its_problems_at_once(command: str, tmp_path: Path) -> None:
    path = tmp_path / "many.yaml"
    path.write_text(MANY_MISTAKES)
    result = runner.invoke(app, [command, str(path)])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert lines[0] == f"error: {path}: 3 problems"
    assert [line.split(":")[0].strip() for line in lines[1:]] == [
        "task.q_d",
        "controllers[0].gains",
        "controllers[0].gravity_compensaton",
    ]


def test_list_robot_knows_every_built_in_robot_by_name() -> None:
    from robotctl.robot import BUILTIN_ROBOTS

    assert {"reyes_3dof", "amiri_5dof", "servo_arm_6dof"} <= set(BUILTIN_ROBOTS)
    for name in BUILTIN_ROBOTS:
        result = runner.invoke(app, ["list", "--robot", name, "--json"])
        assert result.exit_code == 0, result.output
        assert json.loads(result.output)["robot"] == name


@pytest.mark.parametrize("command", COMMANDS)
def test_help_shows_its_placeholders_and_no_type_noise(command: str) -> None:
    """``<name>`` in a help text survives the markup; arguments read SPEC, flags show no ``<bool>``."""
    import re

    from typer.main import get_command

    cmd = get_command(app).commands[command]
    shown = runner.invoke(app, [command, "-h"], env={"COLUMNS": "250"}).output
    texts = [cmd.help or ""] + [p.help or "" for p in cmd.params]
    for placeholder in {t for text in texts for t in re.findall(r"<[a-z_]+>", text)}:
        assert placeholder in shown, placeholder
    assert "<bool>" not in shown
    usage = next(line for line in shown.splitlines() if "Usage:" in line)
    assert "{" not in usage and "}" not in usage
    for argument in (p for p in cmd.params if p.param_type_name == "argument"):
        assert argument.name.upper() in usage


def test_the_target_metavar_is_the_form_the_parser_takes() -> None:
    shown = runner.invoke(app, ["ik", "-h"], env={"COLUMNS": "250"}).output
    assert "--target X Y Z" in " ".join(shown.replace("│", " ").split())
    assert runner.invoke(app, ["ik", "--target", "0.15", "0.10", "0.30", "-q"]).exit_code == 0
    commas = runner.invoke(app, ["ik", "--target", "0.15,0.10,0.30"])
    assert commas.exit_code == 2
    assert commas.output.strip() == "error: Option '--target' requires 3 arguments. (`robotctl ik -h` for help)"


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (["ik", "--target", "1", "2", "nan"], "error: --target 1 2 nan: expected three finite numbers (x y z, m)"),
        (
            ["tune", "--workers", "0"],
            "error: Invalid value for '--workers': Input should be greater than or equal to 1 "
            "(`robotctl tune -h` for help)",
        ),
    ],
)
def test_bad_values_are_one_line_naming_the_flag_once(args: list[str], line: str) -> None:
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    assert result.output.strip() == line
