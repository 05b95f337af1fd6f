"""Plain progress lines when stderr is not a terminal: the first at once, then at most every 10 s."""

from __future__ import annotations

import io

from robotctl.cli.progress import PLAIN_INTERVAL, PlainProgress, duration


class Clock:
    """A clock the test moves by hand (seconds)."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_a_line_once_work_is_done_then_one_per_interval_with_rate_and_time_left() -> None:
    clock, stream = Clock(), io.StringIO()
    with PlainProgress(clock=clock, stream=stream) as bar:
        task = bar.add_task("pd", total=1000)
        bar.update(task, completed=0)  # nothing done yet: no line
        clock.now = 0.5
        bar.update(task, completed=100)
        clock.now = 5.0
        bar.update(task, completed=200)  # within the interval: no line
        clock.now = 0.5 + PLAIN_INTERVAL
        bar.update(task, completed=500)
        clock.now += 1.0
        bar.update(task, completed=600, description="pd, segment 2")  # within the interval again
    assert stream.getvalue().splitlines() == ["pd: 100/1000 (10 %)", "pd: 500/1000 (50 %), 40/s, 12 s left"]


def test_tasks_are_counted_apart_and_a_finished_task_has_no_time_left() -> None:
    clock, stream = Clock(), io.StringIO()
    bar = PlainProgress(clock=clock, stream=stream)
    a, b = bar.add_task("a", total=10), bar.add_task("b", total=4)
    bar.update(a, completed=1)
    bar.update(b, completed=1)
    clock.now = 20.0
    bar.update(a, completed=10)
    assert stream.getvalue().splitlines() == ["a: 1/10 (10 %)", "b: 1/4 (25 %)", "a: 10/10 (100 %), 0.45/s"]


def test_durations_read_as_a_person_would_say_them() -> None:
    assert [duration(s) for s in (0.4, 12.4, 200, 7500)] == ["0 s", "12 s", "3 min 20 s", "2 h 5 min"]


def test_the_line_pattern_matches_every_line_and_no_table_row() -> None:
    from robotctl.cli.progress import LINE, line

    for args in (("pd", 400, 40000, None), ("A run 1/200 ga", 1, 5400, 65.8), ("x", 5, 5, 2.0), ("y", 3, 0, None)):
        assert LINE.match(line(*args)), line(*args)
    assert not LINE.match("run folder: experiments/compare_setpoint/20261215-180102")
    assert not LINE.match("check: 6 of 40 conditions fail: pd: first_tick_torque (elbow)")
