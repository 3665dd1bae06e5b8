"""The firmware's MAVLink receiver (firmware/src/app/link.c) on the host, against the Python codec.

``make -C firmware linkhost`` builds link.c with the core and the host HAL, whose UARTs are byte
queues (build/host/liblink.so, driven through firmware/sim/link_host.c). A stream of
PARAM_REQUEST_READ frames (each asks for its own parameter index, so every answer names the
frame it answers) mixed with garbage, cut frames, signed frames, payloads longer than the
message and unknown ids goes in, in random chunks; what comes out must answer exactly the
requests that ``trt_bridge.framing.StreamDecoder`` (the reference, fuzzed on its own in
ros2_ws/src/trt_bridge/test/test_fuzz.py) accepts, in order.

The two regression cases are the shortest streams such a fuzz run found the parser losing on:
a signed frame whose signature is cut short (the frame after it was swallowed as its
signature) and a payload longer than the message's (it was accepted).
"""
import ctypes
import os
import random

import pytest
import trt_fw
from pymavlink.dialects.v20 import common as mav
from raw_frames import frame

from trt_bridge import codec, framing

LIB = os.path.join(trt_fw.BUILD, 'host', 'liblink.so')
N_PARAMS = 59
MSG_READ = mav.MAVLINK_MSG_ID_PARAM_REQUEST_READ
MSG_SET = mav.MAVLINK_MSG_ID_PARAM_SET
ParamError = codec.message_class('PARAM_ERROR')


@pytest.fixture(scope='module')
def link():
    """The host build of link.c: ``init()``, ``feed(chan, bytes)``, ``answers(chan)``."""
    trt_fw.build(['linkhost'])
    lib = ctypes.CDLL(LIB)
    lib.hal_host_uart_feed.argtypes = [ctypes.c_uint8, ctypes.c_char_p, ctypes.c_uint32]
    lib.hal_host_uart_feed.restype = ctypes.c_uint32
    lib.hal_host_uart_take.argtypes = [ctypes.c_uint8, ctypes.c_char_p, ctypes.c_uint32]
    lib.hal_host_uart_take.restype = ctypes.c_uint32
    lib.lh_rx_errors.restype = ctypes.c_uint16

    class Link:
        errors = staticmethod(lib.lh_rx_errors)

        def __init__(self):
            lib.lh_init()
            self.out = b''
            self.fed = 0

        def feed(self, data, chan=0):
            """Queue ``data`` for UART ``chan``, run link_poll, collect what it wrote."""
            assert lib.hal_host_uart_feed(chan, data, len(data)) == len(data)
            self.fed += len(data)
            for _ in range(2 + len(data) // 200):  # a poll moves at most 280 bytes
                lib.lh_poll()
                buf = ctypes.create_string_buffer(65536)
                n = lib.hal_host_uart_take(chan, buf, len(buf))
                self.out += buf.raw[:n]

        def answered(self):
            """Parameter indices of the PARAM_VALUE answers so far, in order."""
            dec = framing.StreamDecoder()
            frames = dec.feed(self.out) + dec.flush()
            return [f.msg.param_index for f in frames if isinstance(f.msg, codec.ParamValue)]

        def param_errors(self):
            dec = framing.StreamDecoder()
            return [f.msg for f in dec.feed(self.out) + dec.flush()
                    if isinstance(f.msg, ParamError)]

    return Link


def read_request(index, seq=0, signature=None, pad=0):
    """PARAM_REQUEST_READ(target 1/1, by ``index``) framed; ``pad`` zero bytes appended."""
    payload = codec.pack_payload(codec.ParamRequestRead(1, 1, '', index))
    return frame(MSG_READ, payload + bytes(pad), seq, signature=signature)


def reference(stream):
    """Indices of the valid PARAM_REQUEST_READ frames ``StreamDecoder`` finds, in order."""
    dec = framing.StreamDecoder()
    frames = dec.feed(stream) + dec.flush()
    return [f.msg.param_index for f in frames if isinstance(f.msg, codec.ParamRequestRead)
            and f.msg.target_system == 1 and 0 <= f.msg.param_index < N_PARAMS]


def test_a_frame_after_a_signed_frame_with_a_cut_signature_is_not_lost(link):
    """Regression (fuzz case): a signed frame with a cut signature, then a frame.

    The parser waited for all 13 signature bytes and took the first bytes of the next frame
    as the rest of them.
    """
    sig = bytes(range(0x30, 0x30 + 13))
    stream = read_request(7, 0, signature=sig)[:-13 + 4] + read_request(8, 1)
    assert reference(stream) == [7, 8]
    lk = link()
    lk.feed(stream + bytes(40))
    assert lk.answered() == [7, 8]
    # a whole signature (which may hold an STX) is skipped like any bytes between frames
    lk = link()
    lk.feed(read_request(3, 0, signature=b'\xfd' * 13) + read_request(4, 1) + bytes(300))
    assert lk.answered() == [3, 4]


def test_a_payload_longer_than_the_message_is_not_a_frame(link):
    """Regression (fuzz case): a PARAM_SET with 40 payload bytes (the message has 23).

    With a good CRC it was accepted and acted on; now it is rejected, counted, and the frame
    after it is read.
    """
    good = codec.pack_payload(codec.ParamSet(1, 1, 'RC_GAIN_ROLL', 0.2, 9), truncate=False)
    long_set = frame(MSG_SET, good + bytes(17))
    assert len(long_set) == 10 + 40 + 2
    empty = frame(MSG_READ, b'')
    stream = long_set + empty + read_request(54, 2)  # 54: RC_GAIN_ROLL
    assert reference(stream) == [54]
    lk = link()
    lk.feed(stream + bytes(40))
    dec = framing.StreamDecoder()
    values = [f.msg for f in dec.feed(lk.out) if isinstance(f.msg, codec.ParamValue)]
    assert [(v.param_id, v.param_index) for v in values] == [('RC_GAIN_ROLL', 54)]
    assert values[0].param_value == pytest.approx(0.3)  # the set was not taken
    assert link.errors() == 2


def test_unknown_parameter_gets_param_error(link):
    """PARAM_REQUEST_READ of a name or index the firmware does not have: PARAM_ERROR."""
    lk = link()
    by_name = codec.ParamRequestRead(1, 1, 'NO_SUCH_PARAM', -1)
    lk.feed(frame(MSG_READ, codec.pack_payload(by_name, truncate=False)) + read_request(200, 1)
            + bytes(20))
    errs = lk.param_errors()
    assert len(errs) == 2 and lk.answered() == []
    assert errs[0].error == mav.MAV_PARAM_ERROR_DOES_NOT_EXIST and errs[0].target_system == 255
    assert errs[0].param_id == 'NO_SUCH_PARAM'
    assert errs[1].param_index == 200


def _noise(rng, n):
    """Random bytes with extra start bytes, so false candidates are frequent."""
    return bytes(0xFD if rng.random() < 0.08 else rng.randrange(256) for _ in range(n))


def fuzz_stream(rng):
    """A stream of PARAM_REQUEST_READ frames (indices 0..58 shuffled) and damage around them."""
    parts = []
    for seq, index in enumerate(rng.sample(range(N_PARAMS), rng.randrange(10, N_PARAMS))):
        kind = rng.random()
        if kind < 0.15:  # signed, with a whole or a cut signature
            sig = _noise(rng, 13)
            f = read_request(index, seq, signature=sig)
            parts.append(f[:len(f) - rng.randrange(0, 14)])
        elif kind < 0.25:  # cut anywhere
            f = read_request(index, seq)
            parts.append(f[:rng.randrange(1, len(f))])
        elif kind < 0.32:  # longer than the message, good CRC
            parts.append(read_request(index, seq, pad=rng.randrange(1, 40)))
        elif kind < 0.38:  # one bit flipped
            f = bytearray(read_request(index, seq))
            f[rng.randrange(len(f))] ^= 1 << rng.randrange(8)
            parts.append(bytes(f))
        elif kind < 0.44:  # an id the firmware does not take, then the frame
            parts.append(frame(rng.choice([0, 33, 74, 147, 253, 4242]),
                               _noise(rng, rng.randrange(1, 60)), seq))
            parts.append(read_request(index, seq))
        else:
            parts.append(read_request(index, seq))
        if rng.random() < 0.3:
            parts.append(_noise(rng, rng.randrange(1, 30)))
    return b''.join(parts) + bytes(300)  # trailing zeros complete any false candidate


@pytest.mark.parametrize('seed', range(40))
def test_fuzzed_streams_answer_what_the_reference_decoder_accepts(link, seed):
    rng = random.Random(seed)
    stream = fuzz_stream(rng)
    want = reference(stream)
    lk = link()
    i = 0
    while i < len(stream):
        n = rng.randrange(1, 120)
        lk.feed(stream[i:i + n])
        i += n
    assert lk.answered() == want
