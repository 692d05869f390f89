"""Bounded per-goal timing series: exact percentiles up to the reservoir, bounded memory beyond."""

import numpy as np
from unopush.service.timing import FloatRing, TimingSeries, newest_values, percentile


def test_exact_up_to_the_reservoir_with_the_newest_and_recent_values():
    values = np.random.default_rng(1).exponential(5.0, 500).tolist()
    s = TimingSeries(reservoir=500, recent=20)
    for v in values:
        s.add(v)
    for q in (50, 99):
        assert s.percentile(q) == float(np.percentile(values, q))
    assert s.last == values[-1] and list(s.recent) == values[-20:] and s.count == 500
    assert s.max == max(values)


def test_a_long_goal_keeps_a_bounded_uniform_sample():
    s = TimingSeries(reservoir=1000, recent=10)
    for v in range(100_000):
        s.add(float(v))
    assert len(s._sample) == 1000 and len(s.recent) == 10 and s.count == 100_000
    assert abs(s.percentile(50) - 50_000) < 5_000  # a uniform sample of the whole goal, not its start or end
    assert s.max == 99_999.0  # the maximum is exact beyond the reservoir


def test_empty_series_and_lists_give_zero():
    assert TimingSeries().percentile(50) == 0.0 and percentile([], 99) == 0.0


def test_a_released_series_keeps_its_recent_values_count_and_maximum_only():
    s = TimingSeries(reservoir=1000, recent=5)
    for v in range(50):
        s.add(float(v))
    s.release()
    assert len(s._sample) == 0 and list(s.recent) == [45.0, 46.0, 47.0, 48.0, 49.0]
    assert (s.count, s.max, s.last) == (50, 49.0, 49.0)


def test_the_status_takes_the_newest_values_across_goals_never_more_than_its_limit():
    older, newer = TimingSeries(recent=5), TimingSeries(recent=5)
    for v in range(10):
        older.add(float(v))
    for v in (100.0, 101.0, 102.0):
        newer.add(v)
    assert newest_values([older, newer], 6) == [7.0, 8.0, 9.0, 100.0, 101.0, 102.0]
    assert newest_values([older, newer], 2) == [101.0, 102.0]
    assert newest_values([older] * 100, 200) == [5.0, 6.0, 7.0, 8.0, 9.0] * 40  # 100 goals: the limit holds
    assert newest_values([], 3) == []


def test_a_float_ring_keeps_the_newest_values_in_order_in_a_fixed_array():
    ring = FloatRing(4)
    assert len(ring) == 0 and ring.newest(3) == [] and list(ring) == []
    for v in range(1, 4):
        ring.append(float(v))
    assert list(ring) == [1.0, 2.0, 3.0] and ring.newest(2) == [2.0, 3.0] and ring.newest(10) == [1.0, 2.0, 3.0]
    size = ring._values.buffer_info()[1]
    for v in range(4, 11):
        ring.append(float(v))
    assert list(ring) == [7.0, 8.0, 9.0, 10.0] and len(ring) == 4 and ring.newest(1) == [10.0]
    assert ring._values.buffer_info()[1] == size == 4  # allocated once, never grown
    assert ring.newest(0) == [] and ring.newest(-1) == []
    empty = FloatRing(0)
    empty.append(1.0)
    assert len(empty) == 0 and list(empty) == []


def test_a_released_series_drops_its_generator_too():
    s = TimingSeries(reservoir=4, recent=3)
    for v in range(10):
        s.add(float(v))
    s.release()
    assert s._random is None and len(s._sample) == 0 and list(s.recent) == [7.0, 8.0, 9.0] and s.max == 9.0
