"""CDR messages read and written by numba code: a period's messages with no Python objects.

Why: unpacking a message into Python floats, calling a core on them and packing the answer
again costs tens of microseconds per message in Python (most of a node's callback), and more
when the graph's other code has pushed it out of the caches. The graph's per-period nodes
instead keep each outgoing message in a :class:`Buffer` that a numba kernel fills in place, and
copy each incoming one into a :class:`Buffer` a kernel reads. The bytes are the plain CDR of
:mod:`trt_common.cdr` (which gives the offsets: :meth:`trt_common.cdr.Codec.byte_offsets`), so what
goes on the wire is unchanged.

Alignment: in a :class:`Buffer` the CDR bytes start 4 bytes into 8-byte-aligned memory, so a
field CDR aligns to its size (counted from the end of the 4-byte encapsulation header) sits at a
multiple of its size in ``mem``: kernels read and write it through ``mem.view(float64)[o // 8]``
and the like, with ``o`` the field's offset in ``mem`` (:meth:`Buffer.offset`).

Little endian only: :meth:`TailReader.read` refuses other bytes (a big-endian or XCDR2 peer),
and the caller falls back to the :mod:`trt_common.cdr` path, which handles them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .jit import njit

if TYPE_CHECKING:
    from trt_common.cdr import Codec

PAD = 4          # bytes of mem before the CDR bytes (so CDR's alignment is mem's alignment)


class Buffer:
    """One message's CDR bytes in aligned memory, for numba kernels (module docstring).

    ``codec``: the type's :class:`trt_common.cdr.Codec`. ``template``: a message object whose
    strings and sequence lengths fix the layout (its values are the initial bytes), or None
    for a receive buffer of ``capacity`` bytes that a reader's kernel fills
    (:class:`TailReader`).
    """

    def __init__(self, codec: Codec, template: Any | None = None, capacity: int = 1024) -> None:
        self.codec = codec
        if template is None:
            self._offsets = None
            data = b''
            size = capacity
        else:
            values = codec.flatten(template)
            data = codec.pack(values)
            self._offsets = codec.byte_offsets(values)
            size = len(data)
        words = np.zeros((PAD + size + 7) // 8, np.float64)
        self.size = len(data)
        self.use_memory(words.view(np.uint8))    # length a multiple of 8: every view works
        self.mem[PAD:PAD + len(data)] = np.frombuffer(data, np.uint8)

    def use_memory(self, mem: np.ndarray) -> None:
        """Make ``mem`` (uint8, 8-byte aligned, the buffer's length) the buffer's memory."""
        self.mem = mem
        self._bytes = mem[PAD:PAD + self.size]   # the view tobytes copies (no slice per call)

    def offset(self, path: str) -> int:
        """Offset in ``mem`` of field ``path``'s first slot (a template buffer only)."""
        if self._offsets is None:
            raise ValueError('a receive buffer has no fixed layout')
        return PAD + self._offsets[self.codec.slot(path).start]

    def tobytes(self) -> bytes:
        """The message's CDR bytes (what a raw publisher sends)."""
        return self._bytes.tobytes()


def share_memory(buffers: tuple) -> tuple:
    """Move ``buffers`` into one array; returns it and each buffer's start in it.

    Each buffer's ``mem`` becomes a view of the shared array (same bytes, same alignment: the
    starts are multiples of 8), so one kernel call can fill several messages (numba's call
    cost is per argument). Offsets in the shared array are ``start + buffer.offset(path)``.
    """
    starts, total = [], 0
    for b in buffers:
        starts.append(total)
        total += len(b.mem)
    shared = np.zeros(total // 8, np.float64).view(np.uint8)
    for b, start in zip(buffers, starts):
        shared[start:start + len(b.mem)] = b.mem
        b.use_memory(shared[start:start + len(b.mem)])
    return shared, starts


@njit(cache=True)
def string_end(mem: np.ndarray, o: int) -> int:
    """Offset in ``mem`` just past the CDR string whose length field is at ``o``."""
    return o + 4 + mem[o:o + 4].view(np.uint32)[0]


@njit(cache=True)
def align(o: int, size: int) -> int:
    """``o`` rounded up to a multiple of ``size`` (offsets in ``mem`` keep CDR's alignment)."""
    return o + (-o % size)


@njit(cache=True)
def put_stamp(mem: np.ndarray, o: int, t_ns: int) -> None:
    """Write ``builtin_interfaces/Time`` of ``t_ns`` [ns] at offset ``o``.

    Floor division, as ``divmod`` in :class:`trt_common.cdr.Writer`; seconds beyond int32 wrap
    (there they raise).
    """
    mem.view(np.int32)[o // 4] = t_ns // 1_000_000_000
    mem.view(np.uint32)[o // 4 + 1] = t_ns % 1_000_000_000


@njit(cache=True)
def put_stamp_and_vectors(mem: np.ndarray, offs: np.ndarray, t_ns: int, a: np.ndarray,
                          b: np.ndarray) -> None:
    """Stamp ``t_ns`` at ``offs[0]``, 3 doubles of ``a`` at ``offs[1]`` and of ``b`` at offs[2]."""
    put_stamp(mem, offs[0], t_ns)
    f = mem.view(np.float64)
    for i in range(3):
        f[offs[1] // 8 + i] = a[i]
        f[offs[2] // 8 + i] = b[i]


@njit(cache=True)
def put_doubles(mem: np.ndarray, o: int, values: np.ndarray) -> None:
    """Write ``values`` (float64) as consecutive doubles from offset ``o`` (a multiple of 8)."""
    f = mem.view(np.float64)
    for i in range(len(values)):
        f[o // 8 + i] = values[i]


@njit(cache=True)
def get_stamp(mem: np.ndarray, o: int) -> int:
    """``builtin_interfaces/Time`` at offset ``o`` as ns."""
    return (np.int64(mem.view(np.int32)[o // 4]) * 1_000_000_000
            + np.int64(mem.view(np.uint32)[o // 4 + 1]))


# slot kinds a TailReader reads
F64, BOOL, U32 = 0, 1, 2
_KINDS = {'d': F64, '?': BOOL, 'I': U32}


class TailReader:
    """Fields of raw messages whose only string is ``header.frame_id``, read by numba.

    ``read(data, out)`` puts the slots of ``fields`` (float64, bool or uint32 slots; bools as
    1.0/0.0) into ``out`` (float64, one entry per slot in field order) and returns the header
    stamp [ns], or -1 if ``data`` is not little-endian plain CDR, is truncated, or does not
    fit the buffer: the caller then decodes it with :mod:`trt_common.cdr` (which raises for
    truncated bytes). The fields after the frame id must start with an 8-byte one (true of
    the graph's messages: they go on with doubles), so their offsets from the 8-aligned end
    of the string are fixed whatever its length.
    """

    def __init__(self, codec: Codec, fields: tuple, capacity: int = 4096) -> None:
        from std_msgs.msg import Header

        template = codec.msg_class(header=Header(frame_id='base_link'))
        values = codec.flatten(template)
        layout = Buffer(codec, template)
        fid = codec.slot('header.frame_id').start
        if [i for i, k in enumerate(codec.slot_codes) if len(k) > 1 or k == 's'] != [fid]:
            raise TypeError(f'{codec.type_name}: only header.frame_id may be variable')
        if codec.slot_codes[fid + 1] not in ('d', 'q', 'Q'):
            raise TypeError(f'{codec.type_name}: the field after the frame id is not 8 bytes')
        self._fid = layout.offset('header.frame_id')
        base = align(self._fid + 4 + len(values[fid]) + 1, 8)
        offsets = codec.byte_offsets(values)
        rel, kinds = [], []
        for f in fields:
            sl = codec.slot(f)
            for i in range(sl.start, sl.stop):
                if codec.slot_codes[i] not in _KINDS or i <= fid:
                    raise TypeError(f'{codec.type_name}.{f}: not a float64/bool/uint32 field '
                                    'after the frame id')
                rel.append(PAD + offsets[i] - base)
                kinds.append(_KINDS[codec.slot_codes[i]])
        # one int64 array for the kernel (fewer arguments: numba's call cost is per argument)
        self._plan = np.array([layout.offset('header.stamp'), self._fid, len(rel), *rel, *kinds],
                              np.int64)
        self._mem = Buffer(codec, capacity=capacity).mem
        self.n_slots = len(rel)
        # Load (or compile) the kernels now, for bytes and for other buffers, not at the first
        # message of a flight (a numba cache load takes tens of milliseconds: a real-time
        # period, or a lockstep timeout).
        data = codec.pack(values)
        for src in (data, bytearray(data), memoryview(data)):    # bytes, writable, read-only
            self.read(src, np.zeros(self.n_slots))

    def read(self, data: bytes | bytearray | memoryview, out: np.ndarray) -> int:
        """Stamp [ns] and ``out`` filled, or -1 (class docstring).

        ``bytes`` (what a raw subscription delivers) go to the kernel as they are: wrapping
        them in an array first cost as much as the kernel call. Other buffers are wrapped.
        """
        src = data if type(data) is bytes else np.frombuffer(data, np.uint8)
        return read_tail(self._mem, src, self._plan, out)


@njit(cache=True)
def load_kernel(mem: np.ndarray, src: bytes | np.ndarray) -> int:
    """Copy CDR bytes ``src`` into ``mem``; their length, or -1 (not LE plain CDR, too long).

    ``src``: ``bytes`` or a uint8 array (numba cannot slice-assign from ``bytes``, hence the
    loop).
    """
    n = len(src)
    if n < 4 or src[0] != 0 or src[1] != 1 or src[2] != 0 or src[3] != 0 or n > len(mem) - PAD:
        return -1
    for i in range(n):
        mem[PAD + i] = src[i]
    return n


@njit(cache=True)
def read_tail(mem: np.ndarray, src: bytes | np.ndarray, plan: np.ndarray, out: np.ndarray) -> int:
    """The kernel of :meth:`TailReader.read` (``plan``: stamp, frame id, count, offsets, kinds)."""
    n = load_kernel(mem, src)
    if n < 0:
        return -1
    end = PAD + n
    stamp_off, fid_off, count = plan[0], plan[1], plan[2]
    if fid_off + 4 > end:
        return -1
    base = align(string_end(mem, fid_off), 8)
    f = mem.view(np.float64)
    u = mem.view(np.uint32)
    for i in range(count):
        o = base + plan[3 + i]
        k = plan[3 + count + i]
        if o + (8 if k == F64 else (1 if k == BOOL else 4)) > end:
            return -1
        if k == F64:
            out[i] = f[o // 8]
        elif k == BOOL:
            out[i] = 1.0 if mem[o] else 0.0
        else:
            out[i] = u[o // 4]
    return get_stamp(mem, stamp_off)
