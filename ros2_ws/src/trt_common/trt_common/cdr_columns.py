"""Many CDR messages of one type as numpy columns at once (the fast path of a bag reader).

rosbags decodes one message at a time in Python: with the flattening into columns that cost
about 50 us per message, so reading back the 750,000 messages ``trt plot`` uses from a
10-minute flight took about as long as the flight itself (37 s). Messages of one type whose
variable-length parts (strings, sequences) have the same lengths share one byte layout: each
numeric field sits at the same offset in every message. So :func:`decode` lays out the first
message with :mod:`trt_common.cdr`'s engine (:func:`~trt_common.cdr.fielddefs_items` of the
type's definition in a rosbags typestore, :func:`~trt_common.cdr.place`), checks that every
message has that layout (same size, same encapsulation header, same length words), and reads
each field of all the messages as one numpy slice of the stacked bytes.

The columns are those :func:`flatten` makes of rosbags' decoded messages (the one-by-one
path): every numeric leaf by its dotted path (``position.x``), fixed arrays and sequences of
numbers as ``(N, n)`` arrays (``thrust``); strings and anything inside arrays or sequences of
strings or messages skipped. Scalars come out as Python's numbers stack in numpy
(:func:`stack`): integers int64 (uint64 kept as uint64), floats float64, bools bool. What
cannot be decoded this way (another layout per message, types the definitions lack, a bad
buffer) raises :class:`Unsupported`: decode those messages one by one instead.
"""

from __future__ import annotations

import dataclasses
import struct
from typing import Any

import numpy as np

from trt_common import cdr

_HEADERS = {b'\x00\x00': '>', b'\x00\x01': '<'}     # CDR big / little endian


class Unsupported(ValueError):
    """These messages cannot be decoded as columns (decode them one by one)."""


def skipped(name: str) -> bool:
    """True for names that are not message fields (rosbags' type name and constants)."""
    return name.startswith('__') or name.isupper()


def layout(fielddefs: dict, msgtype: str, raw: bytes) -> tuple:
    """Byte layout of one serialised message ``raw`` of ``msgtype``.

    Returns ``(order, leaves, words)``: the byte order (``'<'`` or ``'>'``), the numeric
    leaves as ``(key, offset, dtype, count)`` (``count`` None for a scalar) and the offsets of
    the ``uint32`` length words of its strings and sequences. Offsets are from the start of
    the data (after the encapsulation header). ``Unsupported`` for a type or buffer it cannot
    lay out.
    """
    order = _HEADERS.get(bytes(raw[:2]))
    if order is None or len(raw) < 4:
        raise Unsupported('not plain CDR')
    try:
        items = cdr.fielddefs_items(fielddefs, msgtype)
    except TypeError as exc:
        raise Unsupported(str(exc)) from None
    data = memoryview(raw)[4:]
    u32 = struct.Struct(order + 'I').unpack_from

    def length(pos: int) -> int:
        if pos + 4 > len(data):
            raise ValueError('buffer too short')
        return u32(data, pos)[0]

    try:
        spots, words, _end = cdr.place(items, length, limit=len(data))
    except ValueError:
        raise Unsupported('buffer too short') from None
    leaves = [('.'.join(it.path), off, np.dtype(it.code),
               n if it.array or it.kind == cdr.SEQUENCE else None)
              for it, (_word, off, n) in zip(items, spots)
              if it.kind in (cdr.PRIMITIVE, cdr.SEQUENCE) and not any(map(skipped, it.path))]
    return order, leaves, words


def decode(fielddefs: dict, msgtype: str, raws: list) -> dict[str, np.ndarray]:
    """Columns ``{key: array}`` (first axis ``len(raws)``) of the serialised messages ``raws``.

    ``Unsupported`` unless every message has the first one's layout (see the module docstring).
    """
    if not raws:
        raise Unsupported('no messages')
    first = raws[0]
    size = len(first)
    if any(len(r) != size for r in raws):
        raise Unsupported('messages differ in size')
    order, leaves, words = layout(fielddefs, msgtype, first)
    rows = np.frombuffer(b''.join(raws), np.uint8).reshape(len(raws), size)
    same = [slice(0, 4)] + [slice(4 + w, 8 + w) for w in words]
    for s in same:
        if not (rows[:, s] == rows[0, s]).all():
            raise Unsupported('messages differ in layout')
    body = rows[:, 4:]
    cols = {}
    for key, off, dtype, count in leaves:
        width = dtype.itemsize * (1 if count is None else count)
        a = np.ascontiguousarray(body[:, off:off + width]).view(dtype.newbyteorder(order))
        a = a.astype(dtype, copy=False)                    # native byte order
        if count is None:
            a = a[:, 0]
            if dtype.kind == 'f':
                a = a.astype(np.float64)
            elif dtype.kind in 'iu' and not (dtype == np.uint64 and a.size
                                             and a.max() > np.iinfo(np.int64).max):
                a = a.astype(np.int64)
        cols[key] = a
    return cols


def flatten(msg: Any, prefix: str, out: dict) -> None:
    """Append the numeric leaves of a message rosbags decoded to ``out`` (path -> values)."""
    for field in dataclasses.fields(msg):
        name = field.name
        if skipped(name):
            continue    # rosbags keeps the type name and constants (ROS 2 fields are lowercase)
        value = getattr(msg, name)
        key = f'{prefix}{name}'
        if dataclasses.is_dataclass(value):
            flatten(value, key + '.', out)
        elif isinstance(value, np.ndarray):
            if value.dtype.kind in 'biuf':
                out.setdefault(key, []).append(value)
        elif isinstance(value, (bool, int, float, np.number, np.bool_)):
            out.setdefault(key, []).append(value)


def stack(values: list) -> np.ndarray:
    """List of scalars or equal-shape arrays -> ndarray; None if the shapes differ.

    Integers stack as int64, or as uint64 when some are beyond int64 (uint64 fields).
    """
    try:
        if isinstance(values[0], np.ndarray):
            return np.stack(values)
        arr = np.asarray(values)
        if arr.dtype.kind in 'fO' and all(type(v) is int for v in values):
            arr = np.asarray(values, dtype=np.uint64)
        return arr
    except (ValueError, OverflowError):
        return None
