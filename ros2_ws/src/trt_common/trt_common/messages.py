"""Message helpers every node uses: frames, stamps, headers, CDR readers and writers.

What the packages' ``conversions.py`` modules build on: the frame names (REP 103), integer
nanosecond stamps, header/vector/quaternion builders, :class:`Reader` (named slots of a message
object or its CDR bytes), :class:`FieldReader` (a node's per-period read, filled by numba), the
``/clock`` decoder, and the RcInput channel convention. Message objects are only introspected
(``trt_common.cdr``); no package of the vehicle is imported here.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion, Vector3
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from trt_common import cdr, cdr_jit

if TYPE_CHECKING:
    from collections.abc import Iterable

    from trt_common.cdr import Codec, Writer

WORLD_FRAME = 'world'
BODY_FRAME = 'base_link'
NS_PER_S = 1_000_000_000
RAW = (bytes, bytearray, memoryview)
_CODECS = {}


def codec(msg_class: type) -> Codec:
    """The (cached) :class:`trt_common.cdr.Codec` of a message class."""
    c = _CODECS.get(msg_class)
    if c is None:
        c = _CODECS[msg_class] = cdr.Codec(msg_class)
    return c


def writer(template: Any, fields: tuple = ()) -> Writer:
    """A :class:`trt_common.cdr.Writer` for ``template``'s type (fields set per ``write`` call)."""
    return cdr.Writer(codec(type(template)), template, fields)


class Reader:
    """Named slot positions of one message type, for reading objects or CDR bytes alike.

    ``Reader(Imu, 'angular_velocity', ...)``: ``reader.slots(msg)`` is the flat slot list of a
    message object or of its CDR bytes; ``reader['angular_velocity']`` the slice of a field.
    """

    def __init__(self, msg_class: type, *fields: str) -> None:
        self.codec = codec(msg_class)
        if self.codec.has_field('header.stamp'):
            fields = ('header.stamp', *fields)
        self._slices = {f: self.codec.slot(f) for f in fields}

    def __getitem__(self, field: str) -> slice:
        return self._slices[field]

    def slots(self, msg: bytes | Clock) -> list:
        """Flat slot list of ``msg`` (a message object or CDR bytes).

        Bytes in an encapsulation other than plain CDR (another middleware's XCDR2, say) are
        handed to rclpy's deserialiser instead; truncated bytes raise ``ValueError``.
        """
        if isinstance(msg, RAW):
            try:
                return self.codec.unpack(msg)
            except cdr.EncodingError:
                from rclpy.serialization import deserialize_message
                msg = deserialize_message(bytes(msg), self.codec.msg_class)
        return self.codec.flatten(msg)

    def stamp_ns(self, values: list) -> int:
        """``header.stamp`` [ns] from a slot list."""
        i = self._slices['header.stamp'].start
        return values[i] * NS_PER_S + values[i + 1]


def time_msg(t_ns: int) -> Time:
    """``builtin_interfaces/Time`` from an integer time in nanoseconds (>= 0)."""
    t_ns = int(t_ns)
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def stamp_ns(stamp: Time) -> int:
    """Integer nanoseconds from a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


_CLOCK = Reader(Clock, 'clock')


def header(t_ns: int, frame_id: str) -> Header:
    """``std_msgs/Header`` at ``t_ns`` nanoseconds in ``frame_id``."""
    return Header(stamp=time_msg(t_ns), frame_id=frame_id)


def clock_msg(t_ns: int) -> Clock:
    """``rosgraph_msgs/Clock`` for sim time ``t_ns`` [ns]."""
    return Clock(clock=time_msg(t_ns))


def vector3(v: tuple) -> Vector3:
    """``geometry_msgs/Vector3`` from a length-3 array."""
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def point(p: tuple) -> Point:
    """``geometry_msgs/Point`` from a length-3 array."""
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def quaternion(q_wxyz: tuple) -> Quaternion:
    """``geometry_msgs/Quaternion`` from ``[w, x, y, z]``."""
    return Quaternion(w=float(q_wxyz[0]), x=float(q_wxyz[1]), y=float(q_wxyz[2]),
                      z=float(q_wxyz[3]))


class FieldReader:
    """Raw bytes of one message type -> header stamp [ns] and ``sample``, the slots of ``fields``.

    ``sample`` is one reused float64 array (bools as 1.0 / 0.0), filled by numba
    (:class:`cdr_jit.TailReader`) from little-endian plain CDR; other bytes (another encoding)
    and message objects go through :class:`Reader`, which also raises ``ValueError`` for
    truncated bytes. What the nodes read each period with.
    """

    def __init__(self, msg_class: type, *fields: str) -> None:
        self._reader = cdr_jit.TailReader(codec(msg_class), fields)
        self._ref = Reader(msg_class, *fields)
        self._index = [i for f in fields for i in range(self._ref[f].start, self._ref[f].stop)]
        self.sample = np.zeros(len(self._index))

    def read(self, data: bytes) -> int:
        """Stamp [ns] of ``data`` (CDR bytes or a message object); fills ``sample``."""
        t_ns = -1 if not isinstance(data, RAW) else self._reader.read(data, self.sample)
        if t_ns < 0:
            values = self._ref.slots(data)
            self.sample[:] = [values[i] for i in self._index]
            t_ns = self._ref.stamp_ns(values)
        return t_ns


def clock_to_ns(msg: bytes | Clock) -> int:
    """``rosgraph_msgs/Clock`` (object or CDR) -> time [ns].

    Plain CDR bytes (either byte order) are read with one ``struct`` call
    (:func:`trt_common.cdr.time_ns_at`); other bytes (another encapsulation, truncated) and
    objects go through :class:`Reader`.
    """
    if isinstance(msg, bytes):
        t_ns = cdr.time_ns_at(msg, 4)
        if t_ns is not None:
            return t_ns
    sec, nanosec = _CLOCK.slots(msg)
    return sec * NS_PER_S + nanosec


def is_finite_vector(values: Iterable[float]) -> bool:
    """True if every entry is a finite float (no NaN, no Inf)."""
    return all(math.isfinite(float(v)) for v in values)


STICK_CHANNELS = (0, 1, 3, 4, 5)  # RC channels centred at 0: [-1, 1]; the others are [0, 1]


def rc_pulses_from_normalized(normalized: list[float]) -> list[int]:
    """Pulse widths [us] for normalized channels (sticks [-1, 1], others [0, 1] -> 1000..2000)."""
    out = []
    for i, v in enumerate(normalized):
        frac = (v + 1.0) / 2.0 if i in STICK_CHANNELS else v
        # clipped to [0, 1] as min(max(frac, 0), 1) (NaN passes), without the builtins' cost
        frac = 0.0 if frac < 0.0 else (1.0 if frac > 1.0 else frac)
        out.append(int(round(1000 + 1000 * frac)))
    return out
