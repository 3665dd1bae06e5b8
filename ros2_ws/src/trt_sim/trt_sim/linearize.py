"""Linearisation of the TRT attitude model (thesis sec. 5.1, eq. 5.1 to 5.4, Appendix A and B).

State ``x = [phi, theta, psi, p, q, r]`` (rad, rad/s), input ``u = [F1, F2, F3, a1, a2, a3]``
(N, rad); ``x' = A (x - x0) + B (u - u0)`` (eq. 5.4), ``a_ij = dh_i/dx_j``, ``b_ij = dh_i/du_j``
(eq. 5.2) of ``dynamics.attitude_rhs`` (eq. 3.10 with T^-1 of eq. 3.4).

Note on Appendix A: the printed gyroscopic entries ``a45, a46, a54, a56, a64, a65`` carry the sign
of ``J w' = M + w x J w``, opposite to eq. 3.6 (``- M_gyro``). ``jacobians`` uses the sign of
eq. 3.6 (the model the thesis simulated and verified, sec. 4.3) so that it agrees with finite
differences; ``gyro_sign_as_printed=True`` reproduces the printed entries. All six vanish at
zero rates, so Appendix B (x0 = 0) is unaffected. Every other entry is exactly Appendix A.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .dynamics import attitude_rhs
from .params import default_params

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from trt_sim.params import VehicleParams

#: Thesis TRT trim u2 (sec. 5.2), the linearisation point of Appendix B.
U2_THESIS = (4.8050, 4.8063, 2.3530, -0.0056, 0.0056, 0.0)
#: Thesis classical trim u1 (sec. 5.2).
U1_THESIS = (4.8063, 4.8054, 2.3527, 0.0, 0.0, -0.018)
#: Appendix B, rows 4 to 6 of B at x0 = 0, u0 = u2 (rows 1 to 3 are zero).
APPENDIX_B_ROWS = (
    (-10.9787, 10.9758, 0.0000, 0.9155, -1.5067, -0.5313),
    (-3.2695, -3.2719, 13.3600, -1.1229, -0.9472, -0.5656),
    (0.0944, -0.1552, 0.1248, 26.1234, -26.1238, 16.3206),
)


def appendix_b() -> np.ndarray:
    """Appendix B's numeric B (6, 6) (rows 1 to 3 zero)."""
    b = np.zeros((6, 6))
    b[3:6] = APPENDIX_B_ROWS
    return b


def a_matrix(x0: np.ndarray, params: VehicleParams | None = None,
             gyro_sign_as_printed: bool = False) -> np.ndarray:
    """Analytic A (6, 6) at ``x0`` (Appendix A entries a_ij; depends on x0 only)."""
    p = params if params is not None else default_params()
    _, th, ps, pp, q, r = (float(v) for v in x0)
    jxx, jyy, jzz = (float(p.inertia[i, i]) for i in range(3))
    st, ct, tt = math.sin(th), math.cos(th), math.tan(th)
    sp, cp = math.sin(ps), math.cos(ps)
    a = np.zeros((6, 6))
    # Rows 1..3: T^-1 (eq. 3.4) derivatives, Appendix A a_1j, a_2j, a_3j.
    a[0, 1] = (st * (pp * (2 * math.sin(ps / 2) ** 2 - 1) + q * sp)) / (st ** 2 - 1)  # a12
    a[0, 2] = -(q * cp + pp * sp) / ct                                              # a13
    a[0, 3] = cp / ct                                                               # a14
    a[0, 4] = -sp / ct                                                              # a15
    a[1, 2] = pp * cp - q * sp                                                      # a23
    a[1, 3] = sp                                                                    # a24
    a[1, 4] = cp                                                                    # a25
    a[2, 1] = -(pp * cp - q * sp) / ct ** 2                                         # a32
    a[2, 2] = (st * (q * cp + pp * sp)) / ct                                        # a33
    a[2, 3] = -cp * tt                                                              # a34
    a[2, 4] = sp * tt                                                               # a35
    a[2, 5] = 1.0                                                                   # a36
    # Rows 4..6: gyroscopic term (eq. 3.9) for a diagonal J; sign of eq. 3.6 unless as printed.
    s = -1.0 if gyro_sign_as_printed else 1.0
    a[3, 4] = s * (r * (jyy - jzz)) / jxx                                           # a45
    a[3, 5] = s * (q * (jyy - jzz)) / jxx                                           # a46
    a[4, 3] = -s * (r * (jxx - jzz)) / jyy                                          # a54
    a[4, 5] = -s * (pp * (jxx - jzz)) / jyy                                         # a56
    a[5, 3] = s * (q * (jxx - jyy)) / jzz                                           # a64
    a[5, 4] = s * (pp * (jxx - jyy)) / jzz                                          # a65
    return a


def b_matrix(u0: np.ndarray, params: VehicleParams | None = None) -> np.ndarray:
    """Analytic B (6, 6) at ``u0`` (Appendix A entries b_ij; independent of x0), 1/(kg m)."""
    p = params if params is not None else default_params()
    f1, f2, f3, a1, a2, a3 = (float(v) for v in u0)
    jxx, jyy, jzz = (float(p.inertia[i, i]) for i in range(3))
    (l1x, l1y, l1z), (l2x, l2y, l2z), (l3x, l3y, l3z) = p.arms.tolist()
    kt = p.k_t
    c1, s1, c2, s2 = math.cos(a1), math.sin(a1), math.cos(a2), math.sin(a2)
    c3, s3 = math.cos(a3), math.sin(a3)
    b = np.zeros((6, 6))
    b[3] = [(l1y * c1 + kt * s1) / jxx,                       # b41
            (l2y * c2 - kt * s2) / jxx,                       # b42
            (l3y * c3 + l3z * s3) / jxx,                      # b43
            (f1 * (kt * c1 - l1y * s1)) / jxx,                # b44
            -(f2 * (kt * c2 + l2y * s2)) / jxx,               # b45
            (f3 * (l3z * c3 - l3y * s3)) / jxx]               # b46
    b[4] = [-(l1x * c1 - l1z * s1) / jyy,                     # b51
            -(l2x * c2 - l2z * s2) / jyy,                     # b52
            -(l3x * c3 + kt * s3) / jyy,                      # b53
            (f1 * (l1z * c1 + l1x * s1)) / jyy,               # b54
            (f2 * (l2z * c2 + l2x * s2)) / jyy,               # b55
            -(f3 * (kt * c3 - l3x * s3)) / jyy]               # b56
    b[5] = [(kt * c1 - l1y * s1) / jzz,                       # b61
            -(kt * c2 + l2y * s2) / jzz,                      # b62
            (kt * c3 - l3x * s3) / jzz,                       # b63
            -(f1 * (l1y * c1 + kt * s1)) / jzz,               # b64
            -(f2 * (l2y * c2 - kt * s2)) / jzz,               # b65
            -(f3 * (l3x * c3 + kt * s3)) / jzz]               # b66
    return b


def jacobians(x0: np.ndarray = (0.0,) * 6, u0: np.ndarray = U2_THESIS,
              params: VehicleParams | None = None, gyro_sign_as_printed: bool = False) -> tuple:
    """Analytic ``(A, B)`` (6x6 each) of eq. 5.2 at ``(x0, u0)`` (Appendix A)."""
    return a_matrix(x0, params, gyro_sign_as_printed), b_matrix(u0, params)


def numerical_jacobians(x0: Sequence[float] = (0.0,) * 6, u0: Sequence[float] = U2_THESIS,
                        params: VehicleParams | None = None, eps: float = 1e-6,
                        rhs: Callable | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Central finite-difference ``(A, B)`` of ``attitude_rhs`` (or ``rhs(x, u, params)``)."""
    rhs = attitude_rhs if rhs is None else rhs
    x0 = np.asarray(x0, dtype=float)
    u0 = np.asarray(u0, dtype=float)
    a = np.zeros((6, 6))
    b = np.zeros((6, 6))
    for j in range(6):
        d = np.zeros(6)
        d[j] = eps
        a[:, j] = (rhs(x0 + d, u0, params) - rhs(x0 - d, u0, params)) / (2 * eps)
        b[:, j] = (rhs(x0, u0 + d, params) - rhs(x0, u0 - d, params)) / (2 * eps)
    return a, b


def fit_kt(params: VehicleParams | None = None, u0: Sequence[float] = U2_THESIS,
           b_ref: np.ndarray | None = None, tol: float = 1e-6) -> tuple[float, float, list]:
    """Least-squares K_t (m) from Appendix B: B(K_t) = B0 + K_t B1 is affine in K_t.

    Uses the entries with ``|B1| > tol``; returns ``(k_t, rms_error, entries)`` with ``entries``
    the list of (row, col) 1-based indices used.
    """
    p = params if params is not None else default_params()
    b_ref = appendix_b() if b_ref is None else np.asarray(b_ref, float)
    b0 = b_matrix(u0, p.replace(k_t=0.0))
    b1 = b_matrix(u0, p.replace(k_t=1.0)) - b0
    mask = np.abs(b1) > tol
    kt = float(np.sum(b1[mask] * (b_ref[mask] - b0[mask])) / np.sum(b1[mask] ** 2))
    rms = float(np.sqrt(np.mean((b0[mask] + kt * b1[mask] - b_ref[mask]) ** 2)))
    entries = [(int(i) + 1, int(j) + 1) for i, j in zip(*np.nonzero(mask))]
    return kt, rms, entries
