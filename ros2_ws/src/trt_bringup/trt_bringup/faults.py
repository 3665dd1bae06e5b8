"""Fault injection on the graph's topics (``trt fly --fault``), as PX4's ``failure`` command.

A fault is ``TOPIC:KIND@T0-T1``: every message published on ``TOPIC`` whose header stamp lies in
``[T0, T1)`` seconds of sim time is changed before anyone receives it:

- ``nan``: every floating-point field (and element of a float array) becomes NaN;
- ``huge``: every floating-point field becomes ``1e308`` (finite, far beyond any range);
- ``future``: the stamp moves 100 s ahead;
- ``past``: the stamp moves 2 s back (not below 0);
- ``silent``: the message is not published at all.

``TOPIC`` is a topic name (``/trt/imu``) or its last part (``imu``); the topics a fault may name
are those of :data:`TOPICS`, the graph's inputs (README "The graph contract"). ``T1`` may be
omitted (``imu:silent@5``: from 5 s to the end).

How: the publisher of ``TOPIC`` in the composed graph gets an outermost ``publish`` wrapper (as
:class:`trt_bringup.fly.PublishCounter` and :mod:`trt_common.intra_process` wrap it), so the
node, the bus, the recorder and every subscriber see the faulty stream as one. The changes are
made on the CDR bytes with the topic's :class:`trt_common.cdr.Codec`. In lockstep a *silent*
input leaves its consumer without an answer: the controller then serves each such period after
its ``input_timeout_s`` of wall time, so such a run is as slow as that and depends on the
machine (the log says so); every other fault keeps a lockstep run deterministic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from trt_common.method_wrap import Wraps

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence
    from typing import Any

    from rclpy.node import Node
    from rclpy.publisher import Publisher

    from trt_common.cdr import Codec

KINDS = ('nan', 'huge', 'future', 'past', 'silent')
TOPICS = {
    '/trt/imu': 'sensor_msgs/msg/Imu',
    '/trt/mag': 'sensor_msgs/msg/MagneticField',
    '/trt/baro': 'sensor_msgs/msg/FluidPressure',
    '/trt/attitude': 'trt_msgs/msg/Attitude',
    '/trt/rc': 'trt_msgs/msg/RcInput',
    '/trt/setpoint': 'trt_msgs/msg/Setpoint',
    '/trt/actuator_command': 'trt_msgs/msg/ActuatorCommand',
}
FUTURE_S = 100.0
PAST_S = 2.0
HUGE = 1e308
NS = 1_000_000_000


@dataclass(frozen=True)
class Fault:
    """One fault: ``kind`` on ``topic`` for messages stamped in ``[t0_s, t1_s)``."""

    topic: str
    kind: str
    t0_s: float
    t1_s: float = math.inf

    def __post_init__(self) -> None:
        """Validate (ValueError naming the part that is wrong)."""
        if self.topic not in TOPICS:
            raise ValueError(f'--fault: unknown topic {self.topic!r}; choose from '
                             f'{", ".join(sorted(TOPICS))}')
        if self.kind not in KINDS:
            raise ValueError(f'--fault: unknown kind {self.kind!r}; choose from '
                             f'{", ".join(KINDS)}')
        if not (math.isfinite(self.t0_s) and self.t0_s >= 0):
            raise ValueError(f'--fault: start must be a finite time >= 0 s, got {self.t0_s}')
        if not self.t1_s > self.t0_s:
            raise ValueError(f'--fault: end ({self.t1_s}) must be after start ({self.t0_s})')

    def active(self, t_ns: int) -> bool:
        """True for a message stamped ``t_ns`` [ns]."""
        return self.t0_s * NS <= t_ns < self.t1_s * NS

    def __str__(self) -> str:
        end = '' if math.isinf(self.t1_s) else f'-{self.t1_s:g}'
        return f'{self.topic}:{self.kind}@{self.t0_s:g}{end}'


def parse_fault(text: str) -> Fault:
    """``'imu:nan@1-1.8'`` -> :class:`Fault` (ValueError with the reason)."""
    head, sep, times = str(text).partition('@')
    topic, sep2, kind = head.partition(':')
    if not (sep and sep2 and topic and kind and times):
        raise ValueError(f'--fault: expected TOPIC:KIND@T0[-T1], got {text!r:.80}')
    topic = topic if topic.startswith('/') else f'/trt/{topic}'
    if times.startswith('-'):
        raise ValueError(f'--fault: start must be a time >= 0 s, got {times!r:.40}')
    start, _dash, end = times.partition('-')
    try:
        t0 = float(start)
        t1 = float(end) if end else math.inf
    except ValueError:
        raise ValueError(f'--fault: times must be numbers of seconds, got {times!r:.40}') from None
    return Fault(topic, kind, t0, t1)


class FaultFilter:
    """The change :class:`Fault` makes to one topic's CDR messages (pure: bytes in, bytes out).

    ``faults``: those of one topic; ``codec``: the topic type's :class:`trt_common.cdr.Codec`.
    :meth:`apply` returns the bytes to publish, or None to publish nothing. ``counts`` says how
    many messages each fault changed.
    """

    def __init__(self, faults: Sequence[Fault], codec: Codec) -> None:
        self.faults = tuple(faults)
        self.codec = codec
        self.counts = {str(f): 0 for f in self.faults}
        self._stamp = codec.slot('header.stamp').start
        self._floats = [i for i, c in enumerate(codec.slot_codes) if c in ('d', 'f')]
        self._float_seqs = [i for i, c in enumerate(codec.slot_codes)
                            if c in ('seq:d', 'seq:f')]

    def apply(self, data: bytes) -> bytes | None:
        """The faulty version of ``data`` (CDR bytes), or None (silent)."""
        values = None
        for fault in self.faults:
            if values is None:
                values = self.codec.unpack(bytes(data))
                t_ns = values[self._stamp] * NS + values[self._stamp + 1]
            if not fault.active(t_ns):
                continue
            self.counts[str(fault)] += 1
            if fault.kind == 'silent':
                return None
            values = list(values)
            if fault.kind in ('nan', 'huge'):
                v = math.nan if fault.kind == 'nan' else HUGE
                for i in self._floats:
                    values[i] = v
                for i in self._float_seqs:
                    values[i] = [v] * len(values[i])
            else:
                shift = FUTURE_S if fault.kind == 'future' else -PAST_S
                t = max(0, t_ns + int(shift * NS))
                values[self._stamp], values[self._stamp + 1] = divmod(t, NS)
            return self.codec.pack(values)
        return data


class FaultInjector:
    """Wraps the composed nodes' publishers of the faulted topics (module docstring).

    ``attach(nodes)`` after the intra-process bus (so the wrapper is outermost); ``close()``
    restores the publishers. ``counts``: fault -> messages changed.
    """

    def __init__(self, faults: tuple) -> None:
        self.faults = tuple(faults)
        self._filters = {}
        self._wrapped = Wraps()          # (trt_common.method_wrap)

    @property
    def counts(self) -> dict:
        """``{str(fault): messages changed}`` over every topic."""
        out = {}
        for f in self._filters.values():
            out.update(f.counts)
        return out

    def attach(self, nodes: Sequence[Node]) -> None:
        """Wrap every publisher of a faulted topic among ``nodes``; ValueError if none has one."""
        from rclpy.serialization import serialize_message

        from trt_common.messages import codec

        topics = {f.topic for f in self.faults}
        found = set()
        for node in nodes:
            for pub in node.publishers:
                if pub.topic_name not in topics:
                    continue
                found.add(pub.topic_name)
                filt = self._filters.get(pub.topic_name)
                if filt is None:
                    filt = self._filters[pub.topic_name] = FaultFilter(
                        [f for f in self.faults if f.topic == pub.topic_name],
                        codec(pub.msg_type))
                self._wrap(pub, filt, serialize_message)
        missing = topics - found
        if missing:
            raise ValueError(f'--fault: no node of this graph publishes {sorted(missing)}')

    def _wrap(self, pub: Publisher, filt: FaultFilter, serialize: Callable) -> None:
        def make(inner: Callable) -> Callable:
            def publish(msg: Any) -> None:
                data = filt.apply(msg if isinstance(msg, (bytes, bytearray))
                                  else serialize(msg))
                if data is not None:
                    return inner(data)
                return None
            return publish

        self._wrapped.wrap(pub, 'publish', make)

    def close(self) -> None:
        """Give the publishers back the ``publish`` they had."""
        self._wrapped.restore()
