"""Recorder node: every ``/trt/*`` topic and ``/clock`` into a rosbag2 MCAP bag, losslessly.

Subscriptions are raw (``raw=True``: the serialised CDR bytes go to disk untouched, no
deserialisation) with a QoS that keeps everything the middleware delivers: reliable, keep-last
depth 1000, volatile. A topic whose publishers offer only best effort is subscribed best effort
(a reliable reader would not match them), as ``ros2 bag record`` adapts to offered QoS.

Topics: an explicit list (parameter ``topics``: entries ``name`` or ``name=pkg/msg/Type``, or the
``topics`` constructor argument, a dict name -> type) subscribed as soon as the type is known,
plus, with ``record_all_trt`` (default true), every ``/trt/*`` topic and ``/clock`` found by
``get_topic_names_and_types`` every ``discovery_period_s`` (wall time, so discovery runs even
while a lockstep sim clock stands still). To lose nothing at start, give the types explicitly:
the subscriptions then exist before the publishers do.

Timestamps: the bag's log time is the receive time on the node's clock (sim time with
``use_sim_time``, as in the sim; wall time for the real flight controller), as rosbag2 does;
header stamps stay inside the messages and :mod:`trt_bringup.bagio` uses them for analysis.
Receive times are monotonic, which also keeps a killed recorder's un-indexed file readable in
order. With sim time nothing is written before the first ``/clock`` (as rosbag2): messages
that come earlier (a recorder started on a running graph; in ``--realtime`` the first
period's IMU sample, which the plant sends before its ``/clock``) are held, at most
:data:`HOLD_MAX`, and written at the first ``/clock`` with its time as their log time; if no
``/clock`` ever comes they are dropped at close, with a warning. The node subscribes
``/clock`` for this even when it does not record it.

Flush timing (what a SIGKILL can lose): the chunk in memory is written when it is full, and
at the latest ``flush_interval_s`` (0.2 s, wall) after the last flush: any message checks that
deadline, and a flush timer every :data:`FLUSH_CHECK_S` (0.05 s) checks it when messages stop,
so a killed recorder loses at most the messages it received in the last 0.25 s of wall time
(messages still in the middleware's queues, not yet delivered to it, are lost too). With
``flush_after`` (topic names; ``trt fly`` sets ``/trt/controller_status``) the flush comes
early, at a message of those topics once ``0.8 * flush_interval_s`` has passed: the controller
publishes its status after the command, so the plant has the command already (in lockstep the
status is the period's last message; in real time the plant's held-back messages follow it),
and the few milliseconds of a flush do not fall between an IMU sample and the command it
causes. Discovery moves there too: with ``flush_after`` it runs after such a message once
``discovery_period_s`` has passed, and the tick does it only when those messages have stopped
for ``2 * discovery_period_s``.

Offered QoS: each topic's channel (and metadata.yaml) lists its publishers' QoS profiles as
the recorder saw them when the topic went into the bag (``get_publishers_info_by_topic``), as
rosbag2 records them. ``compression`` (``''`` or ``zstd``): the bag's chunk compression
(:mod:`trt_bringup.recorder`).

Derived ``/tf``: where ``tf2_msgs`` is not installed (no node can publish ``/tf``), the
recorder writes ``/tf`` into the bag itself from ``/trt/ground_truth``
(:mod:`trt_bringup.odometry`, at ``tf_rate_hz``), so Foxglove's 3D panel shows the flight;
with ``tf2_msgs`` the state publisher publishes it and ``/tf`` is recorded as a topic.

Errors: an output that cannot be created is a ``ValueError`` naming it (``main``: exit 2). A
write that fails while recording (a full disk) is logged once as an error; the recorder stops
writing, keeps the bag readable as it was before the failed write (``error`` says why) and
closes it as far as the disk allows.

A discovery costs ``get_topic_names_and_types`` once, ``count_publishers`` per subscribed
topic, and the publishers' QoS only for a topic whose publisher count changed: a few
milliseconds with the graph's 11 topics here, too much to fall inside a real-time period's
IMU -> command chain, which a wall-clock tick would at random.

Start of a launched graph (``sim.launch.py``): with ``resume_plant`` (the plant's ``~/step``
service) the recorder sends the paused plant RESUME once every node of ``wait_for_nodes`` is
discovered and each of its subscriptions is matched to those nodes' publishers of its topic
(``trt_common.node_params.StartGate``), so the bag starts at the first period on every
topic whatever order the processes start in. Only the plant can see its own subscribers
matched, so it waits for those itself (its ``wait_for_nodes``).

The bag file is created when the first subscribed topics go into it (:meth:`register_topics`,
at the first discovery or message; the constructor has no disk side effects);
:meth:`RecorderNode.close` (called by ``destroy_node``, on SIGINT/SIGTERM in ``main``) writes
the index. A SIGKILL leaves a readable bag (see :mod:`trt_bringup.recorder`).
"""

from __future__ import annotations

import argparse
import functools
import importlib
import math
import os
import pathlib
import sys
import threading
import time
from typing import TYPE_CHECKING

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from trt_bringup import node_specs, odometry
from trt_bringup.conversions import AttitudeReader, TruthReader, offered_qos
from trt_bringup.msgdefs import make_typestore
from trt_bringup.recorder import COMPRESSIONS, BagWriter
from trt_common.cdr import time_ns_at
from trt_common.messages import clock_to_ns
from trt_common.node_params import START_LOG_S, StartGate, node_names, spin, warm_logging
from trt_msgs.srv import Step

if TYPE_CHECKING:
    import datetime
    from collections.abc import Sequence
    from typing import Any

QOS_DEPTH = 1000
#: Messages held before the first /clock (sim time) at most; later ones are dropped.
HOLD_MAX = 10000
#: [s] wall period of the flush check (a flush is due ``flush_interval_s`` after the last).
FLUSH_CHECK_S = 0.05
#: With ``flush_after``: the early flush at such a message, as a share of the interval.
EARLY_FLUSH = 0.8
GROUND_TRUTH = '/trt/ground_truth'
ATTITUDE = '/trt/attitude'
#: Topics the recorder writes itself (``derive_rate_hz``), never subscribed.
DERIVED = (odometry.ODOMETRY_TRUTH, odometry.ODOMETRY_ESTIMATE, odometry.TF_TOPIC)


def tf2_available() -> bool:
    """True if ``tf2_msgs`` is importable (then the state publisher can publish ``/tf``)."""
    try:
        importlib.import_module('tf2_msgs.msg')
    except ImportError:
        return False
    return True


def message_class(msgtype: str) -> type:
    """Import the Python class of ``pkg/msg/Name``; ``ValueError`` if it is not installed."""
    try:
        pkg, sub, name = msgtype.split('/')
        return getattr(importlib.import_module(f'{pkg}.{sub}'), name)
    except (ValueError, ImportError, AttributeError) as exc:
        raise ValueError(f'cannot import message type {msgtype!r}: {exc}') from None


def parse_topics(entries: list[str]) -> dict:
    """``['name', 'name=pkg/msg/Type', ...]`` -> dict name -> type (None if not given)."""
    out = {}
    for entry in entries or ():
        name, _, msgtype = str(entry).partition('=')
        name = name.strip()
        if not name:
            continue
        out[name if name.startswith('/') else '/' + name] = msgtype.strip() or None
    return out


def check_output(path: pathlib.Path) -> None:
    """``ValueError`` if a bag cannot be created at ``path`` (exists, or not writable).

    Creates nothing: the parent (or its nearest existing ancestor) must be a writable
    directory.
    """
    path = pathlib.Path(path)
    if path.exists():
        raise ValueError(f'recorder output {path} exists already; not overwriting')
    parent = path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f'recorder output {path}: {parent} is not a directory')
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f'recorder output {path}: {parent} is not writable')


def wanted_by_default(topic: str) -> bool:
    """True for the topics recorded without an explicit list: ``/trt/*`` and ``/clock``."""
    return topic == '/clock' or topic.startswith('/trt/')


def default_output(now: datetime.datetime | None = None) -> str:
    """``rosbag2_YYYY_MM_DD-HH_MM_SS`` (local time), the name ``ros2 bag record`` picks."""
    import datetime

    return (now or datetime.datetime.now()).strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


class RecorderNode(Node):
    """Records topics into the rosbag2 MCAP bag directory ``output`` (see the module docstring).

    ``output`` and ``topics`` override the parameters of the same name; ``kwargs`` go to
    ``rclpy.node.Node`` (e.g. ``parameter_overrides``, ``context``).
    """

    def __init__(self, output: str | os.PathLike | None = None,
                 topics: Sequence[str] | None = None, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        self.values = node_specs.declare(self, 'recorder', node_specs.RECORDER)
        path = output if output is not None else self.values['output']
        path = pathlib.Path(path or default_output())
        check_output(path)
        self.output = path
        compression = self.values['compression']
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression: expected one of {list(COMPRESSIONS)}, got '
                             f'{compression!r}')
        self._explicit = dict(topics) if isinstance(topics, dict) else parse_topics(
            topics if topics is not None else self.values['topics'])
        self._record_all = bool(self.values['record_all_trt'])
        self._flush_after = frozenset(parse_topics(self.values['flush_after']))
        # The type store (message definitions for the bag's schemas) is made here, not at the
        # first message: it imports rosbags' type tables (about 0.5 s), which would stall the
        # graph's first period.
        self._writer = BagWriter(path, typestore=make_typestore(),
                                 chunk_bytes=self.values['chunk_bytes'],
                                 flush_interval_s=self.values['flush_interval_s'],
                                 auto_flush=not self._flush_after, compression=compression)
        self.error = None        # why writing stopped (a full disk), or None
        self._held = []          # (topic, data) received before the first /clock (sim time)
        self.dropped_before_clock = 0
        self._derive = None      # (FlightFrames, truth Decimator, estimate Decimator)
        rate = float(self.values['derive_rate_hz'])
        if rate > 0:
            from trt_sim.params import load_params

            arms = load_params(self.values['vehicle_config'] or None).arms
            self._derive = (odometry.FlightFrames(arms), odometry.Decimator(rate),
                            odometry.Decimator(rate))
            self._truth_reader = TruthReader()
            self._attitude_reader = AttitudeReader()
        self._derive_tf = self._derive is not None and not tf2_available()
        self._lock = threading.Lock()
        self._subs = {}          # topic -> (subscription, type, reliability)
        self._writes = {}        # topic -> the bag's message_writer of it (after its first)
        self._previous = {}      # topic -> the bytes last written on it (resends are repeats)
        self.repeats = {}        # topic -> messages not written: the same bytes again
        self._unregistered = set()   # topics subscribed but not yet in the bag
        self._sim_now = None     # ns, sim time of the last /clock received (sim time only)
        self._failed = set()
        self._publisher_counts = {}    # topic -> publishers seen at the last QoS check
        self._closed = False
        self._discovery_period = float(self.values['discovery_period_s'])
        self._last_discovery = -math.inf     # monotonic [s] of the last discovery
        for topic, msgtype in self._explicit.items():
            if msgtype and not self._derived(topic):
                self._subscribe(topic, msgtype)
        self._resume = None               # (client of the plant's ~/step, StartGate)
        service = self.values['resume_plant']
        if service:
            gate = StartGate(self, node_names(self.values['wait_for_nodes']),
                             self._endpoints, 'publishers')
            self._resume = (self.create_client(Step, service), gate)
        if self.get_clock().ros_time_is_active and '/clock' not in self._subs:
            # The first /clock starts the bag even when /clock is not recorded.
            self.create_subscription(message_class('rosgraph_msgs/msg/Clock'), '/clock',
                                     self._on_clock, QoSProfile(depth=QOS_DEPTH), raw=True)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(self.values['discovery_period_s'],
                                        self._tick, clock=self._steady)
        self._flush_timer = self.create_timer(FLUSH_CHECK_S, self._flush_check,
                                              clock=self._steady)

    # -- public

    @property
    def counts(self) -> dict[str, int]:
        """Topic -> messages written to the bag so far."""
        with self._lock:
            return dict(self._writer.counts)

    @property
    def heard(self) -> dict[str, int]:
        """Topic -> messages received: written, or repeats of the one before (``repeats``)."""
        with self._lock:
            out = dict(self._writer.counts)
            for topic, n in self.repeats.items():
                out[topic] = out.get(topic, 0) + n
            return out

    @property
    def subscribed(self) -> dict[str, str]:
        """Topic -> message type of every active subscription."""
        return {t: s[1] for t, s in self._subs.items()}

    def subscribe_published(self, nodes: list) -> list:
        """Subscribe now to the wanted topics ``nodes`` publish (nodes of this process).

        ``trt fly`` calls it before anything is published, so a topic outside the ``topics``
        list (the HIL bridge's ``/trt/fc/*``) loses no first messages to the discovery
        period. Types from the publishers; returns the topics subscribed.
        """
        added = []
        for node in nodes:
            for pub in node.publishers:
                topic = pub.topic_name
                if topic in self._subs or topic in self._failed or self._derived(topic):
                    continue
                if topic in self._explicit or (self._record_all and wanted_by_default(topic)):
                    cls = pub.msg_type
                    name = f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"
                    self._subscribe(topic, self._explicit.get(topic) or name,
                                    reliability=pub.qos_profile.reliability)
                    added.append(topic)
        return added

    def discover(self) -> None:
        """Subscribe to newly seen wanted topics; adapt reliability to the publishers' QoS."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._failed or not types or self._derived(topic):
                continue
            if topic in self._subs:
                self._adapt_qos(topic)
                continue
            wanted = topic in self._explicit or (self._record_all and wanted_by_default(topic))
            if wanted:
                msgtype = self._explicit.get(topic) or types[0]
                self._subscribe(topic, msgtype)
        self.register_topics()

    def register_topics(self) -> None:
        """Put the subscribed topics not yet in the bag into it (schema and channel records).

        A few milliseconds per topic. Done by discovery (the node's timer) and by ``trt fly``
        before the plant starts, so that it does not happen at a topic's first message (as
        it still does for a topic subscribed and heard between two discoveries): there, in
        the graph's first period, it delayed the attitude past the controller's input
        timeout in some runs, which then answered period 0 twice.
        """
        with self._lock:
            if self._closed or not self._unregistered or self.error:
                return
            self._writer.open()                # (its errors are not a topic's)
            for topic in sorted(self._unregistered):
                if not self._register(topic):
                    self.destroy_subscription(self._subs.pop(topic)[0])

    def _register(self, topic: str) -> bool:
        """Put ``topic`` into the bag (the lock held); False if rosbags cannot read its type.

        A topic that fails is logged and not recorded.
        """
        self._unregistered.discard(topic)
        try:
            self._writer.add_topic(topic, self._subs[topic][1], qos=[
                offered_qos(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)])
            for derived, msgtype in self._derived_from(topic):
                self._writer.add_topic(derived, msgtype)
            return True
        except ValueError as exc:              # no definition rosbags can read
            self._failed.add(topic)
            self.get_logger().error(f'not recording {topic}: {exc}')
            return False

    def _derived(self, topic: str) -> bool:
        """True for a topic the recorder writes itself (not subscribed)."""
        return self._derive is not None and topic in DERIVED

    def _derived_from(self, topic: str) -> list:
        """``(topic, type)`` of what the recorder derives from ``topic``'s messages."""
        if self._derive is None:
            return []
        if topic == GROUND_TRUTH:
            return [(odometry.ODOMETRY_TRUTH, odometry.ODOMETRY_TYPE)] + (
                [(odometry.TF_TOPIC, odometry.TF_TYPE)] if self._derive_tf else [])
        if topic == ATTITUDE:
            return [(odometry.ODOMETRY_ESTIMATE, odometry.ODOMETRY_TYPE)]
        return []

    def close(self) -> dict[str, int]:
        """Flush and close the bag (index, footer, metadata.yaml); returns the counts. Idempotent.

        Topics subscribed but silent are listed in the bag with 0 messages.
        """
        with self._lock:
            if not self._closed:
                self._closed = True
                if self._held:
                    self.get_logger().warning(
                        f'no /clock came: {len(self._held)} messages received before it not '
                        'recorded (with sim time the bag starts at the first /clock)')
                    self.dropped_before_clock += len(self._held)
                    self._held.clear()
                try:
                    if not self.error:
                        self._writer.open()
                        for topic in sorted(self._unregistered):
                            self._register(topic)
                    self._writer.close()
                except OSError as exc:
                    self._write_failed(exc)
            return dict(self._writer.counts)

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        self.close()
        return super().destroy_node()

    # -- internals

    def _qos_for(self, topic: str) -> ReliabilityPolicy:
        """Reliable unless every publisher of ``topic`` offers only best effort."""
        infos = self.get_publishers_info_by_topic(topic)
        best_effort = bool(infos) and all(
            i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)
        return ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE

    def _subscribe(self, topic: str, msgtype: str,
                   reliability: ReliabilityPolicy | None = None) -> None:
        """Create the raw subscription of ``topic``."""
        try:
            cls = message_class(msgtype)
        except ValueError as exc:
            self._failed.add(topic)
            self.get_logger().error(f'not recording {topic}: {exc}')
            return
        reliability = reliability or self._qos_for(topic)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=QOS_DEPTH,
                         reliability=reliability, durability=DurabilityPolicy.VOLATILE)
        callback = (self._on_clock if topic == '/clock'
                    else functools.partial(self._on_message, topic))
        sub = self.create_subscription(cls, topic, callback, qos, raw=True)
        with self._lock:
            self._subs[topic] = (sub, msgtype, reliability)
            self._unregistered.add(topic)

    def _adapt_qos(self, topic: str) -> None:
        """Re-subscribe best effort if a reliable reader sees only best-effort publishers.

        The publishers' QoS is asked only when their number has changed since the last tick:
        ``count_publishers`` costs about a seventh of ``get_publishers_info_by_topic`` (which
        builds a QoS object per publisher), and this runs for every topic at every tick.
        """
        sub, msgtype, reliability = self._subs[topic]
        if reliability != ReliabilityPolicy.RELIABLE:
            return
        count = self.count_publishers(topic)
        if count == self._publisher_counts.get(topic):
            return
        self._publisher_counts[topic] = count
        if self._qos_for(topic) == ReliabilityPolicy.BEST_EFFORT:
            self.destroy_subscription(sub)
            self._subscribe(topic, msgtype, ReliabilityPolicy.BEST_EFFORT)
            self.get_logger().info(f'{topic}: publishers offer best effort; recording best effort')

    def _on_message(self, topic: str, data: bytes) -> None:
        """Write one serialised message with its receive time [ns] on the node clock.

        With sim time and ``/clock`` recorded, the node clock's value is the last ``/clock``
        message received, which :meth:`_on_clock` keeps (read from the raw CDR), so there is
        no ``clock.now()`` per message; otherwise (wall time, or before the first ``/clock``)
        the node clock is asked.
        """
        stamp = self._sim_now
        if stamp is None:
            if self.get_clock().ros_time_is_active:
                self._hold(topic, data)        # nothing before the first /clock
                return
            stamp = self.get_clock().now().nanoseconds
        with self._lock:
            if self._closed or self.error:
                return
            try:
                self._write(topic, stamp, data)
            except OSError as exc:
                self._write_failed(exc)
                return
            if topic not in self._flush_after:
                return
        if time.monotonic() - self._last_discovery >= self._discovery_period:
            self._discover_now()

    def _write(self, topic: str, stamp: int, data: bytes) -> None:
        """Write one message (the lock held), what is derived from it, and flush when due.

        A message byte for byte the previous one on its topic (stamp included) is the lockstep
        plant's resend of a period, and the answers to it: it is counted in ``repeats`` and
        not written again, so a bag holds each period once however often it was resent.
        """
        if data == self._previous.get(topic):
            self.repeats[topic] = self.repeats.get(topic, 0) + 1
            return
        self._previous[topic] = bytes(data)
        write = self._writes.get(topic)
        if write is None:                      # the topic's first message
            if topic in self._failed:
                return
            if topic in self._unregistered and not self._register(topic):
                return                         # (heard before register_topics ran)
            write = self._writes[topic] = self._writer.message_writer(topic)
        write(stamp, data)
        if self._derive is not None and (topic == GROUND_TRUTH or topic == ATTITUDE):
            self._write_derived(topic, stamp, data)
        if self._flush_after:
            self._writer.maybe_flush(EARLY_FLUSH if topic in self._flush_after else 1.0)

    def _write_derived(self, topic: str, stamp: int, data: bytes) -> None:
        """Odometry (and ``/tf``) from a ground-truth or attitude message, decimated."""
        frames, truth_rate, estimate_rate = self._derive
        t_ns = time_ns_at(data, 4)             # the header stamp
        if t_ns is None:
            return
        if topic == GROUND_TRUTH:
            if not truth_rate(t_ns):
                return
            p, v, q, w, tilt = self._truth_reader.read(data)
            self._writer.write(odometry.ODOMETRY_TRUTH, stamp,
                               frames.truth_odometry(t_ns, p, v, q, w))
            if self._derive_tf:
                self._writer.write(odometry.TF_TOPIC, stamp, frames.tf(t_ns, p, q, tilt))
        elif estimate_rate(t_ns):
            estimate = self._attitude_reader.read(data)
            if estimate is not None:           # (an invalid estimate has no pose)
                self._writer.write(odometry.ODOMETRY_ESTIMATE, stamp,
                                   frames.estimate_odometry(t_ns, **estimate))

    def _hold(self, topic: str, data: bytes) -> None:
        """Keep a message received before the first /clock (at most HOLD_MAX)."""
        with self._lock:
            if len(self._held) < HOLD_MAX:
                self._held.append((topic, bytes(data)))
            else:
                self.dropped_before_clock += 1

    def _write_failed(self, exc: Exception) -> None:
        """A write failed (a full disk): log once, stop writing; the bag stays readable."""
        if self.error is None:
            self.error = f'cannot write the bag {self.output}: {exc.strerror or exc}'
            self.get_logger().error(self.error + '; recording stopped, the bag keeps what '
                                    'was written before (readable; `trt plot` indexes it)')

    def _on_clock(self, data: bytes) -> None:
        """Record a ``/clock`` message, then take its time as the sim-time receive clock.

        The message itself is stamped with the clock as it was when it arrived (before this
        tick), as the node clock's own ``/clock`` subscription would see it; the first one,
        and the messages held before it, with its own time.
        """
        t_ns = clock_to_ns(data) if self.get_clock().ros_time_is_active else None
        if self._sim_now is None and t_ns is not None:
            self._sim_now = t_ns
            held, self._held = self._held, []
            for topic, raw in held:
                self._on_message(topic, raw)
        if '/clock' in self._subs:
            self._on_message('/clock', data)
        self._sim_now = t_ns

    def _discover_now(self) -> None:
        self._last_discovery = time.monotonic()
        self.discover()

    def _tick(self) -> None:
        """Periodic (wall time): discovery, resuming the plant."""
        if self._closed:
            return
        if (not self._flush_after
                or time.monotonic() - self._last_discovery >= 2 * self._discovery_period):
            self._discover_now()
        if self._resume is not None:
            self._resume_plant()

    def _flush_check(self) -> None:
        """Periodic (wall time, FLUSH_CHECK_S): flush once the interval has passed."""
        with self._lock:
            if self._closed or self.error:
                return
            try:
                self._writer.maybe_flush()
            except OSError as exc:
                self._write_failed(exc)

    def _endpoints(self) -> list[tuple[str, int]]:
        """``(topic, matched publishers)`` of each subscription (for the start gate)."""
        return [(t, sub.get_publisher_count()) for t, (sub, _type, _rel) in
                list(self._subs.items())]

    def _resume_plant(self) -> None:
        """Send the plant RESUME once the gate is open and its service is there (once)."""
        client, gate = self._resume
        reasons = gate.blockers()
        if not reasons and not client.service_is_ready():
            reasons = [f'no {client.srv_name} service yet']
        if reasons:
            self.get_logger().info('not resuming the plant yet: ' + '; '.join(reasons),
                                   throttle_duration_sec=START_LOG_S)
            return
        client.call_async(Step.Request(action=Step.Request.ACTION_RESUME))
        self.get_logger().info(f'every subscription matched: sent {client.srv_name} RESUME')
        self._resume = None


def main(argv: list[str] | None = None) -> int:
    """``recorder [-o BAG_DIR] [TOPIC[=TYPE] ...] [--ros-args ...]``: record until SIGINT/SIGTERM.

    Prints the per-topic message counts when it stops.
    """
    argv = list(sys.argv if argv is None else argv)
    rclpy.init(args=argv)
    from rclpy.utilities import remove_ros_args
    parser = argparse.ArgumentParser(prog='recorder', description=__doc__.splitlines()[0])
    parser.add_argument('-o', '--output', help='bag directory to create (parameter output)')
    parser.add_argument('topics', nargs='*', help='topics to record, NAME or NAME=pkg/msg/Type')
    args = parser.parse_args(remove_ros_args(args=argv)[1:])
    node = None
    try:
        node = RecorderNode(output=args.output, topics=args.topics or None)
        warm_logging()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as exc:
        print(f'recorder: error: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    finally:
        if node is not None:
            try:
                counts = node.close()          # (SIGINT and SIGTERM wait until it is done)
            except KeyboardInterrupt:
                counts = node.counts
            node.destroy_node()
            print(' '.join(f'{t}={n}' for t, n in sorted(counts.items())), flush=True)
    rclpy.try_shutdown()
    return 1 if node is not None and node.error else 0


if __name__ == '__main__':
    sys.exit(main())
