"""Crash-tolerant streaming rosbag2 writer in MCAP storage: the MCAP writing (no rclpy).

The bag is rosbag2's layout as ``ros2 bag record`` in Jazzy leaves it: ``<bag>/metadata.yaml``
version 9 (:mod:`trt_bringup.bag_metadata`) and ``<bag>/<bag>.mcap`` with profile ``ros2``,
``ros2msg`` schemas holding the full message definitions (:mod:`trt_bringup.msgdefs`), channels
whose metadata carries ``offered_qos_profiles`` (the publishers' QoS, rosbag2's YAML) and
``topic_type_hash`` (RIHS01), CDR payloads, and at close a ``rosbag2`` metadata record and the
full summary. Repair of a killed recorder's bag: :mod:`trt_bringup.bag_repair`.

The file is readable at every moment:

- messages go into a small in-memory chunk (``chunk_bytes``, 256 KiB) that is written, with its
  message-index records, when it is full or when the caller's deadline says so (``flush``,
  ``maybe_flush``; with ``auto_flush`` every ``flush_interval_s`` of the writer's clock);
- after every chunk the writer appends a *provisional tail*, ``DataEnd`` plus a ``Footer`` with
  ``summary_start = 0`` and the end magic, and the next chunk overwrites it. A footer without a
  summary is valid MCAP: readers (rosbags, the ``mcap`` package, Foxglove) scan the data section;
- ``metadata.yaml`` is rewritten atomically (temp file + rename) whenever a topic is added, so
  it always lists every topic in the file, and at a flush once ``flush_interval_s`` has passed
  since its last rewrite (the rename alone took about 2 ms, which at every 256 KiB chunk of a
  fast lockstep run was 2 us per message);
- ``close()`` writes the last chunk, the summary (schemas, channels, chunk indexes,
  statistics, summary offsets) and the rosbag2 metadata record, then the final
  ``metadata.yaml``, with SIGINT and SIGTERM held back meanwhile (a second Ctrl-C during the
  close cannot leave a metadata.yaml that disagrees with the file: the signal is handled once
  both are written).

``compression='zstd'``: each chunk's records are zstd-compressed (level 1) as MCAP chunk
compression, what rosbag2's MCAP storage does with ``--storage-preset-profile zstd_fast``
(``compression_format`` in metadata.yaml stays '', as rosbag2 leaves it then; rosbag2's own
``--compression-format zstd`` compresses whole files or messages, which no MCAP reader
decodes by itself). The crash-safety promise is the same: a compressed chunk goes out whole
with its indexes and the tail, so a killed writer loses only the chunk in memory
(``tests`` kill a compressing writer and read the bag without repair).

A SIGKILL loses at most the chunk still in memory: the messages of the last flush interval
(the recorder node's deadline, :mod:`trt_bringup.recorder_node`), or ``chunk_bytes``. Each
chunk, its indexes and the tail go to the OS in one ``writev`` call (more only if the OS writes
less); the page cache keeps them when the process dies (power loss needs ``fsync=True``). A
write that fails (a full disk) keeps the chunk in memory for the next flush, leaves the index
as it was and cuts the file back to the last complete chunk with a fresh provisional tail, so
the bag stays readable as it was before the failed write; the error goes to the caller.

Why not ``rosbags.rosbag2.Writer``: its MCAP storage keeps the current chunk in memory and
writes the footer, the index and ``metadata.yaml`` only in ``close()``, so a SIGKILLed recorder
leaves a file neither rosbags nor ``ros2 bag info`` opens. Why not the ``mcap`` package's
``Writer`` for the messages: it can keep the crash-safety promise (its ``flush()`` writes the
chunk; a stream wrapper can add the provisional tail), but its ``add_message`` builds a record
object and writes its fields one by one: 5.9 us per message against 1.8 us for the one
``struct`` pack and append below (``python benchmarks/bench_recorder.py``, 200,000 messages
of 200 B on 7 channels; a microbenchmark of ``add_message`` alone gave 15.6 against 3.4 us
in a busier moment). The composed graph records about 7 messages per 300 Hz period and its
whole period costs about 140 us of CPU (``benchmarks/bench_fly.py``): the package's writer
would add about 29 us per period, some 20 % of the real-time factor. The format written here
is checked against the ``mcap`` package's reader (CRCs validated) in the tests, and
:func:`trt_bringup.bag_repair.needs_repair` reads the summary with it.
"""

from __future__ import annotations

import contextlib
import io
import os
import pathlib
import signal
import struct
import threading
import time
import zlib
from array import array
from typing import TYPE_CHECKING

import numpy as np

from trt_bringup.bag_metadata import BagState, dump_yaml, metadata_dict, qos_yaml
from trt_bringup.bag_metadata import write_metadata_yaml as _write_metadata_yaml
from trt_bringup.msgdefs import make_typestore, message_definition

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator
    from types import ModuleType

    from rosbags.typesys.store import Typestore

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x06, 0x07, 0x08
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = (
    0x0B, 0x0C, 0x0D, 0x0E, 0x0F)
LIBRARY = 'trt_bringup recorder'
COMPRESSIONS = ('', 'zstd')
ZSTD_LEVEL = 1


def zstd_module() -> ModuleType:
    """The zstd module rosbags reads chunks with (``compression.zstd`` or ``backports.zstd``)."""
    try:
        from compression import zstd
    except ImportError:
        from backports import zstd
    return zstd



def _u16(v: int) -> bytes:
    return struct.pack('<H', v)


def _u32(v: int) -> bytes:
    return struct.pack('<I', v)


def _u64(v: int) -> bytes:
    return struct.pack('<Q', v)


def _str(s: str) -> bytes:
    raw = s.encode('utf8')
    return _u32(len(raw)) + raw


def _bytes(b: bytes) -> bytes:
    return _u32(len(b)) + bytes(b)


def _strmap(d: dict[str, str]) -> bytes:
    body = b''.join(_str(k) + _str(v) for k, v in d.items())
    return _u32(len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return bytes([op]) + _u64(len(body)) + body


def _schema_record(sid: int, name: str, encoding: str, data: str) -> bytes:
    return _record(OP_SCHEMA, _u16(sid) + _str(name) + _str(encoding) + _bytes(data.encode()))


def _channel_record(cid: int, sid: int, topic: str, qos: list, type_hash: str) -> bytes:
    """Channel record with rosbag2 Jazzy's metadata: offered QoS (YAML) and the type hash."""
    return _record(OP_CHANNEL, _u16(cid) + _u16(sid) + _str(topic) + _str('cdr')
                   + _strmap({'offered_qos_profiles': qos_yaml(qos),
                              'topic_type_hash': type_hash}))


def _tail() -> bytes:
    """Provisional end of file: DataEnd, a Footer without summary, the end magic."""
    return (_record(OP_DATA_END, _u32(0))
            + _record(OP_FOOTER, _u64(0) + _u64(0) + _u32(0)) + MAGIC)


TAIL_LEN = len(_tail())
#: Message record header: opcode, record length, channel id, sequence, log and publish time.
_MESSAGE_HEAD = struct.Struct('<BQHIQQ')
_MESSAGE_FIXED = 2 + 4 + 8 + 8      # bytes of the message body before the payload
_LOG_TIME_AT = 1 + 8 + 2 + 4        # offset of the log time in a message record
_IOV_MAX = 1024                     # buffers per writev call (Linux IOV_MAX)



def _chunk_blob(state: BagState, chunk_start: int, buf: bytearray, msgs: dict,
                compression: str = '') -> list:
    """Chunk record plus its message-index records, as a list of parts; counts the chunk.

    ``msgs``: channel id -> ``array('Q')`` of the offsets in ``buf`` of that channel's message
    records. Their log times are read back from the records (the writer keeps one number per
    message); each index lists ``(log time, offset)`` sorted by time, then offset. Appends the
    ChunkIndex to ``state`` and adds the messages to its counts and time range. ``buf``
    itself is one of the parts (not copied: the caller writes the parts before it reuses
    ``buf``); the rest are the record headers and indexes. ``compression='zstd'``: the chunk's
    data is ``buf`` compressed (the indexes' offsets stay those in ``buf``).
    """
    raw = np.frombuffer(buf, np.uint8)
    at = np.arange(_LOG_TIME_AT, _LOG_TIME_AT + 8)
    times = {}
    try:
        for cid, offs in msgs.items():
            if not len(offs):
                continue
            off = np.frombuffer(offs, np.uint64).astype(np.int64)
            ts = np.ascontiguousarray(raw[off[:, None] + at]).view('<u8').ravel()
            if len(ts) > 1 and np.any(ts[1:] < ts[:-1]):
                order = np.argsort(ts, kind='stable')          # offsets already increase
                ts, off = ts[order], off[order]
            times[cid] = (ts, off)
    finally:
        del raw                              # (an exported bytearray cannot be resized)
    t_start = min(int(ts[0]) for ts, _ in times.values())      # (each sorted, none empty)
    t_end = max(int(ts[-1]) for ts, _ in times.values())
    n = len(buf)
    data = zstd_module().compress(bytes(buf), ZSTD_LEVEL) if compression else buf
    m = len(data)
    head = (_u64(t_start) + _u64(t_end) + _u64(n) + _u32(zlib.crc32(buf)) + _str(compression)
            + _u64(m))
    chunk_len = 1 + 8 + len(head) + m
    parts = [bytes([OP_CHUNK]) + _u64(len(head) + m) + head, data]
    offsets = {}
    pos = chunk_start + chunk_len
    for cid in sorted(times):
        ts, off = times[cid]
        pairs = np.empty((len(ts), 2), '<u8')
        pairs[:, 0], pairs[:, 1] = ts, off
        rec = _record(OP_MESSAGE_INDEX, _u16(cid) + _u32(16 * len(ts)) + pairs.tobytes())
        offsets[cid] = pos
        pos += len(rec)
        parts.append(rec)
        state.counts[cid] = state.counts.get(cid, 0) + len(ts)
    state.start = min(state.start, t_start)
    state.end = max(state.end, t_end)
    index_len = pos - chunk_start - chunk_len
    offset_map = b''.join(_u16(c) + _u64(o) for c, o in offsets.items())
    state.chunk_indexes.append(
        _u64(t_start) + _u64(t_end) + _u64(chunk_start) + _u64(chunk_len)
        + _u32(len(offset_map)) + offset_map + _u64(index_len) + _str(compression)
        + _u64(m) + _u64(n))
    return parts


def _summary_blob(state: BagState, data_end_pos: int, mcap_name: str) -> bytes:
    """Everything after the last chunk of a closed file: metadata, DataEnd, summary, footer."""
    out = io.BytesIO()
    pos = data_end_pos

    def put(blob: bytes | memoryview) -> None:
        nonlocal pos
        out.write(blob)
        pos += len(blob)

    meta_text = dump_yaml(metadata_dict(state, mcap_name)['rosbag2_bagfile_information'])
    metadata_start = pos
    put(_record(OP_METADATA, _str('rosbag2') + _strmap({'serialized_metadata': meta_text})))
    metadata_len = pos - metadata_start
    put(_record(OP_DATA_END, _u32(0)))
    groups = []
    summary_start = pos
    for op, blobs in (
            (OP_SCHEMA, [_schema_record(sid, name, enc, text)
                         for name, (sid, enc, text, _h) in state.schemas.items()]),
            (OP_CHANNEL, [_channel_record(cid, sid, topic, qos, state.schemas[t][3])
                          for topic, (cid, sid, t, qos) in state.channels.items()]),
            (OP_CHUNK_INDEX, [_record(OP_CHUNK_INDEX, b) for b in state.chunk_indexes]),
            (OP_METADATA_INDEX, [_record(OP_METADATA_INDEX, _u64(metadata_start)
                                         + _u64(metadata_len) + _str('rosbag2'))])):
        if blobs:
            start = pos
            for b in blobs:
                put(b)
            groups.append((op, start, pos - start))
    total = sum(state.counts.values())
    count_map = b''.join(_u16(c) + _u64(n) for c, n in sorted(state.counts.items()))
    stats_start = pos
    put(_record(OP_STATISTICS, _u64(total) + _u16(len(state.schemas))
                + _u32(len(state.channels)) + _u32(0) + _u32(1)
                + _u32(len(state.chunk_indexes)) + _u64(state.start if total else 0)
                + _u64(state.end) + _u32(len(count_map)) + count_map))
    groups.append((OP_STATISTICS, stats_start, pos - stats_start))
    offsets_start = pos
    for op, start, length in groups:
        put(_record(OP_SUMMARY_OFFSET, bytes([op]) + _u64(start) + _u64(length)))
    put(_record(OP_FOOTER, _u64(summary_start) + _u64(offsets_start) + _u32(0)))
    put(MAGIC)
    return out.getvalue()


# ----------------------------------------------------------------------------- writer


@contextlib.contextmanager
def signals_held(signums: tuple = (signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """Hold ``signums`` back for the block; each that came meanwhile is raised again after it.

    Python runs signal handlers in the main thread, whichever thread the OS delivered the
    signal to, so the handlers are swapped for ones that only note the signal (from the main
    thread; elsewhere, where the handlers cannot be changed and do not interrupt this thread,
    the block runs as it is).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    old = {s: signal.signal(s, lambda signum, _frame: pending.append(signum)) for s in signums}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(pending):
            signal.raise_signal(s)


class BagWriter:
    """Streaming rosbag2 (MCAP storage) writer for raw CDR messages; see the module docstring.

    ``path``: the bag directory to create (must not exist). Nothing touches the disk before
    :meth:`open` (called by the first :meth:`add_topic` if needed). ``chunk_bytes`` [B] and
    ``flush_interval_s`` [s on ``clock``] bound what a killed process can lose; ``fsync`` also
    syncs each chunk to the device (power-loss safety; slower). ``auto_flush=False``:
    :meth:`write` flushes only a full chunk and the caller calls :meth:`maybe_flush` when it
    suits it (the recorder node: after the last message of a control period).
    ``compression``: '' or ``'zstd'`` (chunk compression). ``clock``: seconds, monotonic
    (``time.monotonic``; tests give their own).
    """

    def __init__(self, path: pathlib.Path, *, typestore: Typestore | None = None,
                 chunk_bytes: int = 256 * 1024, flush_interval_s: float = 0.2, fsync: bool = False,
                 auto_flush: bool = True, compression: str = '',
                 clock: Callable[[], float] = time.monotonic) -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression: expected one of {COMPRESSIONS}, got {compression!r}')
        self.path = pathlib.Path(path)
        self.mcap_path = self.path / f'{self.path.name}.mcap'
        self.typestore = typestore
        self.chunk_bytes = int(chunk_bytes)
        self.flush_interval_s = float(flush_interval_s)
        self.auto_flush = bool(auto_flush)
        self.fsync = bool(fsync)
        self.compression = compression
        self.clock = clock
        self._state = BagState()
        self._file = None
        self._closed = False
        self._seq = 0
        self._metadata_stale = False    # chunks written since metadata.yaml was
        self._last_metadata = -float('inf')
        self._last_flush = -float('inf')
        self._chunk = bytearray()       # message records of the chunk in memory
        self._chunk_msgs = {}           # channel id -> array('Q') of record offsets in _chunk
        self._writers = {}              # topic -> message_writer(topic)
        self._pos = 0

    # -- lifecycle

    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close`."""
        return self._file is not None

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has finished."""
        return self._closed

    @property
    def flush_age(self) -> float:
        """Seconds on the writer's clock since the last flush (inf before the first)."""
        return self.clock() - self._last_flush

    def open(self) -> None:
        """Create the bag directory, the ``.mcap`` (header + provisional tail), metadata.yaml.

        ``ValueError`` naming the path if it exists or cannot be created or written.
        """
        if self._file is not None:
            return
        if self._closed:
            raise ValueError(f'bag {self.path} is already closed')
        if self.path.exists():
            raise ValueError(f'bag directory {self.path} exists already; not overwriting')
        if self.typestore is None:
            self.typestore = make_typestore()
        try:
            self.path.mkdir(parents=True)
            self._file = open(self.mcap_path, 'xb', buffering=0)  # noqa: SIM115 (kept open)
            head = MAGIC + _record(OP_HEADER, _str('ros2') + _str(LIBRARY))
            self._pos = 0
            self._put([head, _tail()])
        except OSError as exc:
            raise ValueError(f'cannot write the bag {self.path}: {exc.strerror or exc}') from exc
        self._last_flush = self.clock()
        self._write_metadata()

    def close(self) -> None:
        """Write the pending chunk, the full index/summary and the final ``metadata.yaml``.

        Safe to call twice; opens (and so leaves an empty, valid bag) if never opened. SIGINT
        and SIGTERM are held back until both files are written (module docstring). If a write
        fails (a full disk) the file keeps its last complete chunk and a provisional tail
        (readable; :func:`trt_bringup.bag_repair.repair` indexes it) and the error is raised.
        """
        if self._closed:
            return
        with signals_held():
            self.open()
            try:
                self._flush_chunk(write_tail=True)
                blob = _summary_blob(self._state, self._pos, self.mcap_path.name)
                self._put([blob], keep_tail=False)
                if self.fsync:
                    os.fsync(self._file.fileno())
            finally:
                self._file.close()
                self._file = None
                self._closed = True
                self._write_metadata()         # (what the file holds, closed or not)

    def __enter__(self) -> BagWriter:
        """Open the bag."""
        self.open()
        return self

    def __exit__(self, *exc: object) -> bool:
        """Close the bag (also on an exception: what was written stays readable)."""
        self.close()
        return False

    # -- topics and messages

    @property
    def topics(self) -> dict[str, str]:
        """Topic name -> message type of every registered topic."""
        return {topic: c[2] for topic, c in self._state.channels.items()}

    @property
    def counts(self) -> dict[str, int]:
        """Topic name -> messages written so far (including the chunk still in memory)."""
        counts = self._state.topic_counts()
        for topic, (cid, *_rest) in self._state.channels.items():
            counts[topic] += len(self._chunk_msgs.get(cid, ()))
        return counts

    def add_topic(self, topic: str, msgtype: str, qos: list | tuple = ()) -> int:
        """Register ``topic`` of ``msgtype`` (``pkg/msg/Name``); returns its channel id.

        ``qos``: the publishers' offered QoS profiles (:func:`bag_metadata.qos_profile` dicts),
        kept in the channel's metadata and in metadata.yaml. Writes the schema (full
        ``ros2msg`` definition) and the channel record at once. Registering the same topic and
        type again returns the existing id; a different type on a known topic raises
        ``ValueError``.
        """
        self.open()
        state = self._state
        if topic in state.channels:
            cid, _sid, known, _q = state.channels[topic]
            if known != msgtype:
                raise ValueError(f'topic {topic} already recorded as {known}, not {msgtype}')
            return cid
        records = b''
        if msgtype not in state.schemas:
            text, rihs = message_definition(self.typestore, msgtype)
            sid = len(state.schemas) + 1
            state.schemas[msgtype] = (sid, 'ros2msg', text, rihs)
            records += _schema_record(sid, msgtype, 'ros2msg', text)
        sid = state.schemas[msgtype][0]
        cid = len(state.channels) + 1
        qos = [dict(q) for q in qos]
        state.channels[topic] = (cid, sid, msgtype, qos)
        state.counts[cid] = 0
        records += _channel_record(cid, sid, topic, qos, state.schemas[msgtype][3])
        # Schema/channel records go to the top level of the data section, before the chunk
        # that first uses them (the pending chunk is written after them).
        try:
            self._put([records, _tail()])
        except BaseException:
            del state.channels[topic]
            raise
        self._write_metadata()
        return cid

    def write(self, topic: str, timestamp_ns: int, data: bytes,
              publish_time_ns: int | None = None) -> None:
        """Append one serialised (CDR) message of a registered ``topic`` at ``timestamp_ns``.

        ``timestamp_ns`` is the MCAP log time (rosbag2: receive time); ``publish_time_ns``
        defaults to it. Flushes a chunk when it is full or old. The message record goes into
        the chunk buffer with one header pack and one append (indexes and CRC are made when
        the chunk is written).
        """
        write = self.message_writer(topic)
        ts = int(timestamp_ns)
        write(ts, data, ts if publish_time_ns is None else int(publish_time_ns))

    def message_writer(self, topic: str) -> Callable:
        """``write(timestamp_ns, data, publish_time_ns=None)`` for one registered ``topic``.

        :meth:`write` without its per-call lookups, for a caller that writes one topic from
        one place (the recorder node's callback per topic): times are ints [ns]. The chunk
        buffer and the topic's offset array stay the same objects across flushes, which
        empty them in place.
        """
        write = self._writers.get(topic)
        if write is not None:
            return write
        cid = self._state.channels[topic][0]
        offsets = self._chunk_msgs.setdefault(cid, array('Q'))
        chunk = self._chunk
        pack = _MESSAGE_HEAD.pack

        def write(timestamp_ns: int, data: bytes, publish_time_ns: int | None = None) -> None:
            if self._file is None:
                raise ValueError('bag is not open' if not self._closed else 'bag is closed')
            head = pack(OP_MESSAGE, _MESSAGE_FIXED + len(data), cid, self._seq & 0xFFFFFFFF,
                        timestamp_ns,
                        timestamp_ns if publish_time_ns is None else publish_time_ns)
            offsets.append(len(chunk))         # (after the pack: a bad time raises before)
            chunk.extend(head)
            chunk.extend(data)
            self._seq += 1
            if len(chunk) >= self.chunk_bytes or (
                    self.auto_flush and self.clock() - self._last_flush >= self.flush_interval_s):
                self.flush()

        self._writers[topic] = write
        return write

    def maybe_flush(self, factor: float = 1.0) -> bool:
        """Flush if ``factor * flush_interval_s`` has passed since the last flush; True if so."""
        if (self._file is not None
                and self.clock() - self._last_flush >= factor * self.flush_interval_s):
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Write the chunk in memory (with indexes and a provisional tail).

        metadata.yaml is rewritten too if a chunk went out since its last rewrite and
        ``flush_interval_s`` has passed since then (module docstring).
        """
        if self._file is None:
            return
        self._last_flush = now = self.clock()
        if self._flush_chunk(write_tail=True):
            self._metadata_stale = True
        if self._metadata_stale and now - self._last_metadata >= self.flush_interval_s:
            self._write_metadata()

    def _write_metadata(self) -> None:
        _write_metadata_yaml(self.path, self._state, self.mcap_path.name)
        self._metadata_stale = False
        self._last_metadata = self.clock()

    # -- internals

    def _reset_chunk(self) -> None:
        """Empty the chunk buffer and offset arrays in place (message_writer holds them)."""
        self._chunk.clear()
        for offsets in self._chunk_msgs.values():
            del offsets[:]

    def _flush_chunk(self, write_tail: bool) -> bool:
        """Write the pending chunk if it holds messages; True if something was written."""
        if not self._chunk:
            return False
        state = self._state
        before = (dict(state.counts), len(state.chunk_indexes), state.start, state.end)
        parts = _chunk_blob(state, self._pos, self._chunk, self._chunk_msgs, self.compression)
        try:
            self._put([*parts, _tail()] if write_tail else parts, keep_tail=write_tail)
        except BaseException:
            # Not written: the index forgets the chunk, which stays in memory for the next
            # flush (the file was cut back to the data position, with a tail).
            state.counts, n, state.start, state.end = before
            del state.chunk_indexes[n:]
            raise
        self._reset_chunk()
        if self.fsync:
            os.fsync(self._file.fileno())
        return True

    def _put(self, parts: list, keep_tail: bool = True) -> None:
        """Write the bytes ``parts`` at the data position (overwriting the provisional tail).

        One ``writev`` call in the common case (no copy joins them first). With ``keep_tail``
        the parts end with a provisional tail, which the next write replaces. If a write fails,
        the file is cut back to the data position and given a tail again (best effort: with
        the torn bytes gone the few bytes of a tail fit where they did before), then the error
        is raised.
        """
        f = self._file
        fd = f.fileno()
        views = [memoryview(p).cast('B') for p in parts if len(p)]
        total = sum(len(v) for v in views)
        try:
            os.lseek(fd, self._pos, os.SEEK_SET)
            while views:
                n = os.writev(fd, views[:_IOV_MAX])
                while views and n >= len(views[0]):
                    n -= len(views[0])
                    views.pop(0)
                if n:
                    views[0] = views[0][n:]
            os.ftruncate(fd, self._pos + total)
        except BaseException:
            with contextlib.suppress(OSError):
                os.ftruncate(fd, self._pos)
                os.pwrite(fd, _tail(), self._pos)
            raise
        finally:
            for v in views:
                v.release()
        self._pos += total - (TAIL_LEN if keep_tail else 0)
