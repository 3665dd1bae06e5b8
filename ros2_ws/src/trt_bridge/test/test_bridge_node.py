"""The bridge node against the fake FC on a pty: topics, parameter mirror, forwarding, HIL.

In-process rclpy on a private context and domain (tests/graphtest.py); the fake FC
(trt_bridge.fake_fc) runs in a thread on the master side of a raw pty, the bridge opens the
slave path as its ``port`` (or, for the reconnect test, through an injected factory).
"""
import contextlib
import json
import math
import os

import pytest
import serial
from builtin_interfaces.msg import Time
from graphtest import make_executor, ros_context, spin_until
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure, Imu, MagneticField
from std_msgs.msg import String, UInt16MultiArray

from trt_bridge import codec
from trt_bridge import conversions as cv
from trt_bridge.bridge_node import BridgeNode
from trt_bridge.fake_fc import FakeFC, FdRunner, open_pty, trivial_law
from trt_common.node_params import GRAPH_QOS
from trt_msgs.msg import ActuatorCommand, Attitude, LinkStats, RcInput, Setpoint
from trt_sim.rotations import quat_from_euler

pytestmark = pytest.mark.ros

TOPICS = {
    '/trt/fc/attitude': Attitude, '/trt/fc/actuator_output': ActuatorCommand,
    '/trt/fc/actuator_output_raw': UInt16MultiArray, '/trt/fc/rc': RcInput,
    '/trt/fc/timing': String, '/trt/fc/status': String, '/trt/link_stats': LinkStats,
    '/trt/actuator_command': ActuatorCommand,
}


class Rig:
    """A fake FC on a pty, a bridge node and a probe node collecting the bridge's topics."""

    def __init__(self, ctx, fc=None, open_port=None, **params):
        self.fc = fc or FakeFC()
        self.master, self.slave, self.path = open_pty()
        self.runner = FdRunner(self.fc, self.master).start()
        overrides = [Parameter('port', value=self.path)]
        overrides += [Parameter(k, value=v) for k, v in params.items()]
        self.node = BridgeNode(context=ctx, parameter_overrides=overrides, open_port=open_port)
        self.probe = ctx_node(ctx)
        self.got = {t: [] for t in TOPICS}
        for topic, typ in TOPICS.items():
            self.probe.create_subscription(typ, topic, self.got[topic].append, GRAPH_QOS)
        self.ex = make_executor(ctx, self.node, self.probe)

    def spin_until(self, pred, timeout=10.0):
        return spin_until(self.ex, pred, timeout)

    def close(self):
        self.node.destroy_node()
        self.probe.destroy_node()
        self.runner.stop()
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)


def ctx_node(ctx):
    from rclpy.node import Node
    return Node('probe', context=ctx)


@contextlib.contextmanager
def rig(**kw):
    with ros_context() as ctx:
        r = Rig(ctx, **kw)
        try:
            yield r
        finally:
            r.close()


def test_constructor_is_side_effect_free_and_checks_parameters():
    with ros_context() as ctx:
        calls = []
        node = BridgeNode(context=ctx, open_port=lambda: calls.append(1))
        assert calls == [] and not node.link.port_open
        assert node.get_parameter('port').value == '/dev/ttyUSB0'
        assert node.get_parameter('baud').value == 115200
        node.destroy_node()
        with pytest.raises(ValueError, match='forward'):
            BridgeNode(context=ctx, parameter_overrides=[Parameter('forward', value='both')])


def test_fc_telemetry_becomes_topics_with_the_right_values():
    fc = FakeFC()
    fc.attitude = (0.1, -0.2, 0.3, 0.01, -0.02, 0.03)
    fc.u = (3.9, 4.05, 3.5, 0.3, -0.25, 0.1)
    fc.rc_us = [1600, 1400, 1300, 1500, 1500, 1500, 1000, 2000]
    fc.armed = True
    with rig(fc=fc) as r:
        assert r.spin_until(lambda: all(r.got[t] for t in TOPICS if 'command' not in t))
        r.got['/trt/fc/actuator_output'].clear()  # armed comes from a HEARTBEAT seen before
        assert r.spin_until(lambda: r.got['/trt/fc/actuator_output'])
        att = r.got['/trt/fc/attitude'][-1]  # MAVLink's FRD/NED on the wire, thesis here
        assert (att.euler.x, att.euler.y, att.euler.z) == pytest.approx(fc.attitude[:3],
                                                                        abs=1e-6)
        assert att.angular_velocity.y == pytest.approx(-0.02)
        q = quat_from_euler(*fc.attitude[:3])
        assert (att.orientation.w, att.orientation.x, att.orientation.y,
                att.orientation.z) == pytest.approx(tuple(q), abs=1e-6)
        out = r.got['/trt/fc/actuator_output'][-1]
        assert list(out.thrust) == pytest.approx(fc.u[:3], abs=16 / 1500)
        assert list(out.tilt) == pytest.approx(fc.u[3:], abs=16 / 9167.32)
        assert out.armed
        raw = r.got['/trt/fc/actuator_output_raw'][-1].data
        assert list(raw) == list(cv.u_to_servo_output(fc.u, r.node.scaling).servo_raw[:6])
        rc = r.got['/trt/fc/rc'][-1]
        assert list(rc.raw) == fc.rc_us and rc.valid
        assert list(rc.normalized) == pytest.approx([0.2, -0.2, 0.3, 0, 0, 0, 0, 1])
        names = {json.loads(m.data)['name'] for m in r.got['/trt/fc/timing']}
        assert names >= {'LOOP_CYC', 'CTRL_CYC', 'EST_CYC', 'OVERRUN'}
        assert r.spin_until(lambda: 'reset_flags' in json.loads(r.got['/trt/fc/status'][-1].data))
        st = json.loads(r.got['/trt/fc/status'][-1].data)  # after a SYS_STATUS
        assert st['armed'] and st['state'] == 'armed' and st['reset_flags'] == ['power']
        assert st['system_status_name'] == 'ACTIVE' and st['type'] == 15
        # /trt/link_stats is a 1 Hz wall timer: its first message may predate the FC's first
        # HEARTBEAT (1 Hz too), so wait for one published after it.
        assert r.spin_until(lambda: r.got['/trt/link_stats'][-1].connected, timeout=5.0)
        ls = r.got['/trt/link_stats'][-1]
        assert ls.frames_rx > 0 and ls.rx_bytes_per_s > 0
        assert ls.crc_errors == ls.sequence_gaps == ls.garbage_bytes == 0
        assert ls.reconnects == 0


def set_via_service(r, name, value):
    """``ros2 param set``'s path: the node's set_parameters service, answered in the executor."""
    cli = r.probe.create_client(SetParameters, '/bridge/set_parameters')
    assert cli.wait_for_service(timeout_sec=5.0)
    pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    fut = cli.call_async(SetParameters.Request(parameters=[ParameterMsg(name=name, value=pv)]))
    assert r.spin_until(fut.done, 10.0)
    return fut.result().results[0]


def test_fc_parameters_mirrored_and_set_only_when_echoed():
    with rig(param_timeout_s=0.6) as r:
        n = r.node
        assert r.spin_until(lambda: n.has_parameter('fc.ATT_ACC_GAIN'))
        fc_names = [p for p in n._parameters if p.startswith('fc.')]
        assert len(fc_names) == 59
        assert n.get_parameter('fc.RC_GAIN_ROLL').value == pytest.approx(0.3)
        assert n.get_parameter('fc.LQR_K23').value == pytest.approx(2.3)
        # a valid set: the FC echoes it, the set succeeds
        res = n.set_parameters([Parameter('fc.RC_GAIN_ROLL', value=0.4)])[0]
        assert res.successful, res.reason
        assert r.fc.params['RC_GAIN_ROLL'] == codec.float32(0.4)
        # out of range and NaN: refused by the FC, reported as failed, old value kept
        for bad in (1.5, math.nan):
            res = n.set_parameters([Parameter('fc.RC_GAIN_ROLL', value=bad)])[0]
            assert not res.successful and 'refused' in res.reason
            assert r.fc.params['RC_GAIN_ROLL'] == codec.float32(0.4)
            assert n.get_parameter('fc.RC_GAIN_ROLL').value == pytest.approx(0.4)
        # an integer value is sent as REAL32; the mirror turns it into a double
        assert n.set_parameters([Parameter('fc.RC_GAIN_THR', value=1)])[0].successful
        assert r.spin_until(lambda: n.get_parameter('fc.RC_GAIN_THR').value == 1.0
                            and isinstance(n.get_parameter('fc.RC_GAIN_THR').value, float))
        # the node's own parameters are read-only
        assert not n.set_parameters([Parameter('baud', value=9600)])[0].successful
        # through the set_parameters service, as `ros2 param set` does, while spinning
        assert set_via_service(r, 'fc.ATT_ACC_GAIN', 0.01).successful
        assert r.fc.params['ATT_ACC_GAIN'] == codec.float32(0.01)
        res = set_via_service(r, 'fc.ATT_ACC_GAIN', 0.5)
        assert not res.successful and r.fc.params['ATT_ACC_GAIN'] == codec.float32(0.01)
        # the refusals' STATUSTEXT shows in the next /trt/fc/status
        r.got['/trt/fc/status'].clear()
        assert r.spin_until(lambda: r.got['/trt/fc/status'])
        text = json.loads(r.got['/trt/fc/status'][-1].data)['statustext']
        assert text == {'severity': 'WARNING', 'text': 'PARAM_SET refused (NaN/range)'}


def test_fc_silent_on_param_set_times_out():
    fc = FakeFC()
    with rig(fc=fc, param_timeout_s=0.3) as r:
        assert r.spin_until(lambda: r.node.has_parameter('fc.RC_GAIN_YAW'))
        with fc.lock:
            fc.params.pop('RC_GAIN_YAW')  # the FC no longer knows the name: it never answers
        res = r.node.set_parameters([Parameter('fc.RC_GAIN_YAW', value=1.0)])[0]
        assert not res.successful and 'no answer' in res.reason


def _stamped(r, msg, offset_s=0.0):
    """``msg`` stamped with the bridge's clock plus ``offset_s``."""
    t_ns = r.node.get_clock().now().nanoseconds + int(offset_s * 1e9)
    msg.header.stamp = Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    return msg


def test_rc_forwarded_as_override_and_reported_back():
    with rig(forward='rc') as r:
        pub = r.probe.create_publisher(RcInput, '/trt/rc', GRAPH_QOS)
        msg = RcInput(raw=[1700, 1300, 1450, 1550, 1500, 1500, 1000, 1000], valid=True)
        assert r.spin_until(lambda: pub.get_subscription_count() > 0)
        pub.publish(_stamped(r, msg))
        assert r.spin_until(lambda: 'RcChannelsOverride' in r.fc.last)
        assert list(r.fc.last['RcChannelsOverride'].chan_raw[:8]) == list(msg.raw)
        assert r.spin_until(lambda: r.got['/trt/fc/rc']
                            and list(r.got['/trt/fc/rc'][-1].raw) == list(msg.raw))
        n = r.fc.received['RcChannelsOverride']
        pub.publish(_stamped(r, RcInput(raw=[1500] * 8, valid=False)))  # not forwarded
        r.spin_until(lambda: False, 0.3)
        assert r.fc.received['RcChannelsOverride'] == n


def test_old_future_and_repeated_rc_frames_are_not_forwarded():
    """RC_CHANNELS_OVERRIDE has no stamp: the bridge applies the freshness rule for the FC.

    A first frame 2 s old (beyond ``forward_timeout_s``), then after a fresh one a frame older
    than it, one stamped 10 s ahead and a second copy of the one sent are counted and not
    sent; the next fresh frame is, so the future stamp did not become the stream's clock.
    ``/trt/fc/status`` reports the count.
    """
    with rig(forward='rc') as r:
        pub = r.probe.create_publisher(RcInput, '/trt/rc', GRAPH_QOS)
        assert r.spin_until(lambda: pub.get_subscription_count() > 0)
        counts = r.node.forward_stream.counts
        pub.publish(_stamped(r, RcInput(raw=[1100] * 8, valid=True), -2.0))    # too old
        assert r.spin_until(lambda: counts.invalid == 1)
        good = _stamped(r, RcInput(raw=[1600] * 8, valid=True))
        pub.publish(good)
        assert r.spin_until(lambda: r.fc.received.get('RcChannelsOverride', 0) == 1)
        assert list(r.fc.last['RcChannelsOverride'].chan_raw[:8]) == [1600] * 8
        older = RcInput(raw=[1100] * 8, valid=True)
        older.header.stamp = Time(sec=good.header.stamp.sec - 1, nanosec=0)   # before good
        for bad in (older, _stamped(r, RcInput(raw=[1200] * 8, valid=True), 10.0), good):
            pub.publish(bad)
        assert r.spin_until(lambda: counts.rejected + counts.repeat == 4)
        assert (counts.old, counts.future, counts.invalid, counts.repeat) == (1, 1, 1, 1)
        pub.publish(_stamped(r, RcInput(raw=[1700] * 8, valid=True)))
        assert r.spin_until(lambda: r.fc.received['RcChannelsOverride'] == 2)
        assert list(r.fc.last['RcChannelsOverride'].chan_raw[:8]) == [1700] * 8
        r.got['/trt/fc/status'].clear()
        assert r.spin_until(lambda: r.got['/trt/fc/status'])
        assert json.loads(r.got['/trt/fc/status'][-1].data)['forward_rejected'] == 3


def test_setpoint_forwarded_through_the_fc_receiver_gains():
    with rig(forward='setpoint') as r:
        pub = r.probe.create_publisher(Setpoint, '/trt/setpoint', GRAPH_QOS)
        assert r.spin_until(lambda: r.node.has_parameter('fc.RC_GAIN_THR'))
        sp = Setpoint(roll=0.15, pitch=-0.1, yaw_rate=0.25, thrust_scale=0.9)
        pub.publish(_stamped(r, sp))
        assert r.spin_until(lambda: 'RcChannelsOverride' in r.fc.last)
        us = r.fc.last['RcChannelsOverride'].chan_raw
        # firmware: roll = 0.3 (us1 - 1500) / 500, yaw_rate = -0.5 (us4 - 1500) / 500, ...
        assert 0.3 * (us[0] - 1500) / 500 == pytest.approx(0.15, abs=0.3 / 500)
        assert 0.3 * (us[1] - 1500) / 500 == pytest.approx(-0.1, abs=0.3 / 500)
        assert -0.5 * (us[3] - 1500) / 500 == pytest.approx(0.25, abs=0.5 / 500)
        assert 1.2 * (us[2] - 1000) / 1000 == pytest.approx(0.9, abs=1.2 / 1000)


def test_hil_round_trip_keeps_the_imu_stamp():
    with rig(hil=True) as r:
        pubs = {t: r.probe.create_publisher(typ, t, GRAPH_QOS) for t, typ in
                (('/trt/imu', Imu), ('/trt/mag', MagneticField), ('/trt/baro', FluidPressure))}
        assert r.spin_until(lambda: r.node.link.connected()
                            and all(p.get_subscription_count() for p in pubs.values()))
        mag = MagneticField()
        mag.magnetic_field.x, mag.magnetic_field.z = 2e-5, -4e-5
        pubs['/trt/mag'].publish(mag)
        pubs['/trt/baro'].publish(FluidPressure(fluid_pressure=100000.0))
        assert r.spin_until(lambda: r.node._mag is not None and r.node._baro is not None)
        imu = Imu()
        imu.header.stamp = Time(sec=12, nanosec=345_678_901)
        imu.linear_acceleration.x, imu.linear_acceleration.y = 0.5, 0.25
        imu.linear_acceleration.z = 9.7
        imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = 0.1, 0.2, -0.3
        pubs['/trt/imu'].publish(imu)
        assert r.spin_until(lambda: r.got['/trt/actuator_command'])
        hs = r.fc.hil_sensors[-1]
        assert hs.time_usec == 12_345_678
        assert hs.acc == pytest.approx((0.5, -0.25, -9.7)) and hs.gyro == pytest.approx(
            (0.1, -0.2, 0.3))
        assert hs.mag == pytest.approx((0.2, 0.0, 0.4)) and hs.abs_pressure == \
            pytest.approx(1000.0)
        cmd = r.got['/trt/actuator_command'][-1]
        assert cmd.header.stamp == imu.header.stamp  # ns intact, not the us of time_usec
        want = trivial_law((0.5, 0.25, 9.7), (0.1, 0.2, -0.3))
        assert list(cmd.thrust) + list(cmd.tilt) == pytest.approx(want, abs=1e-5)
        assert not cmd.armed
        # a lockstep resend of the same sample gets the same answer without a new HIL_SENSOR
        sent = len(r.fc.hil_sensors)
        pubs['/trt/imu'].publish(imu)
        assert r.spin_until(lambda: len(r.got['/trt/actuator_command']) == 2)
        assert len(r.fc.hil_sensors) == sent


class FlakyPort:
    """Factory: opens a pty slave, fails while ``gone`` (the cable pulled)."""

    def __init__(self, path):
        self.path = path
        self.gone = False

    def __call__(self):
        if self.gone:
            raise serial.SerialException('port gone')
        return serial.serial_for_url(self.path, timeout=0)


def test_port_loss_and_return_reconnects_and_counts_it():
    with ros_context() as ctx:
        fac = FlakyPort('')
        fc = FakeFC()
        m1, s1, p1 = open_pty()
        run1 = FdRunner(fc, m1).start()
        fac.path = p1
        r = Rig.__new__(Rig)
        r.fc, r.master, r.slave, r.runner = fc, m1, s1, run1
        node = BridgeNode(context=ctx, open_port=fac)
        r.node, r.probe = node, ctx_node(ctx)
        r.got = {t: [] for t in TOPICS}
        r.probe.create_subscription(LinkStats, '/trt/link_stats',
                                    r.got['/trt/link_stats'].append, GRAPH_QOS)
        r.ex = make_executor(ctx, node, r.probe)
        try:
            assert r.spin_until(lambda: node.has_parameter('fc.ATT_ACC_GAIN'))
            lists = fc.received['ParamRequestList']
            # the FC side disappears: both pty ends closed, opens fail meanwhile
            fac.gone = True
            run1.stop()
            os.close(m1)
            os.close(s1)
            assert r.spin_until(lambda: not node.link.port_open)
            # ... and comes back on a new pty
            fc2 = FakeFC()
            m2, s2, p2 = open_pty()
            run2 = FdRunner(fc2, m2).start()
            r.master, r.slave, r.runner = m2, s2, run2
            fac.path, fac.gone = p2, False
            assert r.spin_until(lambda: r.got['/trt/link_stats']
                                and r.got['/trt/link_stats'][-1].reconnects == 1
                                and r.got['/trt/link_stats'][-1].connected, 15.0)
            assert lists == 1
            assert r.spin_until(lambda: fc2.received.get('ParamRequestList', 0) == 1)
        finally:
            r.close()
