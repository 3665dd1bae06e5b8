"""MAVLink 2 (and 1) codec for the flight-controller link: bytes <-> dataclasses, no I/O.

Framing is done here, not by pymavlink's ``parse_char``: :class:`StreamDecoder` scans for start
bytes, parses the header, checks the X.25 CRC (CRC-16/MCRF4XX with the message's CRC_EXTRA from
pymavlink's ``common`` tables) and only then hands the verified payload to pymavlink's
per-message layout tables to unpack.  The decoder never raises on any input and never waits on
bytes it can prove it does not need (see :class:`StreamDecoder` for the exact rules).

Units and frames follow MAVLink's ``common.xml`` (FRD body, NED world, ZYX Euler angles); this
module does not convert: :mod:`trt_bridge.frames` turns them into the project's.
"""
from __future__ import annotations

import binascii
import dataclasses
import math
import re
import struct
from dataclasses import dataclass, field
from typing import Any, ClassVar, Union

from pymavlink.dialects.v20 import common as _mav

STX_V2 = 0xFD
STX_V1 = 0xFE
HEADER_LEN_V2 = 10
HEADER_LEN_V1 = 6
CRC_LEN = 2
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01
MAX_FRAME_LEN = HEADER_LEN_V2 + 255 + CRC_LEN + SIGNATURE_LEN  # 280 bytes

GCS_SYSID = 255
GCS_COMPID = _mav.MAV_COMP_ID_MISSIONPLANNER  # 190
FC_SYSID = 1
FC_COMPID = _mav.MAV_COMP_ID_AUTOPILOT1  # 1

MAV_PARAM_TYPE_REAL32 = _mav.MAV_PARAM_TYPE_REAL32
MAV_TYPE_GCS = _mav.MAV_TYPE_GCS
MAV_TYPE_TRICOPTER = _mav.MAV_TYPE_TRICOPTER
MAV_AUTOPILOT_INVALID = _mav.MAV_AUTOPILOT_INVALID
MAV_AUTOPILOT_GENERIC = _mav.MAV_AUTOPILOT_GENERIC

# HIL_SENSOR.fields_updated bits (HIL_SENSOR_UPDATED_FLAGS).
HIL_SENSOR_ACCEL = 0x007
HIL_SENSOR_GYRO = 0x038
HIL_SENSOR_MAG = 0x1C0
HIL_SENSOR_BARO = 0x1A00  # abs_pressure | pressure_alt | temperature
HIL_SENSOR_ALL = HIL_SENSOR_ACCEL | HIL_SENSOR_GYRO | HIL_SENSOR_MAG | HIL_SENSOR_BARO

# --------------------------------------------------------------------------------------------
# CRC: X.25 / CRC-16/MCRF4XX (reflected 0x1021, init 0xFFFF), computed in C via binascii.
# A reflected CRC equals the bit reversal of the plain CRC of the bit-reversed bytes.
_REV8 = bytes(int(f'{i:08b}'[::-1], 2) for i in range(256))
_REV16 = [int(f'{i:016b}'[::-1], 2) for i in range(1 << 16)]


def x25crc(data: bytes) -> int:
    """Return the MAVLink X.25 checksum (CRC-16/MCRF4XX) of ``data`` as an int in [0, 65535]."""
    return _REV16[binascii.crc_hqx(data.translate(_REV8), 0xFFFF)]


# --------------------------------------------------------------------------------------------
# Dataclasses.  Each carries MSG_ID and a to/from mapping of pymavlink field names.


def _s(b: Any) -> str:
    """Turn a pymavlink char[] field (bytes or str) into str, NUL-terminated, never raising."""
    if isinstance(b, bytes):
        return b.split(b'\x00', 1)[0].decode('latin-1')
    return str(b).split('\x00', 1)[0]


def _b(s: str, n: int) -> bytes:
    """Encode a str for a char[n] field (latin-1, truncated to n bytes)."""
    return s.encode('latin-1', errors='replace')[:n]


@dataclass(frozen=True)
class Heartbeat:
    """HEARTBEAT (#0): liveness and mode of a MAVLink system, sent at 1 Hz by each side.

    ``type`` is MAV_TYPE (TRICOPTER = 15 for the FC, GCS = 6 for us), ``autopilot`` MAV_AUTOPILOT,
    ``base_mode`` MAV_MODE_FLAG bits (armed = 128), ``custom_mode`` the flight mode (the FC:
    ArduCopter's numbers, 0 STABILIZE, 9 LAND in its failsafe), ``system_status`` MAV_STATE.
    """

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_HEARTBEAT
    type: int = MAV_TYPE_GCS
    autopilot: int = MAV_AUTOPILOT_INVALID
    base_mode: int = 0
    custom_mode: int = 0
    system_status: int = _mav.MAV_STATE_ACTIVE
    mavlink_version: int = 3

    def _fields(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def _from(cls, f: dict) -> Heartbeat:
        return cls(f['type'], f['autopilot'], f['base_mode'], f['custom_mode'],
                   f['system_status'], f['mavlink_version'])


@dataclass(frozen=True)
class Attitude:
    """ATTITUDE (#30): the firmware's attitude estimate, 150 Hz, in MAVLink's frames.

    ``roll``, ``pitch``, ``yaw`` [rad]: ZYX Euler angles of the FRD body -> NED world rotation
    (nose up, right wing down, clockwise positive); ``rollspeed``, ``pitchspeed``, ``yawspeed``
    [rad/s]: FRD body rates. ``time_boot_ms`` [ms]. :mod:`trt_bridge.frames` converts.
    """

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_ATTITUDE
    time_boot_ms: int = 0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    rollspeed: float = 0.0
    pitchspeed: float = 0.0
    yawspeed: float = 0.0

    def _fields(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def _from(cls, f: dict) -> Attitude:
        return cls(f['time_boot_ms'], f['roll'], f['pitch'], f['yaw'],
                   f['rollspeed'], f['pitchspeed'], f['yawspeed'])


@dataclass(frozen=True)
class ServoOutputRaw:
    """SERVO_OUTPUT_RAW (#36): output pulse widths [us] of channels 1..16, ``time_usec`` [us].

    On the TRT board channels 1..3 are the ESCs of motors 1..3 and 4..6 the tilt servos a1..a3
    (1000..2000 us pulses, thesis eq. 2.3).
    """

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW
    time_usec: int = 0
    port: int = 0
    servo_raw: tuple[int, ...] = (0,) * 16

    def _fields(self) -> dict:
        raw = _pad(self.servo_raw, 16, 0)
        f = {'time_usec': self.time_usec, 'port': self.port}
        f.update({f'servo{i + 1}_raw': raw[i] for i in range(16)})
        return f

    @classmethod
    def _from(cls, f: dict) -> ServoOutputRaw:
        return cls(f['time_usec'], f['port'], tuple(f[f'servo{i + 1}_raw'] for i in range(16)))


@dataclass(frozen=True)
class RcChannels:
    """RC_CHANNELS (#65): receiver pulse widths [us] of channels 1..18 (UINT16_MAX = unused).

    ``chancount`` is the number of channels received, ``rssi`` 0..254 (255 = unknown),
    ``time_boot_ms`` [ms].
    """

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_RC_CHANNELS
    time_boot_ms: int = 0
    chancount: int = 0
    chan_raw: tuple[int, ...] = (0,) * 18
    rssi: int = 255

    def _fields(self) -> dict:
        raw = _pad(self.chan_raw, 18, 0)
        f = {'time_boot_ms': self.time_boot_ms, 'chancount': self.chancount, 'rssi': self.rssi}
        f.update({f'chan{i + 1}_raw': raw[i] for i in range(18)})
        return f

    @classmethod
    def _from(cls, f: dict) -> RcChannels:
        return cls(f['time_boot_ms'], f['chancount'],
                   tuple(f[f'chan{i + 1}_raw'] for i in range(18)), f['rssi'])


@dataclass(frozen=True)
class RcChannelsOverride:
    """RC_CHANNELS_OVERRIDE (#70): pilot inputs from ROS (``/trt/rc``) to the FC, pulses [us].

    0 = release the channel to the receiver, UINT16_MAX = ignore (channels 1..8); the MAVLink
    spec's meaning for channels 9..18 is 0/UINT16_MAX = ignore.
    """

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE
    target_system: int = FC_SYSID
    target_component: int = FC_COMPID
    chan_raw: tuple[int, ...] = (0,) * 18

    def _fields(self) -> dict:
        raw = _pad(self.chan_raw, 18, 0)
        f = {'target_system': self.target_system, 'target_component': self.target_component}
        f.update({f'chan{i + 1}_raw': raw[i] for i in range(18)})
        return f

    @classmethod
    def _from(cls, f: dict) -> RcChannelsOverride:
        return cls(f['target_system'], f['target_component'],
                   tuple(f[f'chan{i + 1}_raw'] for i in range(18)))


@dataclass(frozen=True)
class NamedValueInt:
    """NAMED_VALUE_INT (#252): a named int32; the firmware's loop timing in CPU cycles.

    Names used by the firmware: ``LOOP_CYC`` (whole 300 Hz loop), ``CTRL_CYC`` (LQR step),
    ``EST_CYC`` (attitude filter); at 16 MHz one cycle is 62.5 ns and the loop budget is 53,333
    cycles.  ``name`` is at most 10 characters, ``time_boot_ms`` [ms].
    """

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_NAMED_VALUE_INT
    time_boot_ms: int = 0
    name: str = ''
    value: int = 0

    def _fields(self) -> dict:
        return {'time_boot_ms': self.time_boot_ms, 'name': _b(self.name, 10), 'value': self.value}

    @classmethod
    def _from(cls, f: dict) -> NamedValueInt:
        return cls(f['time_boot_ms'], _s(f['name']), f['value'])


@dataclass(frozen=True)
class ParamValue:
    """PARAM_VALUE (#22): one parameter as the FC holds it (answer to a set or a request).

    ``param_value`` is the value as float32 (``param_type`` MAV_PARAM_TYPE, REAL32 = 9),
    ``param_count`` the number of parameters on the FC, ``param_index`` this one's index
    (65535 when not known).
    """

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_PARAM_VALUE
    param_id: str = ''
    param_value: float = 0.0
    param_type: int = MAV_PARAM_TYPE_REAL32
    param_count: int = 0
    param_index: int = 0

    def _fields(self) -> dict:
        f = dataclasses.asdict(self)
        f['param_id'] = _b(self.param_id, 16)
        return f

    @classmethod
    def _from(cls, f: dict) -> ParamValue:
        return cls(_s(f['param_id']), f['param_value'], f['param_type'], f['param_count'],
                   f['param_index'])


@dataclass(frozen=True)
class ParamSet:
    """PARAM_SET (#23): ask the FC to set ``param_id`` to ``param_value`` (float32).

    The FC answers with a PARAM_VALUE carrying the value it now holds (the old value on refusal).
    """

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_PARAM_SET
    target_system: int = FC_SYSID
    target_component: int = FC_COMPID
    param_id: str = ''
    param_value: float = 0.0
    param_type: int = MAV_PARAM_TYPE_REAL32

    def _fields(self) -> dict:
        f = dataclasses.asdict(self)
        f['param_id'] = _b(self.param_id, 16)
        return f

    @classmethod
    def _from(cls, f: dict) -> ParamSet:
        return cls(f['target_system'], f['target_component'], _s(f['param_id']),
                   f['param_value'], f['param_type'])


@dataclass(frozen=True)
class ParamRequestList:
    """PARAM_REQUEST_LIST (#21): ask the FC to send every parameter as PARAM_VALUE."""

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_PARAM_REQUEST_LIST
    target_system: int = FC_SYSID
    target_component: int = FC_COMPID

    def _fields(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def _from(cls, f: dict) -> ParamRequestList:
        return cls(f['target_system'], f['target_component'])


@dataclass(frozen=True)
class ParamRequestRead:
    """PARAM_REQUEST_READ (#20): ask for one parameter by ``param_id``, or by ``param_index``.

    ``param_index`` = -1 means "use ``param_id``".
    """

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_PARAM_REQUEST_READ
    target_system: int = FC_SYSID
    target_component: int = FC_COMPID
    param_id: str = ''
    param_index: int = -1

    def _fields(self) -> dict:
        f = dataclasses.asdict(self)
        f['param_id'] = _b(self.param_id, 16)
        return f

    @classmethod
    def _from(cls, f: dict) -> ParamRequestRead:
        return cls(f['target_system'], f['target_component'], _s(f['param_id']),
                   f['param_index'])


@dataclass(frozen=True)
class HilSensor:
    """HIL_SENSOR (#107): the plant's IMU, magnetometer and barometer, bridge -> FC, 300 Hz.

    Body frame of the sensors as the firmware expects them. ``acc`` [m/s^2] (specific force),
    ``gyro`` [rad/s], ``mag`` [gauss], ``abs_pressure`` and ``diff_pressure`` [hPa],
    ``pressure_alt`` [m], ``temperature`` [degC], ``fields_updated`` HIL_SENSOR_UPDATED_FLAGS
    bitmask (see ``HIL_SENSOR_*``), ``time_usec`` [us], ``id`` sensor instance.
    """

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_HIL_SENSOR
    time_usec: int = 0
    acc: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyro: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mag: tuple[float, float, float] = (0.0, 0.0, 0.0)
    abs_pressure: float = 0.0
    diff_pressure: float = 0.0
    pressure_alt: float = 0.0
    temperature: float = 0.0
    fields_updated: int = HIL_SENSOR_ALL
    id: int = 0

    def _fields(self) -> dict:
        ax, ay, az = self.acc
        gx, gy, gz = self.gyro
        mx, my, mz = self.mag
        return {'time_usec': self.time_usec, 'xacc': ax, 'yacc': ay, 'zacc': az,
                'xgyro': gx, 'ygyro': gy, 'zgyro': gz, 'xmag': mx, 'ymag': my, 'zmag': mz,
                'abs_pressure': self.abs_pressure, 'diff_pressure': self.diff_pressure,
                'pressure_alt': self.pressure_alt, 'temperature': self.temperature,
                'fields_updated': self.fields_updated, 'id': self.id}

    @classmethod
    def _from(cls, f: dict) -> HilSensor:
        return cls(f['time_usec'], (f['xacc'], f['yacc'], f['zacc']),
                   (f['xgyro'], f['ygyro'], f['zgyro']), (f['xmag'], f['ymag'], f['zmag']),
                   f['abs_pressure'], f['diff_pressure'], f['pressure_alt'], f['temperature'],
                   f['fields_updated'], f['id'])


@dataclass(frozen=True)
class HilActuatorControls:
    """HIL_ACTUATOR_CONTROLS (#93): what the firmware would output, FC -> bridge, 300 Hz.

    ``controls[0:6]`` = ``u = [F1, F2, F3, a1, a2, a3]``: thrusts [N] and tilt angles [rad]
    (CONVENTIONS.md); ``controls[6:16]`` unused (0). ``mode`` MAV_MODE_FLAG bits, ``flags``
    (bit 0 = lockstep), ``time_usec`` [us] (echoes the HIL_SENSOR it answers).
    """

    MSG_ID: ClassVar[int] = _mav.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
    time_usec: int = 0
    controls: tuple[float, ...] = (0.0,) * 16
    mode: int = 0
    flags: int = 0

    @classmethod
    def from_inputs(cls, time_usec: int, u: Any, mode: int = 0, flags: int = 0
                    ) -> HilActuatorControls:
        """Build from ``u = [F1, F2, F3, a1, a2, a3]`` (N, N, N, rad, rad, rad)."""
        u = [float(x) for x in u]
        if len(u) != 6:
            raise ValueError(f'u must have 6 entries [F1, F2, F3, a1, a2, a3], got {len(u)}')
        return cls(time_usec, tuple(u) + (0.0,) * 10, mode, flags)

    @property
    def inputs(self) -> tuple[float, ...]:
        """``u = [F1, F2, F3, a1, a2, a3]`` in N and rad (controls[0:6])."""
        return tuple(self.controls[:6])

    def _fields(self) -> dict:
        return {'time_usec': self.time_usec, 'controls': list(_pad(self.controls, 16, 0.0)),
                'mode': self.mode, 'flags': self.flags}

    @classmethod
    def _from(cls, f: dict) -> HilActuatorControls:
        return cls(f['time_usec'], tuple(f['controls']), f['mode'], f['flags'])


@dataclass(frozen=True)
class Unknown:
    """Any other frame: ``msg_id`` and raw ``payload`` bytes (MAVLink 2 zero-truncated).

    ``name`` and ``fields`` are filled when pymavlink's common dialect knows the id (the CRC was
    then checked); for ids it does not know both are empty and the CRC could not be checked
    (no CRC_EXTRA), so the frame was accepted on its header alone.
    """

    msg_id: int = 0
    payload: bytes = b''
    name: str = ''
    fields: dict = field(default_factory=dict, compare=False)


Message = Union[Heartbeat, Attitude, ServoOutputRaw, RcChannels, RcChannelsOverride,
                NamedValueInt, ParamValue, ParamSet, ParamRequestList, ParamRequestRead,
                HilSensor, HilActuatorControls, Unknown]

MESSAGE_TYPES: tuple[type, ...] = (
    Heartbeat, Attitude, ServoOutputRaw, RcChannels, RcChannelsOverride, NamedValueInt,
    ParamValue, ParamSet, ParamRequestList, ParamRequestRead, HilSensor, HilActuatorControls)
_BY_ID: dict[int, type] = {t.MSG_ID: t for t in MESSAGE_TYPES}


def _pad(seq: Any, n: int, fill: Any) -> tuple:
    """Return ``seq`` as a tuple padded with ``fill`` (or cut) to length ``n``."""
    t = tuple(seq)[:n]
    return t + (fill,) * (n - len(t))


@dataclass(frozen=True)
class Frame:
    """One accepted frame: the decoded ``msg`` plus its header.

    ``version`` is 1 or 2, ``offset`` the stream position [bytes since the decoder started] of
    its start byte, ``crc_checked`` False only for ids the dialect does not know.
    """

    msg: Message
    msg_id: int
    seq: int
    sysid: int
    compid: int
    version: int = 2
    signed: bool = False
    offset: int = 0
    length: int = 0
    crc_checked: bool = True


# --------------------------------------------------------------------------------------------
# Payload layout tables (from pymavlink's generated dialect).


class _Layout:
    """Wire layout of one message id: CRC_EXTRA, full payload size, unpacker, field order."""

    __slots__ = ('msg_id', 'name', 'crc_extra', 'extra_byte', 'size', 'unpacker',
                 'fieldnames', 'plan', 'cls')

    def __init__(self, cls: Any) -> None:
        self.cls = cls
        self.msg_id = cls.id
        self.name = cls.msgname
        self.crc_extra = cls.crc_extra
        self.extra_byte = bytes((cls.crc_extra,))
        self.unpacker = cls.unpacker
        self.size = cls.unpacker.size
        self.fieldnames = list(cls.fieldnames)
        order, lens = cls.orders, cls.lengths
        self.plan = []
        for i in range(len(order)):
            o = order[i]
            self.plan.append((sum(lens[:o]), lens[o]))

    def unpack(self, payload: bytes) -> dict:
        """Unpack a verified payload (zero-extended to full size) into ``{field: value}``."""
        if len(payload) < self.size:
            payload = payload + bytes(self.size - len(payload))
        t = self.unpacker.unpack(payload[:self.size])
        out = {}
        for name, (tip, n) in zip(self.fieldnames, self.plan):
            v = t[tip]
            if n != 1 and not isinstance(v, bytes):
                v = list(t[tip:tip + n])
            out[name] = v
        return out


_LAYOUTS: dict[int, _Layout] = {mid: _Layout(c) for mid, c in _mav.mavlink_map.items()}


def crc_extra(msg_id: int) -> int | None:
    """Return the CRC_EXTRA byte of ``msg_id`` in the common dialect, or None if unknown."""
    lay = _LAYOUTS.get(msg_id)
    return None if lay is None else lay.crc_extra


# --------------------------------------------------------------------------------------------
# Encoding.

_PACKERS: dict[tuple[int, int], Any] = {}


def _packer(sysid: int, compid: int) -> Any:
    key = (sysid, compid)
    mav = _PACKERS.get(key)
    if mav is None:
        mav = _mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        _PACKERS[key] = mav
    return mav


def frame_raw(msg_id: int, payload: bytes, seq: int = 0, sysid: int = GCS_SYSID,
              compid: int = GCS_COMPID, version: int = 2, crc_extra_byte: int | None = None,
              signature: bytes | None = None) -> bytes:
    """Frame an already-packed ``payload`` (no truncation applied) as MAVLink 1 or 2.

    ``crc_extra_byte`` defaults to the dialect's CRC_EXTRA (0 for unknown ids), so tests can
    build frames of ids the dialect does not know.  ``signature`` (13 bytes, MAVLink 2 only)
    sets the SIGNED incompat flag and is appended unchecked.  Raises ValueError for impossible
    frames.
    """
    if crc_extra_byte is None:
        crc_extra_byte = crc_extra(msg_id) or 0
    if len(payload) > 255:
        raise ValueError(f'payload of {len(payload)} bytes > 255')
    if version == 2:
        if not 0 <= msg_id < (1 << 24):
            raise ValueError(f'msg_id {msg_id} out of 24-bit range')
        if signature is not None and len(signature) != SIGNATURE_LEN:
            raise ValueError(f'signature must be {SIGNATURE_LEN} bytes')
        iflags = IFLAG_SIGNED if signature is not None else 0
        hdr = struct.pack('<BBBBBBBHB', STX_V2, len(payload), iflags, 0, seq & 0xFF,
                          sysid & 0xFF, compid & 0xFF, msg_id & 0xFFFF, msg_id >> 16)
    elif version == 1:
        if not 0 <= msg_id < 256 or signature is not None:
            raise ValueError(f'msg_id {msg_id} (or a signature) does not fit MAVLink 1')
        hdr = struct.pack('<BBBBBB', STX_V1, len(payload), seq & 0xFF, sysid & 0xFF,
                          compid & 0xFF, msg_id)
    else:
        raise ValueError(f'version must be 1 or 2, got {version}')
    body = hdr + payload
    crc = x25crc(body[1:] + bytes([crc_extra_byte & 0xFF]))
    return body + struct.pack('<H', crc) + (signature or b'')


def encode(msg: Message, seq: int = 0, sysid: int = GCS_SYSID, compid: int = GCS_COMPID,
           version: int = 2) -> bytes:
    """Encode a message dataclass as one MAVLink frame (``version`` 2 by default).

    ``seq`` is taken modulo 256; MAVLink 2 payloads are zero-truncated as the spec requires.
    Floats are sent as float32.  ``version`` 1 is meant for tests (its payload keeps the
    extension fields).  Raises ValueError for values that do not fit their fields.
    """
    if isinstance(msg, Unknown):
        return frame_raw(msg.msg_id, bytes(msg.payload), seq, sysid, compid, version)
    lay = _LAYOUTS[msg.MSG_ID]
    fields = msg._fields()
    try:
        pm = lay.cls(**fields)
    except (TypeError, ValueError, struct.error) as exc:
        raise ValueError(f'cannot encode {msg!r}: {exc}') from exc
    mav = _packer(sysid, compid)
    mav.seq = seq & 0xFF
    try:
        if version == 1:
            payload = struct.pack(lay.unpacker.format, *_wire_values(fields, lay))
            return frame_raw(lay.msg_id, payload, seq, sysid, compid, 1)
        return bytes(pm.pack(mav))
    except (struct.error, OverflowError) as exc:
        raise ValueError(f'cannot encode {msg!r}: {exc}') from exc


def _wire_values(fields: dict, lay: _Layout) -> list:
    """Field values (our ``_fields()`` dict) flattened in wire order, for MAVLink 1 framing."""
    wire: list = [None] * len(lay.fieldnames)
    for i, name in enumerate(lay.fieldnames):
        wire[lay.cls.orders[i]] = fields[name]
    flat = []
    for v in wire:
        if isinstance(v, (list, tuple)):
            flat.extend(v)
        else:
            flat.append(v)
    return flat


def decode_payload(msg_id: int, payload: bytes) -> Message:
    """Decode a CRC-verified payload into its dataclass (or :class:`Unknown`); never raises."""
    lay = _LAYOUTS.get(msg_id)
    if lay is None:
        return Unknown(msg_id, bytes(payload))
    try:
        fields = lay.unpack(bytes(payload))
        cls = _BY_ID.get(msg_id)
        if cls is None:
            return Unknown(msg_id, bytes(payload), lay.name, fields)
        return cls._from(fields)
    except Exception:  # a verified frame must still never raise
        return Unknown(msg_id, bytes(payload), lay.name, {})


# --------------------------------------------------------------------------------------------
# Stream decoding.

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
        lay = _LAYOUTS.get(msg_id)
        if lay is None:
            return ('unknown' if n - i >= flen else 'unknown_wait'), flen, msg_id
        if plen > lay.size or plen == 0:
            return 'bad', 0, 0
        end = i + hdr + plen
        if n < end + CRC_LEN:
            return 'wait', flen, msg_id
        crc = buf[end] | (buf[end + 1] << 8)
        if crc != x25crc(bytes(buf[i + 1:end]) + lay.extra_byte):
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
        msg = decode_payload(msg_id, payload) if checked else Unknown(msg_id, payload)
        out.append(Frame(msg, msg_id, seq, sysid, compid, 2 if v2 else 1,
                         bool(iflags & IFLAG_SIGNED), offset, flen, checked))


def float32(x: float) -> float:
    """Round ``x`` to the nearest float32 (what a float field carries on the wire)."""
    if math.isnan(x) or math.isinf(x):
        return x
    return struct.unpack('<f', struct.pack('<f', x))[0]
