"""trt_common.cdr against rclpy's own (de)serialisation, for every message type of the graph."""

import math
import random

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from trt_common import cdr

TYPES = [
    ('rosgraph_msgs.msg', 'Clock'), ('sensor_msgs.msg', 'Imu'),
    ('sensor_msgs.msg', 'MagneticField'), ('sensor_msgs.msg', 'FluidPressure'),
    ('trt_msgs.msg', 'VehicleState'), ('trt_msgs.msg', 'Attitude'),
    ('trt_msgs.msg', 'ActuatorCommand'), ('trt_msgs.msg', 'ControllerStatus'),
    ('trt_msgs.msg', 'Setpoint'), ('trt_msgs.msg', 'RcInput'), ('trt_msgs.msg', 'LinkStats'),
]
INT_RANGE = {'B': (0, 255), 'b': (-128, 127), 'H': (0, 65535), 'h': (-32768, 32767),
             'I': (0, 2**32 - 1), 'i': (-2**31, 2**31 - 1), 'Q': (0, 2**64 - 1),
             'q': (-2**63, 2**63 - 1)}


def _cls(module, name):
    import importlib
    return getattr(importlib.import_module(module), name)


def _value(code, rng):
    if code == '?':
        return rng.random() < 0.5
    if code in ('d', 'f'):
        v = rng.uniform(-1e3, 1e3)
        return v if code == 'd' else float(__import__('numpy').float32(v))
    if code == 's':
        return ''.join(rng.choice('abc_xyz/019') for _ in range(rng.randrange(0, 12)))
    if code.startswith('seq:'):
        return tuple(_value(code[4:], rng) for _ in range(rng.randrange(0, 11)))
    lo, hi = INT_RANGE[code]
    return rng.randint(lo, hi)


def _random_values(codec, rng):
    return [_value(c, rng) for c in codec.slot_codes]


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        if isinstance(x, tuple) or isinstance(y, tuple):
            assert tuple(x) == tuple(y)
        elif isinstance(x, float):
            assert x == y or (math.isnan(x) and math.isnan(y))
        else:
            assert x == y


@pytest.mark.parametrize('module,name', TYPES)
def test_pack_is_what_rclpy_reads_and_unpack_reads_what_rclpy_writes(module, name):
    """200 random messages per type: both directions agree with rclpy field by field."""
    cls = _cls(module, name)
    codec = cdr.Codec(cls)
    rng = random.Random(name)
    for _ in range(200):
        values = _random_values(codec, rng)
        data = codec.pack(values)
        msg = deserialize_message(data, cls)          # rclpy reads our bytes
        _same(codec.flatten(msg), values)
        ref = serialize_message(msg)                  # rclpy writes, we read
        assert len(ref) >= len(data)    # rclpy may leave unused bytes at the end
        _same(codec.unpack(ref), values)
        _same(codec.flatten(codec.build(values)), values)


@pytest.mark.parametrize('module,name', TYPES)
def test_byte_offsets_point_at_every_slot(module, name):
    """Each slot's offset unpacks to its value, for random string and sequence lengths."""
    import struct

    codec = cdr.Codec(_cls(module, name))
    rng = random.Random(name)
    for _ in range(100):
        values = _random_values(codec, rng)
        data = codec.pack(values)
        for v, code, off in zip(values, codec.slot_codes, codec.byte_offsets(values)):
            if code == 's':
                n = struct.unpack_from('<I', data, off)[0]
                assert data[off + 4:off + 4 + n] == v.encode() + b'\x00'
            elif code.startswith('seq:'):
                if v:
                    assert struct.unpack_from(f'<{len(v)}{code[4:]}', data, off) == tuple(v)
                assert off <= len(data)
            else:
                _same([struct.unpack_from('<' + code, data, off)[0]], [v])


def test_big_endian_and_bad_input():
    """Big-endian CDR decodes; other encapsulations and short data fail with the type named."""
    from sensor_msgs.msg import FluidPressure
    codec = cdr.Codec(FluidPressure)
    values = [3, 4, 'base_link', 101325.0, 0.5]
    le = codec.pack(values)
    # big endian by hand: sec, nanosec, len, 'base_link\0', pad to 8, two doubles
    import struct
    be = cdr.ENCAPSULATION_BE + struct.pack('>iII10s2xdd', 3, 4, 10, b'base_link', 101325.0,
                                            0.5)
    assert len(be) == len(le)
    assert codec.unpack(be) == values
    with pytest.raises(ValueError, match='FluidPressure: not plain CDR'):
        codec.unpack(b'\x00\x07\x00\x00' + le[4:])
    with pytest.raises(ValueError, match='FluidPressure'):
        codec.unpack(le[:20])


@pytest.mark.parametrize('module,name', TYPES)
def test_rclpy_classes_and_bag_definitions_are_one_layout(module, name):
    """The engine's two type sources give the same items: the nodes and the bags agree.

    An rclpy class (what the nodes' codecs use) and the rosbags definition of the same type
    (what the bag reader's columns use: Jazzy's store, trt_msgs from its installed .msg).
    """
    import pathlib

    from ament_index_python.packages import get_package_share_directory
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    pkg = module.split('.')[0]
    msgtype = f'{pkg}/msg/{name}'
    if msgtype not in store.fielddefs:
        text = (pathlib.Path(get_package_share_directory(pkg)) / 'msg' / f'{name}.msg')
        store.register(get_types_from_msg(text.read_text(), msgtype))
    items = cdr.class_items(_cls(module, name))
    assert items == cdr.fielddefs_items(store.fielddefs, msgtype)
    assert items == cdr.Codec(_cls(module, name)).items


def test_place_lays_out_strings_sequences_and_repeated_elements():
    """``place`` on a hand-made type: alignment after a header, length words, nested elements."""
    P, S, Q, R = cdr.PRIMITIVE, cdr.STRING, cdr.SEQUENCE, cdr.REPEATED
    point = (cdr.Item(('x',), P, 'd', 8), cdr.Item(('y',), P, 'd', 8))
    items = [cdr.Item(('a',), P, 'B', 1), cdr.Item(('s',), S),
             cdr.Item(('v',), Q, 'd', 8), cdr.Item(('pts',), R, count=-1, element=point),
             cdr.Item(('two',), R, count=2, element=(cdr.Item(('n',), S),)),
             cdr.Item(('z',), P, 'h', 2, 3, True)]
    lengths = {4: 3, 12: 2, 32: 1, 56: 1, 64: 2}    # length word offset -> its length
    spots, words, end = cdr.place(items, lengths.__getitem__)
    # a at 0; s: word 4, 3 bytes from 8; v: word 12, 2 doubles from 16 (aligned); pts: word 32,
    # one point from 36 (its x aligned to 40); two strings at 56 (words 56, 64); z from 70
    assert words == [4, 12, 32, 56, 64] and end == 76
    assert spots == [(None, 0, 1), (4, 8, 3), (12, 16, 2), (32, 36, 1), (None, 56, 2),
                     (None, 70, 3)]
    with pytest.raises(ValueError, match='too short'):
        cdr.place(items, lengths.__getitem__, limit=end - 1)
    assert cdr.place(items[:3], {4: 5, 16: 0}.__getitem__)[0][2] == (16, 20, 0)  # empty: no pad


def test_slots_and_unsupported_types():
    from sensor_msgs.msg import Imu, JointState
    codec = cdr.Codec(Imu)
    assert codec.slot('header.stamp') == slice(0, 2)
    assert codec.slot('angular_velocity') == slice(16, 19)
    assert codec.n_slots == 2 + 1 + 4 + 9 + 3 + 9 + 3 + 9
    assert codec.has_field('header.stamp') and codec.has_field('orientation.w')
    assert not codec.has_field('velocity') and not codec.has_field('header.stamp.x')
    with pytest.raises(KeyError, match='Imu has no field'):
        codec.slot('velocity')
    with pytest.raises(TypeError,
                       match=r'JointState\.name: .*sequences of strings .*not supported'):
        cdr.Codec(JointState)


def test_layout_cache_is_bounded():
    """Ever new string lengths (a peer's frame ids) do not grow the layout cache without end."""
    from std_msgs.msg import Header
    codec = cdr.Codec(Header)
    for n in range(3 * cdr.MAX_LAYOUTS):
        values = [n, 0, 'f' * n]
        assert codec.unpack(codec.pack(values)) == values
    assert len(codec._structs) <= cdr.MAX_LAYOUTS


def test_writer_takes_lists_tuples_and_arrays_alike():
    import numpy as np
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import Imu
    w = cdr.Writer(cdr.Codec(Imu), Imu(), ('angular_velocity', 'linear_acceleration'))
    gyro, acc = [0.1, -0.2, 3e-7], (9.81, -0.0, 1e300)
    out = {w.write(1_500_000_001, gyro, acc), w.write(1_500_000_001, np.array(gyro), acc),
           w.write(1_500_000_001, tuple(gyro), np.array(acc))}
    assert len(out) == 1                                   # the same bytes
    msg = deserialize_message(out.pop(), Imu)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 500_000_001)
    assert [msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z] == gyro
    assert msg.linear_acceleration.z == 1e300


@pytest.mark.parametrize('module,name', TYPES)
def test_writer_refills_in_place_what_pack_gives_across_length_changes(module, name):
    """Each write is the bytes ``pack`` gives for the values written so far.

    300 writes per type of random values to every field (strings and sequences changing
    length now and then, some writes giving only the first fields); rclpy reads them back.
    """
    cls = _cls(module, name)
    codec = cdr.Codec(cls)
    rng = random.Random(name)
    paths = ['.'.join(it.path) for it in codec.items if it.path[:2] != ('header', 'stamp')]
    w = cdr.Writer(codec, cls(), paths)
    expected = codec.flatten(cls())
    stamp = codec.slot('header.stamp').start if codec.has_field('header.stamp') else None
    for k in range(300):
        t_ns = rng.randrange(0, 2**31 * 10**9)
        n = len(paths) if k % 3 else rng.randrange(0, len(paths) + 1)
        same_lengths = k % 4 != 0
        values = []
        for p in paths[:n]:
            sl = codec.slot(p)
            if codec.spans(p):
                x = [_value(c, rng) for c in codec.slot_codes[sl]]
                expected[sl] = x
                x = __import__('numpy').array(x) if k % 5 == 0 and x and all(
                    isinstance(v, float) for v in x) else x
            else:
                x = _value(codec.slot_codes[sl.start], rng)
                old = expected[sl.start]
                if same_lengths and isinstance(x, str):
                    x = ''.join(rng.choice('abc') for _ in old)
                elif same_lengths and isinstance(x, tuple):
                    x = tuple(_value(codec.slot_codes[sl.start][4:], rng) for _ in old)
                expected[sl.start] = x
            values.append(x)
        if stamp is not None:
            expected[stamp], expected[stamp + 1] = divmod(t_ns, 1_000_000_000)
        data = w.write(t_ns, *values)
        assert data == codec.pack(expected)
        _same(codec.flatten(deserialize_message(data, cls)), expected)


def test_writer_refuses_wrong_lengths_and_nested_variable_fields():
    from sensor_msgs.msg import Imu

    from trt_msgs.msg import RcInput
    w = cdr.Writer(cdr.Codec(Imu), Imu(), ('angular_velocity', 'orientation_covariance'))
    with pytest.raises(ValueError, match='3 values was given 2'):
        w.write(0, [1.0, 2.0])
    with pytest.raises(ValueError, match='9 values was given 4'):
        w.write(0, [1.0, 2.0, 3.0], [0.0] * 4)
    with pytest.raises(TypeError, match='header'):
        cdr.Writer(cdr.Codec(RcInput), RcInput(), ('header',))


def test_writer_failed_write_changes_nothing_and_takes_any_bytes():
    """A write that raises leaves the last message as it was; strings take any bytes.

    Fast or re-laid-out; a string field takes str, bytes (not UTF-8 too) or bytearray across
    length changes; a sequence field takes a numpy array.
    """
    import struct

    import numpy as np

    from trt_msgs.msg import RcInput
    codec = cdr.Codec(RcInput)
    w = cdr.Writer(codec, RcInput(), ('header.frame_id', 'normalized', 'frame_count'))
    assert w.write(1, b'\xff', [1.0], 3) == codec.pack([0, 1, b'\xff', (), (1.0,), False, 3])
    data = w.write(2, b'\xff', np.array([1.0, 2.0]), 4)          # relayout with raw bytes
    assert data == codec.pack([0, 2, b'\xff', (), (1.0, 2.0), False, 4])
    data = w.write(3, bytearray(b'ab'), [1.0, 2.0, 3.0], 5)
    assert data == codec.pack([0, 3, 'ab', (), (1.0, 2.0, 3.0), False, 5])
    for bad in (('ab', [1.0, 2.0, 3.0], 2**40), ('abc', [1.0], 2**40), ('ab', [0.0] * 3, 'x')):
        with pytest.raises((struct.error, TypeError)):
            w.write(9, *bad)
    assert w.write(3) == data                                     # as before the failures


def test_clock_to_ns_reads_both_byte_orders_and_hands_the_rest_on(monkeypatch):
    """/clock: plain CDR either order by struct; objects, other encodings, short bytes: Reader."""
    import struct

    import rclpy.serialization
    from rosgraph_msgs.msg import Clock

    from trt_common import messages

    for t in (0, 1, 999_999_999, 1_000_000_000, 123_456_789_012, 2**31 * 10**9 - 1):
        le = serialize_message(messages.clock_msg(t))
        be = cdr.ENCAPSULATION_BE + struct.pack('>iI', t // 10**9, t % 10**9)
        assert (messages.clock_to_ns(le) == messages.clock_to_ns(be)
                == messages.clock_to_ns(messages.clock_msg(t)) == t)
    seen = []
    monkeypatch.setattr(rclpy.serialization, 'deserialize_message',
                        lambda raw, cls: seen.append(raw[:2]) or Clock())
    assert messages.clock_to_ns(b'\x00\x07\x00\x00' + le[4:]) == 0 and seen == [b'\x00\x07']
    with pytest.raises(ValueError, match='Clock'):
        messages.clock_to_ns(le[:10])
