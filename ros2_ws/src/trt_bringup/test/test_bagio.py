"""Bag reading into series, trajectory.csv at 100 Hz with the exact header."""
import math
import pathlib
import sys

import numpy as np
import pytest

from trt_bringup import bagio

sys.path.insert(0, str(pathlib.Path(__file__).parent))  # the synthetic helper
import itertools

from synthetic import truth, write_bag


def test_read_bag_series(tmp_path):
    n = write_bag(tmp_path / 'bag')
    series = bagio.read_bag(tmp_path / 'bag')
    gt = series['/trt/ground_truth']
    assert gt.msgtype == 'trt_msgs/msg/VehicleState' and len(gt) == n
    assert gt.t[0] == 0.0 and gt.t[-1] == pytest.approx(4.0)
    assert gt['thrust'].shape == (n, 3)
    assert gt['position.y'][-1] == pytest.approx(8.0)
    assert len(series['/trt/setpoint']) == len(range(0, n, 6))
    info = bagio.bag_info(tmp_path / 'bag')
    assert info['topics']['/trt/attitude'] == {'type': 'trt_msgs/msg/Attitude', 'count': n}


def test_trajectory_csv(tmp_path):
    write_bag(tmp_path / 'bag')
    gt = bagio.read_bag(tmp_path / 'bag', topics=[bagio.GROUND_TRUTH])[bagio.GROUND_TRUTH]
    rows = bagio.write_trajectory_csv(gt, tmp_path / 'trajectory.csv')
    lines = (tmp_path / 'trajectory.csv').read_text().splitlines()
    assert lines[0] == 't,x,y,z,roll,pitch,yaw,p,q,r,F1,F2,F3,a1,a2,a3'
    data = np.loadtxt(tmp_path / 'trajectory.csv', delimiter=',', skiprows=1)
    assert rows == len(data) == 401                     # 0 .. 4 s at 100 Hz
    assert np.allclose(np.diff(data[:, 0]), 0.01)
    for row in data[::37]:
        s = truth(row[0])
        assert row[1:4] == pytest.approx(s['pos'], abs=2e-5)     # linear interp of t^2
        assert row[4] == pytest.approx(s['euler'][0], abs=1e-5)
        yaw = math.remainder(s['euler'][2], 2 * math.pi)
        assert row[6] == pytest.approx(yaw, abs=1e-6)            # wrapped, not swept
        assert row[10:13] == pytest.approx(s['thrust'], abs=0.05)
        assert row[13:16] == pytest.approx(s['tilt'], abs=1e-6)
    assert np.all(np.abs(data[:, 6]) <= math.pi)


def test_wall_clock_bag_starts_at_zero(tmp_path):
    write_bag(tmp_path / 'bag', duration=1.0, ground_truth=False, wall_offset=1.7e9)
    series = bagio.read_bag(tmp_path / 'bag')
    att = series['/trt/attitude']
    assert att.t[0] == pytest.approx(0.0) and att.t[-1] == pytest.approx(1.0, abs=1e-6)
    assert bagio.GROUND_TRUTH not in series
    with pytest.raises(ValueError, match='ground truth'):
        bagio.trajectory(series.get(bagio.GROUND_TRUTH))


def test_not_a_bag(tmp_path):
    with pytest.raises(ValueError, match='does not exist'):
        bagio.read_bag(tmp_path / 'nope')
    with pytest.raises(ValueError, match='not a rosbag2 bag'):
        bagio.read_bag(tmp_path)


def _slice(series, part):
    return bagio.Series(series.topic, series.msgtype, series.t[part], series.log_t[part],
                        {k: v[part] for k, v in series.fields.items()})


def test_iter_bag_streams_bounded_chunks_that_join_to_read_bag(tmp_path):
    """Small batches: every chunk holds at most max_bytes of messages; together, read_bag."""
    n = write_bag(tmp_path / 'bag', duration=2.0)
    whole = bagio.read_bag(tmp_path / 'bag')
    limit = 20_000
    chunks = list(bagio.iter_bag(tmp_path / 'bag', max_bytes=limit))
    assert len(chunks) > 10
    per_topic = {}
    for c in chunks:
        assert len(c) * bagio.MESSAGE_BYTES < limit + 400       # (one message over at most)
        per_topic.setdefault(c.topic, []).append(c)
    assert per_topic.keys() == whole.keys()
    for topic, parts in per_topic.items():
        joined = bagio._concat(parts[0].msgtype, parts)
        assert np.array_equal(joined.t, whole[topic].t)
        assert joined.fields.keys() == whole[topic].fields.keys()
        for k, v in whole[topic].fields.items():
            assert np.array_equal(joined[k], v), (topic, k)
    assert len(whole['/trt/ground_truth']) == n


@pytest.mark.parametrize('pieces', [1, 3, 50, 601])
def test_the_resampler_in_chunks_gives_the_whole_trajectory(tmp_path, pieces):
    write_bag(tmp_path / 'bag', duration=2.0)
    gt = bagio.read_bag(tmp_path / 'bag', topics=[bagio.GROUND_TRUTH])[bagio.GROUND_TRUTH]
    whole = bagio.trajectory(gt)
    r = bagio.Resampler()
    cuts = np.linspace(0, len(gt), pieces + 1).astype(int)
    rows = [r.add(_slice(gt, slice(a, b))) for a, b in itertools.pairwise(cuts)]
    streamed = np.vstack([*rows, r.finish()])
    assert streamed.shape == whole.shape == (201, 16)
    assert np.allclose(streamed, whole, rtol=1e-12, atol=1e-12)
    assert r.rows == 201


def test_the_csv_is_written_as_rows_come(tmp_path):
    out = bagio.TrajectoryCsv(tmp_path / 'sub' / 'trajectory.csv')
    out.write(np.empty((0, 16)))
    assert not out.path.exists()
    rows = np.arange(48, dtype=float).reshape(3, 16)
    out.write(rows[:2])
    out.write(rows[2:])
    out.close()
    data = np.loadtxt(out.path, delimiter=',', skiprows=1)
    assert out.path.read_text().splitlines()[0] == bagio.CSV_HEADER
    assert np.array_equal(data, rows) and out.rows == 3
