"""``trt plot``: outputs from a bag, clear errors for a missing or non-bag directory."""
import argparse
import json
import pathlib
import sys

import pytest

from trt_bringup import plot_cli

sys.path.insert(0, str(pathlib.Path(__file__).parent))  # the synthetic helper
from synthetic import write_bag  # noqa: E402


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
