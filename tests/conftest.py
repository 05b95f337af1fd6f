"""Shared fixtures: the repository's paths and shortened copies of the paper configs."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def short_spec_file(tmp_path: Path, config: str, *, duration: float = 0.5, **changes: object) -> Path:
    """Copy ``configs/<config>`` into ``tmp_path`` with a shorter task and optional top-level changes."""
    data = yaml.safe_load((CONFIGS / config).read_text())
    task = data["task"]
    if task["kind"] == "random_setpoints":
        task["count"], task["hold"] = 3, duration
    else:
        task["duration"] = duration
    data.update(changes)
    path = tmp_path / config
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture
def short_compare(tmp_path: Path) -> Path:
    """configs/compare_setpoint.yaml shortened to 0.5 s."""
    return short_spec_file(tmp_path, "compare_setpoint.yaml")
