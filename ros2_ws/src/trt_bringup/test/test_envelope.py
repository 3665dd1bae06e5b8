"""The plot envelope: bounded however many rows, every peak kept, short series as they are."""
import numpy as np
import pytest

from trt_bringup.envelope import Envelope


def test_a_short_series_is_kept_as_it_is():
    rows = np.column_stack([np.arange(100) * 0.01, np.sin(np.arange(100))])
    env = Envelope(max_buckets=100)
    env.add(rows[:37])
    env.add(rows[37:])
    assert np.array_equal(env.rows(), rows) and np.array_equal(env.first_rows(), rows)


@pytest.mark.parametrize('chunk', [1, 999, 50_000])
def test_a_long_series_stays_bounded_and_keeps_its_extremes(chunk):
    rng = np.random.default_rng(1)
    n = 200_003
    rows = np.column_stack([np.arange(n) * 0.01, rng.normal(size=n), np.cumsum(rng.normal(
        size=n))])
    rows[123_457, 1] = 99.0                  # a spike
    env = Envelope(max_buckets=500)
    for a in range(0, n, chunk):
        env.add(rows[a:a + chunk])
        assert env._buckets <= 1000
    out = env.rows()
    assert len(out) <= 2 * 1001
    assert np.all(np.diff(out[:, 0]) >= 0)
    for i in (1, 2):
        assert out[:, i].max() == rows[:, i].max() and out[:, i].min() == rows[:, i].min()
    assert out[0, 0] == 0.0 and out[-1, 0] == rows[-1, 0]
    path = env.first_rows()
    assert np.array_equal(path[0], rows[0]) and np.array_equal(path[-1], rows[-1])
    assert len(path) <= 1002
    assert Envelope().rows() is None and Envelope().first_rows() is None
