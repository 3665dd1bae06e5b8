"""MAVLink's frames <-> the project's (docs/CONVENTIONS.md, "MAVLink frames"); no ROS, no I/O.

MAVLink's body frame is FRD (x forward, y right, z down) and its world frame NED (x north,
y east, z down); the project's are FLU and ENU (REP 103) with the thesis Euler convention
``C_b^n = Rx(phi) Ry(theta) Rz(psi)`` (eq. 3.2). With ``F = diag(1, -1, -1)`` (FRD <-> FLU)
and ``M`` the ENU <-> NED swap (x <-> y, z -> -z), both their own inverses, a rotation is

    R (FRD -> NED) = M C F,        C (FLU -> ENU) = M R F,

and MAVLink's ATTITUDE angles are the ZYX Euler angles of R, ``R = Rz(yaw) Ry(pitch)
Rx(roll)``: nose up, right wing down and a clockwise turn seen from above are positive; a
vehicle level and pointing east (psi = 0) has yaw = +90 deg. Body vectors go FLU <-> FRD as
``(x, -y, -z)``, body rates too (``rollspeed, pitchspeed, yawspeed = p, -q, -r``).

The firmware computes the same angles from its quaternion (``trt_att_mavlink``, firmware/src/
core/fc.c); tests/firmware/test_frames.py holds the two to each other in both directions.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from trt_sim.rotations import dcm_from_euler, euler_from_dcm

if TYPE_CHECKING:
    from collections.abc import Sequence

F_FRD_FLU = np.diag([1.0, -1.0, -1.0])                   # FRD <-> FLU (its own inverse)
M_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # NED <-> ENU


def flu_to_frd(v: Sequence[float]) -> tuple[float, float, float]:
    """Body FLU (REP 103) vector -> MAVLink body FRD: ``(x, -y, -z)`` (and back: the same)."""
    return (float(v[0]), -float(v[1]), -float(v[2]))


frd_to_flu = flu_to_frd


def dcm_ned_from_enu(c: np.ndarray) -> np.ndarray:
    """``R = M C F``: the FRD -> NED rotation of the FLU -> ENU rotation ``C`` (3, 3)."""
    return M_NED_ENU @ np.asarray(c, float) @ F_FRD_FLU


def dcm_enu_from_ned(r: np.ndarray) -> np.ndarray:
    """``C = M R F``: the FLU -> ENU rotation of the FRD -> NED rotation ``R`` (3, 3)."""
    return M_NED_ENU @ np.asarray(r, float) @ F_FRD_FLU


def dcm_zyx(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (MAVLink's Euler order, angles in rad)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def zyx_from_dcm(r: np.ndarray) -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` [rad] of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (pitch in +-pi/2)."""
    r = np.asarray(r, float)
    pitch = math.asin(max(-1.0, min(1.0, -float(r[2, 0]))))
    return (math.atan2(float(r[2, 1]), float(r[2, 2])), pitch,
            math.atan2(float(r[1, 0]), float(r[0, 0])))


def attitude_to_mavlink(phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    """MAVLink ATTITUDE ``(roll, pitch, yaw)`` [rad] of thesis Euler angles (eq. 3.2) [rad]."""
    return zyx_from_dcm(dcm_ned_from_enu(dcm_from_euler(phi, theta, psi)))


def attitude_from_mavlink(roll: float, pitch: float, yaw: float
                          ) -> tuple[float, float, float]:
    """Thesis Euler angles ``(phi, theta, psi)`` [rad] of MAVLink ATTITUDE angles [rad]."""
    e = euler_from_dcm(dcm_enu_from_ned(dcm_zyx(roll, pitch, yaw)))
    return (float(e[0]), float(e[1]), float(e[2]))


def rates_to_mavlink(p: float, q: float, r: float) -> tuple[float, float, float]:
    """ATTITUDE ``(rollspeed, pitchspeed, yawspeed)`` [rad/s] of FLU body rates (and back)."""
    return flu_to_frd((p, q, r))


rates_from_mavlink = rates_to_mavlink
