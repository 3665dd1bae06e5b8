"""benchmarks/spy_summary.py: shares of a py-spy profile's loop samples."""

import importlib.util
import pathlib

import pytest

SPEC = importlib.util.spec_from_file_location(
    'spy_summary', pathlib.Path(__file__).resolve().parents[1] / 'benchmarks' / 'spy_summary.py')
spy = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(spy)

LOOP = '<module> (x.py:1);fly (fly.py:9);_spin_until (fly.py:300)'


def test_samples_split_into_executor_publish_and_callbacks():
    lines = [
        '<module> (x.py:1);import_stuff (y.py:2) 50',                       # outside the loop
        f'{LOOP} 20',                                                        # executor C++
        f'{LOOP};PlantNode._on_command (p.py:1);Sim.step (s.py:3) 30',
        f'{LOOP};PlantNode._on_command (p.py:1);Publisher.publish (pub.py:7) 25',
        f'{LOOP};EstimatorNode._on_imu (e.py:4) 25',
        '',
    ]
    res = spy.summarize(lines)
    assert res['samples'] == 100
    assert res['shares'] == {'PlantNode._on_command': 0.30, 'publish': 0.25,
                             'EstimatorNode._on_imu': 0.25, 'executor': 0.20}


def test_bad_input_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(ValueError, match='no samples inside'):
        spy.summarize(['<module> (x.py:1) 5'])
    with pytest.raises(ValueError, match='not a py-spy raw line'):
        spy.summarize([f'{LOOP} many'])
    with pytest.raises(SystemExit):
        spy.main([str(tmp_path / 'missing.txt')])
    assert 'missing.txt' in capsys.readouterr().err
