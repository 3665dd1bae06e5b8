"""MAVLink framing of the flight-controller link: X.25 CRC, frames, the stream decoder; no I/O.

The bridge sends MAVLink 2 (:func:`encode`, :func:`frame`: unsigned, payload zero-truncated) and
reads MAVLink 1 and 2. Framing is done here, not by pymavlink's ``parse_char``:
:class:`StreamDecoder` scans for start bytes, parses the header, checks the X.25 CRC
(CRC-16/MCRF4XX with the message's CRC_EXTRA from pymavlink's ``common`` tables) and only then
hands the verified payload to :func:`trt_bridge.codec.decode_payload`. The decoder never raises
on any input and never waits on bytes it can prove it does not need (see :class:`StreamDecoder`
for the exact rules).
"""
from __future__ import annotations

import binascii
import re
import struct
from dataclasses import dataclass

from trt_bridge import codec
from trt_bridge.codec import GCS_COMPID, GCS_SYSID

STX_V2 = 0xFD
STX_V1 = 0xFE
HEADER_LEN_V2 = 10
HEADER_LEN_V1 = 6
CRC_LEN = 2
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01
MAX_FRAME_LEN = HEADER_LEN_V2 + 255 + CRC_LEN + SIGNATURE_LEN  # 280 bytes
_HEADER_V2 = struct.Struct('<BBBBBBBHB')

# id -> (largest payload [B], CRC_EXTRA as one byte) of every message of the dialect
_LIMITS = {mid: (pm.unpacker.size, bytes((pm.crc_extra,)))
           for mid, pm in codec.mavlink.mavlink_map.items()}

# X.25 / CRC-16/MCRF4XX (reflected 0x1021, init 0xFFFF), computed in C via binascii: a
# reflected CRC is the bit reversal of the plain CRC of the bit-reversed bytes.
_REV8 = bytes(int(f'{i:08b}'[::-1], 2) for i in range(256))
_REV16 = [int(f'{i:016b}'[::-1], 2) for i in range(1 << 16)]


def x25crc(data: bytes) -> int:
    """Return the MAVLink X.25 checksum (CRC-16/MCRF4XX) of ``data`` as an int in [0, 65535]."""
    return _REV16[binascii.crc_hqx(data.translate(_REV8), 0xFFFF)]


def frame(msg_id: int, payload: bytes, seq: int = 0, sysid: int = GCS_SYSID,
          compid: int = GCS_COMPID) -> bytes:
    """``payload`` (packed, no truncation applied) as one unsigned MAVLink 2 frame.

    The CRC takes the dialect's CRC_EXTRA (0 for ids it does not know); ``seq`` is taken
    modulo 256. ``ValueError`` for a payload over 255 bytes or an id beyond 24 bits.
    """
    if len(payload) > 255 or not 0 <= msg_id < (1 << 24):
        raise ValueError(f'no MAVLink 2 frame for id {msg_id} with {len(payload)} bytes')
    body = _HEADER_V2.pack(STX_V2, len(payload), 0, 0, seq & 0xFF, sysid & 0xFF, compid & 0xFF,
                           msg_id & 0xFFFF, msg_id >> 16) + payload
    extra = _LIMITS.get(msg_id, (0, b'\x00'))[1]
    return body + struct.pack('<H', x25crc(body[1:] + extra))


def encode(msg: codec.Message | codec.Unknown, seq: int = 0, sysid: int = GCS_SYSID,
           compid: int = GCS_COMPID) -> bytes:
    """``msg`` as one MAVLink 2 frame (zero-truncated payload, :func:`codec.pack_payload`).

    ``ValueError`` for values that do not fit their fields.
    """
    msg_id = msg.msg_id if isinstance(msg, codec.Unknown) else msg.MSG_ID
    return frame(msg_id, codec.pack_payload(msg), seq, sysid, compid)


@dataclass(frozen=True)
class Frame:
    """One accepted frame: the decoded ``msg`` plus its header.

    ``version`` is 1 or 2, ``offset`` the stream position [bytes since the decoder started] of
    its start byte, ``crc_checked`` False only for ids the dialect does not know.
    """

    msg: codec.Message | codec.Unknown
    msg_id: int
    seq: int
    sysid: int
    compid: int
    version: int = 2
    signed: bool = False
    offset: int = 0
    length: int = 0
    crc_checked: bool = True


_START = re.compile(b'[\xfd\xfe]')


@dataclass
class DecoderStats:
    """Counters of a :class:`StreamDecoder` (all monotonic, since construction).

    ``frames_ok``: CRC-verified frames of known ids (v1 and v2); ``frames_v1``: of those, MAVLink
    1; ``unknown_messages``: frames of ids the dialect does not know, skipped by their length
    field; ``crc_errors``: complete candidates whose CRC failed (and that were not cut short by
    a later frame); ``truncated``: candidates cut short, i.e. a valid frame began inside their
    span; ``garbage_bytes``: bytes not part of any accepted frame; ``sequence_gaps``: frames
    missed according to the per-(sysid, compid) sequence number (mod 256); ``bytes_in``: total
    bytes fed.
    """

    frames_ok: int = 0
    frames_v1: int = 0
    unknown_messages: int = 0
    crc_errors: int = 0
    truncated: int = 0
    garbage_bytes: int = 0
    sequence_gaps: int = 0
    bytes_in: int = 0


class StreamDecoder:
    """Incremental MAVLink 1/2 frame scanner; ``feed(data)`` returns the frames completed.

    Rules, applied at each start byte (0xFD v2, 0xFE v1) in stream order:

    - A header with impossible content (unknown incompat flags; a known id with an empty
      payload or a payload longer than the message) is garbage: skip one byte.
    - A complete candidate of a known id with a good CRC is accepted and consumed whole.  With a
      bad CRC it is rejected and scanning restarts at the NEXT byte, so a partial header at the
      end of a garbage run never swallows a real frame that follows it.
    - An incomplete candidate waits for more bytes, unless a complete CRC-valid frame already
      starts later in the buffer: then the candidate can never be a frame (a real one would
      not contain it) and is dropped as truncated.
    - A candidate of an id the dialect does not know (no CRC_EXTRA, unverifiable) is skipped by
      its length field and counted as unknown, unless a CRC-valid frame starts inside its span,
      in which case that frame wins.
    - Between frames, bytes are counted as garbage.  A rejected candidate counts once, as
      ``truncated`` if a valid frame starts inside its span, else as a CRC error; candidates
      starting inside a rejected candidate's span are not counted again.

    Nothing in ``feed`` raises; every loop step consumes at least one byte or returns, so it
    cannot hang; the buffer holds at most two maximal frames (2 x 280 bytes) past the last
    decision.
    """

    def __init__(self, track_sequence: bool = True) -> None:
        self.stats = DecoderStats()
        self._buf = bytearray()
        self._i = 0  # scan index into _buf
        self._base = 0  # stream offset of _buf[0]
        self._last_seq: dict[tuple[int, int], int] = {}
        self._track_seq = track_sequence
        self._fail_end = -1  # stream offset where the pending rejected candidate ends

    @property
    def buffered(self) -> int:
        """Bytes held waiting for a frame to complete."""
        return len(self._buf) - self._i

    def feed(self, data: bytes) -> list[Frame]:
        """Add received bytes; return the frames they complete (in stream order). Never raises."""
        out: list[Frame] = []
        try:
            self.stats.bytes_in += len(data)
            self._buf += data
            self._scan(out)
        except Exception:  # defensive: drop the buffer rather than raise
            self._i = len(self._buf)
            self.stats.garbage_bytes += self.buffered
        finally:
            if self._i:
                del self._buf[:self._i]
                self._base += self._i
                self._i = 0
        return out

    def flush(self) -> list[Frame]:
        """End of stream: discard (and count) the bytes still waiting; return frames they held.

        Frames it can still complete: a CRC-valid signed frame whose signature the end of the
        stream cut off, and frames held back because a candidate inside them might still have
        completed.
        """
        out: list[Frame] = []
        try:
            while self.buffered:
                p = self._i
                kind, flen, msg_id = self._probe(p)
                if kind == 'sigwait':
                    self.stats.truncated += 1
                    self._accept(p, flen - SIGNATURE_LEN, msg_id, True, out)
                elif kind == 'ok':  # signed, was waiting on a candidate inside its signature
                    self._accept(p, flen, msg_id, True, out)
                elif kind == 'unknown':  # was waiting on a candidate inside its span
                    self._accept(p, flen, msg_id, False, out)
                else:
                    break
                self._scan(out)
        except Exception:  # defensive: never raise
            pass
        n = self.buffered
        if self._fail_end != -1:
            self.stats.crc_errors += 1
            self._fail_end = -1
        elif n and self._buf[self._i] in (STX_V1, STX_V2):
            self.stats.truncated += 1
        self.stats.garbage_bytes += n
        self._buf.clear()
        self._base += self._i + n
        self._i = 0
        return out

    # -- internals -------------------------------------------------------------------------

    def _skip(self, n: int) -> None:
        """Discard ``n`` bytes at the scan point as garbage."""
        self.stats.garbage_bytes += n
        self._i += n

    def _settle(self) -> None:
        """Resolve a rejected candidate whose span the scan point has passed: a CRC error."""
        if self._fail_end != -1 and self._fail_end <= self._base + self._i:
            self.stats.crc_errors += 1
            self._fail_end = -1

    def _probe(self, i: int) -> tuple[str, int, int]:
        """Classify the candidate at buffer index ``i`` (a start byte).

        Returns ``(kind, frame_len, msg_id)`` with kind one of ``short`` (header incomplete),
        ``bad`` (impossible header), ``ok``, ``crc`` (complete, bad CRC), ``wait`` (known id,
        incomplete), ``sigwait`` (CRC good, signature incomplete), ``unknown`` (complete, unknown
        id), ``unknown_wait``.
        """
        buf = self._buf
        n = len(buf)
        v2 = buf[i] == STX_V2
        if v2:
            if n - i < HEADER_LEN_V2:
                return 'short', 0, 0
            plen = buf[i + 1]
            iflags = buf[i + 2]
            if iflags & ~IFLAG_SIGNED:
                return 'bad', 0, 0
            msg_id = buf[i + 7] | (buf[i + 8] << 8) | (buf[i + 9] << 16)
            hdr = HEADER_LEN_V2
            flen = hdr + plen + CRC_LEN + (SIGNATURE_LEN if iflags else 0)
        else:
            if n - i < HEADER_LEN_V1:
                return 'short', 0, 0
            plen = buf[i + 1]
            msg_id = buf[i + 5]
            hdr = HEADER_LEN_V1
            flen = hdr + plen + CRC_LEN
        limits = _LIMITS.get(msg_id)
        if limits is None:
            return ('unknown' if n - i >= flen else 'unknown_wait'), flen, msg_id
        if plen > limits[0] or plen == 0:
            return 'bad', 0, 0
        end = i + hdr + plen
        if n < end + CRC_LEN:
            return 'wait', flen, msg_id
        crc = buf[end] | (buf[end + 1] << 8)
        if crc != x25crc(bytes(buf[i + 1:end]) + limits[1]):
            return 'crc', flen, msg_id
        if n - i < flen:
            return 'sigwait', flen, msg_id  # CRC good, signature still arriving
        return 'ok', flen, msg_id

    def _next_valid(self, start: int, stop: int | None = None) -> int:
        """Buffer index of the first CRC-valid frame starting in [start, stop), or -1.

        A signed frame counts once its CRC is in, even if its signature is still arriving.
        """
        stop = len(self._buf) if stop is None else min(stop, len(self._buf))
        j = start
        while j < stop:
            m = _START.search(self._buf, j, stop)
            if m is None:
                return -1
            j = m.start()
            if self._probe(j)[0] in ('ok', 'sigwait'):  # CRC-verified
                return j
            j += 1
        return -1

    def _pending_inside(self, start: int, stop: int) -> bool:
        """True if a known-id candidate starting in [start, stop) is still incomplete."""
        stop = min(stop, len(self._buf))
        j = start
        while j < stop:
            m = _START.search(self._buf, j, stop)
            if m is None:
                return False
            j = m.start()
            if self._probe(j)[0] in ('wait', 'short'):
                return True
            j += 1
        return False

    def _scan(self, out: list[Frame]) -> None:
        buf = self._buf
        while self._i < len(buf):
            self._settle()
            m = _START.search(buf, self._i)
            if m is None:
                self._skip(len(buf) - self._i)
                self._settle()
                return
            p = m.start()
            if p > self._i:
                self._skip(p - self._i)
                self._settle()
            kind, flen, msg_id = self._probe(p)
            if kind in ('ok', 'sigwait') and flen > SIGNATURE_LEN and buf[p] == STX_V2 \
                    and buf[p + 2] & IFLAG_SIGNED:
                # the 13 signature bytes are not covered by the CRC: a valid frame starting
                # among them means the signature was cut off, and the frame ends at its CRC
                k = self._next_valid(p + flen - SIGNATURE_LEN, p + flen)
                if k >= 0:
                    self.stats.truncated += 1
                    self._accept(p, flen - SIGNATURE_LEN, msg_id, True, out)
                    continue
                if kind == 'sigwait':
                    return  # wait for the rest of the signature
                if self._pending_inside(p + flen - SIGNATURE_LEN, p + flen) \
                        and self._next_valid(p + flen) < 0:
                    return  # a frame may be starting among the signature bytes: wait
            if kind == 'ok':
                self._accept(p, flen, msg_id, True, out)
            elif kind == 'bad':
                self._skip(1)
                self._settle()
            elif kind == 'crc':
                if self._fail_end == -1:
                    self._fail_end = self._base + p + flen
                self._skip(1)
            elif kind == 'unknown':
                if self._next_valid(p + 1, p + flen) >= 0:
                    self._skip(1)  # a verified frame inside: this header was garbage
                    self._settle()
                elif self._pending_inside(p + 1, p + flen) and self._next_valid(p + flen) < 0:
                    return  # an inner candidate could still verify: wait for more bytes
                else:
                    self._accept(p, flen, msg_id, False, out)
            else:  # 'wait', 'unknown_wait', 'short': incomplete
                k = self._next_valid(p + 1) if kind != 'short' else -1
                if k < 0:
                    return  # need more bytes
                if self._fail_end == -1:
                    self.stats.truncated += 1  # else counted with the enclosing candidate
                self._skip(k - p)

    def _accept(self, p: int, flen: int, msg_id: int, checked: bool, out: list[Frame]) -> None:
        """Accept the frame at buffer index ``p`` (== scan point), emit it, update counters."""
        buf = self._buf
        v2 = buf[p] == STX_V2
        if v2:
            plen, iflags, seq, sysid, compid = buf[p + 1], buf[p + 2], buf[p + 4], buf[p + 5], \
                buf[p + 6]
            payload = bytes(buf[p + HEADER_LEN_V2:p + HEADER_LEN_V2 + plen])
        else:
            plen, iflags, seq, sysid, compid = buf[p + 1], 0, buf[p + 2], buf[p + 3], buf[p + 4]
            payload = bytes(buf[p + HEADER_LEN_V1:p + HEADER_LEN_V1 + plen])
        offset = self._base + p
        if self._fail_end != -1:
            if self._fail_end > offset:
                self.stats.truncated += 1  # the rejected candidate was cut short by this frame
            else:
                self.stats.crc_errors += 1
            self._fail_end = -1
        self._i = p + flen
        st = self.stats
        if checked:
            st.frames_ok += 1
            if not v2:
                st.frames_v1 += 1
        else:
            st.unknown_messages += 1
        if self._track_seq:
            key = (sysid, compid)
            last = self._last_seq.get(key)
            if last is not None:
                st.sequence_gaps += (seq - last - 1) & 0xFF
            self._last_seq[key] = seq
        msg = codec.decode_payload(msg_id, payload) if checked else codec.Unknown(msg_id, payload)
        out.append(Frame(msg, msg_id, seq, sysid, compid, 2 if v2 else 1,
                         bool(iflags & IFLAG_SIGNED), offset, flen, checked))
