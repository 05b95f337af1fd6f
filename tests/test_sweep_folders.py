"""A sweep's folder is made only once everything is checked, and `--resume` checks the folder it continues.

Every refusal is one line, exit code 2, and leaves nothing behind (no folder) or rewrites nothing (a
resumed folder's files keep their bytes); a damaged or foreign file is named with the command to start over.
"""

from __future__ import annotations

import errno
import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.results import OutputError, write_atomic
from robotctl.sweep import store
from robotctl.sweep.plan import MAX_SAMPLES

from .conftest import CONFIGS
from .refusals import assert_refused

runner = CliRunner()


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A spec of 4 samples in 4 units and its finished sweep folder (the original every test copies)."""
    tmp = tmp_path_factory.mktemp("sweep")
    spec = tmp / "spec.yaml"
    spec.write_text(
        yaml.safe_dump(
            {
                "name": "folders",
                "robot": "reyes_3dof",
                "task": {"kind": "setpoint", "q0": 0, "q_d": 0.3, "duration": 0.05},
                "controllers": [{"kind": "pd", "label": "mine", "gains": {"kp": 40.0, "kv": 20.0}}],
                "sweep": {"vary": {"robot.payload.mass": {"values": [0, 0.1, 0.2, 0.3]}}, "batch": 1, "record": False},
            }
        )
    )
    folder = tmp / "done"
    result = runner.invoke(app, ["sweep", str(spec), "-o", str(folder), "--workers", "1", "-q"])
    assert result.exit_code == 0, result.output
    return spec, folder


def copied(finished: tuple[Path, Path], tmp_path: Path) -> tuple[Path, Path, dict[str, bytes]]:
    spec, original = finished
    folder = tmp_path / "copy"
    shutil.copytree(original, folder)
    return spec, folder, {}


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def resume(spec: Path, folder: Path):  # noqa: ANN201 - click's Result
    return runner.invoke(app, ["sweep", str(spec), "--resume", str(folder), "--workers", "1", "-q"])


PARTS = "sweep.parquet"


def truncate(path: Path, size: int = 60) -> None:
    path.write_bytes(path.read_bytes()[:size])


DAMAGE = {
    "truncated plan.json": (lambda f: truncate(f / "plan.json"), "plan.json is damaged: JSONDecodeError"),
    "plan.json of another schema": (
        lambda f: (f / "plan.json").write_text('{"fingerprint": 7}'),
        "plan.json is damaged: fingerprint: expected str, got 7",
    ),
    "truncated part": (
        lambda f: truncate(f / PARTS / "part-00001.parquet"),
        f"{PARTS}/part-00001.parquet: cannot be read (ArrowInvalid: ",
    ),
    "stray part": (
        lambda f: shutil.copy(f / PARTS / "part-00001.parquet", f / PARTS / "part-abc.parquet"),
        f"{PARTS}/part-abc.parquet: not a part file of a sweep (part-NNNNN.parquet)",
    ),
    "part of another unit": (
        lambda f: shutil.copy(f / PARTS / "part-00001.parquet", f / PARTS / "part-00002.parquet"),
        f"{PARTS}/part-00002.parquet: holds rows of unit 1, not 2 (a copied or foreign file); remove it to run unit 2 "
        "again",
    ),
    "part of a unit the plan lacks": (
        lambda f: shutil.copy(f / PARTS / "part-00001.parquet", f / PARTS / "part-00007.parquet"),
        f"{PARTS}/part-00007.parquet: unit 7, but the plan has units 0 to 3",
    ),
    "a row twice": (
        lambda f: pd.concat([pd.read_parquet(p := f / PARTS / "part-00003.parquet")] * 2).to_parquet(p, index=False),
        f"{PARTS}/part-00003.parquet: holds a row twice; remove it to run unit 3 again",
    ),
}


@pytest.mark.parametrize("case", sorted(DAMAGE))
def test_a_damaged_folder_is_named_with_the_command_to_start_over_and_nothing_is_rewritten(
    finished: tuple[Path, Path], tmp_path: Path, case: str
) -> None:
    spec, folder, _ = copied(finished, tmp_path)
    damage, says = DAMAGE[case]
    damage(folder)
    before = snapshot(folder)
    result = resume(spec, folder)
    assert_refused(result, says=says)
    assert result.stderr.startswith(f"error: --resume {folder}: ")
    assert f"to start over there: robotctl sweep {spec} --backend local --workers 1 --out {folder} --force" in (
        result.stderr
    )
    assert snapshot(folder) == before  # rows.csv, summary.csv, the parts: every byte as it was


def test_starting_over_with_force_replaces_the_damaged_parts(finished: tuple[Path, Path], tmp_path: Path) -> None:
    spec, folder, _ = copied(finished, tmp_path)
    shutil.copy(folder / PARTS / "part-00001.parquet", folder / PARTS / "part-00002.parquet")
    again = runner.invoke(app, ["sweep", str(spec), "--out", str(folder), "--force", "--workers", "1", "-q"])
    assert again.exit_code == 0, again.output
    pd.testing.assert_frame_equal(store.read_rows(folder), store.read_rows(finished[1]))


def test_a_removed_part_is_run_again_on_resume(finished: tuple[Path, Path], tmp_path: Path) -> None:
    spec, folder, _ = copied(finished, tmp_path)
    (folder / PARTS / "part-00002.parquet").unlink()
    result = runner.invoke(app, ["sweep", str(spec), "--resume", str(folder), "--workers", "1", "--json"])
    assert result.exit_code == 0, result.output
    pd.testing.assert_frame_equal(store.read_rows(folder), store.read_rows(finished[1]))


def test_a_folder_that_is_not_a_sweep_or_another_sweep_is_refused_without_a_start_over(
    finished: tuple[Path, Path], tmp_path: Path
) -> None:
    spec, original = finished
    result = resume(spec, tmp_path)
    assert_refused(result, says="not a sweep folder (no plan.json)")
    assert result.stderr == f"error: --resume {tmp_path}: not a sweep folder (no plan.json)\n"
    result = resume(spec, tmp_path / "nowhere")
    assert_refused(result, says="no such folder")
    assert result.stderr == f"error: --resume {tmp_path / 'nowhere'}: no such folder\n"
    other = tmp_path / "other.yaml"
    data = yaml.safe_load(spec.read_text())
    data["sweep"]["vary"]["robot.payload.mass"]["values"][-1] = 0.4
    other.write_text(yaml.safe_dump(data))
    result = resume(other, original)
    assert_refused(result, says="the folder holds another sweep")
    assert "start over there" not in result.stderr


def test_rows_are_read_in_unit_order_whatever_order_the_files_were_written_in(tmp_path: Path) -> None:
    (tmp_path / PARTS).mkdir()
    order = [7, 2, 15, 0, 11, 4, 19, 9, 13, 1, 17, 6, 3, 18, 10, 5, 14, 8, 16, 12]
    for unit in order:  # neither creation order nor its reverse nor a hash order is unit order
        store.write_unit(tmp_path, unit, pd.DataFrame({"sample": [unit], "unit": [unit], "x": [float(unit)]}))
    assert store.read_rows(tmp_path)["unit"].tolist() == list(range(20))


def test_a_write_that_fails_names_the_file_even_when_the_cleanup_fails_too(tmp_path: Path, monkeypatch) -> None:
    """A read-only file system refuses the write and the removal of the temporary: the write's error is the one said."""

    def refuse(*args: object, **kwargs: object) -> None:
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(Path, "unlink", refuse)
    with pytest.raises(OutputError, match=r"rows.csv: cannot write it \(Read-only file system\)"):
        write_atomic(tmp_path / "rows.csv", refuse)


def test_resuming_a_folder_that_cannot_be_written_is_one_line(
    finished: tuple[Path, Path], tmp_path: Path, monkeypatch
) -> None:
    spec, folder, _ = copied(finished, tmp_path)
    (folder / PARTS / "part-00002.parquet").unlink()
    real = Path.write_bytes

    def read_only(path: Path, data: bytes) -> int:
        if folder in path.parents:
            raise OSError(errno.EROFS, "Read-only file system")
        return real(path, data)

    monkeypatch.setattr(Path, "write_bytes", read_only)
    before = snapshot(folder)
    result = resume(spec, folder)
    assert_refused(result, says=f"{PARTS}: cannot create or write the folder (Read-only file system)")
    assert snapshot(folder) == before


SWEEP_REFUSALS = {
    "a model per sample whose gains do not fit": (
        ["-V", "robot.model=[reyes_3dof, amiri_5dof]"],
        "sweep: sample 1 (robot.model = 'amiri_5dof'): controllers[0].gains.kp: expected 5 values",
    ),
    "a payload site the robot lacks": (
        ["-V", "robot.payload={values: [{mass: 0.1, site: nosuch}]}"],
        "robot.payload.site: robot 'reyes_3dof' has no site named 'nosuch'; its sites: end_effector",
    ),
    "a model variant MuJoCo cannot compile": (
        ["-V", "robot.scale.mass=[1, 0]"],
        "sweep: sample 1 (robot.scale.mass = 0.0): robot 'reyes_3dof': a variant does not compile",
    ),
    "a set-point at a keyframe the robot lacks": (
        ["-V", "task.q_d=[0.5, upright]"],
        "sweep: sample 1 (task.q_d = 'upright'): task.q_d: unknown keyframe of robot 'reyes_3dof' 'upright'",
    ),
    "a linspace of a billion values": (
        ["-V", "robot.payload.mass={linspace: [0, 1, 1000000000]}"],
        f"sweep.vary.robot.payload.mass: linspace: 1,000,000,000 values; a sweep has at most {MAX_SAMPLES:,} samples",
    ),
    "a billion draws": (
        ["-V", "robot.payload.mass={uniform: [0, 1]}", "--count", "1000000000"],
        f"sweep: 1,000,000,000 samples (1 grid points x 1,000,000,000 draws each); a sweep has at most {MAX_SAMPLES:,}",
    ),
    "a grid whose product is too large": (
        ["-V", "seed={linspace: [0, 1, 1000]}", "-V", "robot.payload.mass={linspace: [0, 1, 1000]}"],
        "sweep: 1,000,000 samples (1,000 x 1,000 grid points x 1 draws each)",
    ),
}


@pytest.mark.parametrize("case", sorted(SWEEP_REFUSALS))
def test_a_sweep_refused_before_it_runs_leaves_no_folder(tmp_path: Path, case: str, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    options, says = SWEEP_REFUSALS[case]
    out = tmp_path / "sw"
    result = runner.invoke(app, ["sweep", str(CONFIGS / "pd.yaml"), *options, "-o", str(out)])
    assert_refused(result, says=says, absent=[out, tmp_path / "experiments"])
    result = runner.invoke(app, ["sweep", str(CONFIGS / "pd.yaml"), *options])  # the default folder neither
    assert_refused(result, says=says, absent=[tmp_path / "experiments"])


def test_planning_a_large_sweep_shows_progress_as_plain_lines(monkeypatch, capsys) -> None:
    from robotctl.cli import sweep as command
    from robotctl.sweep.plan import with_sweep_settings

    monkeypatch.setattr(command, "PLANNING_PROGRESS", 100)  # what 1,000 samples would show, on 150
    spec = with_sweep_settings(
        str(CONFIGS / "pd.yaml"), vary={"sensors.noise_std": {"uniform": [0, 1e-3]}}, count=150, seed=0
    )
    plan = command._plan(spec, quiet=False)  # stderr is not a terminal here: plain lines
    assert plan.size == 150
    assert capsys.readouterr().err.splitlines()[0] == "planning: checking the specs: 100/150 (67 %)"
