"""MAVLink messages of the flight-controller link as Python classes, generated from pymavlink.

Every message of pymavlink's ``common`` dialect (``pymavlink.dialects.v20.common``) is a frozen
dataclass whose fields, types, order, array lengths, id and CRC_EXTRA are pymavlink's: a layout
is written once, by pymavlink. :data:`SPECS` adds what the project needs on top for the messages
the bridge and the firmware exchange: a note on what the message carries on the TRT link, field
groups (``HilSensor.acc`` is ``xacc, yacc, zacc``), defaults (a GCS HEARTBEAT, the FC as the
target) and helpers (:meth:`HilActuatorControls.from_inputs`). Those classes are module
attributes (``codec.Heartbeat``); any other message's comes from :func:`message_class`, built
the first time it is asked for.

Payloads only: :func:`pack_payload` (MAVLink 2 zero truncation) and :func:`decode_payload`;
headers, the CRC and the stream decoder are :mod:`trt_bridge.framing`. ``char[]`` fields are
``str`` (latin-1, up to the first NUL), arrays and groups tuples; a value that does not fit its
field raises ``ValueError`` when packed. Units and frames are MAVLink's ``common.xml`` (FRD
body, NED world, ZYX Euler angles; each class's docstring lists its fields with pymavlink's
units): :mod:`trt_bridge.frames` turns them into the project's.
"""
from __future__ import annotations

import dataclasses
import math
import operator
import struct
from collections.abc import Sequence
from typing import Any, ClassVar

from pymavlink.dialects.v20 import common as mavlink

GCS_SYSID = 255
GCS_COMPID = mavlink.MAV_COMP_ID_MISSIONPLANNER  # 190
FC_SYSID = 1
FC_COMPID = mavlink.MAV_COMP_ID_AUTOPILOT1  # 1

MAV_PARAM_TYPE_REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
MAV_TYPE_GCS = mavlink.MAV_TYPE_GCS
MAV_TYPE_TRICOPTER = mavlink.MAV_TYPE_TRICOPTER
MAV_AUTOPILOT_INVALID = mavlink.MAV_AUTOPILOT_INVALID
MAV_AUTOPILOT_GENERIC = mavlink.MAV_AUTOPILOT_GENERIC

# HIL_SENSOR.fields_updated bits (HIL_SENSOR_UPDATED_FLAGS).
HIL_SENSOR_ACCEL = 0x007
HIL_SENSOR_GYRO = 0x038
HIL_SENSOR_MAG = 0x1C0
HIL_SENSOR_BARO = 0x1A00  # abs_pressure | pressure_alt | temperature
HIL_SENSOR_ALL = HIL_SENSOR_ACCEL | HIL_SENSOR_GYRO | HIL_SENSOR_MAG | HIL_SENSOR_BARO


class Message:
    """Base of the generated message classes (their fields are the message's).

    Class attributes: ``MSG_ID``, ``MSG_NAME`` (pymavlink's), ``CRC_EXTRA``, ``PAYLOAD_SIZE``
    (bytes, untruncated, extensions included) and ``FIELDS`` (pymavlink's field names, in
    order). All upper case, so no MAVLink field name can shadow them.
    """

    __slots__ = ()
    MSG_ID: ClassVar[int]
    MSG_NAME: ClassVar[str]
    CRC_EXTRA: ClassVar[int]
    PAYLOAD_SIZE: ClassVar[int]
    FIELDS: ClassVar[tuple[str, ...]]


@dataclasses.dataclass(frozen=True)
class Unknown:
    """A frame of an id the dialect does not know: ``msg_id`` and its raw ``payload``.

    Its CRC could not be checked (no CRC_EXTRA): the frame was accepted on its header alone.
    """

    msg_id: int = 0
    payload: bytes = b''


class _Inputs:
    """HIL_ACTUATOR_CONTROLS on the TRT link: ``controls[0:6]`` are ``u``."""

    __slots__ = ()

    @classmethod
    def from_inputs(cls, time_usec: int, u: Sequence[float], mode: int = 0,
                    flags: int = 0) -> Any:
        """Build from ``u = [F1, F2, F3, a1, a2, a3]`` (N, N, N, rad, rad, rad)."""
        u = [float(x) for x in u]
        if len(u) != 6:
            raise ValueError(f'u must have 6 entries [F1, F2, F3, a1, a2, a3], got {len(u)}')
        return cls(time_usec, tuple(u) + (0.0,) * 10, mode, flags)

    @property
    def inputs(self) -> tuple[float, ...]:
        """``u = [F1, F2, F3, a1, a2, a3]`` in N and rad (controls[0:6])."""
        return tuple(self.controls[:6])


@dataclasses.dataclass(frozen=True)
class Spec:
    """What the project adds to a pymavlink message: see the module docstring.

    ``groups``: a field of the class -> the pymavlink scalar fields it holds as a tuple (at the
    first one's place); ``defaults``: field -> default (else zero, ``''``, zero tuples);
    ``base``: a mixin with helpers.
    """

    note: str = ''
    groups: dict = dataclasses.field(default_factory=dict)
    defaults: dict = dataclasses.field(default_factory=dict)
    base: type = object


_TO_FC = {'target_system': FC_SYSID, 'target_component': FC_COMPID}


def _numbered(pattern: str, n: int) -> tuple[str, ...]:
    return tuple(pattern.format(i) for i in range(1, n + 1))


#: The messages of the TRT link (pymavlink name -> :class:`Spec`).
SPECS: dict[str, Spec] = {
    'HEARTBEAT': Spec(
        'liveness and mode of a MAVLink system, 1 Hz from each side. ``type`` MAV_TYPE '
        '(TRICOPTER = 15 for the FC, GCS = 6 for the bridge), ``base_mode`` MAV_MODE_FLAG bits '
        "(armed = 128), ``custom_mode`` the flight mode (ArduCopter's numbers: 0 STABILIZE, "
        "9 LAND in the FC's failsafe), ``system_status`` MAV_STATE.",
        defaults={'type': MAV_TYPE_GCS, 'autopilot': MAV_AUTOPILOT_INVALID,
                  'system_status': mavlink.MAV_STATE_ACTIVE, 'mavlink_version': 3}),
    'SYS_STATUS': Spec(
        "the FC's sensor health (MAV_SYS_STATUS_SENSOR bits), ``load`` (the loop's busy share "
        'of its period, per mille), reset cause (``errors_count1``), failsafe cause '
        '(``errors_count2``), rejected samples by value and by time (``errors_count3``, '
        '``errors_count4``), 1 Hz.'),
    'ATTITUDE': Spec(
        "the firmware's attitude estimate, 150 Hz: ZYX Euler angles of the FRD body -> NED "
        'world rotation (nose up, right wing down, clockwise positive) and FRD body rates.'),
    'SERVO_OUTPUT_RAW': Spec(
        'output pulse widths of channels 1..16 (``servo_raw``): on the TRT board 1..3 are the '
        'ESCs of motors 1..3 and 4..6 the tilt servos a1..a3 (1000..2000 us, thesis eq. 2.3).',
        groups={'servo_raw': _numbered('servo{}_raw', 16)}),
    'RC_CHANNELS': Spec(
        'receiver pulse widths of channels 1..18 (``chan_raw``, UINT16_MAX = unused), '
        '``chancount`` channels received, ``rssi`` 0..254 (255 = unknown).',
        groups={'chan_raw': _numbered('chan{}_raw', 18)}, defaults={'rssi': 255}),
    'RC_CHANNELS_OVERRIDE': Spec(
        'pilot inputs from ROS (``/trt/rc``) to the FC (``chan_raw``): 0 = release the channel '
        'to the receiver, UINT16_MAX = ignore (channels 1..8); for channels 9..18 0 and '
        'UINT16_MAX both mean ignore.',
        groups={'chan_raw': _numbered('chan{}_raw', 18)}, defaults=_TO_FC),
    'NAMED_VALUE_INT': Spec(
        "a named int32: the firmware's loop timing in CPU cycles (``LOOP_CYC`` the whole "
        '300 Hz loop, ``CTRL_CYC`` the LQR step, ``EST_CYC`` the attitude filter, at 16 MHz, '
        'budget 53,333 cycles) and its overrun count (``OVERRUN``).'),
    'PARAM_VALUE': Spec(
        'one parameter as the FC holds it (the answer to a set or a request): '
        '``param_value`` as float32 (``param_type`` REAL32 = 9), ``param_index`` 65535 when '
        'not known.', defaults={'param_type': MAV_PARAM_TYPE_REAL32}),
    'PARAM_SET': Spec(
        'ask the FC to set ``param_id`` to ``param_value`` (float32); it answers with the '
        'PARAM_VALUE it now holds (the old value on refusal).',
        defaults={**_TO_FC, 'param_type': MAV_PARAM_TYPE_REAL32}),
    'PARAM_REQUEST_LIST': Spec('ask the FC for every parameter as PARAM_VALUE.',
                               defaults=_TO_FC),
    'PARAM_REQUEST_READ': Spec(
        'ask for one parameter by ``param_id`` (``param_index`` = -1) or by ``param_index``.',
        defaults={**_TO_FC, 'param_index': -1}),
    'HIL_SENSOR': Spec(
        "the plant's IMU, magnetometer and barometer, bridge -> FC, 300 Hz, in the FRD body "
        'frame: ``acc`` specific force, ``gyro``, ``mag``; ``fields_updated`` the '
        'HIL_SENSOR_UPDATED_FLAGS bits (``HIL_SENSOR_*``).',
        groups={'acc': ('xacc', 'yacc', 'zacc'), 'gyro': ('xgyro', 'ygyro', 'zgyro'),
                'mag': ('xmag', 'ymag', 'zmag')},
        defaults={'fields_updated': HIL_SENSOR_ALL}),
    'HIL_ACTUATOR_CONTROLS': Spec(
        'what the firmware outputs, FC -> bridge, 300 Hz: ``controls[0:6]`` = ``u = [F1, F2, '
        'F3, a1, a2, a3]`` (N and rad, docs/CONVENTIONS.md), ``controls[6]`` its state (0 '
        'disarmed, 1 armed, 2 failsafe); ``mode`` MAV_MODE_FLAG bits, ``time_usec`` echoes the '
        'HIL_SENSOR it answers.', base=_Inputs),
    'STATUSTEXT': Spec('a text from the FC (arming refusals, failsafes, its boot line).'),
    'COMMAND_LONG': Spec('a command to the FC (arming: MAV_CMD_COMPONENT_ARM_DISARM).',
                         defaults=_TO_FC),
    'COMMAND_ACK': Spec("the FC's answer to a command (``result`` MAV_RESULT)."),
}

_SCALAR, _STRING, _ARRAY, _GROUP = range(4)
_ZERO = {'float': 0.0, 'double': 0.0, 'char': ''}
_CLASSES: dict[int, type] = {}


def _tuple_getter(indices: Sequence[int]) -> Any:
    """``t -> tuple(t[i] for i in indices)``, in C (``itemgetter`` of one index is no tuple)."""
    if len(indices) == 1:
        i = indices[0]
        return lambda t: (t[i],)
    return operator.itemgetter(*indices)


def _fields_getter(names: Sequence[str]) -> Any:
    """``msg -> tuple of its fields`` (``attrgetter`` of one name is not a tuple)."""
    if len(names) == 1:
        name = names[0]
        return lambda m: (getattr(m, name),)
    return operator.attrgetter(*names)


def _text(raw: bytes) -> str:
    """A ``char[]`` field's bytes as ``str``: latin-1, up to the first NUL."""
    return raw.split(b'\x00', 1)[0].decode('latin-1')


def _generate(pm: Any) -> type:
    """The class of pymavlink message class ``pm`` with its :class:`Spec` (module docstring)."""
    spec = SPECS.get(pm.msgname, Spec())
    wire, i = {}, 0                     # pymavlink field -> its indices in the unpacked tuple
    for name, n in zip(pm.ordered_fieldnames, pm.lengths):
        wire[name] = list(range(i, i + n))
        i += n
    array = dict(zip(pm.ordered_fieldnames, pm.array_lengths))
    ftype = dict(zip(pm.fieldnames, pm.fieldtypes))
    member = {m: g for g, ms in spec.groups.items() for m in ms}
    units = pm.fieldunits_by_name
    fields, plan, docs = [], [], []     # dataclass fields; (kind, n, pymavlink fields); docs
    getters, flat_wire = [], []         # unpacked tuple -> field value; wire index per value
    for name in pm.fieldnames:
        group = member.get(name)
        if group is not None and spec.groups[group][0] != name:
            continue                    # a later member of a group: in the group's field
        members = spec.groups[group] if group else (name,)
        idx = [w for m in members for w in wire[m]]
        if group:
            if any(array[m] or ftype[m] == 'char' for m in members):
                raise TypeError(f'{pm.msgname}.{group}: a group holds scalar fields only')
            kind, arg = _GROUP, group
        elif ftype[name] == 'char':
            kind, arg = _STRING, name
        else:
            kind, arg = (_ARRAY if array[name] else _SCALAR), name
        zero = _ZERO.get(ftype[name], 0)
        if kind in (_ARRAY, _GROUP):
            default, typ = spec.defaults.get(arg, (zero,) * len(idx)), tuple
            getters.append(_tuple_getter(idx))
        else:
            default, typ = spec.defaults.get(arg, zero), type(zero)
            w = idx[0]
            getters.append((lambda t, w=w: _text(t[w])) if kind == _STRING
                           else operator.itemgetter(w))
        fields.append((arg, typ, default))
        plan.append((kind, len(idx), members))
        flat_wire.extend(idx)
        unit = units.get(members[0])
        docs.append(f'``{arg}``' + (f' ({", ".join(members)})' if group else '')
                    + (f' [{unit}]' if unit else ''))
    perm = sorted(range(len(flat_wire)), key=flat_wire.__getitem__)  # wire order of the values
    note = spec.note or ' '.join((pm.__doc__ or '').split())
    namespace = {
        'MSG_ID': pm.id, 'MSG_NAME': pm.msgname, 'CRC_EXTRA': pm.crc_extra,
        'PAYLOAD_SIZE': pm.unpacker.size, 'FIELDS': tuple(pm.fieldnames),
        '_struct': struct.Struct(pm.unpacker.format), '_getters': tuple(getters),
        '_plan': tuple(plan), '_values': _fields_getter([f[0] for f in fields]),
        '_wire': _tuple_getter(perm),
        '__doc__': f'{pm.msgname} (#{pm.id}): {note}\n\nFields: {", ".join(docs)}.',
    }
    name = ''.join(w.capitalize() for w in pm.msgname.split('_'))
    bases = (Message,) if spec.base is object else (spec.base, Message)
    return dataclasses.make_dataclass(name, fields, bases=bases, frozen=True,
                                      namespace={**namespace, '__module__': __name__})


def message_class(key: int | str) -> type:
    """The class of a message of the dialect by id or pymavlink name (``'SYS_STATUS'``).

    ``KeyError`` for a message the dialect does not have.
    """
    msg_id = key if isinstance(key, int) else getattr(mavlink, f'MAVLINK_MSG_ID_{key}', None)
    cls = _CLASSES.get(msg_id)
    if cls is None:
        pm = mavlink.mavlink_map.get(msg_id)
        if pm is None:
            raise KeyError(f'no MAVLink message {key!r} in the common dialect')
        cls = _CLASSES[msg_id] = _generate(pm)
    return cls


Heartbeat = message_class('HEARTBEAT')
SysStatus = message_class('SYS_STATUS')
Attitude = message_class('ATTITUDE')
ServoOutputRaw = message_class('SERVO_OUTPUT_RAW')
RcChannels = message_class('RC_CHANNELS')
RcChannelsOverride = message_class('RC_CHANNELS_OVERRIDE')
NamedValueInt = message_class('NAMED_VALUE_INT')
ParamValue = message_class('PARAM_VALUE')
ParamSet = message_class('PARAM_SET')
ParamRequestList = message_class('PARAM_REQUEST_LIST')
ParamRequestRead = message_class('PARAM_REQUEST_READ')
HilSensor = message_class('HIL_SENSOR')
HilActuatorControls = message_class('HIL_ACTUATOR_CONTROLS')
Statustext = message_class('STATUSTEXT')
CommandLong = message_class('COMMAND_LONG')
CommandAck = message_class('COMMAND_ACK')

#: The classes of :data:`SPECS`, the messages of the TRT link.
MESSAGE_TYPES: tuple[type, ...] = tuple(message_class(name) for name in SPECS)


def crc_extra(msg_id: int) -> int | None:
    """The CRC_EXTRA byte of ``msg_id`` in the common dialect, or None if it has no such id."""
    pm = mavlink.mavlink_map.get(msg_id)
    return None if pm is None else pm.crc_extra


def pack_payload(msg: Message | Unknown, truncate: bool = True) -> bytes:
    """The payload bytes of ``msg``; MAVLink 2 zero-truncated unless ``truncate`` is False.

    Floats go as float32; arrays and groups shorter (longer) than their field are padded with
    zeros (cut); ``char[]`` fields take ``str`` (latin-1, ``?`` for other characters) or bytes.
    ``ValueError`` for a value that does not fit its field. An :class:`Unknown` gives its bytes.
    """
    if isinstance(msg, Unknown):
        return bytes(msg.payload)
    cls = type(msg)
    flat: list = []
    for (kind, n, _), v in zip(cls._plan, cls._values(msg)):
        if kind == _SCALAR:
            flat.append(v)
        elif kind == _STRING:
            flat.append(v.encode('latin-1', errors='replace') if isinstance(v, str) else bytes(v))
        else:
            v = tuple(v)
            flat.extend(v if len(v) == n else (v + (0,) * n)[:n])
    try:
        data = cls._struct.pack(*cls._wire(flat))
    except (struct.error, OverflowError) as exc:
        raise ValueError(f'cannot encode {msg!r}: {exc}') from exc
    return (data.rstrip(b'\x00') or b'\x00') if truncate else data


def decode_payload(msg_id: int, payload: bytes) -> Message | Unknown:
    """The message of a (CRC-verified) payload, zero-extended to full size; never raises.

    :class:`Unknown` for an id the dialect does not know.
    """
    cls = _CLASSES.get(msg_id)
    try:
        if cls is None:
            cls = message_class(msg_id)
        if len(payload) < cls.PAYLOAD_SIZE:
            payload = bytes(payload) + bytes(cls.PAYLOAD_SIZE - len(payload))
        t = cls._struct.unpack_from(payload)
        return cls(*[get(t) for get in cls._getters])
    except Exception:  # an unknown id (KeyError), or bytes that must still never raise
        return Unknown(msg_id, bytes(payload))


def fields(msg: Message) -> dict[str, Any]:
    """``{pymavlink field name: value}`` of ``msg`` (groups spread out, arrays as lists)."""
    out = {}
    for (kind, _, members), v in zip(type(msg)._plan, type(msg)._values(msg)):
        if kind == _GROUP:
            out.update(zip(members, v))
        else:
            out[members[0]] = list(v) if kind == _ARRAY else v
    return {name: out[name] for name in msg.FIELDS}


def float32(x: float) -> float:
    """Round ``x`` to the nearest float32 (what a float field carries on the wire)."""
    if math.isnan(x) or math.isinf(x):
        return x
    return struct.unpack('<f', struct.pack('<f', x))[0]
