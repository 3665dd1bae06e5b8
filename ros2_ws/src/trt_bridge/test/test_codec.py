"""Codec: the classes pymavlink's tables generate, round trips, CRC, agreement with pymavlink."""
import dataclasses
import math
import random
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav
from pymavlink.generator.mavcrc import x25crc as pym_x25crc
from raw_frames import encode_v1, frame

from trt_bridge import codec, framing

f32 = st.floats(width=32, allow_nan=False, allow_infinity=True)
u8 = st.integers(0, 0xFF)
u16 = st.integers(0, 0xFFFF)
u32 = st.integers(0, 0xFFFFFFFF)
u64 = st.integers(0, 0xFFFFFFFFFFFFFFFF)
i16 = st.integers(-0x8000, 0x7FFF)
i32 = st.integers(-0x80000000, 0x7FFFFFFF)
vec3 = st.tuples(f32, f32, f32)
# char[] fields: no NUL (it terminates the string), latin-1 so every byte maps to one char
name10 = st.text(st.characters(min_codepoint=1, max_codepoint=255), max_size=10)
name16 = st.text(st.characters(min_codepoint=1, max_codepoint=255), max_size=16)
text50 = st.text(st.characters(min_codepoint=1, max_codepoint=255), max_size=50)
i8 = st.integers(-0x80, 0x7F)

MESSAGES = {
    codec.Heartbeat: st.builds(codec.Heartbeat, u8, u8, u8, u32, u8, u8),
    codec.Attitude: st.builds(codec.Attitude, u32, f32, f32, f32, f32, f32, f32),
    codec.ServoOutputRaw: st.builds(codec.ServoOutputRaw, u32, u8,
                                    st.tuples(*[u16] * 16)),
    codec.RcChannels: st.builds(codec.RcChannels, u32, u8, st.tuples(*[u16] * 18), u8),
    codec.RcChannelsOverride: st.builds(codec.RcChannelsOverride, u8, u8,
                                        st.tuples(*[u16] * 18)),
    codec.NamedValueInt: st.builds(codec.NamedValueInt, u32, name10, i32),
    codec.ParamValue: st.builds(codec.ParamValue, name16, f32, u8, u16, u16),
    codec.ParamSet: st.builds(codec.ParamSet, u8, u8, name16, f32, u8),
    codec.ParamRequestList: st.builds(codec.ParamRequestList, u8, u8),
    codec.ParamRequestRead: st.builds(codec.ParamRequestRead, u8, u8, name16, i16),
    codec.HilSensor: st.builds(codec.HilSensor, u64, vec3, vec3, vec3, f32, f32, f32, f32,
                               u32, u8),
    codec.HilActuatorControls: st.builds(codec.HilActuatorControls, u64,
                                         st.tuples(*[f32] * 16), u8, u64),
    codec.SysStatus: st.builds(codec.SysStatus, u32, u32, u32, u16, u16, i16, i8, u16, u16, u16,
                               u16, u16, u16, u32, u32, u32),
    codec.Statustext: st.builds(codec.Statustext, u8, text50, u16, u8),
    codec.CommandLong: st.builds(codec.CommandLong, u8, u8, u16, u8, *[f32] * 7),
    codec.CommandAck: st.builds(codec.CommandAck, u16, u8, u8, i32, u8, u8),
}
any_message = st.one_of(*MESSAGES.values())


def test_every_dataclass_has_a_strategy():
    assert set(MESSAGES) == set(codec.MESSAGE_TYPES)


@settings(max_examples=300, deadline=None)
@given(msg=any_message, seq=st.integers(0, 1000), sysid=u8, compid=u8)
def test_round_trip_every_dataclass(msg, seq, sysid, compid):
    data = framing.encode(msg, seq, sysid, compid)
    dec = framing.StreamDecoder()
    frames = dec.feed(data)
    assert len(frames) == 1
    fr = frames[0]
    assert fr.msg == msg
    assert (fr.msg_id, fr.seq, fr.sysid, fr.compid, fr.version) == (msg.MSG_ID, seq % 256,
                                                                    sysid, compid, 2)
    assert fr.length == len(data) and fr.offset == 0 and fr.crc_checked
    assert dec.stats.frames_ok == 1 and dec.stats.garbage_bytes == 0 and dec.buffered == 0


@settings(max_examples=150, deadline=None)
@given(msg=any_message, seq=u8)
def test_pymavlink_parser_agrees_with_our_encoding(msg, seq):
    """The pymavlink parser accepts our bytes and sees the same field values."""
    data = framing.encode(msg, seq, 7, 9)
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    got = parser.parse_buffer(data)
    assert got is not None and len(got) == 1
    m = got[0]
    assert m.get_msgId() == msg.MSG_ID and m.get_seq() == seq
    assert m.get_srcSystem() == 7 and m.get_srcComponent() == 9
    assert_same_fields(msg, m)


def assert_same_fields(msg, m):
    """Our message ``msg`` holds the values of pymavlink's message ``m``, field by field."""
    ours = codec.fields(msg)
    assert list(ours) == m.get_fieldnames()
    for name, value in ours.items():
        if isinstance(value, str):  # pymavlink decodes char[] as ASCII with replacement
            value = value.encode('latin-1').decode('ascii', errors='replace')
        assert _same(value, getattr(m, name)), name


def _same(a, b):
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return math.isnan(b)
    return a == b


def test_decodes_pymavlink_encoded_message_outside_the_link_set_to_its_class():
    packer = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    data = bytes(mav.MAVLink_mission_count_message(255, 190, 0, 2).pack(packer))
    (fr,) = framing.StreamDecoder().feed(data)
    assert fr.crc_checked and fr.msg == codec.message_class('MISSION_COUNT')(255, 190, 0, 2)
    assert type(fr.msg) is codec.message_class(mav.MAVLINK_MSG_ID_MISSION_COUNT)
    assert type(fr.msg).__name__ == 'MissionCount' and fr.msg.MSG_NAME == 'MISSION_COUNT'
    with pytest.raises(KeyError, match='PROTOCOL_VERSION'):
        codec.message_class('PROTOCOL_VERSION')  # #300: no longer in pymavlink's dialect


def _random_value(ftype, n, rng):
    """A random value of a pymavlink field of C type ``ftype`` (``n`` > 0: an array)."""
    if ftype == 'char':
        return bytes(rng.choice(b'AZaz09_') for _ in range(rng.randrange(0, n + 1)))
    if n:
        return [_random_value(ftype, 0, rng) for _ in range(n)]
    if ftype in ('float', 'double'):
        return rng.choice([0.0, 1.5, -2.25, 1e-3 if ftype == 'double' else 0.125])
    bits = int(''.join(c for c in ftype if c.isdigit()))
    lo = 0 if ftype.startswith('u') else -2 ** (bits - 1)
    hi = 2 ** bits - 1 if ftype.startswith('u') else 2 ** (bits - 1) - 1
    return rng.choice([0, lo, hi, rng.randint(lo, hi)])


@pytest.mark.parametrize('msg_id', sorted(mav.mavlink_map))
def test_every_message_of_the_dialect_is_pymavlinks_layout_both_ways(msg_id):
    """Every class: pymavlink's id, CRC_EXTRA, size and field names; its bytes both ways.

    Random values for every field: pymavlink's frame decodes to our class with its values, and
    our frame of that message is pymavlink's byte for byte.
    """
    pm = mav.mavlink_map[msg_id]
    cls = codec.message_class(msg_id)
    assert (pm.id, pm.msgname, pm.crc_extra, pm.unpacker.size) == (
        cls.MSG_ID, cls.MSG_NAME, cls.CRC_EXTRA, cls.PAYLOAD_SIZE)
    assert tuple(pm.fieldnames) == cls.FIELDS and issubclass(cls, codec.Message)
    arrays = dict(zip(pm.ordered_fieldnames, pm.array_lengths))
    rng = random.Random(msg_id)
    packer = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    for _ in range(5):
        values = [_random_value(t, arrays[f], rng) for f, t in zip(pm.fieldnames, pm.fieldtypes)]
        theirs = bytes(pm(*values).pack(packer))
        (fr,) = framing.StreamDecoder().feed(theirs)
        assert type(fr.msg) is cls
        parser = mav.MAVLink(None)
        assert_same_fields(fr.msg, parser.parse_buffer(theirs)[0])
        assert framing.encode(fr.msg, fr.seq, 1, 1) == theirs
        packer.seq = (packer.seq + 1) % 256


def test_the_link_classes_group_fields_and_have_the_projects_defaults():
    assert [f.name for f in dataclasses.fields(codec.HilSensor)][:4] == [
        'time_usec', 'acc', 'gyro', 'mag']
    assert codec.HilSensor().fields_updated == codec.HIL_SENSOR_ALL
    assert len(codec.ServoOutputRaw().servo_raw) == 16 and codec.RcChannels().rssi == 255
    assert (codec.ParamSet().target_system, codec.ParamSet().target_component) == (
        codec.FC_SYSID, codec.FC_COMPID)
    hb = codec.Heartbeat()
    assert (hb.type, hb.system_status, hb.mavlink_version) == (codec.MAV_TYPE_GCS, 4, 3)
    assert codec.ParamRequestRead().param_index == -1
    assert set(codec.MESSAGE_TYPES) == {codec.message_class(n) for n in codec.SPECS}
    assert '[m/s/s]' in codec.HilSensor.__doc__ and 'FRD' in codec.Attitude.__doc__
    # a group spreads back into pymavlink's fields; short groups are zero-padded on the wire
    assert codec.fields(codec.HilSensor(acc=(1.0, 2.0, 3.0)))['yacc'] == 2.0
    short = codec.RcChannelsOverride(1, 1, (1500, 1600))
    assert codec.decode_payload(70, codec.pack_payload(short)).chan_raw == (1500, 1600) + (0,) * 16


def test_mavlink2_truncates_trailing_zeros_and_decoder_restores_them():
    msg = codec.HilActuatorControls.from_inputs(1, [3.0, 3.0, 2.5, 0.0, 0.0, 0.0])
    data = framing.encode(msg)
    assert len(data) < 10 + 81 + 2  # 16 floats + u64 + u8 + u64 untruncated
    (fr,) = framing.StreamDecoder().feed(data)
    assert fr.msg == msg and fr.msg.inputs == (3.0, 3.0, 2.5, 0.0, 0.0, 0.0)


def test_hil_actuator_controls_from_inputs_layout_and_validation():
    u = [1.0, 2.0, 3.0, 0.25, -0.5, 0.125]
    m = codec.HilActuatorControls.from_inputs(5, u, mode=129, flags=1)
    assert m.controls[:6] == tuple(u) and m.controls[6:] == (0.0,) * 10
    assert (m.time_usec, m.mode, m.flags) == (5, 129, 1)
    with pytest.raises(ValueError):
        codec.HilActuatorControls.from_inputs(0, [1.0, 2.0])


@given(data=st.binary(max_size=300))
def test_x25crc_matches_pymavlink(data):
    assert framing.x25crc(data) == pym_x25crc(data).crc


def test_x25crc_check_value():
    """CRC-16/MCRF4XX check value of b'123456789' is 0x6F91."""
    assert framing.x25crc(b'123456789') == 0x6F91


@settings(max_examples=100, deadline=None)
@given(msg=st.one_of(MESSAGES[codec.Attitude], MESSAGES[codec.ParamValue],
                     MESSAGES[codec.Heartbeat]), seq=u8)
def test_mavlink1_frames_decode_and_are_counted_separately(msg, seq):
    data = encode_v1(msg, seq)
    assert data[0] == framing.STX_V1
    dec = framing.StreamDecoder()
    (fr,) = dec.feed(data)
    assert fr.version == 1 and fr.msg == msg and fr.seq == seq
    assert dec.stats.frames_ok == 1 and dec.stats.frames_v1 == 1


def test_signed_frame_is_accepted_with_its_signature_skipped():
    msg = codec.Attitude(1, 0.5, 0.25, 0.125, 0.0, 0.0, 0.0)
    payload = framing.encode(msg)[10:-2]
    data = frame(msg.MSG_ID, payload, 3, 1, 1, signature=bytes(range(13)))
    nxt = framing.encode(codec.Heartbeat(), 4, 1, 1)
    dec = framing.StreamDecoder()
    frames = dec.feed(data + nxt)
    assert [f.msg for f in frames] == [msg, codec.Heartbeat()]
    assert frames[0].signed and frames[0].length == len(data)
    assert dec.stats.garbage_bytes == 0 and dec.stats.sequence_gaps == 0


@pytest.mark.parametrize('bad', [
    codec.Attitude(time_boot_ms=-1),
    codec.Heartbeat(base_mode=256),
    codec.NamedValueInt(value=2 ** 31),
])
def test_encode_rejects_out_of_range_values_with_value_error(bad):
    with pytest.raises(ValueError):
        framing.encode(bad)


def test_float32_rounding():
    assert codec.float32(0.1) == struct.unpack('<f', struct.pack('<f', 0.1))[0]
    assert math.isnan(codec.float32(math.nan))
    assert codec.float32(math.inf) == math.inf


def test_unknown_id_round_trip_through_framing():
    data = framing.frame(12345, b'\x01\x02\x03', seq=9, sysid=1, compid=1)
    assert framing.encode(codec.Unknown(12345, b'\x01\x02\x03'), 9, 1, 1) == data
    with pytest.raises(ValueError):
        framing.frame(1 << 24, b'\x00')
    with pytest.raises(ValueError):
        framing.encode(codec.Unknown(12345, bytes(256)))
    dec = framing.StreamDecoder()
    (fr,) = dec.feed(data)
    assert fr.msg == codec.Unknown(12345, b'\x01\x02\x03') and not fr.crc_checked
    assert dec.stats.unknown_messages == 1 and dec.stats.frames_ok == 0
