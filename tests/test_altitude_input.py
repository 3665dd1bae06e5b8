"""The controller's and mapper's altitude input (``trt_control.node_common.AltitudeInput``).

The freshness rule on every source (a future stamp is rejected, never adopted), the
estimate's height taken only where the estimator has one, and the mapper's deterministic
choice of the estimate stamped before its own time. No ROS graph: a stand-in node records the
subscriptions and the warnings, and the callbacks get CDR bytes as rclpy would hand them.
"""

import math

import pytest
from rclpy.serialization import serialize_message

from trt_control import conversions as ccv
from trt_control.node_common import ALTITUDE_SOURCES, AltitudeInput
from trt_sim import conversions as scv
from trt_sim.sensors import altitude_from_pressure, pressure_from_altitude

MS = 1_000_000


class _Logger:
    def __init__(self):
        self.warnings = []

    def warning(self, text, **_kw):
        self.warnings.append(text)


class _Node:
    """What AltitudeInput uses of a node: subscriptions and a logger."""

    def __init__(self):
        self.subs = {}
        self.logger = _Logger()

    def create_subscription(self, _type, topic, callback, _qos, raw=False):
        assert raw
        self.subs[topic] = callback

    def get_logger(self):
        return self.logger


def _input(source, feed=False, timeout_s=0.2):
    node, clock = _Node(), {'now': 0}
    alt = AltitudeInput(node, source, lambda: clock['now'], timeout_s=timeout_s, feed=feed)
    return alt, node, clock


def _estimate(t_ns, z, vz, z_var=0.01, valid=True):
    return serialize_message(ccv.attitude_msg(
        t_ns, (1.0, 0.0, 0.0, 0.0), (0.0,) * 3, (0.0,) * 3, True, 0, valid=valid,
        velocity=(0.1, 0.2, vz), velocity_cov=(0.01,) * 9, position=(5.0, 6.0, z),
        position_cov=(0.0,) * 8 + (z_var,), estimator=4))


def test_a_future_barometer_sample_is_rejected_and_later_ones_used():
    """One sample stamped 1000 s ahead must not make every real one look old."""
    alt, node, clock = _input('baro')
    on_baro = node.subs['/trt/baro']
    p = float(pressure_from_altitude(2.0))
    clock['now'] = 20 * MS
    on_baro(serialize_message(scv.baro_msg(20 * MS, p)))
    assert alt.value_at(20 * MS) == pytest.approx(altitude_from_pressure(p))
    on_baro(serialize_message(scv.baro_msg(1000 * 10**9, p)))         # from the future
    assert alt.stream.counts.future == 1
    clock['now'] = 40 * MS
    on_baro(serialize_message(scv.baro_msg(40 * MS, float(pressure_from_altitude(3.0)))))
    assert alt.value_at(40 * MS) == pytest.approx(3.0, abs=1e-6)
    assert alt.climb_rate_at(40 * MS) is None                  # the barometer gives no rate
    assert alt.value_at(40 * MS + 201 * MS) is None            # stale after 0.2 s
    on_baro(serialize_message(scv.baro_msg(60 * MS, math.nan)))    # not finite: rejected
    assert alt.rejected == 2 and alt.value_at(60 * MS) == pytest.approx(3.0, abs=1e-6)


def test_the_estimate_gives_height_and_climb_rate_where_it_has_them():
    alt, node, clock = _input('estimate')
    on_att = node.subs['/trt/attitude']
    clock['now'] = 10 * MS
    on_att(_estimate(10 * MS, 2.5, -0.3))
    # the mapper's rule: the estimate stamped before the consumer's time
    assert alt.value_at(10 * MS) is None
    assert alt.value_at(11 * MS) == 2.5 and alt.climb_rate_at(11 * MS) == -0.3
    on_att(_estimate(13 * MS, 2.6, -0.2))
    assert alt.value_at(13 * MS) == 2.5                      # not the same period's
    assert alt.value_at(14 * MS) == 2.6 and alt.climb_rate_at(14 * MS) == -0.2
    on_att(_estimate(16 * MS, 9.0, 0.0, valid=False))        # invalid: nothing to take
    on_att(_estimate(16 * MS, 9.0, 0.0, z_var=0.0))          # no height: counted, logged
    assert alt.value_at(17 * MS) == 2.6 and alt.no_height == 1
    assert 'no height' in node.logger.warnings[0]


def test_a_fed_estimate_is_the_sample_of_the_period():
    """The controller feeds the attitude it uses; the period's own height is the one."""
    alt, node, clock = _input('estimate', feed=True)
    assert node.subs == {}
    clock['now'] = 10 * MS
    alt.from_estimate(10 * MS, True, 2.5, 0.01, 0.4)
    assert alt.value_at(10 * MS) == 2.5 and alt.climb_rate_at(10 * MS) == 0.4
    alt.from_estimate(10 * MS + 10**12, True, 7.0, 0.01, 0.0)    # future: rejected
    alt.from_estimate(13 * MS, True, 2.6, 0.01, math.nan)        # a height without a rate
    assert alt.value_at(13 * MS) == 2.6 and alt.climb_rate_at(13 * MS) is None


def test_sources_are_checked():
    assert ALTITUDE_SOURCES == ('estimate', 'baro', 'ground_truth', 'none')
    with pytest.raises(ValueError, match='altitude_source: expected estimate, baro'):
        _input('lidar')
    alt, node, _clock = _input('none')
    assert node.subs == {} and alt.value_at(0) is None


def test_a_height_out_of_range_is_rejected():
    """A finite but impossible height (a huge pressure, a glitch) is not an altitude."""
    from trt_common.constants import HEIGHT_RANGE_M

    alt, node, clock = _input('baro')
    clock['now'] = 20 * MS
    node.subs['/trt/baro'](serialize_message(scv.baro_msg(20 * MS, 1e300)))
    assert alt.value_at(20 * MS) is None and alt.stream.counts.invalid == 1
    fed, _node, clock = _input('estimate', feed=True)
    fed.from_estimate(10 * MS, True, HEIGHT_RANGE_M[1] + 1.0, 0.01, 0.0)
    assert fed.value_at(10 * MS) is None and fed.rejected == 1
