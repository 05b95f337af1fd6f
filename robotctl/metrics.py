"""Figures of merit computed from a trajectory, per controller and per set-point segment.

Units: errors in degrees, torques in Nm, times in s (the papers' units).

- ``l2_deg``: the first paper's L2 index (eq. 19), sqrt((1/T) * integral ||q~(t)||^2 dt), q~ in deg,
  integrated by the trapezoid rule over the samples of the segment, T its duration;
- ``final_error_deg``: ||q~|| at the end of the segment; ``error_at_<t>s_deg``: at ``t`` s after its start;
- per joint ``<metric>.<joint>``: overshoot (% of the step), 10-90 % rise time, settling time into the band,
  peak applied torque, final error, fraction of saturated ticks;
- ``saturated_ticks``: ticks where some commanded torque exceeded its limit and was clipped
  (counted per joint, summed); ``atanh_clipped_ticks``: the same for atanh's argument clipping.
- ``verdict`` (:mod:`robotctl.analysis.verdicts`), read over the segment's final window, and what it read:
  ``verdict_window_s``, ``window_saturated_fraction`` and per joint ``window_max_error_deg``,
  ``window_band_deg`` (the settling band, or a moving reference's tracking band), ``swing_hz``,
  ``chatter_share``.

A multi-segment task (random set-points) gets one row per segment and a ``mean`` row: the mean of
every figure over the segments (tick counts are summed), which is how the first paper reports its
random set-point experiment.

Segments solved from a Cartesian target (``ik_waypoints``) also get the segment's ``info``
(target name, IK residual), ``cartesian_error_m``: the distance of the end-effector from the
target at the end of the segment (the end of its hold), and per joint
``mean_abs_error_rad.<joint>``: the mean of |q_ref - q| over the segment's samples, in rad (the
second paper's Table 7 measure). The ``mean`` row adds ``max_cartesian_error_m``.

Tracking. A segment that follows a motion (the ``trajectory`` task) measures every error above
against the moving reference, q_ref(t) - q(t), instead of a set-point, and has no step-response
figures. Every segment whose reference moves (a motion, or an ``ik_waypoints`` transition) adds
``rms_tracking_error_deg`` and ``max_tracking_error_deg`` (the norm ||q_ref - q|| over the
segment: its RMS over time, trapezoid rule, and its largest sample) and the same per joint
(``rms_tracking_error_deg.<joint>``, ``max_tracking_error_deg.<joint>``); with a Cartesian target
(IK tasks) also ``rms_path_error_m`` and ``max_path_error_m``, the distance of the end-effector
from where the reference puts it. ``tracking_l2_deg`` is the L2 index of q_ref - q over the whole
run, in the ``mean`` row (the only row of a one-segment task). A task whose reference never moves
gets none of these columns.

Task space. A segment of a ``cartesian`` task (a traversal of the end effector's path) adds the
end effector's errors from its Cartesian reference, from the true joint positions by forward
kinematics (:class:`~robotctl.end_effector.FrameKinematics`): ``rms_position_error_m`` and
``max_position_error_m`` (the distance from where the reference is at that time; RMS over time,
trapezoid rule, and the largest sample), with a held orientation ``rms_orientation_error_rad`` and
``max_orientation_error_rad`` (the angle of the rotation between the two orientations),
``rms_path_deviation_m`` and ``max_path_deviation_m`` (the distance from the path itself, whenever
the reference is: timing ignored) and ``time_lag_s``, the shift of the reference in time that best
explains the traced path (the tau minimising the mean of ||x(t) - x_ref(t - tau)||^2 over the
segment, within +-:data:`LAG_WINDOW_S` and a quarter of the segment, to the tick and then by a
parabola through the three best, :func:`time_lag`; positive: the end effector is behind its reference).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from robotctl.analysis.lyapunov import increases
from robotctl.analysis.verdicts import (
    VerdictRules,
    WindowFigures,
    segment_verdict,
    task_space_verdict,
    task_space_window,
    window_figures,
    worst,
)
from robotctl.logs import Trajectory
from robotctl.paths import PathMotion
from robotctl.rotations import angle_between
from robotctl.tasks import Schedule, Segment

if TYPE_CHECKING:
    import pandas as pd

    from robotctl.control import Controller
    from robotctl.spec import MetricsSpec


LAG_WINDOW_S = 0.5
"""The largest time lag (s) the ``time_lag_s`` search considers, either way."""

LAG_COARSE_TICKS = 8
"""The ``time_lag_s`` search's first pass tries every this many ticks (20 ms at 2.5 ms), the second every tick."""


def l2_index(time: np.ndarray, error_deg: np.ndarray) -> float | np.ndarray:
    """L2 index (eq. 19) of an error signal: sqrt(integral ||e||^2 dt / T), T = time[-1] - time[0].

    ``time`` (s) has shape ``(K,)``; ``error_deg`` shape ``(K,)`` or ``(K, n)`` gives a float, and
    ``(K, B, n)`` (a batch of runs) an array ``(B,)``. Trapezoid rule over the samples.
    """
    e = np.asarray(error_deg)
    e2 = np.square(e).sum(axis=-1) if e.ndim > 1 else np.square(e)  # ||e||^2 per sample (and run)
    span = time[-1] - time[0]
    if span <= 0:
        return float("nan") if e.ndim < 3 else np.full(e.shape[1], np.nan)
    value = np.sqrt(np.trapezoid(e2, time, axis=0) / span)
    return float(value) if e.ndim < 3 else value


def _first_time(t: np.ndarray, mask: np.ndarray) -> float:
    hits = np.flatnonzero(mask)
    return float(t[hits[0]]) if hits.size else float("nan")


def step_response(t: np.ndarray, q: np.ndarray, q_d: float, band: float) -> dict[str, float]:
    """Overshoot (% of the step), 10-90 % rise time and settling time (s) of one joint's response.

    ``t`` is time since the step (s), ``q`` the joint position (rad), ``band`` the settling band (rad).
    Settling time is the first time after which the error stays within the band (nan if it never does).
    A step no larger than the band has no meaningful overshoot or rise: all three are nan.
    """
    step = q_d - q[0]
    if abs(step) <= band:
        return {"overshoot_pct": float("nan"), "rise_time_s": float("nan"), "settling_time_s": float("nan")}
    progress = (q - q[0]) / step
    overshoot = max(0.0, float(progress.max()) - 1.0) * 100.0
    rise = _first_time(t, progress >= 0.9) - _first_time(t, progress >= 0.1)
    outside = np.flatnonzero(np.abs(q_d - q) > band)
    if not outside.size:
        settle = 0.0
    elif outside[-1] == len(t) - 1:
        settle = float("nan")
    else:
        settle = float(t[outside[-1] + 1])
    return {"overshoot_pct": overshoot, "rise_time_s": rise, "settling_time_s": settle}


@dataclass(frozen=True)
class MetricsSettings:
    """What every segment's figures need beside the trajectory: the controller, the arm, the spec's ``metrics:``.

    ``settings`` is the spec's :class:`~robotctl.spec.MetricsSpec` (error times, settling band,
    verdict thresholds, extra readings); ``ee_position(q) -> (3,)`` (m, world) gives the Cartesian
    error of a segment with a target; ``ee_pose(Q) -> (positions (K, 3), orientations (K, 4))`` the end
    effector's poses at joint positions ``Q`` (``(K, n)``) for the task-space figures of a Cartesian path.
    """

    controller: Controller
    torque_limits: np.ndarray
    joint_names: tuple[str, ...]
    settings: MetricsSpec
    ee_position: Callable[[np.ndarray], np.ndarray] | None = None
    ee_pose: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None


def segment_metrics(traj: Trajectory, segment: Segment, ms: MetricsSettings) -> dict[str, float | int | str]:
    """Figures of one segment of a trajectory (samples with start <= t <= end, error to its q_d)."""
    rows = segment.sample_rows(traj.time)
    complete = rows.size > 0 and traj.time[rows[-1]] >= segment.end - 1e-9
    out: dict[str, float | int | str] = {"t_start": segment.start, "t_end": segment.end}
    status = traj.status if not complete or segment.end >= traj.time[-1] - 1e-9 else "ok"
    rules = verdict_rules(ms.settings)
    if rows.size < 2:
        out.update(l2_deg=float("nan"), final_error_deg=float("nan"), saturated_ticks=0, atanh_clipped_ticks=0)
        out.update(status=traj.status, verdict=segment_verdict(traj.status, None, rules))
        return out
    t = traj.time[rows] - segment.start
    q = traj.q_true[rows]
    error = segment.reference_of(traj.q_ref[rows]) - q  # rad, (k, n)
    err_deg = np.degrees(error)
    norm = np.linalg.norm(err_deg, axis=1)
    out["l2_deg"] = l2_index(t, err_deg)
    out["final_error_deg"] = float(norm[-1]) if complete else float("nan")
    for at in ms.settings.error_times:
        k = int(round(at / (traj.time[1] - traj.time[0])))
        out[f"error_at_{at:g}s_deg"] = float(norm[k]) if k < len(norm) else float("nan")
    applied = rows[:-1] if complete else rows  # the closing sample's torque was never applied
    saturated = np.abs(traj.tau_cmd[applied]) > ms.torque_limits
    out["saturated_ticks"] = int(saturated.sum())
    clipped = ms.controller.clipped_ticks(traj.q_ref[applied] - traj.q_meas[applied], traj.qdot_est[applied])
    out["atanh_clipped_ticks"] = int(clipped.sum())
    out["status"] = status
    reference = segment_reference(segment, traj.q_ref[rows], t)
    figures = window_figures(t, error, reference, traj.tau_applied[applied], saturated, ms.torque_limits, rules,
                             period=reference_period(segment))  # fmt: skip
    out["verdict"] = segment_verdict(status, figures, rules)
    out.update(_joint_figures(traj, segment, rows, t, error, applied, saturated, ms))
    out.update(_window_columns(figures, ms.joint_names))
    out.update(_lyapunov_figures(traj, rows, ms))
    out.update(_readings(t, err_deg, ms))
    if segment.target is not None:
        out.update(_target_figures(traj, segment, rows, complete, ms))
    if segment.moving:
        out.update(_tracking_figures(traj, rows, t, ms))
    if segment.path is not None and ms.ee_pose is not None:
        position, quat = ms.ee_pose(traj.q_true[rows])
        out.update(task_space_figures(segment.path, traj.time[rows], position, quat))
        path = segment.path.at(traj.time[rows]).position
        window = task_space_window(t, np.linalg.norm(path - position, axis=1), path, rules)
        out["verdict"] = task_space_verdict(str(out["verdict"]), window)
        out.update(window_max_position_error_m=window.max_error, window_position_band_m=window.limit)
    return out


def segment_reference(segment: Segment, q_ref: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The reference at a segment's samples (``q_ref`` ``(K, n)`` rad, ``t`` s from its start) as the segment
    defines it: its motion, or its transition and then its set-point (the closing sample, which the next
    segment's reference already holds, included)."""
    if segment.motion is not None:
        return q_ref
    out = q_ref.copy()
    out[t >= segment.transition - 1e-12] = segment.q_d
    return out


def reference_period(segment: Segment) -> float:
    """The period (s) of a segment's sinusoidal reference (its slowest joint's; 0 for any other)."""
    frequency = getattr(segment.motion, "frequency", None)
    if frequency is None:
        return 0.0
    moving = np.asarray(frequency, dtype=float)[np.asarray(segment.motion.amplitude) != 0]
    moving = moving[moving > 0]
    return float(1.0 / moving.min()) if moving.size else 0.0


def verdict_rules(settings: MetricsSpec) -> VerdictRules:
    """The verdict rules of a spec's ``metrics:`` (angles in rad)."""
    return VerdictRules(
        band=float(np.radians(settings.settling_band_deg)),
        window=settings.verdict_window,
        window_min_s=settings.verdict_window_min_s,
        oscillation_min_hz=settings.oscillation_min_hz,
        chatter_share=settings.chatter_share,
        chatter_step=settings.chatter_step,
        saturated_fraction=settings.saturated_fraction,
        tracking_fraction=settings.tracking_fraction,
        band_m=settings.settling_band_m,
    )


def task_space_figures(path: PathMotion, time: np.ndarray, position: np.ndarray, quat: np.ndarray) -> dict[str, float]:
    """The task-space figures (module docstring) of the end effector at ``position`` (m, ``(K, 3)``) and ``quat``
    (``(K, 4)``) at ``time`` (s, ``(K,)``), against the traversal ``path``."""
    t = time - time[0]
    ref = path.at(time)
    error = np.linalg.norm(ref.position - position, axis=1)
    deviation = path.geometry.distance(position)
    out = {"rms_position_error_m": time_rms(t, error), "max_position_error_m": float(error.max())}
    if ref.quat is not None:
        angle = angle_between(ref.quat, quat)
        out.update(rms_orientation_error_rad=time_rms(t, angle), max_orientation_error_rad=float(angle.max()))
    out.update(rms_path_deviation_m=time_rms(t, deviation), max_path_deviation_m=float(deviation.max()))
    out["time_lag_s"] = time_lag(path, time, position)
    return out


def time_lag(path: PathMotion, time: np.ndarray, position: np.ndarray) -> float:
    """The tau (s) minimising the mean of ||position(t) - path(t - tau)||^2 over ``time`` (see the module docstring).

    Searched every :data:`LAG_COARSE_TICKS` ticks, then tick by tick around the best, then the vertex of
    the parabola through the best tick and its neighbours.
    """
    step = float(time[1] - time[0])
    reach = int(min(LAG_WINDOW_S, 0.25 * (time[-1] - time[0])) / step)

    def cost(ticks: np.ndarray) -> np.ndarray:
        shifts = ticks * step
        ref = path.at((time[None, :] - shifts[:, None]).ravel()).position.reshape(ticks.size, time.size, 3)
        return np.square(ref - position[None]).sum(axis=2).mean(axis=1)

    coarse = np.arange(-reach, reach + 1, LAG_COARSE_TICKS)
    centre = int(coarse[np.argmin(cost(coarse))])
    fine = np.arange(max(-reach, centre - LAG_COARSE_TICKS), min(reach, centre + LAG_COARSE_TICKS) + 1)
    values = cost(fine)
    best = int(np.argmin(values))
    if 0 < best < fine.size - 1:  # the vertex of the parabola through the best and its neighbours
        left, mid, right = values[best - 1 : best + 2]
        curvature = left - 2.0 * mid + right
        if curvature > 0:
            return float((fine[best] + 0.5 * (left - right) / curvature) * step)
    return float(fine[best] * step)


def _window_columns(figures: WindowFigures, joint_names: tuple[str, ...]) -> dict[str, float]:
    """The numbers the verdict read over the segment's final window (see :mod:`robotctl.analysis.verdicts`)."""
    out: dict[str, float] = {"verdict_window_s": figures.length, "window_saturated_fraction": figures.saturated}
    for j, name in enumerate(joint_names):
        out[f"window_max_error_deg.{name}"] = float(np.degrees(figures.max_error[j]))
        out[f"window_band_deg.{name}"] = float(np.degrees(figures.limit[j]))
        out[f"swing_hz.{name}"] = float(figures.swing_hz[j])
        out[f"chatter_share.{name}"] = float(figures.chatter[j])
    return out


def _joint_figures(
    traj: Trajectory,
    segment: Segment,
    rows: np.ndarray,
    t: np.ndarray,
    error: np.ndarray,
    applied: np.ndarray,
    saturated: np.ndarray,
    ms: MetricsSettings,
) -> dict[str, float]:
    """Per joint: step response (not for a motion), peak applied torque, final error, saturated fraction.

    ``rows`` are the segment's samples, ``applied`` those of them whose torque was applied.
    """
    q = traj.q_true[rows]
    band = np.radians(ms.settings.settling_band_deg)
    out: dict[str, float] = {}
    for j, name in enumerate(ms.joint_names):
        if segment.motion is None:
            for key, value in step_response(t, q[:, j], segment.q_d[j], band).items():
                out[f"{key}.{name}"] = value
        out[f"peak_torque_nm.{name}"] = float(np.abs(traj.tau_applied[applied, j]).max())
        out[f"final_error_deg.{name}"] = float(abs(np.degrees(error[-1, j])))
        out[f"saturated_fraction.{name}"] = float(saturated[:, j].mean())
    return out


def _lyapunov_figures(traj: Trajectory, rows: np.ndarray, ms: MetricsSettings) -> dict[str, float]:
    """V at the segment's start and end (J), the fraction of ticks it rose, its largest rise (J)."""
    if traj.lyapunov is None:
        return {}
    values = traj.lyapunov[rows]
    fraction, largest = increases(values, tolerance=ms.settings.lyapunov_tolerance)
    return {
        "lyapunov_start_j": float(values[0]),
        "lyapunov_end_j": float(values[-1]),
        "lyapunov_increase_fraction": fraction,
        "lyapunov_max_increase_j": largest,
    }


def _readings(t: np.ndarray, err_deg: np.ndarray, ms: MetricsSettings) -> dict[str, float]:
    """The spec's ``metrics.extra`` diagnostic readings (not eq. 19): time means over the segment, deg."""
    out: dict[str, float] = {}
    span = t[-1] - t[0]
    if "mean_error_norm" in ms.settings.extra:
        out["reading_mean_error_norm_deg"] = float(np.trapezoid(np.linalg.norm(err_deg, axis=1), t) / span)
    if "joint_rms" in ms.settings.extra:
        for j, name in enumerate(ms.joint_names):
            out[f"reading_rms_deg.{name}"] = time_rms(t, err_deg[:, j])
    return out


def time_rms(t: np.ndarray, x: np.ndarray) -> float:
    """RMS over time of a signal ``x`` ``(k,)`` sampled at ``t`` (s): sqrt(integral x^2 dt / T), trapezoid rule."""
    return float(np.sqrt(np.trapezoid(np.square(x), t) / (t[-1] - t[0])))


def _tracking_figures(traj: Trajectory, rows: np.ndarray, t: np.ndarray, ms: MetricsSettings) -> dict[str, float]:
    """A segment whose reference moves: RMS and largest ||q_ref - q|| and per joint (deg); the path error (m)."""
    q_ref, q = traj.q_ref[rows], traj.q_true[rows]
    err_deg = np.degrees(q_ref - q)
    norm = np.linalg.norm(err_deg, axis=1)
    out = {"rms_tracking_error_deg": time_rms(t, norm), "max_tracking_error_deg": float(norm.max())}
    for j, name in enumerate(ms.joint_names):
        out[f"rms_tracking_error_deg.{name}"] = time_rms(t, err_deg[:, j])
        out[f"max_tracking_error_deg.{name}"] = float(np.abs(err_deg[:, j]).max())
    if ms.ee_position is not None:
        path = np.linalg.norm(ms.ee_position(q) - ms.ee_position(q_ref), axis=1)
        out.update(rms_path_error_m=time_rms(t, path), max_path_error_m=float(path.max()))
    return out


def _target_figures(
    traj: Trajectory, segment: Segment, rows: np.ndarray, complete: bool, ms: MetricsSettings
) -> dict[str, float | int | str]:
    """A segment solved from a Cartesian target: its info, the Cartesian error at its end, Table 7's measure."""
    q = traj.q_true[rows]
    out: dict[str, float | int | str] = dict(segment.info)
    at_end = ms.ee_position(q[-1]) if ms.ee_position is not None and complete else None
    out["cartesian_error_m"] = float(np.linalg.norm(at_end - segment.target)) if at_end is not None else np.nan
    abs_err = np.abs(traj.q_ref[rows] - q).mean(axis=0)
    for j, name in enumerate(ms.joint_names):
        out[f"mean_abs_error_rad.{name}"] = float(abs_err[j])
    return out


def run_metrics(traj: Trajectory, schedule: Schedule, *, label: str, ms: MetricsSettings) -> pd.DataFrame:
    """One row per segment (column ``segment``: "0", "1", ...), plus a ``mean`` row when there are several."""
    import pandas as pd  # the tables' library, loaded when a table is made (tuning needs none)

    return pd.DataFrame(metrics_records(traj, schedule, label=label, ms=ms))


def metrics_records(
    traj: Trajectory, schedule: Schedule, *, label: str, ms: MetricsSettings
) -> list[dict[str, float | int | str]]:
    """The rows of :func:`run_metrics` as records (column -> value), for a table of many runs made at once
    (a sweep unit's, :func:`robotctl.sweep.execute.run_unit`: one frame instead of one a run)."""
    rows = [
        {"controller": label, "segment": str(i), **segment_metrics(traj, seg, ms)}
        for i, seg in enumerate(schedule.segments)
    ]
    if len(rows) > 1:
        rows.append(_mean_row(rows, label, traj.status))
    if any(seg.moving for seg in schedule.segments) and len(traj.time) > 1:
        columns = dict.fromkeys(c for row in rows for c in row)  # every row's, so that this one comes last
        rows = [{**{c: row.get(c, np.nan) for c in columns}, "tracking_l2_deg": np.nan} for row in rows]
        rows[-1]["tracking_l2_deg"] = l2_index(traj.time, np.degrees(traj.q_ref - traj.q_true))
    return rows


def _mean_row(rows: list[dict[str, float | int | str]], label: str, status: str) -> dict[str, float | int | str]:
    """The ``mean`` row of a run's segment rows: the mean of every number (tick counts summed), the worst verdict."""
    import pandas as pd

    frame = pd.DataFrame(rows)
    numeric = frame.select_dtypes("number")
    mean = numeric.mean()
    for col in ("saturated_ticks", "atanh_clipped_ticks"):
        mean[col] = numeric[col].sum()
    mean["t_start"], mean["t_end"] = frame["t_start"].min(), frame["t_end"].max()
    if "cartesian_error_m" in numeric:
        mean["max_cartesian_error_m"] = numeric["cartesian_error_m"].max()
    return {
        "controller": label,
        "segment": "mean",
        **mean.to_dict(),
        "status": status,
        "verdict": worst(list(frame["verdict"])),
    }
