"""The run folder: where one experiment's files go, and the tables written there.

A run folder holds ``spec.yaml`` (the resolved spec), ``metrics.csv``, ``timeseries.parquet``,
``summary.json`` and, for a ``cartesian`` task, ``cartesian_reference.parquet`` (the path and its
conversion to joint space); later stages add figures, the rerun recording and the report.
"""

from __future__ import annotations

import json
import math
import os
import platform
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robotctl.errors import RobotctlError
from robotctl.rotations import angle_between
from robotctl.version import __version__

if TYPE_CHECKING:
    import pandas as pd

    from robotctl.logs import Trajectory
    from robotctl.spec import Spec
    from robotctl.tasks import Schedule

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

TASK_SPACE_COLUMNS = {
    "x_ref.<axis>": "the end effector's reference position, x, y, z, m (world frame)",
    "x.<axis>": "its true position (forward kinematics of q_true), m",
    "position_error_m": "||x_ref - x||, m",
    "orientation_error_rad": "the angle between the reference orientation and the true one, rad (a held orientation)",
}
"""Columns ``timeseries.parquet`` adds for a ``cartesian`` task, with their units."""

CARTESIAN_REFERENCE_FILE = "cartesian_reference.parquet"
"""The run folder's file of a ``cartesian`` task's reference and its conversion to joint space."""

AXES = ("x", "y", "z")


class OutputError(RobotctlError):
    """A run folder or output file that cannot be written: ``path``, and why (``reason``).

    ``occupied``: the folder exists and already holds files (writing into it needs ``force``).
    """

    def __init__(self, path: Path, reason: str, *, occupied: bool = False) -> None:
        self.path, self.reason, self.occupied = path, reason, occupied
        super().__init__(f"{path}: {reason}")


def prepare_folder(path: str | Path, *, force: bool = False) -> Path:
    """``path`` ready to hold a run's files: created if missing, and written to once to be sure.

    :class:`OutputError` when a file is in the way, when the folder already holds files (unless
    ``force``), or when it cannot be created or written (no permission, a read-only or virtual
    file system such as ``/proc``).
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(p, "a file is in the way (expected a folder)")
    if p.is_dir() and not force and any(p.iterdir()):
        raise OutputError(p, "the folder already holds files", occupied=True)
    probe = p / ".robotctl-write-check"
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise OutputError(p, f"cannot create or write the folder ({exc.strerror or exc})") from None
    return p


@contextmanager
def reserved_folder(path: str | Path, *, force: bool = False) -> Iterator[Path]:
    """:func:`prepare_folder` for the work of the ``with`` block; undone if the block fails early.

    When the block raises, the folders that :func:`prepare_folder` created are removed again if they
    are still empty (a spec error found after the check leaves no empty run folder behind); a
    folder that holds anything is kept.
    """
    p = Path(path)
    missing = []  # innermost first
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    folder = prepare_folder(path, force=force)
    try:
        yield folder
    except BaseException:
        for level in missing:
            try:
                level.rmdir()  # only an empty folder goes
            except OSError:
                break
        raise


def prepare_file(path: str | Path, *, force: bool = False) -> Path:
    """``path`` ready to be written as a file (its folder created); :class:`OutputError` as :func:`prepare_folder`,
    and when the file exists (unless ``force``) or is a folder."""
    p = Path(path)
    if p.is_dir():
        raise OutputError(p, "a folder is in the way (expected a file)")
    if p.exists() and not force:
        raise OutputError(p, "the file exists", occupied=True)
    try:
        prepare_folder(p.parent, force=True)
    except OutputError as exc:
        raise OutputError(p, f"its folder: {exc.reason}") from None
    return p


def write_atomic(path: Path, write: Callable[[Path], object]) -> Path:
    """Write ``path`` by ``write(temporary)`` on a hidden sibling, then rename it into place.

    A failure half-way leaves no half-written file (and no temporary one); the old file, if any,
    stays until the new one is complete.
    """
    tmp = path.with_name(f".{path.name}.partial")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise OutputError(path, f"cannot write it ({exc.strerror or exc})") from None
    finally:
        _remove_quietly(tmp)
    return path


def _remove_quietly(path: Path) -> None:
    """Remove ``path`` if it is there; a failure to (a read-only folder) never hides the error being raised."""
    with suppress(OSError):
        path.unlink(missing_ok=True)


def new_folder(base: Path, out: str | Path | None = None, *, force: bool = False) -> Path:
    """Create and return ``out`` (:func:`prepare_folder`), or else ``base/<YYYYmmdd-HHMMSS>/`` (``-2`` ... if taken)."""
    if out is not None:
        return prepare_folder(out, force=force)
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    path, i = base / stamp, 1
    while path.exists():
        i += 1
        path = base / f"{stamp}-{i}"
    return prepare_folder(path)


def run_dir_of(spec: Spec, out: str | Path | None = None) -> Path | None:
    """Where a run of ``spec`` goes when told: ``out``, else the spec's ``outputs.dir``; None for a stamped folder."""
    if out is None and spec.outputs.dir is not None:
        return spec.resolve_path(spec.outputs.dir)
    return None if out is None else Path(out)


def new_run_dir(spec: Spec, out: str | Path | None = None, *, force: bool = False) -> Path:
    """Create the run folder: ``out``, the spec's ``outputs.dir``, or ``experiments/<name>/<stamp>/``."""
    return new_folder(EXPERIMENTS_DIR / spec.name, run_dir_of(spec, out), force=force)


def timeseries_frame(
    traj: Trajectory,
    schedule: Schedule,
    joint_names: tuple[str, ...],
    label: str,
    *,
    ee_pose: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
) -> pd.DataFrame:
    """A trajectory as a wide table: ``time``, ``controller``, ``segment``, ``lyapunov`` (V, J, nan when the law
    has none), ``lyapunov_rate`` (dV/dt by backward difference, J/s) and ``<quantity>.<joint>``; with ``ee_pose``
    (:func:`~robotctl.end_effector.ee_pose_function`) and a Cartesian path, the :data:`TASK_SPACE_COLUMNS`."""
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
    ref = schedule.cartesian_at(traj.time) if ee_pose is not None else None
    if ref is not None and ee_pose is not None:
        position, quat = ee_pose(traj.q_true)
        for i, axis in enumerate(AXES):
            columns[f"x_ref.{axis}"] = ref.position[:, i]
        for i, axis in enumerate(AXES):
            columns[f"x.{axis}"] = position[:, i]
        columns["position_error_m"] = np.linalg.norm(ref.position - position, axis=1)
        if ref.quat is not None:
            columns["orientation_error_rad"] = angle_between(ref.quat, quat)
    return pd.DataFrame(columns, copy=False)  # the columns are the trajectory's own arrays: its logs held once


def cartesian_reference_frame(schedule: Schedule, control_dt: float, joint_names: tuple[str, ...]) -> pd.DataFrame:
    """A ``cartesian`` task's reference at every control tick and its IK conversion (``cartesian_reference.parquet``).

    Columns: ``time`` (s), ``segment``; the end effector's reference ``x``, ``y``, ``z`` (m), ``qw``, ``qx``,
    ``qy``, ``qz`` (a held orientation only), its velocity ``vx``, ``vy``, ``vz`` (m/s), ``wx``, ``wy``, ``wz``
    (rad/s) and acceleration ``ax`` ... ``az`` (m/s^2), ``alphax`` ... ``alphaz`` (rad/s^2); per joint the
    joint reference ``q_ref.<joint>`` (rad), ``qdot_ref.<joint>`` (rad/s), ``qddot_ref.<joint>`` (rad/s^2);
    and per sample ``ik_residual_m`` (the end effector's distance from the sample at the joint reference),
    ``ik_residual_rad`` (its orientation error) and ``reached`` (within tolerance, collision-free).
    """
    import pandas as pd

    conversion, reference = schedule.conversion, schedule.cartesian_reference(control_dt)
    if conversion is None or reference is None:
        raise RobotctlError("only a cartesian task's schedule has a Cartesian reference and its conversion")
    t = schedule.sample_times(control_dt)
    columns: dict[str, Any] = {"time": t, "segment": schedule.segment_index(t).astype(np.int32)}
    for i, axis in enumerate(AXES):
        columns[axis] = reference.position[:, i]
    if reference.quat is not None:
        for i, part in enumerate(("qw", "qx", "qy", "qz")):
            columns[part] = reference.quat[:, i]
    for prefix, values in (("v", reference.velocity[:, :3]), ("w", reference.velocity[:, 3:])):
        for i, axis in enumerate(AXES):
            columns[f"{prefix}{axis}"] = values[:, i]
    for prefix, values in (("a", reference.acceleration[:, :3]), ("alpha", reference.acceleration[:, 3:])):
        for i, axis in enumerate(AXES):
            columns[f"{prefix}{axis}"] = values[:, i]
    motion = conversion.motion
    for quantity, values in (("q_ref", motion.q), ("qdot_ref", motion.qdot), ("qddot_ref", motion.qddot)):
        for j, name in enumerate(joint_names):
            columns[f"{quantity}.{name}"] = values[:, j]
    columns["ik_residual_m"] = conversion.residual_m
    if conversion.residual_rad is not None:
        columns["ik_residual_rad"] = conversion.residual_rad
    columns["reached"] = conversion.reached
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
    cartesian: pd.DataFrame | None = None,
) -> None:
    """Write ``spec.yaml``, ``metrics.csv``, ``timeseries.parquet`` and :data:`CARTESIAN_REFERENCE_FILE` (if given)
    and ``summary.json``, each atomically."""
    write_atomic(run_dir / "spec.yaml", lambda p: p.write_text(spec.to_yaml()))
    write_atomic(run_dir / "metrics.csv", lambda p: metrics.to_csv(p, index=False))
    if timeseries is not None:
        write_atomic(run_dir / "timeseries.parquet", lambda p: write_parquet(timeseries, p))
    if cartesian is not None:
        write_atomic(run_dir / CARTESIAN_REFERENCE_FILE, lambda p: write_parquet(cartesian, p))
    if timeseries is not None or cartesian is not None:
        release_arrow_memory()
    write_json(run_dir / "summary.json", summary)


PARQUET_ROWS = 65_536
"""Rows of a frame converted to Arrow and written at a time (:func:`write_parquet`): 164 s of control at 2.5 ms."""


def write_parquet(frame: pd.DataFrame, path: Path) -> None:
    """``frame.to_parquet(path, index=False)``, the same file to the byte for up to :data:`PARQUET_ROWS` rows;
    a longer frame is converted and written :data:`PARQUET_ROWS` rows at a time, one row group each, so that
    Arrow's copy is of one slice, not the whole frame (108 MB of a 600 s run at 400 Hz). It reads back the same."""
    if len(frame) <= PARQUET_ROWS:
        frame.to_parquet(path, index=False)
        return
    import pyarrow as pa
    import pyarrow.parquet as pq

    first = pa.Table.from_pandas(frame.iloc[:PARQUET_ROWS], preserve_index=False)
    with pq.ParquetWriter(path, first.schema, compression="snappy") as writer:  # pandas' compression
        writer.write_table(first)
        del first
        for start in range(PARQUET_ROWS, len(frame), PARQUET_ROWS):
            part = frame.iloc[start : start + PARQUET_ROWS]
            writer.write_table(pa.Table.from_pandas(part, schema=writer.schema, preserve_index=False))


def release_arrow_memory() -> None:
    """Hand back to the system the memory pyarrow's pool kept after writing a table (``to_parquet`` copies the
    frame into Arrow's memory; its pool keeps the pages once the table is freed, and what is drawn after it,
    the figures and the report, would add to them: 120 MB of a 600 s run at 400 Hz)."""
    import pyarrow

    pyarrow.default_memory_pool().release_unused()


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented JSON (:func:`jsonable`), atomically."""
    text = json.dumps(jsonable(data), indent=2) + "\n"
    write_atomic(path, lambda p: p.write_text(text))


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python values, paths as strings, NaN and infinities as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value
