"""ROS 2 messages as CDR bytes <-> flat value lists, with one ``struct`` call per message.

Why: in rclpy a message crosses the Python/C boundary field by field. Publishing a
``sensor_msgs/Imu`` object cost about 44 us here and taking one into a callback about 54 us
(the C layer builds the Imu, its Header, Time, Quaternion, three Vector3 and three numpy
arrays, each through its Python constructor). Published as bytes and received with
``raw=True``, the same message costs about 13 us and 4 us, plus a few microseconds for the
``struct`` pack or unpack here. The graph's nodes use this for their per-period topics (see
each package's ``conversions.py``); what goes on the wire is the same CDR either way, so
other ROS 2 tools (``ros2 topic echo``, the recorder, rosbags) see no difference.

The encoding is the one rmw_fastrtps writes (XCDR1 "plain CDR"): a 4-byte encapsulation
header (``00 01 00 00`` little endian, ``00 00 00 00`` big endian), then the fields in order,
each primitive aligned to its own size (at most 8) counted from the end of the header;
strings as a uint32 length including the NUL, the bytes and the NUL; sequences as a uint32
count and the elements (aligned only when there is at least one, as Fast CDR does); fixed
arrays and nested messages inline. Padding bytes are written as zeros (rclpy leaves them
undefined; readers ignore them).

A :class:`Codec` flattens a message type into *slots*, in field order: one slot per primitive
and per element of a fixed array, one slot (a ``str``) per string, one slot (a sequence) per
sequence. ``codec.slot('angular_velocity')`` gives the ``slice`` of a field's slots.
Supported: primitives (no ``char``/``wchar``), strings, fixed arrays and sequences of
primitives, nested messages; anything else raises ``TypeError`` at construction.

Pure Python (stdlib ``struct``/``importlib``): the message classes are only introspected.
"""

import importlib
import re
import struct

ENCAPSULATION_LE = b'\x00\x01\x00\x00'
ENCAPSULATION_BE = b'\x00\x00\x00\x00'

_PRIMITIVES = {  # ROS 2 IDL type -> (struct code, size [B])
    'boolean': ('?', 1), 'octet': ('B', 1), 'byte': ('B', 1), 'uint8': ('B', 1),
    'int8': ('b', 1), 'uint16': ('H', 2), 'int16': ('h', 2), 'uint32': ('I', 4),
    'int32': ('i', 4), 'uint64': ('Q', 8), 'int64': ('q', 8), 'float': ('f', 4),
    'double': ('d', 8),
}
_ARRAY = re.compile(r'^(.+)\[(\d+)\]$')
_SEQUENCE = re.compile(r'^sequence<([^,>]+)(?:,\s*\d+)?>$')
_STRING = re.compile(r'^string(<=\d+)?$')

# slot kinds
_SCALAR, _STR, _SEQ = 0, 1, 2
MAX_LAYOUTS = 256   # cached layouts per type (one per string/sequence length combination)


_TIME = (struct.Struct('>iI'), struct.Struct('<iI'))     # builtin_interfaces/Time, BE / LE


def time_ns_at(data, offset):
    """``builtin_interfaces/Time`` [ns] at byte ``offset`` of plain CDR ``data``, or None.

    Either byte order, in one ``struct`` call (``/clock`` is read this way by four nodes per
    period in a composed graph); None for another encapsulation or too few bytes, which the
    caller decodes another way.
    """
    if len(data) >= offset + 8 and data[0] == 0 and data[1] < 2:
        sec, nanosec = _TIME[data[1]].unpack_from(data, offset)
        return sec * 1_000_000_000 + nanosec
    return None


class EncodingError(ValueError):
    """The bytes are not plain CDR (another encapsulation, e.g. XCDR2 from another RMW)."""


def _message_class(type_name):
    """``pkg/Name`` -> the Python message class ``pkg.msg.Name``."""
    pkg, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


class Codec:
    """CDR encoder/decoder of one message type over flat slot lists (module docstring)."""

    def __init__(self, msg_class):
        self.msg_class = msg_class
        self.type_name = getattr(msg_class, '__name__', str(msg_class))
        self._items = []        # (kind, code, size, count) in field order; count: array size
        self._paths = {}        # dotted field path -> slice of slots
        self._multi = set()     # paths spanning several slots (fixed arrays, nested messages)
        self._fields = []       # (attribute path tuple, kind, first slot, count) for flatten/build
        self._walk(msg_class, (), 0)
        self.n_slots = sum(c if k == _SCALAR else 1 for k, _c0, _s, c in self._items)
        self._var_slots = []    # slot index of each string/sequence
        self.slot_codes = []    # per slot: struct code, 's' (string) or 'seq:<code>'
        for kind, code, _size, count in self._items:
            if kind == _SCALAR:
                self.slot_codes.extend([code] * count)
            else:
                self._var_slots.append(len(self.slot_codes))
                self.slot_codes.append('s' if kind == _STR else f'seq:{code}')
        self._var_set = frozenset(self._var_slots)
        self._structs = {}      # (endian, shape) -> (struct.Struct, rebuild plan)
        self._next_len = {}     # (endian, prefix shape) -> offset of the next length field
        if not self._var_slots:
            self._compile('<', ())

    # ------------------------------------------------------------------ structure

    def _walk(self, cls, prefix, slot):
        for name, ftype in cls.get_fields_and_field_types().items():
            path = prefix + (name,)
            dotted = '.'.join(path)
            start = slot
            array = _ARRAY.match(ftype)
            sequence = _SEQUENCE.match(ftype)
            if ftype in _PRIMITIVES:
                self._items.append((_SCALAR, *_PRIMITIVES[ftype], 1))
                self._fields.append((path, 'scalar', slot, 1))
                slot += 1
            elif _STRING.match(ftype):
                self._items.append((_STR, 's', 1, 1))
                self._fields.append((path, 'string', slot, 1))
                slot += 1
            elif array and array.group(1) in _PRIMITIVES:
                n = int(array.group(2))
                self._items.append((_SCALAR, *_PRIMITIVES[array.group(1)], n))
                self._fields.append((path, 'array', slot, n))
                self._multi.add(dotted)
                slot += n
            elif sequence and sequence.group(1).strip() in _PRIMITIVES:
                code, size = _PRIMITIVES[sequence.group(1).strip()]
                self._items.append((_SEQ, code, size, 1))
                self._fields.append((path, 'sequence', slot, 1))
                slot += 1
            elif '/' in ftype and not array and not sequence and '<' not in ftype:
                slot = self._walk(_message_class(ftype), path, slot)
                self._multi.add(dotted)
            else:
                raise TypeError(f'{self.type_name}.{dotted}: {ftype} is not supported by '
                                'trt_common.cdr (primitives, strings, nested messages, arrays '
                                'and sequences of primitives)')
            self._paths[dotted] = slice(start, slot)
        return slot

    def has_field(self, path):
        """True if the type has the field ``path`` (dotted, e.g. ``'header.stamp'``)."""
        return path in self._paths

    def slot(self, path):
        """The ``slice`` of slots of field ``path`` (dotted, e.g. ``'header.stamp'``)."""
        try:
            return self._paths[path]
        except KeyError:
            raise KeyError(f'{self.type_name} has no field {path!r}') from None

    def spans(self, path):
        """True if field ``path`` is a fixed array or a nested message (several slots)."""
        self.slot(path)
        return path in self._multi

    # ------------------------------------------------------------------ layouts

    def _compile(self, endian, shape):
        """Struct and rebuild plan for one shape (the lengths of the variable slots)."""
        fmt = [endian]
        plan = []               # (kind, raw index, count) per variable slot, in order
        offset = 0
        raw = 0                 # index in the struct's value tuple
        lengths = iter(shape)

        def align(size):
            nonlocal offset
            pad = -offset % size
            if pad:
                fmt.append(f'{pad}x')
                offset += pad

        for kind, code, size, count in self._items:
            if kind == _SCALAR:
                align(size)
                fmt.append(f'{count}{code}')
                offset += size * count
                raw += count
                continue
            n = next(lengths)
            align(4)
            fmt.append('I')
            offset += 4
            raw += 1
            if kind == _STR:
                fmt.append(f'{n}s')       # n counts the NUL
                offset += n
                plan.append((_STR, raw, 1))
                raw += 1
            else:
                if n:
                    align(size)
                    fmt.append(f'{n}{code}')
                    offset += size * n
                plan.append((_SEQ, raw, n))
                raw += n
        entry = (struct.Struct(''.join(fmt)), tuple(plan))
        if len(self._structs) >= MAX_LAYOUTS:     # a peer sending ever new lengths: no leak
            self._structs = {k: v for k, v in self._structs.items() if k[1] == ()}
            self._next_len.clear()
        self._structs[(endian, shape)] = entry
        return entry

    def _length_offset(self, endian, prefix):
        """Offset (after the header) of the length field of variable slot ``len(prefix)``."""
        key = (endian, prefix)
        off = self._next_len.get(key)
        if off is None:
            offset = 0
            seen = 0
            for kind, _code, size, count in self._items:
                if kind == _SCALAR:
                    offset += -offset % size + size * count
                    continue
                offset += -offset % 4
                if seen == len(prefix):
                    off = offset
                    break
                n = prefix[seen]
                seen += 1
                offset += 4
                if kind == _STR:
                    offset += n
                elif n:
                    offset += -offset % size + size * n
            self._next_len[key] = off
        return off

    def byte_offsets(self, values):
        """Byte offset of each slot in the CDR bytes of ``values`` (header included).

        ``values`` is a flat slot list (it fixes the string and sequence lengths). A scalar slot
        gives its value's offset, a string slot its length field's, a sequence slot its first
        element's (where it would be if empty). What :mod:`trt_common.cdr_jit` writes and reads at.
        """
        offsets = []
        offset = 0
        var = iter(values[i] for i in self._var_slots)
        for kind, _code, size, count in self._items:
            if kind == _SCALAR:
                offset += -offset % size
                offsets.extend(4 + offset + size * j for j in range(count))
                offset += size * count
                continue
            v = next(var)
            offset += -offset % 4
            if kind == _STR:
                offsets.append(4 + offset)
                offset += 4 + len(v.encode() if isinstance(v, str) else v) + 1
            else:
                offset += 4
                if len(v):
                    offset += -offset % size
                offsets.append(4 + offset)
                offset += size * len(v)
        return offsets

    # ------------------------------------------------------------------ encode / decode

    def pack(self, values):
        """CDR bytes (little endian, with the encapsulation header) of the flat ``values``."""
        if not self._var_slots:
            return ENCAPSULATION_LE + self._structs[('<', ())][0].pack(*values)
        st, args, _positions = self.pack_args(values)
        return ENCAPSULATION_LE + st.pack(*args)

    def pack_args(self, values):
        """What :meth:`pack` packs: ``(struct, args, positions)`` for the flat ``values``.

        ``st.pack(*args)`` is the CDR after the encapsulation header; ``positions[i]`` is the
        index in ``args`` of slot ``i``'s value (a string's bytes, a sequence's first element,
        or for an empty sequence where that element would be; a string's or sequence's length
        sits just before it). A string slot takes ``str`` or any bytes-like value (kept as
        ``bytes``), a sequence slot any sequence. :class:`Writer` refills ``args`` in place.
        """
        args, shape, positions = [], [], []
        var = self._var_set
        codes = self.slot_codes
        for i, v in enumerate(values):
            if i not in var:
                positions.append(len(args))
                args.append(v)
                continue
            if codes[i] == 's':
                v = v.encode() if isinstance(v, str) else bytes(v)
                shape.append(len(v) + 1)
                args.append(len(v) + 1)
                positions.append(len(args))
                args.append(v)
            else:
                shape.append(len(v))
                args.append(len(v))
                positions.append(len(args))
                args.extend(v)
        shape = tuple(shape)
        entry = self._structs.get(('<', shape)) or self._compile('<', shape)
        return entry[0], args, positions

    def unpack(self, data):
        """Flat slot list of CDR ``data`` (as a raw subscription delivers it).

        Strings come back as ``str``, sequences as tuples. :class:`EncodingError` for an
        encapsulation other than plain CDR, ``ValueError`` for bytes too short for the type.
        """
        if len(data) < 4 or data[0] != 0 or data[1] > 1:
            raise EncodingError(f'{self.type_name}: not plain CDR (encapsulation '
                                f'{bytes(data[:4]).hex()})')
        endian = '<' if data[1] else '>'
        shape = ()
        if self._var_slots:
            length = struct.Struct(endian + 'I')
            for _ in self._var_slots:
                off = self._length_offset(endian, shape)
                shape += (length.unpack_from(data, 4 + off)[0],)
        entry = self._structs.get((endian, shape)) or self._compile(endian, shape)
        st, plan = entry
        try:
            raw = st.unpack_from(data, 4)
        except struct.error as exc:
            raise ValueError(f'{self.type_name}: {exc}') from None
        if not plan:
            return list(raw)
        out = []
        last = 0
        for kind, i, n in plan:
            out.extend(raw[last:i - 1])          # scalars before the length field
            if kind == _STR:
                out.append(raw[i][:-1].decode())
                last = i + 1
            else:
                out.append(raw[i:i + n])
                last = i + n
        out.extend(raw[last:])
        return out

    # ------------------------------------------------------------------ message objects

    def flatten(self, msg):
        """Flat slot list of a message object (the reference for :meth:`pack`)."""
        out = []
        for path, kind, _slot, _count in self._fields:
            v = msg
            for name in path:
                v = getattr(v, name)
            if kind == 'array':
                out.extend(v.tolist() if hasattr(v, 'tolist') else list(v))
            elif kind == 'sequence':
                out.append(tuple(v.tolist() if hasattr(v, 'tolist') else v))
            else:
                out.append(v)
        return out

    def build(self, values):
        """A message object from a flat slot list (the inverse of :meth:`flatten`)."""
        msg = self.msg_class()
        for path, kind, slot, count in self._fields:
            target = msg
            for name in path[:-1]:
                target = getattr(target, name)
            if kind == 'array':
                v = list(values[slot:slot + count])
            elif kind == 'sequence':
                v = list(values[slot])
            else:
                v = values[slot]
            setattr(target, path[-1], v)
        return msg


# what a Writer field is: one slot, a fixed array or nested message, a sequence, a string
_ONE, _FIXED, _SEQUENCE_FIELD, _STRING_FIELD = 0, 1, 2, 3


class Writer:
    """CDR bytes of one message type, refilled per call: what a publisher of it sends.

    ``template``: a message object; its fields are the constant part (frame id, covariances).
    ``fields``: the dotted paths :meth:`write` sets, in its argument order. ``header.stamp``
    (when the type has a header) is set from ``t_ns`` [ns].

    A write refills the ``struct`` arguments of the last message in place
    (:meth:`Codec.pack_args`) and packs them: one ``struct`` call, no flat list rebuilt. A
    string or sequence field given a new length changes the layout: that write rebuilds the
    flat values from the last message's arguments, sets the new ones and lays them out anew
    (the slower path), and later writes of the new lengths are fast again.
    """

    def __init__(self, codec, template, fields=()):
        self.codec = codec
        self._stamp = (codec.slot('header.stamp').start
                       if codec.has_field('header.stamp') else None)
        self._slots = [(codec.slot(f), codec.spans(f)) for f in fields]
        var = codec._var_set
        for f, (sl, spans) in zip(fields, self._slots):
            if spans and var.intersection(range(sl.start, sl.stop)):
                raise TypeError(f'{codec.type_name}.{f}: a nested field with a string or '
                                'sequence in it cannot be written (write its fields)')
        self._layout(codec.flatten(template))

    def _layout(self, values):
        """Set the struct, its arguments and the fields' places from the flat ``values``.

        Packs first: values the struct refuses raise here and leave the writer as it was.
        """
        st, args, pos = self.codec.pack_args(values)
        last = ENCAPSULATION_LE + st.pack(*args)
        codes = self.codec.slot_codes
        plan = []
        for sl, spans in self._slots:
            i = sl.start
            if spans:
                plan.append((_FIXED, pos[i], sl.stop - sl.start))
            elif i in self.codec._var_set:
                kind = _STRING_FIELD if codes[i] == 's' else _SEQUENCE_FIELD
                plan.append((kind, pos[i], args[pos[i] - 1] - (kind == _STRING_FIELD)))
            else:
                plan.append((_ONE, pos[i], 1))
        self._struct, self._args, self._plan, self._positions = st, args, plan, pos
        self._stamp_pos = None if self._stamp is None else pos[self._stamp]
        self._last = last

    def _values(self):
        """The flat slot list of the last message, from its struct arguments.

        Strings come back as the bytes written (not decoded: any bytes round-trip), sequences
        as lists.
        """
        args, var, codes = self._args, self.codec._var_set, self.codec.slot_codes
        out = []
        for i, p in enumerate(self._positions):
            if i in var and codes[i] != 's':
                out.append(args[p:p + args[p - 1]])
            else:
                out.append(args[p])
        return out

    def write(self, t_ns, *values):
        """Bytes of the template with the stamp ``t_ns`` [ns] and ``values`` for the fields.

        A fixed array or nested field takes any sequence of its length (``ValueError``
        otherwise); a numpy array goes through its ``tolist()`` (three times cheaper to pack
        than its numpy scalars). Fields not given keep the last write's values. A write that
        raises changes nothing.
        """
        args = self._args.copy()              # (kept only if the pack succeeds)
        if self._stamp_pos is not None:
            p = self._stamp_pos
            args[p], args[p + 1] = divmod(int(t_ns), 1_000_000_000)
        for (kind, p, n), x in zip(self._plan, values):
            if kind == _ONE:
                args[p] = x
                continue
            if kind == _STRING_FIELD:
                x = x.encode() if isinstance(x, str) else bytes(x)
                if len(x) != n:
                    return self._relayout(t_ns, values)
                args[p] = x
                continue
            tolist = getattr(x, 'tolist', None)
            if tolist is not None:
                x = tolist()
            if len(x) != n:
                if kind == _FIXED:
                    raise ValueError(f'{self.codec.type_name}: a field of {n} values was '
                                     f'given {len(x)}')
                return self._relayout(t_ns, values)
            args[p:p + n] = x
        data = ENCAPSULATION_LE + self._struct.pack(*args)
        self._args = args
        self._last = data
        return data

    def _relayout(self, t_ns, values):
        """A write that changes a string's or sequence's length (see the class docstring)."""
        v = self._values()
        if self._stamp is not None:
            v[self._stamp], v[self._stamp + 1] = divmod(int(t_ns), 1_000_000_000)
        for (sl, spans), x in zip(self._slots, values):
            tolist = getattr(x, 'tolist', None)
            x = x if tolist is None else tolist()
            if spans:
                if len(x) != sl.stop - sl.start:
                    raise ValueError(f'{self.codec.type_name}: a field of '
                                     f'{sl.stop - sl.start} values was given {len(x)}')
                v[sl] = x
            else:
                v[sl.start] = x
        self._layout(v)
        return self._last
