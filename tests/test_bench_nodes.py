"""benchmarks/bench_nodes.py: the nodes' callbacks run as a closed lockstep loop (no timing)."""

import importlib.util
import pathlib

import pytest

pytestmark = pytest.mark.ros

BENCH = pathlib.Path(__file__).resolve().parents[1] / 'benchmarks' / 'bench_nodes.py'


@pytest.fixture
def bench(ros_env, monkeypatch):
    """The benchmark module, on the test's own DDS domain."""
    monkeypatch.setenv('ROS_DOMAIN_ID', ros_env['ROS_DOMAIN_ID'])
    spec = importlib.util.spec_from_file_location('bench_nodes', BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_loop_is_closed_and_every_message_is_recorded(bench):
    """Each period's command answers its IMU sample, the vehicle hovers, the bag has it all."""
    res = bench.run(300)
    assert res['calibrated'] and res['controller_mode'] == 'active'
    assert abs(res['position_m'][2] - 1.0) < 0.05                 # hover starts at 1 m
    rec = res['recorded']
    for topic in ('/clock', '/trt/ground_truth', '/trt/imu', '/trt/attitude',
                  '/trt/actuator_command', '/trt/controller_status'):
        assert rec[topic] == 300, topic
    assert rec['/trt/mag'] == 75 and rec['/trt/baro'] == 50          # every 4th, every 6th
    assert set(res['us_per_period']) == {'plant', 'estimator', 'controller', 'recorder'}


def test_bad_period_count_is_refused(bench, capsys):
    with pytest.raises(SystemExit):
        bench.main(['--periods', '1'])
    assert '--periods' in capsys.readouterr().err
