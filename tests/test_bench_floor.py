"""benchmarks/bench_graph_floor.py: the stand-in graph has ``trt fly``'s topology (no timing)."""

import os

import pytest

pytestmark = pytest.mark.ros


@pytest.fixture
def floor(load_bench):
    """The benchmark module, on the test's own DDS domain."""
    return load_bench('bench_graph_floor')


def _rates(graph):
    """Messages per period of every topic, propagated from one command per period."""
    rate = {'/trt/actuator_command': 1.0}
    for _ in graph:
        for trigger, outputs, _others in graph.values():
            if trigger in rate:
                for topic, every in outputs:
                    rate[topic] = rate[trigger] / every
    return rate


def test_payloads_are_the_real_nodes_bytes(floor):
    """Each stand-in payload decodes as its topic's type."""
    from rclpy.serialization import deserialize_message
    types = floor.types()
    for topic, data in floor.payloads().items():
        deserialize_message(data, types[topic])


@pytest.mark.parametrize('recorder,intra', [(True, False), (False, False), (True, True)])
def test_deliveries_per_period_follow_the_topology(floor, recorder, intra):
    """Counted deliveries per period = the rates of the subscribed topics (nothing dropped)."""
    rate = _rates(floor.GRAPH)
    assert set(rate) == set(floor.types())          # every topic is published by someone
    others = [t for _trig, _outs, extra in floor.GRAPH.values() for t in extra]
    counted = others + ([*floor.types(), '/clock'] if recorder else [])
    expected = sum(rate[t] for t in counted)
    r = floor.run(240, recorder=recorder, intra=intra)
    assert r['periods'] == 240
    assert r['deliveries_per_period'] == pytest.approx(expected, abs=0.1)
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


@pytest.mark.parametrize('intra', [False, True])
def test_ring_goes_round_as_many_times_as_asked(floor, intra):
    """The reference ring: three nodes, one message per node per cycle, no loss."""
    r = floor.run_ring(300, intra=intra)
    assert r['delivered_intra'] == (3 * 300 if intra else None)
    assert r['cycles'] == 300 and r['wall_s'] > 0
    assert r['cycles_per_s'] == pytest.approx(300 / r['wall_s'])
