"""trt_control's nodes over ROS, composed with the plant: signs, failsafe, tuning, estimator."""

import math

import numpy as np
import pytest
from graphtest import make_executor, ros_context, spin_until
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu

from trt_common.node_params import GRAPH_QOS
from trt_control import conversions as cv
from trt_control.controller import MODE_ACTIVE, MODE_FAILSAFE
from trt_control.controller_node import ControllerNode
from trt_control.estimator_node import EstimatorNode
from trt_control.setpoint_mapper_node import SetpointMapperNode
from trt_msgs.msg import ActuatorCommand, Attitude, ControllerStatus, RcInput, Setpoint
from trt_sim.plant_node import PlantNode

pytestmark = pytest.mark.ros
SIM_TIME = [Parameter('use_sim_time', value=True)]


class Probe(Node):
    """Publishes setpoints / RC / IMU on demand and records commands, status and setpoints."""

    def __init__(self, context):
        super().__init__('probe', context=context)
        self.commands, self.status, self.setpoints, self.attitude = [], [], [], []
        self.create_subscription(ActuatorCommand, '/trt/actuator_command',
                                 lambda m: self.commands.append(m), GRAPH_QOS)
        self.create_subscription(ControllerStatus, '/trt/controller_status',
                                 lambda m: self.status.append(m), GRAPH_QOS)
        self.create_subscription(Setpoint, '/trt/setpoint',
                                 lambda m: self.setpoints.append(m), GRAPH_QOS)
        self.create_subscription(Attitude, '/trt/attitude',
                                 lambda m: self.attitude.append(m), GRAPH_QOS)
        self.sp_pub = self.create_publisher(Setpoint, '/trt/setpoint', GRAPH_QOS)
        self.rc_pub = self.create_publisher(RcInput, '/trt/rc', GRAPH_QOS)
        self.imu_pub = self.create_publisher(Imu, '/trt/imu', GRAPH_QOS)


def _ideal_loop(ctx, **ctrl_params):
    """Plant (ideal sensors) and controller on ground truth, and a probe.

    There is no setpoint source, so the setpoint timeout is long unless a test sets it.
    """
    plant = PlantNode(context=ctx, parameter_overrides=[Parameter('ideal_sensors', value=True)])
    ctrl_params.setdefault('setpoint_timeout_s', 60.0)
    params = [*SIM_TIME, Parameter('attitude_source', value='ground_truth')]
    params += [Parameter(k, value=v) for k, v in ctrl_params.items()]
    ctrl = ControllerNode(context=ctx, parameter_overrides=params)
    probe = Probe(ctx)
    return plant, ctrl, probe, make_executor(ctx, plant, ctrl, probe)


@pytest.mark.parametrize('roll_sp, sign', [(0.05, 1.0), (-0.05, -1.0)])
def test_roll_setpoint_step_moves_f1_f2_apart_with_the_thesis_sign(roll_sp, sign):
    """Sec. 6.1 part 1: the roll manoeuvre shifts the balance between F1 and F2, servos stay.

    Positive roll (about +x, eq. 3.2) lifts the left side, where motor 2 sits (L2y > 0), so a
    positive roll step raises F2 over F1 at first; a negative step the other way round.
    """
    with ros_context() as ctx:
        plant, _ctrl, probe, ex = _ideal_loop(ctx)
        assert spin_until(ex, lambda: plant.core.k >= 30, timeout_s=30)
        n0 = len(probe.commands)
        before = np.array(probe.commands[-1].thrust)
        probe.sp_pub.publish(cv.setpoint_msg(0, _setpoint(roll=roll_sp)))
        assert spin_until(ex, lambda: plant.core.k >= 45, timeout_s=30)
        ex.shutdown()
        after = [np.array(m.thrust) for m in probe.commands[n0:]]
        diff = max((a[1] - a[0]) * sign for a in after)
        assert abs(before[1] - before[0]) < 0.01
        assert diff > 0.2                                   # N, F2 - F1 has the roll's sign
        tilts = np.array([m.tilt for m in probe.commands[n0:]])
        assert np.abs(tilts[:, 2]).max() < 0.02             # rear servo barely moves


def _setpoint(**kw):
    from trt_control.controller import Setpoint as Sp

    return Sp(**kw)


def test_every_period_is_served_once_and_stamped_like_the_clock():
    """Lockstep: one command per plant period, stamps equal to the period starts."""
    with ros_context() as ctx:
        plant, _ctrl, probe, ex = _ideal_loop(ctx)
        assert spin_until(ex, lambda: plant.core.k >= 120, timeout_s=30)
        ex.shutdown()
        stamps = sorted({cv.stamp_ns(m.header.stamp) for m in probe.commands})
        expected = [plant.core.period_start_ns(k) for k in range(len(stamps))]
        assert stamps == expected
        assert all(s.mode == MODE_ACTIVE for s in probe.status)


def test_realtime_order_serves_a_period_whose_attitude_never_came():
    """Real-time plant order (attitude, then the period's clock): a gap is served stale.

    Periods 0 and 1 answered; period 2's attitude is lost (its clock tick comes at the next
    tick, before period 3's attitude): period 2 is served without an attitude when period 3's
    attitude arrives, so there is one command and one status per period.
    """
    from rclpy.serialization import deserialize_message

    from trt_control import conversions as ccv
    from trt_sim.conversions import PlantMessages
    with ros_context() as ctx:
        ctrl = ControllerNode(context=ctx, parameter_overrides=[
            Parameter('altitude_source', value='none')])
        sent = []
        ctrl._pub_cmd.publish = sent.append
        ctrl._pub_status.publish = lambda data: None
        att, clock = ccv.AttitudeWriter(), PlantMessages()
        t = [k * 3_333_333 for k in range(4)]

        def attitude(k):
            ctrl._on_attitude(att.write(t[k], (1.0, 0, 0, 0), (0.0,) * 3, (0.0,) * 3, True, 0))

        for k in (0, 1):
            attitude(k)
            ctrl._on_clock(clock.clock_msg(t[k]))
        ctrl._on_clock(clock.clock_msg(t[2]))          # no attitude for period 2
        attitude(3)
        stamps = [cv.stamp_ns(deserialize_message(d, ActuatorCommand).header.stamp)
                  for d in sent]
        assert stamps == t
        assert ctrl.core.stale_inputs == 0             # one stale period is not yet stale
        ctrl.destroy_node()


def test_live_tuning_swaps_gains_between_two_periods_without_missing_one():
    """Setting lqr.q_diag re-solves the LQR; the swap shows in gain_version; no period lost."""
    with ros_context() as ctx:
        plant, ctrl, probe, ex = _ideal_loop(ctx)
        assert spin_until(ex, lambda: plant.core.k >= 20, timeout_s=30)
        k_before = ctrl.core.gains.K.copy()
        q = [10.0, 10.0, 20.0, 0.5, 0.5, 0.5, 0.05, 0.05, 0.05]
        result = ctrl.set_parameters([Parameter('lqr.q_diag', value=q)])[0]
        assert result.successful, result.reason
        assert spin_until(ex, lambda: probe.status and probe.status[-1].gain_version == 1,
                          timeout_s=30)
        r_bad = [1.0, -1.0, 1.0, 1.0, 1.0, 1.0]
        bad = ctrl.set_parameters([Parameter('lqr.r_diag', value=r_bad)])[0]
        assert not bad.successful and 'R' in bad.reason
        wrong = ctrl.set_parameters([Parameter('gains.k', value=[1.0, 2.0])])[0]
        assert not wrong.successful
        ex.shutdown()
        assert not np.allclose(ctrl.core.gains.K, k_before)
        assert ctrl.core.gains.name.endswith('-tuned')
        stamps = sorted(cv.stamp_ns(m.header.stamp) for m in probe.status)
        assert len(stamps) == len(set(stamps))
        assert stamps == [plant.core.period_start_ns(k) for k in range(len(stamps))]


def test_stale_attitude_enters_the_failsafe_and_says_so():
    """No attitude source at all: periods are served stale after the timeout -> FAILSAFE."""
    with ros_context() as ctx:
        plant = PlantNode(context=ctx)
        ctrl = ControllerNode(context=ctx, parameter_overrides=[
            *SIM_TIME, Parameter('input_timeout_s', value=0.005)])
        probe = Probe(ctx)
        ex = make_executor(ctx, plant, ctrl, probe)
        assert spin_until(ex, lambda: len(probe.status) >= 10, timeout_s=30)
        ex.shutdown()
        assert probe.status[-1].mode == MODE_FAILSAFE
        assert probe.status[-1].stale_inputs >= 5
        # Failsafe output is level and near hover: all thrusts positive, tilts at trim.
        last = probe.commands[-1]
        assert min(last.thrust) > 1.0 and max(abs(a) for a in last.tilt) < 0.05


def _imu(t_ns, gyro=(0.001, -0.002, 0.0005), acc=(0.0, 0.0, 9.80665)):
    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 10**9)
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = gyro
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = acc
    return msg


@pytest.mark.parametrize('filt', ['complementary', 'ekf'])
def test_estimator_node_answers_bad_samples_with_an_invalid_estimate(filt):
    """NaN and out-of-range IMU samples are counted and answered 'invalid' (NaN values).

    Never the previous estimate with the new stamp; the filter is not moved by them. (The
    attitude filters calibrate on 100 samples, the EKF on 150.)
    """
    with ros_context() as ctx:
        est = EstimatorNode(context=ctx, parameter_overrides=[
            Parameter('estimator.filter', value=filt)])
        n_cal = 150 if filt == 'ekf' else 100
        probe = Probe(ctx)
        ex = make_executor(ctx, est, probe)
        bad = {n_cal + 20: dict(gyro=(math.nan, 0.0, 0.0)),
               n_cal + 30: dict(gyro=(math.inf, 0.0, 0.0)), n_cal + 40: dict(acc=(0.0, 0.0, 1e4))}
        n = n_cal + 60
        for k in range(n):
            probe.imu_pub.publish(_imu(k * 3_333_333, **bad.get(k, {})))
            spin_until(ex, lambda n=k: len(probe.attitude) > n, timeout_s=5)
        ex.shutdown()
        assert len(probe.attitude) == n
        assert est.core.dropped_samples == 3 and probe.attitude[-1].dropped_samples == 3
        assert not probe.attitude[50].calibrated and probe.attitude[-1].calibrated
        for k, m in enumerate(probe.attitude):
            assert cv.stamp_ns(m.header.stamp) == k * 3_333_333
            vals = [m.euler.x, m.euler.y, m.euler.z, m.angular_velocity.x, m.orientation.w]
            if k in bad or k < n_cal - 1:          # rejected, or calibrating
                assert not m.valid and all(math.isnan(v) for v in vals), k
            else:
                assert m.valid and all(math.isfinite(v) for v in vals), k
        # Calibrated bias removed: the rates read ~0 after calibration.
        assert abs(probe.attitude[-1].angular_velocity.y) < 1e-9


def test_estimator_node_rejects_a_future_stamp_without_adopting_it():
    """A sample stamped 100 s ahead of the node's clock is dropped; later samples still count.

    (The node runs on sim time here; the probe plays the plant's /clock.)
    """
    from rosgraph_msgs.msg import Clock

    with ros_context() as ctx:
        est = EstimatorNode(context=ctx, parameter_overrides=SIM_TIME)
        probe = Probe(ctx)
        clock = probe.create_publisher(Clock, '/clock', GRAPH_QOS)
        ex = make_executor(ctx, est, probe)
        period = 3_333_333
        for k in range(170):                  # (the EKF calibrates on the first 150)
            t = k * period
            c = Clock()
            c.clock.sec, c.clock.nanosec = divmod(t, 10**9)
            clock.publish(c)
            assert spin_until(ex, lambda t=t: est.get_clock().now().nanoseconds == t,
                              timeout_s=5)
            if k == 160:
                probe.imu_pub.publish(_imu(t + 100 * 10**9))      # from the future
            probe.imu_pub.publish(_imu(t))
            assert spin_until(ex, lambda t=t: probe.attitude and cv.stamp_ns(
                probe.attitude[-1].header.stamp) == t, timeout_s=5)
        ex.shutdown()
        assert est.imu.counts.future == 1 and est.core.dropped_samples == 1
        stamps = [cv.stamp_ns(m.header.stamp) for m in probe.attitude]
        assert stamps == [k * period for k in range(170)]    # every real sample answered
        assert probe.attitude[-1].valid


def test_setpoint_mapper_timer_publishes_only_when_no_frame_came():
    """One setpoint per RC frame; a tick adds one only with no frame for 1.5 timer periods.

    Ticks decide by the node's clock: late ticks back to back at one instant give at most one
    setpoint (the timer is 50 Hz: 20 ms).
    """
    from rclpy.serialization import serialize_message
    with ros_context() as ctx:
        mapper = SetpointMapperNode(context=ctx, parameter_overrides=[
            Parameter('altitude_source', value='none')])
        now = [0]
        mapper._now_ns = lambda: now[0]
        sent = []
        mapper._pub.publish = sent.append
        frame = serialize_message(cv.rc_msg(0, [0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 1.0]))
        ms = 1_000_000
        for k in range(10):                    # frames at the timer's rate, ticks late
            now[0] = 20 * ms * k
            mapper._on_rc(frame)
            now[0] += 7 * ms
            mapper._on_timer()
            mapper._on_timer()
        assert len(sent) == 10                 # one per frame only
        now[0] = 180 * ms + 29 * ms            # 29 ms after the last frame: still recent
        mapper._on_timer()
        assert len(sent) == 10
        now[0] = 180 * ms + 31 * ms            # then the periodic setpoint, once per instant
        mapper._on_timer()
        mapper._on_timer()
        mapper._on_timer()
        assert len(sent) == 11
        now[0] += 20 * ms
        mapper._on_timer()
        assert len(sent) == 12
        now[0] += 5 * ms
        mapper._on_rc(frame)
        mapper._on_rc(frame)
        now[0] += 5 * ms
        mapper._on_timer()                     # frames 5 ms ago: nothing more
        assert len(sent) == 14
        now[0] = 0                             # the clock went back (a new sim): no recent
        mapper._on_timer()                     # frame then
        assert len(sent) == 15
        mapper.destroy_node()


def test_setpoint_mapper_node_maps_sticks_and_handles_rc_loss():
    """Full right stick roll -> roll_gain rad; frames stop -> level and descending setpoint."""
    with ros_context() as ctx:
        mapper = SetpointMapperNode(context=ctx, parameter_overrides=[
            Parameter('receiver.expo', value=0.0), Parameter('receiver.deadband', value=0.0),
            Parameter('altitude_source', value='none')])
        probe = Probe(ctx)
        ex = make_executor(ctx, mapper, probe)
        now = mapper.get_clock().now().nanoseconds
        probe.rc_pub.publish(cv.rc_msg(now, [1.0, -0.5, 0.5, 0.2, 0.0, 0.0, 0.0, 1.0]))
        assert spin_until(ex, lambda: any(abs(s.roll - 0.3) < 1e-9 for s in probe.setpoints))
        sp = next(s for s in probe.setpoints if abs(s.roll - 0.3) < 1e-9)
        assert sp.pitch == pytest.approx(-0.15)
        assert sp.yaw_rate == pytest.approx(0.1)
        assert sp.thrust_scale == pytest.approx(0.6)
        n = len(probe.setpoints)
        assert spin_until(ex, lambda: len(probe.setpoints) > n + 40, timeout_s=5)  # 50 Hz timer
        ex.shutdown()
        lost = probe.setpoints[-1]
        assert mapper.core.rc_lost
        assert lost.roll == 0.0 and lost.pitch == 0.0 and lost.thrust_scale < 1.0


def test_setpoint_mapper_refuses_old_future_and_replayed_rc_frames():
    """A frame stamped 2 s ago, one from the future and a replay are not a working link.

    Each counts as an invalid frame: its sticks are not used, and with no fresh frame the RC-loss
    action follows after rc_timeout as if they had not come.
    """
    from rclpy.serialization import serialize_message
    with ros_context() as ctx:
        mapper = SetpointMapperNode(context=ctx, parameter_overrides=[
            Parameter('altitude_source', value='none'), Parameter('receiver.expo', value=0.0),
            Parameter('receiver.deadband', value=0.0)])
        now = [10**9]
        mapper._now_ns = lambda: now[0]
        sent = []
        mapper._pub.publish = sent.append
        sticks = [1.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 1.0]
        ms = 1_000_000

        def frame(stamp_ns):
            mapper._on_rc(serialize_message(cv.rc_msg(stamp_ns, sticks)))
            return cv.setpoint_from_msg(sent[-1])

        assert frame(now[0] - 2000 * ms).roll == 0.0          # 2 s old: not used
        assert frame(now[0] + 1000 * ms).roll == 0.0          # 1 s ahead: not used
        assert mapper.core.invalid_frames == 2 and mapper.rc.counts.future == 1
        assert frame(now[0]).roll == pytest.approx(0.3)       # a fresh one is
        for _ in range(1, 40):                                # then only replays of it
            now[0] += 20 * ms
            sp = frame(10**9)
        assert mapper.rc.counts.repeat == 39
        assert mapper.core.rc_lost and sp.roll == 0.0 and sp.thrust_scale < 1.0
        mapper.destroy_node()


@pytest.mark.parametrize('filt', ['ekf', 'ekf_steady', 'complementary'])
def test_estimator_node_never_reads_ground_truth(filt):
    """The estimator's inputs are the vehicle's: no /trt/ground_truth (a real one has none).

    The EKF reads the IMU, the command sent, the barometer and the magnetometer; an attitude
    filter the IMU (and every node its /clock and parameter topics).
    """
    with ros_context() as ctx:
        est = EstimatorNode(context=ctx, parameter_overrides=[
            Parameter('estimator.filter', value=filt)])
        topics = {s.topic_name for s in est.subscriptions}
        est.destroy_node()
    assert '/trt/ground_truth' not in topics
    graph = {t for t in topics if t.startswith('/trt/')}
    expected = {'/trt/imu'} | ({'/trt/actuator_command', '/trt/baro', '/trt/mag'}
                               if filt.startswith('ekf') else set())
    assert graph == expected


def _hover_at_rest(ex, probe, cmd_pub, n, also=None):
    """``n`` IMU samples of a level vehicle at rest, each answered, then the hover command.

    ``also(k, t)``: called each period after the command (more inputs).
    """
    from trt_sim import conversions as scv

    period = 3_333_333
    for k in range(n):
        t = k * period
        probe.imu_pub.publish(_imu(t, gyro=(0.0, 0.0, 0.0)))
        spin_until(ex, lambda n=k: len(probe.attitude) > n, timeout_s=5)
        cmd_pub.publish(scv.actuator_command_msg(t, (4.805, 4.806, 2.353),
                                                 (-0.0056, 0.0056, 0.0)))
        if also is not None:
            also(k, t)
        spin_until(ex, lambda: False, timeout_s=0.002)


def test_estimator_node_fuses_the_command_baro_and_mag():
    """The EKF in the node takes the command, barometer and magnetometer samples.

    Fed a level vehicle at rest holding hover thrust, its estimate stays level and valid.
    """
    from sensor_msgs.msg import FluidPressure, MagneticField

    from trt_sim import conversions as scv

    with ros_context() as ctx:
        est = EstimatorNode(context=ctx)
        probe = Probe(ctx)
        cmd_pub = probe.create_publisher(ActuatorCommand, '/trt/actuator_command', GRAPH_QOS)
        baro_pub = probe.create_publisher(FluidPressure, '/trt/baro', GRAPH_QOS)
        mag_pub = probe.create_publisher(MagneticField, '/trt/mag', GRAPH_QOS)
        ex = make_executor(ctx, est, probe)

        def aiding(k, t):
            if k % 6 == 0:
                baro_pub.publish(scv.baro_msg(t, 101313.0))
            if k % 4 == 0:
                mag_pub.publish(scv.mag_msg(t, (0.8e-6, 15.0e-6, -48.8e-6)))

        _hover_at_rest(ex, probe, cmd_pub, 300, aiding)
        ex.shutdown()
        core = est.core
        assert core.have_command and core.rejected == {'imu': 0, 'command': 0, 'baro': 0,
                                                        'mag': 0}
        assert core.psi_ref is not None                      # the heading reference at rest
        last = probe.attitude[-1]
        assert last.valid and last.estimator == Attitude.ESTIMATOR_EKF and last.resets == 0
        assert abs(last.euler.x) < 1e-3 and abs(last.euler.y) < 1e-3
        assert last.velocity_covariance[0] > 0 and last.orientation_covariance[0] > 0


def test_estimator_node_runs_the_firmware_filter():
    """``estimator.filter: ekf_steady``: the firmware's filter (``trt_control.steady_ekf``).

    The node takes the command and publishes the steady-state filter's level, valid estimate
    with its constant covariance and its own estimator code (``trt hil``'s twin flies this).
    """
    with ros_context() as ctx:
        est = EstimatorNode(context=ctx, parameter_overrides=[
            Parameter('estimator.filter', value='ekf_steady')])
        probe = Probe(ctx)
        cmd_pub = probe.create_publisher(ActuatorCommand, '/trt/actuator_command', GRAPH_QOS)
        ex = make_executor(ctx, est, probe)
        _hover_at_rest(ex, probe, cmd_pub, 300)
        ex.shutdown()
        core = est.core
        assert type(core).__name__ == 'SteadyStateEkf' and core.calibrated
        assert core.rejected == {'imu': 0, 'command': 0, 'baro': 0, 'mag': 0}
        assert core.cmd[0] == pytest.approx(4.805) and core.airborne
        last = probe.attitude[-1]
        assert last.valid and last.estimator == Attitude.ESTIMATOR_EKF_STEADY
        assert abs(last.euler.x) < 1e-3 and abs(last.euler.y) < 1e-3
        sd = core.gain.P_post
        assert last.orientation_covariance[0] == pytest.approx(sd[0, 0])
        assert last.velocity_covariance[0] == pytest.approx(sd[2, 2])


def test_every_estimator_is_named_alike_in_the_message_the_cli_and_the_summary():
    """trt_msgs/Attitude's ESTIMATOR_* codes, the writer's names, --estimator and metrics."""
    from trt_bringup import fly, metrics
    from trt_control import conversions as cv
    from trt_msgs.msg import Attitude

    codes = {name[len('ESTIMATOR_'):].lower(): getattr(Attitude, name)
             for name in dir(Attitude) if name.startswith('ESTIMATOR_')}
    assert {c: n for n, c in codes.items()} == metrics.ESTIMATOR_NAMES
    assert {n: c for n, c in codes.items() if n != 'unknown'} == cv.ESTIMATOR_CODES
    assert set(fly.ESTIMATORS) == set(cv.ESTIMATOR_CODES)
