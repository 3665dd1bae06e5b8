"""Attitude estimator: gyro-bias calibration and quaternion filters (thesis sec. 2.2, App. C).

Conventions (docs/CONVENTIONS.md): quaternion ``q = [w, x, y, z]``, body to world, Hamilton
product, ``q_dot = 0.5 q (x) [0, p, q, r]``; world z up. Euler angles are the thesis convention
``C_b^n = Rx(phi) Ry(theta) Rz(psi)`` (eq. 3.2). The accelerometer measures specific force in the
body frame, so at rest it reads ``C_n^b [0, 0, +g]`` (it points up).

Sample validity. A sample (gyro ``w`` [rad/s], accelerometer ``a`` [m/s^2]) is *dropped* and
counted if any component is NaN or Inf, if any ``|w_i| > gyro_range`` or any
``|a_i| > acc_range``. A dropped sample changes nothing else (not the bias, not ``q``).

Gyro calibration (firmware ``Rx._GyroCalibrateSamples = 100``). The first ``N`` valid samples are
averaged: ``b = mean(w)``; ``a_mean = mean(a)``. At the end of calibration ``q`` is set from the
mean accelerometer, yaw 0: ``phi0 = atan2(a_y, sqrt(a_x^2 + a_z^2))``,
``theta0 = atan2(-a_x, a_z)`` (exact for ``C = Rx Ry`` at rest, where
``a = g [-cos(phi) sin(theta), sin(phi), cos(phi) cos(theta)]``), and
``q = quat_from_euler(phi0, theta0, 0)``. The first ``N - 1`` samples produce no estimate; the
N-th returns this initial estimate (no filter step); filtering starts with sample ``N + 1``.

Complementary filter (the firmware's ``QuatCalc`` with ``Rx.QuatAccGain = k = 0.005``). Per valid
sample, with a fixed step ``dt`` (default ``1 / 300`` s, the firmware's ``1/LoopFreq``)::

    w_c = w - b                                             # bias-corrected rate [rad/s]
    v_p = [2(x z - w y), 2(y z + w x), 1 - 2(x^2 + y^2)]    # predicted 'up' in body (C^T e_z)
    n   = |a|
    if 0.5 g <= n <= 1.5 g:  e = (a / n) x v_p   else:  e = 0          # cross product
    theta = w_c dt + k e                                    # rotation vector [rad]
    q = q + 0.5 q (x) [0, theta]                            # first-order quaternion step
    q = q / |q|

i.e. each sample rotates the estimate by the gyro increment plus ``k`` times the sine of the tilt
error toward the measured gravity direction (0.5 % per sample: time constant
``dt / k = 0.67 s`` at 300 Hz). Yaw is gyro-only (no magnetometer). All in float64; the filter
state is one array (``AttitudeEstimator.state``) that a numba kernel steps in place
(:func:`filter_kernel`, bit-identical to the array equations; test_fast_paths.py).

Mahony filter (stronger; Mahony et al. 2008, explicit complementary filter with bias): as
above but ``e`` feeds a PI law on the rate: ``b_i = b_i - ki e dt`` (bias integral) and
``theta = (w_c - b_i + kp e) dt``.

Madgwick filter (IMU gradient descent, Madgwick 2010): gradient of
``f(q) = v_p(q) - a/|a|`` with step ``beta``; ``q_dot = 0.5 q (x) [0, w_c] - beta grad/|grad|``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from trt_common.constants import G0
from trt_common.jit import njit
from trt_sim.rotations import euler_from_quat, quat_from_euler  # re-exported
from trt_sim.rotations import quat_mul as _qmul

if TYPE_CHECKING:
    from typing import Any

FILTERS = ('complementary', 'mahony', 'madgwick')
G = G0       # [m/s^2] the accelerometer-plausibility window's gravity (the firmware's TRT_G)


def up_in_body(q: np.ndarray) -> np.ndarray:
    """Predicted world 'up' direction in the body frame, ``C_b^n^T e_z`` of the quaternion."""
    w, x, y, z = q
    return np.array([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])


# Layout of AttitudeEstimator.state.
S_Q, S_BIAS, S_BI, S_RATES = slice(0, 4), slice(4, 7), slice(7, 10), slice(10, 13)
N_STATE = 13


@njit(cache=True)
def filter_kernel(s: np.ndarray, gx: float, gy: float, gz: float, ax: float, ay: float, az: float,
                  dt: float, mahony: bool, k: float, kp: float, ki: float, g: float) -> None:
    """One complementary (``mahony`` False) or Mahony step on ``state`` ``s`` (in place).

    The module docstring's equations with the operations in the order of
    ``AttitudeEstimator._filter_step_arrays`` (elementwise IEEE arithmetic, the two norms
    through ``numpy.dot`` as ``numpy.linalg.norm`` computes them), so the two agree bit for bit.
    """
    wx, wy, wz = gx - s[4], gy - s[5], gz - s[6]
    qw, qx, qy, qz = s[0], s[1], s[2], s[3]
    vx = 2 * (qx * qz - qw * qy)
    vy = 2 * (qy * qz + qw * qx)
    vz = 1 - 2 * (qx * qx + qy * qy)
    a = np.empty(3)
    a[0], a[1], a[2] = ax, ay, az
    n = math.sqrt(np.dot(a, a))
    if 0.5 * g <= n <= 1.5 * g:
        ax, ay, az = ax / n, ay / n, az / n
        ex = ay * vz - az * vy
        ey = az * vx - ax * vz
        ez = ax * vy - ay * vx
    else:
        ex = ey = ez = 0.0
    if not mahony:
        tx, ty, tz = wx * dt + k * ex, wy * dt + k * ey, wz * dt + k * ez
        s[10], s[11], s[12] = wx, wy, wz
    else:
        ix, iy, iz = s[7] - ki * ex * dt, s[8] - ki * ey * dt, s[9] - ki * ez * dt
        s[7], s[8], s[9] = ix, iy, iz
        rx, ry, rz = wx - ix, wy - iy, wz - iz
        tx, ty, tz = (rx + kp * ex) * dt, (ry + kp * ey) * dt, (rz + kp * ez) * dt
        s[10], s[11], s[12] = rx, ry, rz
    # q = q + 0.5 q (x) [0, theta]; q = q / |q|
    dw = qw * 0.0 - qx * tx - qy * ty - qz * tz
    dx = qw * tx + qx * 0.0 + qy * tz - qz * ty
    dy = qw * ty - qx * tz + qy * 0.0 + qz * tx
    dz = qw * tz + qx * ty - qy * tx + qz * 0.0
    q = np.empty(4)
    q[0], q[1], q[2], q[3] = qw + 0.5 * dw, qx + 0.5 * dx, qy + 0.5 * dy, qz + 0.5 * dz
    nq = math.sqrt(np.dot(q, q))
    for i in range(4):
        s[i] = q[i] / nq


@njit(cache=True)
def in_range_kernel(sample: np.ndarray, gyro_range: float, acc_range: float) -> bool:
    """True if gyro ``sample[:3]`` and accel ``sample[3:6]`` are within range (NaN, Inf fail)."""
    for i in range(3):
        if not (abs(sample[i]) <= gyro_range and abs(sample[3 + i]) <= acc_range):
            return False
    return True


@njit(cache=True)
def step_kernel(s: np.ndarray, sample: np.ndarray, dt: float, mahony: bool, k: float, kp: float,
                ki: float, g: float, gyro_range: float, acc_range: float) -> bool:
    """Range test (NaN and Inf fail it) then :func:`filter_kernel`; False: sample dropped."""
    if not in_range_kernel(sample, gyro_range, acc_range):
        return False
    filter_kernel(s, sample[0], sample[1], sample[2], sample[3], sample[4], sample[5], dt,
                  mahony, k, kp, ki, g)
    return True


@dataclass(frozen=True)
class EstimatorOutput:
    """One estimate: quaternion [w x y z], Euler [rad] (eq. 3.2), bias-corrected rates [rad/s]."""

    q: np.ndarray
    euler: np.ndarray
    rates: np.ndarray
    calibrated: bool
    dropped_samples: int


class AttitudeEstimator:
    """Gyro-bias calibration plus one of :data:`FILTERS` (equations in the module docstring).

    Args:
        filter: ``'complementary'`` (firmware QuatCalc), ``'mahony'`` or ``'madgwick'``.
        acc_gain: complementary accelerometer gain per sample [-] (firmware 0.005).
        calibrate_samples: samples averaged for the gyro bias (firmware 100).
        dt: fixed step [s]; default 1/300.
        mahony_kp [1/s], mahony_ki [1/s^2], madgwick_beta [rad/s]: gains of the other filters.
        gyro_range [rad/s], acc_range [m/s^2]: samples beyond are dropped.
        g: gravity [m/s^2] for the accelerometer-plausibility window.
    """

    def __init__(self, filter: str = 'complementary', acc_gain: float = 0.005,
                 calibrate_samples: int = 100, dt: float = 1.0 / 300.0, mahony_kp: float = 1.0,
                 mahony_ki: float = 0.05, madgwick_beta: float = 0.05, gyro_range: float = 34.91,
                 acc_range: float = 78.46, g: float = G) -> None:
        if filter not in FILTERS:
            raise ValueError(f'unknown filter {filter!r}: choose from {FILTERS}')
        for name, val in (('acc_gain', acc_gain), ('dt', dt), ('gyro_range', gyro_range),
                          ('acc_range', acc_range), ('g', g)):
            if not (math.isfinite(val) and val > 0):
                raise ValueError(f'{name} must be finite and > 0, got {val!r}')
        if acc_gain >= 1:
            raise ValueError('acc_gain must be < 1 (a fraction per sample)')
        if int(calibrate_samples) < 1:
            raise ValueError('calibrate_samples must be >= 1')
        self.filter = filter
        self.acc_gain = float(acc_gain)
        self.calibrate_samples = int(calibrate_samples)
        self.dt = float(dt)
        self.kp = float(mahony_kp)
        self.ki = float(mahony_ki)
        self.beta = float(madgwick_beta)
        self.gyro_range = float(gyro_range)
        self.acc_range = float(acc_range)
        self.g = float(g)
        self.reset()
        # Load (or compile) the numba kernels now, on a scratch state, not at the first sample
        # after calibration (tens of milliseconds: a real-time period, or a lockstep timeout).
        step_kernel(self.state.copy(), np.zeros(6), self.dt, self.filter == 'mahony',
                    self.acc_gain, self.kp, self.ki, self.g, self.gyro_range, self.acc_range)
        self.sample_valid(np.zeros(6))

    def reset(self) -> None:
        """Forget calibration and attitude (back to the start-up state)."""
        self.state = np.zeros(N_STATE)
        self.state[0] = 1.0              # q = [1, 0, 0, 0]: level, yaw 0
        self.calibrated = False
        self.dropped_samples = 0
        self.samples = 0
        self._sum_w = np.zeros(3)
        self._sum_a = np.zeros(3)
        self._n_cal = 0

    # The filter's state lives in one array, ``state`` (the numba kernels update it in place);
    # these are views of it, and assigning one writes into it.
    q = property(lambda self: self.state[S_Q], lambda self, v: self.state.__setitem__(S_Q, v),
                 doc='Attitude quaternion ``[w, x, y, z]``, body to world (a view of state).')
    bias = property(lambda self: self.state[S_BIAS],
                    lambda self, v: self.state.__setitem__(S_BIAS, v),
                    doc='Calibrated gyro bias [rad/s] (3,) (a view of state).')
    bias_integral = property(lambda self: self.state[S_BI],
                             lambda self, v: self.state.__setitem__(S_BI, v),
                             doc='Mahony bias integral [rad/s] (3,) (a view of state).')
    rates = property(lambda self: self.state[S_RATES],
                     lambda self, v: self.state.__setitem__(S_RATES, v),
                     doc='Bias-corrected body rates [rad/s] (3,) of the last step (a view).')

    @property
    def euler(self) -> np.ndarray:
        """Current Euler angles ``[phi, theta, psi]`` [rad] (eq. 3.2)."""
        return euler_from_quat(self.q)

    def valid(self, gyro: np.ndarray, accel: np.ndarray) -> bool:
        """True if the sample is finite and within the sensor ranges."""
        if gyro.shape != (3,) or accel.shape != (3,):
            return False
        # The ranges are finite, so NaN and Inf fail the range test too.
        rg, ra = self.gyro_range, self.acc_range
        return (all(abs(v) <= rg for v in gyro.tolist())
                and all(abs(v) <= ra for v in accel.tolist()))

    def sample_valid(self, sample: np.ndarray) -> bool:
        """:meth:`valid` of a node's ``sample`` (gyro [rad/s] then accel [m/s^2], (6,) float64)."""
        return bool(in_range_kernel(sample, self.gyro_range, self.acc_range))

    def update(self, gyro: np.ndarray, accel: np.ndarray,
               dt: float | None = None) -> EstimatorOutput | None:
        """Process one IMU sample; returns :class:`EstimatorOutput` or None.

        Args:
            gyro: body rates [rad/s] (3,). accel: specific force [m/s^2] (3,).
            dt: step [s] (default the fixed ``self.dt``).

        Returns None for a dropped sample or while calibrating.
        """
        gyro = np.asarray(gyro, dtype=float).reshape(-1)
        accel = np.asarray(accel, dtype=float).reshape(-1)
        if not self.valid(gyro, accel):
            self.dropped_samples += 1
            return None
        dt = self.dt if dt is None else float(dt)
        if not (math.isfinite(dt) and dt > 0):
            self.dropped_samples += 1
            return None
        self.samples += 1
        if not self.calibrated:
            self._sum_w += gyro
            self._sum_a += accel
            self._n_cal += 1
            if self._n_cal >= self.calibrate_samples:
                self.bias = self._sum_w / self._n_cal
                am = self._sum_a / self._n_cal
                phi0 = math.atan2(am[1], math.hypot(am[0], am[2]))
                theta0 = math.atan2(-am[0], am[2])
                self.q = quat_from_euler(phi0, theta0, 0.0)
                self.rates = gyro - self.bias
                self.calibrated = True
                return self.output()
            return None
        if self.filter != 'madgwick':
            self._filter_step(gyro.tolist(), accel.tolist(), dt)
            return self.output()
        w_c = gyro - self.bias
        self._madgwick(w_c, accel, dt)
        self.rates = w_c
        return self.output()

    def _filter_step(self, gyro: np.ndarray, accel: np.ndarray, dt: float) -> None:
        """Complementary / Mahony step (module docstring) by :func:`filter_kernel` on ``state``.

        Bit for bit the array formulation :meth:`_filter_step_arrays` (test_estimator.py).
        """
        gx, gy, gz = gyro
        ax, ay, az = accel
        filter_kernel(self.state, gx, gy, gz, ax, ay, az, dt, self.filter == 'mahony',
                      self.acc_gain, self.kp, self.ki, self.g)

    def step(self, sample: np.ndarray, dt: float) -> bool:
        """:meth:`update` for a node: ``sample`` = gyro [rad/s] then accel [m/s^2] (6,) float64.

        Returns True when there is a new estimate (read it from ``state``; :meth:`output`
        builds one), False for a dropped sample or while calibrating. Once calibrated, the
        complementary and Mahony filters run in one numba call (:func:`step_kernel`: the range
        test and :func:`filter_kernel`), with no Python objects made; anything else goes
        through :meth:`update`, so both give the same state and counts.
        """
        if self.calibrated and self.filter != 'madgwick' and math.isfinite(dt) and dt > 0:
            if step_kernel(self.state, sample, dt, self.filter == 'mahony', self.acc_gain,
                           self.kp, self.ki, self.g, self.gyro_range, self.acc_range):
                self.samples += 1
                return True
            self.dropped_samples += 1
            return False
        return self.update(sample[:3], sample[3:], dt) is not None

    def _filter_step_arrays(self, gyro: np.ndarray, accel: np.ndarray, dt: float) -> None:
        """Reference array formulation of :meth:`_filter_step` (kept for the equivalence test)."""
        w_c = gyro - self.bias
        v_p = up_in_body(self.q)
        n = float(np.linalg.norm(accel))
        if 0.5 * self.g <= n <= 1.5 * self.g:
            e = np.cross(accel / n, v_p)
        else:
            e = np.zeros(3)
        if self.filter == 'complementary':
            theta = w_c * dt + self.acc_gain * e
            self.rates = w_c
        else:
            self.bias_integral = self.bias_integral - self.ki * e * dt
            rate = w_c - self.bias_integral
            theta = (rate + self.kp * e) * dt
            self.rates = rate
        q = self.q + 0.5 * _qmul(self.q, np.array([0.0, *theta]))
        self.q = q / np.linalg.norm(q)

    def _madgwick(self, w: np.ndarray, a: np.ndarray, dt: float) -> None:
        """Madgwick IMU step (gradient descent on the gravity direction)."""
        q0, q1, q2, q3 = self.q
        qdot = 0.5 * _qmul(self.q, np.array([0.0, *w]))
        n = float(np.linalg.norm(a))
        if 0.5 * self.g <= n <= 1.5 * self.g:
            ax, ay, az = a / n
            f = np.array([2 * (q1 * q3 - q0 * q2) - ax,
                          2 * (q0 * q1 + q2 * q3) - ay,
                          2 * (0.5 - q1 * q1 - q2 * q2) - az])
            J = np.array([[-2 * q2, 2 * q3, -2 * q0, 2 * q1],
                          [2 * q1, 2 * q0, 2 * q3, 2 * q2],
                          [0.0, -4 * q1, -4 * q2, 0.0]])
            grad = J.T @ f
            gn = float(np.linalg.norm(grad))
            if gn > 0:
                qdot = qdot - self.beta * grad / gn
        q = self.q + qdot * dt
        self.q = q / np.linalg.norm(q)

    def output(self) -> EstimatorOutput:
        """Current estimate as :class:`EstimatorOutput`."""
        return EstimatorOutput(q=self.q.copy(), euler=self.euler, rates=self.rates.copy(),
                               calibrated=self.calibrated,
                               dropped_samples=self.dropped_samples)


def estimator_from_config(cfg: dict | None = None, **overrides: Any) -> AttitudeEstimator:
    """Build an :class:`AttitudeEstimator` from the ``estimator`` block of controller.yaml."""
    from trt_control.config import load_controller_config

    full = load_controller_config(cfg)
    c = full['estimator']
    kwargs = dict(filter=c['filter'], acc_gain=c['acc_gain'],
                  calibrate_samples=c['gyro_calibrate_samples'],
                  dt=1.0 / float(full['controller']['loop_hz']),
                  mahony_kp=c['mahony_kp'], mahony_ki=c['mahony_ki'],
                  gyro_range=c['gyro_range_rad_s'], acc_range=c['acc_range_m_s2'])
    kwargs.update(overrides)
    return AttitudeEstimator(**kwargs)
