"""Repair of a bag whose recorder died: cut torn data, write the index and metadata.yaml.

A SIGKILLed :class:`trt_bringup.recorder.BagWriter` leaves an ``.mcap`` that ends with a
provisional tail (readable as it is) or, if the kill landed inside a write, a torn one.
:func:`repair` (run by ``trt plot`` / :func:`trt_bringup.bagio.open_bag`) scans the data
section, keeps every complete chunk (CRC checked, zstd chunks decompressed), re-indexes a
chunk whose message indexes were torn, cuts the rest, and writes the summary and a
``metadata.yaml`` that agrees with it: the bag becomes what a clean close would have left,
minus the lost messages. :func:`needs_repair` says whether a bag needs it (no indexed footer,
no metadata.yaml, or a metadata.yaml whose message count disagrees with the file's summary).
No rclpy.
"""

from __future__ import annotations

import pathlib
import struct
import zlib
from typing import TYPE_CHECKING

from trt_bringup.bag_metadata import BagState, write_metadata_yaml
from trt_bringup.msgdefs import make_typestore, register_msgdef
from trt_bringup.recorder import (
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_SCHEMA,
    TAIL_LEN,
    _record,
    _str,
    _summary_blob,
    _u16,
    _u32,
    _u64,
    zstd_module,
)

if TYPE_CHECKING:
    import os


def _scan(buf: bytes | memoryview) -> tuple:
    """Scan an MCAP data section; returns (state, cut position, pending chunk info, closed?).

    Reads schemas, channels and chunks (with their message-index records) as long as records
    are complete; stops at DataEnd/Footer or at the first torn record.
    """
    state = BagState()
    ids_to_topic = {}
    schema_by_id = {}
    pos = len(MAGIC)
    pending = None    # last chunk: dict(start, end, t0, t1, msgs, data_len, idx)
    good = pos
    closed = False

    def finish_pending() -> bool:
        nonlocal pending
        if pending is not None and set(pending['idx']) == set(pending['msgs']):
            offset_map = b''.join(_u16(c) + _u64(o) for c, o in sorted(pending['idx'].items()))
            state.chunk_indexes.append(
                _u64(pending['t0']) + _u64(pending['t1']) + _u64(pending['start'])
                + _u64(pending['end'] - pending['start']) + _u32(len(offset_map)) + offset_map
                + _u64(pending['idx_end'] - pending['end']) + _str(pending['compression'])
                + _u64(pending['stored_len']) + _u64(pending['data_len']))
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
            topic, p = _read_str(body, 4)
            _encoding, p = _read_str(body, p)
            state.channels[topic] = (cid, sid, schema_by_id.get(sid, ''),
                                     _channel_qos(_read_strmap(body, p)))
            state.counts[cid] = 0
            ids_to_topic[cid] = topic
        elif op == OP_CHUNK:
            t0, t1, size, crc = struct.unpack_from('<QQQI', body, 0)
            comp, p = _read_str(body, 28)
            (clen,) = struct.unpack_from('<Q', body, p)
            data = _chunk_data(comp, bytes(body[p + 8:p + 8 + clen]), size, crc)
            if data is None:
                break
            msgs = _chunk_messages(data)
            for cid, entries in msgs.items():
                state.counts[cid] = state.counts.get(cid, 0) + len(entries)
                state.start = min(state.start, min(e[0] for e in entries))
                state.end = max(state.end, max(e[0] for e in entries))
            pending = {'start': pos, 'end': end, 't0': t0, 't1': t1, 'msgs': msgs,
                       'data_len': size, 'stored_len': clen, 'compression': comp, 'idx': {},
                       'idx_end': end}
            if not msgs:
                finish_pending()
        good = end if pending is None else pending['end']
        pos = end
    incomplete = None
    if pending is not None and not finish_pending():
        incomplete = pending
        good = pending['end']
    return state, good, incomplete, closed


def _closed_footer(buf: bytes) -> bool:
    """True if ``buf`` ends with a footer whose summary_start is set (a closed file)."""
    if len(buf) < TAIL_LEN or bytes(buf[-8:]) != MAGIC:
        return False
    (summary_start,) = struct.unpack_from('<Q', buf, len(buf) - 8 - 20)
    return summary_start != 0


def _read_str(body: bytes | memoryview, p: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', body, p)
    return bytes(body[p + 4:p + 4 + n]).decode(), p + 4 + n


def _chunk_data(compression: str, data: bytes | memoryview, size: int,
                crc: int) -> bytes | memoryview | None:
    """A chunk's records (decompressed), or None if it is torn or of an unknown compression."""
    if compression == 'zstd':
        try:
            data = zstd_module().decompress(data)
        except Exception:  # a torn or corrupt frame: the chunk is not kept
            return None
    elif compression:
        return None
    if len(data) != size or zlib.crc32(data) != crc:
        return None
    return data


def _read_strmap(body: bytes | memoryview, p: int) -> tuple[dict[str, str], int]:
    """A ``map<string, string>`` at ``p`` of a record body."""
    (n,) = struct.unpack_from('<I', body, p)
    end, p, out = p + 4 + n, p + 4, {}
    while p < end:
        key, p = _read_str(body, p)
        out[key], p = _read_str(body, p)
    return out


def _channel_qos(metadata: dict[str, str]) -> list:
    """The offered QoS profiles (list of dicts) in a channel's metadata; [] if unreadable."""
    import yaml

    try:
        qos = yaml.safe_load(metadata.get('offered_qos_profiles', '') or '[]')
    except yaml.YAMLError:
        return []
    return qos if isinstance(qos, list) else []


def _chunk_messages(data: bytes | memoryview) -> dict[int, list]:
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


def needs_repair(path: pathlib.Path) -> bool:
    """True if the bag at ``path`` was not closed (killed recorder) or disagrees with itself.

    Not closed: no indexed footer. Disagrees: no metadata.yaml, or one whose message count is
    not the file's (its close was cut short between the two).
    """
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
    return not _metadata_agrees(bag, files[0]) if bag.is_dir() else False


def _metadata_agrees(bag: pathlib.Path, mcap: pathlib.Path) -> bool:
    """True if ``bag/metadata.yaml`` exists and counts the messages the closed ``mcap`` does."""
    import yaml
    from mcap.reader import make_reader

    meta = bag / 'metadata.yaml'
    if not meta.is_file():
        return False
    try:
        info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
        with open(mcap, 'rb') as fh:
            stats = make_reader(fh).get_summary().statistics
    except Exception:  # unreadable metadata or summary: not in agreement
        return False
    return stats is not None and int(info.get('message_count', -1)) == stats.message_count


def repair(path: str | os.PathLike) -> dict:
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
    if closed and _metadata_agrees(bag, mcap):
        return {'repaired': False, 'counts': state.topic_counts(), 'truncated_bytes': 0}
    if closed:
        # A closed file without a metadata.yaml that agrees: regenerate it from the scan.
        _fill_hashes(state)
        write_metadata_yaml(bag, state, mcap.name)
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
    write_metadata_yaml(bag, state, mcap.name)
    return {'repaired': True, 'counts': state.topic_counts(), 'truncated_bytes': truncated}


def _reindex_chunk(state: BagState, chunk: tuple, record: bytes | memoryview) -> bytes:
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
        + _u64(pos - chunk['end']) + _str(chunk['compression']) + _u64(chunk['stored_len'])
        + _u64(chunk['data_len']))
    return b''.join(parts)


def _fill_hashes(state: BagState) -> None:
    """Recompute RIHS01 hashes of the schemas read back from a file (for metadata.yaml)."""
    typestore = make_typestore()
    for name, (sid, enc, text, rihs) in list(state.schemas.items()):
        if rihs:
            continue
        try:
            register_msgdef(typestore, name, text)
            rihs = typestore.hash_rihs01(name)
        except Exception:  # an unparsable schema only loses its hash
            rihs = ''
        state.schemas[name] = (sid, enc, text, rihs)
