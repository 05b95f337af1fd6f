"""Cartesian paths: geometry, timing laws, orientation, their velocities and accelerations exact; quaternions."""

from __future__ import annotations

import numpy as np
import pytest

from robotctl import rotations
from robotctl.errors import RobotctlError
from robotctl.paths import Circle, Line, PathMotion, Quintic, Trapezoidal, plane_axes, sample


def finite_difference(f, t: np.ndarray, h: float = 1e-6) -> np.ndarray:
    return (f(t + h) - f(t - h)) / (2 * h)


@pytest.mark.parametrize(
    "law", [Trapezoidal(0.6283, 0.1, 0.5), Trapezoidal(0.01, 0.1, 0.5), Quintic(0.3, 2.0), Quintic.peaking(0.3, 0.1)]
)
def test_timing_laws_go_from_rest_to_rest_and_their_derivatives_are_exact(law) -> None:
    T = law.duration
    s, s_dot, s_ddot = law.at(np.array([0.0, T]))
    np.testing.assert_allclose(s, [0.0, law.length], atol=1e-15)
    np.testing.assert_allclose(s_dot, 0.0, atol=1e-12)
    t = np.linspace(0.013, T - 0.013, 57)  # away from the corners of the trapezoid's acceleration
    corners = [law.peak / law.accel, T - law.peak / law.accel] if isinstance(law, Trapezoidal) else []
    t = t[np.all(np.abs(t[:, None] - np.array(corners or [-1.0])[None]) > 1e-4, axis=1)]
    np.testing.assert_allclose(finite_difference(lambda x: law.at(x)[0], t), law.at(t)[1], atol=1e-8)
    np.testing.assert_allclose(finite_difference(lambda x: law.at(x)[1], t), law.at(t)[2], atol=1e-6)
    assert law.at(np.array([-1.0, T + 1.0]))[0].tolist() == [0.0, law.length]  # held before and after


def test_trapezoid_duration_and_peak_and_its_triangle() -> None:
    circle = Trapezoidal(2 * np.pi * 0.1, 0.1, 0.5)
    assert circle.duration == pytest.approx(2 * np.pi * 0.1 / 0.1 + 0.1 / 0.5)  # 6.4832 s
    assert circle.peak == 0.1 and circle.at(np.array([3.0]))[1][0] == pytest.approx(0.1)
    short = Trapezoidal(0.01, 0.1, 0.5)  # too short to reach 0.1 m/s: a triangle
    assert short.peak == pytest.approx(np.sqrt(0.01 * 0.5)) and short.duration == pytest.approx(2 * np.sqrt(0.01 / 0.5))
    lasting = Trapezoidal.lasting(0.3, 4.0, 0.5)
    assert lasting.duration == pytest.approx(4.0) and lasting.at(np.array([4.0]))[0][0] == pytest.approx(0.3)
    with pytest.raises(RobotctlError, match="at least 0.075 m/s\\^2"):
        Trapezoidal.lasting(0.3, 4.0, 0.05)


def test_the_quintic_peaks_at_1_875_length_over_duration() -> None:
    law = Quintic.peaking(0.3, 0.1)
    assert law.duration == pytest.approx(5.625)
    assert law.at(np.array([law.duration / 2]))[1][0] == pytest.approx(0.1)


@pytest.mark.parametrize(
    "geometry",
    [
        Line(np.array([0.1, -0.2, 0.3]), np.array([0.4, 0.1, 0.2])),
        Circle(np.array([0.3, 0.0, 0.3]), 0.1, np.array([0.0, 0.0, 1.0])),
        Circle(np.array([0.3, 0.1, 0.3]), 0.05, np.array([1.0, 1.0, 0.5]), phase=0.7),
    ],
)
def test_geometry_is_by_arc_length_and_its_distance_is_exact(geometry) -> None:
    s = np.linspace(0.0, geometry.length, 41)
    p, dp, ddp = geometry.point(s)
    np.testing.assert_allclose(np.linalg.norm(dp, axis=1), 1.0)  # unit speed in s
    np.testing.assert_allclose(finite_difference(lambda x: geometry.point(x)[0], s), dp, atol=1e-8)
    np.testing.assert_allclose(finite_difference(lambda x: geometry.point(x)[1], s), ddp, atol=1e-5)
    np.testing.assert_allclose(geometry.distance(p), 0.0, atol=1e-15)
    normal = np.cross(dp[5], ddp[5]) if isinstance(geometry, Circle) else np.cross(dp[5], [0.0, 0.0, 1.0])
    off = p[5] + 0.01 * normal / np.linalg.norm(normal)
    assert geometry.distance(off[None])[0] == pytest.approx(0.01)


def test_a_circle_starts_on_its_first_axis_and_turns_counter_clockwise_about_its_normal() -> None:
    circle = Circle(np.array([0.3, 0.0, 0.3]), 0.1, np.array([0.0, 0.0, 1.0]))
    p, dp, _ = circle.point(np.array([0.0]))
    np.testing.assert_allclose(p[0], [0.4, 0.0, 0.3], atol=1e-15)
    np.testing.assert_allclose(dp[0], [0.0, 1.0, 0.0], atol=1e-15)
    u, v = plane_axes(np.array([1.0, 0.0, 0.0]))  # a normal along x: the first axis is world y
    np.testing.assert_allclose(u, [0.0, 1.0, 0.0])
    np.testing.assert_allclose(np.cross(u, v), [1.0, 0.0, 0.0])


def test_a_traversal_has_the_velocity_and_acceleration_of_its_pose() -> None:
    first = rotations.from_rotation_vector(np.array([0.1, 0.2, -0.3]))
    last = rotations.from_rotation_vector(np.array([-0.4, 0.5, 0.2]))
    motion = PathMotion(
        Line(np.array([0.3, 0.0, 0.2]), np.array([0.4, 0.1, 0.3])), Quintic(0.1 * np.sqrt(3), 2.0), 0.5, (first, last)
    )
    t = np.linspace(0.51, 2.49, 45)  # within the traversal (0.5 s to 2.5 s): the held ends have kinks
    ref = motion.at(t)
    np.testing.assert_allclose(finite_difference(lambda x: motion.at(x).position, t), ref.velocity[:, :3], atol=1e-8)
    np.testing.assert_allclose(finite_difference(lambda x: motion.at(x).velocity, t), ref.acceleration, atol=1e-6)
    # angular velocity: q(t + h) = exp(w h) q(t), so w = log(q(t + h) q(t - h)^-1) / 2h
    h = 1e-6
    turn = rotations.orientation_error(motion.at(t + h).quat, motion.at(t - h).quat) / (2 * h)
    np.testing.assert_allclose(turn, ref.velocity[:, 3:], atol=1e-7)
    still = motion.at(np.array([0.0, 9.0]))
    assert not still.velocity.any() and not still.acceleration.any()
    np.testing.assert_allclose(motion.at(np.array([0.0])).quat[0], first)  # held before the start
    assert rotations.angle_between(motion.at(np.array([9.0])).quat[0], last) < 1e-12  # and after the end


def test_traversals_back_to_back_and_a_free_orientation_has_none() -> None:
    line = Line(np.zeros(3), np.array([0.1, 0.0, 0.0]))
    there = PathMotion(line, Quintic(0.1, 1.0), 0.0)
    back = PathMotion(Line(line.end, line.start), Quintic(0.1, 1.0), 1.0)
    ref = sample([there, back], [1.0, 2.0], np.array([0.0, 0.5, 1.0, 1.5, 2.0]))
    assert ref.quat is None and ref.rows == 3
    np.testing.assert_allclose(ref.position[:, 0], [0.0, 0.05, 0.1, 0.05, 0.0], atol=1e-15)
    held = PathMotion(line, Quintic(0.1, 1.0), 0.0, (np.array([1.0, 0, 0, 0]), np.array([1.0, 0, 0, 0])))
    with pytest.raises(RobotctlError, match="all hold an orientation, or none"):
        sample([held, back], [1.0, 2.0], np.array([0.0]))


def test_rotation_vectors_round_trip_and_the_error_turns_actual_into_goal() -> None:
    rng = np.random.default_rng(3)
    v = rng.normal(size=(20, 3))
    v *= (np.pi * 0.99 * rng.random(20) / np.linalg.norm(v, axis=1))[:, None]
    q = rotations.from_rotation_vector(v)
    np.testing.assert_allclose(rotations.rotation_vector(q), v, atol=1e-12)
    np.testing.assert_allclose(rotations.rotation_vector(-q), v, atol=1e-12)  # q and -q: one rotation
    actual = rotations.normalised(rng.normal(size=(20, 4)))
    error = rotations.orientation_error(q, actual)
    np.testing.assert_allclose(
        np.abs(np.sum(rotations.multiply(rotations.from_rotation_vector(error), actual) * q, 1)), 1
    )
    np.testing.assert_allclose(rotations.angle_between(q, actual), np.linalg.norm(error, axis=1), atol=1e-7)
    np.testing.assert_allclose(rotations.rotate(q[0], np.zeros(3)), 0.0)
