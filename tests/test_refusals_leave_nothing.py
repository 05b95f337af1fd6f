"""Every command refused before it works leaves no folder or file: each case, one line, exit code 2, nothing made."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from robotctl.cli import app

from .conftest import CONFIGS
from .refusals import assert_refused

runner = CliRunner()


def bad_spec(tmp_path: Path, **changes: object) -> str:
    data = yaml.safe_load((CONFIGS / "pd.yaml").read_text())
    for key, value in changes.items():
        section, _, field = key.partition(".")
        if field:
            data.setdefault(section, {})[field] = value
        else:
            data[section] = value
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


CASES = {
    "run: gains of the wrong length": (
        lambda t: ["run", bad_spec(t, controllers=[{"kind": "pd", "gains": {"kp": [1, 2], "kv": 1}}])],
        "controllers[0].gains.kp: expected 3 values",
    ),
    "run: an unknown law": (
        lambda t: ["run", bad_spec(t, controllers=[{"kind": "nosuch", "gains": {"kp": 1}}])],
        "unknown controller 'nosuch'",
    ),
    "tune: bounds of a gain the law lacks": (
        lambda t: ["tune", bad_spec(t, tune={"bounds": {"kq": [1, 2]}})],
        "tune.bounds: pd has no gain 'kq'",
    ),
    "tune: a study of an unknown method": (
        lambda t: ["tune", str(CONFIGS / "pd.yaml"), "--method", "pso,nosuch"],
        "unknown optimiser 'nosuch'",
    ),
    "sweep: a key that names no field": (
        lambda t: ["sweep", str(CONFIGS / "pd.yaml"), "-V", "controllers.nosuch.gains.kp=[1, 2]"],
        "--vary controllers.nosuch.gains.kp: no controller 'nosuch'",
    ),
    "ik: an option no method takes": (
        lambda t: ["ik", "--targets", str(CONFIGS / "table5_targets.yaml"), "--runs", "2", "--option", "nosuch=1"],
        "--option 'nosuch' is an option of none of gso",
    ),
    "ik: a joint the robot lacks": (
        lambda t: ["ik", "--targets", str(CONFIGS / "table5_targets.yaml"), "--runs", "2", "--fix", "joint9=1"],
        "unknown joint 'joint9'",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_refusal_before_work_leaves_nothing(tmp_path: Path, case: str, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    args, says = CASES[case]
    command = args(tmp_path)
    out = tmp_path / "new" / ("stats.csv" if command[0] == "ik" else "folder")
    assert_refused(runner.invoke(app, [*command, "-o", str(out)]), says=says, absent=[tmp_path / "new"])
    assert_refused(runner.invoke(app, command), says=says, absent=[tmp_path / "experiments"])
