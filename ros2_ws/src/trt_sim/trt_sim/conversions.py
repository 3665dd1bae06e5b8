"""ROS message <-> numpy conversions for the plant (the only trt_sim module that knows messages).

Units are SI throughout; frames as in docs/CONVENTIONS.md (``world`` z up, ``base_link`` FLU).
Quaternions are ``[w, x, y, z]`` arrays here and ``geometry_msgs/Quaternion`` (x, y, z, w) there.

The ``*_msg`` functions build message objects (the reference meaning of every field). The
graph's nodes publish the same messages as CDR bytes (:class:`PlantMessages`, and writers made
by :func:`writer`) and take them with raw subscriptions; the ``*_to_*`` readers accept either a
message object or its CDR bytes (``trt_common.cdr`` explains why: about 3 to 10 times less time
per message in rclpy).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from geometry_msgs.msg import Point
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, MagneticField

from trt_common import cdr_jit
from trt_common.jit import njit
from trt_common.messages import (
    BODY_FRAME,
    WORLD_FRAME,
    FieldReader,
    Reader,
    clock_msg,
    codec,
    header,
    quaternion,
    vector3,
    writer,
)
from trt_msgs.msg import ActuatorCommand, VehicleState

from .plant_schedule import STREAMS as PERIOD_STREAMS  # noqa: F401 (the order of period_bytes)
from .rotations import euler_into
from .sensors import DUE_BARO, DUE_IMU, DUE_MAG, DUE_TRUTH

if TYPE_CHECKING:
    from collections.abc import Sequence


def imu_msg(t_ns: int, gyro: tuple, accel: tuple, gyro_var: float = 0.0,
            accel_var: float = 0.0) -> Imu:
    """``sensor_msgs/Imu`` in ``base_link`` from gyro [rad/s] and specific force [m/s^2].

    The IMU reports no orientation (``orientation_covariance[0] = -1``, as REP 145 asks);
    ``gyro_var`` [(rad/s)^2] and ``accel_var`` [(m/s^2)^2] go on the covariance diagonals.
    """
    msg = Imu(header=header(t_ns, BODY_FRAME))
    msg.angular_velocity = vector3(gyro)
    msg.linear_acceleration = vector3(accel)
    msg.orientation_covariance[0] = -1.0
    for i in range(3):
        msg.angular_velocity_covariance[4 * i] = float(gyro_var)
        msg.linear_acceleration_covariance[4 * i] = float(accel_var)
    return msg


def mag_msg(t_ns: int, field_tesla: tuple, var_t2: float = 0.0) -> MagneticField:
    """``sensor_msgs/MagneticField`` [T] in ``base_link`` from a field in tesla."""
    msg = MagneticField(header=header(t_ns, BODY_FRAME))
    msg.magnetic_field = vector3(field_tesla)
    for i in range(3):
        msg.magnetic_field_covariance[4 * i] = float(var_t2)
    return msg


def baro_msg(t_ns: int, pressure_pa: float, var_pa2: float = 0.0) -> FluidPressure:
    """``sensor_msgs/FluidPressure`` [Pa] (static pressure at the vehicle)."""
    return FluidPressure(header=header(t_ns, BODY_FRAME), fluid_pressure=float(pressure_pa),
                         variance=float(var_pa2))


def vehicle_state_msg(t_ns: int, position: tuple, velocity: tuple, q_wxyz: tuple, euler: tuple,
                      omega: tuple, accel: tuple, thrust: tuple, tilt: tuple) -> VehicleState:
    """``trt_msgs/VehicleState`` (ground truth, world frame) from arrays in SI units."""
    return VehicleState(
        header=header(t_ns, WORLD_FRAME),
        position=Point(x=float(position[0]), y=float(position[1]), z=float(position[2])),
        velocity=vector3(velocity), orientation=quaternion(q_wxyz),
        euler=vector3(euler), angular_velocity=vector3(omega), acceleration=vector3(accel),
        thrust=[float(v) for v in thrust], tilt=[float(v) for v in tilt])


def actuator_command_msg(t_ns: int, thrust: tuple, tilt: tuple,
                         armed: bool = True) -> ActuatorCommand:
    """``trt_msgs/ActuatorCommand`` from thrust [N] and tilt [rad] arrays (motors 1..3)."""
    return ActuatorCommand(header=header(t_ns, BODY_FRAME), thrust=[float(v) for v in thrust],
                           tilt=[float(v) for v in tilt], armed=bool(armed))


class PlantMessages:
    """The plant's output messages as CDR bytes, one reusable writer per topic.

    Each ``*_msg`` method returns the serialised form of the message the module's function of
    the same name builds for the same arguments (frames and covariances come from that
    function's message; tests/test_message_reuse.py deserialises and compares).
    ``variances``: the sensor models' ``SensorSuite.variances`` (``gyro``, ``accel``, ``mag``,
    ``baro``), written once into the messages' covariance fields (the per-period kernels
    fill only stamps and readings); None: zero (unknown).
    """

    def __init__(self, variances: dict[str, float] | None = None) -> None:
        v = {'gyro': 0.0, 'accel': 0.0, 'mag': 0.0, 'baro': 0.0, **(variances or {})}
        self.variances = v
        zero = (0.0, 0.0, 0.0)
        self._truth = writer(
            vehicle_state_msg(0, zero, zero, (1.0, 0.0, 0.0, 0.0), zero, zero, zero, zero, zero),
            ('position', 'velocity', 'orientation', 'euler', 'angular_velocity', 'acceleration',
             'thrust', 'tilt'))
        # The per-period messages are filled in place by numba (trt_common.cdr_jit), all five in
        # one call (period_bytes): their buffers share one memory.
        self._clock_buf = cdr_jit.Buffer(codec(Clock), clock_msg(0))
        self._truth_buf = cdr_jit.Buffer(codec(VehicleState), vehicle_state_msg(
            0, zero, zero, (1.0, 0.0, 0.0, 0.0), zero, zero, zero, zero, zero))
        self._mag_buf = cdr_jit.Buffer(codec(MagneticField), mag_msg(0, zero, v['mag']))
        self._baro_buf = cdr_jit.Buffer(codec(FluidPressure), baro_msg(0, 0.0, v['baro']))
        self._imu_buf = cdr_jit.Buffer(codec(Imu), imu_msg(0, zero, zero, v['gyro'],
                                                           v['accel']))
        self._buffers = (self._clock_buf, self._truth_buf, self._mag_buf, self._baro_buf,
                         self._imu_buf)                         # PERIOD_STREAMS order
        self._mem, starts = cdr_jit.share_memory(self._buffers)
        fields = (('clock',), ('header.stamp', 'position', 'velocity', 'orientation', 'euler',
                               'angular_velocity', 'acceleration', 'thrust', 'tilt'),
                  ('header.stamp', 'magnetic_field'), ('header.stamp', 'fluid_pressure'),
                  ('header.stamp', 'angular_velocity', 'linear_acceleration'))
        offs = [[start + b.offset(f) for f in names]
                for b, start, names in zip(self._buffers, starts, fields)]
        self._clock_off = offs[0][0]
        self._truth_offs = np.array(offs[1], np.int64)
        self._mag_offs = np.array(offs[2], np.int64)
        self._baro_offs = np.array(offs[3], np.int64)
        self._imu_offs = np.array(offs[4], np.int64)
        self._period_offs = np.array([o for group in offs for o in group], np.int64)
        # Load (or compile) the kernels now (cdr_jit.TailReader says why).
        x0 = np.zeros(13)
        x0[6] = 1.0
        self.clock_msg(0)
        self.imu_msg(0, x0[:3], x0[:3])
        self.mag_msg(0, x0[:3])
        self.baro_msg(0, 0.0)
        self.vehicle_state_from(0, x0, x0[:3], x0[:6])
        self.period_bytes(0, 0, x0, x0[:3], x0[:6], np.zeros(10))

    def clock_msg(self, t_ns: int) -> bytes:
        """``rosgraph_msgs/Clock`` for sim time ``t_ns`` [ns]."""
        b = self._clock_buf
        cdr_jit.put_stamp(self._mem, self._clock_off, int(t_ns))
        return b.tobytes()

    def imu_msg(self, t_ns: int, gyro: np.ndarray, accel: np.ndarray) -> bytes:
        """``sensor_msgs/Imu`` (see :func:`imu_msg`, the set variances); gyro, accel (3,)."""
        cdr_jit.put_stamp_and_vectors(self._mem, self._imu_offs, int(t_ns),
                                      np.asarray(gyro, float), np.asarray(accel, float))
        return self._imu_buf.tobytes()

    def mag_msg(self, t_ns: int, field_tesla: np.ndarray) -> bytes:
        """``sensor_msgs/MagneticField`` [T] (see :func:`mag_msg`, the set variance)."""
        cdr_jit.put_stamp(self._mem, self._mag_offs[0], int(t_ns))
        cdr_jit.put_doubles(self._mem, self._mag_offs[1], np.asarray(field_tesla, float))
        return self._mag_buf.tobytes()

    def baro_msg(self, t_ns: int, pressure_pa: float) -> bytes:
        """``sensor_msgs/FluidPressure`` [Pa] (see :func:`baro_msg`, the set variance)."""
        cdr_jit.put_stamp(self._mem, self._baro_offs[0], int(t_ns))
        cdr_jit.put_doubles(self._mem, self._baro_offs[1], np.array([float(pressure_pa)]))
        return self._baro_buf.tobytes()

    def vehicle_state_msg(self, t_ns: int, position: Sequence[float], velocity: Sequence[float],
                          q_wxyz: tuple, euler: Sequence[float], omega: Sequence[float],
                          accel: Sequence[float], thrust: Sequence[float],
                          tilt: Sequence[float]) -> bytes:
        """``trt_msgs/VehicleState`` (see :func:`vehicle_state_msg`)."""
        w, x, y, z = q_wxyz
        return self._truth.write(t_ns, position, velocity, (x, y, z, w), euler, omega, accel,
                                 thrust, tilt)

    def vehicle_state_from(self, t_ns: int, x: np.ndarray, accel: np.ndarray,
                           actuator: np.ndarray) -> bytes:
        """:meth:`vehicle_state_msg` of a simulator state in one numba call.

        ``x`` (13,) ``[pos, vel, quat wxyz, omega]``, ``accel`` world acceleration (3,)
        [m/s^2], ``actuator`` ``[F1 F2 F3 a1 a2 a3]``; Euler angles from the quaternion
        (``euler_from_quat``, bit for bit).
        """
        _write_truth(self._mem, self._truth_offs, int(t_ns), x, accel, actuator)
        return self._truth_buf.tobytes()

    def period_bytes(self, t_ns: int, due: int, x: np.ndarray, accel: np.ndarray,
                     actuator: np.ndarray, readings: np.ndarray) -> tuple:
        """A plant period's messages (:meth:`PlantCore.sample_period`'s values) in one call.

        Returns a tuple in ``PERIOD_STREAMS`` order (clock, ground truth, mag, baro, IMU): the
        CDR bytes of each stream whose ``DUE_*`` bit is set in ``due`` (the clock always),
        None for the others. Each is what :meth:`clock_msg`, :meth:`vehicle_state_from`,
        :meth:`mag_msg`, :meth:`baro_msg` and :meth:`imu_msg` give for the same values.
        """
        _write_period(self._mem, self._period_offs, int(t_ns), due, x, accel, actuator,
                      readings)
        b = self._buffers
        return (b[0].tobytes(),
                b[1].tobytes() if due & DUE_TRUTH else None,
                b[2].tobytes() if due & DUE_MAG else None,
                b[3].tobytes() if due & DUE_BARO else None,
                b[4].tobytes() if due & DUE_IMU else None)


#: The streams of :meth:`PlantMessages.period_bytes`, in its (the lockstep) order.


@njit(cache=True)
def _write_truth(mem: np.ndarray, offs: np.ndarray, t_ns: int, x: np.ndarray, accel: np.ndarray,
                 act: np.ndarray) -> None:
    """Kernel of :meth:`PlantMessages.vehicle_state_from`."""
    cdr_jit.put_stamp(mem, offs[0], t_ns)
    f = mem.view(np.float64)
    for i in range(3):
        f[offs[1] // 8 + i] = x[i]
        f[offs[2] // 8 + i] = x[3 + i]
        f[offs[5] // 8 + i] = x[10 + i]
        f[offs[6] // 8 + i] = accel[i]
        f[offs[7] // 8 + i] = act[i]
        f[offs[8] // 8 + i] = act[3 + i]
    o = offs[3] // 8
    f[o], f[o + 1], f[o + 2], f[o + 3] = x[7], x[8], x[9], x[6]      # x y z w
    euler_into(x[6:10], f[offs[4] // 8:offs[4] // 8 + 3])


@njit(cache=True)
def _write_period(mem: np.ndarray, offs: np.ndarray, t_ns: int, due: int, x: np.ndarray,
                  accel: np.ndarray, act: np.ndarray, r: np.ndarray) -> None:
    """Kernel of :meth:`PlantMessages.period_bytes`.

    ``offs``: offsets in the shared memory, clock 1, truth 9, mag 2, baro 2, IMU 3.
    """
    cdr_jit.put_stamp(mem, offs[0], t_ns)
    if due & DUE_TRUTH:
        _write_truth(mem, offs[1:10], t_ns, x, accel, act)
    if due & DUE_MAG:
        cdr_jit.put_stamp(mem, offs[10], t_ns)
        cdr_jit.put_doubles(mem, offs[11], r[6:9])
    if due & DUE_BARO:
        cdr_jit.put_stamp(mem, offs[12], t_ns)
        cdr_jit.put_doubles(mem, offs[13], r[9:10])
    if due & DUE_IMU:
        cdr_jit.put_stamp_and_vectors(mem, offs[14:17], t_ns, r[0:3], r[3:6])


_COMMAND = Reader(ActuatorCommand, 'thrust', 'tilt', 'armed')
_TRUTH = Reader(VehicleState, 'position', 'velocity', 'orientation', 'euler',
                'angular_velocity', 'acceleration', 'thrust', 'tilt')
_IMU = Reader(Imu, 'angular_velocity', 'linear_acceleration')


def actuator_command_to_u(msg: ActuatorCommand | bytes) -> tuple[np.ndarray, bool, int]:
    """``trt_msgs/ActuatorCommand`` (object or CDR) -> (u [F1..F3, a1..a3], armed, stamp [ns])."""
    r = _COMMAND
    v = r.slots(msg)
    f, a = r['thrust'], r['tilt']
    return np.array(v[f.start:a.stop], dtype=float), bool(v[r['armed'].start]), r.stamp_ns(v)


def vehicle_state_to_arrays(msg: VehicleState | bytes) -> dict:
    """``trt_msgs/VehicleState`` (object or CDR) -> dict of numpy arrays (position, euler, ...)."""
    r = _TRUTH
    v = r.slots(msg)
    x, y, z, w = v[r['orientation']]
    return {
        't_ns': r.stamp_ns(v),
        'position': np.array(v[r['position']]),
        'velocity': np.array(v[r['velocity']]),
        'quaternion': np.array([w, x, y, z]),
        'euler': np.array(v[r['euler']]),
        'omega': np.array(v[r['angular_velocity']]),
        'acceleration': np.array(v[r['acceleration']]),
        'thrust': np.array(v[r['thrust']], dtype=float),
        'tilt': np.array(v[r['tilt']], dtype=float),
    }


def imu_to_arrays(msg: Imu | bytes) -> tuple[int, np.ndarray, np.ndarray]:
    """``sensor_msgs/Imu`` (object or CDR) -> (t [ns], gyro [rad/s], accel [m/s^2])."""
    r = _IMU
    v = r.slots(msg)
    return (r.stamp_ns(v), np.array(v[r['angular_velocity']]),
            np.array(v[r['linear_acceleration']]))


class CommandReader(FieldReader):
    """``/trt/actuator_command``: ``sample`` = thrust [N] (3), tilt [rad] (3), armed (1 / 0)."""

    def __init__(self) -> None:
        super().__init__(ActuatorCommand, 'thrust', 'tilt', 'armed')


class ImuReader(FieldReader):
    """``/trt/imu``: ``sample`` = gyro [rad/s] (3), accel [m/s^2] (3) (the estimator's input)."""

    def __init__(self) -> None:
        super().__init__(Imu, 'angular_velocity', 'linear_acceleration')
