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
        self.warnings, self.infos = [], []

    def warning(self, text, **_kw):
        self.warnings.append(text)

    def info(self, text, **_kw):
        self.infos.append(text)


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


def _input(source, feed=False, timeout_s=0.2, on_reject=None):
    node, clock = _Node(), {'now': 0}
    alt = AltitudeInput(node, source, lambda: clock['now'], timeout_s=timeout_s, feed=feed,
                        on_reject=on_reject)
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
    assert alt.value_at(17 * MS) == 2.6 and alt.no_height == 0
    on_att(_estimate(19 * MS, 2.7, 0.0, z_var=0.5 ** 2))     # 0.5 m sigma: too uncertain
    assert alt.value_at(20 * MS) == 2.6 and alt.stream.counts.invalid == 1


def test_the_sample_before_is_found_behind_several_newer_ones():
    """Stamps up to 30 ms ahead are accepted; the answer for t is still the newest before t."""
    alt, node, clock = _input('estimate')
    on_att = node.subs['/trt/attitude']
    clock['now'] = 100 * MS
    for k in range(1, 10):                                   # 1 ms apart, up to 109 ms
        on_att(_estimate(100 * MS + k * MS, 2.0 + 0.01 * k, 0.0))
    assert alt.value_at(104 * MS) == pytest.approx(2.03)
    fed, _node, clock = _input('estimate', feed=True)
    clock['now'] = 100 * MS
    fed.from_estimate(100 * MS, True, 2.0, 0.01, 0.0)
    fed.from_estimate(103 * MS, True, 2.1, 0.01, 0.0)       # came before period 101 was served
    assert fed.value_at(101 * MS) == 2.0                     # the height of that time
    assert fed.value_at(103 * MS) == 2.1


def test_an_estimator_without_a_height_is_replaced_by_the_barometer():
    """The attitude filters publish no height: the hold flies on /trt/baro, said once."""
    alt, node, clock = _input('estimate', feed=True)
    assert set(node.subs) == {'/trt/baro'}
    clock['now'] = 20 * MS
    node.subs['/trt/baro'](serialize_message(scv.baro_msg(20 * MS, float(
        pressure_from_altitude(1.5)))))
    assert alt.value_at(20 * MS) is None                     # an EKF height was expected
    for t in (20, 23, 26):
        alt.from_estimate(t * MS, True, 0.0, 0.0, 0.0)
    assert alt.using_fallback and alt.no_height == 3
    assert alt.value_at(26 * MS) == pytest.approx(1.5, abs=1e-6)
    assert alt.climb_rate_at(26 * MS) is None
    assert len(node.logger.infos) == 1 and '/trt/baro' in node.logger.infos[0]
    alt.from_estimate(30 * MS, True, 2.0, 0.01, 0.1)        # a height again: the estimate's
    assert not alt.using_fallback and alt.value_at(30 * MS) == 2.0


def test_a_fed_estimate_is_the_sample_of_the_period():
    """The controller feeds the attitude it uses; the period's own height is the one."""
    alt, node, clock = _input('estimate', feed=True)
    assert set(node.subs) == {'/trt/baro'}                  # (for an estimator without height)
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
    with pytest.raises(ValueError, match='altitude_max_std_m'):
        AltitudeInput(_Node(), 'estimate', lambda: 0, max_std_m=0.0)
    alt, node, _clock = _input('none')
    assert node.subs == {} and alt.value_at(0) is None


def test_a_height_out_of_range_is_rejected():
    """A finite but impossible height (a huge pressure, a glitch) is not an altitude."""
    from trt_common.constants import HEIGHT_RANGE_M

    alt, node, clock = _input('baro')
    clock['now'] = 20 * MS
    node.subs['/trt/baro'](serialize_message(scv.baro_msg(20 * MS, 1e300)))
    assert alt.value_at(20 * MS) is None and alt.stream.counts.invalid == 1
    rejected = []
    fed, _node, clock = _input('estimate', feed=True, on_reject=lambda *a: rejected.append(a))
    fed.from_estimate(10 * MS, True, HEIGHT_RANGE_M[1] + 1.0, 0.01, 0.0)
    assert fed.value_at(10 * MS) is None and fed.rejected == 1
    assert rejected == [('altitude (estimate)', 'invalid', 10 * MS)]
