"""benchmarks/bench_nodes.py: the nodes' callbacks run as a closed lockstep loop (no timing)."""

import pytest

pytestmark = pytest.mark.ros


@pytest.fixture
def bench(load_bench):
    """The benchmark module, on the test's own DDS domain."""
    return load_bench('bench_nodes')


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
