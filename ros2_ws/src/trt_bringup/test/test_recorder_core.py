"""Streaming MCAP bag writer: readable while open, after SIGKILL and after a torn write.

Also: indexed when closed, definitions embedded, counts exact, rosbag2's channel metadata,
zstd chunks, a close that signals cannot cut short, a full disk. Time-based flushing runs on a
clock the tests set (no wall-clock sleeps).
"""
import os
import pathlib
import signal
import subprocess
import sys

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys import Stores, get_typestore

from trt_bringup import bag_metadata, bag_repair, msgdefs, recorder

TS = msgdefs.ensure_type(get_typestore(Stores.ROS2_JAZZY), 'trt_msgs/msg/Setpoint')


def _setpoint(i):
    cls = TS.types['trt_msgs/msg/Setpoint']
    hdr = TS.types['std_msgs/msg/Header']
    tm = TS.types['builtin_interfaces/msg/Time']
    msg = cls(header=hdr(stamp=tm(sec=i // 100, nanosec=(i % 100) * 10_000_000), frame_id='f'),
              roll=0.001 * i, pitch=-0.002 * i, yaw_rate=0.0, thrust_scale=1.0, forward=0.0,
              sideways=0.0, altitude_hold=bool(i % 2), altitude=2.0, rc_lost=False)
    return TS.serialize_cdr(msg, 'trt_msgs/msg/Setpoint')


def _write(path, n, close=True, **kw):
    w = recorder.BagWriter(path, **kw)
    w.add_topic('/trt/setpoint', 'trt_msgs/msg/Setpoint')
    w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    clock = TS.types['rosgraph_msgs/msg/Clock']
    tm = TS.types['builtin_interfaces/msg/Time']
    for i in range(n):
        w.write('/trt/setpoint', i * 10_000_000, _setpoint(i))
        w.write('/clock', i * 10_000_000, TS.serialize_cdr(
            clock(clock=tm(sec=0, nanosec=i)), 'rosgraph_msgs/msg/Clock'))
    if close:
        w.close()
    return w


def _read(path):
    counts, rolls = {}, []
    with Reader(path) as r:
        defs = {c.topic: c.msgdef.data for c in r.connections}
        for conn, _t, raw in r.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == '/trt/setpoint':
                rolls.append(TS.deserialize_cdr(raw, conn.msgtype).roll)
    return counts, rolls, defs


def test_closed_bag_is_indexed_and_complete(tmp_path):
    bag = tmp_path / 'bag'
    w = _write(bag, 500, chunk_bytes=4096)
    assert w.counts == {'/trt/setpoint': 500, '/clock': 500}
    assert not bag_repair.needs_repair(bag)
    counts, rolls, defs = _read(bag)
    assert counts == {'/trt/setpoint': 500, '/clock': 500}
    assert rolls == pytest.approx([0.001 * i for i in range(500)])
    assert 'float64 thrust_scale' in defs['/trt/setpoint']
    assert 'MSG: std_msgs/Header' in defs['/trt/setpoint']
    with open(bag / 'bag.mcap', 'rb') as f:            # the reference (Foxglove) reader
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary.statistics.message_count == 1000
        assert len(summary.chunk_indexes) > 1
        assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
        assert sum(1 for _ in reader.iter_messages()) == 1000
    meta = (bag / 'metadata.yaml').read_text()
    assert 'RIHS01_' in meta and 'message_count: 1000' in meta


def test_open_bag_is_readable_after_each_flush(tmp_path):
    bag = tmp_path / 'bag'
    w = _write(bag, 300, close=False, chunk_bytes=2048)
    w.flush()
    assert bag_repair.needs_repair(bag)                   # not closed ...
    counts, _rolls, _ = _read(bag)                       # ... but readable as it is
    assert counts == {'/trt/setpoint': 300, '/clock': 300}
    with open(bag / 'bag.mcap', 'rb') as f:
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) == 600
    w.close()


def test_empty_bag(tmp_path):
    w = recorder.BagWriter(tmp_path / 'bag')
    w.close()
    with Reader(tmp_path / 'bag') as r:
        assert r.message_count == 0


def test_refuses_existing_dir(tmp_path):
    with pytest.raises(ValueError, match='exists'):
        recorder.BagWriter(tmp_path).open()


def test_unknown_type_is_a_clear_error(tmp_path):
    w = recorder.BagWriter(tmp_path / 'bag')
    with pytest.raises(ValueError, match='no message definition'):
        w.add_topic('/x', 'nosuch_msgs/msg/Thing')
    w.close()


WRITER_CHILD = r"""
import sys
sys.path.insert(0, {testdir!r})
import test_recorder_core as t
w = t._write({bag!r}, 400, close=False, chunk_bytes=4096, compression={compression!r})
w.flush()
i = 400
while True:
    w.write('/trt/setpoint', i * 10_000_000, t._setpoint(i))
    i += 1
    if i % 50 == 0:
        w.flush()
    if i == 600:
        print('flushed', flush=True)
"""


@pytest.mark.parametrize('compression', ['', 'zstd'])
def test_sigkill_leaves_readable_bag(tmp_path, compression):
    """A writer killed while it writes on (flushing every 50): readable without repair."""
    bag = tmp_path / 'bag'
    code = WRITER_CHILD.format(testdir=str(pathlib.Path(__file__).parent), bag=str(bag),
                               compression=compression)
    proc = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == 'flushed'
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    assert not (bag / 'metadata.yaml.tmp').exists() or (bag / 'metadata.yaml').exists()
    counts, rolls, _ = _read(bag)                       # no repair needed to read it
    assert counts['/clock'] == 400
    assert counts['/trt/setpoint'] >= 600
    assert rolls == pytest.approx([0.001 * i for i in range(len(rolls))])
    result = bag_repair.repair(bag)                       # then make it indexed
    assert result['repaired'] and result['counts']['/trt/setpoint'] == counts['/trt/setpoint']
    assert not bag_repair.needs_repair(bag)
    assert _read(bag)[0] == counts


@pytest.mark.parametrize('cut', [1, 13, 50, 700, 3000, 9000])
def test_repair_after_torn_write(tmp_path, cut):
    bag = tmp_path / 'bag'
    _write(bag, 400, close=False, chunk_bytes=4096).flush()
    mcap = bag / 'bag.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) - cut])            # the kill tore the last write
    (bag / 'metadata.yaml').unlink()
    with pytest.raises(ReaderError):
        Reader(mcap).open()                             # torn: unreadable as it is
    result = bag_repair.repair(bag)
    assert result['repaired']
    counts, rolls, _ = _read(bag)
    n = counts.get('/trt/setpoint', 0)
    assert 0 < n <= 400 and counts == result['counts']
    assert rolls == pytest.approx([0.001 * i for i in range(n)])
    with open(mcap, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        assert sum(1 for _ in reader.iter_messages()) == sum(counts.values())
    assert bag_repair.repair(bag)['repaired'] is False    # idempotent


def test_metadata_yaml_reads_back_equal():
    """The hand-written metadata.yaml emitter gives what yaml.safe_load reads as the mapping.

    Topic names with quotes, colons, backslashes, non-ASCII and YAML words; counts and times up
    to 2^63; an empty bag.
    """
    import random


    rng = random.Random(0)
    alphabet = 'ab/_:"\\ #-éü{}[],&*!|>%@`\'' + 'xyz'
    for n_topics in (0, 1, 3, 12):
        state = bag_metadata.BagState()
        for i in range(n_topics):
            name = '/' + ''.join(rng.choice(alphabet) for _ in range(rng.randrange(1, 20)))
            name = name if i else 'null'
            msgtype = f'pkg_{i}/msg/T{i}'
            state.schemas.setdefault(msgtype, (i + 1, 'ros2msg', 'x', f'RIHS01_{i:064x}'))
            state.channels[name] = (i + 1, i + 1, msgtype, [bag_metadata.qos_profile(depth=i)])
            state.counts[i + 1] = rng.randrange(0, 2**40)
        state.start, state.end = rng.randrange(0, 2**62), 2**63 - 1
        data = bag_metadata.metadata_dict(state, 'bag_0.mcap')
        assert yaml.safe_load(bag_metadata.dump_yaml(data)) == data


class FakeClock:
    """A monotonic clock [s] the test moves by hand."""

    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_deferred_flush_waits_for_the_caller(tmp_path):
    """``auto_flush=False``: an old chunk stays in memory until ``maybe_flush``; a full one not."""
    clock = FakeClock()
    w = recorder.BagWriter(tmp_path / 'bag', flush_interval_s=0.05, auto_flush=False,
                           chunk_bytes=4096, clock=clock)
    w.add_topic('/trt/setpoint', 'trt_msgs/msg/Setpoint')
    size0 = w.mcap_path.stat().st_size
    clock.t += 0.06
    w.write('/trt/setpoint', 1, _setpoint(1))
    assert w.mcap_path.stat().st_size == size0            # interval passed, still not flushed
    w.maybe_flush(factor=1e6)
    assert w.mcap_path.stat().st_size == size0            # not old enough for 1e6 x interval
    w.maybe_flush()
    size1 = w.mcap_path.stat().st_size
    assert size1 > size0
    for i in range(200):                                  # a full chunk flushes by itself
        w.write('/trt/setpoint', 2 + i, _setpoint(i))
    assert w.mcap_path.stat().st_size > size1
    w.close()
    counts, _rolls, _defs = _read(tmp_path / 'bag')
    assert counts == {'/trt/setpoint': 201}


def _metadata_count(bag):
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    return meta['rosbag2_bagfile_information']['message_count']


def test_metadata_follows_the_chunks_at_most_once_per_interval(tmp_path, monkeypatch):
    """Chunks flushed in quick succession rewrite metadata.yaml once; a later flush catches up."""
    bag = tmp_path / 'bag'
    rewrites = []
    real = recorder._write_metadata_yaml
    monkeypatch.setattr(recorder, '_write_metadata_yaml',
                        lambda *a: (rewrites.append(1), real(*a)))
    clock = FakeClock()
    w = recorder.BagWriter(bag, flush_interval_s=0.3, auto_flush=False, chunk_bytes=1024,
                           clock=clock)
    w.add_topic('/trt/setpoint', 'trt_msgs/msg/Setpoint')
    clock.t += 0.31
    for i in range(300):                                  # many full chunks, within 0.3 s
        w.write('/trt/setpoint', i, _setpoint(i))
    chunks = w._pos // 1024
    assert chunks > 10 and len(rewrites) <= 3             # add_topic, one or two flushes
    assert _metadata_count(bag) < 300                     # behind, by at most the interval
    clock.t += 0.31
    w.maybe_flush()                                       # the last chunk, and metadata
    assert _metadata_count(bag) == 300
    n = len(rewrites)
    w.maybe_flush(factor=0.0)                             # nothing new: no rewrite
    assert len(rewrites) == n
    w.close()
    assert _metadata_count(bag) == 300


def test_message_indexes_are_in_log_time_order(tmp_path):
    """Messages written out of time order: each index sorted by time (ties by offset)."""
    bag = tmp_path / 'bag'
    w = recorder.BagWriter(bag)
    w.add_topic('/trt/setpoint', 'trt_msgs/msg/Setpoint')
    stamps = [50, 10, 30, 10, 70, 20, 20, 90, 0]
    for i, t in enumerate(stamps):
        w.write('/trt/setpoint', t, _setpoint(i))
    assert w.counts == {'/trt/setpoint': len(stamps)}    # the chunk still in memory counts
    w.close()
    with open(bag / 'bag.mcap', 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        times = [m.log_time for _s, _c, m in reader.iter_messages(log_time_order=True)]
        summary = reader.get_summary()
    assert times == sorted(stamps)
    (index,) = summary.chunk_indexes
    assert (index.message_start_time, index.message_end_time) == (0, 90)
    assert summary.statistics.message_start_time == 0
    assert summary.statistics.message_end_time == 90
    with Reader(bag) as r:                                # the rosbags reader: time order too
        rolls = [TS.deserialize_cdr(raw, c.msgtype).roll for c, _t, raw in r.messages()]
    order = sorted(range(len(stamps)), key=lambda i: (stamps[i], i))
    assert rolls == pytest.approx([0.001 * i for i in order])


def test_a_write_that_fails_leaves_the_bag_as_it_was(tmp_path):
    """A bad time or payload raises before anything is kept; the bag closes complete."""
    import struct
    bag = tmp_path / 'bag'
    w = recorder.BagWriter(bag, chunk_bytes=4096)
    w.add_topic('/trt/setpoint', 'trt_msgs/msg/Setpoint')
    w.write('/trt/setpoint', 1, _setpoint(1))
    with pytest.raises(struct.error):
        w.write('/trt/setpoint', -5, _setpoint(2))        # log times are unsigned
    with pytest.raises(TypeError):
        w.write('/trt/setpoint', 3, None)
    for i in range(100):
        w.write('/trt/setpoint', 10 + i, _setpoint(i))   # several chunks
    assert w.counts == {'/trt/setpoint': 101}
    w.close()
    counts, rolls, _ = _read(bag)
    assert counts == {'/trt/setpoint': 101}
    assert rolls == pytest.approx([0.001] + [0.001 * i for i in range(100)])
    assert not bag_repair.needs_repair(bag)


def test_short_writes_and_many_parts_still_give_the_same_file(tmp_path, monkeypatch):
    """Short ``writev`` calls, and fewer buffers per call than parts, give the same file.

    Byte for byte the one whole writes give (chunks, indexes, CRCs, summary); the short
    writes end inside the first buffer or a few bytes into the second.
    """
    kw = dict(chunk_bytes=4096, auto_flush=False)        # chunks by size only: no wall clock
    _write(tmp_path / 'whole' / 'bag', 400, **kw)
    real = os.writev
    calls = []

    def short(fd, buffers):
        calls.append(len(buffers))
        first = bytes(buffers[0])
        if len(calls) % 2 and len(buffers) > 1:        # the first buffer and 3 bytes more
            return real(fd, [first, bytes(buffers[1])[:3]])
        return real(fd, [first[:7]])                    # at most 7 bytes of the first one

    monkeypatch.setattr(recorder.os, 'writev', short)
    _write(tmp_path / 'short' / 'bag', 400, **kw)
    assert max(calls) > 2
    calls.clear()
    monkeypatch.setattr(recorder, '_IOV_MAX', 2)
    _write(tmp_path / 'few' / 'bag', 400, **kw)
    assert max(calls) == 2 and len(calls) > 400
    whole = (tmp_path / 'whole' / 'bag' / 'bag.mcap').read_bytes()
    assert (tmp_path / 'short' / 'bag' / 'bag.mcap').read_bytes() == whole
    assert (tmp_path / 'few' / 'bag' / 'bag.mcap').read_bytes() == whole
    with open(tmp_path / 'few' / 'bag' / 'bag.mcap', 'rb') as f:
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) == 800


def test_a_failed_chunk_write_keeps_the_chunk_for_the_next_flush(tmp_path, monkeypatch):
    """A full disk in the middle of a chunk's write: nothing is lost or indexed twice."""
    import errno
    bag = tmp_path / 'bag'
    w = _write(bag, 100, close=False, chunk_bytes=10**9, auto_flush=False)
    real = os.writev
    fail = [True]

    def full(fd, buffers):
        if fail[0]:
            fail[0] = False
            real(fd, [bytes(buffers[0])[:5]])           # part of it went out, then ENOSPC
            raise OSError(errno.ENOSPC, 'No space left on device')
        return real(fd, buffers)

    monkeypatch.setattr(recorder.os, 'writev', full)
    with pytest.raises(OSError, match='No space'):
        w.flush()
    assert w.counts == {'/trt/setpoint': 100, '/clock': 100}
    for i in range(100, 150):
        w.write('/trt/setpoint', i * 10_000_000, _setpoint(i))
    w.close()
    counts, rolls, _ = _read(bag)
    assert counts == {'/trt/setpoint': 150, '/clock': 100}
    assert rolls == pytest.approx([0.001 * i for i in range(150)])
    with open(bag / 'bag.mcap', 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_summary().statistics.message_count == 250
        assert sum(1 for _ in reader.iter_messages()) == 250


def test_auto_flush_follows_the_writers_clock(tmp_path):
    """``auto_flush``: a write flushes once ``flush_interval_s`` has passed on the clock."""
    clock = FakeClock()
    w = recorder.BagWriter(tmp_path / 'bag', flush_interval_s=0.2, clock=clock)
    w.add_topic('/trt/setpoint', 'trt_msgs/msg/Setpoint')
    size0 = w.mcap_path.stat().st_size
    clock.t += 0.19
    w.write('/trt/setpoint', 1, _setpoint(1))
    assert w.mcap_path.stat().st_size == size0 and w.flush_age == pytest.approx(0.19)
    clock.t += 0.01
    w.write('/trt/setpoint', 2, _setpoint(2))
    assert w.mcap_path.stat().st_size > size0 and w.flush_age == 0.0
    assert _read(tmp_path / 'bag')[0] == {'/trt/setpoint': 2}
    w.close()


def test_channels_carry_rosbag2s_qos_and_type_hash(tmp_path):
    """Channel metadata and metadata.yaml as rosbag2 Jazzy writes them; rosbags parses both."""
    bag = tmp_path / 'bag'
    w = recorder.BagWriter(bag)
    qos = [bag_metadata.qos_profile(depth=10, reliability='best_effort')]
    w.add_topic('/trt/setpoint', 'trt_msgs/msg/Setpoint', qos=qos)
    w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    w.write('/trt/setpoint', 5, _setpoint(0))
    w.close()
    rihs = TS.hash_rihs01('trt_msgs/msg/Setpoint')
    with open(bag / 'bag.mcap', 'rb') as f:
        channels = {c.topic: c for c in make_reader(f).get_summary().channels.values()}
    meta = channels['/trt/setpoint'].metadata
    assert meta['topic_type_hash'] == rihs
    assert yaml.safe_load(meta['offered_qos_profiles']) == qos
    assert channels['/clock'].metadata['offered_qos_profiles'] == '[]'
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    (topic,) = [t['topic_metadata'] for t in info['topics_with_message_count']
                if t['topic_metadata']['name'] == '/trt/setpoint']
    assert topic['offered_qos_profiles'] == qos and topic['type_description_hash'] == rihs
    assert qos[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}   # infinite
    with Reader(bag) as r:                                # rosbags reads the QoS back
        (conn,) = [c for c in r.connections if c.topic == '/trt/setpoint']
        (profile,) = conn.ext.offered_qos_profiles
        assert profile.depth == 10 and profile.reliability.name == 'BEST_EFFORT'
        assert conn.digest == rihs


def test_zstd_chunks_are_smaller_and_read_back_equal(tmp_path):
    """Zstd chunk compression: the same messages, fewer bytes; repair keeps compressed chunks."""
    _write(tmp_path / 'plain' / 'bag', 2000, chunk_bytes=16384)
    _write(tmp_path / 'zstd' / 'bag', 2000, chunk_bytes=16384, compression='zstd')
    plain, packed = (tmp_path / d / 'bag' for d in ('plain', 'zstd'))
    assert _read(packed) == _read(plain)
    assert (packed / 'bag.mcap').stat().st_size < 0.5 * (plain / 'bag.mcap').stat().st_size
    with open(packed / 'bag.mcap', 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        assert {c.compression for c in reader.get_summary().chunk_indexes} == {'zstd'}
        assert sum(1 for _ in reader.iter_messages()) == 4000
    w = _write(tmp_path / 'open' / 'bag', 2000, close=False, chunk_bytes=16384,
               compression='zstd')
    w.flush()
    result = bag_repair.repair(tmp_path / 'open' / 'bag')
    assert result['counts'] == {'/trt/setpoint': 2000, '/clock': 2000}
    with pytest.raises(ValueError, match='compression'):
        recorder.BagWriter(tmp_path / 'x', compression='lz5')


def test_a_signal_during_close_waits_until_both_files_agree(tmp_path, monkeypatch):
    """A SIGINT in the middle of close() is handled after it: metadata.yaml counts the file."""
    bag = tmp_path / 'bag'
    w = _write(bag, 300, close=False, chunk_bytes=10**9, auto_flush=False)
    seen = []
    old = signal.signal(signal.SIGINT, lambda *_: seen.append(
        yaml.safe_load((bag / 'metadata.yaml').read_text())))
    real = recorder._summary_blob

    def summary_then_ctrl_c(*args):
        os.kill(os.getpid(), signal.SIGINT)             # the second Ctrl-C, mid-close
        return real(*args)

    monkeypatch.setattr(recorder, '_summary_blob', summary_then_ctrl_c)
    try:
        w.close()
    finally:
        signal.signal(signal.SIGINT, old)
    assert len(seen) == 1                               # handled, once, after the close
    assert seen[0]['rosbag2_bagfile_information']['message_count'] == 600
    assert not bag_repair.needs_repair(bag)


def test_a_metadata_yaml_that_disagrees_is_repaired(tmp_path):
    """A closed file whose metadata.yaml is stale (an interrupted close) needs and gets repair."""
    bag = tmp_path / 'bag'
    _write(bag, 50)
    meta = bag / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('message_count: 100', 'message_count: 42'))
    assert bag_repair.needs_repair(bag)
    assert bag_repair.repair(bag)['repaired']
    assert not bag_repair.needs_repair(bag)
    assert _metadata_count(bag) == 100


def test_a_full_disk_leaves_the_bag_readable(tmp_path, monkeypatch):
    """ENOSPC in every write from some point: the error is raised, the file stays readable."""
    import errno
    bag = tmp_path / 'bag'
    w = _write(bag, 100, close=False, chunk_bytes=10**9, auto_flush=False)
    w.flush()
    real = os.writev

    def full(fd, buffers):
        real(fd, [bytes(buffers[0])[:5]])               # a few bytes go out, then no space
        raise OSError(errno.ENOSPC, 'No space left on device')

    monkeypatch.setattr(recorder.os, 'writev', full)
    for i in range(100, 150):
        w.write('/trt/setpoint', i * 10_000_000, _setpoint(i))
    with pytest.raises(OSError, match='No space'):
        w.flush()
    counts, _rolls, _ = _read(bag)                       # readable, as before the failed write
    assert counts == {'/trt/setpoint': 100, '/clock': 100}
    with pytest.raises(OSError, match='No space'):
        w.close()
    assert _read(bag)[0] == counts
    assert bag_repair.repair(bag)['counts'] == counts


def test_an_unwritable_output_is_a_clear_error(tmp_path):
    """A bag under a file, or in a read-only directory: ValueError naming the bag."""
    (tmp_path / 'file').write_text('x')
    with pytest.raises(ValueError, match=r'cannot write the bag .*file/bag'):
        recorder.BagWriter(tmp_path / 'file' / 'bag').open()
    if os.geteuid() != 0:                               # (root writes anywhere)
        ro = tmp_path / 'ro'
        ro.mkdir(mode=0o500)
        with pytest.raises(ValueError, match='cannot write the bag'):
            recorder.BagWriter(ro / 'bag').open()
