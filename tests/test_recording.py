"""run.rrd: read back with rerun's own query API, it holds exactly what timeseries.parquet holds."""

from __future__ import annotations

import socket
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
import rerun as rr
import yaml
from rerun.chunk import RrdReader

from robotctl import recording
from robotctl.runner import run
from robotctl.spec import spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
LABELS = ("pd", "asinh", "atanh")
JOINTS = ("base", "shoulder", "elbow")


def short_spec(duration: float = 0.5, **outputs: bool):
    data = yaml.safe_load((ROOT / "configs" / "compare_setpoint.yaml").read_text())
    data["task"]["duration"] = duration
    data["outputs"] = {"figures": False, "report": False, **outputs}
    return spec_from_dict(data, source=ROOT / "configs" / "compare_setpoint.yaml")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    return run(short_spec(), out=tmp_path_factory.mktemp("run"))


@pytest.fixture(scope="module")
def store(result):
    return RrdReader(result.run_dir / recording.RECORDING_FILE).stream().collect()


@pytest.fixture(scope="module")
def parquet(result):
    return pd.read_parquet(result.run_dir / "timeseries.parquet")


def series(store, path: str, component: str = "Scalars:scalars", **query) -> tuple[np.ndarray, np.ndarray]:
    """(times in ns, values) of one entity, queried on the sim_time timeline."""
    table = store.reader(index=recording.TIMELINE, contents=path, **query).to_arrow_table()
    table = table.sort_by(recording.TIMELINE)
    t = table.column(recording.TIMELINE).cast(pa.int64()).to_numpy()
    col = table.column(f"{path}:{component}").combine_chunks()
    assert col.null_count == 0, f"{path} has rows without {component}"
    while pa.types.is_list(col.type) or pa.types.is_fixed_size_list(col.type):
        col = col.flatten()
    return t, col.to_numpy(zero_copy_only=False).reshape(len(t), -1)


def ns(t: np.ndarray) -> np.ndarray:
    return np.round(t * 1e9).astype(np.int64)


def test_recording_is_written_with_a_blueprint(result):
    path = result.run_dir / recording.RECORDING_FILE
    assert path.is_file() and path.stat().st_size > 0
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1
    assert len(reader.blueprints()) == 1


def test_timeline_is_sim_time(store):
    assert recording.TIMELINE == "sim_time"
    names = {c.name for c in store.schema().index_columns()}
    assert names == {"sim_time"}


@pytest.mark.parametrize("label", LABELS)
def test_every_tick_equals_the_timeseries(store, parquet, label):
    frame = parquet[parquet["controller"] == label]
    for joint in JOINTS:
        for quantity in ("q_meas", "error_deg", "tau_applied"):
            t, values = series(store, f"/{label}/joint/{joint}/{quantity}")
            np.testing.assert_array_equal(t, ns(frame["time"].to_numpy()))
            np.testing.assert_array_equal(values[:, 0], frame[f"{quantity}.{joint}"].to_numpy())


@pytest.mark.parametrize("label", LABELS)
def test_the_lyapunov_function_is_recorded_at_every_tick(store, parquet, label):
    frame = parquet[parquet["controller"] == label]
    t, values = series(store, f"/{label}/lyapunov")
    np.testing.assert_array_equal(t, ns(frame["time"].to_numpy()))
    np.testing.assert_array_equal(values[:, 0], frame["lyapunov"].to_numpy())
    assert np.isfinite(values).all() and values[-1, 0] < values[0, 0]


@pytest.mark.parametrize("label", LABELS)
def test_reference_and_commanded_torque_are_lossless(store, parquet, label):
    """q_ref is logged where it changes and tau_cmd where it was clipped: latest-at / fill gives every tick."""
    frame = parquet[parquet["controller"] == label]
    times = ns(frame["time"].to_numpy())
    for joint in JOINTS:
        path = f"/{label}/joint/{joint}/q_ref"
        t, _ = series(store, path)
        assert len(t) < len(times)  # sparse
        at = pa.array(times.astype("timedelta64[ns]"), pa.duration("ns"))
        t_all, ref = series(store, path, using_index_values=at, fill_latest_at=True)
        np.testing.assert_array_equal(t_all, times)
        np.testing.assert_array_equal(ref[:, 0], frame[f"q_ref.{joint}"].to_numpy())

        tau_cmd = frame[f"tau_applied.{joint}"].to_numpy().copy()
        clipped = frame[f"tau_cmd.{joint}"].to_numpy() != tau_cmd
        path = f"/{label}/joint/{joint}/tau_cmd"
        if clipped.any():
            t, values = series(store, path)
            np.testing.assert_array_equal(t, times[clipped])
            tau_cmd[np.searchsorted(times, t)] = values[:, 0]
        np.testing.assert_array_equal(tau_cmd, frame[f"tau_cmd.{joint}"].to_numpy())


def test_atanh_clips_within_the_short_run(parquet):
    """The run above exercises the clipped-torque path (atanh saturates in its first ticks)."""
    frame = parquet[parquet["controller"] == "atanh"]
    assert (frame["tau_cmd.base"] != frame["tau_applied.base"]).any()


def test_torque_limits_are_drawn(store, result):
    for joint, limit in zip(JOINTS, result.experiment.robot.torque_limits, strict=True):
        t, values = series(store, f"/robot/joint/{joint}/tau_limit")
        np.testing.assert_array_equal(t, ns(np.array([0.0, 0.5])))
        np.testing.assert_array_equal(values, [[limit, -limit], [limit, -limit]])


def static_value(store, path: str, component: str) -> list:
    """The one static value of ``component`` on the entity ``path``."""
    table = store.reader(index=None, contents=path).to_arrow_table()
    return table.column(f"{path}:{component}").to_pylist()[0]


def test_torques_are_drawn_with_min_max_aggregation(store):
    """Many ticks in one pixel column show their extremes (atanh's chattering), not their average; stored as
    the series' own setting, so every viewer of the file draws it so."""
    min_max = rr.components.AggregationPolicy.MinMax.value
    for label in LABELS:
        for joint in JOINTS:
            path = f"/{label}/joint/{joint}"
            assert static_value(store, f"{path}/tau_applied", "SeriesLines:aggregation_policy") == [min_max]
            assert f"{path}/error_deg:SeriesLines:aggregation_policy" not in {
                c.name for c in store.schema().component_columns()
            }  # the other plots keep rerun's default


def test_torque_limits_are_named_with_their_values(store, result):
    for joint, limit in zip(JOINTS, result.experiment.robot.torque_limits, strict=True):
        names = static_value(store, f"/robot/joint/{joint}/tau_limit", "SeriesLines:names")
        assert names == [f"+{limit:g} Nm limit", f"-{limit:g} Nm limit"]


def test_torque_plots_give_the_limit_in_their_title_and_frame_it(result):
    """In the blueprint stored in run.rrd: each torque view's title names its limit; its y axis spans +-1.25 x it."""
    reader = RrdReader(result.run_dir / recording.RECORDING_FILE)
    blueprint = reader.stream(store=reader.blueprints()[0]).collect()
    table = blueprint.reader(index="blueprint", contents="/view/**").to_arrow_table()
    views = {}
    for column in table.column_names:
        if column.endswith(":ViewBlueprint:display_name"):
            view = column.split(":")[0]
            axis = f"{view}/ScalarAxis:ScalarAxis:range"
            ranges = table.column(axis).to_pylist() if axis in table.column_names else [None]
            views[table.column(column).to_pylist()[0][0]] = ranges[0]
    limits = dict(zip(JOINTS, result.experiment.robot.torque_limits, strict=True))
    assert limits == {"base": 60.0, "shoulder": 100.0, "elbow": 4.0}
    for joint, limit in limits.items():
        assert views[f"{joint} torque (Nm), limit ±{limit:g}"] == [[-1.25 * limit, 1.25 * limit]]


@pytest.mark.parametrize("label", LABELS)
def test_bodies_have_transforms_from_mj_kinematics(store, parquet, result, label):
    robot = result.experiment.robot
    m = robot.model
    frame = parquet[parquet["controller"] == label]
    rows = recording.pose_rows(frame["time"].to_numpy())
    q = frame[[f"q_true.{j}" for j in JOINTS]].to_numpy()[rows]
    d = mujoco.MjData(m)
    moving = [b for b in recording.drawn_bodies(m) if m.body_weldid[b] != 0]
    assert {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in moving} == {"link1", "link2", "link3"}
    for b in moving:
        path = f"/{label}/arm/{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)}"
        t, translation = series(store, path, "Transform3D:translation")
        _, quaternion = series(store, path, "Transform3D:quaternion")
        np.testing.assert_array_equal(t, ns(frame["time"].to_numpy()[rows]))
        for k in (0, len(rows) // 2, len(rows) - 1):
            d.qpos[robot.qpos_adr] = q[k]
            mujoco.mj_kinematics(m, d)
            np.testing.assert_allclose(translation[k], d.xpos[b], atol=1e-6)  # stored as float32
            np.testing.assert_allclose(quaternion[k], d.xquat[b][[1, 2, 3, 0]], atol=1e-6)


def test_pose_rate_is_capped_and_keeps_the_last_sample():
    t = np.arange(2001) * 0.0025
    rows = recording.pose_rows(t)
    assert rows[0] == 0 and rows[-1] == 2000
    assert np.all(np.diff(t[rows]) <= 1 / recording.POSE_RATE_HZ + 1e-12)
    assert np.diff(rows)[0] == 8  # 50 Hz at 2.5 ms
    np.testing.assert_array_equal(recording.pose_rows(np.arange(5) * 0.02), np.arange(5))


def test_geometry_is_static_and_complete(store, result):
    m = result.experiment.robot.model
    schema = store.schema()
    static = {c.entity_path for c in schema.component_columns() if c.is_static}
    for label in LABELS:
        for g in recording.visible_geoms(m):
            body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g])
            geom = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
            assert f"/{label}/arm/{body}/{geom}" in static
        assert f"/{label}/arm/pedestal" in static  # welded to the world: one static pose
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert floor not in recording.visible_geoms(m)  # planes are left to the viewer's grid


def test_no_rerun_writes_no_recording(tmp_path):
    result = run(short_spec(0.05, rerun=False), out=tmp_path)
    assert not (result.run_dir / recording.RECORDING_FILE).exists()
    assert (result.run_dir / "timeseries.parquet").exists()


def test_recordings_are_independent_streams(tmp_path, result):
    """Two recordings written from one process do not leak into each other (no global stream)."""
    robot = result.experiment.robot
    trajs = result.trajectories
    a = recording.write_recording(tmp_path / "a.rrd", robot=robot, trajectories={"pd": trajs["pd"]}, duration=0.5)
    b = recording.write_recording(tmp_path / "b.rrd", robot=robot, trajectories={"asinh": trajs["asinh"]}, duration=0.5)
    paths_a = {c.entity_path for c in RrdReader(a).stream().collect().schema().component_columns()}
    paths_b = {c.entity_path for c in RrdReader(b).stream().collect().schema().component_columns()}
    assert any(p.startswith("/pd/") for p in paths_a) and not any(p.startswith("/asinh/") for p in paths_a)
    assert any(p.startswith("/asinh/") for p in paths_b) and not any(p.startswith("/pd/") for p in paths_b)


def test_log_targets(tmp_path, result):
    path = tmp_path / "targets.rrd"
    points = np.array([[0.15, 0.10, 0.30], [0.2, -0.1, 0.25]])
    with recording.Recorder(result.experiment.robot, ["pd"], duration=1.0, path=path) as rec:
        recording.log_targets(rec.rec, points, ["T1", "T2"])
    store = RrdReader(path).stream().collect()
    table = store.reader(index=None, contents="/targets").to_arrow_table()
    positions = table.column("/targets:Points3D:positions").combine_chunks().flatten().flatten().to_numpy()
    np.testing.assert_allclose(positions.reshape(-1, 3), points, atol=1e-6)
    labels = table.column("/targets:Points3D:labels").to_pylist()[0]
    assert labels == ["T1", "T2"]
    with pytest.raises(ValueError, match="labels"):
        recording.log_targets(rec.rec, points, ["only one"])


def test_spawn_without_display_fails_before_anything(monkeypatch, result):
    monkeypatch.setattr(recording.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)

    def no_viewer(*args, **kwargs):  # pragma: no cover - reaching this would open a viewer
        raise AssertionError("a viewer was spawned")

    monkeypatch.setattr(recording.rr, "spawn", no_viewer)
    with pytest.raises(recording.NoDisplayError, match="no display"):
        recording.Recorder(result.experiment.robot, ["pd"], duration=1.0, spawn=True)
    with pytest.raises(recording.NoDisplayError, match="no display"):
        run(short_spec(0.05), write=False, spawn=True)


def test_spawned_viewers_get_free_grpc_ports(monkeypatch, tmp_path, result):
    """``run --spawn`` twice side by side: each viewer on a port of its own (not rerun's shared default 9876)."""
    monkeypatch.setenv("DISPLAY", ":0")
    spawned, streamed, viewers = [], [], []

    def spawn(**kwargs):  # a viewer listening on its port: the next free port is another one
        spawned.append(kwargs["port"])
        viewers.append(socket.create_server(("127.0.0.1", kwargs["port"])))

    monkeypatch.setattr(recording.rr, "spawn", spawn)

    def sink(url):
        streamed.append(url)
        return rr.FileSink(tmp_path / f"{len(streamed)}.rrd")  # stands in for the viewer's gRPC server

    monkeypatch.setattr(recording.rr, "GrpcSink", sink)
    for _ in range(2):
        recording.Recorder(result.experiment.robot, ["pd"], duration=1.0, spawn=True).close()
    assert len(set(spawned)) == 2 and 9876 not in spawned
    assert streamed == [f"rerun+http://127.0.0.1:{port}/proxy" for port in spawned]
    for viewer in viewers:
        viewer.close()
    recording.Recorder(result.experiment.robot, ["pd"], duration=1.0, spawn=True, port=spawned[0]).close()
    assert spawned[-1] == spawned[0]
    viewers[-1].close()
