"""Decode many CDR messages of one type into numpy columns at once (the fast path of ``bagio``).

rosbags decodes one message at a time in Python: with the flattening into columns that cost
about 50 us per message here, so reading back the 750,000 messages ``trt plot`` uses from a
10-minute flight took about as long as the flight itself (37 s). Messages of one type whose
variable-length parts (strings, sequences) have the same lengths share one byte layout: each
numeric field sits at the same offset in every message. So :func:`decode` works out the
layout of the first message from the type's definition (the rosbags typestore's
``fielddefs``), checks that every message has it (same size, same encapsulation header, same
length words), and reads each field of all the messages as one numpy slice of the stacked
bytes.

The layout is that of ROS 2's CDR (XCDR1, as rosbags reads it): after the 4-byte encapsulation
header, a primitive is aligned to its size (1, 2, 4 or 8 bytes) from the start of the data; a
string is a ``uint32`` length (the NUL included) and its bytes; a sequence a ``uint32`` count
and its elements (aligned only when it has some); a fixed array its elements.

The columns are the ones ``bagio`` made from rosbags' decoded messages: every numeric leaf by
its dotted path (``position.x``), fixed arrays and sequences of numbers as ``(N, n)`` arrays
(``thrust``); strings and anything inside arrays or sequences of strings or messages skipped.
Scalars come out as Python's numbers stack in numpy: integers int64 (uint64 kept as uint64),
floats float64, bools bool. What this module cannot decode (another layout per message, types
it does not know, a bad buffer) raises :class:`Unsupported`, and ``bagio`` decodes those
messages one by one instead.
"""

import struct

import numpy as np

# rosbags.typesys Nodetype values: BASE, NAME (nested message), ARRAY (fixed), SEQUENCE
BASE, NAME, ARRAY, SEQUENCE = 1, 2, 3, 4

_DTYPES = {'bool': '?', 'int8': 'i1', 'uint8': 'u1', 'int16': 'i2', 'uint16': 'u2',
           'int32': 'i4', 'uint32': 'u4', 'int64': 'i8', 'uint64': 'u8',
           'float32': 'f4', 'float64': 'f8'}
_HEADERS = {b'\x00\x00': '>', b'\x00\x01': '<'}     # CDR big / little endian


class Unsupported(ValueError):
    """These messages cannot be decoded as columns (decode them one by one)."""


def skipped(name):
    """True for names that are not message fields (rosbags' type name and constants)."""
    return name.startswith('__') or name.isupper()


def layout(fielddefs, msgtype, raw):
    """Byte layout of one serialised message ``raw`` of ``msgtype``.

    Returns ``(order, leaves, words)``: the byte order (``'<'`` or ``'>'``), the numeric
    leaves as ``(key, offset, dtype, count)`` (``count`` None for a scalar) and the offsets of
    the ``uint32`` length words of its strings and sequences. Offsets are from the start of
    the data (after the encapsulation header). ``Unsupported`` for a type or
    buffer it cannot walk.
    """
    order = _HEADERS.get(bytes(raw[:2]))
    if order is None or len(raw) < 4:
        raise Unsupported('not plain CDR')
    data = memoryview(raw)[4:]
    u32 = struct.Struct(order + 'I').unpack_from
    leaves, words = [], []

    def length(pos):
        pos += -pos % 4
        if pos + 4 > len(data):
            raise Unsupported('buffer too short')
        words.append(pos)
        return u32(data, pos)[0], pos + 4

    def walk(typename, prefix, pos, emit):
        try:
            fields = fielddefs[typename][1]
        except KeyError:
            raise Unsupported(f'unknown type {typename}') from None
        for name, (kind, detail) in fields:
            key, here = prefix + name, emit and not skipped(name)
            if kind == NAME:
                pos = walk(detail, key + '.', pos, here)
            elif kind == BASE:
                pos = base(detail[0], key, pos, here)
            elif kind in (ARRAY, SEQUENCE):
                (sub_kind, sub), n = detail
                if kind == SEQUENCE:
                    n, pos = length(pos)
                if sub_kind == BASE and sub[0] in _DTYPES:
                    dtype = np.dtype(_DTYPES[sub[0]])
                    if n:
                        pos += -pos % dtype.itemsize
                    if here:
                        leaves.append((key, pos, dtype, n))
                    pos += n * dtype.itemsize
                elif sub_kind == BASE and sub[0] == 'string':
                    for _ in range(n):
                        pos = base('string', key, pos, False)
                elif sub_kind == NAME:
                    for _ in range(n):
                        pos = walk(sub, '', pos, False)
                else:
                    raise Unsupported(f'{key}: unsupported element type {sub}')
            else:
                raise Unsupported(f'{key}: unsupported field kind {kind}')
            if pos > len(data):
                raise Unsupported('buffer too short')
        return pos

    def base(typ, key, pos, emit):
        if typ == 'string':
            n, pos = length(pos)
            return pos + n
        if typ not in _DTYPES:
            raise Unsupported(f'{key}: unsupported type {typ}')
        dtype = np.dtype(_DTYPES[typ])
        pos += -pos % dtype.itemsize
        if emit:
            leaves.append((key, pos, dtype, None))
        return pos + dtype.itemsize

    walk(msgtype, '', 0, True)
    return order, leaves, words


def decode(fielddefs, msgtype, raws):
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
