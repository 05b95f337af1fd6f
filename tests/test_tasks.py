"""Reference schedules."""

from __future__ import annotations

import numpy as np

from robotctl.tasks import (
    Sinusoid,
    minimum_jerk_trajectory,
    random_setpoints,
    setpoint,
    sine_trajectory,
    waypoints,
)


def test_setpoint_reference_is_constant() -> None:
    s = setpoint(np.zeros(3), np.full(3, 0.5), 1.0)
    ref = s.reference(0.0025)
    assert ref.shape == (401, 3)
    assert (ref == 0.5).all()


def test_random_setpoints_follow_the_seed_and_the_range() -> None:
    a = random_setpoints(np.zeros(3), count=20, hold=5.0, low=np.zeros(3), high=np.full(3, np.pi / 4), seed=7)
    b = random_setpoints(np.zeros(3), count=20, hold=5.0, low=np.zeros(3), high=np.full(3, np.pi / 4), seed=7)
    c = random_setpoints(np.zeros(3), count=20, hold=5.0, low=np.zeros(3), high=np.full(3, np.pi / 4), seed=8)
    np.testing.assert_array_equal(a.q_d_matrix(), b.q_d_matrix())
    assert not np.array_equal(a.q_d_matrix(), c.q_d_matrix())
    q = a.q_d_matrix()
    assert q.shape == (20, 3) and (q >= 0).all() and (q <= np.pi / 4).all()
    assert a.duration == 100.0


def test_each_sample_takes_the_set_point_of_its_segment() -> None:
    s = random_setpoints(np.zeros(2), count=3, hold=1.0, low=np.zeros(2), high=np.ones(2), seed=0)
    ref = s.reference(0.25)  # samples at 0, 0.25, ..., 3.0
    q = s.q_d_matrix()
    np.testing.assert_array_equal(ref[:4], np.repeat(q[:1], 4, axis=0))  # [0, 1): first set-point
    np.testing.assert_array_equal(ref[4], q[1])  # the switch happens at t = 1
    np.testing.assert_array_equal(ref[-1], q[2])  # the closing sample belongs to the last


def _central_difference(x: np.ndarray, dt: float) -> np.ndarray:
    return (x[2:] - x[:-2]) / (2 * dt)


def test_a_held_reference_has_no_rates() -> None:
    assert setpoint(np.zeros(3), np.full(3, 0.5), 1.0).reference_rates(0.0025) is None


def test_sinusoid_rates_are_the_derivatives_of_its_positions() -> None:
    motion = Sinusoid(np.array([0.5, 0.2]), np.array([0.5, 2.0]), np.array([0.3, -1.0]), np.array([0.1, 0.7]))
    s = sine_trajectory(np.zeros(2), motion, 2.0)
    dt = 1e-4
    q, (v, a) = s.reference(dt), s.reference_rates(dt)
    t = np.arange(q.shape[0]) * dt
    expected = motion.amplitude * np.sin(2 * np.pi * motion.frequency * t[:, None] + motion.phase) + motion.offset
    np.testing.assert_allclose(q, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v[1:-1], _central_difference(q, dt), rtol=0, atol=1e-5)
    np.testing.assert_allclose(a[1:-1], _central_difference(v, dt), rtol=0, atol=1e-4)
    assert s.segments[0].moving and len(s.segments) == 1
    np.testing.assert_array_equal(s.segments[0].q_d, q[-1])  # where it ends


def test_minimum_jerk_waypoints_pass_each_point_at_its_time_at_rest() -> None:
    points = np.array([[0.0, 0.0], [1.0, -0.5], [0.2, 0.3]])
    s = minimum_jerk_trajectory(np.zeros(2), np.array([0.0, 1.0, 1.5]), points)
    dt = 1e-4
    q, (v, a) = s.reference(dt), s.reference_rates(dt)
    for time, point in zip((0.0, 1.0, 1.5), points, strict=True):
        k = round(time / dt)
        np.testing.assert_allclose(q[k], point, atol=1e-12)
        np.testing.assert_allclose(v[k], 0.0, atol=1e-6)
    np.testing.assert_allclose(v[1:-1], _central_difference(q, dt), rtol=0, atol=1e-5)
    # the jerk jumps at a waypoint (acceleration is continuous): a difference across it is off by ~ dt * jerk
    np.testing.assert_allclose(a[1:-1], _central_difference(v, dt), rtol=0, atol=0.05)
    assert len(s.segments) == 2 and all(seg.moving for seg in s.segments)
    # the largest speed of a minimum-jerk move is 15/8 of its mean speed, at mid-move
    np.testing.assert_allclose(np.abs(v[round(0.5 / dt), 0]), 15 / 8 * 1.0 / 1.0, rtol=1e-9)


def test_transitions_have_rates_and_their_holds_none() -> None:
    s = waypoints(np.zeros(1), np.array([[1.0], [0.0]]), hold=0.5, transition=0.5)
    dt = 1e-3
    q, (v, a) = s.reference(dt), s.reference_rates(dt)
    np.testing.assert_allclose(v[1:-1], _central_difference(q, dt), rtol=0, atol=1e-4)
    held = (np.arange(q.shape[0]) * dt % 1.0) >= 0.5 + 1e-9
    assert (v[held] == 0).all() and (a[held] == 0).all()
    assert (v[~held][1:] != 0).any()
