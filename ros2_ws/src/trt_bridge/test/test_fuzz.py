"""Fuzz the frame scanner: random and mutated streams never raise, hang or lose intact frames.

Streams are built from parts: valid-CRC frames of random known ids (MAVLink 1 and 2, some
signed), frames of unknown ids, random garbage rich in start bytes, partial headers of known
ids (a garbage run ending in a header that tries to eat the next frame), duplicated start
bytes.  Frames are then mutated: bit flips and truncations.  A frame is *intact* when none of
its bytes were touched.  The oracle: every intact frame is decoded at its exact stream offset
with its exact content, unless a CRC-valid frame the decoder accepted starts before it and
overlaps it (garbage that happens to carry a valid CRC, about 1 in 65536 candidates: no decoder
can tell it from a real frame, so it is allowed and reported as a hypothesis event).
"""
import itertools

from hypothesis import event, given, settings
from hypothesis import strategies as st
from raw_frames import frame

from trt_bridge import codec, framing

KNOWN = sorted(codec.mavlink.mavlink_map)
KNOWN_V1 = [i for i in KNOWN if i < 256]
UNKNOWN = [0xFF, 0x1234, 0x123456, 0xABCDEF]
assert all(codec.crc_extra(i) is None for i in UNKNOWN)

start_heavy = st.one_of(st.sampled_from([0xFD, 0xFE]), st.integers(0, 255))
garbage = st.lists(start_heavy, max_size=40).map(bytes)


@st.composite
def valid_frame(draw):
    """(bytes, msg_id) of a CRC-valid frame of a known id with a random payload."""
    version = draw(st.sampled_from([1, 2, 2, 2]))
    msg_id = draw(st.sampled_from(KNOWN_V1 if version == 1 else KNOWN))
    size = codec.message_class(msg_id).PAYLOAD_SIZE
    plen = draw(st.integers(1, size))
    payload = draw(st.binary(min_size=plen, max_size=plen))
    sig = None
    if version == 2 and draw(st.integers(0, 9)) == 0:
        sig = draw(st.binary(min_size=13, max_size=13))
    seq, sysid, compid = draw(st.integers(0, 255)), draw(st.integers(0, 255)), draw(
        st.integers(0, 255))
    return frame(msg_id, payload, seq, sysid, compid, version, signature=sig), msg_id


@st.composite
def stream(draw):
    """(data, intact) with intact a list of (offset, frame bytes) that must be decoded."""
    parts = []  # (bytes, is_frame)
    for _ in range(draw(st.integers(1, 14))):
        kind = draw(st.sampled_from(['frame'] * 5 + ['garbage', 'header', 'unknown', 'dup']))
        if kind == 'frame':
            data, _ = draw(valid_frame())
            mut = draw(st.sampled_from(['none'] * 4 + ['flip', 'cut', 'flip2']))
            if mut == 'flip' or mut == 'flip2':
                b = bytearray(data)
                for _ in range(1 if mut == 'flip' else 2):
                    i = draw(st.integers(0, len(b) - 1))
                    b[i] ^= 1 << draw(st.integers(0, 7))
                parts.append((bytes(b), bytes(b) == data))
            elif mut == 'cut':
                parts.append((data[:draw(st.integers(1, len(data) - 1))], False))
            else:
                parts.append((data, True))
        elif kind == 'garbage':
            parts.append((draw(garbage), False))
        elif kind == 'header':  # a garbage run ending in a plausible known-id header
            data, _ = draw(valid_frame())
            hdr = bytearray(data[:draw(st.integers(1, min(12, len(data) - 1)))])
            if len(hdr) > 1 and draw(st.booleans()):
                hdr[1] = draw(st.integers(1, 255))  # lie about the length
            parts.append((draw(garbage) + bytes(hdr), False))
        elif kind == 'unknown':
            msg_id = draw(st.sampled_from(UNKNOWN))
            version = 1 if msg_id < 256 else 2
            payload = draw(st.binary(max_size=60))
            parts.append((frame(msg_id, payload, version=version), False))
        else:
            parts.append((draw(st.sampled_from([b'\xfd', b'\xfe', b'\xfd\xfd', b'\xfe\xfd'])),
                          False))
    data, intact, off = b'', [], 0
    for b, ok in parts:
        if ok:
            intact.append((off, b))
        data += b
        off += len(b)
    return data, intact


def run(data, cuts):
    dec = framing.StreamDecoder()
    frames = []
    edges = sorted({c % (len(data) + 1) for c in cuts} | {0, len(data)})
    for a, b in itertools.pairwise(edges):
        frames += dec.feed(data[a:b])
        assert dec.buffered <= 2 * framing.MAX_FRAME_LEN
    frames += dec.flush()
    return dec, frames


def check(dec, frames, intact):
    s = dec.stats
    # every byte is in exactly one accepted frame or counted as garbage
    assert sum(f.length for f in frames) + s.garbage_bytes == s.bytes_in
    for f, g in itertools.pairwise(frames):
        assert g.offset >= f.offset + f.length  # frames never overlap
    assert s.frames_ok + s.unknown_messages == len(frames)
    by_offset = {f.offset: f for f in frames}
    for off, raw in intact:
        f = by_offset.get(off)
        if f is not None and f.length == len(raw):
            alone = framing.StreamDecoder()
            (expect,) = alone.feed(raw) + alone.flush()
            # repr, not ==: a random payload may carry NaN floats
            assert repr(f.msg) == repr(expect.msg) and f.msg_id == expect.msg_id
            assert f.crc_checked
            assert (f.seq, f.sysid, f.compid, f.version) == (expect.seq, expect.sysid,
                                                             expect.compid, expect.version)
            continue
        shadow = [g for g in frames if g.crc_checked and g.offset < off < g.offset + g.length]
        assert shadow, f'intact frame at {off} lost; decoded at {sorted(by_offset)}'
        event('intact frame shadowed by a CRC-valid frame in garbage')


@settings(max_examples=2500, deadline=None)
@given(s=stream(), cuts=st.lists(st.integers(0, 10_000), max_size=8))
def test_fuzz_mutated_streams_keep_every_intact_frame(s, cuts):
    data, intact = s
    dec, frames = run(data, cuts)
    check(dec, frames, intact)
    event(f'intact frames: {min(len(intact), 5)}')


@settings(max_examples=1000, deadline=None)
@given(data=st.lists(start_heavy, max_size=1500).map(bytes),
       cuts=st.lists(st.integers(0, 10_000), max_size=8))
def test_fuzz_random_bytes_never_raise_or_hang(data, cuts):
    dec, frames = run(data, cuts)
    check(dec, frames, [])


@settings(max_examples=500, deadline=None)
@given(s=stream(), cuts=st.lists(st.integers(0, 10_000), max_size=4))
def test_fuzz_byte_by_byte_feeding_finds_the_same_intact_frames(s, cuts):
    data, intact = s
    dec, frames = run(data, list(range(len(data))))
    check(dec, frames, intact)
