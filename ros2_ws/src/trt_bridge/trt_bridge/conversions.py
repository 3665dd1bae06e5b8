"""ROS message <-> MAVLink dataclass conversions of the bridge (pure functions, no node, no I/O).

The MAVLink side is :mod:`trt_bridge.codec`'s dataclasses; the ROS side trt_msgs, sensor_msgs and
std_msgs.  Frames and signs as docs/CONVENTIONS.md and docs/FIRMWARE.md:

- ATTITUDE is MAVLink's: ZYX Euler angles of the FRD -> NED rotation and FRD body rates; they
  go to ``trt_msgs/Attitude`` as the thesis Euler angles ``C_b^n = Rx(phi) Ry(theta) Rz(psi)``
  (eq. 3.2, FLU body, ENU world) and FLU rates through :mod:`trt_bridge.frames`, with the
  quaternion of the same rotation (``trt_sim.rotations.quat_from_euler``).
- HIL_SENSOR is MAVLink FRD: a body-FLU vector ``(x, y, z)`` of sensor_msgs is sent as
  ``(x, -y, -z)`` (the firmware converts back).  Magnetic field tesla -> gauss (x 1e4),
  pressure Pa -> hPa (x 0.01).
- HEARTBEAT: ``custom_mode`` is the flight mode (ArduCopter's numbers: 0 STABILIZE, 9 LAND =
  the failsafe), armed is base_mode's SAFETY_ARMED; SYS_STATUS carries the sensor health, the
  loop load, the reset cause (errors_count1) and the failsafe cause (errors_count2).
- SERVO_OUTPUT_RAW holds the pulse widths [us] of ESC 1..3 (channels 1..3) and servo 1..3
  (channels 4..6), ``us = 1000 + counts // 16`` (16,000 timer counts per ms; the firmware's
  ``1000 + counts / 16`` in integer arithmetic).  Counts come from the thrust
  polynomial of eq. 2.2, ``PE = p0 F^3 + p1 F^2 + p2 F + p3`` (capped to [0, pe_max]), and the
  servo scaling of eq. 2.3, ``SA = 8000 + s_i alpha_i 9167.32`` (s = (-1, +1, -1), servos 1 and 3
  mirror-mounted).  :func:`servo_output_to_u` inverts both; the 1 us pulse resolution (16
  counts) limits the result to about 1.7 mrad of tilt and 9 mN of thrust near hover.
- RC channels (AETR, as the firmware): 1 roll, 2 pitch, 3 throttle, 4 yaw, 5 forward tilt,
  6 sideways tilt, 7 altitude hold, 8 arm; the same order as ``trt_msgs/RcInput``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from std_msgs.msg import UInt16MultiArray

from trt_bridge import codec, frames
from trt_bridge.frames import flu_to_frd
from trt_common.constants import ISA_LAPSE_K_M, ISA_T0_K, isa_altitude
from trt_common.messages import (
    STICK_CHANNELS,
    header,
    point,
    quaternion,
    rc_pulses_from_normalized,
    vector3,
)
from trt_msgs.msg import ActuatorCommand, Attitude, LinkStats, RcInput
from trt_sim.rotations import quat_from_euler

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    import numpy as np
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import FluidPressure, Imu, MagneticField

    from trt_bridge import link
    from trt_msgs.msg import Setpoint
    from trt_sim.params import VehicleParams

BODY_FRAME = 'base_link'
PULSE_BASE_US = 1000            # [us] pulse width at 0 counts
COUNTS_PER_US = 16              # [counts/us] timer counts (16 MHz, 1 count = 62.5 ns)
UINT16_MAX = 0xFFFF
RC_VALID_US = (800, 2200)       # [us] the firmware's valid range for channels 1..4
TESLA_TO_GAUSS = 1.0e4
PA_TO_HPA = 0.01
FLT_MAX = 3.4028234663852886e38  # largest finite float32 (a PARAM value travels as REAL32)
FC_GAIN_NAMES = ('RC_GAIN_ROLL', 'RC_GAIN_PITCH', 'RC_GAIN_YAW', 'RC_GAIN_THR')

# MAVLink common.xml enums the status topic spells out (stable numbers of the spec).
MODE_FLAGS = ((128, 'SAFETY_ARMED'), (64, 'MANUAL_INPUT_ENABLED'), (32, 'HIL_ENABLED'),
              (16, 'STABILIZE_ENABLED'), (8, 'GUIDED_ENABLED'), (4, 'AUTO_ENABLED'),
              (2, 'TEST_ENABLED'), (1, 'CUSTOM_MODE_ENABLED'))
MODE_FLAG_SAFETY_ARMED = 128
MODE_FLAG_HIL_ENABLED = 32
MAV_STATE = ('UNINIT', 'BOOT', 'CALIBRATING', 'STANDBY', 'ACTIVE', 'CRITICAL', 'EMERGENCY',
             'POWEROFF', 'FLIGHT_TERMINATION')
MAV_STATE_CALIBRATING = 2
FC_MODES = {0: 'STABILIZE', 9: 'LAND'}     # HEARTBEAT custom_mode (ArduCopter's numbers)
FC_MODE_FAILSAFE = 9
FC_STATE_CODES = {'disarmed': 0, 'armed': 1, 'failsafe': 2}  # HIL_ACTUATOR_CONTROLS controls[6]
RESET_CAUSES = ((1, 'power'), (2, 'external'), (4, 'brownout'), (8, 'watchdog'))  # errors_count1
FAILSAFE_CAUSES = ((1, 'rc_lost'), (2, 'sensors_lost'))                           # errors_count2
SENSOR_BITS = ((0x1, 'gyro'), (0x2, 'accel'), (0x4, 'mag'), (0x8, 'baro'),
               (0x400, 'rate_control'), (0x800, 'attitude_stabilization'),
               (0x8000, 'motor_outputs'), (0x10000, 'rc_receiver'), (0x200000, 'ahrs'),
               (0x10000000, 'prearm_check'))   # MAV_SYS_STATUS_SENSOR bits the FC reports
SEVERITY = ('EMERGENCY', 'ALERT', 'CRITICAL', 'ERROR', 'WARNING', 'NOTICE', 'INFO', 'DEBUG')



# ------------------------------------------------------------------ eq. 2.2 / 2.3 scaling
@dataclass(frozen=True)
class OutputScaling:
    """Constants of the firmware's output scaling (thesis eq. 2.2 and 2.3).

    ``pe_poly`` p0..p3 of eq. 2.2 [counts, F in N]; ``pe_max`` [counts] the ESC cap (16000 =
    1 ms); ``servo_counts_per_rad`` [counts/rad] (9167.32 = eq. 2.3 with sr = 100 deg);
    ``servo_center_counts`` [counts] (8000 = 1.5 ms, alpha = 0); ``servo_sign`` s_1..s_3 of the
    mounting (firmware include/trt_config.h); ``thrust_max`` [N]; ``tilt_limit`` [rad].
    """

    pe_poly: tuple
    pe_max: float
    servo_counts_per_rad: float
    servo_center_counts: float
    servo_sign: tuple
    thrust_max: float
    tilt_limit: float


def scaling_from_params(vehicle: VehicleParams,
                        servo_sign: tuple = (-1.0, 1.0, -1.0)) -> OutputScaling:
    """:class:`OutputScaling` from ``trt_sim.params.VehicleParams`` and the servo signs.

    Raises ``ValueError`` if a sign is not +-1 or the polynomial is not increasing on
    [0, thrust_max] (the inversion needs a monotonic eq. 2.2).
    """
    a = vehicle.actuators
    signs = tuple(float(s) for s in servo_sign)
    if len(signs) != 3 or any(s not in (-1.0, 1.0) for s in signs):
        raise ValueError(f'servo_sign: expected three values of +-1, got {list(servo_sign)}')
    s = OutputScaling(tuple(float(p) for p in a.pe_poly), float(a.pe_max),
                      float(a.servo_counts_per_rad), float(a.servo_center_counts), signs,
                      float(a.thrust_max), float(a.tilt_limit))
    p0, p1, p2, _ = s.pe_poly
    for k in range(101):
        f = s.thrust_max * k / 100.0
        if 3.0 * p0 * f * f + 2.0 * p1 * f + p2 <= 0.0:
            raise ValueError('pe_poly: eq. 2.2 must increase on [0, thrust_max] to be inverted')
    return s


def _pe(f: float, s: OutputScaling) -> float:
    p0, p1, p2, p3 = s.pe_poly
    return ((p0 * f + p1) * f + p2) * f + p3


def pe_counts(thrust: float, s: OutputScaling) -> int:
    """ESC counts of eq. 2.2 for a thrust [N], as the firmware rounds and caps them."""
    v = _pe(float(thrust), s)
    if not v > 0.0:
        return 0
    if v >= s.pe_max:
        return int(s.pe_max)
    return int(v + 0.5)


def thrust_from_pe(counts: float, s: OutputScaling) -> float:
    """Inverse of eq. 2.2: thrust [N] >= 0 whose PE is ``counts`` (bisection, 1e-12 N).

    Counts at or below PE(0) = p3 give 0 N; counts at the cap give the thrust at ``pe_max``.
    """
    c = min(float(counts), s.pe_max)
    if c <= _pe(0.0, s):
        return 0.0
    lo, hi = 0.0, max(s.thrust_max, 1.0)
    while _pe(hi, s) < c:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _pe(mid, s) < c:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12:
            break
    return 0.5 * (lo + hi)


def servo_counts(i: int, tilt: float, s: OutputScaling) -> int:
    """Servo ``i`` (0..2) counts of eq. 2.3 for a tilt [rad], rounded and clipped like the FC."""
    v = s.servo_center_counts + s.servo_sign[i] * float(tilt) * s.servo_counts_per_rad
    top = 2.0 * s.servo_center_counts
    if not v > 0.0:
        return 0
    if v >= top:
        return int(top)
    return int(v + 0.5)


def tilt_from_servo(i: int, counts: float, s: OutputScaling) -> float:
    """Inverse of eq. 2.3 for servo ``i`` (0..2): tilt [rad] from counts."""
    return s.servo_sign[i] * (float(counts) - s.servo_center_counts) / s.servo_counts_per_rad


def counts_to_us(counts: int) -> int:
    """Pulse width [us] the firmware reports for ``counts`` (``1000 + counts / 16``, integer)."""
    return PULSE_BASE_US + int(counts) // COUNTS_PER_US


def us_to_counts(us: int) -> int:
    """Counts at the lower edge of a reported pulse width [us] (exact for multiples of 16)."""
    return (int(us) - PULSE_BASE_US) * COUNTS_PER_US


def u_to_servo_output(u: np.ndarray, s: OutputScaling, time_usec: int = 0) -> codec.Message:
    """``SERVO_OUTPUT_RAW`` the firmware sends for ``u = [F1, F2, F3, a1, a2, a3]`` (N, rad)."""
    us = [counts_to_us(pe_counts(u[i], s)) for i in range(3)]
    us += [counts_to_us(servo_counts(i, u[3 + i], s)) for i in range(3)]
    return codec.ServoOutputRaw(int(time_usec), 0, tuple(us) + (0,) * 10)


def servo_output_to_u(msg: codec.Message, s: OutputScaling) -> tuple[list[float], list[float]]:
    """``(thrust [N] x3, tilt [rad] x3)`` from a ``SERVO_OUTPUT_RAW`` (inverse eq. 2.2, 2.3)."""
    raw = msg.servo_raw
    thrust = [thrust_from_pe(us_to_counts(raw[i]), s) for i in range(3)]
    tilt = [tilt_from_servo(i, us_to_counts(raw[3 + i]), s) for i in range(3)]
    return thrust, tilt


# ------------------------------------------------------------------ FC -> ROS
def attitude_msg(att: codec.Message, t_ns: int, calibrated: bool = True, valid: bool = True,
                 dropped: int = 0) -> Attitude:
    """``trt_msgs/Attitude`` (thesis Euler angles [rad], FLU rates [rad/s]) from ATTITUDE.

    ATTITUDE is MAVLink's (ZYX angles of FRD -> NED, FRD rates): :mod:`trt_bridge.frames`.
    ``valid``: the FC has a current estimate (its SYS_STATUS says the AHRS is healthy); not
    valid (or not finite) gives the message's NaN values. ``dropped``: the samples the FC
    rejected (SYS_STATUS errors_count3 + errors_count4).
    """
    values = (att.roll, att.pitch, att.yaw, att.rollspeed, att.pitchspeed, att.yawspeed)
    valid = bool(valid and calibrated and all(math.isfinite(v) for v in values))
    if valid:
        euler = frames.attitude_from_mavlink(att.roll, att.pitch, att.yaw)
        q = quat_from_euler(*euler)
        rates = frames.rates_from_mavlink(att.rollspeed, att.pitchspeed, att.yawspeed)
    else:
        euler = rates = (math.nan,) * 3
        q = (math.nan,) * 4
    none = (0.0,) * 3 if valid else (math.nan,) * 3      # not estimated (Attitude.msg)
    return Attitude(header=header(t_ns, BODY_FRAME), orientation=quaternion(q),
                    euler=vector3(euler), angular_velocity=vector3(rates),
                    calibrated=bool(calibrated), valid=valid,
                    dropped_samples=int(dropped) % 2**32, velocity=vector3(none),
                    position=point(none))


def attitude_from_thesis(t_ms: int, euler: Sequence[float],
                         rates: Sequence[float]) -> codec.Message:
    """``codec.Attitude`` (MAVLink's frames) of thesis Euler angles and FLU rates (rad, rad/s)."""
    return codec.Attitude(int(t_ms), *frames.attitude_to_mavlink(*euler),
                          *frames.rates_to_mavlink(*rates))


def actuator_command_msg(t_ns: int, thrust: Sequence[float], tilt: Sequence[float],
                         armed: bool) -> ActuatorCommand:
    """``trt_msgs/ActuatorCommand`` from thrusts [N] and tilts [rad] (3 each)."""
    return ActuatorCommand(header=header(t_ns, BODY_FRAME),
                           thrust=[float(v) for v in thrust], tilt=[float(v) for v in tilt],
                           armed=bool(armed))


def actuator_output_msg(msg: codec.Message, s: OutputScaling, t_ns: int,
                        armed: bool) -> ActuatorCommand:
    """``trt_msgs/ActuatorCommand`` of what the FC outputs, from its ``SERVO_OUTPUT_RAW``."""
    thrust, tilt = servo_output_to_u(msg, s)
    return actuator_command_msg(t_ns, thrust, tilt, armed)


def servo_raw_msg(msg: codec.Message) -> UInt16MultiArray:
    """``std_msgs/UInt16MultiArray`` of the six pulse widths [us] (ESC 1..3, servo 1..3)."""
    return UInt16MultiArray(data=[int(v) for v in msg.servo_raw[:6]])


def normalize_channel(i: int, us: float) -> float:
    """Channel ``i`` (0-based) pulse [us] -> [-1, 1] (sticks) or [0, 1]; NaN if not in 800..2200.

    Sticks as the firmware's ``norm_stick``: ``(us - 1500) / 500``; throttle and switches
    ``(us - 1000) / 1000``, both clipped.
    """
    if not RC_VALID_US[0] <= us <= RC_VALID_US[1]:
        return math.nan
    if i in STICK_CHANNELS:
        return min(max((us - 1500.0) / 500.0, -1.0), 1.0)
    return min(max((us - 1000.0) / 1000.0, 0.0), 1.0)


def rc_input_msg(rc: codec.Message, t_ns: int, frame_count: int) -> RcInput:
    """``trt_msgs/RcInput`` from RC_CHANNELS (the first ``chancount`` channels).

    ``valid`` follows the firmware's rule: at least 4 channels, channels 1..4 in 800..2200 us.
    """
    n = max(0, min(int(rc.chancount), len(rc.chan_raw)))
    raw = [int(v) for v in rc.chan_raw[:n]]
    norm = [normalize_channel(i, v) for i, v in enumerate(raw)]
    valid = n >= 4 and all(math.isfinite(v) for v in norm[:4])
    return RcInput(header=header(t_ns, ''), raw=raw, normalized=norm, valid=valid,
                   frame_count=int(frame_count) % 2**32)


def timing_dict(nvi: codec.Message) -> dict:
    """The JSON object of ``/trt/fc/timing`` for one NAMED_VALUE_INT (loop timing, cycles).

    ``{"time_boot_ms": ms, "name": "LOOP_CYC", "value": cycles, "us": cycles / 16}``: one message
    per NAMED_VALUE_INT; ``us`` is the value in microseconds at 16 MHz (meaningful for the
    ``*_CYC`` names).
    """
    return {'time_boot_ms': int(nvi.time_boot_ms), 'name': nvi.name, 'value': int(nvi.value),
            'us': int(nvi.value) / 16.0}


def fc_state(hb: codec.Message) -> str:
    """``'disarmed'``, ``'armed'`` or ``'failsafe'`` of an FC HEARTBEAT (mode and armed flag)."""
    if hb.custom_mode == FC_MODE_FAILSAFE:
        return 'failsafe'
    return 'armed' if hb.base_mode & MODE_FLAG_SAFETY_ARMED else 'disarmed'


def status_dict(hb: codec.Message, sys_status: codec.Message | None = None) -> dict:
    """The FC HEARTBEAT (and its last SYS_STATUS) decoded for ``/trt/fc/status`` (JSON).

    ``base_mode`` bits by MAV_MODE_FLAG name, ``system_status`` by MAV_STATE name, the flight
    mode (``custom_mode``) by name and the state (:func:`fc_state`); from SYS_STATUS the sensor
    bits by name, the load, the reset and failsafe causes and the rejected-sample counters
    (:func:`sys_status_dict`).
    """
    st = hb.system_status
    out = {
        'type': hb.type, 'autopilot': hb.autopilot, 'base_mode': hb.base_mode,
        'mode_flags': [name for bit, name in MODE_FLAGS if hb.base_mode & bit],
        'armed': bool(hb.base_mode & MODE_FLAG_SAFETY_ARMED),
        'hil': bool(hb.base_mode & MODE_FLAG_HIL_ENABLED),
        'custom_mode': hb.custom_mode,
        'mode': FC_MODES.get(hb.custom_mode, f'unknown({hb.custom_mode})'),
        'state': fc_state(hb), 'system_status': st,
        'system_status_name': MAV_STATE[st] if 0 <= st < len(MAV_STATE) else f'unknown({st})',
        'mavlink_version': hb.mavlink_version,
    }
    if sys_status is not None:
        out.update(sys_status_dict(sys_status))
    return out


def _bits(value: int, table: Sequence[tuple[int, str]]) -> list[str]:
    return [name for bit, name in table if value & bit]


def sys_status_dict(msg: codec.Message | None) -> dict:
    """SYS_STATUS (``codec.SysStatus``) as a dict; {} for anything else.

    ``sensors_present``, ``sensors_enabled``, ``sensors_healthy`` (names of
    :data:`SENSOR_BITS`), ``load`` [0..1] (the loop's largest busy time per 300 Hz period),
    ``reset_cause`` / ``reset_flags`` (errors_count1), ``failsafe_cause`` (errors_count2),
    ``rejected_samples`` {value, time} (errors_count3, errors_count4), ``rx_errors``
    (errors_comm: frames the FC's parser rejected).
    """
    if not isinstance(msg, codec.SysStatus):
        return {}
    return {
        'sensors_present': _bits(msg.onboard_control_sensors_present, SENSOR_BITS),
        'sensors_enabled': _bits(msg.onboard_control_sensors_enabled, SENSOR_BITS),
        'sensors_healthy': _bits(msg.onboard_control_sensors_health, SENSOR_BITS),
        'load': msg.load / 1000.0, 'reset_cause': msg.errors_count1,
        'reset_flags': _bits(msg.errors_count1, RESET_CAUSES),
        'failsafe_cause': _bits(msg.errors_count2, FAILSAFE_CAUSES),
        'rejected_samples': {'value': msg.errors_count3, 'time': msg.errors_count4},
        'rx_errors': msg.errors_comm,
    }


def statustext(msg: codec.Message) -> tuple[str, str] | None:
    """``(severity name, text)`` of a STATUSTEXT (``codec.Statustext``), else None."""
    if not isinstance(msg, codec.Statustext):
        return None
    sev = msg.severity
    return (SEVERITY[sev] if 0 <= sev < len(SEVERITY) else str(sev)), msg.text


def link_stats_msg(st: link.LinkStats, t_ns: int) -> LinkStats:
    """``trt_msgs/LinkStats`` from a ``trt_bridge.link.LinkStats`` snapshot.

    The message has no field for truncated frames, so ``crc_errors`` counts every rejected frame
    candidate: bad checksum plus cut short by a later frame (the decoder counts each once).
    """
    return LinkStats(header=header(t_ns, ''), frames_per_s=float(st.frames_per_s),
                     rx_bytes_per_s=float(st.rx_bytes_per_s),
                     tx_bytes_per_s=float(st.tx_bytes_per_s), frames_rx=int(st.frames_ok),
                     crc_errors=int(st.crc_errors + st.truncated),
                     sequence_gaps=int(st.sequence_gaps),
                     unknown_messages=int(st.unknown_messages),
                     garbage_bytes=int(st.garbage_bytes), reconnects=int(st.reconnects),
                     connected=bool(st.connected))


# ------------------------------------------------------------------ ROS -> FC
def _override(chans: Sequence[float], target_system: int, target_component: int) -> codec.Message:
    raw = [UINT16_MAX] * 8 + [0] * 10
    for i, v in enumerate(chans[:18]):
        raw[i] = min(max(int(v), 0), UINT16_MAX)
    return codec.RcChannelsOverride(int(target_system), int(target_component), tuple(raw))


def rc_override_from_input(msg: RcInput, target_system: int = codec.FC_SYSID,
                           target_component: int = codec.FC_COMPID) -> codec.Message | None:
    """RC_CHANNELS_OVERRIDE for a ``trt_msgs/RcInput``, or None if it must not be forwarded.

    ``raw`` is used when it has at least 4 channels, else pulses derived from ``normalized``.
    Frames with ``valid`` false or non-finite values are not forwarded, so the firmware's RC
    timeout (0.5 s, then its failsafe) acts as it would for a silent receiver.  Channels 1..8
    that the message lacks are sent as UINT16_MAX (ignored; the FC centres them).
    """
    if not msg.valid:
        return None
    if len(msg.raw) >= 4:
        chans = [int(v) for v in msg.raw]
    else:
        norm = [float(v) for v in msg.normalized]
        if len(norm) < 4 or not all(math.isfinite(v) for v in norm):
            return None
        chans = rc_pulses_from_normalized(norm)
    return _override(chans, target_system, target_component)


def rc_override_from_setpoint(sp: Setpoint, gains: Mapping[str, float], tilt_limit: float,
                              target_system: int = codec.FC_SYSID,
                              target_component: int = codec.FC_COMPID) -> codec.Message | None:
    """RC_CHANNELS_OVERRIDE that makes the firmware's ``trt_sp_from_rc`` produce ``sp``.

    The firmware takes setpoints only as RC channels; this inverts its mapping with its own
    receiver gains ``gains`` (the FC parameters RC_GAIN_ROLL/PITCH/YAW/THR): ``roll = g_r ch1``,
    ``pitch = g_p ch2``, ``yaw_rate = -g_y ch4``, ``thrust = g_t ch3``, ``forward = tilt ch5``,
    ``sideways = tilt ch6`` (sticks from ``(us - 1500) / 500``, throttle ``(us - 1000) / 1000``).
    Values beyond full stick are clipped; 1 us steps limit the resolution (0.6 mrad of roll at
    g_r = 0.3).  ``altitude_hold`` goes to channel 7 (2000 us on; the firmware ignores it),
    channel 8 (arm) is not touched.  Returns None if a gain is missing or a value not finite.
    """
    try:
        g = [float(gains[n]) for n in FC_GAIN_NAMES]
    except (KeyError, TypeError, ValueError):
        return None
    vals = [float(sp.roll), float(sp.pitch), float(sp.yaw_rate), float(sp.thrust_scale),
            float(sp.forward), float(sp.sideways)]
    if not all(math.isfinite(v) for v in vals + g):
        return None

    def ratio(x: float, k: float) -> float:
        return x / k if k != 0.0 else 0.0

    roll, pitch, yaw_rate, thrust, forward, sideways = vals
    sticks = [ratio(roll, g[0]), ratio(pitch, g[1]), None, ratio(-yaw_rate, g[2]),
              ratio(forward, tilt_limit), ratio(sideways, tilt_limit)]
    chans = []
    for x in sticks:
        if x is None:
            t = min(max(ratio(thrust, g[3]), 0.0), 1.0)
            chans.append(int(round(1000 + 1000 * t)))
        else:
            chans.append(int(round(1500 + 500 * min(max(x, -1.0), 1.0))))
    chans.append(2000 if sp.altitude_hold else 1000)
    return _override(chans, target_system, target_component)


def stamp_usec(stamp: Time) -> int:
    """Microseconds (HIL_SENSOR.time_usec) of a ``builtin_interfaces/Time`` (truncated)."""
    return int(stamp.sec) * 1_000_000 + int(stamp.nanosec) // 1000


def hil_sensor(imu: Imu, mag: MagneticField | None = None, baro: FluidPressure | None = None,
               mag_new: bool = False, baro_new: bool = False) -> codec.Message:
    """HIL_SENSOR for a ``sensor_msgs/Imu`` plus the latest MagneticField and FluidPressure.

    Vectors FLU -> FRD; ``acc`` is the specific force [m/s^2] (sensor_msgs convention, +g up at
    rest in FLU, i.e. ``zacc = -g`` in FRD), ``gyro`` [rad/s], ``mag`` [gauss], ``abs_pressure``
    [hPa], ``pressure_alt`` [m] and ``temperature`` [degC] from the ISA.  ``fields_updated``
    has the accel and gyro bits, the mag bits if ``mag_new``, and the abs-pressure and
    pressure-altitude bits if ``baro_new`` (the temperature is an ISA figure, never flagged).
    ``time_usec`` is the IMU stamp in us.
    """
    a, w = imu.linear_acceleration, imu.angular_velocity
    fields = codec.HIL_SENSOR_ACCEL | codec.HIL_SENSOR_GYRO
    m = (0.0, 0.0, 0.0)
    if mag is not None:
        f = mag.magnetic_field
        m = flu_to_frd((f.x * TESLA_TO_GAUSS, f.y * TESLA_TO_GAUSS, f.z * TESLA_TO_GAUSS))
        if mag_new:
            fields |= codec.HIL_SENSOR_MAG
    p_hpa = alt = 0.0
    temp = ISA_T0_K - 273.15
    if baro is not None and baro.fluid_pressure > 0.0:
        p_hpa = baro.fluid_pressure * PA_TO_HPA
        alt = isa_altitude(baro.fluid_pressure)
        temp = ISA_T0_K - ISA_LAPSE_K_M * alt - 273.15
        if baro_new:
            fields |= 0x200 | 0x800  # ABS_PRESSURE | PRESSURE_ALT
    return codec.HilSensor(stamp_usec(imu.header.stamp), flu_to_frd((a.x, a.y, a.z)),
                           flu_to_frd((w.x, w.y, w.z)), m, p_hpa, 0.0, alt, temp, fields, 0)


def actuator_command_from_hil(hac: codec.Message, stamp: Time) -> ActuatorCommand:
    """``trt_msgs/ActuatorCommand`` from HIL_ACTUATOR_CONTROLS, stamped with ``stamp``.

    ``controls[0..2]`` = F1..F3 [N], ``controls[3..5]`` = a1..a3 [rad]; ``armed`` from the
    SAFETY_ARMED bit of ``mode``.  ``stamp`` is the ``builtin_interfaces/Time`` of the IMU sample
    the answer belongs to.
    """
    u = hac.inputs
    msg = ActuatorCommand(thrust=[float(v) for v in u[:3]], tilt=[float(v) for v in u[3:6]],
                          armed=bool(hac.mode & MODE_FLAG_SAFETY_ARMED))
    msg.header.stamp = stamp
    msg.header.frame_id = BODY_FRAME
    return msg
