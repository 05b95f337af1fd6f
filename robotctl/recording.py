"""The rerun recording of a run: ``run.rrd``, the arm in 3D beside its errors and torques.

Everything is logged column-wise (``send_columns``) on one timeline, :data:`TIMELINE` (``sim_time``,
a duration in seconds), into a per-run :class:`rerun.RecordingStream` (never the global one).

Entity paths (``<c>`` = controller label, ``<j>`` = joint name, ``<b>`` = body, ``<g>`` = geom):

- ``/<c>/joint/<j>/q_ref``: reference, rad; logged only where it changes (plus the first and last
  sample) and drawn as a step, so its latest-at value at every sample equals the time series';
- ``/<c>/joint/<j>/q_meas``: measured (encoder) position, rad, every control tick;
- ``/<c>/joint/<j>/error_deg``: position error q_ref - q_true, deg, every control tick;
- ``/<c>/joint/<j>/tau_applied``: applied torque after clipping, Nm, every control tick, drawn with
  min-max aggregation (:data:`TORQUE_AGGREGATION`);
- ``/<c>/joint/<j>/tau_cmd``: commanded torque, Nm, drawn as points and logged only at the ticks where
  it was clipped; at every other tick it equals ``tau_applied`` (so nothing is lost);
- ``/robot/joint/<j>/tau_limit``: the actuator limit, +limit and -limit, at the first and last time,
  each line named with its value (``+60 Nm limit``);
- ``/<c>/lyapunov``: the run's Lyapunov function V (J, :mod:`robotctl.analysis.lyapunov`), every
  control tick, for the laws that have one;
- ``/<c>/arm/<b>``: world pose of each body (static for bodies welded to the world), from
  ``mujoco.mj_kinematics`` at q_true, at most :data:`POSE_RATE_HZ` (always the last sample too);
- ``/<c>/arm/<b>/<g>``: each visible MJCF geom (box, capsule, cylinder, sphere, ellipsoid, mesh) as
  a static shape with its pose in the body, tinted with the controller's colour;
- ``/<c>/arm/end_effector_path``: the end effector's path (static line strip);
- ``/targets``: Cartesian target points (:func:`log_targets`, e.g. IK targets); ``/spec``: the spec;
- ``/reference/path``: the end effector's reference path of a ``cartesian`` task (static line strip,
  :func:`log_reference_path`), beside which each controller's ``end_effector_path`` shows what it traced.

Why this split: a row costs ~14 bytes of row id and time on top of its value, so the 100 s, three
controller random set-point run would be ~50 MB if everything went in at every tick. Logging the
reference only where it changes and the commanded torque only where it differs from the applied one
is lossless; the body poses, which only animate the 3D view, are sampled at 50 Hz (every 8th tick
at 2.5 ms), which keeps that run near 26 MB.

The default blueprint puts the 3D view beside one error plot per joint (all controllers overlaid)
and one torque plot per joint (applied, clipped commands, limits; its title gives the limit), with
positions on a second tab.
"""

from __future__ import annotations

import ctypes
import ipaddress
import json
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from robotctl.errors import RobotctlError
from robotctl.logs import Trajectory
from robotctl.plots import controller_rgb
from robotctl.robot import Robot

TIMELINE = "sim_time"
"""The one timeline of every recording: simulated time, a duration in seconds."""

APPLICATION_ID = "robotctl"
"""Application id of the recordings (the viewer groups recordings by it)."""

RECORDING_FILE = "run.rrd"
"""File name of the recording in a run folder."""

POSE_RATE_HZ = 50.0
"""Highest rate at which body poses are logged (they only animate the 3D view)."""

LIMIT_GREY = (130, 130, 130)

TORQUE_AGGREGATION = rr.components.AggregationPolicy.MinMax
"""How a torque plot draws many ticks in one pixel column: their minimum and maximum, so a torque that
chatters from tick to tick (atanh at its limits) shows its whole swing instead of a smooth average."""

_VISIBLE_GROUPS = 3  # MuJoCo's viewer shows geom groups 0, 1 and 2 by default; 3+ are collision / hidden
_DRAWABLE = {
    int(mujoco.mjtGeom.mjGEOM_SPHERE),
    int(mujoco.mjtGeom.mjGEOM_CAPSULE),
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID),
    int(mujoco.mjtGeom.mjGEOM_CYLINDER),
    int(mujoco.mjtGeom.mjGEOM_BOX),
    int(mujoco.mjtGeom.mjGEOM_MESH),
}


SEND_ROWS = 20_000
"""Rows of a series sent to the recording at a time (50 s of control at 2.5 ms). Sending a 600 s run's series whole
made rerun hold about 2.5 times their bytes at once (104 MB, the run's largest output); in slices, with a flush after
each series longer than one, it holds one slice. What the recording holds is the same: a query gives the same rows."""


def application_id(name: str) -> str:
    """``robotctl-<experiment>``: the viewer groups a spec's runs together (rerun allows ``[A-Za-z0-9_-]``)."""
    experiment = re.sub(r"[^A-Za-z0-9_-]+", "_", name.split("/", 1)[0]).strip("_")
    return f"{APPLICATION_ID}-{experiment}" if experiment else APPLICATION_ID


class ViewerError(RobotctlError):
    """The rerun viewer cannot be opened (no display, missing recording)."""


def _path(*parts: str) -> str:
    return "/" + "/".join(rr.escape_entity_path_part(p) for p in parts)


def _times(t: np.ndarray) -> rr.TimeColumn:
    """Seconds as an exact nanosecond duration column (no float truncation)."""
    return rr.TimeColumn(TIMELINE, duration=np.round(np.asarray(t) * 1e9).astype("timedelta64[ns]"))


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def has_display() -> bool:
    """True unless this is Linux without ``DISPLAY`` or ``WAYLAND_DISPLAY``."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class NoDisplayError(ViewerError):
    """No native viewer window can open here (the command line adds what to do instead)."""


def require_display() -> None:
    """Raise :class:`NoDisplayError` when no native viewer window can open."""
    if not has_display():
        raise NoDisplayError("no display for a viewer window (neither DISPLAY nor WAYLAND_DISPLAY is set)")


# --- the arm ---------------------------------------------------------------------------------


def _name(m: mujoco.MjModel, kind: mujoco.mjtObj, i: int, prefix: str) -> str:
    return mujoco.mj_id2name(m, kind, i) or f"{prefix}{i}"


def visible_geoms(m: mujoco.MjModel) -> list[int]:
    """Geoms drawn in the 3D view: groups 0-2, not transparent, a shape rerun can draw."""
    return [
        g
        for g in range(m.ngeom)
        if int(m.geom_type[g]) in _DRAWABLE and m.geom_group[g] < _VISIBLE_GROUPS and _geom_rgba(m, g)[3] > 0
    ]


def _geom_rgba(m: mujoco.MjModel, g: int) -> np.ndarray:
    mat = m.geom_matid[g]
    return m.mat_rgba[mat] if mat >= 0 else m.geom_rgba[g]


def _shape(m: mujoco.MjModel, g: int, rgba: np.ndarray) -> rr.AsComponents:
    size, kind = m.geom_size[g], int(m.geom_type[g])
    color = [rgba]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=color, fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:  # rerun's capsule runs from 0 to +length along z
        return rr.Capsules3D(
            lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=color, fill_mode="solid"
        )
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:  # centred, along z, like MuJoCo's
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=color, fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=color, fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=color, fill_mode="solid")
    mesh = m.geom_dataid[g]  # mjGEOM_MESH
    v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
    f0, nf = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
    return rr.Mesh3D(
        vertex_positions=m.mesh_vert[v0 : v0 + nv],
        triangle_indices=m.mesh_face[f0 : f0 + nf],
        albedo_factor=rgba,
    )


def drawn_bodies(m: mujoco.MjModel) -> list[int]:
    """Bodies that carry at least one visible geom, in body order."""
    return sorted({int(m.geom_bodyid[g]) for g in visible_geoms(m)})


def body_poses(robot: Robot, q: np.ndarray, bodies: Sequence[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World poses of ``bodies`` at each row of ``q`` (controlled joints, rad, ``(K, n)``).

    Returns ``xpos (K, B, 3)``, ``xquat (K, B, 4)`` (w, x, y, z) and the end effector's position
    ``(K, 3)``. Uses one MjData and ``mj_kinematics``; other joints stay at qpos0.
    """
    m = robot.model
    d = mujoco.MjData(m)
    idx = np.asarray(bodies, dtype=int)
    k = len(q)
    xpos, xquat = np.empty((k, idx.size, 3)), np.empty((k, idx.size, 4))
    site, site_pos = robot.end_effector.site, np.empty((k, 3))
    qi = robot.qpos_index
    for row in range(k):
        d.qpos[qi] = q[row]
        mujoco.mj_kinematics(m, d)
        xpos[row] = d.xpos[idx]
        xquat[row] = d.xquat[idx]
        site_pos[row] = d.site_xpos[site]
    return xpos, xquat, site_pos


def pose_rows(time: np.ndarray, rate_hz: float = POSE_RATE_HZ) -> np.ndarray:
    """Sample indices at which body poses are logged: every ``1/rate_hz`` s or more often, and the last."""
    if len(time) < 2:
        return np.arange(len(time))
    dt = float(time[1] - time[0])
    stride = max(1, int(np.floor(1.0 / (rate_hz * dt) + 1e-9)))
    rows = np.arange(0, len(time), stride)
    if rows[-1] != len(time) - 1:
        rows = np.append(rows, len(time) - 1)
    return rows


def _tint(rgba: np.ndarray, rgb: tuple[int, int, int]) -> np.ndarray:
    mixed = 0.5 * np.asarray(rgba[:3]) + 0.5 * np.asarray(rgb) / 255.0
    return np.append(mixed, rgba[3])


def log_arm(rec: rr.RecordingStream, robot: Robot, label: str, *, rgb: tuple[int, int, int]) -> None:
    """The arm's geometry under ``/<label>/arm`` (static): one entity per body, one per geom."""
    m = robot.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    for g in visible_geoms(m):
        b = int(m.geom_bodyid[g])
        path = _path(
            label, "arm", _name(m, mujoco.mjtObj.mjOBJ_BODY, b, "body"), _name(m, mujoco.mjtObj.mjOBJ_GEOM, g, "geom")
        )
        rgba = _tint(_geom_rgba(m, g), rgb)
        rec.log(
            path,
            rr.Transform3D(translation=m.geom_pos[g], quaternion=_xyzw(m.geom_quat[g])),
            _shape(m, g, rgba),
            static=True,
        )
    for b in drawn_bodies(m):
        if m.body_weldid[b] == 0:  # welded to the world: one static pose
            path = _path(label, "arm", _name(m, mujoco.mjtObj.mjOBJ_BODY, b, "body"))
            rec.log(path, rr.Transform3D(translation=d.xpos[b], quaternion=_xyzw(d.xquat[b])), static=True)


def log_targets(
    recording: rr.RecordingStream,
    points: np.ndarray,
    labels: Sequence[str] | None = None,
    *,
    path: str = "targets",
    radius: float = 0.012,
    color: tuple[int, int, int] = (230, 40, 40),
) -> None:
    """Cartesian target points (m, world frame, ``(N, 3)``), e.g. IK targets, as static labelled points."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if labels is not None and len(labels) != len(pts):
        raise ValueError(f"{len(pts)} target points but {len(labels)} labels")
    recording.log(
        _path(*path.strip("/").split("/")),
        rr.Points3D(pts, radii=radius, colors=[color], labels=list(labels) if labels is not None else None),
        static=True,
    )


REFERENCE_PATH = "reference/path"
"""Entity path of a Cartesian task's reference path."""


def log_reference_path(
    recording: rr.RecordingStream, points: np.ndarray, *, color: tuple[int, int, int] = (20, 20, 20)
) -> None:
    """The end effector's reference path (m, world frame, ``(K, 3)``) as a static line strip."""
    recording.log(
        _path(*REFERENCE_PATH.split("/")),
        rr.LineStrips3D([np.asarray(points, dtype=float)], colors=[color], radii=0.001),
        static=True,
    )


# --- the blueprint ---------------------------------------------------------------------------


def blueprint(
    labels: Sequence[str],
    joint_names: Sequence[str],
    *,
    torque_limits: Sequence[float] | None = None,
    center: Sequence[float] = (0.0, 0.0, 0.5),
    extent: float = 1.0,
) -> rrb.Blueprint:
    """3D view | error per joint (positions on a second tab) | torque per joint; controllers overlaid.

    The torque plots are titled with their limit and scaled to +-1.25 x it (commanded torques beyond
    it are the clipped ones; zoom out to see how far); their legends are hidden (hovering names each
    line, the limits with their values), the error plots' name the colours.
    ``center`` and ``extent`` (the model's ``stat``) place the 3D camera.
    """
    c = np.asarray(center, dtype=float)
    arm = rrb.Spatial3DView(
        name="arm",
        origin="/",
        contents=[f"+ {_path(label, 'arm')}/**" for label in labels] + ["+ /targets/**", "+ /reference/**"],
        eye_controls=rrb.EyeControls3D(
            position=c + extent * np.array([1.2, -1.5, 0.7]), look_target=c, eye_up=[0.0, 0.0, 1.0]
        ),
    )
    errors = rrb.Vertical(
        *[
            rrb.TimeSeriesView(
                name=f"{j} error (deg)",
                contents=[_path(label, "joint", j, "error_deg") for label in labels],
                plot_legend=rrb.PlotLegend(corner="RightTop"),
            )
            for j in joint_names
        ],
        name="errors",
    )
    positions = rrb.Vertical(
        *[
            rrb.TimeSeriesView(
                name=f"{j} position (rad)",
                contents=[_path(label, "joint", j, q) for label in labels for q in ("q_ref", "q_meas")],
                plot_legend=rrb.PlotLegend(visible=False),
            )
            for j in joint_names
        ],
        name="positions",
    )
    lyapunov = rrb.TimeSeriesView(
        name="Lyapunov function V (J)",
        contents=[_path(label, "lyapunov") for label in labels],
        plot_legend=rrb.PlotLegend(corner="RightTop"),
    )
    torque_views = []
    for k, j in enumerate(joint_names):
        limit = float(torque_limits[k]) if torque_limits is not None else None
        torque_views.append(
            rrb.TimeSeriesView(
                name=f"{j} torque (Nm), limit ±{limit:g}" if limit else f"{j} torque (Nm)",
                contents=[_path("robot", "joint", j, "tau_limit")]
                + [_path(label, "joint", j, q) for label in labels for q in ("tau_applied", "tau_cmd")],
                axis_y=rrb.ScalarAxis(range=(-1.25 * limit, 1.25 * limit)) if limit else None,
                plot_legend=rrb.PlotLegend(visible=False),
            )
        )
    torques = rrb.Vertical(*torque_views, name="torques")
    return rrb.Blueprint(
        rrb.Horizontal(arm, rrb.Tabs(errors, positions, lyapunov), torques, column_shares=[2, 1.4, 1.4]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=TIMELINE),
        collapse_panels=False,
    )


# --- the recorder ----------------------------------------------------------------------------


class Recorder:
    """Streams one run into a rerun recording: the scene first, then each controller as it finishes.

    ``path`` writes an ``.rrd`` file; ``spawn`` also starts a native viewer (after checking there is a
    display) and streams to it live, over the gRPC ``port`` (a free one when None, so that two runs
    can stream side by side). Use as a context manager or call :meth:`close`.
    """

    def __init__(
        self,
        robot: Robot,
        labels: Sequence[str],
        *,
        duration: float,
        path: str | Path | None = None,
        spawn: bool = False,
        name: str = "run",
        spec_yaml: str | None = None,
        port: int | None = None,
    ) -> None:
        if spawn:
            require_display()
        if path is None and not spawn:
            raise ValueError("a Recorder needs a path, spawn=True, or both")
        self.robot = robot
        self.labels = list(labels)
        self.path = Path(path) if path is not None else None
        self.rec = rr.RecordingStream(application_id(name), recording_id=uuid.uuid4())
        sinks: list = []
        if spawn:
            port = port if port is not None else free_ports("127.0.0.1", 1)[0]
            rr.spawn(port=port, connect=False, recording=self.rec, executable_path=str(viewer_executable()))
            sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{port}/proxy"))
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(self.path))
        self.rec.set_sinks(*sinks)
        bp = blueprint(
            self.labels,
            robot.joint_names,
            torque_limits=robot.torque_limits,
            center=robot.model.stat.center,
            extent=float(robot.model.stat.extent),
        )
        self.rec.send_blueprint(bp, make_active=True, make_default=True)
        self.rec.send_recording_name(name)
        self._bodies = drawn_bodies(robot.model)
        self._scene(duration, spec_yaml)

    def _scene(self, duration: float, spec_yaml: str | None) -> None:
        rec = self.rec
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        if spec_yaml is not None:
            rec.log("/spec", rr.TextDocument(f"```yaml\n{spec_yaml}```", media_type="text/markdown"), static=True)
        for name, limit in zip(self.robot.joint_names, self.robot.torque_limits, strict=True):
            path = _path("robot", "joint", name, "tau_limit")
            rec.log(
                path,
                rr.SeriesLines(
                    colors=[LIMIT_GREY] * 2, names=[f"+{limit:g} Nm limit", f"-{limit:g} Nm limit"], widths=[1, 1]
                ),
                static=True,
            )
            rec.send_columns(
                path,
                indexes=[_times(np.array([0.0, duration]))],
                columns=rr.Scalars.columns(scalars=np.array([[limit, -limit], [limit, -limit]])),
            )
        for i, label in enumerate(self.labels):
            log_arm(rec, self.robot, label, rgb=controller_rgb(i))

    def _series(self, path: str, time: np.ndarray, values: np.ndarray) -> None:
        """Send one scalar series (``time`` s and ``values``, ``(rows,)`` each) in slices of :data:`SEND_ROWS`
        rows, then wait until the file has it: what the recording holds in memory stays one slice of one series."""
        for start in range(0, len(time), SEND_ROWS):
            stop = start + SEND_ROWS
            self.rec.send_columns(
                path, indexes=[_times(time[start:stop])], columns=rr.Scalars.columns(scalars=values[start:stop])
            )
        if len(time) > SEND_ROWS:
            self.rec.flush()

    def add(self, label: str, traj: Trajectory) -> None:
        """Send one controller's trajectory (all its columns) to the recording."""
        rec, robot = self.rec, self.robot
        i = self.labels.index(label) if label in self.labels else len(self.labels)
        rgb = controller_rgb(i)
        light = tuple(int(255 - 0.45 * (255 - c)) for c in rgb)
        t = traj.time
        if len(t) == 0:
            return
        error_deg = np.degrees(traj.error)
        for j, joint in enumerate(robot.joint_names):

            def path(q: str, _joint: str = joint) -> str:
                return _path(label, "joint", _joint, q)

            styles = {
                "q_ref": rr.SeriesLines(colors=[light], names=[f"{label} reference"], interpolation_mode="StepAfter"),
                "q_meas": rr.SeriesLines(colors=[rgb], names=[f"{label} measured"]),
                "error_deg": rr.SeriesLines(colors=[rgb], names=[label]),
                "tau_applied": rr.SeriesLines(
                    colors=[rgb], names=[f"{label} applied"], aggregation_policy=TORQUE_AGGREGATION
                ),
                "tau_cmd": rr.SeriesPoints(colors=[rgb], names=[f"{label} commanded (clipped)"], marker_sizes=[2.0]),
            }
            for q, style in styles.items():
                rec.log(path(q), style, static=True)
            ref = traj.q_ref[:, j]
            changes = np.flatnonzero(np.diff(ref) != 0) + 1
            rows = np.unique(np.concatenate([[0], changes, [len(t) - 1]]))
            self._series(path("q_ref"), t[rows], ref[rows])
            for q, values in (
                ("q_meas", traj.q_meas[:, j]),
                ("error_deg", error_deg[:, j]),
                ("tau_applied", traj.tau_applied[:, j]),
            ):
                self._series(path(q), t, values)
            clipped = np.flatnonzero(~(traj.tau_cmd[:, j] == traj.tau_applied[:, j]))
            if clipped.size:
                self._series(path("tau_cmd"), t[clipped], traj.tau_cmd[clipped, j])
        if traj.lyapunov is not None:
            rec.log(_path(label, "lyapunov"), rr.SeriesLines(colors=[rgb], names=[label]), static=True)
            self._series(_path(label, "lyapunov"), t, traj.lyapunov)
        self._poses(label, traj, rgb)

    def _poses(self, label: str, traj: Trajectory, rgb: tuple[int, int, int]) -> None:
        m = self.robot.model
        moving = [b for b in self._bodies if m.body_weldid[b] != 0]
        rows = pose_rows(traj.time)
        xpos, xquat, ee = body_poses(self.robot, traj.q_true[rows], moving)
        index = [_times(traj.time[rows])]
        for k, b in enumerate(moving):
            self.rec.send_columns(
                _path(label, "arm", _name(m, mujoco.mjtObj.mjOBJ_BODY, b, "body")),
                indexes=index,
                columns=rr.Transform3D.columns(translation=xpos[:, k], quaternion=_xyzw(xquat[:, k])),
            )
        self.rec.log(
            _path(label, "arm", "end_effector_path"), rr.LineStrips3D([ee], colors=[rgb], radii=0.002), static=True
        )

    def close(self) -> None:
        """Flush everything and close the file (writing its footer) and the viewer connection."""
        self.rec.flush()
        self.rec.disconnect()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_recording(
    path: str | Path,
    *,
    robot: Robot,
    trajectories: dict[str, Trajectory],
    duration: float,
    name: str = "run",
    spec_yaml: str | None = None,
) -> Path:
    """Write a whole run's trajectories to ``path`` in one go; returns the path."""
    with Recorder(robot, list(trajectories), duration=duration, path=path, name=name, spec_yaml=spec_yaml) as rec:
        for label, traj in trajectories.items():
            rec.add(label, traj)
    return Path(path)


# --- the viewer ------------------------------------------------------------------------------


def resolve_recording(path: str | Path) -> Path:
    """An ``.rrd`` file, or the :data:`RECORDING_FILE` inside a run folder.

    :class:`ViewerError` if missing, or if ``path`` is a file that is not an ``.rrd``.
    """
    p = Path(path)
    if p.is_dir():
        p = p / RECORDING_FILE
        if not p.is_file():
            raise ViewerError(f"{path}: no {RECORDING_FILE} in this folder (was the run's recording turned off?)")
        return p
    if not p.is_file():
        raise ViewerError(f"{path}: no such recording")
    if p.suffix.lower() != ".rrd":
        raise ViewerError(f"{path}: expected a .rrd recording or a run folder holding {RECORDING_FILE}")
    return p


def viewer_executable() -> Path:
    """The ``rerun`` viewer binary shipped inside rerun-sdk (found without PATH, as ``python -m rerun_cli`` does)."""
    import rerun_cli

    if os.environ.get("RERUN_CLI_PATH"):
        return Path(os.environ["RERUN_CLI_PATH"])
    base = Path(rerun_cli.__file__).parent
    if sys.platform == "darwin" and (base / "Rerun.app").exists():
        return base / "Rerun.app" / "Contents" / "MacOS" / "Rerun"
    return base / ("rerun.exe" if sys.platform.startswith("win") else "rerun")


def bind_address(bind: str) -> str:
    """``bind`` as a normalised IP address (rerun's servers take no host name); :class:`ViewerError` if it is none."""
    try:
        return str(ipaddress.ip_address(bind))
    except ValueError:
        raise ViewerError(f"bind address: expected an IP address such as 127.0.0.1 or 0.0.0.0, got {bind!r}") from None


def free_ports(bind: str, count: int) -> list[int]:
    """``count`` distinct TCP ports that are free on the address ``bind`` now (the operating system picks them).

    :class:`ViewerError` if nothing can listen on ``bind`` (not an address of the computer it runs on).
    """
    family = socket.AF_INET6 if ipaddress.ip_address(bind).version == 6 else socket.AF_INET
    with ExitStack() as stack:
        sockets = [stack.enter_context(socket.socket(family, socket.SOCK_STREAM)) for _ in range(count)]
        try:
            for s in sockets:
                s.bind((bind, 0))
        except OSError as exc:
            raise ViewerError(f"bind address {bind}: cannot listen there ({exc.strerror})") from None
        return [s.getsockname()[1] for s in sockets]


def viewer_ports(
    bind: str, *, web: bool, port: int | None = None, grpc_port: int | None = None
) -> tuple[int | None, int]:
    """``(HTTP port, gRPC port)`` of the viewer's servers: the given ones, free ones on ``bind`` for the others.

    The HTTP port (the web viewer's page) is None without ``web``. :class:`ViewerError` for a port
    outside 1..65535, an HTTP port without ``web``, or both ports equal.
    """
    for what, value in (("web viewer HTTP port", port), ("gRPC port", grpc_port)):
        if value is not None and not (isinstance(value, int) and 1 <= value <= 65535):
            raise ViewerError(f"{what}: expected an integer in 1..65535, got {value!r}")
    if port is not None and not web:
        raise ViewerError(f"web viewer HTTP port {port} given, but no web viewer is served")
    if port is not None and port == grpc_port:
        raise ViewerError(f"the web viewer's HTTP port and the gRPC port are both {port}: they must differ")
    wanted = (web and port is None) + (grpc_port is None)
    free = [p for p in free_ports(bind, 3) if p not in (port, grpc_port)] if wanted else []  # 2+ left
    if web and port is None:
        port = free.pop()
    return port, grpc_port if grpc_port is not None else free.pop()


def viewer_command(path: Path, *, bind: str, grpc_port: int, web_port: int | None = None) -> list[str]:
    """The command that opens ``path`` in the rerun viewer shipped with rerun-sdk (``rerun_cli``).

    The viewer's gRPC server listens on ``bind:grpc_port``. With ``web_port`` it serves the web viewer
    on ``bind:web_port`` instead of opening a window (``--serve-web``: ``--web-viewer`` would also open
    a browser on the same computer).
    """
    cmd = [str(viewer_executable()), str(path), "--bind", bind, "--port", str(grpc_port)]
    if web_port is not None:
        cmd += ["--serve-web", "--web-viewer-port", str(web_port)]
    return cmd


def url_host(address: str, *, local: bool = False) -> str:
    """``address`` as the host of a URL: IPv6 in brackets; a wildcard (0.0.0.0, ::) as the computer's name, or
    its loopback address when ``local`` (robotctl's own polling)."""
    ip = ipaddress.ip_address(address)
    if ip.is_unspecified:
        if not local:
            return socket.gethostname()
        ip = ipaddress.ip_address("::1" if ip.version == 6 else "127.0.0.1")
    return f"[{ip}]" if ip.version == 6 else str(ip)


def web_address(host: str, port: int, grpc_port: int) -> str:
    """The web viewer's page on ``host:port``, told to load the recording from the gRPC server on ``host:grpc_port``."""
    grpc = urllib.parse.quote(f"rerun+http://{host}:{grpc_port}/proxy", safe="")
    return f"http://{host}:{port}/?url={grpc}"


def viewer_environment(config_home: Path) -> dict[str, str]:
    """The viewer's environment: a private rerun config in ``config_home`` with analytics off, and warnings only.

    Without an analytics config rerun prints its analytics banner (on its first start on a machine)
    and serves the web page with an analytics notice. The viewer reads this config instead of the
    user's (``XDG_CONFIG_HOME``, Linux), so neither shows and nothing is sent; the user's own rerun
    config is left as it is. ``RUST_LOG`` (unless set) is ``warn``: rerun's info lines, which print
    addresses before they answer, stay out of robotctl's output.
    """
    config = config_home / "rerun" / "analytics.json"
    config.parent.mkdir(parents=True, exist_ok=True)
    settings = {
        "analytics_enabled": False,
        "analytics_id": uuid.uuid4().hex,
        "metadata": {},
        "config_file_path": str(config),
        "data_dir_path": str(config_home / "analytics"),
    }
    config.write_text(json.dumps(settings))
    env = dict(os.environ, XDG_CONFIG_HOME=str(config_home))
    env.setdefault("RUST_LOG", "warn")
    return env


_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _end_with_parent() -> Callable[[], None] | None:
    """On Linux, a ``preexec_fn`` after which the kernel sends the child SIGTERM when robotctl dies (even by SIGKILL).

    ``prctl`` is looked up here, in the parent: the child between fork and exec only calls it.
    """
    if not sys.platform.startswith("linux"):
        return None
    prctl = ctypes.CDLL(None, use_errno=True).prctl
    parent = os.getpid()

    def preexec() -> None:
        if prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM)) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
        if os.getppid() != parent:  # robotctl died before prctl took effect
            os.kill(os.getpid(), signal.SIGTERM)

    return preexec


def _answers(url: str, *, page: bool) -> bool:
    """True once ``url`` answers HTTP at all (``page``: with rerun's web viewer page). Proxies are bypassed."""
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    try:
        with opener.open(url, timeout=1.0) as response:
            return not page or b"Rerun" in response.read(4096)
    except urllib.error.HTTPError:  # an answer, though not a page (the gRPC server's to a plain GET)
        return not page
    except OSError:  # refused, reset or timed out: not listening yet
        return False


def wait_until_answering(proc: subprocess.Popen, host: str, port: int, grpc_port: int, *, timeout: float) -> None:
    """Poll until the web viewer's page on ``host:port`` and the gRPC server on ``host:grpc_port`` answer.

    :class:`ViewerError` if ``proc`` exits first or ``timeout`` (s) passes.
    """
    deadline = time.monotonic() + timeout
    while not (_answers(f"http://{host}:{port}/", page=True) and _answers(f"http://{host}:{grpc_port}/", page=False)):
        code = proc.poll()
        if code is not None:
            raise ViewerError(f"rerun exited with code {code} before serving ports {port} and {grpc_port} (in use?)")
        if time.monotonic() > deadline:
            raise ViewerError(f"rerun's web viewer did not answer on ports {port} and {grpc_port} within {timeout:g} s")
        time.sleep(0.05)


def _stop(proc: subprocess.Popen, grace: float = 5.0) -> None:
    """End ``proc``: SIGTERM, then SIGKILL if it is still running after ``grace`` s."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(grace)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """Inside, SIGTERM raises KeyboardInterrupt as SIGINT does, so cleanup runs (main thread only; else a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


READY_TIMEOUT = 30.0
"""How long (s) the web viewer may take to answer before robotctl gives up."""


def open_viewer(
    path: str | Path,
    *,
    web: bool = False,
    bind: str = "127.0.0.1",
    port: int | None = None,
    grpc_port: int | None = None,
    on_ready: Callable[[str], None] | None = None,
    timeout: float = READY_TIMEOUT,
) -> int:
    """Open a recording in rerun's viewer and wait until it ends; returns the viewer's exit code.

    A native window, or with ``web`` the web viewer served over HTTP; its gRPC server and its page
    listen on ``bind`` at ``grpc_port`` and ``port`` (free ones when None). ``on_ready`` gets the web
    viewer's address once both answer (within ``timeout`` s). SIGINT or SIGTERM stops the viewer and
    returns 0; the viewer also ends if robotctl dies (Linux). Raises :class:`ViewerError` (or
    :class:`NoDisplayError`) before starting anything when the recording, address, ports or display
    will not do.
    """
    rrd = resolve_recording(path)
    bind = bind_address(bind)
    if not web:
        require_display()
    web_port, grpc_port = viewer_ports(bind, web=web, port=port, grpc_port=grpc_port)
    cmd = viewer_command(rrd, bind=bind, grpc_port=grpc_port, web_port=web_port)
    with tempfile.TemporaryDirectory(prefix="robotctl-rerun-") as home, _sigterm_interrupts():
        proc = subprocess.Popen(
            cmd,
            env=viewer_environment(Path(home)),
            stdin=subprocess.DEVNULL,
            process_group=0,  # Ctrl-C reaches robotctl only; robotctl ends the viewer
            preexec_fn=_end_with_parent(),
        )
        try:
            if web_port is not None:
                wait_until_answering(proc, url_host(bind, local=True), web_port, grpc_port, timeout=timeout)
                if on_ready is not None:
                    on_ready(web_address(url_host(bind), web_port, grpc_port))
            return proc.wait()
        except KeyboardInterrupt:
            return 0
        finally:
            _stop(proc)
