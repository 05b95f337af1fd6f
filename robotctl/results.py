"""The run folder: where one experiment's files go, and the tables written there.

A run folder holds ``spec.yaml`` (the resolved spec), ``metrics.csv``, ``timeseries.parquet`` and
``summary.json``; later stages add figures, the rerun recording and the report.
"""

from __future__ import annotations

import json
import platform
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robotctl.spec import Spec
from robotctl.tasks import Schedule
from robotctl.trajectory import Trajectory
from robotctl.version import __version__

if TYPE_CHECKING:
    import pandas as pd

EXPERIMENTS_DIR = Path("experiments")
"""Default parent of run folders, relative to the working directory."""

TIMESERIES_QUANTITIES = {
    "q_ref": "reference position, rad",
    "q_meas": "measured (encoder) position, rad",
    "q_true": "true position, rad",
    "qdot_true": "true velocity, rad/s",
    "error_deg": "position error q_ref - q_true, deg",
    "qdot_est": "estimated velocity (backward difference), rad/s",
    "tau_cmd": "commanded torque, Nm",
    "tau_applied": "applied torque after clipping, Nm",
}
"""Per-joint columns of ``timeseries.parquet``: ``<quantity>.<joint>``, with their units."""


def new_folder(base: Path, out: str | Path | None = None) -> Path:
    """Create and return ``out``, or else ``base/<YYYYmmdd-HHMMSS>/`` (``-2``, ``-3``... if taken)."""
    if out is None:
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
        path, i = base / stamp, 1
        while path.exists():
            i += 1
            path = base / f"{stamp}-{i}"
    else:
        path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    return path


def new_run_dir(spec: Spec, out: str | Path | None = None) -> Path:
    """Create the run folder: ``out``, the spec's ``outputs.dir``, or ``experiments/<name>/<stamp>/``."""
    if out is None and spec.outputs.dir is not None:
        out = spec.resolve_path(spec.outputs.dir)
    return new_folder(EXPERIMENTS_DIR / spec.name, out)


def timeseries_frame(traj: Trajectory, schedule: Schedule, joint_names: tuple[str, ...], label: str) -> pd.DataFrame:
    """A trajectory as a wide table: ``time``, ``controller``, ``segment``, ``lyapunov`` (V, J, nan when the law
    has none), ``lyapunov_rate`` (dV/dt by backward difference, J/s) and ``<quantity>.<joint>``."""
    import pandas as pd

    lyapunov = traj.lyapunov if traj.lyapunov is not None else np.full(len(traj.time), np.nan)
    rate = np.zeros_like(lyapunov)
    if len(traj.time) > 1:
        rate[1:] = np.diff(lyapunov) / np.diff(traj.time)

    columns: dict[str, Any] = {
        "time": traj.time,
        "controller": pd.Categorical([label] * len(traj.time)),
        "segment": schedule.segment_index(traj.time).astype(np.int32),
        "lyapunov": lyapunov,
        "lyapunov_rate": rate if traj.lyapunov is not None else lyapunov,
    }
    arrays = {
        "q_ref": traj.q_ref,
        "q_meas": traj.q_meas,
        "q_true": traj.q_true,
        "qdot_true": traj.qdot_true,
        "error_deg": np.degrees(traj.error),
        "qdot_est": traj.qdot_est,
        "tau_cmd": traj.tau_cmd,
        "tau_applied": traj.tau_applied,
    }
    for quantity, values in arrays.items():
        for j, name in enumerate(joint_names):
            columns[f"{quantity}.{name}"] = values[:, j]
    return pd.DataFrame(columns)


def versions() -> dict[str, str]:
    """Versions of what produced the numbers."""
    import mujoco

    return {
        "robotctl": __version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def write_tables(
    run_dir: Path,
    *,
    spec: Spec,
    metrics: pd.DataFrame,
    timeseries: pd.DataFrame | None,
    summary: dict[str, Any],
) -> None:
    """Write ``spec.yaml``, ``metrics.csv``, ``timeseries.parquet`` (if given) and ``summary.json``."""
    (run_dir / "spec.yaml").write_text(spec.to_yaml())
    metrics.to_csv(run_dir / "metrics.csv", index=False)
    if timeseries is not None:
        timeseries.to_parquet(run_dir / "timeseries.parquet", index=False)
    write_json(run_dir / "summary.json", summary)


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented JSON; numpy scalars and arrays and paths are converted."""
    path.write_text(json.dumps(data, indent=2, default=_jsonable) + "\n")


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
