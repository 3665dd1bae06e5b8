"""The plant node over ROS: topics at their rates in sim time, lockstep, command checks."""

import math
import time

import numpy as np
import pytest
from graphtest import make_executor, ros_context, spin_until
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, MagneticField
from std_srvs.srv import Trigger

from trt_common import messages
from trt_common.node_params import GRAPH_QOS, START_SETTLE_S, node_names, start_blockers
from trt_msgs.msg import ActuatorCommand, VehicleState
from trt_msgs.srv import Step
from trt_sim import conversions as cv
from trt_sim.plant_node import PlantNode

pytestmark = pytest.mark.ros


class EchoController(Node):
    """Answers every IMU sample with a fixed command stamped like the sample (lockstep peer)."""

    def __init__(self, u, context, nan_every=0):
        super().__init__('echo_controller', context=context)
        self.u = np.asarray(u, float)
        self.nan_every = nan_every
        self.answered = 0
        self.pub = self.create_publisher(ActuatorCommand, '/trt/actuator_command', GRAPH_QOS)
        self.create_subscription(Imu, '/trt/imu', self.on_imu, GRAPH_QOS)

    def on_imu(self, msg):
        u = self.u.copy()
        self.answered += 1
        if self.nan_every and self.answered % self.nan_every == 0:
            u[0] = math.nan
        t_ns = messages.stamp_ns(msg.header.stamp)
        self.pub.publish(cv.actuator_command_msg(t_ns, u[:3], u[3:]))


class Recorder(Node):
    """Collects the stamps of everything the plant publishes."""

    def __init__(self, context):
        super().__init__('stamp_recorder', context=context)
        self.stamps = {k: [] for k in ('clock', 'imu', 'mag', 'baro', 'truth')}
        self.truth = []
        for key, typ, topic in (('imu', Imu, '/trt/imu'), ('mag', MagneticField, '/trt/mag'),
                                ('baro', FluidPressure, '/trt/baro'),
                                ('truth', VehicleState, '/trt/ground_truth')):
            self.create_subscription(typ, topic, self._cb(key), GRAPH_QOS)
        self.create_subscription(Clock, '/clock',
                                 lambda m: self.stamps['clock'].append(messages.stamp_ns(m.clock)),
                                 GRAPH_QOS)

    def _cb(self, key):
        def cb(msg):
            self.stamps[key].append(messages.stamp_ns(msg.header.stamp))
            if key == 'truth':
                self.truth.append(cv.vehicle_state_to_arrays(msg))
        return cb


def _plant(ctx, **overrides):
    params = [Parameter(k, value=v) for k, v in overrides.items()]
    return PlantNode(context=ctx, parameter_overrides=params)


def test_topics_at_their_rates_in_sim_time():
    """One simulated second: 300 IMU, 75 mag, 50 baro, 300 truth samples, evenly stamped."""
    with ros_context() as ctx:
        plant = _plant(ctx, ideal_sensors=True)
        ctrl = EchoController(plant.core.hover_u, ctx)
        rec = Recorder(ctx)
        ex = make_executor(ctx, plant, ctrl, rec)
        assert spin_until(ex, lambda: plant.core.k >= 300, timeout_s=60)
        spin_until(ex, lambda: len(rec.stamps['imu']) >= 301, timeout_s=5)
        ex.shutdown()
        one_s = 1_000_000_000
        imu = sorted(set(t for t in rec.stamps['imu'] if t < one_s))
        assert len(imu) == 300
        assert len(set(t for t in rec.stamps['mag'] if t < one_s)) == 75
        assert len(set(t for t in rec.stamps['baro'] if t < one_s)) == 50
        assert len(set(t for t in rec.stamps['truth'] if t < one_s)) == 300
        steps = np.diff(imu)
        assert steps.min() >= 3_333_333 and steps.max() <= 3_333_334
        assert set(rec.stamps['clock']) >= set(imu)
        # Held at the ideal trim, the vehicle stays put (thesis u0 is an equilibrium).
        assert np.linalg.norm(rec.truth[-1]['position'] - [0, 0, 1]) < 1e-6


def test_lockstep_holds_until_a_command_arrives():
    """Without a controller the plant does not advance; one command releases one period."""
    with ros_context() as ctx:
        plant = _plant(ctx, lockstep_resend_s=0.05)
        rec = Recorder(ctx)
        ex = make_executor(ctx, plant, rec)
        spin_until(ex, lambda: False, timeout_s=0.5)
        assert plant.core.k == 0
        assert rec.stamps['imu'] and set(rec.stamps['imu']) == {0}   # resent, never advanced
        assert len(rec.stamps['imu']) >= 2
        pub = rec.create_publisher(ActuatorCommand, '/trt/actuator_command', GRAPH_QOS)
        pub.publish(cv.actuator_command_msg(0, plant.core.hover_u[:3], plant.core.hover_u[3:]))
        assert spin_until(ex, lambda: plant.core.k == 1, timeout_s=5)
        spin_until(ex, lambda: False, timeout_s=0.3)
        assert plant.core.k == 1
        assert max(rec.stamps['imu']) == plant.core.period_start_ns(1)
        ex.shutdown()


def test_lockstep_resend_is_timed_from_the_last_publish():
    """Resend ticks that queued up back to back do not resend a period just published."""
    wall = [100.0]
    with ros_context() as ctx:
        plant = PlantNode(context=ctx, wall_clock=lambda: wall[0],
                          parameter_overrides=[Parameter('lockstep_resend_s', value=0.2)])
        log = _publish_log(plant)
        plant.resume()                                   # period 0 out
        n = len(log)
        for _ in range(3):
            plant._resend()                              # (ticks that waited in a queue)
        assert len(log) == n
        wall[0] += 0.21
        plant._resend()
        assert len(log) == 2 * n and log[n:] == log[:n]  # the same period again
        plant._resend()
        assert len(log) == 2 * n


def _publish_log(plant):
    """Make the plant's publishers append ``(topic, stamp [ns])`` to a list (no DDS)."""
    log = []
    stamp = {'/clock': messages.clock_to_ns, '/trt/imu': lambda d: cv.imu_to_arrays(d)[0],
             '/trt/ground_truth': lambda d: cv.vehicle_state_to_arrays(d)['t_ns'],
             '/trt/mag': lambda d: None, '/trt/baro': lambda d: None}
    for pub in plant._pubs.values():
        pub.publish = (lambda data, _t=pub.topic_name: log.append((_t, stamp[_t](data))))
    return log


def test_realtime_publishes_the_imu_first_and_the_rest_after_the_command():
    """Real time: IMU sample, then (on its command, or at the next tick) the other streams."""
    from rclpy.serialization import serialize_message
    with ros_context() as ctx:
        plant = _plant(ctx, mode='realtime', start_paused=True, ideal_sensors=True)
        log = _publish_log(plant)
        t1, t2 = plant.core.period_start_ns(1), plant.core.period_start_ns(2)
        u = plant.core.hover_u

        def command(t_ns):
            plant._on_command(serialize_message(cv.actuator_command_msg(t_ns, u[:3], u[3:])))

        plant.resume()
        assert log == [('/trt/imu', 0)]
        command(0)                                       # answered: the rest of period 0
        assert [t for t, _ in log[1:]] == ['/clock', '/trt/ground_truth', '/trt/mag',
                                           '/trt/baro']
        assert {s for t, s in log[1:] if s is not None} == {0}
        del log[:]
        command(0)                                       # a second answer releases nothing
        plant._tick()                                    # period 1: only its IMU sample
        assert log == [('/trt/imu', t1)]
        plant._tick()                                    # no command came: period 1's rest
        assert log[1:] == [('/clock', t1), ('/trt/ground_truth', t1), ('/trt/imu', t2)]
        command(t1)                                      # late: does not release period 2
        assert log[-1] == ('/trt/imu', t2)
        plant.publish_deferred()                         # the end of a run
        assert log[-2:] == [('/clock', t2), ('/trt/ground_truth', t2)]
        plant.destroy_node()


def test_realtime_pause_step_and_reset_send_what_was_held_back():
    """Nothing waits for a command that cannot come: pause, step and reset publish the rest."""
    with ros_context() as ctx:
        plant = _plant(ctx, mode='realtime', start_paused=True, ideal_sensors=True)
        log = _publish_log(plant)
        k = plant.core.period_start_ns
        plant.resume()
        plant.pause()                                    # ~/step PAUSE does this
        assert [t for t, _ in log] == ['/trt/imu', '/clock', '/trt/ground_truth', '/trt/mag',
                                       '/trt/baro']
        del log[:]
        req, resp = Step.Request(action=Step.Request.ACTION_STEP, periods=3), Step.Response()
        plant._on_step(req, resp)
        clocks = [s for t, s in log if t == '/clock']
        assert clocks == [k(1), k(2), k(3)] and resp.sim_time == pytest.approx(k(3) * 1e-9)
        del log[:]
        plant.resume()
        plant._tick()                                    # period 4: its IMU sample only
        assert log[-1] == ('/trt/imu', k(4))
        plant._on_reset(Trigger.Request(), Trigger.Response())
        assert ('/clock', k(4)) in log                   # before the reset, not after
        plant.destroy_node()


def test_realtime_first_names_the_streams_sent_before_the_command():
    """``realtime_first: [ground_truth]`` (``--ideal-sensors``): truth first; bad names refused."""
    from rclpy.serialization import serialize_message
    with ros_context() as ctx:
        plant = _plant(ctx, mode='realtime', start_paused=True,
                       realtime_first=['ground_truth'])
        log = _publish_log(plant)
        plant.resume()
        assert [t for t, _ in log] == ['/trt/ground_truth']
        u = plant.core.hover_u
        late = plant.core.period_start_ns(1)           # a command for a later period
        plant._on_command(serialize_message(cv.actuator_command_msg(late, u[:3], u[3:])))
        assert len(log) == 1
        plant._on_command(serialize_message(cv.actuator_command_msg(0, u[:3], u[3:])))
        assert [t for t, _ in log[1:]] == ['/clock', '/trt/mag', '/trt/baro', '/trt/imu']
        plant.destroy_node()
        with pytest.raises(ValueError, match='realtime_first: unknown streams'):
            _plant(ctx, mode='realtime', realtime_first=['imu', 'gps'])


def test_lockstep_publishes_clock_first_and_the_imu_last():
    """Lockstep keeps one period's messages together: /clock, truth, mag, baro, IMU."""
    with ros_context() as ctx:
        plant = _plant(ctx, start_paused=True, ideal_sensors=True)
        log = _publish_log(plant)
        plant.resume()
        assert [t for t, _ in log] == ['/clock', '/trt/ground_truth', '/trt/mag', '/trt/baro',
                                      '/trt/imu']
        plant.destroy_node()


def test_bad_commands_are_rejected_counted_and_the_last_valid_one_held():
    """Every 10th command carries NaN: it is rejected, the run goes on with the held command."""
    with ros_context() as ctx:
        plant = _plant(ctx, ideal_sensors=True)
        ctrl = EchoController(plant.core.hover_u, ctx, nan_every=10)
        ex = make_executor(ctx, plant, ctrl)
        assert spin_until(ex, lambda: plant.core.k >= 100, timeout_s=60)
        ex.shutdown()
        stats = plant.core.stats
        assert stats.rejected == ctrl.answered // 10
        assert stats.accepted + stats.rejected == ctrl.answered
        assert 'NaN' in stats.last_reject_reason
        np.testing.assert_allclose(plant.core.held_u, plant.core.hover_u)
        assert np.all(np.isfinite(plant.core.sim.state))


@pytest.mark.parametrize('u_bad, reason', [
    ([-1.0, 4.8, 2.35, 0, 0, 0], 'negative thrust'),
    ([99.0, 4.8, 2.35, 0, 0, 0], 'above thrust_max'),
    ([4.8, 4.8, 2.35, 0, 0, 1.2], 'beyond the limit'),
    ([4.8, 4.8, math.inf, 0, 0, 0], 'NaN or Inf'),
])
def test_out_of_range_commands_rejected(u_bad, reason):
    """Range checks of the plant core, each with its reason."""
    from trt_sim.plant import PlantCore

    core = PlantCore()
    before = core.held_u.copy()
    assert not core.submit(u_bad)
    assert reason in core.stats.last_reject_reason
    np.testing.assert_array_equal(core.held_u, before)


def test_a_command_set_from_outside_is_still_checked():
    """``advance`` skips the check only for the command ``submit`` accepted (read-only)."""
    from trt_sim.plant import PlantConfig, PlantCore

    core = PlantCore(config=PlantConfig(hold_s=0.0))
    assert core.submit(core.hover_u * 1.01)
    core.advance()                             # the accepted command: stepped
    assert core.sim.time > 0
    with pytest.raises(ValueError, match='read-only'):
        core.held_u[0] = np.nan                # (the accepted command is not changed in place)
    core.advance()
    outside = core.hover_u.copy()
    core.held_u = outside                      # set from outside: checked at every step
    core.advance()
    outside[0] = np.nan                        # (and so is a change made to it in place)
    with pytest.raises(ValueError, match='finite'):
        core.advance()


def test_pause_step_and_reset_services():
    """Paused, the plant ignores commands; ~/step advances exactly N periods; reset restores."""
    with ros_context() as ctx:
        plant = _plant(ctx, ideal_sensors=True)
        ctrl = EchoController(plant.core.hover_u, ctx)
        client_node = Node('client', context=ctx)
        step = client_node.create_client(Step, '/plant/step')
        reset = client_node.create_client(Trigger, '/plant/reset')
        ex = make_executor(ctx, plant, ctrl, client_node)
        assert spin_until(ex, lambda: step.service_is_ready() and reset.service_is_ready())

        def call(client, req):
            fut = client.call_async(req)
            assert spin_until(ex, fut.done)
            return fut.result()

        assert call(step, Step.Request(action=Step.Request.ACTION_PAUSE)).success
        k0 = plant.core.k
        spin_until(ex, lambda: False, timeout_s=0.3)
        assert plant.core.k == k0
        res = call(step, Step.Request(action=Step.Request.ACTION_STEP, periods=30))
        assert res.success and plant.core.k == k0 + 30
        assert res.sim_time == pytest.approx(plant.core.period_start_ns(k0 + 30) / 1e9)
        bad = call(step, Step.Request(action=Step.Request.ACTION_STEP, periods=0))
        assert not bad.success and 'periods' in bad.message
        plant.core.sim.step([6.0, 6.0, 3.0, 0, 0, 0], 300)   # push it away from the start
        assert call(reset, Trigger.Request()).success
        np.testing.assert_allclose(plant.core.sim.position, [0, 0, 1])
        assert plant.core.k == k0 + 30                        # sim time never runs backwards
        ex.shutdown()


def test_wait_for_nodes_holds_period_0_until_they_are_matched():
    """A plant told to wait publishes nothing until the named nodes hear it, then period 0.

    As processes started by ``ros2 launch`` in any order: the recorder (here ``stamp_recorder``)
    comes last and still gets the first clock tick and IMU sample.
    """
    with ros_context() as ctx:
        plant = _plant(ctx, ideal_sensors=True,
                       wait_for_nodes='echo_controller, stamp_recorder')
        ctrl = EchoController(plant.core.hover_u, ctx)
        ex = make_executor(ctx, plant, ctrl)
        spin_until(ex, lambda: False, timeout_s=1.0)
        assert plant.published_periods == 0 and ctrl.answered == 0   # stamp_recorder missing
        rec = Recorder(ctx)
        ex.add_node(rec)
        t0 = time.monotonic()
        assert spin_until(ex, lambda: plant.core.k >= 30, timeout_s=20)
        assert time.monotonic() - t0 >= START_SETTLE_S            # it waited for the settle
        spin_until(ex, lambda: min(len(rec.stamps[k]) for k in ('clock', 'imu', 'truth')) >= 31,
                   timeout_s=5)
        ex.shutdown()
        want = [plant.core.period_start_ns(k) for k in range(31)]
        for stream in ('clock', 'imu', 'truth'):                 # (a resend may repeat one)
            assert sorted(set(rec.stamps[stream]))[:31] == want, stream


def test_start_paused_and_wait_for_nodes_both_hold_period_0():
    """With both, period 0 needs ~/step RESUME and the nodes waited for (either order)."""
    with ros_context() as ctx:
        plant = _plant(ctx, ideal_sensors=True, start_paused=True, wait_for_nodes='stamp_recorder')
        ex = make_executor(ctx, plant)
        spin_until(ex, lambda: False, timeout_s=0.3)
        plant.resume()                                  # resumed, but nobody listens yet
        spin_until(ex, lambda: False, timeout_s=1.0)
        assert plant.published_periods == 0
        rec = Recorder(ctx)
        ex.add_node(rec)
        assert spin_until(ex, lambda: plant.published_periods == 1, timeout_s=10)
        assert spin_until(ex, lambda: rec.stamps['imu'] == [0], timeout_s=5)
    with ros_context() as ctx:                          # the nodes first, RESUME later
        plant = _plant(ctx, ideal_sensors=True, start_paused=True, wait_for_nodes='stamp_recorder')
        rec = Recorder(ctx)
        ex = make_executor(ctx, plant, rec)
        spin_until(ex, lambda: False, timeout_s=1.0)
        assert plant.published_periods == 0
        plant.pause()
        plant.resume()
        assert spin_until(ex, lambda: plant.published_periods == 1, timeout_s=10)


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_nothing_advances_a_plant_held_at_the_start(mode):
    """Held for a node that never comes: no real-time tick, no command moves it past period 0.

    ``start_timeout_s`` then starts it anyway, at period 0.
    """
    with ros_context() as ctx:
        plant = _plant(ctx, ideal_sensors=True, mode=mode, wait_for_nodes='nobody',
                       start_timeout_s=1.5)
        ctrl = EchoController(plant.core.hover_u, ctx)
        rec = Recorder(ctx)
        ex = make_executor(ctx, plant, ctrl, rec)
        t0 = time.monotonic()
        spin_until(ex, lambda: False, timeout_s=0.5)
        ctrl.pub.publish(cv.actuator_command_msg(0, plant.core.hover_u[:3],
                                                 plant.core.hover_u[3:]))   # for period 0
        spin_until(ex, lambda: False, timeout_s=0.5)
        assert plant.core.k == 0 and plant.published_periods == 0
        assert spin_until(ex, lambda: len(rec.stamps['imu']) >= 3, timeout_s=10)
        assert time.monotonic() - t0 >= 1.5                      # the timeout, not before
        ex.shutdown()
        assert rec.stamps['imu'][0] == 0 and rec.stamps['clock'][0] == 0


def test_a_resume_after_the_start_timeout_changes_nothing():
    """A recorder's late RESUME to a plant its timeout started must not resend a period."""
    with ros_context() as ctx:
        plant = _plant(ctx, ideal_sensors=True, start_paused=True, wait_for_nodes='nobody',
                       start_timeout_s=0.3, mode='realtime')
        ex = make_executor(ctx, plant)
        assert spin_until(ex, lambda: plant.published_periods >= 1, timeout_s=10)
        assert not plant.paused
        n = plant.published_periods
        plant.resume()
        assert plant.published_periods == n
        ex.shutdown()


def test_a_subscriber_that_can_never_match_does_not_hold_the_start():
    """Only the waited-for nodes' subscriptions count (a transient-local echo never matches)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile

    with ros_context() as ctx:
        plant = _plant(ctx, ideal_sensors=True, wait_for_nodes='stamp_recorder')
        echo = Node('echo', context=ctx)
        echo.create_subscription(Clock, '/clock', lambda m: None, QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        rec = Recorder(ctx)
        ex = make_executor(ctx, plant, echo, rec)
        assert spin_until(ex, lambda: plant.published_periods >= 1, timeout_s=10)
        assert plant._pubs['clock'].get_subscription_count() == 1   # the echo never matched
        ex.shutdown()


def test_a_step_from_the_start_hold_publishes_period_0_first():
    with ros_context() as ctx:
        plant = _plant(ctx, ideal_sensors=True, start_paused=True)
        rec = Recorder(ctx)
        client_node = Node('client', context=ctx)
        step = client_node.create_client(Step, '/plant/step')
        ex = make_executor(ctx, plant, rec, client_node)
        assert spin_until(ex, step.service_is_ready)
        fut = step.call_async(Step.Request(action=Step.Request.ACTION_STEP, periods=3))
        assert spin_until(ex, fut.done) and fut.result().success
        assert spin_until(ex, lambda: len(rec.stamps['imu']) == 4)
        ex.shutdown()
        assert rec.stamps['imu'] == [plant.core.period_start_ns(k) for k in range(4)]


def test_start_blockers_name_missing_nodes_and_unmatched_topics():
    assert start_blockers(('a', 'b'), ['a', 'b', 'c'], [('/x', 2, 2)]) == []
    assert start_blockers(('a',), ['a'], [('/x', 3, 2)]) == []        # matched before seen
    got = start_blockers(('a', 'b'), ['a'], [('/x', 1, 2), ('/y', 1, 1), ('/x', 0, 1)])
    assert got == ["nodes not discovered: ['b']", "not matched yet on ['/x']"]
    assert node_names(' recorder,estimator  controller ') == ('recorder', 'estimator',
                                                              'controller')
    assert node_names('') == ()
    with pytest.raises(ValueError, match='wait_for_nodes'):
        node_names(['recorder'])


def test_bad_parameter_is_a_clear_error():
    """An unknown mode or a rate that does not divide the control rate names the parameter."""
    with ros_context() as ctx:
        with pytest.raises(ValueError, match='mode'):
            _plant(ctx, mode='fast')
        with pytest.raises(ValueError, match='mag_rate_hz'):
            _plant(ctx, mag_rate_hz=7)


def test_fast_command_check_accepts_exactly_what_check_command_accepts():
    """command_ok (numba, per period) is True exactly when check_command gives no reason."""
    from trt_sim.plant import PlantCore, command_ok

    core = PlantCore()
    a = core.params.actuators
    fmax, tmax = a.thrust_max * (1 + 1e-9), a.tilt_limit * (1 + 1e-9)
    rng = np.random.default_rng(12)
    edge = [0.0, -0.0, -1e-300, a.thrust_max, fmax, math.nextafter(fmax, math.inf), math.nan,
            math.inf, a.tilt_limit, tmax, math.nextafter(tmax, math.inf), -tmax]
    accepted = 0
    for k in range(4000):
        u = np.concatenate([rng.uniform(-0.5, 1.2 * a.thrust_max, 3),
                            rng.uniform(-1.2, 1.2, 3) * a.tilt_limit])
        for i in rng.integers(0, 6, k % 3):
            u[i] = edge[rng.integers(0, len(edge))]
        ok = command_ok(u, fmax, tmax)
        assert ok == (core.check_command(u) == ''), u
        accepted += ok
    assert 0 < accepted < 4000
