"""Odometry and TF of the flight as CDR bytes: ``nav_msgs/Odometry`` and ``tf2_msgs/TFMessage``.

No rclpy and no message classes (``tf2_msgs`` is not installed everywhere): each message is a
fixed CDR template (its frame names do not change) whose stamp and numbers are packed in place
(:class:`_Template`); tests compare the bytes with rosbags' serialiser. Used by the recorder
(the bag's ``/tf`` and odometry, :mod:`trt_bringup.recorder_node`) and by the state publisher
node (the same messages live, :mod:`trt_bringup.state_publisher_node`).

Frames (REP 103 axes, REP 105 names; docs/CONVENTIONS.md):

- ``world``: inertial, z up (ENU), the plant's world frame; the fixed frame of the flight.
- ``base_link``: the body, x forward, y left, z up, origin at the centre of gravity.
- ``rotor_1``, ``rotor_2``, ``rotor_3``: each rotor's hub, at arm ``L_i`` from the centre of
  gravity (Table 4.1), turned with its tilt: ``Ry(a_i)`` for motors 1 and 2, ``Rx(a_3)`` for
  motor 3 (the thrust vector is the rotor frame's z axis, thesis eq. 3.7).

``/tf``: ``world -> base_link`` (ground truth) and ``base_link -> rotor_i`` (the tilt the
servo models deliver). ``/trt/odometry/ground_truth``: ``frame_id world``, ``child_frame_id
base_link``, pose = truth position and orientation, twist in ``base_link`` (nav_msgs:
the twist is in the child frame): the world velocity rotated into the body, and the body
rates; covariance zero (exact). ``/trt/odometry/estimate``: the estimator's
``/trt/attitude``: orientation and body rates; position from its ``position`` field (world
frame: the EKF's barometer-aided height and dead-reckoned x, y) on each axis whose
``position_covariance`` entry is > 0, otherwise zero with variance :data:`UNKNOWN_VARIANCE`;
linear velocity from its ``velocity`` field (world frame, m/s, rotated into ``base_link``) on
each axis the estimator estimates (``velocity_covariance`` entry > 0), otherwise zero with
variance :data:`UNKNOWN_VARIANCE`;
covariances from its ``orientation_covariance``, ``velocity_covariance`` and
``position_covariance`` (3 x 3, row major) fields where it has them.
"""

from __future__ import annotations

import math
import struct
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

WORLD_FRAME, BODY_FRAME = 'world', 'base_link'
ROTOR_FRAMES = ('rotor_1', 'rotor_2', 'rotor_3')
ODOMETRY_TRUTH = '/trt/odometry/ground_truth'
ODOMETRY_ESTIMATE = '/trt/odometry/estimate'
TF_TOPIC = '/tf'
ODOMETRY_TYPE = 'nav_msgs/msg/Odometry'
TF_TYPE = 'tf2_msgs/msg/TFMessage'
#: Variance [m^2, (m/s)^2] of what the estimate does not estimate (ROS reads 0 as "unknown"
#: for some consumers and "exact" for others; a huge variance says "not estimated" to all).
UNKNOWN_VARIANCE = 1e12


class _Template:
    """Plain little-endian CDR of one message layout, with the offsets of its numbers.

    Built by calls in field order (``stamp``, ``string``, ``doubles``, ``count``); the float64
    runs between strings form *blocks*, each filled by one ``struct.pack_into``.
    :meth:`pack` returns the message bytes for a stamp and the values of every block, in order.
    """

    def __init__(self) -> None:
        self.buf = bytearray(b'\x00\x01\x00\x00')
        self.stamps = []
        self.blocks = []          # [offset, n doubles] of each run of float64 fields
        self._structs = []

    def _align(self, size: int) -> None:
        pad = (-(len(self.buf) - 4)) % size
        self.buf.extend(bytes(pad))

    def stamp(self) -> None:
        self._align(4)
        self.stamps.append(len(self.buf))
        self.buf.extend(bytes(8))

    def string(self, text: str) -> None:
        raw = text.encode() + b'\x00'
        self._align(4)
        self.buf.extend(struct.pack('<I', len(raw)) + raw)

    def count(self, n: int) -> None:
        self._align(4)
        self.buf.extend(struct.pack('<I', n))

    def doubles(self, n: int) -> None:
        self._align(8)
        if self.blocks and self.blocks[-1][0] + 8 * self.blocks[-1][1] == len(self.buf):
            self.blocks[-1][1] += n
        else:
            self.blocks.append([len(self.buf), n])
        self.buf.extend(bytes(8 * n))
        self._structs = [(at, struct.Struct(f'<{k}d')) for at, k in self.blocks]

    def pack(self, t_ns: int, *blocks: Sequence[float]) -> bytes:
        """The message bytes at stamp ``t_ns`` [ns], ``blocks``: the doubles of each block."""
        out = bytearray(self.buf)
        sec, nsec = divmod(int(t_ns), 1_000_000_000)
        for at in self.stamps:
            struct.pack_into('<iI', out, at, sec, nsec)
        for (at, st), values in zip(self._structs, blocks):
            st.pack_into(out, at, *values)
        return bytes(out)


def _header(t: _Template, frame_id: str) -> None:
    t.stamp()
    t.string(frame_id)


_ZERO36 = (0.0,) * 36


class OdometryWriter:
    """``nav_msgs/Odometry`` bytes with fixed ``frame_id`` and ``child_frame_id``."""

    def __init__(self, frame_id: str = WORLD_FRAME, child_frame_id: str = BODY_FRAME) -> None:
        t = self._t = _Template()
        _header(t, frame_id)
        t.string(child_frame_id)
        t.doubles(3 + 4 + 36 + 3 + 3 + 36)   # pose, its covariance, twist, its covariance

    def write(self, t_ns: int, position: tuple, q_wxyz: tuple, linear_body: tuple,
              angular_body: tuple, pose_cov: list[float] | tuple = _ZERO36,
              twist_cov: list[float] | tuple = _ZERO36) -> bytes:
        """Bytes of one message.

        Position [m, world], orientation ``[w x y z]`` body to world, linear [m/s] and angular
        [rad/s] velocity in the child frame, 6 x 6 covariances (36 values, row major,
        ``[x y z rot_x rot_y rot_z]``).
        """
        w, x, y, z = q_wxyz
        return self._t.pack(t_ns, (*position, x, y, z, w, *pose_cov, *linear_body,
                                   *angular_body, *twist_cov))


class TfWriter:
    """``tf2_msgs/TFMessage`` bytes of fixed ``(parent, child)`` frame pairs, one stamp."""

    def __init__(self, pairs: list) -> None:
        self.pairs = tuple(pairs)
        t = self._t = _Template()
        t.count(len(self.pairs))
        for parent, child in self.pairs:
            _header(t, parent)
            t.string(child)
            t.doubles(3 + 4)                 # translation, rotation x y z w

    def write(self, t_ns: int, transforms: tuple) -> bytes:
        """Bytes at ``t_ns`` [ns]; ``transforms``: per pair ``(translation [m], q [w x y z])``."""
        return self._t.pack(t_ns, *((*trans, q[1], q[2], q[3], q[0])
                                    for trans, q in transforms))


def tilt_quaternion(motor: int, angle: float) -> tuple:
    """Rotor frame to ``base_link`` ``[w x y z]``: ``Ry(a)`` (motors 1, 2), ``Rx(a)`` (motor 3)."""
    c, s = math.cos(0.5 * angle), math.sin(0.5 * angle)
    return (c, 0.0, s, 0.0) if motor < 2 else (c, s, 0.0, 0.0)


def rotate_matrix(q_wxyz: tuple) -> np.ndarray:
    """``C_b^n`` (3 x 3) of a unit quaternion ``[w x y z]`` (body to world)."""
    w, x, y, z = (float(a) for a in q_wxyz)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rotate_to_body(q_wxyz: tuple, v: Sequence[float]) -> np.ndarray:
    """``C_n^b v``: a world vector in body axes for attitude ``q`` (body to world)."""
    return rotate_matrix(q_wxyz).T @ np.asarray(v, float)


class Decimator:
    """Passes one sample per ``1 / rate_hz`` of its stamps.

    The first at or after each multiple of the period, so the kept stamps do not depend on
    when the stream started.
    """

    def __init__(self, rate_hz: float) -> None:
        if not rate_hz > 0:
            raise ValueError(f'rate_hz: must be > 0, got {rate_hz}')
        self.period_ns = int(round(1e9 / float(rate_hz)))
        self._next = -1

    def __call__(self, t_ns: int) -> bool:
        """True if the sample stamped ``t_ns`` is kept."""
        if t_ns < self._next:
            return False
        self._next = (t_ns // self.period_ns + 1) * self.period_ns
        return True


class FlightFrames:
    """The flight's odometry and ``/tf`` messages from ground truth and the attitude estimate.

    ``arms``: (3, 3) rotor positions [m] in ``base_link`` (vehicle parameters, Table 4.1).
    """

    def __init__(self, arms: np.ndarray) -> None:
        self.arms = [tuple(float(v) for v in row) for row in np.asarray(arms, float).reshape(3, 3)]
        self._truth = OdometryWriter()
        self._estimate = OdometryWriter()
        self._tf = TfWriter([(WORLD_FRAME, BODY_FRAME)]
                            + [(BODY_FRAME, r) for r in ROTOR_FRAMES])
        unknown = np.zeros((6, 6))
        unknown[:3, :3] = np.eye(3) * UNKNOWN_VARIANCE
        self._unknown_pose = self._unknown_twist = tuple(unknown.ravel().tolist())

    def truth_odometry(self, t_ns: int, position: tuple, velocity: tuple, q_wxyz: tuple,
                       omega: tuple) -> bytes:
        """``/trt/odometry/ground_truth`` of the truth.

        Position [m], velocity [m/s] (world), attitude ``[w x y z]``, body rates [rad/s].
        """
        return self._truth.write(t_ns, position, q_wxyz, _to_body(q_wxyz, velocity), omega)

    def tf(self, t_ns: int, position: tuple, q_wxyz: tuple, tilt: tuple) -> bytes:
        """``/tf`` of the truth.

        world -> base_link (position [m], attitude) and base_link -> rotor_i (tilt [rad] of
        motors 1..3).
        """
        a = self.arms
        return self._tf.write(t_ns, ((position, q_wxyz), (a[0], tilt_quaternion(0, tilt[0])),
                                     (a[1], tilt_quaternion(1, tilt[1])),
                                     (a[2], tilt_quaternion(2, tilt[2]))))

    def estimate_odometry(self, t_ns: int, q_wxyz: tuple, omega: tuple,
                          velocity: tuple | None = None, orientation_cov: tuple | None = None,
                          velocity_cov: tuple | None = None, position: tuple | None = None,
                          position_cov: tuple | None = None) -> bytes:
        """``/trt/odometry/estimate`` from the attitude estimate (module docstring).

        ``velocity``, ``position``: world frame [m/s, m] or None; covariances 3 x 3 (9
        values) or None. A velocity or position axis (world) whose variance is not > 0 is not
        estimated: zero, variance :data:`UNKNOWN_VARIANCE` (the velocity's then rotated into
        ``base_link`` with the rest). A velocity without a covariance is taken as exact.
        """
        pose_cov, twist_cov = self._unknown_pose, self._unknown_twist
        xyz = (0.0, 0.0, 0.0)
        pos = _estimated_axes(position, position_cov)
        if orientation_cov is not None or pos is not None:
            c = np.array(pose_cov).reshape(6, 6)
            if orientation_cov is not None:
                c[3:, 3:] = np.asarray(orientation_cov, float).reshape(3, 3)
            if pos is not None:
                xyz, c[:3, :3] = tuple(pos[0]), pos[1]
            pose_cov = c.ravel().tolist()
        linear = (0.0, 0.0, 0.0)
        if velocity is not None and velocity_cov is not None:
            vel = _estimated_axes(velocity, velocity_cov)
            if vel is not None:                         # (else: no velocity estimate at all)
                linear = _to_body(q_wxyz, vel[0])
                r = rotate_matrix(q_wxyz)
                c = np.zeros((6, 6))
                c[:3, :3] = r.T @ vel[1] @ r
                twist_cov = c.ravel().tolist()
        elif velocity is not None:
            linear = _to_body(q_wxyz, velocity)
            twist_cov = np.zeros(36).tolist()
        return self._estimate.write(t_ns, xyz, q_wxyz, linear, omega, pose_cov, twist_cov)


def _estimated_axes(values: tuple | None, cov: tuple | None) -> tuple | None:
    """``(values, 3 x 3 covariance)`` with the axes the estimator does not estimate marked.

    An axis whose variance is not > 0 becomes zero with variance :data:`UNKNOWN_VARIANCE`,
    uncorrelated with the others; None if no axis is estimated.
    """
    if values is None or cov is None:
        return None
    c = np.asarray(cov, float).reshape(3, 3).copy()
    unknown = [i for i in range(3) if not c[i, i] > 0.0]
    if len(unknown) == 3:
        return None
    v = [float(x) for x in values]
    for i in unknown:
        v[i] = 0.0
        c[i, :] = c[:, i] = 0.0
        c[i, i] = UNKNOWN_VARIANCE
    return v, c


def _to_body(q: tuple, v: tuple) -> tuple:
    """:func:`rotate_to_body` in scalar floats (``v' = q* v q``), for the per-sample path."""
    w, x, y, z = q
    vx, vy, vz = v
    # C^T v with C = rotate_matrix(q)
    return ((1 - 2 * (y * y + z * z)) * vx + 2 * (x * y + w * z) * vy + 2 * (x * z - w * y) * vz,
            2 * (x * y - w * z) * vx + (1 - 2 * (x * x + z * z)) * vy + 2 * (y * z + w * x) * vz,
            2 * (x * z + w * y) * vx + 2 * (y * z - w * x) * vy + (1 - 2 * (x * x + y * y)) * vz)
