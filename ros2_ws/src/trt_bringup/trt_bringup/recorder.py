"""Crash-tolerant streaming rosbag2 writer in MCAP storage (no rclpy).

Why not ``rosbags.rosbag2.Writer``: its MCAP storage keeps the current 1 MiB chunk in memory and
writes the footer, the index and ``metadata.yaml`` only in ``close()``. A SIGKILLed recorder
therefore leaves an ``.mcap`` without footer and no ``metadata.yaml``, which neither the rosbags
reader (it checks the end magic and needs ``metadata.yaml`` for a directory) nor ``ros2 bag info``
opens. This writer produces the same rosbag2 layout (``<bag>/metadata.yaml`` version 9 and
``<bag>/<bag>.mcap`` with profile ``ros2``, ``ros2msg`` schemas holding the full message
definitions and RIHS01 type hashes, CDR payloads) but keeps the file readable at every moment:

- messages go into a small in-memory chunk (``chunk_bytes``, 256 KiB) that is written, with its
  message-index records, when it is full or ``flush_interval_s`` (0.25 s wall) has passed;
- after every chunk the writer appends a *provisional tail*, ``DataEnd`` plus a ``Footer`` with
  ``summary_start = 0`` and the end magic, and the next chunk overwrites it. A footer without a
  summary is valid MCAP: readers (rosbags, the ``mcap`` package, Foxglove) scan the data section;
- ``metadata.yaml`` is rewritten atomically (temp file + rename) whenever a topic is added, so
  it always lists every topic in the file, and at a flush once ``flush_interval_s`` has passed
  since its last rewrite (counts at most that old, or as of the last flush when messages stop;
  the rename alone took about 2 ms here, which at every 256 KiB chunk of a fast lockstep run
  was 2 us per message);
- ``close()`` writes the full summary (schemas, channels, chunk indexes, statistics, summary
  offsets) and the rosbag2 metadata record, then the final ``metadata.yaml``: an indexed file,
  as ``ros2 bag record`` leaves.

A SIGKILL loses at most the messages of the chunk still in memory (at most ``flush_interval_s``
of wall time, or ``chunk_bytes``). Each chunk, its indexes and the tail go to the OS in one
``writev`` call (more only if the OS writes less); the page cache keeps them when the process
dies (power loss needs ``fsync``, ``fsync=True``). A write that fails (a full disk) keeps the
chunk in memory for the next flush and leaves the bag's index as it was. If a kill lands inside
a write the tail is torn; :func:`repair` (run by
``trt plot`` / :func:`trt_bringup.bagio.open_bag`) then cuts the file at the last complete chunk
and writes a full index and ``metadata.yaml``, so the bag becomes exactly what a clean close
would have left minus the lost messages.

Message definitions come from a rosbags typestore (ROS 2 Jazzy types built in); any other type
(``trt_msgs/msg/*``) is registered on first use from ``share/<pkg>/msg/<Name>.msg`` found on
``AMENT_PREFIX_PATH`` (:func:`ensure_type`).
"""

import io
import json
import os
import pathlib
import struct
import time
import zlib
from array import array

import numpy as np

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x06, 0x07, 0x08
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = (
    0x0B, 0x0C, 0x0D, 0x0E, 0x0F)
ROSBAG2_VERSION = 9
LIBRARY = 'trt_bringup recorder'
_MAX_TS = 2**63 - 1


# ----------------------------------------------------------------------------- typestore


def make_typestore():
    """A rosbags typestore with the ROS 2 Jazzy types (std, geometry, sensor, rosgraph, ...)."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def _find_msg_file(msgtype, search_paths=None):
    """Path of ``pkg/msg/Name.msg`` under a ``share/`` of AMENT_PREFIX_PATH, or None."""
    pkg, _, name = msgtype.split('/')
    prefixes = search_paths if search_paths is not None else [
        p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes:
        candidate = pathlib.Path(prefix) / 'share' / pkg / 'msg' / f'{name}.msg'
        if candidate.is_file():
            return candidate
    return None


def ensure_type(typestore, msgtype, search_paths=None):
    """Register ``msgtype`` (``pkg/msg/Name``) and the types it uses into ``typestore``.

    Types already known are left alone; others are parsed from their installed ``.msg`` files
    (rosbags ``get_types_from_msg``). Raises ``ValueError`` if a definition cannot be found.
    """
    from rosbags.typesys import get_types_from_msg
    pending = [msgtype]
    seen = set()
    while pending:
        name = pending.pop()
        if name in typestore.fielddefs or name in seen:
            continue
        seen.add(name)
        if name.count('/') != 2:
            raise ValueError(f'message type {name!r} is not of the form pkg/msg/Name')
        path = _find_msg_file(name, search_paths)
        if path is None:
            raise ValueError(f'no message definition for {name}: share/{name}.msg not found on '
                             'AMENT_PREFIX_PATH')
        types = get_types_from_msg(path.read_text(), name)
        typestore.register(types)
        for _consts, fields in types.values():
            for _fname, (_kind, desc) in fields:
                pending.extend(_referenced_types(desc))
    return typestore


def _referenced_types(desc):
    """Message type names referenced by a rosbags field description (nested arrays too)."""
    out = []
    stack = [desc]
    while stack:
        item = stack.pop()
        if isinstance(item, str) and item.count('/') == 2:
            out.append(item)
        elif isinstance(item, tuple):
            stack.extend(item)
    return out


def message_definition(typestore, msgtype):
    """(``ros2msg`` definition text with dependencies, RIHS01 hash) of ``msgtype``."""
    ensure_type(typestore, msgtype)
    text, _md5 = typestore.generate_msgdef(msgtype, ros_version=2)
    return text, typestore.hash_rihs01(msgtype)


# ----------------------------------------------------------------------------- MCAP records


def _u16(v):
    return struct.pack('<H', v)


def _u32(v):
    return struct.pack('<I', v)


def _u64(v):
    return struct.pack('<Q', v)


def _str(s):
    raw = s.encode('utf8')
    return _u32(len(raw)) + raw


def _bytes(b):
    return _u32(len(b)) + bytes(b)


def _strmap(d):
    body = b''.join(_str(k) + _str(v) for k, v in d.items())
    return _u32(len(body)) + body


def _record(op, body):
    return bytes([op]) + _u64(len(body)) + body


def _schema_record(sid, name, encoding, data):
    return _record(OP_SCHEMA, _u16(sid) + _str(name) + _str(encoding) + _bytes(data.encode()))


def _channel_record(cid, sid, topic, qos_text):
    return _record(OP_CHANNEL, _u16(cid) + _u16(sid) + _str(topic) + _str('cdr')
                   + _strmap({'offered_qos_profiles': qos_text}))


def _tail():
    """Provisional end of file: DataEnd, a Footer without summary, the end magic."""
    return (_record(OP_DATA_END, _u32(0))
            + _record(OP_FOOTER, _u64(0) + _u64(0) + _u32(0)) + MAGIC)


TAIL_LEN = len(_tail())
#: Message record header: opcode, record length, channel id, sequence, log and publish time.
_MESSAGE_HEAD = struct.Struct('<BQHIQQ')
_MESSAGE_FIXED = 2 + 4 + 8 + 8      # bytes of the message body before the payload
_LOG_TIME_AT = 1 + 8 + 2 + 4        # offset of the log time in a message record
_IOV_MAX = 1024                     # buffers per writev call (Linux IOV_MAX)


class _State:
    """Everything the summary and metadata.yaml need: schemas, channels, chunks, counts."""

    def __init__(self):
        self.schemas = {}       # name -> (id, encoding, text, rihs01)
        self.channels = {}      # topic -> (id, schema id, msgtype, qos text)
        self.chunk_indexes = []  # ChunkIndex record bodies
        self.counts = {}        # channel id -> messages in chunks written to the file
        self.start = _MAX_TS
        self.end = 0

    def topic_counts(self):
        """Messages per topic name."""
        return {topic: self.counts.get(c[0], 0) for topic, c in self.channels.items()}


def _chunk_blob(state, chunk_start, buf, msgs):
    """Chunk record plus its message-index records, as a list of parts; counts the chunk.

    ``msgs``: channel id -> ``array('Q')`` of the offsets in ``buf`` of that channel's message
    records. Their log times are read back from the records (the writer keeps one number per
    message); each index lists ``(log time, offset)`` sorted by time, then offset. Appends the
    ChunkIndex to ``state`` and adds the messages to its counts and time range. ``buf``
    itself is one of the parts (not copied: the caller writes the parts before it reuses
    ``buf``); the rest are the record headers and indexes.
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
    head = (_u64(t_start) + _u64(t_end) + _u64(n) + _u32(zlib.crc32(buf)) + _str('')
            + _u64(n))
    chunk_len = 1 + 8 + len(head) + n
    parts = [bytes([OP_CHUNK]) + _u64(len(head) + n) + head, buf]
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
        + _u32(len(offset_map)) + offset_map + _u64(index_len) + _str('')
        + _u64(n) + _u64(n))
    return parts


def _metadata_dict(state, mcap_name):
    """rosbag2 ``metadata.yaml`` content (version 9) for ``state``."""
    total = sum(state.counts.values())
    start = state.start if total else 0
    duration = max(0, state.end - state.start) if total else 0
    return {'rosbag2_bagfile_information': {
        'version': ROSBAG2_VERSION,
        'storage_identifier': 'mcap',
        'relative_file_paths': [mcap_name],
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': total,
        'topics_with_message_count': [
            {'topic_metadata': {'name': topic, 'type': msgtype, 'serialization_format': 'cdr',
                                'offered_qos_profiles': [],
                                'type_description_hash': state.schemas[msgtype][3]},
             'message_count': state.counts.get(cid, 0)}
            for topic, (cid, _sid, msgtype, _qos) in state.channels.items()],
        'compression_format': '',
        'compression_mode': '',
        'files': [{'path': mcap_name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': total}],
        'custom_data': None,
        'ros_distro': 'jazzy',
    }}


def _yaml_lines(data, indent, out):
    """Block-style YAML lines of nested dicts/lists of str, int, float, bool and None."""
    pad = ' ' * indent
    items = data.items() if isinstance(data, dict) else enumerate(data)
    for key, value in items:
        head = pad + ('- ' if isinstance(data, list) else f'{key}: ')
        if isinstance(value, (dict, list)) and value:
            if isinstance(data, list) and isinstance(value, dict):
                first = len(out)
                _yaml_lines(value, indent + 2, out)
                out[first] = pad + '- ' + out[first][indent + 2:]
                continue
            out.append(head.rstrip())
            _yaml_lines(value, indent + 2, out)
        else:
            out.append(head + _yaml_scalar(value))
    return out


def _yaml_scalar(value):
    if value is None:
        return 'null'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, (dict, list)):
        return '{}' if isinstance(value, dict) else '[]'
    return json.dumps(str(value))         # a JSON string is a YAML double-quoted scalar


def _dump_yaml(data):
    """YAML text of the metadata mapping (what ``yaml.safe_load`` reads back as ``data``).

    Written here rather than with PyYAML: its representer is pure Python even with libyaml
    (1.7 ms for one metadata.yaml on this machine, rewritten at every chunk inside the
    recorder's callback); this is about 40 times faster. tests/test_recorder_core.py checks it
    reads back equal.
    """
    return '\n'.join(_yaml_lines(data, 0, [])) + '\n'


def _write_metadata_yaml(bag_dir, state, mcap_name):
    """Atomically (temp file + rename) write ``metadata.yaml``."""
    text = _dump_yaml(_metadata_dict(state, mcap_name))
    tmp = bag_dir / 'metadata.yaml.tmp'
    tmp.write_text(text)
    os.replace(tmp, bag_dir / 'metadata.yaml')


def _summary_blob(state, data_end_pos, mcap_name):
    """Everything after the last chunk of a closed file: metadata, DataEnd, summary, footer."""
    out = io.BytesIO()
    pos = data_end_pos

    def put(blob):
        nonlocal pos
        out.write(blob)
        pos += len(blob)

    meta_text = _dump_yaml(_metadata_dict(state, mcap_name)['rosbag2_bagfile_information'])
    metadata_start = pos
    put(_record(OP_METADATA, _str('rosbag2') + _strmap({'serialized_metadata': meta_text})))
    metadata_len = pos - metadata_start
    put(_record(OP_DATA_END, _u32(0)))
    groups = []
    summary_start = pos
    for op, blobs in (
            (OP_SCHEMA, [_schema_record(sid, name, enc, text)
                         for name, (sid, enc, text, _h) in state.schemas.items()]),
            (OP_CHANNEL, [_channel_record(cid, sid, topic, qos)
                          for topic, (cid, sid, _t, qos) in state.channels.items()]),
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


class BagWriter:
    """Streaming rosbag2 (MCAP storage) writer for raw CDR messages; see the module docstring.

    ``path``: the bag directory to create (must not exist). Nothing touches the disk before
    :meth:`open` (called by the first :meth:`add_topic` if needed). ``chunk_bytes`` [B] and
    ``flush_interval_s`` [s, wall] bound what a killed process can lose; ``fsync`` also syncs
    each chunk to the device (power-loss safety; slower). ``auto_flush=False``: :meth:`write`
    flushes only a full chunk and the caller calls :meth:`maybe_flush` when it suits it (the
    recorder node: after the last message of a control period).
    """

    def __init__(self, path, *, typestore=None, chunk_bytes=256 * 1024, flush_interval_s=0.25,
                 fsync=False, auto_flush=True):
        self.path = pathlib.Path(path)
        self.mcap_path = self.path / f'{self.path.name}.mcap'
        self.typestore = typestore
        self.chunk_bytes = int(chunk_bytes)
        self.flush_interval_s = float(flush_interval_s)
        self.auto_flush = bool(auto_flush)
        self.fsync = bool(fsync)
        self._state = _State()
        self._file = None
        self._closed = False
        self._seq = 0
        self._metadata_stale = False    # chunks written since metadata.yaml was
        self._last_metadata = -float('inf')
        self._chunk = bytearray()       # message records of the chunk in memory
        self._chunk_msgs = {}           # channel id -> array('Q') of record offsets in _chunk
        self._writers = {}              # topic -> message_writer(topic)

    # -- lifecycle

    @property
    def is_open(self):
        """True between :meth:`open` and :meth:`close`."""
        return self._file is not None

    def open(self):
        """Create the bag directory, the ``.mcap`` (header + provisional tail), metadata.yaml."""
        if self._file is not None:
            return
        if self._closed:
            raise ValueError(f'bag {self.path} is already closed')
        if self.path.exists():
            raise ValueError(f'bag directory {self.path} exists already; not overwriting')
        if self.typestore is None:
            self.typestore = make_typestore()
        self.path.mkdir(parents=True)
        self._file = open(self.mcap_path, 'xb', buffering=0)  # noqa: SIM115 (kept open)
        head = MAGIC + _record(OP_HEADER, _str('ros2') + _str(LIBRARY))
        self._pos = 0
        self._put([head, _tail()])
        self._last_flush = time.monotonic()
        self._write_metadata()

    def close(self):
        """Write the pending chunk, the full index/summary and the final ``metadata.yaml``.

        Safe to call twice; opens (and so leaves an empty, valid bag) if never opened.
        """
        if self._closed:
            return
        self.open()
        self._flush_chunk(write_tail=False)
        blob = _summary_blob(self._state, self._pos, self.mcap_path.name)
        self._put([blob], keep_tail=False)
        if self.fsync:
            os.fsync(self._file.fileno())
        self._file.close()
        self._file = None
        self._closed = True
        self._write_metadata()

    def __enter__(self):
        """Open the bag."""
        self.open()
        return self

    def __exit__(self, *exc):
        """Close the bag (also on an exception: what was written stays readable)."""
        self.close()
        return False

    # -- topics and messages

    @property
    def topics(self):
        """Topic name -> message type of every registered topic."""
        return {topic: c[2] for topic, c in self._state.channels.items()}

    @property
    def counts(self):
        """Topic name -> messages written so far (including the chunk still in memory)."""
        counts = self._state.topic_counts()
        for topic, (cid, *_rest) in self._state.channels.items():
            counts[topic] += len(self._chunk_msgs.get(cid, ()))
        return counts

    def add_topic(self, topic, msgtype):
        """Register ``topic`` of ``msgtype`` (``pkg/msg/Name``); returns its channel id.

        Writes the schema (full ``ros2msg`` definition) and the channel record at once.
        Registering the same topic and type again returns the existing id; a different type on
        a known topic raises ``ValueError``.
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
        state.channels[topic] = (cid, sid, msgtype, '[]')
        state.counts[cid] = 0
        records += _channel_record(cid, sid, topic, '[]')
        # Schema/channel records go to the top level of the data section, before the chunk
        # that first uses them (the pending chunk is written after them).
        self._put([records, _tail()])
        self._write_metadata()
        return cid

    def write(self, topic, timestamp_ns, data, publish_time_ns=None):
        """Append one serialised (CDR) message of a registered ``topic`` at ``timestamp_ns``.

        ``timestamp_ns`` is the MCAP log time (rosbag2: receive time); ``publish_time_ns``
        defaults to it. Flushes a chunk when it is full or old. The message record goes into
        the chunk buffer with one header pack and one append (indexes and CRC are made when
        the chunk is written).
        """
        write = self.message_writer(topic)
        ts = int(timestamp_ns)
        write(ts, data, ts if publish_time_ns is None else int(publish_time_ns))

    def message_writer(self, topic):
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

        def write(timestamp_ns, data, publish_time_ns=None):
            if self._file is None:
                raise ValueError('bag is not open' if not self._closed else 'bag is closed')
            head = pack(OP_MESSAGE, _MESSAGE_FIXED + len(data), cid, self._seq & 0xFFFFFFFF,
                        timestamp_ns,
                        timestamp_ns if publish_time_ns is None else publish_time_ns)
            offsets.append(len(chunk))         # (after the pack: a bad time raises before)
            chunk.extend(head)
            chunk.extend(data)
            self._seq += 1
            if len(chunk) >= self.chunk_bytes:
                self.flush()
            elif self.auto_flush and time.monotonic() - self._last_flush >= self.flush_interval_s:
                self.flush()

        self._writers[topic] = write
        return write

    def maybe_flush(self, factor=1.0):
        """Flush if ``factor * flush_interval_s`` of wall time has passed since the last flush."""
        if (self._file is not None
                and time.monotonic() - self._last_flush >= factor * self.flush_interval_s):
            self.flush()

    def flush(self):
        """Write the chunk in memory (with indexes and a provisional tail).

        metadata.yaml is rewritten too if a chunk went out since its last rewrite and
        ``flush_interval_s`` has passed since then (module docstring).
        """
        if self._file is None:
            return
        self._last_flush = now = time.monotonic()
        if self._flush_chunk(write_tail=True):
            self._metadata_stale = True
        if self._metadata_stale and now - self._last_metadata >= self.flush_interval_s:
            self._write_metadata()

    def _write_metadata(self):
        _write_metadata_yaml(self.path, self._state, self.mcap_path.name)
        self._metadata_stale = False
        self._last_metadata = time.monotonic()

    # -- internals

    def _reset_chunk(self):
        """Empty the chunk buffer and offset arrays in place (message_writer holds them)."""
        self._chunk.clear()
        for offsets in self._chunk_msgs.values():
            del offsets[:]

    def _flush_chunk(self, write_tail):
        """Write the pending chunk if it holds messages; True if something was written."""
        if not self._chunk:
            return False
        state = self._state
        before = (dict(state.counts), len(state.chunk_indexes), state.start, state.end)
        parts = _chunk_blob(state, self._pos, self._chunk, self._chunk_msgs)
        try:
            self._put(parts + [_tail()] if write_tail else parts, keep_tail=write_tail)
        except BaseException:
            # Not written: the index forgets the chunk, which stays in memory for the next
            # flush (the file is cut back to the data position by the next write).
            state.counts, n, state.start, state.end = before
            del state.chunk_indexes[n:]
            raise
        self._reset_chunk()
        if self.fsync:
            os.fsync(self._file.fileno())
        return True

    def _put(self, parts, keep_tail=True):
        """Write the bytes ``parts`` at the data position (overwriting the provisional tail).

        One ``writev`` call in the common case (no copy joins them first). With ``keep_tail``
        the parts end with a provisional tail, which the next write replaces.
        """
        f = self._file
        f.seek(self._pos)
        views = [memoryview(p).cast('B') for p in parts if len(p)]
        total = sum(len(v) for v in views)
        fd = f.fileno()
        try:
            while views:
                n = os.writev(fd, views[:_IOV_MAX])
                while views and n >= len(views[0]):
                    n -= len(views[0])
                    views.pop(0)
                if n:
                    views[0] = views[0][n:]
        finally:
            for v in views:
                v.release()
        f.truncate()                           # (at the OS position: the file is unbuffered)
        self._pos += total - (TAIL_LEN if keep_tail else 0)


# ----------------------------------------------------------------------------- repair


def _scan(buf):
    """Scan an MCAP data section; returns (state, cut position, pending chunk info, closed?).

    Reads schemas, channels and chunks (with their message-index records) as long as records
    are complete; stops at DataEnd/Footer or at the first torn record.
    """
    state = _State()
    ids_to_topic = {}
    schema_by_id = {}
    pos = len(MAGIC)
    pending = None    # last chunk: dict(start, end, t0, t1, msgs, data_len, idx)
    good = pos
    closed = False

    def finish_pending():
        nonlocal pending
        if pending is not None and set(pending['idx']) == set(pending['msgs']):
            offset_map = b''.join(_u16(c) + _u64(o) for c, o in sorted(pending['idx'].items()))
            state.chunk_indexes.append(
                _u64(pending['t0']) + _u64(pending['t1']) + _u64(pending['start'])
                + _u64(pending['end'] - pending['start']) + _u32(len(offset_map)) + offset_map
                + _u64(pending['idx_end'] - pending['end']) + _str('')
                + _u64(pending['data_len']) + _u64(pending['data_len']))
            pending = None
            return True
        return pending is None

    while pos + 9 <= len(buf):
        op = buf[pos]
        (length,) = struct.unpack_from('<Q', buf, pos + 1)
        end = pos + 9 + length
        if end > len(buf):
            break
        body = buf[pos + 9:end]
        if op in (OP_DATA_END, OP_FOOTER):
            closed = op == OP_DATA_END and _closed_footer(buf)
            break
        if op == OP_MESSAGE_INDEX and pending is not None:
            (cid,) = struct.unpack_from('<H', body, 0)
            pending['idx'][cid] = pos
            pending['idx_end'] = end
            if set(pending['idx']) == set(pending['msgs']):
                good = end
            pos = end
            continue
        if not finish_pending():
            break    # the previous chunk's indexes are incomplete: cut after that chunk
        if op == OP_SCHEMA:
            sid, = struct.unpack_from('<H', body, 0)
            name, p = _read_str(body, 2)
            enc, p = _read_str(body, p)
            (n,) = struct.unpack_from('<I', body, p)
            text = bytes(body[p + 4:p + 4 + n]).decode()
            schema_by_id[sid] = name
            state.schemas[name] = (sid, enc, text, '')
        elif op == OP_CHANNEL:
            cid, sid = struct.unpack_from('<HH', body, 0)
            topic, _ = _read_str(body, 4)
            state.channels[topic] = (cid, sid, schema_by_id.get(sid, ''), '[]')
            state.counts[cid] = 0
            ids_to_topic[cid] = topic
        elif op == OP_CHUNK:
            t0, t1, size, crc = struct.unpack_from('<QQQI', body, 0)
            comp, p = _read_str(body, 28)
            (clen,) = struct.unpack_from('<Q', body, p)
            data = bytes(body[p + 8:p + 8 + clen])
            if comp or clen != size or zlib.crc32(data) != crc:
                break
            msgs = _chunk_messages(data)
            for cid, entries in msgs.items():
                state.counts[cid] = state.counts.get(cid, 0) + len(entries)
                state.start = min(state.start, min(e[0] for e in entries))
                state.end = max(state.end, max(e[0] for e in entries))
            pending = {'start': pos, 'end': end, 't0': t0, 't1': t1, 'msgs': msgs,
                       'data_len': size, 'idx': {}, 'idx_end': end}
            if not msgs:
                finish_pending()
        good = end if pending is None else pending['end']
        pos = end
    incomplete = None
    if pending is not None and not finish_pending():
        incomplete = pending
        good = pending['end']
    return state, good, incomplete, closed


def _closed_footer(buf):
    """True if ``buf`` ends with a footer whose summary_start is set (a closed file)."""
    if len(buf) < TAIL_LEN or bytes(buf[-8:]) != MAGIC:
        return False
    (summary_start,) = struct.unpack_from('<Q', buf, len(buf) - 8 - 20)
    return summary_start != 0


def _read_str(body, p):
    (n,) = struct.unpack_from('<I', body, p)
    return bytes(body[p + 4:p + 4 + n]).decode(), p + 4 + n


def _chunk_messages(data):
    """Channel id -> [(log time, offset)] of the message records in uncompressed chunk data."""
    msgs = {}
    pos = 0
    while pos + 9 <= len(data):
        op = data[pos]
        (length,) = struct.unpack_from('<Q', data, pos + 1)
        if op == OP_MESSAGE:
            cid, _seq, ts = struct.unpack_from('<HIQ', data, pos + 9)
            msgs.setdefault(cid, []).append((ts, pos))
        pos += 9 + length
    return msgs


def needs_repair(path):
    """True if the bag at ``path`` was not closed (killed recorder): no indexed footer."""
    bag = pathlib.Path(path)
    files = sorted(bag.glob('*.mcap')) if bag.is_dir() else [bag]
    if not files:
        return False
    for f in files:
        with open(f, 'rb') as fh:
            size = fh.seek(0, 2)
            if size < len(MAGIC) + TAIL_LEN:
                return True
            fh.seek(size - TAIL_LEN)
            if not _closed_footer(fh.read()):
                return True
    return not (bag / 'metadata.yaml').is_file() if bag.is_dir() else False


def repair(path):
    """Finish a bag whose recorder died: cut torn data, write index, footer and metadata.yaml.

    ``path`` is the bag directory. Returns a dict ``{'repaired': bool, 'counts': {topic: n},
    'truncated_bytes': n}``. A bag that was closed cleanly is left untouched
    (``repaired: False``). Type hashes are recomputed from the embedded definitions' types.
    """
    bag = pathlib.Path(path)
    files = sorted(bag.glob('*.mcap'))
    if len(files) != 1:
        raise ValueError(f'{bag}: expected one .mcap file, found {len(files)}')
    mcap = files[0]
    buf = memoryview(mcap.read_bytes())
    if len(buf) < len(MAGIC) or bytes(buf[:len(MAGIC)]) != MAGIC:
        raise ValueError(f'{mcap}: not an MCAP file')
    state, good, incomplete, closed = _scan(buf)
    if closed and (bag / 'metadata.yaml').is_file():
        return {'repaired': False, 'counts': state.topic_counts(), 'truncated_bytes': 0}
    if closed:
        # Closed file without metadata.yaml: regenerate it from the summary-less scan.
        _fill_hashes(state)
        _write_metadata_yaml(bag, state, mcap.name)
        return {'repaired': True, 'counts': state.topic_counts(), 'truncated_bytes': 0}
    extra = b''
    if incomplete is not None:
        # A complete chunk whose message indexes were torn: write them again after it.
        data = bytes(buf[incomplete['start']:incomplete['end']])
        extra = _reindex_chunk(state, incomplete, data)
    if len(MAGIC) + 9 > good:
        raise ValueError(f'{mcap}: no complete header record; nothing to recover')
    truncated = len(buf) - good
    del buf
    _fill_hashes(state)
    with open(mcap, 'r+b') as fh:
        fh.seek(good)
        fh.write(extra)
        fh.truncate()
        fh.write(_summary_blob(state, good + len(extra), mcap.name))
    _write_metadata_yaml(bag, state, mcap.name)
    return {'repaired': True, 'counts': state.topic_counts(), 'truncated_bytes': truncated}


def _reindex_chunk(state, chunk, record):
    """Message-index records for a chunk already on disk; appends its ChunkIndex to ``state``."""
    parts = []
    offsets = {}
    pos = chunk['end']
    for cid in sorted(chunk['msgs']):
        entries = chunk['msgs'][cid]
        rec = _record(OP_MESSAGE_INDEX, _u16(cid) + _u32(16 * len(entries))
                      + b''.join(_u64(ts) + _u64(off) for ts, off in sorted(entries)))
        offsets[cid] = pos
        pos += len(rec)
        parts.append(rec)
    offset_map = b''.join(_u16(c) + _u64(o) for c, o in offsets.items())
    state.chunk_indexes.append(
        _u64(chunk['t0']) + _u64(chunk['t1']) + _u64(chunk['start'])
        + _u64(len(record)) + _u32(len(offset_map)) + offset_map
        + _u64(pos - chunk['end']) + _str('') + _u64(chunk['data_len'])
        + _u64(chunk['data_len']))
    return b''.join(parts)


def register_msgdef(typestore, msgtype, text):
    """Register the types of an embedded ``ros2msg`` definition (with its dependency blocks).

    ``text`` is what a bag's schema holds: the main definition, then blocks separated by a line
    of 80 ``=`` and headed ``MSG: pkg/Name``. Types already in ``typestore`` are kept.
    """
    from rosbags.typesys import get_types_from_msg
    for block in text.split('=' * 80 + '\n'):
        name = msgtype
        if block.startswith('MSG: '):
            header, _, block = block.partition('\n')
            name = header[5:].strip()
            if name.count('/') == 1:
                pkg, typ = name.split('/')
                name = f'{pkg}/msg/{typ}'
        if name not in typestore.fielddefs:
            typestore.register(get_types_from_msg(block, name))
    return typestore


def _fill_hashes(state):
    """Recompute RIHS01 hashes of the schemas read back from a file (for metadata.yaml)."""
    typestore = make_typestore()
    for name, (sid, enc, text, rihs) in list(state.schemas.items()):
        if rihs:
            continue
        try:
            register_msgdef(typestore, name, text)
            rihs = typestore.hash_rihs01(name)
        except Exception:  # noqa: BLE001 (an unparsable schema only loses its hash)
            rihs = ''
        state.schemas[name] = (sid, enc, text, rihs)
