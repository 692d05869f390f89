"""Bounded per-goal timing series: exact percentiles up to the reservoir, bounded memory beyond."""

import numpy as np
from unopush.service.timing import TimingSeries, percentile


def test_exact_up_to_the_reservoir_with_the_newest_and_recent_values():
    values = np.random.default_rng(1).exponential(5.0, 500).tolist()
    s = TimingSeries(reservoir=500, recent=20)
    for v in values:
        s.add(v)
    for q in (50, 99):
        assert s.percentile(q) == float(np.percentile(values, q))
    assert s.last == values[-1] and list(s.recent) == values[-20:] and s.count == 500


def test_a_long_goal_keeps_a_bounded_uniform_sample():
    s = TimingSeries(reservoir=1000, recent=10)
    for v in range(100_000):
        s.add(float(v))
    assert len(s._sample) == 1000 and len(s.recent) == 10 and s.count == 100_000
    assert abs(s.percentile(50) - 50_000) < 5_000  # a uniform sample of the whole goal, not its start or end


def test_empty_series_and_lists_give_zero():
    assert TimingSeries().percentile(50) == 0.0 and percentile([], 99) == 0.0
