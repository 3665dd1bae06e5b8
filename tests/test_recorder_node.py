"""Recorder node over ROS: every published message lands in the bag, intact and decodable.

Ctrl-C closes the bag cleanly; SIGKILL still leaves a readable bag.
"""
import dataclasses
import os
import signal
import subprocess
import sys
import time

import pytest
import rclpy
import yaml
from graphtest import spin_until
from msg_samples import sample, to_plain
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu

import trt_msgs.msg as tm
from trt_bringup import bag_repair, bagio, msgdefs
from trt_bringup.recorder_node import DERIVED, FLUSH_CHECK_S, RecorderNode

pytestmark = pytest.mark.ros

TOPICS = {
    '/trt/setpoint': tm.Setpoint, '/trt/ground_truth': tm.VehicleState,
    '/trt/actuator_command': tm.ActuatorCommand, '/trt/controller_status': tm.ControllerStatus,
    '/trt/rc': tm.RcInput, '/trt/link_stats': tm.LinkStats, '/trt/imu': Imu,
    '/trt/baro': FluidPressure, '/clock': Clock,
}
DISCOVERED = {'/trt/attitude': tm.Attitude}        # not in the explicit list: found by name
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE)


def _typename(cls):
    return f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}'


def _plain_rosbags(msg):
    """rosbags-decoded message -> nested plain values, comparable with msg_samples.to_plain."""
    if hasattr(msg, '__dataclass_fields__'):
        return {f.name: _plain_rosbags(getattr(msg, f.name)) for f in dataclasses.fields(msg)
                if not f.name.startswith('__') and not f.name.isupper()}   # no constants
    if hasattr(msg, 'tolist'):
        return msg.tolist()
    return msg


@pytest.fixture
def ctx(ros_env):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    yield context
    rclpy.try_shutdown(context=context)


def _serialized(cls, seed):
    """CDR bytes of a sample message."""
    from rclpy.serialization import serialize_message

    return serialize_message(sample(cls, seed))


def _recorded(counts):
    """The counts of the topics recorded from the graph (not those the recorder derives)."""
    return {t: c for t, c in counts.items() if t not in DERIVED}


def _publishers(node, topics):
    return {t: node.create_publisher(cls, t, QOS) for t, cls in topics.items()}


def test_counts_and_content_in_process(ctx, tmp_path):
    n = 120
    bag = tmp_path / 'bag'
    rec = RecorderNode(output=bag, topics={t: _typename(c) for t, c in TOPICS.items()},
                       context=ctx)
    assert not bag.exists()                              # constructor: no disk side effect
    talker = rclpy.create_node('talker', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    ex.add_node(talker)
    try:
        pubs = _publishers(talker, {**TOPICS, **DISCOVERED})
        assert spin_until(ex, lambda: all(p.get_subscription_count() for p in pubs.values())
                           and set(DISCOVERED) <= set(rec.subscribed))
        sent = {t: [] for t in pubs}
        for i in range(n):
            for topic, pub in pubs.items():
                msg = sample(pub.msg_type, f'{topic}{i}')
                pub.publish(msg)
                sent[topic].append(to_plain(msg))
            ex.spin_once(timeout_sec=0)
        assert spin_until(ex, lambda: _recorded(rec.counts) == {t: n for t in pubs}), rec.counts
        counts = rec.close()
    finally:
        ex.shutdown()
        rec.destroy_node()
        talker.destroy_node()
    assert _recorded(counts) == {t: n for t in sent}
    assert set(counts) - set(sent) == set(DERIVED)          # odometry and /tf, from the truth
    assert not bag_repair.needs_repair(bag)
    ts = msgdefs.make_typestore()
    got = {t: [] for t in sent}
    with Reader(bag) as reader:
        for conn in reader.connections:
            if conn.topic in DERIVED:
                continue
            assert conn.msgcount == n, conn.topic
            assert conn.msgdef.data, conn.topic              # definition embedded
            msgdefs.register_msgdef(ts, conn.msgtype, conn.msgdef.data)
            assert conn.msgtype == _typename({**TOPICS, **DISCOVERED}[conn.topic])
        for conn, _t, raw in reader.messages(
                connections=[c for c in reader.connections if c.topic not in DERIVED]):
            got[conn.topic].append(_plain_rosbags(ts.deserialize_cdr(raw, conn.msgtype)))
    for topic in sent:
        assert got[topic] == sent[topic], topic


def test_topics_are_registered_before_their_first_message(ctx, tmp_path, monkeypatch):
    """register_topics puts the subscribed topics into the bag before any message.

    (Discovery and ``trt fly`` call it before the plant starts.) Their first messages then
    write no schema or channel record; a type rosbags cannot read is reported, not recorded.
    """
    bag = tmp_path / 'bag'
    topics = {t: _typename(c) for t, c in TOPICS.items()}
    rec = RecorderNode(output=bag, topics=topics, context=ctx)
    talker = rclpy.create_node('talker', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    ex.add_node(talker)
    try:
        assert not bag.exists()
        rec.register_topics()
        assert set(_recorded(rec._writer.topics)) == set(topics)   # in the bag, no messages
        added = []
        monkeypatch.setattr(rec._writer, 'add_topic', lambda *a, **k: added.append(a))
        pubs = _publishers(talker, TOPICS)
        assert spin_until(ex, lambda: all(p.get_subscription_count() for p in pubs.values()))
        for topic, pub in pubs.items():
            pub.publish(sample(pub.msg_type, topic))
        assert spin_until(ex, lambda: _recorded(rec.counts) == {t: 1 for t in pubs}), rec.counts
        assert added == []
        monkeypatch.undo()
        first = next(iter(topics))
        rec._unregistered.add(first)
        monkeypatch.setattr(rec._writer, 'add_topic',
                            lambda *a, **k: (_ for _ in ()).throw(ValueError('no definition')))
        rec.register_topics()
        monkeypatch.undo()
        assert first not in rec.subscribed and first in rec._failed
    finally:
        ex.shutdown()
        rec.destroy_node()
        talker.destroy_node()


def _metadata_total(bag):
    try:
        meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    except (FileNotFoundError, yaml.YAMLError):
        return 0
    return meta['rosbag2_bagfile_information']['message_count']


def _start_recorder(bag, ros_env):
    cmd = [sys.executable, '-m', 'trt_bringup.recorder_node', '-o', str(bag),
           '/trt/setpoint=trt_msgs/msg/Setpoint', '/clock=rosgraph_msgs/msg/Clock']
    return subprocess.Popen(cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _publish_to_process(ctx, proc, bag, n, then=None):
    """Publish n Setpoints and n Clocks; wait until the bag on disk reports them all."""
    node = rclpy.create_node('talker', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        pubs = _publishers(node, {'/trt/setpoint': tm.Setpoint, '/clock': Clock})
        assert spin_until(ex, lambda: all(p.get_subscription_count() for p in pubs.values()),
                           timeout_s=20), proc.poll()
        for i in range(n):
            pubs['/trt/setpoint'].publish(sample(tm.Setpoint, i))
            pubs['/clock'].publish(sample(Clock, i))
        assert spin_until(ex, lambda: _metadata_total(bag) >= 2 * n, timeout_s=20)
        if then is not None:
            then(pubs)
    finally:
        ex.shutdown()
        node.destroy_node()


def test_sigint_closes_bag_cleanly(ctx, ros_env, tmp_path):
    bag = tmp_path / 'bag'
    proc = _start_recorder(bag, ros_env)
    try:
        _publish_to_process(ctx, proc, bag, 200)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    assert '/trt/setpoint=200' in out
    assert not bag_repair.needs_repair(bag)                # index and footer written
    assert bagio.bag_info(bag)['topics']['/trt/setpoint']['count'] == 200


def test_sigkill_leaves_readable_bag(ctx, ros_env, tmp_path):
    bag = tmp_path / 'bag'
    proc = _start_recorder(bag, ros_env)

    def burst_and_kill(pubs):
        for i in range(200, 400):
            pubs['/trt/setpoint'].publish(sample(tm.Setpoint, i))
        os.kill(proc.pid, signal.SIGKILL)

    try:
        _publish_to_process(ctx, proc, bag, 200, then=burst_and_kill)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
    assert bag_repair.needs_repair(bag)                    # it never closed
    with Reader(bag) as reader:                          # readable as the kill left it
        counts = {c.topic: 0 for c in reader.connections}
        for conn, _t, _raw in reader.messages():
            counts[conn.topic] += 1
    assert counts['/clock'] == 200 and 200 <= counts['/trt/setpoint'] <= 400
    info = bagio.bag_info(bag)                           # repairs (indexes) then reads
    assert not bag_repair.needs_repair(bag)
    assert info['topics']['/trt/setpoint']['count'] == counts['/trt/setpoint']


@pytest.mark.parametrize('output', ['setpoint', 'rc'])
def test_pilot_publishes_scenario_at_50hz_of_sim_time(ctx, tmp_path, output):
    """/clock at 300 Hz for 2 s of sim time -> 100 setpoints (or RC frames) with its values.

    In ``rc`` mode the frames go through the mapper core and must give the scenario setpoint.
    """
    from rclpy.parameter import Parameter

    from trt_bringup.pilot_node import PilotNode
    from trt_bringup.scenario import load
    bag = tmp_path / 'bag'
    topic, msgtype = (('/trt/setpoint', 'trt_msgs/msg/Setpoint') if output == 'setpoint'
                      else ('/trt/rc', 'trt_msgs/msg/RcInput'))
    pilot = PilotNode(context=ctx, parameter_overrides=[
        Parameter('scenario', value='attitude'), Parameter('output', value=output)])
    rec = RecorderNode(output=bag, context=ctx, topics={
        topic: msgtype, '/clock': 'rosgraph_msgs/msg/Clock'})
    clock_node = rclpy.create_node('clock', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (pilot, rec, clock_node):
        ex.add_node(n)
    try:
        pub = clock_node.create_publisher(Clock, '/clock', QOS)
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 2
                           and rec._subs[topic][0] is not None
                           and pilot._pub.get_subscription_count() >= 1)
        start = 5.0                                  # inside the roll sine (5 .. 15 s)
        for k in range(600):
            msg = Clock()
            ns = int(round((start + k / 300) * 1e9))
            msg.clock.sec, msg.clock.nanosec = ns // 10**9, ns % 10**9
            pub.publish(msg)
            ex.spin_once(timeout_sec=0)
            ex.spin_once(timeout_sec=0)
        assert spin_until(ex, lambda: rec.counts.get(topic, 0) >= 100
                           and rec.counts.get('/clock', 0) == 600), rec.counts
        rec.close()
    finally:
        ex.shutdown()
        for n in (pilot, rec, clock_node):
            n.destroy_node()
    sp = bagio.read_bag(bag)[topic]
    assert len(sp) == 100
    assert abs(sp.t[0] - start) < 1e-9 and abs(sp.t[-1] - (start + 1.98)) < 1e-6
    scenario = load('attitude')
    if output == 'setpoint':
        rolls = sp['roll']
    else:
        from trt_control.setpoint import SetpointMapper, mapper_config_from
        mapper = SetpointMapper(mapper_config_from())
        rolls = [mapper.update(t, True, list(n)).roll for t, n in zip(sp.t, sp['normalized'])]
    assert max(abs(r) for r in rolls) > 1e-3
    for t, roll in zip(sp.t, rolls):
        assert roll == pytest.approx(scenario.setpoint(t)['roll'], abs=1e-12)


class FakeClock:
    """A monotonic clock [s] the test moves by hand (the bag writer's flush clock)."""

    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def test_flush_deadline_and_the_early_flush_after_the_named_topic(ctx, tmp_path):
    """The flush deadline, and the early flush after the ``flush_after`` topic.

    A chunk goes out at a ``flush_after`` message once 0.8 of the interval has passed, at any
    message once the whole interval has, and from the flush check when messages stop.
    """
    from rclpy.parameter import Parameter

    bag = tmp_path / 'bag'
    rec = RecorderNode(output=bag, context=ctx, topics={
        '/trt/setpoint': 'trt_msgs/msg/Setpoint',
        '/trt/actuator_command': 'trt_msgs/msg/ActuatorCommand'},
        parameter_overrides=[Parameter('flush_interval_s', value=1.0),
                             Parameter('flush_after', value=['/trt/actuator_command']),
                             Parameter('discovery_period_s', value=60.0)])   # no tick flush
    clock = rec._writer.clock = FakeClock()
    talker = rclpy.create_node('talker', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    ex.add_node(talker)
    size = rec._writer.mcap_path.stat

    def send(topic, cls, n):
        pubs[topic].publish(sample(cls, f'{topic}{n}'))
        assert spin_until(ex, lambda: rec.counts.get(topic) == n)

    try:
        pubs = _publishers(talker, {'/trt/setpoint': tm.Setpoint,
                                    '/trt/actuator_command': tm.ActuatorCommand})
        assert spin_until(ex, lambda: all(p.get_subscription_count() for p in pubs.values()))
        rec.register_topics()                               # opens the bag at clock.t
        send('/trt/setpoint', tm.Setpoint, 1)
        size0 = size().st_size
        clock.t += 0.85
        send('/trt/setpoint', tm.Setpoint, 2)               # 0.85 of the interval: kept
        assert size().st_size == size0
        send('/trt/actuator_command', tm.ActuatorCommand, 1)    # after 0.8: the early flush
        size1 = size().st_size
        assert size1 > size0 + 2 * 60
        clock.t += 0.99
        send('/trt/setpoint', tm.Setpoint, 3)
        assert size().st_size == size1
        clock.t += 0.01                                     # the whole interval: any message
        send('/trt/setpoint', tm.Setpoint, 4)
        size2 = size().st_size
        assert size2 > size1
        send('/trt/setpoint', tm.Setpoint, 5)
        clock.t += 0.5
        rec._flush_check()                                  # messages stopped: not yet due
        assert size().st_size == size2
        clock.t += 0.5
        rec._flush_check()                                  # due: the check writes it
        assert size().st_size > size2
        assert rec._flush_timer.timer_period_ns == int(FLUSH_CHECK_S * 1e9)
        counts = rec.close()
    finally:
        ex.shutdown()
        rec.destroy_node()
        talker.destroy_node()
    assert counts == {'/trt/setpoint': 5, '/trt/actuator_command': 1}


def test_nothing_is_written_before_the_first_clock(ctx, tmp_path):
    """With sim time, messages before the first /clock wait for it and take its time."""
    from rclpy.parameter import Parameter

    bag = tmp_path / 'bag'
    rec = RecorderNode(output=bag, context=ctx, topics={
        '/trt/setpoint': 'trt_msgs/msg/Setpoint', '/clock': 'rosgraph_msgs/msg/Clock'},
        parameter_overrides=[Parameter('use_sim_time', value=True)])
    talker = rclpy.create_node('talker', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    ex.add_node(talker)
    try:
        pubs = _publishers(talker, {'/trt/setpoint': tm.Setpoint, '/clock': Clock})
        assert spin_until(ex, lambda: all(p.get_subscription_count() for p in pubs.values()))
        for i in range(3):                                  # a graph already running
            pubs['/trt/setpoint'].publish(sample(tm.Setpoint, f'early{i}'))
        assert spin_until(ex, lambda: len(rec._held) == 3)
        assert rec.counts.get('/trt/setpoint', 0) == 0
        for n, t_s in enumerate((108.0, 108.5), start=1):
            clock = Clock()
            clock.clock.sec = int(t_s)
            clock.clock.nanosec = int(t_s % 1 * 1e9)
            pubs['/clock'].publish(clock)
            assert spin_until(ex, lambda n=n: rec.counts.get('/clock') == n)
            pubs['/trt/setpoint'].publish(sample(tm.Setpoint, f'late{t_s}'))
        assert spin_until(ex, lambda: rec.counts.get('/trt/setpoint') == 5)
        rec.close()
    finally:
        ex.shutdown()
        rec.destroy_node()
        talker.destroy_node()
    with Reader(bag) as reader:
        times = {c.topic: [] for c in reader.connections}
        for conn, t_ns, _raw in reader.messages():
            times[conn.topic].append(t_ns)
    assert times['/clock'] == [108_000_000_000, 108_000_000_000]   # (the 2nd: the 1st's time)
    assert times['/trt/setpoint'] == [108_000_000_000] * 4 + [108_500_000_000]
    assert min(min(v) for v in times.values()) == 108_000_000_000    # no log time 0


def test_no_clock_at_all_records_nothing_and_says_so(ctx, tmp_path):
    """Sim time and no /clock: the held messages are dropped at close (counted)."""
    from rclpy.parameter import Parameter

    rec = RecorderNode(output=tmp_path / 'bag', context=ctx,
                       topics={'/trt/setpoint': 'trt_msgs/msg/Setpoint'},
                       parameter_overrides=[Parameter('use_sim_time', value=True)])
    try:
        rec._on_message('/trt/setpoint', b'\x00\x01\x00\x00' + bytes(80))
        assert len(rec._held) == 1
        counts = rec.close()
    finally:
        rec.destroy_node()
    assert counts == {'/trt/setpoint': 0} and rec.dropped_before_clock == 1


def test_a_full_disk_stops_recording_with_a_readable_bag(ctx, tmp_path, monkeypatch):
    """A write that fails (ENOSPC): one error, recording stops, the bag reads as it was."""
    import errno

    from trt_bringup import recorder

    bag = tmp_path / 'bag'
    rec = RecorderNode(output=bag, context=ctx,
                       topics={'/trt/setpoint': 'trt_msgs/msg/Setpoint'})
    try:
        rec.register_topics()
        raws = iter(_serialized(tm.Setpoint, f'x{i}') for i in range(40))  # (each distinct)
        for _ in range(10):
            rec._on_message('/trt/setpoint', next(raws))
        rec._writer.flush()

        def full(fd, buffers):
            raise OSError(errno.ENOSPC, 'No space left on device')

        monkeypatch.setattr(recorder.os, 'writev', full)
        for _ in range(10):
            rec._on_message('/trt/setpoint', next(raws))
        rec._writer.clock = lambda: 1e12                    # the flush is due
        rec._on_message('/trt/setpoint', next(raws))
        assert rec.error and 'No space left' in rec.error
        rec._on_message('/trt/setpoint', next(raws))        # ignored from now on
        rec.close()
    finally:
        rec.destroy_node()
    with Reader(bag) as reader:
        assert reader.message_count == 10
    assert bagio.bag_info(bag)['topics']['/trt/setpoint']['count'] == 10


def test_an_unwritable_output_fails_before_anything_starts(ctx, tmp_path):
    (tmp_path / 'file').write_text('x')
    with pytest.raises(ValueError, match='not a directory'):
        RecorderNode(output=tmp_path / 'file' / 'bag', context=ctx)
    with pytest.raises(ValueError, match='exists already'):
        RecorderNode(output=tmp_path / 'file', context=ctx)


BEST_EFFORT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=ReliabilityPolicy.BEST_EFFORT)


@pytest.mark.parametrize('explicit', [True, False], ids=['explicit-then-adapted', 'discovered'])
def test_best_effort_publishers_are_recorded_best_effort(ctx, tmp_path, explicit):
    """Best-effort publishers are recorded best effort (a reliable reader would not match).

    As ``ros2 bag record`` adapts: explicit topics are subscribed (reliable) before the
    publisher exists and re-subscribed when it appears; discovered ones are subscribed best
    effort.
    """
    from rclpy.parameter import Parameter

    topic = '/trt/setpoint'
    bag = tmp_path / 'bag'
    rec = RecorderNode(output=bag, context=ctx,
                       topics={topic: 'trt_msgs/msg/Setpoint'} if explicit else {},
                       parameter_overrides=[Parameter('discovery_period_s', value=0.02)])
    talker = rclpy.create_node('talker', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    ex.add_node(talker)
    try:
        if explicit:
            assert rec._subs[topic][2] == ReliabilityPolicy.RELIABLE
        pub = talker.create_publisher(tm.Setpoint, topic, BEST_EFFORT_QOS)
        assert spin_until(ex, lambda: topic in rec._subs and rec._subs[topic][2]
                          == ReliabilityPolicy.BEST_EFFORT and pub.get_subscription_count())
        for i in range(20):
            pub.publish(sample(tm.Setpoint, i))
            ex.spin_once(timeout_sec=0)
        assert spin_until(ex, lambda: rec.counts.get(topic) == 20), rec.counts
        counts = rec.close()
    finally:
        ex.shutdown()
        rec.destroy_node()
        talker.destroy_node()
    assert counts == {topic: 20}


def test_discovery_runs_after_flush_after_messages_not_on_the_tick(ctx, tmp_path):
    """While ``flush_after`` messages flow, discovery follows them; the tick takes over after."""
    import traceback

    from rclpy.parameter import Parameter

    rec = RecorderNode(output=tmp_path / 'bag', context=ctx, topics={
        '/trt/actuator_command': 'trt_msgs/msg/ActuatorCommand'},
        parameter_overrides=[Parameter('flush_after', value=['/trt/actuator_command']),
                             Parameter('discovery_period_s', value=0.05)])
    where = []
    discover = rec.discover

    def spy():
        names = [f.name for f in traceback.extract_stack()]
        where.append('message' if '_on_message' in names else 'tick')
        discover()

    rec.discover = spy
    talker = rclpy.create_node('talker', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    ex.add_node(talker)
    try:
        cmd = talker.create_publisher(tm.ActuatorCommand, '/trt/actuator_command', 10)
        assert spin_until(ex, lambda: cmd.get_subscription_count() == 1)
        where.clear()
        t_end = time.monotonic() + 0.6
        late = None
        while time.monotonic() < t_end:
            cmd.publish(sample(tm.ActuatorCommand, 'c'))
            if late is None and time.monotonic() > t_end - 0.4:     # a topic appears mid-flow
                late = talker.create_publisher(tm.Setpoint, '/trt/setpoint', 10)
            ex.spin_once(timeout_sec=0.01)
        assert '/trt/setpoint' in rec.subscribed                  # found by the message path
        assert where and set(where) == {'message'}, where
        assert spin_until(ex, lambda: 'tick' in where, timeout_s=2.0)  # messages stopped: tick
        rec.close()
    finally:
        ex.shutdown()
        rec.destroy_node()
        talker.destroy_node()


def test_resume_plant_waits_until_every_node_is_heard(ctx, tmp_path):
    """``resume_plant`` sends a held plant RESUME only once the nodes waited for are heard.

    A launched graph: the estimator (here ``talker``) comes up after the recorder and the
    plant; the plant stays held until the recorder's reader of its topic is matched.
    """
    from rclpy.parameter import Parameter

    from trt_sim.plant_node import PlantNode

    plant = PlantNode(context=ctx, parameter_overrides=[
        Parameter('start_paused', value=True), Parameter('ideal_sensors', value=True)])
    rec = RecorderNode(output=tmp_path / 'bag', context=ctx,
                       topics={'/trt/attitude': 'trt_msgs/msg/Attitude',
                               '/clock': 'rosgraph_msgs/msg/Clock'},
                       parameter_overrides=[Parameter('discovery_period_s', value=0.05),
                                            Parameter('resume_plant', value='/plant/step'),
                                            Parameter('wait_for_nodes', value='plant talker')])
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(plant)
    ex.add_node(rec)
    talker = None
    try:
        spin_until(ex, lambda: False, timeout_s=1.5)
        assert plant.paused and plant.published_periods == 0        # talker not there yet
        talker = rclpy.create_node('talker', context=ctx)
        pub = talker.create_publisher(tm.Attitude, '/trt/attitude', QOS)
        ex.add_node(talker)
        assert spin_until(ex, lambda: plant.published_periods >= 1, timeout_s=10)
        assert not plant.paused and pub.get_subscription_count() == 1
        assert rec._resume is None                                  # sent once
        assert spin_until(ex, lambda: rec.counts.get('/clock', 0) >= 1)   # period 0 recorded
        counts = rec.close()
    finally:
        ex.shutdown()
        rec.destroy_node()
        plant.destroy_node()
        if talker is not None:
            talker.destroy_node()
    assert counts['/trt/attitude'] == 0


def test_an_empty_output_names_the_bag_as_ros2_bag_record_does(ctx, tmp_path, monkeypatch):
    """``output: ''`` (the launch file's default): ``rosbag2_<date>-<time>`` in the cwd."""
    import datetime

    from rclpy.parameter import Parameter

    from trt_bringup.recorder_node import default_output

    assert default_output(datetime.datetime(2026, 12, 17, 1, 2, 3)) == \
        'rosbag2_2026_12_17-01_02_03'
    monkeypatch.chdir(tmp_path)
    before = datetime.datetime.now().replace(microsecond=0)
    rec = RecorderNode(context=ctx, topics={}, parameter_overrides=[Parameter('output', value='')])
    try:
        stamp = datetime.datetime.strptime(str(rec.output), 'rosbag2_%Y_%m_%d-%H_%M_%S')
        assert before <= stamp <= datetime.datetime.now()
        assert not rec.output.is_absolute() and not rec.output.exists()
    finally:
        rec.destroy_node()


def test_state_publisher_publishes_the_recorders_odometry(ctx):
    """The live node's odometry is the bytes the recorder derives (same core, same rate)."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    from trt_bringup import odometry
    from trt_bringup.state_publisher_node import StatePublisherNode
    from trt_sim import conversions as cv

    node = StatePublisherNode(context=ctx)
    talker = rclpy.create_node('talker', context=ctx)
    got = []
    talker.create_subscription(Odometry, odometry.ODOMETRY_TRUTH, got.append, QOS, raw=True)
    pub = talker.create_publisher(tm.VehicleState, '/trt/ground_truth', QOS)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(talker)
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0
                          and node.count_subscribers(odometry.ODOMETRY_TRUTH) > 0)
        m = cv.PlantMessages()
        x = [0.0] * 13
        x[0:3], x[3:6], x[6] = [1.0, 2.0, 3.0], [0.5, 0.0, 0.0], 1.0
        import numpy as np

        first = m.vehicle_state_from(0, np.array(x), np.zeros(3), np.zeros(6))
        pub.publish(first)                                # through DDS: the wiring
        assert spin_until(ex, lambda: len(got) == 1)
        for k in range(1, 30):                            # 300 Hz -> 25 Hz: 2 more kept
            node._on_truth(m.vehicle_state_from(k * 3_333_333, np.array(x), np.zeros(3),
                                                np.zeros(6)))
        assert spin_until(ex, lambda: len(got) == 3)
    finally:
        ex.shutdown()
        node.destroy_node()
        talker.destroy_node()
    msgs = [deserialize_message(bytes(g), Odometry) for g in got]
    assert [m.header.stamp.nanosec for m in msgs] == [k * 3_333_333 for k in (0, 13, 25)]
    assert msgs[0].pose.pose.position.z == 3.0 and msgs[0].twist.twist.linear.x == 0.5
    frames = odometry.FlightFrames(node.frames.arms)
    assert bytes(got[0]) == frames.truth_odometry(0, (1.0, 2.0, 3.0), (0.5, 0.0, 0.0),
                                                  (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_a_resent_message_is_recorded_once(ctx, tmp_path):
    """The same bytes again on a topic (a lockstep resend) are counted, not written again.

    A message that differs in anything (here only its stamp) is a new one.
    """
    from rclpy.serialization import serialize_message

    from trt_common.messages import header

    bag = tmp_path / 'bag'
    rec = RecorderNode(output=bag, context=ctx,
                       topics={'/trt/setpoint': 'trt_msgs/msg/Setpoint'})
    try:
        first = serialize_message(tm.Setpoint(header=header(5, 'base_link'), roll=0.1))
        again = serialize_message(tm.Setpoint(header=header(5, 'base_link'), roll=0.1))
        later = serialize_message(tm.Setpoint(header=header(6, 'base_link'), roll=0.1))
        for data in (first, again, again, later, first):
            rec._on_message('/trt/setpoint', data)
        assert rec.counts['/trt/setpoint'] == 3 and rec.repeats == {'/trt/setpoint': 2}
        assert rec.heard['/trt/setpoint'] == 5
        rec.close()
    finally:
        rec.destroy_node()
    with Reader(bag) as reader:
        stamps = [raw for _c, _t, raw in reader.messages()]
    assert stamps == [first, later, first]
