"""``trt plot``: outputs from a bag, clear errors for a missing or non-bag directory."""
import argparse
import json
import pathlib
import sys

import pytest

from trt_bringup import plot_cli

sys.path.insert(0, str(pathlib.Path(__file__).parent))  # the synthetic helper
from synthetic import write_bag


def _run(argv):
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    plot_cli.register(sub)
    args = parser.parse_args(['plot', *argv])
    return args.func(args)


def test_plot_outputs(tmp_path):
    n = write_bag(tmp_path / 'run' / 'bag', duration=2.0)
    result = _run([str(tmp_path / 'run' / 'bag'), '--scenario', 'hover'])
    json.dumps(result)
    names = sorted(p.split('/')[-1] for p in result['files'])
    assert names == ['flight.png', 'path3d.png', 'report.html', 'trajectory.csv']
    assert (tmp_path / 'run' / 'plots' / 'report.html').stat().st_size > 1_000_000  # JS inline
    assert (tmp_path / 'run' / 'trajectory.csv').is_file()        # default out: the run dir
    assert result['topics']['/trt/ground_truth']['count'] == n
    assert result['metrics']['displacement_m']['x'] == pytest.approx(2.0)
    assert result['repaired'] is False


def test_plot_bag_without_ground_truth(tmp_path):
    write_bag(tmp_path / 'bag', duration=1.0, ground_truth=False)
    result = _run([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out')])
    assert [p.split('/')[-1] for p in result['files']] == ['flight.png', 'report.html']
    assert 'ground_truth' in result['notes'][0]


def test_plot_errors(tmp_path):
    with pytest.raises(ValueError, match='does not exist'):
        _run([str(tmp_path / 'missing')])
    (tmp_path / 'empty').mkdir()
    with pytest.raises(ValueError, match='not a rosbag2 bag'):
        _run([str(tmp_path / 'empty')])
    (tmp_path / 'junk').mkdir()
    (tmp_path / 'junk' / 'junk.mcap').write_bytes(b'not an mcap file at all')
    with pytest.raises(ValueError, match='junk'):
        _run([str(tmp_path / 'junk')])


def test_late_topics_are_named():
    """A topic whose first message comes 0.5 s or more after the others' is reported."""
    import numpy as np

    from trt_bringup import bagio, plot_cli

    def series(topic, t0):
        t = np.arange(t0, 4.0, 0.01)
        return bagio.Series(topic, 'x/msg/Y', t, t, {})

    s = {'/a': series('/a', 0.0), '/b': series('/b', 0.49), '/c': series('/c', 3.38)}
    assert plot_cli.late_topics(s) == {'/c': pytest.approx(3.38)}
    s['/e'] = bagio.Series('/e', 'x/msg/Y', np.array([]), np.array([]), {})
    del s['/c']
    assert plot_cli.late_topics(s) == {} and plot_cli.late_topics({}) == {}


def test_the_read_takes_no_more_memory_for_a_longer_flight(tmp_path, monkeypatch):
    """A flight 8 times longer: about the same peak of traced allocations while streaming.

    Small batches and plot envelopes so that both flights are read in many batches and
    decimated; the peak is taken from the start to the plots (what the bag's length could
    make grow: the batches, the metrics' and writers' state, the envelopes), and what the
    plots and the report are handed is bounded (they draw it, whatever the flight's length).
    Keeping the decoded columns would add ``whole``; the reader's index of the bag's chunks
    grows a little with the bag.
    """
    import gc
    import tracemalloc

    from trt_bringup import bagio, envelope, plotting

    monkeypatch.setattr(bagio, 'BATCH_BYTES', 64_000)
    monkeypatch.setattr(envelope, 'MAX_BUCKETS', 100)
    handed = []
    plot_all = plotting.plot_all

    def measured(series, *args, **kwargs):
        handed.append((tracemalloc.get_traced_memory()[1], {t: len(s) for t, s in
                                                            series.items()},
                       len(kwargs['traj'])))
        return plot_all(series, *args, **kwargs)
    monkeypatch.setattr(plotting, 'plot_all', measured)
    bags = {}
    for seconds in (3.0, 24.0):
        bags[seconds] = tmp_path / f'{seconds:g}' / 'bag'
        write_bag(bags[seconds], duration=seconds)
        plot_cli.make_outputs(bags[seconds], tmp_path / f'warm{seconds:g}')   # imports
    handed.clear()
    for seconds, bag in bags.items():
        gc.collect()
        tracemalloc.start()
        try:
            result = plot_cli.make_outputs(bag, tmp_path / f'{seconds:g}')
        finally:
            tracemalloc.stop()
        assert result['metrics']['duration_s'] == pytest.approx(seconds)
        assert (tmp_path / f'{seconds:g}' / 'plots' / 'report.html').is_file()
    whole = sum(v.nbytes for s in bagio.read_bag(bag, topics=plot_cli.PLOT_TOPICS).values()
                for v in s.fields.values())          # the longer flight's decoded columns
    (short, short_sizes, _), (long, long_sizes, long_rows) = handed
    assert long - short < 0.5 * whole, (short, long, whole)
    assert max(long_sizes.values()) <= 4 * 100 + 2 and long_rows <= 4 * 100 + 2
    assert long_sizes.keys() == short_sizes.keys() == {'/trt/attitude', '/trt/setpoint',
                                                        '/trt/actuator_command'}
