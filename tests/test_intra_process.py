"""Intra-process delivery (``trt_common.intra_process``): what DDS would deliver, without DDS."""

import threading

import pytest
import rclpy
from graphtest import spin_until
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Empty, String, UInt32

from trt_common import intra_process
from trt_common.intra_process import IntraProcess
from trt_common.node_params import make_executor

pytestmark = pytest.mark.ros

RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST)


@pytest.fixture
def graph(ros_env):
    """``graph(n[, executor])``: a context on the test's domain, ``n`` nodes, their executor.

    The executor defaults to the graph's (EventsExecutor).
    """
    contexts = []

    def make(n=2, executor=make_executor):
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=int(ros_env['ROS_DOMAIN_ID']))
        contexts.append(ctx)
        nodes = [rclpy.create_node(f'n{i}_{len(contexts)}', context=ctx) for i in range(n)]
        ex = executor(context=ctx)
        for node in nodes:
            ex.add_node(node)
        return nodes, ex
    yield make
    for ctx in contexts:
        rclpy.try_shutdown(context=ctx)


def _one_topic(graph, pub_qos=RELIABLE, sub_qos=RELIABLE):
    """Nodes a, b, a bus on both; a publishes UInt32 on /trt/t, b's reader keeps the values.

    Returns ``(a, b, ex, pub, got, bus)``.
    """
    (a, b), ex = graph()
    pub = a.create_publisher(UInt32, '/trt/t', pub_qos)
    got = []
    b.create_subscription(UInt32, '/trt/t', lambda m: got.append(m.data), sub_qos)
    bus = IntraProcess(ex)
    bus.attach([a, b])
    return a, b, ex, pub, got, bus


def _counting(pub):
    """Wrap ``pub.publish`` (the DDS path once the bus wraps it) to count its calls."""
    calls = []
    original = pub.publish

    def publish(msg):
        calls.append(msg)
        return original(msg)
    pub.publish = publish
    return calls


def _wait_matched(pub, n, executors):
    assert spin_until(executors, lambda: pub.get_subscription_count() == n), \
        pub.get_subscription_count()


def test_local_readers_get_every_message_once_without_dds(graph):
    """Raw and typed readers get each message once, in order, and the DDS write never runs."""
    (a, b), ex = graph()
    pub = a.create_publisher(UInt32, '/trt/t', RELIABLE)
    raw, typed = [], []
    b.create_subscription(UInt32, '/trt/t', raw.append, RELIABLE, raw=True)
    b.create_subscription(UInt32, '/trt/t', lambda m: typed.append(m.data), RELIABLE)
    _wait_matched(pub, 2, [ex])
    dds = _counting(pub)
    bus = IntraProcess(ex)
    bus.attach([a, b])
    sent = UInt32()
    for i in range(20):
        if i % 2:
            pub.publish(serialize_message(UInt32(data=i)))
        else:
            sent.data = i
            pub.publish(sent)               # reused: the reader still sees the value sent
            sent.data = 999
    assert spin_until([ex], lambda: len(raw) == 20 and len(typed) == 20)
    assert [deserialize_message(d, UInt32).data for d in raw] == list(range(20))
    assert typed == list(range(20))
    assert all(isinstance(d, bytes) for d in raw)
    assert dds == [] and bus.published_dds == 0 and bus.delivered == 40
    for _ in range(20):
        ex.spin_once(timeout_sec=0.01)
    assert len(raw) == 20 and len(typed) == 20          # nothing came twice


def test_an_outside_reader_switches_the_topic_to_dds(graph, monkeypatch):
    """A reader in another participant gets everything; the local one still gets it once.

    When it leaves, the topic goes back to intra-process delivery.
    """
    monkeypatch.setattr(intra_process, 'MATCH_CHECK_S', 0.0)
    (a, b), ex = graph()
    (c,), ex_out = graph(1)
    pub = a.create_publisher(UInt32, '/trt/t', RELIABLE)
    local, outside = [], []
    b.create_subscription(UInt32, '/trt/t', lambda m: local.append(m.data), RELIABLE)
    sub_out = c.create_subscription(UInt32, '/trt/t', lambda m: outside.append(m.data),
                                    RELIABLE)
    _wait_matched(pub, 2, [ex, ex_out])
    bus = IntraProcess(ex)
    bus.attach([a, b])
    for i in range(10):
        pub.publish(UInt32(data=i))
    assert spin_until([ex, ex_out], lambda: len(local) == 10 and len(outside) == 10)
    assert bus.published_dds == 10 and bus.delivered == 0
    c.destroy_subscription(sub_out)
    _wait_matched(pub, 1, [ex, ex_out])
    for i in range(10, 15):
        pub.publish(UInt32(data=i))
    assert spin_until([ex], lambda: len(local) == 15)
    for _ in range(20):
        ex.spin_once(timeout_sec=0.01)
    assert local == list(range(15)) and outside == list(range(10))
    assert bus.published_dds == 10 and bus.delivered == 5


def test_close_gives_the_nodes_their_own_methods_back(graph):
    """After ``close`` the publisher and node methods are the class's again: DDS as before."""
    (a, b), ex = graph()
    pub = a.create_publisher(UInt32, '/trt/t', RELIABLE)
    got = []
    b.create_subscription(UInt32, '/trt/t', lambda m: got.append(m.data), RELIABLE)
    _wait_matched(pub, 1, [ex])
    mine = _counting(pub)                        # a wrapper of the user's, set before attach
    theirs = pub.publish
    bus = IntraProcess(ex)
    bus.attach([a, b])
    assert 'publish' in vars(pub) and 'create_subscription' in vars(b)
    leftover = pub.publish
    bus.close()
    assert pub.publish is theirs
    assert not {'create_publisher', 'create_subscription', 'destroy_subscription'} & set(vars(b))
    pub.publish(UInt32(data=7))
    assert spin_until([ex], lambda: got == [7])
    leftover(UInt32(data=8))                     # a wrapper kept elsewhere: DDS after close
    assert spin_until([ex], lambda: got == [7, 8])
    assert bus.delivered == 0 and bus.published_dds == 1 and len(mine) == 2


@pytest.mark.parametrize('history,expected', [(HistoryPolicy.KEEP_LAST, list(range(7, 12))),
                                              (HistoryPolicy.KEEP_ALL, list(range(12)))])
def test_a_slow_reader_keeps_its_qos_depth(graph, history, expected):
    """Keep-last 5: a reader that did not run during 12 publishes gets the newest 5."""
    qos = QoSProfile(depth=5, history=history, reliability=ReliabilityPolicy.RELIABLE)
    _a, _b, ex, pub, got, bus = _one_topic(graph, QoSProfile(depth=50, history=history), qos)
    for i in range(12):
        pub.publish(UInt32(data=i))
    spin_until([ex], lambda: len(got) >= len(expected))
    for _ in range(10):
        ex.spin_once(timeout_sec=0.01)
    assert got == expected and bus.delivered == len(expected)


def test_subscriptions_made_or_destroyed_after_attach(graph):
    """A later subscription is served; a destroyed one gets nothing more, not even queued."""
    (a, b), ex = graph()
    pub = a.create_publisher(UInt32, '/trt/t', RELIABLE)
    bus = IntraProcess(ex)
    bus.attach([a, b])
    pub.publish(UInt32(data=0))                          # no reader yet: dropped, as DDS
    got = []
    sub = b.create_subscription(UInt32, '/trt/t', lambda m: got.append(m.data), RELIABLE)
    pub.publish(UInt32(data=1))
    assert spin_until([ex], lambda: got == [1])
    pub.publish(UInt32(data=2))
    b.destroy_subscription(sub)
    pub.publish(UInt32(data=3))
    for _ in range(20):
        ex.spin_once(timeout_sec=0.01)
    assert got == [1]          # (3 may go to DDS while the old match lingers: to nobody)
    assert bus.delivered == 1  # (2 was queued, not delivered)


def test_destroying_another_nodes_subscription_changes_nothing(graph):
    """A node cannot destroy another node's subscription (rclpy: False): its queue stays."""
    a, b, ex, pub, got, bus = _one_topic(graph)
    pub.publish(UInt32(data=6))
    assert spin_until([ex], lambda: got == [6])
    pub.publish(UInt32(data=7))                          # queued for b's reader
    assert a.destroy_subscription(next(iter(b.subscriptions))) is False
    pub.publish(UInt32(data=8))
    assert spin_until([ex], lambda: got == [6, 7, 8]), got
    assert bus.delivered == 3                            # all through the bus


def test_message_info_readers_and_latched_publishers_use_dds(graph):
    """A callback that takes a MessageInfo puts its topic on DDS, for every reader.

    A transient-local publisher keeps its DDS ``publish`` (late joiners need its history).
    The MessageInfo reader is destroyed before the executor runs: the EventsExecutor of rclpy
    7.1 fails on MessageInfo callbacks ("null argument to internal routine"), with or without
    this bus; the messages already sent through DDS still reach the plain reader.
    """
    (a, b), ex = graph()
    pub = a.create_publisher(UInt32, '/trt/t', RELIABLE)
    plain = []
    b.create_subscription(UInt32, '/trt/t', lambda m: plain.append(m.data), RELIABLE)
    with_info = b.create_subscription(UInt32, '/trt/t', lambda m, info: None, RELIABLE)
    latched_qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    latched = a.create_publisher(UInt32, '/trt/latched', latched_qos)
    before = latched.publish
    _wait_matched(pub, 2, [ex])
    bus = IntraProcess(ex)
    bus.attach([a, b])
    assert latched.publish == before
    for i in range(5):
        pub.publish(UInt32(data=i))
    assert bus.published_dds == 5 and bus.delivered == 0
    b.destroy_subscription(with_info)
    assert spin_until([ex], lambda: len(plain) == 5)
    for _ in range(10):
        ex.spin_once(timeout_sec=0.01)
    assert plain == list(range(5))


def test_only_on_the_events_executor_and_its_own_nodes(graph):
    """Other executors are refused (order, callback groups); so are nodes spun elsewhere."""
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

    (a, _b), ex = graph()
    for cls in (SingleThreadedExecutor, MultiThreadedExecutor):
        other = cls(context=a.context)
        with pytest.raises(ValueError, match='EventsExecutor'):
            IntraProcess(other)
        other.shutdown()
    (c,), _ex2 = graph(1)
    with pytest.raises(ValueError, match='does not spin'):
        IntraProcess(ex).attach([a, c])


def test_incompatible_qos_and_wrong_types_behave_as_with_dds(graph):
    """A reliable reader of a best-effort writer gets nothing; a wrong type raises."""
    best = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
    _a, _b, ex, pub, got, bus = _one_topic(graph, pub_qos=best)
    pub.publish(UInt32(data=1))
    for _ in range(20):
        ex.spin_once(timeout_sec=0.01)
    assert got == [] and bus.delivered == 0
    with pytest.raises(TypeError):
        pub.publish(String(data='no'))
    # Fast DDS refuses a second type on a topic in one participant; the check by hand:
    fake = type('Endpoint', (), {})
    p, q = fake(), fake()
    p.msg_type, p.qos_profile, q.qos_profile = UInt32, RELIABLE, RELIABLE
    q.msg_type = String
    assert not intra_process._compatible(p, q)
    q.msg_type = UInt32
    assert intra_process._compatible(p, q)


def test_deliveries_keep_publish_order_and_raise_in_the_executor(graph):
    """Across topics a reader sees publish order; what a callback publishes comes after.

    A callback's exception comes out of the executor's spin, as with DDS.
    """
    (a, b), ex = graph()
    px = a.create_publisher(UInt32, '/trt/x', RELIABLE)
    py = a.create_publisher(UInt32, '/trt/y', RELIABLE)
    pz = b.create_publisher(UInt32, '/trt/z', RELIABLE)
    seen = []

    def on_x(m):
        seen.append(('x', m.data))
        pz.publish(UInt32(data=m.data * 10))
    b.create_subscription(UInt32, '/trt/x', on_x, RELIABLE)
    b.create_subscription(UInt32, '/trt/y', lambda m: seen.append(('y', m.data)), RELIABLE)
    a.create_subscription(UInt32, '/trt/z', lambda m: seen.append(('z', m.data)), RELIABLE)
    bus = IntraProcess(ex)
    bus.attach([a, b])
    px.publish(UInt32(data=1))
    py.publish(UInt32(data=2))
    px.publish(UInt32(data=3))
    assert spin_until([ex], lambda: len(seen) == 5)
    assert seen == [('x', 1), ('y', 2), ('x', 3), ('z', 10), ('z', 30)]

    def boom(_m):
        raise ValueError('boom in a callback')
    b.create_subscription(Empty, '/trt/e', boom, RELIABLE)
    pe = a.create_publisher(Empty, '/trt/e', RELIABLE)
    pe.publish(Empty())
    py.publish(UInt32(data=5))                  # (in the same round as the exception)
    with pytest.raises(ValueError, match='boom in a callback'):
        spin_until([ex], lambda: False, timeout_s=1.0)
    px.publish(UInt32(data=4))                  # the bus still delivers afterwards
    assert spin_until([ex], lambda: seen[-1] == ('z', 40))
    assert seen[5:] == [('y', 5), ('x', 4), ('z', 40)]
    assert bus.delivered == 5 + 1 + 3           # (the raising callback was called once)


def test_a_destroyed_publisher_raises_as_in_rclpy(graph):
    """``publish`` after ``destroy_publisher`` fails as rclpy's does, nothing is delivered."""
    a, _b, ex, pub, got, bus = _one_topic(graph)
    pub.publish(UInt32(data=1))
    assert spin_until([ex], lambda: got == [1])
    a.destroy_publisher(pub)
    bus.attach([a])                             # (a refresh must not bring it back)
    with pytest.raises(Exception, match='destruction was requested'):
        pub.publish(UInt32(data=2))
    for _ in range(10):
        ex.spin_once(timeout_sec=0.01)
    assert got == [1] and bus.delivered == 1


@pytest.mark.parametrize('history', [HistoryPolicy.KEEP_ALL, HistoryPolicy.KEEP_LAST])
def test_publishes_from_threads_arrive_once_each_in_order(graph, history):
    """Three threads publishing at once: every sample once, each thread's in its order.

    The interpreter switches threads every microsecond here (5 ms by default), so races
    between the publishers and the drain show: a version of the bus that queued a sample's
    entry and its bytes in two steps left one sample in 6,000 queued in 7 of 10 such runs.
    """
    import sys

    keep_all = QoSProfile(depth=10_000, history=history)   # (keep-last: never full)
    _a, _b, ex, pub, got, bus = _one_topic(graph, keep_all, keep_all)
    n = 2000

    def send(base):
        for i in range(n):
            pub.publish(UInt32(data=base + i))
    threads = [threading.Thread(target=send, args=(k * 100_000,)) for k in range(3)]
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        for t in threads:
            t.start()
        done = spin_until([ex], lambda: len(got) >= 3 * n
                          and not any(t.is_alive() for t in threads), timeout_s=30)
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(interval)
    assert done and len(got) == 3 * n, (len(got), bus.delivered, bus.published_dds)
    for k in range(3):
        mine = [v - k * 100_000 for v in got if k * 100_000 <= v < (k + 1) * 100_000]
        assert mine == list(range(n))


def test_keep_last_from_threads_gives_exactly_the_depth(graph):
    """Three threads overflow a depth-3 reader that does not run: it then gets 3 samples."""
    qos = QoSProfile(depth=3, history=HistoryPolicy.KEEP_LAST)
    _a, _b, ex, pub, got, _bus = _one_topic(graph, QoSProfile(depth=50), qos)
    pub.publish(UInt32(data=0))                  # (the route refresh, before the threads)
    assert spin_until([ex], lambda: got == [0])
    got.clear()
    threads = [threading.Thread(target=lambda k=k: [pub.publish(UInt32(data=k * 1000 + i))
                                                   for i in range(500)]) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for _ in range(20):
        ex.spin_once(timeout_sec=0.01)
    assert len(got) == 3 and len(set(got)) == 3
    assert max(v % 1000 for v in got) == 499     # (the newest of some thread among them)


def test_publishes_from_a_thread_during_a_drain_are_delivered_by_it(graph):
    """A thread publishes while the drain is inside a callback: every sample once, in order."""
    keep_all = QoSProfile(depth=10, history=HistoryPolicy.KEEP_ALL)
    (a, b), ex = graph()
    pub = a.create_publisher(UInt32, '/trt/t', keep_all)
    got, sent = [], threading.Event()

    def on_message(m):
        got.append(m.data)
        if m.data == 0:
            sender.start()
            assert sent.wait(10)                 # (the drain waits here while they come)
    b.create_subscription(UInt32, '/trt/t', on_message, keep_all)
    bus = IntraProcess(ex)
    bus.attach([a, b])

    def send():
        for i in range(1, 501):
            pub.publish(UInt32(data=i))
        sent.set()
    sender = threading.Thread(target=send)
    pub.publish(UInt32(data=0))
    assert spin_until([ex], lambda: len(got) >= 501, timeout_s=20), len(got)
    sender.join()
    assert got == list(range(501)) and bus.delivered == 501


def test_close_from_a_callback_ends_the_round(graph):
    """``close`` from a callback: the rest of the round is dropped, nothing raises."""
    (a, b), ex = graph()
    pub = a.create_publisher(UInt32, '/trt/t', RELIABLE)
    got = []
    bus = IntraProcess(ex)

    def on_message(m):
        got.append(m.data)
        if m.data == 0:
            bus.close()
    b.create_subscription(UInt32, '/trt/t', on_message, RELIABLE)
    bus.attach([a, b])
    pub.publish(UInt32(data=0))
    pub.publish(UInt32(data=1))                  # (same round: dropped by the close)
    for _ in range(20):
        ex.spin_once(timeout_sec=0.01)
    assert got == [0] and bus.delivered == 1 and not bus._lock.locked()


def test_close_while_a_thread_publishes(graph):
    """A thread publishing through ``close``: no error in it, the bus's lock free after."""
    _a, _b, ex, pub, got, bus = _one_topic(graph)
    pub.publish(UInt32(data=0))
    assert spin_until([ex], lambda: got == [0])
    errors, started = [], threading.Event()

    def publish_many():
        try:
            for i in range(20000):
                pub.publish(UInt32(data=i))
                started.set()
        except Exception as exc:                 # any error fails the test
            errors.append(exc)
    t = threading.Thread(target=publish_many)
    t.start()
    assert started.wait(5)
    for _ in range(5):
        ex.spin_once(timeout_sec=0.001)
    bus.close()
    t.join()
    for _ in range(10):
        ex.spin_once(timeout_sec=0.01)
    assert not errors and not bus._lock.locked()


def test_bytes_a_typed_reader_cannot_read_are_not_counted_delivered(graph):
    """A raw publish of bad CDR to a typed reader raises in the executor; no callback ran."""
    _a, _b, ex, pub, got, bus = _one_topic(graph)
    pub.publish(UInt32(data=1))
    assert spin_until([ex], lambda: got == [1])
    pub.publish(b'\x00')
    with pytest.raises(Exception):               # noqa: B017 (rclpy's own error type)
        spin_until([ex], lambda: False, timeout_s=0.5)
    assert got == [1] and bus.delivered == 1 and not bus._lock.locked()


def test_an_endless_exchange_leaves_room_for_timers(graph):
    """Two nodes answering each other: a timer still runs between tasks, during the exchange.

    (Stopped at 20,000 messages, so a bus that never yielded would fail rather than hang.)
    """
    (a, b), ex = graph()
    ping = a.create_publisher(UInt32, '/trt/ping', RELIABLE)
    pong = b.create_publisher(UInt32, '/trt/pong', RELIABLE)
    last = [0]

    def answer(pub):
        def cb(m):
            last[0] = m.data
            if m.data < 20_000:
                pub.publish(UInt32(data=m.data + 1))
        return cb
    b.create_subscription(UInt32, '/trt/ping', answer(pong), RELIABLE)
    a.create_subscription(UInt32, '/trt/pong', answer(ping), RELIABLE)
    ticks = []
    a.create_timer(0.005, lambda: ticks.append(last[0]))
    IntraProcess(ex).attach([a, b])
    ping.publish(UInt32(data=0))
    assert spin_until([ex], lambda: last[0] >= 20_000, timeout_s=60)
    during = sorted(set(t for t in ticks if 0 < t < 20_000))
    assert len(during) >= 3, ticks


def test_composed_flight_is_the_same_over_dds(ros_env, tmp_path, monkeypatch):
    """``trt fly`` composed: intra-process and ``--dds`` fly the same trajectory and bag.

    The flight closes its bus (a bus left wrapped kept its executor alive, which slowed the
    next flight in the process).
    """
    from trt_bringup.fly import fly

    buses = []
    init = IntraProcess.__init__

    def recording_init(self, executor):
        init(self, executor)
        buses.append(self)
    monkeypatch.setattr(IntraProcess, '__init__', recording_init)
    monkeypatch.setenv('ROS_DOMAIN_ID', ros_env['ROS_DOMAIN_ID'])
    intra = fly('hover', out_dir=tmp_path / 'intra', duration=1.0)
    dds = fly('hover', out_dir=tmp_path / 'dds', duration=1.0, dds=True)
    assert len(buses) == 1
    assert buses[0]._executor is None and not buses[0]._wrapped and not buses[0]._nodes
    assert ((tmp_path / 'intra' / 'trajectory.csv').read_text()
            == (tmp_path / 'dds' / 'trajectory.csv').read_text())
    for run in (intra['run'], dds['run']):
        assert run['periods'] == 300
        published = {t: n for t, n in run['published'].items() if t != '/parameter_events'}
        assert {t: run['recorded'][t] for t in published} == published
    assert intra['metrics'] == dds['metrics']
    ip = intra['run']['intra_process']
    assert ip['published_dds'] == 0 and ip['delivered'] > 5 * 300
    assert dds['run']['intra_process'] is None
    with pytest.raises(ValueError, match='--dds'):
        fly('hover', out_dir=tmp_path / 'x', duration=1.0, dds=True, processes=True)


def test_publish_calls_and_the_flight_counter(graph):
    """The bus counts every publish call (local, DDS, refused); PublishCounter reads it.

    A transient-local publisher is not routed: the counter wraps it itself. After ``close``
    the counts stay as they were.
    """
    from trt_bringup.fly import PublishCounter

    (a, b), ex = graph()
    pub = a.create_publisher(UInt32, '/trt/t', RELIABLE)
    latched = a.create_publisher(UInt32, '/trt/latched',
                                 QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    got = []
    b.create_subscription(UInt32, '/trt/t', lambda m: got.append(m.data), RELIABLE)
    bus = IntraProcess(ex)
    bus.attach([a, b])
    assert bus.publish_calls(latched) is None
    calls = bus.publish_calls(pub)
    counter = PublishCounter([a, b], bus)
    for i in range(7):
        pub.publish(UInt32(data=i))
    with pytest.raises(TypeError):
        pub.publish(String(data='no'))          # (counted: rclpy's wrapper would count it too)
    latched.publish(UInt32(data=1))
    latched.publish(UInt32(data=2))
    assert spin_until([ex], lambda: len(got) == 7)
    assert calls() == 8
    assert {t: n for t, n in counter.counts.items() if t.startswith('/trt/')} == {
        '/trt/t': 8, '/trt/latched': 2}
    bus.close()
    pub.publish(UInt32(data=8))                 # (the node's own publish again: not counted)
    assert calls() == 8 and counter.counts['/trt/t'] == 8


def test_a_failed_task_creation_is_retried_by_the_next_publish(graph):
    """``create_task`` raising (a KeyboardInterrupt in rclpy's Task, say) leaves no stuck flag."""
    _a, _b, ex, pub, got, bus = _one_topic(graph)
    real = bus._executor
    failures = []

    class Failing:
        def create_task(self, fn):
            if not failures:
                failures.append(fn)
                raise KeyboardInterrupt
            return real.create_task(fn)
    bus._executor = Failing()
    with pytest.raises(KeyboardInterrupt):
        pub.publish(UInt32(data=1))
    assert not bus._scheduled
    pub.publish(UInt32(data=2))
    assert spin_until([ex], lambda: got == [1, 2])
