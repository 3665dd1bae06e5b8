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

import dataclasses
import pathlib

import numpy as np

from trt_bringup.bag_repair import needs_repair, repair
from trt_bringup.msgdefs import make_typestore, register_msgdef
from trt_common import cdr_columns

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

    def __len__(self):
        return len(self.t)

    def __getitem__(self, key):
        return self.fields[key]

    def __contains__(self, key):
        return key in self.fields


def open_bag(path, auto_repair=True):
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


def read_bag(path, topics=None, auto_repair=True, columns=True):
    """Read a bag into ``{topic: Series}``; ``topics`` (names) limits what is decoded.

    Messages are decoded :data:`BATCH` at a time as numpy columns
    (:mod:`trt_common.cdr_columns`), or one by one with rosbags where a batch's messages do
    not share one layout (a string or sequence whose length changes); both give the same
    columns. ``columns=False``: every message one by one (for comparison). Message counts of
    all topics without decoding: :func:`bag_info`.
    """
    from rosbags.rosbag2 import Reader
    path = open_bag(path, auto_repair)
    typestore = make_typestore()
    topic_types = {}
    batches = {}            # topic -> [_decode_batch(...)] of its decoded batches, in order
    pending = {}            # topic -> ([msgtype], [raw], [log_ns]) of each message not decoded
    try:
        with Reader(path) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for conn in conns:
                if conn.msgtype not in typestore.fielddefs and conn.msgdef.data:
                    register_msgdef(typestore, conn.msgtype, conn.msgdef.data)
                topic_types[conn.topic] = conn.msgtype
                pending[conn.topic] = ([], [], [])
            for conn, log_ns, raw in reader.messages(connections=conns) if conns else ():
                entry = pending[conn.topic]
                entry[0].append(conn.msgtype)
                entry[1].append(raw)
                entry[2].append(log_ns)
                if len(entry[1]) >= BATCH:
                    batches.setdefault(conn.topic, []).append(
                        _decode_batch(typestore, *entry, columns=columns))
                    pending[conn.topic] = ([], [], [])
            for topic, entry in pending.items():
                if entry[1] or topic not in batches:
                    batches.setdefault(topic, []).append(
                        _decode_batch(typestore, *entry, columns=columns))
    except Exception as exc:
        if isinstance(exc, ValueError):
            raise
        raise ValueError(f'cannot read bag {path}: {exc}') from exc
    out = {topic: _series(topic, topic_types[topic], parts) for topic, parts in batches.items()}
    starts = [s.t[0] for s in out.values() if len(s)]
    offset = min(starts) if starts and min(starts) > WALL_CLOCK_THRESHOLD_S else 0.0
    if offset:
        for s in out.values():
            s.t = s.t - offset
            s.log_t = s.log_t - offset
    return out


#: Messages of one topic decoded together by :func:`read_bag` (bounds its memory).
BATCH = 65536


def _decode_batch(typestore, msgtypes, raws, logs, columns=True):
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


def _flatten_raw(typestore, raw, msgtype, values):
    """Decode one message with rosbags into ``values`` (``cdr_columns.flatten``); stamp [ns]."""
    msg = typestore.deserialize_cdr(raw, msgtype)
    cdr_columns.flatten(msg, '', values)
    header = getattr(msg, 'header', None)
    if header is None or not hasattr(header, 'stamp'):
        return None
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _columns(typestore, msgtype, raws):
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


def _series(topic, msgtype, parts):
    """A :class:`Series` from a topic's decoded batches (columns that stack in every one)."""
    log_t = np.concatenate([p[0] for p in parts]) * 1e-9
    if all(p[1] is not None for p in parts) and any(p[1].any() for p in parts if len(p[1])):
        t = np.concatenate([p[1] for p in parts]) * 1e-9
    else:
        t = log_t.copy()
    fields = {}
    for key in parts[0][2]:
        arrays = [p[2].get(key) for p in parts]
        if any(a is None for a in arrays) or len({a.shape[1:] for a in arrays}) != 1:
            continue
        if {a.dtype for a in arrays} == {np.dtype(np.int64), np.dtype(np.uint64)}:
            arrays = [a.astype(np.uint64) for a in arrays]   # a uint64 field: one dtype
        arr = np.concatenate(arrays) if len(arrays) > 1 else arrays[0]
        if len(arr) == len(t):
            fields[key] = arr
    return Series(topic, msgtype, t, log_t, fields)


def bag_info(path, auto_repair=True):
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


def _wrap(a):
    """Wrap angles [rad] to (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def trajectory(series, rate_hz=100.0):
    """Ground truth resampled at ``rate_hz`` [Hz]: (N x 16) array in the CSV column order.

    ``series`` is the ``/trt/ground_truth`` :class:`Series` (trt_msgs/VehicleState). Columns:
    t [s], x y z [m, world z up], roll pitch yaw [rad, eq. 3.2], p q r [rad/s], F1..F3 [N],
    a1..a3 [rad]. Linear interpolation onto ``t = k / rate_hz`` within the recorded span.
    """
    if series is None or len(series) == 0:
        raise ValueError('no ground truth (/trt/ground_truth) in the bag')
    t = np.asarray(series.t, dtype=float)
    order = np.argsort(t, kind='stable')
    t = t[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    t = t[keep]

    def col(key):
        return np.asarray(series[key], dtype=float)[order][keep]

    cols = [col('position.x'), col('position.y'), col('position.z'),
            col('euler.x'), col('euler.y'), col('euler.z'),
            col('angular_velocity.x'), col('angular_velocity.y'), col('angular_velocity.z')]
    thrust = np.asarray(series['thrust'], dtype=float)[order][keep]
    tilt = np.asarray(series['tilt'], dtype=float)[order][keep]
    cols += [thrust[:, i] for i in range(3)] + [tilt[:, i] for i in range(3)]
    k0 = int(np.ceil(t[0] * rate_hz - 1e-9))
    k1 = int(np.floor(t[-1] * rate_hz + 1e-9))
    grid = np.arange(k0, k1 + 1) / rate_hz
    out = np.empty((len(grid), 16))
    out[:, 0] = grid
    for i, c in enumerate(cols):
        if i in (3, 4, 5):
            out[:, i + 1] = _wrap(np.interp(grid, t, np.unwrap(c)))
        else:
            out[:, i + 1] = np.interp(grid, t, c)
    return out


def write_trajectory_csv(series, path, rate_hz=100.0):
    """Write ``trajectory.csv`` (header :data:`CSV_HEADER`) from ground truth; returns rows."""
    data = trajectory(series, rate_hz)
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, data, delimiter=',', header=CSV_HEADER, comments='', fmt='%.9g')
    return len(data)


def _file_size(n):
    """rosbag2's size text: ``16.0 MiB``."""
    for unit in ('B', 'KiB', 'MiB', 'GiB', 'TiB'):
        if n < 1024 or unit == 'TiB':
            return f'{n} B' if unit == 'B' else f'{n:.1f} {unit}'
        n /= 1024.0
    return ''


def _stamp_text(ns):
    """rosbag2's time text: ``Jan  1 1970 00:00:40.003 (40.003000000)`` (local time)."""
    import time as _time

    sec, nsec = divmod(int(ns), 1_000_000_000)
    day = _time.strftime('%b %e %Y %H:%M:%S', _time.localtime(sec))
    return f'{day}.{nsec // 1_000_000:03d} ({sec}.{nsec:09d})'


def info_text(path):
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
