"""The bag reader's batches: columns where a batch shares one layout, rosbags where not."""
import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from trt_bringup import bagio, recorder
from trt_common import cdr_columns

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types


def assert_same(cols, ref):
    assert cols.keys() == ref.keys()
    for k, v in ref.items():
        assert cols[k].dtype == v.dtype and cols[k].shape == v.shape, k
        assert np.array_equal(cols[k], v, equal_nan=True), k


def _header_bag(path, names):
    """A bag of ``std_msgs/Header`` on /h, one message per frame name in ``names``."""
    w = recorder.BagWriter(path, typestore=TS, chunk_bytes=4096)
    w.add_topic('/h', 'std_msgs/msg/Header')
    for k, name in enumerate(names):
        msg = T['std_msgs/msg/Header'](
            stamp=T['builtin_interfaces/msg/Time'](sec=k, nanosec=k * 1000), frame_id=name)
        w.write('/h', 5 + k, bytes(TS.serialize_cdr(msg, 'std_msgs/msg/Header')))
    w.close()


def test_batches_with_a_layout_change_read_as_before(tmp_path, monkeypatch):
    """Batches: the ones with one layout as columns, the one where it changes by rosbags."""
    names = ['a'] * 9 + ['bb'] + ['a'] * 11
    _header_bag(tmp_path / 'bag', names)
    size = len(TS.serialize_cdr(T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id='a'),
        'std_msgs/msg/Header'))
    monkeypatch.setattr(bagio, 'BATCH_BYTES_READ', 4 * (size + bagio.MESSAGE_BYTES))
    calls = []
    columns = bagio._columns
    monkeypatch.setattr(bagio, '_columns', lambda *a: calls.append(columns(*a)) or calls[-1])
    fast = bagio.read_bag(tmp_path / 'bag')['/h']
    assert [c is not None for c in calls] == [True, True, False, True, True, True]
    slow = bagio.read_bag(tmp_path / 'bag', columns=False)['/h']
    assert fast.fields.keys() == slow.fields.keys() == {'stamp.sec', 'stamp.nanosec'}
    assert_same(fast.fields, slow.fields)
    assert fast['stamp.nanosec'].tolist() == [k * 1000 for k in range(21)]
    assert np.array_equal(fast.t, (5 + np.arange(21)) * 1e-9)     # no header: log time
    assert np.array_equal(fast.t, slow.t) and np.array_equal(fast.log_t, slow.log_t)


def test_a_disagreement_with_rosbags_falls_back(tmp_path, monkeypatch):
    """A layout this module got wrong would be caught by the check against rosbags."""
    _header_bag(tmp_path / 'bag', ['w'] * 5)
    decode = cdr_columns.decode

    def wrong(*a):
        cols = decode(*a)
        cols['stamp.nanosec'] = cols['stamp.nanosec'] + 1
        return cols

    monkeypatch.setattr(cdr_columns, 'decode', wrong)
    h = bagio.read_bag(tmp_path / 'bag')['/h']
    assert h['stamp.nanosec'].tolist() == [0, 1000, 2000, 3000, 4000]


def test_a_uint64_field_keeps_its_dtype_across_batches(tmp_path, monkeypatch):
    """Batches of small and of large values: one uint64 column, exact (not float64)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    ts.register(get_types_from_msg('uint64 v', 'test_msgs/msg/U'))
    values = [1, 2, 3, 4, 2**64 - 1, 5, 6, 2**63 + 12345]
    w = recorder.BagWriter(tmp_path / 'bag', typestore=ts, chunk_bytes=4096)
    w.add_topic('/u', 'test_msgs/msg/U')
    for k, v in enumerate(values):
        w.write('/u', k, bytes(ts.serialize_cdr(ts.types['test_msgs/msg/U'](v=v),
                                                'test_msgs/msg/U')))
    w.close()
    size = len(ts.serialize_cdr(ts.types['test_msgs/msg/U'](v=1), 'test_msgs/msg/U'))
    monkeypatch.setattr(bagio, 'BATCH_BYTES_READ', 4 * (size + bagio.MESSAGE_BYTES))
    monkeypatch.setattr(bagio, 'make_typestore', lambda: ts)
    col = bagio.read_bag(tmp_path / 'bag')['/u']['v']
    assert col.dtype == np.uint64 and col.tolist() == values
