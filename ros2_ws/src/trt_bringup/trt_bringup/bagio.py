"""Read rosbag2 bags (ours or any other, e.g. recorded through the bridge) into numpy series.

No rclpy: messages are decoded with the definitions embedded in the bag (so a bag with types
this installation does not have still decodes), many at a time as numpy columns
(:mod:`trt_common.cdr_columns`; a whole read took 7 to 9 times less than decoding one by one,
``benchmarks/bench_bagio.py``), or one by one with the rosbags typestore where their layout
changes from message to message. Every numeric field is
flattened into a column named by its path (``position.x``, ``euler.z``, ``thrust`` as an N x 3
array, ...); strings, and sequences whose length changes, are skipped.

Time base of a series: the header stamp when the message type has a header and the stamps are
set (the time the data refers to), otherwise the bag log time (receive time). Wall-clock bags
(times after 1973, i.e. > 1e8 s) are shifted so the first message is at t = 0; sim-time bags keep
their sim time.

``trajectory.csv``: ground truth at 100 Hz by *linear interpolation* (``numpy.interp``) of every
column onto ``t = k / 100`` inside the recorded span; angles are unwrapped before and wrapped to
(-pi, pi] after interpolating, so a yaw crossing +-pi does not sweep through 0.
"""

from __future__ import annotations

import dataclasses
import pathlib
from typing import TYPE_CHECKING

import numpy as np

from trt_bringup.bag_repair import needs_repair, repair
from trt_bringup.msgdefs import make_typestore, register_msgdef
from trt_common import cdr_columns

if TYPE_CHECKING:
    import os
    from collections.abc import Iterable, Iterator

    from rosbags.typesys.store import Typestore

CSV_HEADER = 't,x,y,z,roll,pitch,yaw,p,q,r,F1,F2,F3,a1,a2,a3'
GROUND_TRUTH = '/trt/ground_truth'
WALL_CLOCK_THRESHOLD_S = 1e8


@dataclasses.dataclass
class Series:
    """One topic's messages as columns: ``t`` [s] and ``fields`` (name -> array, first axis N)."""

    topic: str
    msgtype: str
    t: np.ndarray
    log_t: np.ndarray
    fields: dict

    def __len__(self) -> int:
        return len(self.t)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.fields[key]

    def __contains__(self, key: str) -> bool:
        return key in self.fields


def open_bag(path: pathlib.Path, auto_repair: bool = True) -> pathlib.Path:
    """Check ``path`` is a bag directory (or ``.mcap``); repair it if its recorder was killed.

    Returns the path to read. ``ValueError`` with a clear message if it is missing or not a bag.
    """
    path = pathlib.Path(path)
    if not path.exists():
        raise ValueError(f'bag {path} does not exist')
    if path.is_dir():
        if not list(path.glob('*.mcap')) and not list(path.glob('*.db3')):
            raise ValueError(f'{path} is not a rosbag2 bag: no .mcap or .db3 file in it')
    elif path.suffix not in ('.mcap', '.db3'):
        raise ValueError(f'{path} is not a rosbag2 bag directory or .mcap file')
    if auto_repair and path.is_dir() and list(path.glob('*.mcap')) and needs_repair(path):
        repair(path)
    return path


def read_bag(path: str | os.PathLike, topics: Iterable[str] | None = None,
             auto_repair: bool = True, columns: bool = True) -> dict[str, Series]:
    """Read a bag into ``{topic: Series}``; ``topics`` (names) limits what is decoded.

    Messages are decoded a batch at a time as numpy columns (:mod:`trt_common.cdr_columns`),
    or one by one with rosbags where a batch's messages do not share one layout (a string or
    sequence whose length changes); both give the same columns. ``columns=False``: every
    message one by one (for comparison). Message counts of all topics without decoding:
    :func:`bag_info`. The whole bag in memory: for a long flight use :func:`iter_bag`.
    """
    parts = {}
    types = {}
    for chunk in iter_bag(path, topics, auto_repair, columns, max_bytes=BATCH_BYTES_READ):
        parts.setdefault(chunk.topic, []).append(chunk)
        types[chunk.topic] = chunk.msgtype
    return {topic: _concat(types[topic], chunks) for topic, chunks in parts.items()}


#: Bytes of raw messages (all topics together) decoded per batch by :func:`iter_bag`: what
#: bounds the memory of a streamed read (the decoded columns take about as much again).
BATCH_BYTES = 8 << 20
#: The same for :func:`read_bag`, which keeps everything anyway (fewer, larger batches).
BATCH_BYTES_READ = 64 << 20
#: What a pending message costs besides its bytes (its list entries), for the batch size.
MESSAGE_BYTES = 64


def iter_bag(path: pathlib.Path, topics: tuple | None = None, auto_repair: bool = True,
             columns: bool = True, max_bytes: int | None = None) -> Iterator[Series]:
    """The bag's messages as a stream of :class:`Series` chunks, in the bag's order.

    Raw messages are gathered until ``max_bytes`` of them (all topics together; default
    :data:`BATCH_BYTES`) are pending,
    then every pending topic is decoded and yielded as one chunk (a chunk per topic per
    batch; a topic's chunks are in its order, and a chunk's messages were written before
    those of the next batch), so the memory does not grow with the bag. Each topic of
    ``topics`` present in the bag yields at least one chunk (empty if it has no messages).
    Wall-clock bags are shifted to start at 0 by the earliest time of the first batch (see
    the module docstring). ``ValueError`` if the bag cannot be read.
    """
    from rosbags.rosbag2 import Reader
    max_bytes = BATCH_BYTES if max_bytes is None else max_bytes
    path = open_bag(path, auto_repair)
    typestore = make_typestore()
    topic_types = {}
    pending = {}            # topic -> ([msgtype], [raw], [log_ns]) of each message not decoded
    yielded = set()
    state = {'offset': None}

    def flush() -> list:
        chunks = []
        for topic, entry in pending.items():
            if entry[1] or (topic not in yielded and final):
                part = _decode_batch(typestore, *entry, columns=columns)
                chunks.append(_series(topic, topic_types[topic], part))
                pending[topic] = ([], [], [])
                yielded.add(topic)
        if state['offset'] is None:
            starts = [c.t[0] for c in chunks if len(c)]
            first = min(starts) if starts else 0.0
            state['offset'] = first if first > WALL_CLOCK_THRESHOLD_S else 0.0
        for c in chunks:
            if state['offset']:
                c.t = c.t - state['offset']
                c.log_t = c.log_t - state['offset']
        return chunks

    final = False
    try:
        with Reader(path) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for conn in conns:
                if conn.msgtype not in typestore.fielddefs and conn.msgdef.data:
                    register_msgdef(typestore, conn.msgtype, conn.msgdef.data)
                topic_types[conn.topic] = conn.msgtype
                pending[conn.topic] = ([], [], [])
            size = 0
            for conn, log_ns, raw in reader.messages(connections=conns) if conns else ():
                entry = pending[conn.topic]
                entry[0].append(conn.msgtype)
                entry[1].append(raw)
                entry[2].append(log_ns)
                size += len(raw) + MESSAGE_BYTES
                if size >= max_bytes:
                    yield from flush()
                    size = 0
            final = True
            yield from flush()
    except Exception as exc:
        if isinstance(exc, ValueError):
            raise
        raise ValueError(f'cannot read bag {path}: {exc}') from exc


def _concat(msgtype: str, chunks: list[Series]) -> Series:
    """One :class:`Series` from a topic's chunks (columns that stack in every chunk)."""
    if len(chunks) == 1:
        return chunks[0]
    parts = [(c.log_t, c.t, c.fields) for c in chunks]
    t = np.concatenate([c.t for c in chunks])
    log_t = np.concatenate([c.log_t for c in chunks])
    fields = {}
    for key in parts[0][2]:
        arrays = [p[2].get(key) for p in parts]
        if any(a is None for a in arrays) or len({a.shape[1:] for a in arrays}) != 1:
            continue
        if {a.dtype for a in arrays} == {np.dtype(np.int64), np.dtype(np.uint64)}:
            arrays = [a.astype(np.uint64) for a in arrays]   # a uint64 field: one dtype
        fields[key] = np.concatenate(arrays)
    return Series(chunks[0].topic, msgtype, t, log_t, fields)


def _decode_batch(typestore: Typestore, msgtypes: list, raws: list, logs: list,
                  columns: bool = True) -> tuple:
    """One batch of a topic's messages: ``(log_ns, stamps or None, {key: array or None})``.

    ``msgtypes``: each message's type. A column is None where the batch's values do not stack
    (shapes differ, or a field only some messages have). ``columns=False``: one by one.
    """
    log_ns = np.asarray(logs, dtype=np.int64)
    msgtype = (msgtypes[0] if columns and raws and msgtypes.count(msgtypes[0]) == len(msgtypes)
               else None)
    cols = _columns(typestore, msgtype, raws) if msgtype is not None else None
    if cols is not None:
        sec, nsec = cols.get('header.stamp.sec'), cols.get('header.stamp.nanosec')
        has_header = 'header' in dict(typestore.fielddefs[msgtype][1])
        stamps = sec * 1_000_000_000 + nsec if has_header and sec is not None else None
        return log_ns, stamps, cols
    stamps, values = [], {}
    for raw, msgtype in zip(raws, msgtypes):
        stamps.append(_flatten_raw(typestore, raw, msgtype, values))
    if any(s is None for s in stamps):
        stamps = None
    return log_ns, (np.asarray(stamps, dtype=np.int64) if stamps is not None else None), {
        key: cdr_columns.stack(v) if len(v) == len(raws) else None
        for key, v in values.items()}


def _flatten_raw(typestore: Typestore, raw: bytes, msgtype: str, values: dict) -> int:
    """Decode one message with rosbags into ``values`` (``cdr_columns.flatten``); stamp [ns]."""
    msg = typestore.deserialize_cdr(raw, msgtype)
    cdr_columns.flatten(msg, '', values)
    header = getattr(msg, 'header', None)
    if header is None or not hasattr(header, 'stamp'):
        return None
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _columns(typestore: Typestore, msgtype: str, raws: list[bytes]) -> dict[str, np.ndarray]:
    """``cdr_columns.decode`` of ``raws``, or None where it cannot or where rosbags disagrees.

    The first and the last message are decoded with rosbags too, as a check on the layout.
    The others are not: a string in one of them that rosbags would refuse (not UTF-8, no NUL)
    does not stop the read, as strings are not columns.
    """
    try:
        cols = cdr_columns.decode(typestore.fielddefs, msgtype, raws)
    except cdr_columns.Unsupported:
        return None
    for i in {0, len(raws) - 1}:
        values = {}
        _flatten_raw(typestore, raws[i], msgtype, values)
        if values.keys() != cols.keys() or not all(
                np.array_equal(cols[k][i], v[0], equal_nan=True) for k, v in values.items()):
            return None
    return cols


def _series(topic: str, msgtype: str, part: tuple) -> Series:
    """A :class:`Series` from one decoded batch (:func:`_decode_batch`); columns that stack."""
    log_ns, stamps, cols = part
    log_t = log_ns * 1e-9
    t = stamps * 1e-9 if stamps is not None and stamps.any() else log_t.copy()
    fields = {k: v for k, v in cols.items() if v is not None and len(v) == len(t)}
    return Series(topic, msgtype, t, log_t, fields)


def bag_info(path: pathlib.Path, auto_repair: bool = True) -> dict:
    """Topics of a bag without decoding: ``{'topics': {topic: {'type', 'count'}}, ...}``."""
    from rosbags.rosbag2 import Reader
    path = open_bag(path, auto_repair)
    try:
        with Reader(path) as reader:
            counts = {}
            for c in reader.connections:
                entry = counts.setdefault(c.topic, {'type': c.msgtype, 'count': 0})
                entry['count'] += c.msgcount
            return {'topics': counts, 'message_count': reader.message_count,
                    'duration_s': reader.duration * 1e-9}
    except Exception as exc:
        raise ValueError(f'cannot read bag {path}: {exc}') from exc


def _wrap(a: np.ndarray) -> np.ndarray:
    """Wrap angles [rad] to (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


#: ``trajectory.csv`` columns that are angles (unwrapped before interpolating, wrapped after).
ANGLE_COLUMNS = (4, 5, 6)


class Resampler:
    """Ground truth (``/trt/ground_truth`` chunks) to the ``trajectory.csv`` rows, streamed.

    :meth:`add` takes one :class:`Series` chunk of trt_msgs/VehicleState and returns the rows
    (N x 16, CSV column order) of the ``t = k / rate_hz`` grid points it completes; call
    :meth:`finish` for the last one. Linear interpolation between consecutive samples (the
    one before a chunk is kept), angles unwrapped across chunks. A chunk is sorted by time
    and samples not after the last one seen are dropped (a repeated stamp keeps its first).
    """

    def __init__(self, rate_hz: float = 100.0) -> None:
        self.rate_hz = float(rate_hz)
        self._prev = None        # the last sample: t and the 15 values, angles unwrapped
        self._next_k = None
        self.rows = 0

    def _columns(self, series: Series) -> np.ndarray:
        t = np.asarray(series.t, dtype=float)
        order = np.argsort(t, kind='stable')

        def col(key: str) -> np.ndarray:
            return np.asarray(series[key], dtype=float)[order]

        thrust, tilt = col('thrust'), col('tilt')
        values = np.column_stack(
            [t[order], col('position.x'), col('position.y'), col('position.z'),
             col('euler.x'), col('euler.y'), col('euler.z'),
             col('angular_velocity.x'), col('angular_velocity.y'), col('angular_velocity.z'),
             thrust[:, 0], thrust[:, 1], thrust[:, 2], tilt[:, 0], tilt[:, 1], tilt[:, 2]])
        keep = np.concatenate([[True], np.diff(values[:, 0]) > 0]) if len(values) else []
        values = values[keep]
        if self._prev is not None:
            values = values[values[:, 0] > self._prev[0]]
        return values

    def add(self, series: Series) -> np.ndarray:
        """Rows of the grid points up to this chunk's last sample (none if it adds no time)."""
        values = self._columns(series)
        if not len(values):
            return np.empty((0, 16))
        if self._prev is None:
            self._next_k = int(np.ceil(values[0, 0] * self.rate_hz - 1e-9))
        else:                                  # the kept sample first: angles unwrap from it
            values = np.vstack([self._prev, values])
        for i in ANGLE_COLUMNS:
            values[:, i] = np.unwrap(values[:, i])
        k_end = int(np.floor(values[-1, 0] * self.rate_hz))
        if k_end / self.rate_hz > values[-1, 0]:
            k_end -= 1
        rows = self._rows(values, self._next_k, k_end)
        self._prev = values[-1].copy()
        return rows

    def finish(self) -> np.ndarray:
        """The grid point at the end, if the last sample is within 1e-9 of one."""
        if self._prev is None:
            return np.empty((0, 16))
        k_end = int(np.floor(self._prev[0] * self.rate_hz + 1e-9))
        return self._rows(self._prev[None, :], self._next_k, k_end)

    def _rows(self, values: np.ndarray, k0: int, k1: int) -> np.ndarray:
        if k1 < k0:
            return np.empty((0, 16))
        grid = np.arange(k0, k1 + 1) / self.rate_hz
        out = np.empty((len(grid), 16))
        out[:, 0] = grid
        for i in range(1, 16):
            out[:, i] = np.interp(grid, values[:, 0], values[:, i])
        for i in ANGLE_COLUMNS:
            out[:, i] = _wrap(out[:, i])
        self._next_k = k1 + 1
        self.rows += len(out)
        return out


def trajectory(series: Series, rate_hz: float = 100.0) -> np.ndarray:
    """Ground truth resampled at ``rate_hz`` [Hz]: (N x 16) array in the CSV column order.

    ``series`` is the ``/trt/ground_truth`` :class:`Series` (trt_msgs/VehicleState). Columns:
    t [s], x y z [m, world z up], roll pitch yaw [rad, eq. 3.2], p q r [rad/s], F1..F3 [N],
    a1..a3 [rad]. Linear interpolation onto ``t = k / rate_hz`` within the recorded span
    (:class:`Resampler` on the whole series).
    """
    if series is None or len(series) == 0:
        raise ValueError('no ground truth (/trt/ground_truth) in the bag')
    resampler = Resampler(rate_hz)
    return np.vstack([resampler.add(series), resampler.finish()])


class TrajectoryCsv:
    """``trajectory.csv`` (header :data:`CSV_HEADER`) written as rows come (:class:`Resampler`).

    The file is created with the first rows (none: no file); :meth:`close` when done.
    """

    def __init__(self, path: pathlib.Path) -> None:
        self.path = pathlib.Path(path)
        self.rows = 0
        self._fh = None

    def write(self, rows: np.ndarray) -> None:
        """Append rows (N x 16)."""
        if not len(rows):
            return
        if self._fh is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, 'w')  # noqa: SIM115 (closed by close())
            self._fh.write(CSV_HEADER + '\n')
        np.savetxt(self._fh, rows, delimiter=',', fmt='%.9g')
        self.rows += len(rows)

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def write_trajectory_csv(series: Series, path: str | os.PathLike, rate_hz: float = 100.0) -> int:
    """Write ``trajectory.csv`` (header :data:`CSV_HEADER`) from ground truth; returns rows."""
    out = TrajectoryCsv(path)
    try:
        out.write(trajectory(series, rate_hz))
    finally:
        out.close()
    return out.rows


def _file_size(n: int) -> str:
    """rosbag2's size text: ``16.0 MiB``."""
    for unit in ('B', 'KiB', 'MiB', 'GiB', 'TiB'):
        if n < 1024 or unit == 'TiB':
            return f'{n} B' if unit == 'B' else f'{n:.1f} {unit}'
        n /= 1024.0
    return ''


def _stamp_text(ns: int) -> str:
    """rosbag2's time text: ``Jan  1 1970 00:00:40.003 (40.003000000)`` (local time)."""
    import time as _time

    sec, nsec = divmod(int(ns), 1_000_000_000)
    day = _time.strftime('%b %e %Y %H:%M:%S', _time.localtime(sec))
    return f'{day}.{nsec // 1_000_000:03d} ({sec}.{nsec:09d})'


def info_text(path: str | os.PathLike) -> str:
    """``ros2 bag info`` of a bag in rosbag2's layout (Files, Bag size, ..., Topic information).

    Counts and times from the bag's index (repaired first if its recorder was killed).
    """
    from rosbags.rosbag2 import Reader
    path = open_bag(path)
    try:
        with Reader(path) as reader:
            files = sorted(pathlib.Path(path).glob('*.mcap')) if path.is_dir() else [path]
            start, end = (reader.start_time, reader.end_time) if reader.message_count else (0, 0)
            topics = {}
            for c in reader.connections:
                entry = topics.setdefault(c.topic, [c.msgtype, 0])
                entry[1] += c.msgcount
            distro = getattr(reader, 'ros_distro', None) or 'jazzy'
    except Exception as exc:
        raise ValueError(f'cannot read bag {path}: {exc}') from exc
    pad = ' ' * 19
    lines = ['', 'Files:             ' + ('\n' + pad).join(f.name for f in files),
             f'Bag size:          {_file_size(sum(f.stat().st_size for f in files))}',
             'Storage id:        mcap', f'ROS Distro:        {distro}',
             f'Duration:          {(end - start) * 1e-9:.3f}s',
             f'Start:             {_stamp_text(start)}',
             f'End:               {_stamp_text(end)}',
             f'Messages:          {sum(n for _t, n in topics.values())}']
    rows = [f'Topic: {t} | Type: {typ} | Count: {n} | Serialization Format: cdr'
            for t, (typ, n) in topics.items()]
    lines.append('Topic information: ' + ('\n' + pad).join(rows))
    lines += ['Service:           0', 'Service information: ']
    return '\n'.join(lines)
