"""Rotations in the thesis convention (ch. 3.1, eq. 3.1 to 3.4).

Attitude is ``C_b^n = Rx(phi) Ry(theta) Rz(psi)`` (eq. 3.2), which maps body vectors into the
world (navigation) frame. This is NOT the ROS/aerospace ``Rz Ry Rx`` order. Quaternions are
``[w, x, y, z]``, body-to-world, Hamilton product, so ``q = qx(phi) (x) qy(theta) (x) qz(psi)``
and ``q_dot = 0.5 q (x) [0, p, q, r]``. Angles in rad throughout.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from trt_common.jit import njit

if TYPE_CHECKING:
    from collections.abc import Sequence


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix Rx(a) of eq. 3.1 (a in rad)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix Ry(a) of eq. 3.1 (a in rad)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix Rz(a) of eq. 3.1 (a in rad)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def dcm_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """DCM ``C_b^n = Rx(phi) Ry(theta) Rz(psi)`` of eq. 3.2 (body to world), angles in rad."""
    return rot_x(phi) @ rot_y(theta) @ rot_z(psi)


def euler_from_dcm(c: np.ndarray) -> np.ndarray:
    """Euler angles ``(phi, theta, psi)`` in rad from ``C_b^n`` (inverse of eq. 3.2).

    ``theta = asin(C[0,2])``, ``phi = atan2(-C[1,2], C[2,2])``, ``psi = atan2(-C[0,1], C[0,0])``;
    theta in [-pi/2, pi/2], singular (gimbal lock) at theta = +-pi/2 as T of eq. 3.3.
    """
    theta = math.asin(max(-1.0, min(1.0, float(c[0, 2]))))
    phi = math.atan2(-float(c[1, 2]), float(c[2, 2]))
    psi = math.atan2(-float(c[0, 1]), float(c[0, 0]))
    return np.array([phi, theta, psi])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a (x) b`` of two ``[w, x, y, z]`` quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def quat_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` of ``C_b^n = Rx(phi) Ry(theta) Rz(psi)`` (eq. 3.2), rad."""
    qx = np.array([math.cos(phi / 2), math.sin(phi / 2), 0.0, 0.0])
    qy = np.array([math.cos(theta / 2), 0.0, math.sin(theta / 2), 0.0])
    qz = np.array([math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)])
    return quat_mul(quat_mul(qx, qy), qz)


def _dcm_rows(w: float, x: float, y: float, z: float) -> tuple:
    """Rows of ``C_b^n`` (body to world) of a unit quaternion, as tuples of Python floats."""
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def dcm_from_quat(q: np.ndarray) -> np.ndarray:
    """DCM ``C_b^n`` (body to world) of a ``[w, x, y, z]`` quaternion (normalised here)."""
    q = np.asarray(q, dtype=float)
    # Python floats: the same IEEE arithmetic, without numpy scalar overhead
    return np.array(_dcm_rows(*(q / np.linalg.norm(q)).tolist()))


def rotate_to_body(q: Sequence[float], v: Sequence[float]) -> tuple[float, float, float]:
    """``C_n^b v = C_b^n^T v`` as three floats: world vector ``v`` (3,) in body axes.

    ``q`` ``[w, x, y, z]`` (normalised here). The same as ``dcm_from_quat(q).T @ v`` to
    rounding (numpy's product may sum in another order); in scalar arithmetic because the
    plant's sensor models call it every control period.
    """
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    r0, r1, r2 = _dcm_rows(w / n, x / n, y / n, z / n)
    v0, v1, v2 = v
    return tuple(r0[j] * v0 + r1[j] * v1 + r2[j] * v2 for j in range(3))


def euler_from_quat(q: Sequence[float]) -> np.ndarray:
    """Euler angles ``[phi, theta, psi]`` in rad, thesis convention (eq. 3.2), of a quaternion.

    The DCM entries of ``dcm_from_quat`` that ``euler_from_dcm`` needs, in scalar arithmetic
    (this runs every control period in the estimator and the plant).
    """
    q = np.asarray(q, dtype=float).reshape(-1)
    w, x, y, z = (q / math.sqrt(q.dot(q))).tolist()
    c02 = 2 * (x * z + w * y)
    c12 = 2 * (y * z - w * x)
    c22 = 1 - 2 * (x * x + y * y)
    c01 = 2 * (x * y - w * z)
    c00 = 1 - 2 * (y * y + z * z)
    theta = math.asin(max(-1.0, min(1.0, c02)))
    return np.array([math.atan2(-c12, c22), theta, math.atan2(-c01, c00)])


@njit(cache=True)
def rotate_to_body_k(q: np.ndarray, v0: float, v1: float, v2: float, out: np.ndarray) -> None:
    """:func:`rotate_to_body` of ``q`` (4,) and ``(v0, v1, v2)`` into ``out`` (3,), bit for bit."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    out[0] = r00 * v0 + r10 * v1 + r20 * v2
    out[1] = r01 * v0 + r11 * v1 + r21 * v2
    out[2] = r02 * v0 + r12 * v1 + r22 * v2


@njit(cache=True)
def euler_into(q: np.ndarray, out: np.ndarray) -> None:
    """:func:`euler_from_quat` of ``q`` (4,) into ``out`` (3,), bit for bit, for numba kernels."""
    n = math.sqrt(np.dot(q, q))
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    c02 = 2 * (x * z + w * y)
    c12 = 2 * (y * z - w * x)
    c22 = 1 - 2 * (x * x + y * y)
    c01 = 2 * (x * y - w * z)
    c00 = 1 - 2 * (y * y + z * z)
    out[0] = math.atan2(-c12, c22)
    out[1] = math.asin(max(-1.0, min(1.0, c02)))
    out[2] = math.atan2(-c01, c00)


def t_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """Matrix T of eq. 3.3: ``[p, q, r] = T [phi', theta', psi']`` (independent of phi)."""
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([[ct * cp, sp, 0.0], [-ct * sp, cp, 0.0], [st, 0.0, 1.0]])


def t_inverse(phi: float, theta: float, psi: float) -> np.ndarray:
    """``T^-1`` of eq. 3.4: Euler rates from body rates; singular at theta = +-pi/2."""
    ct, tt = math.cos(theta), math.tan(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([[cp / ct, -sp / ct, 0.0], [sp, cp, 0.0], [-cp * tt, sp * tt, 1.0]])
