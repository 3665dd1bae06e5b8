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

One layout engine: a type is a list of :class:`Item` (its fields in wire order, nested
messages flattened), from an rclpy class (:func:`class_items`) or from a rosbags typestore's
definitions (:func:`fielddefs_items`, for bags of types this installation need not have), and
:func:`place` lays one message of it out. The :class:`Codec`'s structs, the numba path's
offsets (:meth:`Codec.byte_offsets`, :mod:`trt_common.cdr_jit`) and the bag reader's columns
(:mod:`trt_common.cdr_columns`) all come from it.

Pure Python (stdlib ``struct``/``importlib``): the message classes are only introspected.
"""

from __future__ import annotations

import importlib
import re
import struct
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:
    from collections.abc import Callable

ENCAPSULATION_LE = b'\x00\x01\x00\x00'
ENCAPSULATION_BE = b'\x00\x00\x00\x00'

_PRIMITIVES = {  # type name (ROS 2 IDL as rclpy spells it, .msg as rosbags does) -> struct code
    'boolean': '?', 'bool': '?', 'octet': 'B', 'byte': 'B', 'uint8': 'B', 'int8': 'b',
    'uint16': 'H', 'int16': 'h', 'uint32': 'I', 'int32': 'i', 'uint64': 'Q', 'int64': 'q',
    'float': 'f', 'float32': 'f', 'double': 'd', 'float64': 'd',
}
_ARRAY = re.compile(r'^(.+)\[(\d+)\]$')
_SEQUENCE = re.compile(r'^sequence<([^,>]+)(?:,\s*\d+)?>$')
_STRING = re.compile(r'^string(<=\d+)?$')
MAX_LAYOUTS = 256   # cached layouts per type (one per string/sequence length combination)

_TIME = (struct.Struct('>iI'), struct.Struct('<iI'))     # builtin_interfaces/Time, BE / LE


def time_ns_at(data: bytes, offset: int) -> int | None:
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


# ---------------------------------------------------------------------- the layout engine

#: Item kinds: primitives inline (one value or a fixed array), a string, a sequence of
#: primitives, and a fixed array or sequence of strings or messages.
PRIMITIVE, STRING, SEQUENCE, REPEATED = range(4)


class Item(NamedTuple):
    """One field of a message type as CDR lays it out (nested messages are their fields).

    ``path``: the field names from the message down; ``code``, ``size``: struct code and
    bytes of a primitive (of a sequence's element); ``count``: a PRIMITIVE's values (a fixed
    array's length), a REPEATED's elements (-1: a sequence); ``array``: a PRIMITIVE is a fixed
    array; ``element``: a REPEATED element's items.
    """

    path: tuple
    kind: int
    code: str = ''
    size: int = 1
    count: int = 1
    array: bool = False
    element: tuple = ()


def _primitive(name: str, path: tuple, n: int | None = None, kind: int = PRIMITIVE) -> Item:
    """The item of a primitive (``n``: a fixed array's length) or a sequence of primitives."""
    code = _PRIMITIVES[name]
    return Item(path, kind, code, struct.calcsize(code), 1 if n is None else n, n is not None)


# rosbags.typesys Nodetype values: BASE, NAME (nested message), ARRAY (fixed), SEQUENCE
_NODE_BASE, _NODE_NAME, _NODE_ARRAY, _NODE_SEQUENCE = 1, 2, 3, 4


def fielddefs_items(fielddefs: dict, msgtype: str, prefix: tuple = ()) -> list:
    """The :class:`Item` list of ``msgtype`` in a rosbags typestore's ``fielddefs``.

    Every ROS 2 field kind but ``char``, ``wchar`` and ``wstring``: ``TypeError`` for those and
    for types ``fielddefs`` does not have.
    """
    try:
        fields = fielddefs[msgtype][1]
    except KeyError:
        raise TypeError(f'unknown type {msgtype}') from None
    items = []
    for name, (kind, detail) in fields:
        path = (*prefix, name)
        if kind == _NODE_NAME:
            items += fielddefs_items(fielddefs, detail, path)
        elif kind == _NODE_BASE:
            items.append(_base_item(detail[0], path))
        elif kind in (_NODE_ARRAY, _NODE_SEQUENCE):
            (sub_kind, sub), n = detail
            count = n if kind == _NODE_ARRAY else -1
            if sub_kind == _NODE_BASE and sub[0] in _PRIMITIVES:
                items.append(_primitive(sub[0], path, n) if kind == _NODE_ARRAY
                             else _primitive(sub[0], path, kind=SEQUENCE))
            elif sub_kind == _NODE_BASE:
                items.append(Item(path, REPEATED, count=count,
                                  element=(_base_item(sub[0], path),)))
            elif sub_kind == _NODE_NAME:
                items.append(Item(path, REPEATED, count=count,
                                  element=tuple(fielddefs_items(fielddefs, sub))))
            else:
                raise TypeError(f'{".".join(path)}: unsupported element type {sub}')
        else:
            raise TypeError(f'{".".join(path)}: unsupported field kind {kind}')
    return items


def _base_item(name: str, path: tuple) -> Item:
    if name == 'string':
        return Item(path, STRING)
    if name not in _PRIMITIVES:
        raise TypeError(f'{".".join(path)}: unsupported type {name}')
    return _primitive(name, path)


def _node(ftype: str) -> tuple:
    """An rclpy field type (``'double[3]'``, ``'sequence<string>'``) as a rosbags field node."""
    array, sequence = _ARRAY.match(ftype), _SEQUENCE.match(ftype)
    if array:
        return _NODE_ARRAY, (_node(array.group(1)), int(array.group(2)))
    if sequence:
        return _NODE_SEQUENCE, (_node(sequence.group(1).strip()), 0)
    if '/' in ftype:
        return _NODE_NAME, ftype
    return _NODE_BASE, ('string' if _STRING.match(ftype) else ftype, 0)


class _ClassDefs(dict):
    """rclpy message classes as a rosbags ``fielddefs`` (``pkg/Name`` -> fields), on demand."""

    def __missing__(self, name: str) -> tuple:
        value = self[name] = self.fields_of(_message_class(name))
        return value

    @staticmethod
    def fields_of(msg_class: type) -> tuple:
        return [], [(name, _node(ftype))
                    for name, ftype in msg_class.get_fields_and_field_types().items()]


def class_items(msg_class: type) -> list:
    """The :class:`Item` list of an rclpy message class (read as :func:`fielddefs_items`)."""
    return fielddefs_items(_ClassDefs({'': _ClassDefs.fields_of(msg_class)}), '')


def place(items: list, length: Callable, limit: int | None = None) -> tuple:
    """Where ``items`` lie in one message (byte offsets after the encapsulation header).

    ``length(pos)``: the uint32 length word at offset ``pos`` (a string's bytes with its NUL,
    a sequence's elements), read from the bytes or taken from known lengths. Returns
    ``(spots, words, end)``: per item ``(word, offset, n)``, its length word's offset (None
    without one), where its values start (a sequence's first element: where it would be if
    empty; a string's bytes) and how many there are (a string's bytes); ``words``: the offsets
    of every length word in order, nested ones too; ``end``: the message's size. ``ValueError``
    once the layout runs past ``limit`` (bytes too short).

    CDR (XCDR1): a primitive is aligned to its size from the end of the header; a string is a
    uint32 length and its bytes; a sequence a uint32 count and its elements, aligned only when
    there are some (as Fast CDR does); fixed arrays and nested messages inline.
    """
    words = []

    def lay(items: list[Item], pos: int, spots: list) -> int:
        for it in items:
            word, kind = None, it.kind
            if kind == PRIMITIVE:
                pos += -pos % it.size
                off, n = pos, it.count
                pos += it.size * n
            else:
                n = it.count
                if kind != REPEATED or n < 0:
                    pos += -pos % 4
                    word = pos
                    words.append(pos)
                    n = length(pos)
                    pos += 4
                if kind == SEQUENCE and n:
                    pos += -pos % it.size
                off = pos
                if kind == REPEATED:
                    for _ in range(n):
                        pos = lay(it.element, pos, None)
                else:
                    pos += n * (it.size if kind == SEQUENCE else 1)
            if spots is not None:
                spots.append((word, off, n))
            if limit is not None and pos > limit:
                raise ValueError('bytes too short for the layout')
        return pos

    spots = []
    end = lay(items, 0, spots)
    return spots, words, end


def _message_class(type_name: str) -> type:
    """``pkg/Name`` -> the Python message class ``pkg.msg.Name``."""
    pkg, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


class Codec:
    """CDR encoder/decoder of one message type over flat slot lists (module docstring)."""

    def __init__(self, msg_class: type) -> None:
        self.msg_class = msg_class
        self.type_name = getattr(msg_class, '__name__', str(msg_class))
        try:
            self.items = class_items(msg_class)
        except TypeError as exc:
            raise TypeError(f'{self.type_name}.{exc}') from None
        self._paths = {}        # dotted field path -> slice of slots
        self._multi = set()     # paths spanning several slots (fixed arrays, nested messages)
        self._starts = []       # first slot of each item
        self.slot_codes = []    # per slot: struct code, 's' (string) or 'seq:<code>'
        for it in self.items:
            slot = len(self.slot_codes)
            if it.kind == REPEATED:
                raise TypeError(f'{self.type_name}.{".".join(it.path)}: arrays and sequences of '
                                'strings or messages are not supported by trt_common.cdr.Codec')
            self._starts.append(slot)
            self.slot_codes += ([it.code] * it.count if it.kind == PRIMITIVE else
                                ['s' if it.kind == STRING else f'seq:{it.code}'])
            for k in range(1, len(it.path) + 1):    # the field, and the messages it is in
                dotted = '.'.join(it.path[:k])
                start = self._paths[dotted].start if dotted in self._paths else slot
                self._paths[dotted] = slice(start, len(self.slot_codes))
                if k < len(it.path) or it.array:
                    self._multi.add(dotted)
        self.n_slots = len(self.slot_codes)
        self._var_slots = [i for i, c in enumerate(self.slot_codes) if len(c) > 1 or c == 's']
        self._var_set = frozenset(self._var_slots)
        self._structs = {}      # (endian, shape) -> (struct.Struct, rebuild plan)
        self._next_len = {}     # prefix shape -> offset of the next length field
        if not self._var_slots:
            self._compile('<', ())

    # ------------------------------------------------------------------ structure

    def has_field(self, path: str) -> bool:
        """True if the type has the field ``path`` (dotted, e.g. ``'header.stamp'``)."""
        return path in self._paths

    def slot(self, path: str) -> slice:
        """The ``slice`` of slots of field ``path`` (dotted, e.g. ``'header.stamp'``)."""
        try:
            return self._paths[path]
        except KeyError:
            raise KeyError(f'{self.type_name} has no field {path!r}') from None

    def spans(self, path: str) -> bool:
        """True if field ``path`` is a fixed array or a nested message (several slots)."""
        self.slot(path)
        return path in self._multi

    # ------------------------------------------------------------------ layouts

    def _compile(self, endian: str, shape: tuple) -> tuple:
        """Struct and rebuild plan for one shape (the lengths of the variable slots)."""
        lengths = iter(shape)
        spots = place(self.items, lambda _pos: next(lengths))[0]
        fmt, plan = [endian], []    # plan: (kind, raw index, count) per variable slot
        at = raw = 0                # byte offset, index in the struct's value tuple

        def pad(to: int) -> None:
            nonlocal at
            if to > at:
                fmt.append(f'{to - at}x')
            at = to

        for it, (word, off, n) in zip(self.items, spots):
            if word is not None:
                pad(word)
                fmt.append('I')
                at, raw = word + 4, raw + 1
            if it.kind == STRING:
                fmt.append(f'{n}s')       # n counts the NUL
                plan.append((STRING, raw, 1))
                at, raw = at + n, raw + 1
                continue
            if n:
                pad(off)
                fmt.append(f'{n}{it.code}')
                at = off + it.size * n
            if it.kind == SEQUENCE:
                plan.append((SEQUENCE, raw, n))
            raw += n
        entry = (struct.Struct(''.join(fmt)), tuple(plan))
        if len(self._structs) >= MAX_LAYOUTS:     # a peer sending ever new lengths: no leak
            self._structs = {k: v for k, v in self._structs.items() if k[1] == ()}
            self._next_len.clear()
        self._structs[(endian, shape)] = entry
        return entry

    def _length_offset(self, prefix: tuple) -> int:
        """Offset (after the header) of the length field of variable slot ``len(prefix)``."""
        off = self._next_len.get(prefix)
        if off is None:
            lengths = iter(prefix)        # (the lengths after it do not move it)
            off = self._next_len[prefix] = place(
                self.items, lambda _pos: next(lengths, 0))[1][len(prefix)]
        return off

    def byte_offsets(self, values: list) -> list[int]:
        """Byte offset of each slot in the CDR bytes of ``values`` (header included).

        ``values`` is a flat slot list (it fixes the string and sequence lengths). A scalar slot
        gives its value's offset, a string slot its length field's, a sequence slot its first
        element's (where it would be if empty). What :mod:`trt_common.cdr_jit` writes and reads at.
        """
        strings = [self.slot_codes[i] == 's' for i in self._var_slots]
        lengths = iter(len(v.encode() if isinstance(v, str) else v) + is_str
                       for v, is_str in zip((values[i] for i in self._var_slots), strings))
        offsets = []
        spots = place(self.items, lambda _pos: next(lengths))[0]
        for it, (word, off, n) in zip(self.items, spots):
            if it.kind == PRIMITIVE:
                offsets.extend(4 + off + it.size * j for j in range(n))
            else:
                offsets.append(4 + (word if it.kind == STRING else off))
        return offsets

    # ------------------------------------------------------------------ encode / decode

    def pack(self, values: list) -> bytes:
        """CDR bytes (little endian, with the encapsulation header) of the flat ``values``."""
        if not self._var_slots:
            return ENCAPSULATION_LE + self._structs[('<', ())][0].pack(*values)
        st, args, _positions = self.pack_args(values)
        return ENCAPSULATION_LE + st.pack(*args)

    def pack_args(self, values: list) -> tuple:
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

    def unpack(self, data: bytes) -> list:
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
                off = self._length_offset(shape)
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
            if kind == STRING:
                out.append(raw[i][:-1].decode())
                last = i + 1
            else:
                out.append(raw[i:i + n])
                last = i + n
        out.extend(raw[last:])
        return out

    # ------------------------------------------------------------------ message objects

    def flatten(self, msg: Any) -> list:
        """Flat slot list of a message object (the reference for :meth:`pack`)."""
        out = []
        for it in self.items:
            v = msg
            for name in it.path:
                v = getattr(v, name)
            if it.array:
                out.extend(v.tolist() if hasattr(v, 'tolist') else v)
            elif it.kind == SEQUENCE:
                out.append(tuple(v.tolist() if hasattr(v, 'tolist') else v))
            else:
                out.append(v)
        return out

    def build(self, values: list) -> Any:
        """A message object from a flat slot list (the inverse of :meth:`flatten`)."""
        msg = self.msg_class()
        for it, slot in zip(self.items, self._starts):
            target = msg
            for name in it.path[:-1]:
                target = getattr(target, name)
            v = values[slot]
            if it.array:
                v = list(values[slot:slot + it.count])
            elif it.kind == SEQUENCE:
                v = list(v)
            setattr(target, it.path[-1], v)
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

    def __init__(self, codec: Codec, template: Any, fields: list[str] | tuple = ()) -> None:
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

    def _layout(self, values: list) -> None:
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

    def _values(self) -> list:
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

    def write(self, t_ns: int, *values: Any) -> bytes:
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

    def _relayout(self, t_ns: int, values: tuple) -> bytes:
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
