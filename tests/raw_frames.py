"""MAVLink frames the bridge never sends, for the decoder's tests: MAVLink 1, signed, any CRC.

The bridge writes unsigned MAVLink 2 only (``trt_bridge.framing.frame``); the decoder also reads
MAVLink 1 and signed MAVLink 2, and must skip frames of ids it does not know. These build them.
"""
import struct

from trt_bridge import codec, framing


def frame(msg_id, payload, seq=0, sysid=codec.GCS_SYSID, compid=codec.GCS_COMPID, version=2,
          crc_extra=None, signature=None):
    """``payload`` (as given: no truncation) framed as MAVLink ``version`` 1 or 2.

    ``crc_extra`` defaults to the dialect's (0 for ids it does not know); ``signature`` (13
    bytes, MAVLink 2) sets the SIGNED flag and is appended unchecked. ``ValueError`` for a
    frame that cannot be.
    """
    if crc_extra is None:
        crc_extra = codec.crc_extra(msg_id) or 0
    if len(payload) > 255 or msg_id < 0 or (signature is not None and (
            version != 2 or len(signature) != framing.SIGNATURE_LEN)):
        raise ValueError('no such frame')
    if version == 2 and msg_id < 1 << 24:
        hdr = struct.pack('<BBBBBBBHB', framing.STX_V2, len(payload),
                          framing.IFLAG_SIGNED if signature else 0, 0, seq & 0xFF, sysid, compid,
                          msg_id & 0xFFFF, msg_id >> 16)
    elif version == 1 and msg_id < 256:
        hdr = struct.pack('<BBBBBB', framing.STX_V1, len(payload), seq & 0xFF, sysid, compid,
                          msg_id)
    else:
        raise ValueError(f'id {msg_id} does not fit MAVLink {version}')
    body = hdr + payload
    crc = framing.x25crc(body[1:] + bytes([crc_extra & 0xFF]))
    return body + struct.pack('<H', crc) + (signature or b'')


def encode_v1(msg, seq=0, sysid=codec.GCS_SYSID, compid=codec.GCS_COMPID):
    """``msg`` as a MAVLink 1 frame (its payload whole, extension fields included)."""
    return frame(msg.MSG_ID, codec.pack_payload(msg, truncate=False), seq, sysid, compid, 1)
