"""ROS message <-> core-object conversions for trt_control (the only module here that knows msgs).

Units SI, angles rad; Euler angles in the thesis convention ``C_b^n = Rx Ry Rz`` (eq. 3.2);
quaternions ``[w, x, y, z]`` in numpy, ``geometry_msgs/Quaternion`` in messages.

Readers take a message object or its CDR bytes (the nodes' raw subscriptions); the nodes
publish through the ``*Writer`` classes, which give the CDR bytes of the message the function
of the same name builds (``trt_sim.conversions`` explains why).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from sensor_msgs.msg import FluidPressure, MagneticField

from trt_common import cdr_jit
from trt_common.jit import njit
from trt_common.messages import (
    FieldReader,
    Reader,
    clock_to_ns,
    header,
    point,
    quaternion,
    rc_pulses_from_normalized,
    stamp_ns,
    vector3,
    writer,
)
from trt_control import thrust_drag_ekf as ekf
from trt_control.controller import MODE_ACTIVE, O_E, O_SAT, Setpoint
from trt_msgs.msg import Attitude, ControllerStatus, RcInput
from trt_msgs.msg import Setpoint as SetpointMsg
from trt_sim.conversions import (
    CommandReader,
    ImuReader,
    actuator_command_msg,
    imu_to_arrays,
    vehicle_state_to_arrays,
)
from trt_sim.rotations import euler_into

if TYPE_CHECKING:
    from collections.abc import Sequence

    from geometry_msgs.msg import Vector3

    from trt_control.controller import Controller
    from trt_control.controller import ControllerStatus as CoreStatus

__all__ = ['A_EULER', 'A_RATES', 'A_VALID', 'A_VELOCITY', 'A_VEL_VAR', 'ESTIMATOR_CODES',
           'AttitudeReader', 'AttitudeWriter', 'BaroReader', 'CommandReader', 'CommandWriter',
           'ImuReader', 'MagReader', 'RcWriter', 'SetpointWriter', 'StatusWriter',
           'actuator_command_msg', 'attitude_msg', 'attitude_to_arrays', 'clock_to_ns',
           'imu_to_arrays', 'rc_frame', 'rc_msg', 'rc_to_arrays', 'setpoint_from_msg',
           'setpoint_msg', 'setpoint_stamped', 'stamp_ns', 'status_msg',
           'vehicle_state_to_arrays']

SETPOINT_FIELDS = ('roll', 'pitch', 'yaw_rate', 'thrust_scale', 'forward', 'sideways',
                   'altitude_hold', 'altitude')
_ATTITUDE = Reader(Attitude, 'euler', 'angular_velocity', 'calibrated', 'valid')
#: ``Attitude.estimator`` of each ``estimator.filter`` name.
ESTIMATOR_CODES = {'complementary': Attitude.ESTIMATOR_COMPLEMENTARY,
                   'mahony': Attitude.ESTIMATOR_MAHONY, 'madgwick': Attitude.ESTIMATOR_MADGWICK,
                   'ekf': Attitude.ESTIMATOR_EKF, 'ekf_steady': Attitude.ESTIMATOR_EKF_STEADY}
_NO_COV = (0.0,) * 9
_SETPOINT = Reader(SetpointMsg, *SETPOINT_FIELDS)
_RC = Reader(RcInput, 'normalized', 'valid')


def attitude_msg(t_ns: int, q_wxyz: tuple, euler: tuple, rates: tuple, calibrated: bool,
                 dropped: int, valid: bool | None = None, velocity: tuple = (0.0, 0.0, 0.0),
                 orientation_cov: tuple = _NO_COV, velocity_cov: tuple = _NO_COV,
                 estimator: int = 0, resets: int = 0, position: tuple = (0.0, 0.0, 0.0),
                 position_cov: tuple = _NO_COV) -> Attitude:
    """``trt_msgs/Attitude`` (frame ``base_link``) from the estimator's arrays.

    ``valid`` defaults to ``calibrated``. An invalid estimate carries NaN in its orientation,
    Euler angles, rates, velocity and position (Attitude.msg), whatever the arrays hold. The
    covariances are 3 x 3 row-major (9 values).
    """
    valid = bool(calibrated) if valid is None else bool(valid)
    if not valid:
        q_wxyz, euler, rates = (NAN,) * 4, (NAN,) * 3, (NAN,) * 3
        velocity, position = (NAN,) * 3, (NAN,) * 3
    return Attitude(header=header(t_ns, 'base_link'), orientation=quaternion(q_wxyz),
                    euler=vector3(euler), angular_velocity=vector3(rates),
                    calibrated=bool(calibrated), valid=valid, dropped_samples=int(dropped),
                    velocity=vector3(velocity),
                    orientation_covariance=[float(v) for v in np.ravel(orientation_cov)],
                    velocity_covariance=[float(v) for v in np.ravel(velocity_cov)],
                    position=point(position),
                    position_covariance=[float(v) for v in np.ravel(position_cov)],
                    estimator=int(estimator), resets=int(resets))


def attitude_to_arrays(msg: Attitude | bytes) -> tuple[int, np.ndarray, np.ndarray, bool]:
    """``trt_msgs/Attitude`` (object or CDR) -> (t [ns], euler, rates [rad/s], valid)."""
    r = _ATTITUDE
    v = r.slots(msg)
    return (r.stamp_ns(v), np.array(v[r['euler']]), np.array(v[r['angular_velocity']]),
            bool(v[r['valid'].start]))


class AttitudeReader(FieldReader):
    """``/trt/attitude``: ``sample`` in the ``A_*`` layout.

    Euler [rad] (3), rates [rad/s] (3), valid (1 / 0), velocity [m/s] (3),
    velocity_covariance (9, the first is the x variance [m^2/s^2]), position [m] (3),
    position_covariance (9, ``A_POS_VAR + 8`` is the height variance [m^2]).
    """

    def __init__(self) -> None:
        super().__init__(Attitude, 'euler', 'angular_velocity', 'valid', 'velocity',
                         'velocity_covariance', 'position', 'position_covariance')


#: ``AttitudeReader.sample`` layout: euler, rates, valid, velocity, its covariance, position,
#: its covariance.
A_EULER, A_RATES, A_VALID, A_VELOCITY, A_VEL_VAR, A_POSITION, A_POS_VAR = 0, 3, 6, 7, 10, 19, 22


class BaroReader(FieldReader):
    """``/trt/baro``: ``sample`` = pressure [Pa] (1)."""

    def __init__(self) -> None:
        super().__init__(FluidPressure, 'fluid_pressure')


class MagReader(FieldReader):
    """``/trt/mag``: ``sample`` = field [T] (3), body frame."""

    def __init__(self) -> None:
        super().__init__(MagneticField, 'magnetic_field')


def setpoint_from_msg(msg: SetpointMsg | bytes) -> Setpoint:
    """``trt_msgs/Setpoint`` (object or CDR) -> core :class:`~trt_control.controller.Setpoint`."""
    return setpoint_stamped(msg)[1]


def setpoint_stamped(msg: bytes) -> tuple:
    """``trt_msgs/Setpoint`` (object or CDR) -> (stamp [ns], core ``Setpoint``)."""
    r = _SETPOINT
    v = r.slots(msg)
    sp = {f: v[r[f].start] for f in SETPOINT_FIELDS}
    sp['altitude_hold'] = bool(sp['altitude_hold'])
    return r.stamp_ns(v), Setpoint(**sp)


def setpoint_msg(t_ns: int, sp: Setpoint, rc_lost: bool = False) -> SetpointMsg:
    """Core :class:`~trt_control.controller.Setpoint` -> ``trt_msgs/Setpoint``."""
    return SetpointMsg(header=header(t_ns, 'base_link'), roll=float(sp.roll),
                       pitch=float(sp.pitch), yaw_rate=float(sp.yaw_rate),
                       thrust_scale=float(sp.thrust_scale), forward=float(sp.forward),
                       sideways=float(sp.sideways), altitude_hold=bool(sp.altitude_hold),
                       altitude=float(sp.altitude), rc_lost=bool(rc_lost))


def rc_to_arrays(msg: RcInput | bytes) -> tuple[int, bool, np.ndarray]:
    """``trt_msgs/RcInput`` (object or CDR) -> (t [ns], valid, normalized channels (n,))."""
    t_ns, valid, normalized = rc_frame(msg)
    return t_ns, valid, np.asarray(normalized, dtype=float)


def rc_frame(msg: bytes) -> tuple:
    """``trt_msgs/RcInput`` (object or CDR) -> (t [ns], valid, normalized channels (tuple)).

    What the setpoint mapper takes: the channels as Python floats (the mapper's per-channel
    arithmetic costs several times as much on numpy scalars).
    """
    r = _RC
    v = r.slots(msg)
    return r.stamp_ns(v), bool(v[r['valid'].start]), tuple(v[r['normalized'].start])


def rc_msg(t_ns: int, normalized: Sequence[float], valid: bool = True,
           frame_count: int = 0) -> RcInput:
    """``trt_msgs/RcInput`` from normalized channels; raw pulses 1000..2000 us derived from them.

    Sticks (channels 0, 1, 3, 4, 5) map [-1, 1] -> [1000, 2000] us; throttle and switches
    (2, 6, 7, 8...) map [0, 1] -> [1000, 2000] us.
    """
    raw, n, valid, frames = _rc_fields(normalized, valid, frame_count)
    return RcInput(header=header(t_ns, ''), raw=raw, normalized=n, valid=valid,
                   frame_count=frames)


def _rc_fields(normalized: list[float], valid: bool, frame_count: int) -> tuple:
    """``(raw, normalized, valid, frame_count)`` of an RcInput, as :func:`rc_msg` sets them."""
    n = [float(v) for v in normalized]
    return rc_pulses_from_normalized(n), n, bool(valid), int(frame_count) % 2**32


def status_msg(t_ns: int, status: CoreStatus) -> ControllerStatus:
    """Core ``ControllerStatus`` -> ``trt_msgs/ControllerStatus``."""
    return ControllerStatus(
        header=header(t_ns, 'base_link'), mode=int(status.mode),
        state_error=[float(v) for v in status.state_error],
        integral=[float(v) for v in status.integral],
        saturated=[bool(v) for v in status.saturated],
        anti_windup_active=bool(status.anti_windup_active), gain_set=str(status.gain_set),
        gain_version=int(status.gain_version), altitude_error=float(status.altitude_error),
        stale_inputs=int(status.stale_inputs), failsafe_reason=int(status.failsafe_reason),
        rejected_inputs=int(status.rejected_inputs), altitude_stale=bool(status.altitude_stale))


class AttitudeWriter:
    """CDR bytes of :func:`attitude_msg` (what the estimator node publishes)."""

    FIELDS = ('orientation', 'euler', 'angular_velocity', 'calibrated', 'valid',
              'dropped_samples', 'velocity', 'orientation_covariance', 'velocity_covariance',
              'estimator', 'resets', 'position', 'position_covariance')

    def __init__(self, estimator: int = 0) -> None:
        template = attitude_msg(0, (1.0, 0.0, 0.0, 0.0), (0.0,) * 3, (0.0,) * 3, False, 0)
        self._w = writer(template, self.FIELDS)
        self._buf = cdr_jit.Buffer(self._w.codec, template)
        self._offs = np.array([self._buf.offset(f) for f in ('header.stamp', *self.FIELDS)],
                              np.int64)
        self.estimator = int(estimator)
        state = np.zeros(13)
        state[0] = 1.0
        self.write_state(0, state, False, 0)        # load the kernels now (cdr_jit.TailReader)
        st = np.zeros(ekf.N_ST)
        st[ekf.X_Q] = 1.0
        self.write_ekf(0, st, np.zeros((ekf.NE, ekf.NE)), False)

    def write(self, t_ns: int, q_wxyz: tuple, euler: Sequence[float], rates: Sequence[float],
              calibrated: bool, dropped: int, valid: bool | None = None,
              velocity: Sequence[float] = (0.0, 0.0, 0.0),
              orientation_cov: Sequence[float] = _NO_COV, velocity_cov: Sequence[float] = _NO_COV,
              estimator: int = 0, resets: int = 0, position: Sequence[float] = (0.0, 0.0, 0.0),
              position_cov: Sequence[float] = _NO_COV) -> bytes:
        """Bytes of ``attitude_msg`` of the same arguments."""
        msg = attitude_msg(t_ns, q_wxyz, euler, rates, calibrated, dropped, valid, velocity,
                           orientation_cov, velocity_cov, estimator, resets, position,
                           position_cov)
        o = msg.orientation
        return self._w.write(t_ns, (o.x, o.y, o.z, o.w), _xyz(msg.euler),
                             _xyz(msg.angular_velocity), msg.calibrated, msg.valid,
                             msg.dropped_samples, _xyz(msg.velocity),
                             list(msg.orientation_covariance), list(msg.velocity_covariance),
                             msg.estimator, msg.resets, _xyz(msg.position),
                             list(msg.position_covariance))

    def write_state(self, t_ns: int, state: np.ndarray, calibrated: bool, dropped: int,
                    valid: bool | None = None) -> bytes:
        """:meth:`write` of an attitude filter's ``state``, in one numba call.

        ``state``: ``AttitudeEstimator.state`` (q, bias, bias integral, rates); the Euler
        angles are computed from its q. ``valid`` defaults to ``calibrated``; an invalid
        estimate is written with NaN orientation, angles and rates. No velocity, no
        covariance.
        """
        valid = bool(calibrated) if valid is None else bool(valid)
        _write_attitude(self._buf.mem, self._offs, int(t_ns), state, bool(calibrated), valid,
                        int(dropped), self.estimator)
        return self._buf.tobytes()

    def write_ekf(self, t_ns: int, st: np.ndarray, P: np.ndarray, used: bool) -> bytes:
        """:meth:`write` of a ``ThrustDragEkf``'s arrays ``st`` and ``P``, one numba call.

        ``used``: the sample was taken; a rejected one (or a filter not valid) publishes the
        estimate invalid, NaN orientation, angles, rates, velocity and position.
        """
        _write_ekf(self._buf.mem, self._offs, t_ns, st, P, self.estimator + 256 * bool(used))
        return self._buf.tobytes()


def _xyz(v: Vector3) -> tuple[float, float, float]:
    return (v.x, v.y, v.z)


NAN = float('nan')


@njit(cache=True)
def _put_attitude(mem: np.ndarray, offs: np.ndarray, t_ns: int, q: np.ndarray, rates: np.ndarray,
                  calibrated: bool, valid: bool, dropped: int, estimator: int,
                  resets: int) -> None:
    """The fields of every estimate (``offs``: stamp and ``AttitudeWriter.FIELDS`` offsets).

    Invalid: NaN orientation, Euler angles and rates.
    """
    cdr_jit.put_stamp(mem, offs[0], t_ns)
    f = mem.view(np.float64)
    o = offs[1] // 8
    e = offs[2] // 8
    r = offs[3] // 8
    if valid:
        f[o], f[o + 1], f[o + 2], f[o + 3] = q[1], q[2], q[3], q[0]     # x y z w
        euler_into(q, f[e:e + 3])
        f[r], f[r + 1], f[r + 2] = rates[0], rates[1], rates[2]
    else:
        for i in range(4):
            f[o + i] = np.nan
        for i in range(3):
            f[e + i] = np.nan
            f[r + i] = np.nan
    mem[offs[4]] = 1 if calibrated else 0
    mem[offs[5]] = 1 if valid else 0
    mem.view(np.uint32)[offs[6] // 4] = dropped
    mem[offs[10]] = estimator
    mem.view(np.uint32)[offs[11] // 4] = resets


@njit(cache=True)
def _write_attitude(mem: np.ndarray, offs: np.ndarray, t_ns: int, s: np.ndarray, calibrated: bool,
                    valid: bool, dropped: int, estimator: int) -> None:
    """Kernel of :meth:`AttitudeWriter.write_state`: no velocity, position or covariance."""
    _put_attitude(mem, offs, t_ns, s[0:4], s[10:13], calibrated, valid, dropped, estimator, 0)
    f = mem.view(np.float64)
    v = 0.0 if valid else np.nan
    for o in (offs[7] // 8, offs[12] // 8):
        f[o], f[o + 1], f[o + 2] = v, v, v
    for i in range(9):
        f[offs[8] // 8 + i] = 0.0
        f[offs[9] // 8 + i] = 0.0
        f[offs[13] // 8 + i] = 0.0


@njit(cache=True)
def _write_ekf(mem: np.ndarray, offs: np.ndarray, t_ns: int, st: np.ndarray, P: np.ndarray,
               code: int) -> None:
    """Kernel of :meth:`AttitudeWriter.write_ekf` (``thrust_drag_ekf``'s ``st`` layout).

    ``code``: the estimator's number plus 256 if the sample was used (one argument fewer
    for numba's dispatcher: this runs once per IMU sample).
    """
    estimator, used = code % 256, code >= 256
    calibrated = st[ekf.S_CALIBRATED] != 0.0
    valid = used and calibrated and st[ekf.S_VALID] != 0.0
    _put_attitude(mem, offs, t_ns, st[ekf.X_Q:ekf.X_Q + 4], st[ekf.S_RATES:ekf.S_RATES + 3],
                  calibrated, valid, int(st[ekf.S_REJ_IMU]), estimator, int(st[ekf.S_RESETS]))
    f = mem.view(np.float64)
    o, op = offs[7] // 8, offs[12] // 8
    for i in range(3):
        f[o + i] = st[ekf.X_V + i] if valid else np.nan
        f[op + i] = st[ekf.X_P + i] if valid else np.nan
    oq, ov, opc = offs[8] // 8, offs[9] // 8, offs[13] // 8
    for i in range(3):
        for j in range(3):
            f[oq + 3 * i + j] = P[ekf.E_TH + i, ekf.E_TH + j]
            f[ov + 3 * i + j] = P[ekf.E_V + i, ekf.E_V + j]
            f[opc + 3 * i + j] = P[ekf.E_P + i, ekf.E_P + j]


@njit(cache=True)
def _write_command(mem: np.ndarray, offs: np.ndarray, t_ns: int, u: np.ndarray,
                   armed: bool) -> None:
    """Kernel of :meth:`CommandWriter.write_u`."""
    cdr_jit.put_stamp_and_vectors(mem, offs, t_ns, u[:3], u[3:])
    mem[offs[3]] = 1 if armed else 0


@njit(cache=True)
def _write_status(mem: np.ndarray, offs: np.ndarray, t_ns: int, mode: int, out: np.ndarray,
                  z: np.ndarray, version: int, alt_err: float, stale: int, reason: int,
                  rejected: int, alt_stale: bool) -> None:
    """Kernel of :meth:`StatusWriter.write_period` (``out``: the controller's output array)."""
    cdr_jit.put_stamp(mem, offs[0], t_ns)
    mem[offs[1]] = mode
    mem[offs[9]] = reason
    f = mem.view(np.float64)
    n_e = len(out) - O_E
    for i in range(n_e):
        f[offs[2] // 8 + i] = out[O_E + i]
    for i in range(len(z)):
        f[offs[3] // 8 + i] = z[i]
    any_sat = False
    for i in range(6):
        s = out[O_SAT + i] != 0.0
        mem[offs[4] + i] = 1 if s else 0
        any_sat = any_sat or s
    mem[offs[5]] = 1 if (mode == MODE_ACTIVE and any_sat) else 0
    mem.view(np.uint32)[offs[6] // 4] = version
    f[offs[7] // 8] = alt_err
    mem.view(np.uint32)[offs[8] // 4] = stale
    mem.view(np.uint32)[offs[10] // 4] = rejected
    mem[offs[11]] = 1 if alt_stale else 0


class CommandWriter:
    """CDR bytes of :func:`~trt_sim.conversions.actuator_command_msg` (the controller's output)."""

    def __init__(self) -> None:
        self._w = writer(actuator_command_msg(0, (0.0,) * 3, (0.0,) * 3),
                         ('thrust', 'tilt', 'armed'))
        self._buf = cdr_jit.Buffer(self._w.codec, actuator_command_msg(0, (0.0,) * 3,
                                                                       (0.0,) * 3))
        b = self._buf
        self._offs = np.array([b.offset('header.stamp'), b.offset('thrust'), b.offset('tilt'),
                               b.offset('armed')], np.int64)
        self.write_u(0, np.zeros(6))                 # load the kernel now (cdr_jit.TailReader)

    def write(self, t_ns: int, thrust: Sequence[float], tilt: Sequence[float],
              armed: bool = True) -> bytes:
        """Bytes of ``actuator_command_msg(t_ns, thrust, tilt, armed)``."""
        return self._w.write(t_ns, thrust, tilt, bool(armed))

    def write_u(self, t_ns: int, u: np.ndarray, armed: bool = True) -> bytes:
        """:meth:`write` of ``u = [F1 F2 F3 a1 a2 a3]`` (float64 (6,)) in one numba call."""
        _write_command(self._buf.mem, self._offs, int(t_ns), u, bool(armed))
        return self._buf.tobytes()


class StatusWriter:
    """CDR bytes of :func:`status_msg` (the controller's status)."""

    FIELDS = ('mode', 'failsafe_reason', 'state_error', 'integral', 'saturated',
              'anti_windup_active', 'gain_set', 'gain_version', 'altitude_error', 'stale_inputs',
              'rejected_inputs', 'altitude_stale')

    def __init__(self) -> None:
        self._w = writer(ControllerStatus(header=header(0, 'base_link')), self.FIELDS)
        self._layouts = {}      # gain set name -> (Buffer, offsets) for write_period
        self._layout('')        # load the kernel now (cdr_jit.TailReader)

    def write_period(self, t_ns: int, controller: Controller) -> bytes:
        """:meth:`write` of a ``Controller``'s last period (``period_fields``), one numba call.

        The layout depends on the gain set's name (a string in the message): one buffer per
        name seen.
        """
        (mode, out, z, name, version, alt_err, stale, reason, rejected,
         alt_stale) = controller.period_fields()
        buf, offs = self._layouts.get(name) or self._layout(name, len(out) - O_E, len(z))
        _write_status(buf.mem, offs, int(t_ns), int(mode), out, z, int(version),
                      float(alt_err), int(stale), int(reason), int(rejected), bool(alt_stale))
        return buf.tobytes()

    def _layout(self, name: str, n_e: int = 9, n_z: int = 3) -> tuple:
        """The buffer and field offsets for gain set ``name`` (the kernel run once on it)."""
        if len(self._layouts) >= 64:
            self._layouts.clear()
        buf = cdr_jit.Buffer(self._w.codec, ControllerStatus(
            header=header(0, 'base_link'), state_error=[0.0] * n_e, integral=[0.0] * n_z,
            gain_set=name))
        offs = np.array([buf.offset(f) for f in (
            'header.stamp', 'mode', 'state_error', 'integral', 'saturated',
            'anti_windup_active', 'gain_version', 'altitude_error', 'stale_inputs',
            'failsafe_reason', 'rejected_inputs', 'altitude_stale')], np.int64)
        _write_status(buf.mem, offs, 0, 0, np.zeros(O_E + n_e), np.zeros(n_z), 0, 0.0, 0, 0, 0,
                      False)
        self._layouts[name] = (buf, offs)
        return buf, offs

    def write(self, t_ns: int, status: CoreStatus) -> bytes:
        """Bytes of ``status_msg(t_ns, status)``."""
        return self._w.write(
            t_ns, int(status.mode), int(status.failsafe_reason),
            [float(v) for v in status.state_error],
            [float(v) for v in status.integral], [bool(v) for v in status.saturated],
            bool(status.anti_windup_active), str(status.gain_set), int(status.gain_version),
            float(status.altitude_error), int(status.stale_inputs),
            int(status.rejected_inputs), bool(status.altitude_stale))


class RcWriter:
    """CDR bytes of :func:`rc_msg` (what the scripted pilot publishes)."""

    def __init__(self) -> None:
        self._w = writer(RcInput(header=header(0, '')),
                         ('raw', 'normalized', 'valid', 'frame_count'))

    def write(self, t_ns: int, normalized: list[float], valid: bool = True,
              frame_count: int = 0) -> bytes:
        """Bytes of ``rc_msg(t_ns, normalized, valid, frame_count)``."""
        return self._w.write(t_ns, *_rc_fields(normalized, valid, frame_count))


class SetpointWriter:
    """CDR bytes of :func:`setpoint_msg` (the setpoint mapper's output)."""

    def __init__(self) -> None:
        self._w = writer(SetpointMsg(header=header(0, 'base_link')),
                         (*SETPOINT_FIELDS, 'rc_lost'))

    def write(self, t_ns: int, sp: Setpoint, rc_lost: bool = False) -> bytes:
        """Bytes of ``setpoint_msg(t_ns, sp, rc_lost)``."""
        # (in SETPOINT_FIELDS order, written out: a generator per message cost more)
        return self._w.write(t_ns, float(sp.roll), float(sp.pitch), float(sp.yaw_rate),
                             float(sp.thrust_scale), float(sp.forward), float(sp.sideways),
                             bool(sp.altitude_hold), float(sp.altitude), bool(rc_lost))
