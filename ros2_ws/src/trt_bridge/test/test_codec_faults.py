"""StreamDecoder faults: each fault decodes without raising and is counted exactly once."""
import random

import pytest
from raw_frames import encode_v1, frame

from trt_bridge import codec, framing

ATT = codec.Attitude(1000, 0.125, -0.25, 0.5, 0.0625, 0.03125, -1.5)  # float32-exact
HB = codec.Heartbeat(codec.MAV_TYPE_TRICOPTER, codec.MAV_AUTOPILOT_GENERIC, 0, 0, 3, 3)
HIL = codec.HilActuatorControls.from_inputs(7, [3.125, 3.25, 2.875, 0.0625, -0.125, 0.25], 1, 1)


def fc(msg, seq):
    """A frame as the FC (sysid 1, compid 1) would send it."""
    return framing.encode(msg, seq, codec.FC_SYSID, codec.FC_COMPID)


def decode_all(data, chunk=None):
    dec = framing.StreamDecoder()
    frames = []
    if chunk is None:
        frames += dec.feed(data)
    else:
        for i in range(0, len(data), chunk):
            frames += dec.feed(data[i:i + chunk])
    return dec, frames


def accounted(dec, frames):
    """Every byte fed is either in an accepted frame, counted as garbage, or still buffered."""
    return (sum(f.length for f in frames) + dec.stats.garbage_bytes + dec.buffered
            == dec.stats.bytes_in)


@pytest.mark.parametrize('chunk', [None, 1, 7])
def test_random_garbage_between_frames(chunk):
    rng = random.Random(1)
    junk = [bytes(rng.randrange(256) for _ in range(n)) for n in (50, 300, 1, 0, 97)]
    # keep the junk free of start bytes so the count of garbage bytes is exact
    junk = [j.replace(b'\xfd', b'\x00').replace(b'\xfe', b'\x00') for j in junk]
    frames_in = [fc(ATT, i) for i in range(4)]
    data = junk[0] + b''.join(f + j for f, j in zip(frames_in, junk[1:]))
    dec, frames = decode_all(data, chunk)
    assert [f.msg for f in frames] == [ATT] * 4
    assert dec.stats.garbage_bytes == sum(map(len, junk))
    assert dec.stats.frames_ok == 4 and dec.stats.crc_errors == 0
    assert dec.stats.sequence_gaps == 0 and accounted(dec, frames)


def test_random_garbage_with_start_bytes_never_raises_and_is_all_accounted():
    rng = random.Random(2)
    for _ in range(200):
        data = bytes(rng.choice([0xFD, 0xFE, rng.randrange(256)]) for _ in range(600))
        dec, frames = decode_all(data + fc(HB, 0), chunk=rng.randint(1, 64))
        assert frames and frames[-1].msg == HB
        assert accounted(dec, frames)


@pytest.mark.parametrize('where', ['crc_low', 'crc_high', 'payload', 'header_len'])
def test_corrupted_crc_is_rejected_and_counted_once(where):
    bad = bytearray(fc(ATT, 0))
    idx = {'crc_low': -2, 'crc_high': -1, 'payload': 14, 'header_len': 5}[where]
    bad[idx] ^= 0x10
    data = bytes(bad) + fc(HB, 1) + fc(ATT, 2)
    dec, frames = decode_all(data)
    assert [f.msg for f in frames] == [HB, ATT]
    assert dec.stats.crc_errors == 1 and dec.stats.truncated == 0
    assert dec.stats.garbage_bytes == len(bad) and accounted(dec, frames)


@pytest.mark.parametrize('cut', [1, 2, 3, 9, 10, 20])
@pytest.mark.parametrize('chunk', [None, 1])
def test_truncated_frame_followed_by_a_frame(cut, chunk):
    big = fc(HIL, 5)
    data = big[:cut] + fc(ATT, 6) + fc(HB, 7)
    dec, frames = decode_all(data, chunk)
    assert [f.msg for f in frames] == [ATT, HB]
    assert frames[0].offset == cut
    # cut <= 2: the next frame's start byte lands in the incompat-flags field, an impossible
    # header, so the stub is plain garbage; from cut 3 on it is a candidate cut short
    assert dec.stats.truncated == (1 if cut >= 3 else 0)
    assert dec.stats.crc_errors == 0 and dec.stats.garbage_bytes == cut
    assert accounted(dec, frames)


def test_truncated_frame_at_end_of_stream_waits_and_flush_counts_it():
    dec = framing.StreamDecoder()
    assert dec.feed(fc(ATT, 0) + fc(HIL, 1)[:30]) != []
    assert dec.buffered == 30 and dec.stats.truncated == 0
    assert dec.flush() == []
    assert dec.stats.truncated == 1 and dec.stats.garbage_bytes == 30 and dec.buffered == 0


def test_incomplete_candidate_does_not_hold_back_a_complete_frame_after_it():
    """A partial header announcing a long frame must not delay a short one that follows."""
    hdr = fc(HIL, 0)[:12]  # announces a ~90-byte frame
    dec = framing.StreamDecoder()
    frames = dec.feed(hdr + fc(HB, 1))  # nothing more will come
    assert [f.msg for f in frames] == [HB] and dec.stats.truncated == 1


def test_start_byte_inside_payload():
    msg = codec.Attitude(0xFDFDFDFD, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # time field = FD FD FD FD
    nv = codec.NamedValueInt(1, '\xfd\xfe\xfdLOOP', -3)
    data = fc(msg, 0) + fc(nv, 1) + fc(HB, 2)
    assert data[10:14] == b'\xfd' * 4
    for chunk in (None, 1, 5):
        dec, frames = decode_all(data, chunk)
        assert [f.msg for f in frames] == [msg, nv, HB]
        assert dec.stats.garbage_bytes == 0 and dec.stats.crc_errors == 0


def test_corrupted_frame_with_start_bytes_in_payload_counts_one_crc_error():
    msg = codec.Attitude(0xFDFDFDFD, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    bad = bytearray(fc(msg, 0))
    bad[-1] ^= 0xFF
    dec, frames = decode_all(bytes(bad) + fc(HB, 1))
    assert [f.msg for f in frames] == [HB]
    assert dec.stats.crc_errors == 1 and dec.stats.truncated == 0


def test_unknown_message_ids_are_counted_and_skipped_by_length():
    unknown = frame(0x123456, b'\xfd\x01\x02\xfe\x03', 1, 1, 1)  # start bytes inside
    unknown_v1 = frame(0xFF, bytes(20), 2, 1, 1, version=1)
    assert codec.crc_extra(0x123456) is None and codec.crc_extra(0xFF) is None
    data = fc(HB, 0) + unknown + unknown_v1 + fc(ATT, 3)
    for chunk in (None, 1):
        dec, frames = decode_all(data, chunk)
        assert [f.msg for f in frames] == [HB, codec.Unknown(0x123456, b'\xfd\x01\x02\xfe\x03'),
                                           codec.Unknown(0xFF, bytes(20)), ATT]
        assert dec.stats.unknown_messages == 2 and dec.stats.frames_ok == 2
        assert dec.stats.garbage_bytes == 0 and dec.stats.sequence_gaps == 0


def test_unknown_id_garbage_header_does_not_swallow_a_real_frame():
    """Garbage ending in an unknown-id header whose length spans the next real frame."""
    fake = bytes([0xFD, 60, 0, 0, 0, 1, 1, 0x56, 0x34, 0x12])  # unknown id, 72-byte span
    data = b'\x11\x22' + fake + fc(ATT, 0) + fc(HB, 1) + bytes(40)
    for chunk in (None, 1, 13):
        dec, frames = decode_all(data, chunk)
        assert [f.msg for f in frames][:2] == [ATT, HB]
        assert dec.stats.unknown_messages == 0


def test_known_id_partial_header_eating_next_frame_is_recovered():
    """Garbage ending in a known-id header (HIL_ACTUATOR_CONTROLS, long) before a real frame."""
    fake = fc(HIL, 9)[:10]
    data = bytes(range(20, 40)) + fake + fc(ATT, 0) + fc(HB, 1) + fc(ATT, 2) + fc(ATT, 3)
    for chunk in (None, 1, 4):
        dec, frames = decode_all(data, chunk)
        assert [f.msg for f in frames] == [ATT, HB, ATT, ATT]
        assert dec.stats.truncated == 1 and dec.stats.crc_errors == 0


def test_duplicated_start_bytes():
    data = b'\xfd\xfd\xfd' + fc(ATT, 0) + b'\xfe\xfe' + fc(HB, 1) + b'\xfd\xfe' + fc(ATT, 2)
    for chunk in (None, 1):
        dec, frames = decode_all(data, chunk)
        assert [f.msg for f in frames] == [ATT, HB, ATT]
        assert dec.stats.garbage_bytes == 7 and accounted(dec, frames)


def test_sequence_gaps_per_source_with_wrap():
    seqs_fc = [250, 251, 253, 255, 0, 1, 5]  # missing 252, 254, 2, 3, 4 -> 5
    data = b''.join(fc(HB, s) for s in seqs_fc)
    data += b''.join(framing.encode(ATT, s, 2, 1) for s in (10, 11, 12))  # another system: no gap
    dec, frames = decode_all(data)
    assert len(frames) == 10 and dec.stats.sequence_gaps == 5


def test_mavlink1_and_mavlink2_mixed():
    data = fc(HB, 0) + encode_v1(ATT, 1, 1, 1) + fc(ATT, 2)
    dec, frames = decode_all(data)
    assert [f.version for f in frames] == [2, 1, 2]
    assert dec.stats.frames_ok == 3 and dec.stats.frames_v1 == 1


def test_impossible_headers_are_garbage_not_waits():
    # unknown incompat flag 0x02; a known id (ATTITUDE) announcing 200 payload bytes (max 28)
    data = bytes([0xFD, 28, 0x02, 0, 0, 1, 1, 30, 0, 0]) + bytes([0xFD, 200, 0, 0, 0, 1, 1, 30,
                                                                 0, 0])
    dec = framing.StreamDecoder()
    assert dec.feed(data + fc(HB, 0))[0].msg == HB
    assert dec.stats.garbage_bytes == 20 and dec.stats.truncated == 0


def test_decoder_never_raises_on_pathological_buffers():
    dec = framing.StreamDecoder()
    for data in (b'', b'\xfd', b'\xfe' * 1000, b'\xfd\xff' * 500, bytes(range(256)) * 20):
        dec.feed(data)
        assert dec.buffered <= 2 * framing.MAX_FRAME_LEN
    dec.flush()
    assert dec.buffered == 0
