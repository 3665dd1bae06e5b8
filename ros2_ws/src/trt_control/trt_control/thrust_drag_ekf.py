"""Thrust-aware, drag-aided error-state EKF: attitude, velocity and position on the TRT's sensors.

Why: the accelerometer measures the specific force ``(thrust + drag) / m`` in the body, never
gravity. A filter that takes it for gravity (``trt_control.estimator``) reads every rotor tilt
and every acceleration as a body tilt. Here the specific force is *predicted* from a model of
the vehicle, from the commands actually sent (``/trt/actuator_command``), so a tilted rotor
is a known force, and the rotor drag of the air velocity makes tilt and velocity observable
without GPS (the multirotor drag fusion of PX4 EKF2 and ArduPilot EKF3, with a thrust vector
per rotor that the servos tilt, thesis eq. 3.5). Design notes and results: docs/ESTIMATOR.md.

Conventions (docs/CONVENTIONS.md): world z up, gravity ``[0, 0, -g]``; quaternion
``q = [w, x, y, z]`` body to world, ``C = C_b^n`` its DCM; body x forward, y left, z up.

State. Nominal ``x`` (``NX`` = 19): ``q`` (4), world velocity ``v`` [m/s] (3), world position
``p`` [m] (3), gyro bias ``b_g`` [rad/s] (3), accelerometer bias ``b_a`` [m/s^2] (3), drag
scale ``mu`` [-] (the estimated drag over ``rotor_drag_coeff``), horizontal wind ``w`` [m/s]
(2, world). Error state ``dx`` (``NE`` = 18) with covariance ``P``: attitude error ``dth``
[rad] in the body (multiplicative, ``q = q_hat (x) Exp(dth)``), then ``dv``, ``dp``, ``db_g``,
``db_a``, ``dmu``, ``dw`` (additive). Without ``wind_states`` the last two are left out of
every product (the filter runs on 16). The horizontal position is dead reckoning (nothing
measures it; its variance grows).

IMU mechanisation, per accepted sample (gyro ``w_m``, accelerometer ``a_m``, step ``dt`` since
the last accepted one)::

    w = w_m - b_g,   a = a_m - b_a,   f = C a + [0, 0, -g]
    p <- p + v dt + f dt^2 / 2,   v <- v + f dt,   q <- q (x) Exp(w dt)
    P <- F P F^T + Q dt,  F = I + A dt with the error dynamics
         dth' = -[w]x dth - db_g,   dv' = -C [a]x dth - C db_a,   dp' = dv
    Q = diag(N_g^2, N_a^2, 0, W_g^2, W_a^2, W_mu^2, W_w^2)  (densities and random walks)

Specific force, the TRT's model (every accepted IMU sample, body x and y). The estimator's
own actuator model turns the commands into delivered thrust ``F_i`` and tilt ``a_i`` (thrust
clipped to ``[0, thrust_max]`` with a first-order lag ``motor_time_constant``; tilt clipped
to ``+-tilt_limit`` and rate-limited to ``servo_rate``). With ``e_i`` the thrust axis of rotor
``i`` (``Ry(a) e_z`` for the front pair, ``Rx(a) e_z`` for the rear motor, eq. 3.5),
``k = thrust_scale / mass`` and the air velocity in the body ``v_b = C^T (v - [w, 0])``::

    h = k sum_i F_i e_i  +  mu D v_b  +  b_a,      D = -c k sum_i F_i (I - e_i e_i^T)

(the second term is ``trt_sim.dynamics.rotor_drag`` summed over the rotors, without the hub
velocity ``omega x L_i``: thrust-weighted, the hubs sit at the centre of gravity of a trimmed
vehicle, so that term nearly cancels). Jacobians: ``dh/ddth = mu D [v_b]x``,
``dh/ddv = mu D C^T = -dh/ddw`` (x, y columns), ``dh/ddb_a = I``, ``dh/ddmu = D v_b``. The
drag scale is updated only while the predicted drag exceeds ``drag_scale_min_drag_m_s2``:
at hover it is not observable and a free scale would drift toward the degenerate ``mu = 0``.
The body z row is not fused: a thrust-scale error would read as a vertical accelerometer
bias and fight the barometer. Noise per sample ``R = N_a^2 f_s + sigma_model^2`` (``f_s``
the IMU rate). On the ground (model thrust below ``ground_thrust_fraction`` of the weight)
the accelerometer reads gravity, so ``h = C^T [0, 0, g] + b_a`` (``dh/ddth = [C^T g e_z]x``)
and a zero velocity is fused.

Barometer: ``z = p_z``, noise ``baro_noise_m``. Magnetometer (``mag_heading``): the heading of
the field rotated into the world against the reference heading measured at rest
(:func:`mag_kernel`: yaw-only row, the tilt part counted as noise).

What the model cannot tell apart (docs/ESTIMATOR.md): at any constant velocity the drag
equation and the mechanisation are both satisfied by the family ``(dth, dv, db_a) = (c, 1,
c g) eps`` per horizontal axis, so the horizontal accelerometer bias, tilt and velocity are
pinned only by the at-rest calibration (and the bias random walk moves them together).

Updates are sequential scalar ones (one linearisation point per measurement vector); an
innovation beyond ``innovation_gate`` standard deviations is rejected and counted. After an
update the error is injected into the nominal state and zeroed.

Calibration at rest (MultiWii's ACC calibration): the first ``calibrate_samples`` accepted
IMU samples give ``b_g = mean(w_m)`` and ``b_a = mean(a_m) - C0^T [0, 0, g]`` with ``C0`` the
initial attitude parameter; the barometer and magnetometer samples of that time give the
initial height and the reference heading. The initial covariance couples tilt and
accelerometer bias (``db_a = -[C0^T g e_z]x dth``: a wrong initial attitude is a wrong bias).

Bad input. A NaN, Inf or out-of-range sample (gyro, accelerometer, command, barometer,
magnetometer) is rejected and counted and changes nothing: not the state, not the filter's
clock (the next accepted IMU sample's ``dt`` spans the gap, at most ``max_dt_s``). A sample not
newer than the last accepted one is rejected too. A covariance that stops being finite or
positive definite (its diagonal every sample, a Cholesky factorisation every
``CHOLESKY_EVERY`` samples) resets the filter to its rest state (the calibration's result;
attitude and velocity widened to ``reset_attitude_std_deg`` and ``reset_velocity_std_m_s``,
the biases kept), counted in ``resets``; the estimate is
*invalid* until the filter is calibrated, finite and its tilt standard deviation is below
``valid_tilt_std_deg``, so a reset in flight shows as invalid (the controller's failsafe)
until the model has pulled the tilt back in.

Everything per sample runs in numba kernels on two preallocated arrays (``st``: state,
actuator model, command, counters; ``W``: ``P`` and scratch), one call per sample
(:func:`imu_kernel`, :func:`baro_kernel`, :func:`mag_kernel`); the class keeps the
calibration and the validity in Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from trt_common.constants import G0, HEIGHT_RANGE_M
from trt_common.jit import njit
from trt_sim.rotations import euler_from_quat, quat_from_euler

if TYPE_CHECKING:
    from typing import Any

# Nominal state layout (st[0:NX]).
X_Q, X_V, X_P, X_BG, X_BA, X_MU, X_W, NX = 0, 4, 7, 10, 13, 16, 17, 19
# Error state layout.
E_TH, E_V, E_P, E_BG, E_BA, E_MU, E_W, NE = 0, 3, 6, 9, 12, 15, 16, 18
# The rest of st: actuator model (6), command (6), counters, flags.
S_ACT, S_CMD, S_CNT = NX, NX + 6, NX + 12
C_SF_REJECTED, C_ZUPT_REJECTED, C_BARO_REJECTED, C_MAG_REJECTED, C_GAPS = range(5)
N_COUNTS = 5
# flags and outputs: a command taken, samples since calibration, the bias-corrected rates
# [rad/s] (3), estimate valid, calibrated, IMU samples rejected, covariance resets
S_HAVE_CMD = S_CNT + N_COUNTS
S_STEPS, S_RATES, S_VALID = S_HAVE_CMD + 1, S_HAVE_CMD + 2, S_HAVE_CMD + 5
S_CALIBRATED, S_REJ_IMU, S_RESETS = S_VALID + 1, S_VALID + 2, S_VALID + 3
N_ST = S_RESETS + 1
# Rows of W: P, two NE x NE scratch matrices, then the vectors dx, h, P h.
W_P, W_F, W_T, W_DX, W_H, W_PH = 0, NE, 2 * NE, 3 * NE, 3 * NE + 1, 3 * NE + 2
N_W = 3 * NE + 3
#: IMU samples between two Cholesky factorisations of P (the diagonal is checked at each).
CHOLESKY_EVERY = 30

# Packed parameter array (EkfConfig.pack).
(K_G, K_KF, K_CD, K_TAU, K_SRATE, K_TILT, K_FMAX, K_QG, K_QA, K_QBG, K_QBA, K_RSF, K_GATE2,
 K_GROUND, K_RZUPT, K_RBARO, K_RMAG, K_GRANGE, K_ARANGE, K_MAXDT, K_QMU, K_MUEXC, K_QW,
 K_N, K_VALID2) = range(25)
N_K = 25
#: Bounds of the estimated drag scale (relative to ``rotor_drag_coeff``).
MU_MIN, MU_MAX = 0.25, 4.0

# Kernel return codes.
OK, BAD_SAMPLE, BAD_COVARIANCE = 0, 1, 2

STATUS_CALIBRATING, STATUS_OK, STATUS_RESET = 'calibrating', 'ok', 'reset'


# ---------------------------------------------------------------------- configuration
#: EkfConfig fields: (unit, low, high, meaning). Ranges are inclusive.
FIELDS = {
    'mass_kg': ('kg', 0.1, 100.0, 'vehicle mass the estimator assumes'),
    'thrust_scale': ('-', 0.5, 2.0, 'delivered over commanded thrust the estimator assumes'),
    'rotor_drag_coeff': ('s/m', 0.0, 1.0, 'rotor drag per N of thrust per m/s in-plane'),
    'motor_time_constant_s': ('s', 0.0, 1.0, 'first-order thrust lag; 0 = none'),
    'servo_rate_deg_s': ('deg/s', 1.0, 1e5, 'servo slew-rate limit'),
    'tilt_limit_deg': ('deg', 1.0, 89.0, 'servo tilt limit'),
    'thrust_max_n': ('N', 0.1, 100.0, 'thrust limit per motor'),
    'gyro_noise_density': ('rad/s/sqrt(Hz)', 1e-6, 1e-1, 'gyro white noise'),
    'accel_noise_density': ('m/s^2/sqrt(Hz)', 1e-5, 1.0, 'accelerometer white noise'),
    'gyro_bias_walk': ('rad/s/sqrt(s)', 1e-8, 1e-1, 'gyro bias random walk'),
    'accel_bias_walk': ('m/s^2/sqrt(s)', 1e-7, 1.0, 'accelerometer bias random walk'),
    'model_noise_m_s2': ('m/s^2', 0.0, 10.0, 'specific-force model error, 1-sigma per sample'),
    'drag_scale_std': ('-', 0.0, 2.0, '1-sigma of the drag coefficient, relative, at rest'),
    'drag_scale_walk': ('1/sqrt(s)', 0.0, 1.0, 'random walk of the relative drag scale'),
    'drag_scale_min_drag_m_s2': ('m/s^2', 0.0, 100.0, 'drag below which the scale is kept'),
    'wind_states': ('-', None, None, 'estimate the horizontal wind (drag of the air velocity)'),
    'wind_std_m_s': ('m/s', 0.0, 50.0, 'wind 1-sigma at rest, per horizontal axis'),
    'wind_walk_m_s': ('m/s/sqrt(s)', 0.0, 10.0, 'wind random walk per horizontal axis'),
    'baro_noise_m': ('m', 0.001, 100.0, 'barometer altitude noise, 1-sigma'),
    'mag_noise_t': ('T', 1e-9, 1e-4, 'magnetometer noise per axis, 1-sigma'),
    'zero_velocity_noise_m_s': ('m/s', 1e-4, 10.0, 'zero-velocity update on the ground'),
    'ground_thrust_fraction': ('-', 0.0, 1.0, 'model thrust / weight below which on ground'),
    'innovation_gate': ('-', 1.0, 100.0, 'innovations beyond this many sigma are rejected'),
    'calibrate_samples': ('-', 1, 100000, 'at-rest IMU samples of the calibration'),
    'initial_attitude_deg': ('deg', -180.0, 180.0, 'roll pitch yaw at rest (eq. 3.2)'),
    'initial_attitude_std_deg': ('deg', 0.01, 90.0, 'roll and pitch 1-sigma at rest'),
    'initial_yaw_std_deg': ('deg', 0.01, 180.0, 'yaw 1-sigma at rest'),
    'initial_velocity_std_m_s': ('m/s', 1e-4, 100.0, 'velocity 1-sigma at rest'),
    'reset_attitude_std_deg': ('deg', 0.01, 90.0, 'attitude 1-sigma after a reset'),
    'reset_velocity_std_m_s': ('m/s', 1e-4, 100.0, 'velocity 1-sigma after a reset'),
    'valid_tilt_std_deg': ('deg', 0.01, 90.0, 'roll/pitch 1-sigma above which invalid'),
    'mag_heading': ('-', None, None, 'fuse the magnetometer heading'),
    'gyro_range_rad_s': ('rad/s', 0.1, 1000.0, 'gyro samples beyond are rejected'),
    'acc_range_m_s2': ('m/s^2', 1.0, 10000.0, 'accelerometer samples beyond are rejected'),
    'max_dt_s': ('s', 1e-4, 10.0, 'longest IMU step propagated in one go'),
    'imu_rate_hz': ('Hz', 1.0, 10000.0, 'IMU sample rate (the per-sample noise)'),
}


@dataclass(frozen=True)
class EkfConfig:
    """The estimator's own parameters (controller.yaml ``ekf``); see :data:`FIELDS`.

    Defaults: the TRT as built (thesis Table 4.1, sec. 2.1), datasheet noise of the
    MPU6050 (0.005 deg/s/sqrt(Hz), 400 ug/sqrt(Hz)), MS5611 (0.012 mbar at OSR 4096, about
    0.1 m) and HMC5883L (2 mG). Validated on construction: ValueError naming the field.
    """

    mass_kg: float = 1.22
    thrust_scale: float = 1.0
    rotor_drag_coeff: float = 0.03
    motor_time_constant_s: float = 0.05
    servo_rate_deg_s: float = 857.142857
    tilt_limit_deg: float = 50.0
    thrust_max_n: float = 6.3765
    gyro_noise_density: float = 8.7266e-5
    accel_noise_density: float = 3.924e-3
    gyro_bias_walk: float = 1.0e-4
    accel_bias_walk: float = 1.0e-3
    model_noise_m_s2: float = 0.02
    drag_scale_std: float = 0.3
    drag_scale_walk: float = 1.0e-3
    drag_scale_min_drag_m_s2: float = 0.05
    wind_states: bool = False
    wind_std_m_s: float = 2.0
    wind_walk_m_s: float = 0.1
    baro_noise_m: float = 0.12
    mag_noise_t: float = 2.0e-7
    zero_velocity_noise_m_s: float = 0.02
    ground_thrust_fraction: float = 0.3
    innovation_gate: float = 5.0
    calibrate_samples: int = 150
    initial_attitude_deg: tuple = (0.0, 0.0, 0.0)
    initial_attitude_std_deg: float = 0.2
    initial_yaw_std_deg: float = 0.1
    initial_velocity_std_m_s: float = 0.05
    reset_attitude_std_deg: float = 10.0
    reset_velocity_std_m_s: float = 1.0
    valid_tilt_std_deg: float = 3.0
    mag_heading: bool = True
    gyro_range_rad_s: float = 34.91
    acc_range_m_s2: float = 78.46
    max_dt_s: float = 0.1
    imu_rate_hz: float = 300.0

    def __post_init__(self) -> None:
        """Validate every field against :data:`FIELDS` (ValueError naming the field)."""
        for f in fields(self):
            unit, lo, hi, _what = FIELDS[f.name]
            value = getattr(self, f.name)
            name = f'ekf.{f.name}'
            if f.name in ('mag_heading', 'wind_states'):
                if not isinstance(value, bool):
                    raise ValueError(f'{name}: expected true or false, got {value!r}')
                continue
            values = value if f.name == 'initial_attitude_deg' else (value,)
            if f.name == 'initial_attitude_deg':
                if not isinstance(value, (list, tuple)) or len(value) != 3:
                    raise ValueError(f'{name}: expected 3 numbers [deg], got {value!r}')
                object.__setattr__(self, f.name, tuple(float(v) for v in value))
            if f.name == 'calibrate_samples' and (isinstance(value, bool)
                                                  or int(value) != value):
                raise ValueError(f'{name}: expected an integer, got {value!r}')
            for v in values:
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise ValueError(f'{name}: expected a number [{unit}], got {v!r}')
                if not (math.isfinite(v) and lo <= v <= hi):
                    raise ValueError(f'{name}: {v!r} [{unit}] is outside [{lo:g}, {hi:g}]')
        if self.initial_attitude_std_deg > self.valid_tilt_std_deg:
            raise ValueError('ekf.initial_attitude_std_deg: above ekf.valid_tilt_std_deg '
                             '(the estimate would never be valid)')

    def pack(self) -> np.ndarray:
        """The float64 parameter array the kernels read (layout ``K_*``)."""
        k = np.zeros(N_K)
        k[K_G] = G0
        k[K_KF] = self.thrust_scale / self.mass_kg
        k[K_CD] = self.rotor_drag_coeff
        k[K_TAU] = self.motor_time_constant_s
        k[K_SRATE] = math.radians(self.servo_rate_deg_s)
        k[K_TILT] = math.radians(self.tilt_limit_deg)
        k[K_FMAX] = self.thrust_max_n
        k[K_QG] = self.gyro_noise_density ** 2
        k[K_QA] = self.accel_noise_density ** 2
        k[K_QBG] = self.gyro_bias_walk ** 2
        k[K_QBA] = self.accel_bias_walk ** 2
        k[K_RSF] = self.accel_noise_density ** 2 * self.imu_rate_hz + self.model_noise_m_s2 ** 2
        k[K_GATE2] = self.innovation_gate ** 2
        k[K_GROUND] = self.ground_thrust_fraction * G0
        k[K_RZUPT] = self.zero_velocity_noise_m_s ** 2
        k[K_RBARO] = self.baro_noise_m ** 2
        k[K_RMAG] = self.mag_noise_t ** 2          # per axis; scaled by the field in mag_kernel
        k[K_GRANGE] = self.gyro_range_rad_s
        k[K_ARANGE] = self.acc_range_m_s2
        k[K_MAXDT] = self.max_dt_s
        k[K_QMU] = self.drag_scale_walk ** 2
        k[K_MUEXC] = self.drag_scale_min_drag_m_s2
        k[K_QW] = self.wind_walk_m_s ** 2
        k[K_N] = NE if self.wind_states else E_W      # the active error states
        k[K_VALID2] = math.radians(self.valid_tilt_std_deg) ** 2
        return k


def ekf_config_from(cfg: dict | None = None, **overrides: Any) -> EkfConfig:
    """:class:`EkfConfig` from the ``ekf`` section of controller.yaml (plus overrides)."""
    from trt_control.config import load_controller_config

    section = dict(load_controller_config(cfg)['ekf'])
    unknown = sorted(set(section) - set(FIELDS))
    if unknown:
        raise ValueError(f'ekf: unknown key(s) {unknown}')
    section.update(overrides)
    if isinstance(section.get('initial_attitude_deg'), list):
        section['initial_attitude_deg'] = tuple(section['initial_attitude_deg'])
    return EkfConfig(**section)


# ---------------------------------------------------------------------- kernels
@njit(cache=True)
def dcm_k(q: np.ndarray, c: np.ndarray) -> None:
    """``C_b^n`` (3, 3) of the unit quaternion ``q`` into ``c``."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    c[0, 0] = 1 - 2 * (y * y + z * z)
    c[0, 1] = 2 * (x * y - w * z)
    c[0, 2] = 2 * (x * z + w * y)
    c[1, 0] = 2 * (x * y + w * z)
    c[1, 1] = 1 - 2 * (x * x + z * z)
    c[1, 2] = 2 * (y * z - w * x)
    c[2, 0] = 2 * (x * z - w * y)
    c[2, 1] = 2 * (y * z + w * x)
    c[2, 2] = 1 - 2 * (x * x + y * y)


@njit(cache=True)
def rotate_by_k(q: np.ndarray, tx: float, ty: float, tz: float) -> None:
    """``q <- q (x) Exp([tx, ty, tz])`` (a body-frame rotation vector [rad]), normalised."""
    a = math.sqrt(tx * tx + ty * ty + tz * tz)
    if a < 1e-12:
        s, cw = 0.5, 1.0
    else:
        s, cw = math.sin(0.5 * a) / a, math.cos(0.5 * a)
    bw, bx, by, bz = cw, s * tx, s * ty, s * tz
    aw, ax, ay, az = q[0], q[1], q[2], q[3]
    rw = aw * bw - ax * bx - ay * by - az * bz
    rx = aw * bx + ax * bw + ay * bz - az * by
    ry = aw * by - ax * bz + ay * bw + az * bx
    rz = aw * bz + ax * by - ay * bx + az * bw
    n = math.sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
    q[0], q[1], q[2], q[3] = rw / n, rx / n, ry / n, rz / n


@njit(cache=True)
def actuator_kernel(st: np.ndarray, dt: float, k: np.ndarray) -> None:
    """The estimator's actuator model: ``st``'s actuator state one step ``dt`` [s] on.

    Toward the command in ``st``: thrust clipped to ``[0, thrust_max]`` then the first-order
    lag (exact discretisation; none for a zero time constant); tilt clipped to
    ``+-tilt_limit`` then rate-limited to ``servo_rate``.
    """
    fmax, tilt, tau = k[K_FMAX], k[K_TILT], k[K_TAU]
    decay = math.exp(-dt / tau) if tau > 0.0 else 0.0
    step = k[K_SRATE] * dt
    for i in range(3):
        fc = min(max(st[S_CMD + i], 0.0), fmax)
        st[S_ACT + i] = fc + (st[S_ACT + i] - fc) * decay
        ac = min(max(st[S_CMD + 3 + i], -tilt), tilt)
        a = st[S_ACT + 3 + i]
        st[S_ACT + 3 + i] = a + min(max(ac - a, -step), step)


@njit(cache=True)
def thrust_model_k(act: np.ndarray, k: np.ndarray, t: np.ndarray, d: np.ndarray) -> float:
    """Thrust specific force ``t`` (3,) [m/s^2] and drag matrix ``d`` (3, 3) [1/s] of ``act``.

    ``t = k sum F_i e_i``; ``d = -c k sum F_i (I - e_i e_i^T)`` (module docstring). Returns the
    model's total thrust per mass ``k sum F_i`` [m/s^2].
    """
    kf, cd = k[K_KF], k[K_CD]
    t[0] = t[1] = t[2] = 0.0
    d00 = d01 = d02 = d11 = d12 = d22 = 0.0
    total = 0.0
    for i in range(3):
        f = max(act[i], 0.0) * kf
        s, c = math.sin(act[3 + i]), math.cos(act[3 + i])
        if i < 2:
            ex, ey, ez = s, 0.0, c
        else:
            ex, ey, ez = 0.0, -s, c
        t[0] += f * ex
        t[1] += f * ey
        t[2] += f * ez
        total += f
        g = -cd * f
        d00 += g * (1.0 - ex * ex)
        d01 -= g * ex * ey
        d02 -= g * ex * ez
        d11 += g * (1.0 - ey * ey)
        d12 -= g * ey * ez
        d22 += g * (1.0 - ez * ez)
    d[0, 0], d[0, 1], d[0, 2] = d00, d01, d02
    d[1, 0], d[1, 1], d[1, 2] = d01, d11, d12
    d[2, 0], d[2, 1], d[2, 2] = d02, d12, d22
    return total


@njit(cache=True)
def _apply_f(fb: np.ndarray, dt: float, M: np.ndarray, out: np.ndarray, n: int) -> None:
    """``out = F M`` (first ``n`` rows and columns) for the sparse ``F = I + A dt``.

    ``fb[0]`` is the attitude block ``I - [w]x dt``, ``fb[1]`` the velocity-attitude block
    ``-C [a]x dt``, ``fb[2]`` the velocity-bias block ``-C dt``; the attitude-gyro-bias block
    is ``-I dt`` and the position-velocity block ``I dt``; the other rows are the identity's.
    """
    for j in range(n):
        for i in range(3):
            out[E_TH + i, j] = (fb[0, i, 0] * M[E_TH, j] + fb[0, i, 1] * M[E_TH + 1, j]
                                + fb[0, i, 2] * M[E_TH + 2, j] - dt * M[E_BG + i, j])
            out[E_V + i, j] = (M[E_V + i, j] + fb[1, i, 0] * M[E_TH, j]
                               + fb[1, i, 1] * M[E_TH + 1, j] + fb[1, i, 2] * M[E_TH + 2, j]
                               + fb[2, i, 0] * M[E_BA, j] + fb[2, i, 1] * M[E_BA + 1, j]
                               + fb[2, i, 2] * M[E_BA + 2, j])
            out[E_P + i, j] = M[E_P + i, j] + dt * M[E_V + i, j]
        for i in range(E_BG, n):
            out[i, j] = M[i, j]


@njit(cache=True)
def predict_kernel(st: np.ndarray, W: np.ndarray, gyro: np.ndarray, acc: np.ndarray, dt: float,
                   k: np.ndarray) -> None:
    """Mechanise one IMU sample and propagate ``P`` (module docstring).

    ``P <- F P F^T + Q dt`` as ``F (F P)^T`` (``P`` is symmetric), the sparse ``F`` applied
    block by block (:func:`_apply_f`).
    """
    n = int(k[K_N])
    P = W[W_P:W_P + NE]
    F = W[W_F:W_F + NE]
    T = W[W_T:W_T + NE]
    c = np.empty((3, 3))
    dcm_k(st[X_Q:X_Q + 4], c)
    wx, wy, wz = gyro[0] - st[X_BG], gyro[1] - st[X_BG + 1], gyro[2] - st[X_BG + 2]
    ax, ay, az = acc[0] - st[X_BA], acc[1] - st[X_BA + 1], acc[2] - st[X_BA + 2]
    for r in range(3):
        f = c[r, 0] * ax + c[r, 1] * ay + c[r, 2] * az - (k[K_G] if r == 2 else 0.0)
        st[X_P + r] += st[X_V + r] * dt + 0.5 * f * dt * dt
        st[X_V + r] += f * dt
    rotate_by_k(st[X_Q:X_Q + 4], wx * dt, wy * dt, wz * dt)
    fb = np.empty((3, 3, 3))
    fb[0, 0, 0], fb[0, 0, 1], fb[0, 0, 2] = 1.0, wz * dt, -wy * dt     # I - [w]x dt
    fb[0, 1, 0], fb[0, 1, 1], fb[0, 1, 2] = -wz * dt, 1.0, wx * dt
    fb[0, 2, 0], fb[0, 2, 1], fb[0, 2, 2] = wy * dt, -wx * dt, 1.0
    for i in range(3):
        # -C [a]x dt: column j of [a]x is a x e_j
        fb[1, i, 0] = -(c[i, 1] * az - c[i, 2] * ay) * dt
        fb[1, i, 1] = -(c[i, 2] * ax - c[i, 0] * az) * dt
        fb[1, i, 2] = -(c[i, 0] * ay - c[i, 1] * ax) * dt
        for j in range(3):
            fb[2, i, j] = -c[i, j] * dt
    _apply_f(fb, dt, P, T, n)
    _apply_f(fb, dt, T.T, F, n)
    for i in range(n):
        P[i, i] = F[i, i]
        for j in range(i + 1, n):
            s = 0.5 * (F[i, j] + F[j, i])
            P[i, j] = s
            P[j, i] = s
    for i in range(3):
        P[E_TH + i, E_TH + i] += k[K_QG] * dt
        P[E_V + i, E_V + i] += k[K_QA] * dt
        P[E_BG + i, E_BG + i] += k[K_QBG] * dt
        P[E_BA + i, E_BA + i] += k[K_QBA] * dt
    P[E_MU, E_MU] += k[K_QMU] * dt
    for i in range(E_W, n):
        P[i, i] += k[K_QW] * dt


@njit(cache=True)
def scalar_update_k(W: np.ndarray, r: float, R: float, gate2: float, n: int) -> bool:
    """One scalar update with the row ``h`` in ``W``, at the linearisation point of ``dx``.

    ``r`` the innovation at the nominal state, ``R`` its noise variance. The innovation of the
    current error estimate is ``r - h dx``; beyond ``gate2`` times its variance it is
    rejected (False; nothing changes). Only the first ``n`` error states take part.
    """
    P = W[W_P:W_P + NE]
    dx, h, pht = W[W_DX], W[W_H], W[W_PH]
    s = R
    rr = r
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += P[i, j] * h[j]
        pht[i] = acc
        s += h[i] * acc
        rr -= h[i] * dx[i]
    if not (s > 0.0) or rr * rr > gate2 * s:
        return False
    g = rr / s
    for i in range(n):
        dx[i] += pht[i] * g
        a = pht[i] / s
        for j in range(n):
            P[i, j] -= a * pht[j]
    return True


@njit(cache=True)
def inject_k(st: np.ndarray, W: np.ndarray) -> None:
    """Add the error estimate ``dx`` (a row of ``W``) to the nominal state and zero it."""
    dx = W[W_DX]
    rotate_by_k(st[X_Q:X_Q + 4], dx[0], dx[1], dx[2])
    for i in range(3):
        st[X_V + i] += dx[E_V + i]
        st[X_P + i] += dx[E_P + i]
        st[X_BG + i] += dx[E_BG + i]
        st[X_BA + i] += dx[E_BA + i]
    st[X_MU] = min(max(st[X_MU] + dx[E_MU], MU_MIN), MU_MAX)
    st[X_W] += dx[E_W]
    st[X_W + 1] += dx[E_W + 1]
    dx[:] = 0.0


@njit(cache=True)
def specific_force_rows(st: np.ndarray, k: np.ndarray, rows: np.ndarray) -> bool:
    """The specific-force model of the module docstring at the nominal state ``st``.

    Fills ``rows`` (2, 1 + NE) with, per body axis x and y, the prediction [m/s^2] and the
    measurement row ``h`` (error-state Jacobian); returns True when airborne (the thrust and
    rotor-drag model), False on the ground (gravity; the zero velocity is not in ``rows``).
    """
    n = int(k[K_N])
    c = np.empty((3, 3))
    dcm_k(st[X_Q:X_Q + 4], c)
    t = np.empty(3)
    d = np.empty((3, 3))
    total = thrust_model_k(st[S_ACT:S_ACT + 6], k, t, d)
    rows[:, :] = 0.0
    if total < k[K_GROUND]:
        g = k[K_G]
        gb0, gb1, gb2 = c[2, 0] * g, c[2, 1] * g, c[2, 2] * g     # C^T [0, 0, g]
        rows[0, 0], rows[1, 0] = gb0 + st[X_BA], gb1 + st[X_BA + 1]
        rows[0, 1 + E_TH + 1], rows[0, 1 + E_TH + 2] = -gb2, gb1        # rows of [g_b]x
        rows[1, 1 + E_TH + 0], rows[1, 1 + E_TH + 2] = gb2, -gb0
        rows[0, 1 + E_BA], rows[1, 1 + E_BA + 1] = 1.0, 1.0
        return False
    # the air velocity in the body, C^T (v - [w, 0])
    ux, uy, uz = st[X_V] - st[X_W], st[X_V + 1] - st[X_W + 1], st[X_V + 2]
    vb0 = c[0, 0] * ux + c[1, 0] * uy + c[2, 0] * uz
    vb1 = c[0, 1] * ux + c[1, 1] * uy + c[2, 1] * uz
    vb2 = c[0, 2] * ux + c[1, 2] * uy + c[2, 2] * uz
    mu = st[X_MU]
    for r in range(2):
        drag = d[r, 0] * vb0 + d[r, 1] * vb1 + d[r, 2] * vb2
        h = rows[r, 1:]
        # mu D [v_b]x: row r of D times the columns of [v_b]x
        h[E_TH + 0] = mu * (d[r, 1] * vb2 - d[r, 2] * vb1)
        h[E_TH + 1] = mu * (d[r, 2] * vb0 - d[r, 0] * vb2)
        h[E_TH + 2] = mu * (d[r, 0] * vb1 - d[r, 1] * vb0)
        for j in range(3):       # mu D C^T
            h[E_V + j] = mu * (d[r, 0] * c[j, 0] + d[r, 1] * c[j, 1] + d[r, 2] * c[j, 2])
        h[E_BA + r] = 1.0
        if abs(drag) >= k[K_MUEXC]:
            h[E_MU] = drag
        if n > E_W:
            h[E_W], h[E_W + 1] = -h[E_V], -h[E_V + 1]
        rows[r, 0] = t[r] + mu * drag + st[X_BA + r]
    return True


@njit(cache=True)
def specific_force_kernel(st: np.ndarray, W: np.ndarray, acc: np.ndarray, k: np.ndarray) -> None:
    """Fuse the body x and y specific force of one sample (module docstring); in place.

    Airborne: the thrust and rotor-drag model of the actuator state; on the ground: gravity
    plus a zero velocity. Rejected innovations are counted.
    """
    n = int(k[K_N])
    rows = np.empty((2, 1 + NE))
    airborne = specific_force_rows(st, k, rows)
    W[W_DX, :] = 0.0
    for r in range(2):
        W[W_H, :] = rows[r, 1:]
        if not scalar_update_k(W, acc[r] - rows[r, 0], k[K_RSF], k[K_GATE2], n):
            st[S_CNT + C_SF_REJECTED] += 1
    if not airborne:
        for r in range(3):
            W[W_H, :] = 0.0
            W[W_H, E_V + r] = 1.0
            if not scalar_update_k(W, -st[X_V + r], k[K_RZUPT], k[K_GATE2], n):
                st[S_CNT + C_ZUPT_REJECTED] += 1
    inject_k(st, W)


@njit(cache=True)
def covariance_ok(W: np.ndarray, n: int, full: bool) -> bool:
    """True if ``P`` (the first ``n`` states) is finite and positive definite.

    ``full``: a Cholesky factorisation (into the scratch rows of ``W``); otherwise only the
    diagonal (finite, > 0) and the state's finiteness are looked at.
    """
    P = W[W_P:W_P + NE]
    for i in range(n):
        if not (P[i, i] > 0.0 and P[i, i] < 1e300):
            return False
    if not full:
        return True
    L = W[W_F:W_F + NE]
    for i in range(n):
        for j in range(i + 1):
            s = P[i, j]
            if not math.isfinite(s):
                return False
            for m in range(j):
                s -= L[i, m] * L[j, m]
            if i == j:
                if not s > 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    return True


@njit(cache=True)
def imu_kernel(st: np.ndarray, W: np.ndarray, sample: np.ndarray, dt: float, k: np.ndarray) -> int:
    """One IMU sample: range test, actuator model, mechanisation, specific force, P check.

    ``sample``: gyro [rad/s] (3) then accelerometer [m/s^2] (3); ``dt`` [s] since the last
    accepted sample. Returns ``OK``, ``BAD_SAMPLE`` (nothing changed) or ``BAD_COVARIANCE``
    (the caller resets).
    """
    for i in range(3):
        if not (abs(sample[i]) <= k[K_GRANGE] and abs(sample[3 + i]) <= k[K_ARANGE]):
            st[S_REJ_IMU] += 1
            return BAD_SAMPLE
    if not dt > 0.0:
        st[S_REJ_IMU] += 1
        return BAD_SAMPLE
    if dt > k[K_MAXDT]:
        dt = k[K_MAXDT]
        st[S_CNT + C_GAPS] += 1
    have_cmd = st[S_HAVE_CMD] != 0.0
    if have_cmd:
        actuator_kernel(st, dt, k)
    predict_kernel(st, W, sample[0:3], sample[3:6], dt, k)
    if have_cmd:
        specific_force_kernel(st, W, sample[3:6], k)
    steps = st[S_STEPS] + 1.0
    st[S_STEPS] = steps
    for i in range(3):
        st[S_RATES + i] = sample[i] - st[X_BG + i]
    st[S_VALID] = 0.0
    if not covariance_ok(W, int(k[K_N]), steps % CHOLESKY_EVERY == 0.0):
        return BAD_COVARIANCE
    for i in range(NX):
        if not math.isfinite(st[i]):
            return BAD_COVARIANCE
    P = W[W_P:W_P + NE]
    if P[0, 0] <= k[K_VALID2] and P[1, 1] <= k[K_VALID2]:
        st[S_VALID] = 1.0
    return OK


@njit(cache=True)
def baro_kernel(st: np.ndarray, W: np.ndarray, z: float, k: np.ndarray) -> bool:
    """Fuse a barometer height ``z`` [m] (world z up); False if rejected by the gate."""
    W[W_DX, :] = 0.0
    W[W_H, :] = 0.0
    W[W_H, E_P + 2] = 1.0
    ok = scalar_update_k(W, z - st[X_P + 2], k[K_RBARO], k[K_GATE2], int(k[K_N]))
    if ok:
        inject_k(st, W)
    else:
        st[S_CNT + C_BARO_REJECTED] += 1
    return ok


@njit(cache=True)
def mag_kernel(st: np.ndarray, W: np.ndarray, m: np.ndarray, psi_ref: float,
               k: np.ndarray) -> bool:
    """Fuse the heading of the field ``m`` (3,) [T, body]; False if rejected or unusable.

    With ``w = C m`` (the field in the world, horizontal strength ``h``), the innovation is
    ``r = psi_ref - atan2(w_y, w_x) = phi_z - (w_z / h^2) (w_x phi_x + w_y phi_y)`` for the
    world-frame attitude error ``phi = C dth``. Only the yaw row ``phi_z`` is fused; the tilt
    part (``w_z / h`` is about 3 here: the field is steep) is counted as noise with the
    filter's own tilt covariance, so the magnetometer never pulls the tilt:
    ``R = sigma_m^2 / h^2 + H_t P H_t^T``, ``H_t = -(w_z / h^2) [w_x, w_y, 0] C``.
    """
    P = W[W_P:W_P + NE]
    c = np.empty((3, 3))
    dcm_k(st[X_Q:X_Q + 4], c)
    mx = c[0, 0] * m[0] + c[0, 1] * m[1] + c[0, 2] * m[2]
    my = c[1, 0] * m[0] + c[1, 1] * m[1] + c[1, 2] * m[2]
    mz = c[2, 0] * m[0] + c[2, 1] * m[1] + c[2, 2] * m[2]
    hh = mx * mx + my * my
    if not hh > 0.0:
        return False
    r = psi_ref - math.atan2(my, mx)
    r = (r + math.pi) % (2.0 * math.pi) - math.pi
    a, b = -mz * mx / hh, -mz * my / hh
    ht0 = a * c[0, 0] + b * c[1, 0]
    ht1 = a * c[0, 1] + b * c[1, 1]
    ht2 = a * c[0, 2] + b * c[1, 2]
    rt = (ht0 * (P[0, 0] * ht0 + P[0, 1] * ht1 + P[0, 2] * ht2)
          + ht1 * (P[1, 0] * ht0 + P[1, 1] * ht1 + P[1, 2] * ht2)
          + ht2 * (P[2, 0] * ht0 + P[2, 1] * ht1 + P[2, 2] * ht2))
    W[W_DX, :] = 0.0
    h = W[W_H]
    h[:] = 0.0
    h[E_TH + 0], h[E_TH + 1], h[E_TH + 2] = c[2, 0], c[2, 1], c[2, 2]
    ok = scalar_update_k(W, r, k[K_RMAG] / hh + rt, k[K_GATE2], int(k[K_N]))
    if ok:
        inject_k(st, W)
    else:
        st[S_CNT + C_MAG_REJECTED] += 1
    return ok


@njit(cache=True)
def finite_k(v: np.ndarray) -> bool:
    """True if every entry of ``v`` is finite."""
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    return True


@njit(cache=True)
def field_ok(m: np.ndarray) -> bool:
    """True for a usable magnetometer sample (3,) [T]: finite, not zero, within +-8.1 G.

    (8.1 G is the HMC5883L's widest range.)
    """
    big = 0.0
    for i in range(3):
        if not math.isfinite(m[i]):
            return False
        big = max(big, abs(m[i]))
    return 0.0 < big <= 8.1e-4


@njit(cache=True)
def imu_sample_ok(sample: np.ndarray, k: np.ndarray) -> bool:
    """True if gyro ``sample[:3]`` and accel ``sample[3:6]`` are within range (NaN fails)."""
    for i in range(3):
        if not (abs(sample[i]) <= k[K_GRANGE] and abs(sample[3 + i]) <= k[K_ARANGE]):
            return False
    return True


@njit(cache=True)
def command_ok_k(u: np.ndarray) -> bool:
    """True if the command ``u`` (6,) is finite and no thrust is negative."""
    for i in range(6):
        if not math.isfinite(u[i]):
            return False
    for i in range(3):
        if u[i] < 0.0:
            return False
    return True


@njit(cache=True)
def command_kernel(st: np.ndarray, u: np.ndarray, k: np.ndarray) -> bool:
    """Take an actuator command ``u`` (6,) [N, rad]: False if not finite or a thrust < 0.

    The first one also sets the actuator state (clipped to the limits).
    """
    if not command_ok_k(u):
        return False
    if st[S_HAVE_CMD] == 0.0:
        for i in range(3):
            st[S_ACT + i] = min(u[i], k[K_FMAX])
            st[S_ACT + 3 + i] = min(max(u[3 + i], -k[K_TILT]), k[K_TILT])
        st[S_HAVE_CMD] = 1.0
    for i in range(6):
        st[S_CMD + i] = u[i]
    return True


# ---------------------------------------------------------------------- the filter
class ThrustDragEkf:
    """The filter of the module docstring, with its calibration, counters and validity.

    Feed it with :meth:`imu` (or :meth:`step`), :meth:`command`, :meth:`baro` and :meth:`mag`
    (times in ns, the samples' stamps); read :attr:`x`, :attr:`P`, :attr:`rates`,
    :meth:`euler`, :attr:`valid`, :attr:`status`.
    """

    def __init__(self, config: EkfConfig | None = None) -> None:
        self.config = config if config is not None else EkfConfig()
        self.k = self.config.pack()
        self.n = int(self.k[K_N])
        self.dt_nominal = 1.0 / self.config.imu_rate_hz
        self.st = np.zeros(N_ST)
        self.W = np.zeros((N_W, NE))
        self.x = self.st[0:NX]
        self.act = self.st[S_ACT:S_ACT + 6]
        self.cmd = self.st[S_CMD:S_CMD + 6]
        self.rates = self.st[S_RATES:S_RATES + 3]
        self.P = self.W[W_P:W_P + NE]
        self.reset()
        self._warm()

    def _warm(self) -> None:
        """Load (or compile) the kernels now on scratch copies, not at the first sample."""
        st, W = self.st.copy(), self.W.copy()
        st[X_Q], st[X_MU] = 1.0, 1.0
        W[W_P:W_P + NE] = np.eye(NE) * 1e-4
        s = np.array([0.0, 0.0, 0.0, 0.0, 0.0, G0])
        command_kernel(st, np.array([4.0, 4.0, 2.0, 0.0, 0.0, 0.0]), self.k)
        for _ in range(CHOLESKY_EVERY):
            imu_kernel(st, W, s, self.dt_nominal, self.k)
        baro_kernel(st, W, 0.0, self.k)
        mag_kernel(st, W, np.array([1e-5, 0.0, -4e-5]), 0.0, self.k)
        field_ok(s[3:6])
        imu_sample_ok(s, self.k)
        command_ok_k(s)
        finite_k(s)
        rows = np.empty((2, 1 + NE))
        specific_force_rows(st, self.k, rows)
        dcm_k(st[X_Q:X_Q + 4], np.empty((3, 3)))       # (the calibration's, from Python)

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the start-up state: uncalibrated, no estimate, counters zeroed."""
        self.st[:] = 0.0
        self.st[X_Q] = 1.0
        self.st[X_MU] = 1.0
        self.W[:, :] = 0.0
        self.calibrated = False
        self.status = STATUS_CALIBRATING
        self.t_ns = None             # stamp of the last accepted IMU sample
        self.t_cmd_ns = None
        self._rejected = {'command': 0, 'baro': 0, 'mag': 0}
        self._cal = {'w': np.zeros(3), 'a': np.zeros(3), 'n': 0, 'z': 0.0, 'nz': 0,
                     'm': np.zeros(3), 'nm': 0}
        self._rest = None            # the nominal state after calibration: the rest state
        self.psi_ref = None

    @property
    def have_command(self) -> bool:
        """True once a command has been taken (the specific force is fused from then on)."""
        return self.st[S_HAVE_CMD] != 0.0

    @property
    def q(self) -> np.ndarray:
        """Attitude quaternion ``[w, x, y, z]`` body to world (a view of ``x``)."""
        return self.x[X_Q:X_Q + 4]

    @property
    def velocity(self) -> np.ndarray:
        """World velocity [m/s] (3,) (a view)."""
        return self.x[X_V:X_V + 3]

    @property
    def position(self) -> np.ndarray:
        """World position [m] (3,) (a view; x and y are dead reckoning)."""
        return self.x[X_P:X_P + 3]

    @property
    def gyro_bias(self) -> np.ndarray:
        """Gyro bias [rad/s] (3,) (a view)."""
        return self.x[X_BG:X_BG + 3]

    @property
    def accel_bias(self) -> np.ndarray:
        """Accelerometer bias [m/s^2] (3,) (a view)."""
        return self.x[X_BA:X_BA + 3]

    @property
    def drag_scale(self) -> float:
        """Estimated drag over the configured ``rotor_drag_coeff`` [-]."""
        return float(self.x[X_MU])

    @property
    def wind(self) -> np.ndarray:
        """Estimated horizontal wind [m/s] (2,), world (zero without ``wind_states``)."""
        return self.x[X_W:X_W + 2]

    def euler(self) -> np.ndarray:
        """Euler angles ``[phi, theta, psi]`` [rad] (thesis eq. 3.2) of the estimate."""
        return euler_from_quat(self.q)

    def std(self) -> np.ndarray:
        """Standard deviations of the error state (NE,) (sqrt of P's diagonal)."""
        return np.sqrt(np.maximum(np.diag(self.P), 0.0))

    @property
    def valid(self) -> bool:
        """True when the estimate may be flown on (module docstring, "Bad input")."""
        return self.calibrated and self.st[S_VALID] != 0.0

    @property
    def resets(self) -> int:
        """Covariance resets since start."""
        return int(self.st[S_RESETS])

    @property
    def dropped_samples(self) -> int:
        """IMU samples rejected so far (``rejected['imu']``; as ``AttitudeEstimator``'s)."""
        return int(self.st[S_REJ_IMU])

    @property
    def imu_samples(self) -> int:
        """IMU samples the filter has run on since its calibration."""
        return int(self.st[S_STEPS])

    @property
    def rejected(self) -> dict[str, int]:
        """Samples rejected (NaN, Inf, out of range, not newer): imu, command, baro, mag."""
        return {'imu': int(self.st[S_REJ_IMU]), **self._rejected}

    def counts(self) -> dict[str, int]:
        """Gated innovations and gaps: specific force, zero velocity, baro, mag, IMU gaps."""
        c = self.st[S_CNT:S_CNT + N_COUNTS]
        return {'specific_force': int(c[C_SF_REJECTED]), 'zero_velocity': int(c[C_ZUPT_REJECTED]),
                'baro': int(c[C_BARO_REJECTED]), 'mag': int(c[C_MAG_REJECTED]),
                'gaps': int(c[C_GAPS])}

    # ------------------------------------------------------------------ inputs
    def sample_valid(self, sample: np.ndarray) -> bool:
        """True if an IMU sample (6,) float64 is finite and within the sensor ranges."""
        return bool(imu_sample_ok(sample, self.k))

    def command_valid(self, u: np.ndarray) -> bool:
        """True if a command (6,) float64 is finite with no negative thrust."""
        return bool(command_ok_k(u))

    @staticmethod
    def baro_valid(z: float) -> bool:
        """True if a barometer height [m] is finite and within ``HEIGHT_RANGE_M``."""
        return math.isfinite(z) and HEIGHT_RANGE_M[0] <= z <= HEIGHT_RANGE_M[1]

    @staticmethod
    def mag_valid(m: np.ndarray) -> bool:
        """True if a magnetometer sample (3,) float64 [T] is usable (:func:`field_ok`)."""
        return bool(field_ok(m))

    def count_rejected_imu(self) -> None:
        """Count an IMU sample a caller rejected (an input rule's verdict)."""
        self.st[S_REJ_IMU] += 1

    def count_rejected(self, stream: str) -> None:
        """Count a ``'command'``, ``'baro'`` or ``'mag'`` sample a caller rejected."""
        self._rejected[stream] += 1

    def command(self, t_ns: int, u: np.ndarray) -> bool:
        """Take the actuator command ``u = [F1 F2 F3 a1 a2 a3]`` [N, rad] stamped ``t_ns``.

        It drives the actuator model from the next IMU sample on. Rejected (False, counted):
        a non-finite value, a negative thrust, a command older than the last.
        """
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.shape != (6,):
            self._rejected['command'] += 1
            return False
        return self.take_command(int(t_ns), u)

    def take_command(self, t_ns: int, u: np.ndarray) -> bool:
        """:meth:`command` for a node: ``u`` a float64 (6,) array, one numba call."""
        last = self.t_cmd_ns
        if (last is not None and t_ns < last) or not command_kernel(self.st, u, self.k):
            self._rejected['command'] += 1
            return False
        self.t_cmd_ns = t_ns
        return True

    def imu(self, t_ns: int, sample: np.ndarray) -> bool:
        """One IMU sample ``[gyro (3) rad/s, accel (3) m/s^2]`` stamped ``t_ns``.

        Returns True when there is a new estimate (calibration done and the sample used),
        False while calibrating or for a rejected sample (counted in ``rejected['imu']``).
        """
        s = np.asarray(sample, dtype=float).reshape(-1)
        if s.shape != (6,):
            self.st[S_REJ_IMU] += 1
            return False
        return self.step(int(t_ns), s)

    def step(self, t_ns: int, s: np.ndarray) -> bool:
        """:meth:`imu` for a node: ``s`` a float64 (6,) array; one numba call once calibrated."""
        last = self.t_ns
        if self.calibrated and t_ns > last:
            code = imu_kernel(self.st, self.W, s, (t_ns - last) * 1e-9, self.k)
            if code == OK:
                self.t_ns = t_ns
                return True
        elif last is not None and t_ns <= last:
            self.st[S_REJ_IMU] += 1
            return False
        else:
            return self._calibrate(t_ns, s)
        if code == BAD_SAMPLE:
            return False
        self.t_ns = t_ns
        self.reset_to_rest()
        return True

    def baro(self, t_ns: int, z: float) -> bool:
        """A barometer height ``z`` [m, world z up] stamped ``t_ns``; True if fused."""
        z = float(z)
        if not self.baro_valid(z):
            self._rejected['baro'] += 1
            return False
        if not self.calibrated:
            self._cal['z'] += z
            self._cal['nz'] += 1
            return False
        return bool(baro_kernel(self.st, self.W, z, self.k))

    def mag(self, t_ns: int, field: np.ndarray) -> bool:
        """A magnetometer sample ``field`` (3,) [T, body] stamped ``t_ns``; True if fused.

        Without ``mag_heading`` it is only range-checked. Rejected: non-finite, beyond the
        HMC5883L's +-8.1 G, or a zero field.
        """
        m = np.asarray(field, dtype=float).reshape(-1)
        if m.shape != (3,):
            self._rejected['mag'] += 1
            return False
        return self.take_mag(int(t_ns), m)

    def take_mag(self, t_ns: int, m: np.ndarray) -> bool:
        """:meth:`mag` for a node: ``m`` a float64 (3,) array."""
        if not field_ok(m):
            self._rejected['mag'] += 1
            return False
        if not self.calibrated:
            self._cal['m'] += m
            self._cal['nm'] += 1
            return False
        if not self.config.mag_heading:
            return False
        if self.psi_ref is None:             # no field at rest: this one is the reference
            self.psi_ref = self._heading(m)
            return False
        return bool(mag_kernel(self.st, self.W, m, self.psi_ref, self.k))

    def _heading(self, m: np.ndarray) -> float:
        c = np.empty((3, 3))
        dcm_k(self.q, c)
        w = c @ m
        return math.atan2(w[1], w[0])

    # ------------------------------------------------------------------ calibration, reset
    def _calibrate(self, t_ns: int, s: np.ndarray) -> bool:
        """Sum an at-rest sample; at the last one, the rest state (True: first estimate)."""
        c = self.config
        if not (np.all(np.abs(s[:3]) <= c.gyro_range_rad_s)
                and np.all(np.abs(s[3:]) <= c.acc_range_m_s2)):
            self.st[S_REJ_IMU] += 1
            return False
        self.t_ns = t_ns
        cal = self._cal
        cal['w'] += s[:3]
        cal['a'] += s[3:]
        cal['n'] += 1
        if cal['n'] < c.calibrate_samples:
            self.rates[:] = s[:3] - cal['w'] / cal['n']
            return False
        n = cal['n']
        q0 = quat_from_euler(*np.radians(c.initial_attitude_deg))
        c0 = np.empty((3, 3))
        dcm_k(q0, c0)
        x = self.x
        x[X_Q:X_Q + 4] = q0
        x[X_V:X_V + 3] = 0.0
        x[X_P:X_P + 3] = (0.0, 0.0, cal['z'] / cal['nz'] if cal['nz'] else 0.0)
        x[X_BG:X_BG + 3] = cal['w'] / n
        x[X_BA:X_BA + 3] = cal['a'] / n - c0.T @ np.array([0.0, 0.0, G0])
        x[X_MU] = 1.0
        x[X_W:X_W + 2] = 0.0
        self.P[:, :] = self.initial_covariance(c.initial_attitude_std_deg, n, cal['nz'])
        if cal['nm'] and c.mag_heading:
            self.psi_ref = self._heading(cal['m'] / cal['nm'])
        self._rest = x.copy()
        self._rest_P = self.P.copy()
        self.calibrated = True
        self.st[S_CALIBRATED] = 1.0
        self.st[S_VALID] = 1.0
        self.status = STATUS_OK
        self.rates[:] = s[:3] - self.gyro_bias
        return True

    def initial_covariance(self, tilt_std_deg: float, n_cal: int, n_baro: int) -> np.ndarray:
        """``P`` at rest after ``n_cal`` IMU and ``n_baro`` barometer samples (docstring)."""
        c = self.config
        P = np.zeros((NE, NE))
        s_t, s_y = math.radians(tilt_std_deg), math.radians(c.initial_yaw_std_deg)
        p_th = np.diag([s_t ** 2, s_t ** 2, s_y ** 2])
        P[E_TH:E_TH + 3, E_TH:E_TH + 3] = p_th
        P[E_V:E_V + 3, E_V:E_V + 3] = np.eye(3) * c.initial_velocity_std_m_s ** 2
        s_z = c.baro_noise_m / math.sqrt(n_baro) if n_baro else 10.0
        P[E_P:E_P + 3, E_P:E_P + 3] = np.diag([1e-4, 1e-4, s_z ** 2])
        t_cal = n_cal / c.imu_rate_hz
        P[E_BG:E_BG + 3, E_BG:E_BG + 3] = np.eye(3) * (c.gyro_noise_density ** 2 / t_cal
                                                       + c.gyro_bias_walk ** 2 * t_cal)
        # a tilt error at rest is an accelerometer bias error: db_a = -[g_b]x dth
        q0 = quat_from_euler(*np.radians(c.initial_attitude_deg))
        c0 = np.empty((3, 3))
        dcm_k(q0, c0)
        gb = c0.T @ np.array([0.0, 0.0, G0])
        gx = np.array([[0.0, -gb[2], gb[1]], [gb[2], 0.0, -gb[0]], [-gb[1], gb[0], 0.0]])
        P[E_BA:E_BA + 3, E_BA:E_BA + 3] = gx @ p_th @ gx.T + np.eye(3) * (
            c.accel_noise_density ** 2 / t_cal + c.accel_bias_walk ** 2 * t_cal)
        P[E_BA:E_BA + 3, E_TH:E_TH + 3] = -gx @ p_th
        P[E_TH:E_TH + 3, E_BA:E_BA + 3] = P[E_BA:E_BA + 3, E_TH:E_TH + 3].T
        P[E_MU, E_MU] = c.drag_scale_std ** 2 + 1e-12
        if self.n > E_W:
            P[E_W, E_W] = P[E_W + 1, E_W + 1] = c.wind_std_m_s ** 2 + 1e-12
        return P

    def reset_to_rest(self) -> None:
        """Back to the rest state (the calibration's result), attitude widened; counted.

        Before a calibration there is no rest state: then back to the start-up state.
        """
        resets = self.resets + 1
        if self._rest is None:
            self.reset()
            self.st[S_RESETS] = resets
            return
        self.st[S_RESETS] = resets
        self.status = STATUS_RESET
        self.x[:] = self._rest
        self.act[:] = self.cmd
        self.st[S_VALID] = 0.0
        self.W[:, :] = 0.0
        self.P[:, :] = self.reset_covariance()

    def reset_covariance(self) -> np.ndarray:
        """``P`` after a reset in flight: the calibration's, attitude and velocity widened.

        The attitude (``reset_attitude_std_deg``, yaw too) and velocity
        (``reset_velocity_std_m_s``) are lost; the biases are still the calibration's, so
        their covariance is kept and no longer tied to the attitude error.
        """
        c = self.config
        P = self._rest_P.copy()
        s_a = math.radians(c.reset_attitude_std_deg)
        P[E_TH:E_TH + 3, :] = 0.0
        P[:, E_TH:E_TH + 3] = 0.0
        P[E_V:E_V + 3, :] = 0.0
        P[:, E_V:E_V + 3] = 0.0
        for i in range(3):
            P[E_TH + i, E_TH + i] = s_a ** 2
            P[E_V + i, E_V + i] = c.reset_velocity_std_m_s ** 2
        return P

    def specific_force_model(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """``(prediction (2,) [m/s^2], H (2, NE), airborne)`` of the body x and y specific force.

        The model the filter fuses, at its current state and actuator model (for tests and
        diagnostics; :func:`specific_force_rows`).
        """
        rows = np.empty((2, 1 + NE))
        airborne = specific_force_rows(self.st, self.k, rows)
        return rows[:, 0].copy(), rows[:, 1:].copy(), bool(airborne)
