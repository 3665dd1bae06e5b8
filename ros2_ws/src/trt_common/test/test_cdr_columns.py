"""Columns of many CDR messages at once equal rosbags' message-by-message decoding."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from trt_common import cdr_columns

MIXED = 'test_msgs/msg/Mixed'
MIXED_DEF = """
std_msgs/Header header
bool flag
int8 i8
uint8 u8
int16 i16
uint16 u16
int32 i32
uint32 u32
int64 i64
uint64 u64
float32 f32
float64 f64
float64[3] arr
float32[] seq
string name
uint8 after_string
geometry_msgs/Point[] points
geometry_msgs/Vector3[2] vecs
string[] names
bool[4] flags
int16[] shorts
uint8 pad
float64[] dseq
uint16 after_dseq
uint8 CONSTANT=7
float64 last
"""
TS = get_typestore(Stores.ROS2_JAZZY)
TS.register(get_types_from_msg(MIXED_DEF, MIXED))
T = TS.types

INT = {'i8': (-2**7, 2**7 - 1), 'u8': (0, 2**8 - 1), 'i16': (-2**15, 2**15 - 1),
       'u16': (0, 2**16 - 1), 'i32': (-2**31, 2**31 - 1), 'u32': (0, 2**32 - 1),
       'i64': (-2**63, 2**63 - 1), 'u64': (0, 2**64 - 1)}
FLOAT = st.floats(allow_nan=True, allow_infinity=True)


@st.composite
def shapes(draw):
    """The lengths of the variable parts: one layout."""
    return dict(seq=draw(st.integers(0, 3)), name=draw(st.integers(0, 9)),
                points=draw(st.integers(0, 2)), names=[draw(st.integers(0, 4))
                                                       for _ in range(draw(st.integers(0, 2)))],
                shorts=draw(st.integers(0, 3)), dseq=draw(st.integers(0, 2)))


@st.composite
def mixed(draw, shape):
    """One ``Mixed`` message with the variable-part lengths of ``shape``."""
    def vec(cls):
        return T[cls](x=draw(FLOAT), y=draw(FLOAT), z=draw(FLOAT))

    ints = {k: draw(st.integers(lo, hi)) for k, (lo, hi) in INT.items()}
    return T[MIXED](
        header=T['std_msgs/msg/Header'](
            stamp=T['builtin_interfaces/msg/Time'](sec=draw(st.integers(0, 2**31 - 1)),
                                                   nanosec=draw(st.integers(0, 10**9 - 1))),
            frame_id='world'),
        flag=draw(st.booleans()), **ints,
        f32=float(np.float32(draw(st.floats(-1e6, 1e6)))), f64=draw(FLOAT),
        arr=np.array([draw(FLOAT) for _ in range(3)]),
        seq=np.array([draw(st.floats(-1e6, 1e6, width=32)) for _ in range(shape['seq'])],
                     np.float32),
        name='n' * shape['name'], after_string=draw(st.integers(0, 255)),
        points=[vec('geometry_msgs/msg/Point') for _ in range(shape['points'])],
        vecs=[vec('geometry_msgs/msg/Vector3') for _ in range(2)],
        names=['s' * n for n in shape['names']],
        flags=np.array([draw(st.booleans()) for _ in range(4)]),
        shorts=np.array([draw(st.integers(-2**15, 2**15 - 1)) for _ in range(shape['shorts'])],
                        np.int16),
        pad=draw(st.integers(0, 255)), dseq=np.array([draw(FLOAT) for _ in range(shape['dseq'])]),
        after_dseq=draw(st.integers(0, 2**16 - 1)),
        last=draw(FLOAT))


def reference(raws, msgtype=MIXED):
    """The rosbags decoding, flattened and stacked one by one (what the columns must equal)."""
    values = {}
    for raw in raws:
        cdr_columns.flatten(TS.deserialize_cdr(raw, msgtype), '', values)
    return {k: cdr_columns.stack(v) for k, v in values.items()}


def assert_same(cols, ref):
    assert cols.keys() == ref.keys()
    for k, v in ref.items():
        assert cols[k].dtype == v.dtype and cols[k].shape == v.shape, k
        assert np.array_equal(cols[k], v, equal_nan=True), k


@settings(max_examples=60, deadline=None)
@given(data=st.data(), shape=shapes(), n=st.integers(1, 6), little=st.booleans())
def test_one_layout_decodes_to_rosbags_columns(data, shape, n, little):
    """Messages sharing their variable-part lengths: the columns are rosbags' exactly."""
    msgs = [data.draw(mixed(shape)) for _ in range(n)]
    raws = [bytes(TS.serialize_cdr(m, MIXED, little_endian=little)) for m in msgs]
    cols = cdr_columns.decode(TS.fielddefs, MIXED, raws)
    assert_same(cols, reference(raws))
    assert 'CONSTANT' not in cols and 'name' not in cols and 'points' not in cols
    assert cols['arr'].shape == (n, 3) and cols['u64'].dtype in (np.int64, np.uint64)


@settings(max_examples=40, deadline=None)
@given(data=st.data(), a=shapes(), b=shapes())
def test_another_layout_is_refused_not_misread(data, a, b):
    """A batch whose string or sequence lengths change is refused (unless they agree)."""
    raws = [bytes(TS.serialize_cdr(data.draw(mixed(s)), MIXED)) for s in (a, b)]
    if a == b:
        assert_same(cdr_columns.decode(TS.fielddefs, MIXED, raws), reference(raws))
    else:
        with pytest.raises(cdr_columns.Unsupported):
            cdr_columns.decode(TS.fielddefs, MIXED, raws)


def test_bad_input_is_unsupported():
    raw = bytes(TS.serialize_cdr(T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=1, nanosec=2), frame_id='w'),
        'std_msgs/msg/Header'))
    for raws, why in (([], 'no messages'), ([raw[:9]], 'short'), ([b'\x00\x07' + raw[2:]], 'CDR'),
                      ([raw], 'unknown type')):
        with pytest.raises(cdr_columns.Unsupported, match=why):
            cdr_columns.decode(TS.fielddefs, 'nope/msg/X' if why == 'unknown type'
                               else 'std_msgs/msg/Header', raws)
    with pytest.raises(cdr_columns.Unsupported, match='size'):
        cdr_columns.decode(TS.fielddefs, 'std_msgs/msg/Header', [raw, raw + b'\x00' * 4])
