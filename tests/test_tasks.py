"""Reference schedules."""

from __future__ import annotations

import numpy as np

from robotctl.tasks import random_setpoints, setpoint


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
