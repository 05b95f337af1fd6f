"""Shared fixtures: the repository's paths and shortened copies of the paper configs."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"

TABLE5 = {
    "A": (0.11, 0.25, 0.14),
    "B": (0.21, 0.32, 0.22),
    "C": (0.12, 0.14, 0.12),
    "D": (0.19, 0.14, 0.05),
    "E": (0.19, -0.10, 0.50),
    "F": (0.21, -0.16, 0.70),
    "G": (0.15, 0.10, 0.30),
    "H": (0.14, -0.11, 0.14),
    "I": (0.12, 0.15, 0.05),
}
"""The second paper's Table 5 target coordinates (world frame, m), the tests' oracle for the targets file."""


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
