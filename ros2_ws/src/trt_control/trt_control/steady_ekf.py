"""The firmware's estimator: the thrust-drag EKF with its steady-state gain at hover.

``trt_control.thrust_drag_ekf`` propagates an 18 x 18 covariance and inverts nothing only
because its updates are scalar; the ATmega2560 cannot afford either. At hover its gain
settles, so the firmware flies the same filter with that gain fixed (a steady-state Kalman
filter). This module makes the gain (:func:`design`), runs the filter in float64 as the
reference of the C code (:class:`SteadyStateEkf`, the ``trt fly`` twin of a HIL run:
``estimator.filter: ekf_steady``) and writes the firmware's header (:func:`render_header`,
``trt ekf --emit-c``). Design notes: docs/ESTIMATOR.md "The firmware's filter".

The gain. The EKF's own error-state model (its kernels: ``specific_force_rows`` for ``H``, the
blocks of ``predict_kernel`` for ``F = I + A dt``) linearised at the hover nominal (level, at
rest, the actuators at the hover command ``u_hover``, the accelerometer reading the model's
thrust specific force), restricted to the states the specific force observes there: roll and
pitch error, world x and y velocity, x and y gyro bias (per axis the chain tilt -> velocity ->
drag). ``scipy.linalg.solve_discrete_are`` on that model with the EKF's noise (``Q dt`` of its
densities and walks, ``R`` its per-sample specific-force noise), over the samples between two
updates (``F^n``, ``sum F^i Q F^iT``), gives the prior covariance ``P``; ``K = P H^T S^-1``,
``S = H P H^T + R``. At hover the two horizontal axes do not couple (the gain's cross terms are
zero to rounding; the firmware applies it per axis). Left out: yaw and the z gyro bias (nothing
observes them without the magnetometer: the gyro integrates them, the bias from the
calibration), vertical velocity (not fused; the law does not use it), the accelerometer bias
(not observable apart from tilt and velocity, docs/ESTIMATOR.md: the calibration's value is
kept) and the drag scale (not observable at hover). The EKF run to convergence at hover with
the accelerometer bias known has this gain at its own rate (``update_every=1``,
``test_steady_ekf.py``). The correction computed in phase 0 is applied one sample later (phase
1); the design leaves that delay out (``(F - I) K r``, ``g dt`` times the attitude correction
in velocity, is 0.1 % of the velocity correction).

The filter, per accepted IMU sample (``w`` gyro, ``a`` accelerometer, ``dt = 1 / imu_rate``),
the order of the firmware's integer code (firmware/src/core/ekf.c). The attitude and the
actuator model run every sample; the velocity and the specific-force update every
:data:`UPDATE_EVERY` (3) samples, one part per sample, so that no loop of the AVR carries all
of it (the gain is designed for that rate)::

    every sample:
      F_i <- F_i + alpha (clip(Fc_i, 0, F_max) - F_i),  alpha = 1 - exp(-dt / tau)
      a_i <- a_i + clip(clip(ac_i, +-tilt) - a_i, +-servo_rate dt)
      sum <- sum + (a - b_a)
    phase 0 (velocity, innovation):
      v <- v + (C sum)_xy dt,  sum <- 0                        (world x, y; C = C_b^n of q)
      airborne: r = (a - b_a)_xy - h_t - G (C^T v)_xy; a component beyond gate sqrt(S_jj)
                is rejected (counted, 0);  on the ground: v = 0, no correction
    phase 1 (correction):  [dth_x, dth_y, dv_x, dv_y, db_x, db_y] = K r;  v += dv, b_g += db
    phase 2 (thrust model): airborne = k sum F_i >= ground_thrust_fraction g,
      h_t = k [F1 s1 + F2 s2, -F3 s3],  s_i = a_i - a_i^3 / 6 (sin, error <= a^5 / 120),
      G = -c k sum F_i
    q <- q (x) [1, ((w - b_g) dt + [dth_x, dth_y, 0]) / 2], normalised

(the EKF's specific force with the tilt terms of the drag, ``(I - e_i e_i^T)`` against
``diag(1, 1, 0)``, left out: they are ``sin^2 a_i``, 0.3 % of the drag at 3 deg). The
calibration is the EKF's: ``b_g`` the mean rate of the first ``calibrate_samples`` samples,
``b_a`` the mean specific force minus gravity at ``initial_attitude_deg``. A NaN, Inf or
out-of-range sample is rejected, counted and changes nothing.

The node-facing interface is the EKF's (``st`` in ``thrust_drag_ekf``'s layout, ``P``,
``step``, ``take_command``, ...), so the estimator node and ``AttitudeWriter.write_ekf`` run
either; ``P`` holds the steady-state posterior (constant).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from trt_common.constants import G0
from trt_control import thrust_drag_ekf as ekf
from trt_sim.rotations import euler_from_quat, quat_from_euler

if TYPE_CHECKING:
    from trt_control.thrust_drag_ekf import EkfConfig

#: The error states of the steady-state filter, as indices of the EKF's error state.
STATES = (ekf.E_TH, ekf.E_TH + 1, ekf.E_V, ekf.E_V + 1, ekf.E_BG, ekf.E_BG + 1)
STATE_NAMES = ('dth_x', 'dth_y', 'dv_x', 'dv_y', 'db_x', 'db_y')
#: Units of the gain's rows (per m/s^2 of innovation).
STATE_UNITS = ('rad', 'rad', 'm/s', 'm/s', 'rad/s', 'rad/s')
NS, NM = 6, 2
#: IMU samples per specific-force update in the firmware (and its twin): the velocity and the
#: update run at a third of the IMU rate, one part per sample (docs/ESTIMATOR.md).
UPDATE_EVERY = 3
#: The gain's entries the firmware uses (row, column): each horizontal axis on its own. The
#: reduced model has no coupling between them (rotor drag has no x-y term, D_xy = 0, and the
#: tilt-velocity coupling -[f]x dth pairs x with y only through the yaw error, not a state).
PER_AXIS = ((0, 1), (1, 0), (2, 0), (3, 1), (4, 1), (5, 0))


@dataclass(frozen=True)
class SteadyGain:
    """The steady-state design: gain, covariances and the model constants it assumes."""

    K: np.ndarray         #: (6, 2) gain, rows :data:`STATE_NAMES`, columns body x, y [per m/s^2]
    P_prior: np.ndarray   #: (6, 6) steady prior covariance
    P_post: np.ndarray    #: (6, 6) steady posterior covariance
    S: np.ndarray         #: (2, 2) innovation covariance [m^2/s^4]
    F: np.ndarray         #: (6, 6) the error-state transition of one sample
    H: np.ndarray         #: (2, 6) the measurement rows
    u_hover: np.ndarray   #: (6,) the hover command [N, rad] the model is linearised at
    config: ekf.EkfConfig
    update_every: int = 1  #: IMU samples per specific-force update

    @property
    def dt(self) -> float:
        """IMU period [s]."""
        return 1.0 / self.config.imu_rate_hz

    @property
    def gate(self) -> np.ndarray:
        """Innovation gate per axis [m/s^2]: ``innovation_gate sqrt(S_jj)``."""
        return self.config.innovation_gate * np.sqrt(np.diag(self.S))


def hover_nominal(config: EkfConfig, u_hover: np.ndarray) -> tuple:
    """The EKF's arrays at the hover nominal: ``(st, k, hover specific force (3,))``."""
    k = config.pack()
    st = np.zeros(ekf.N_ST)
    st[ekf.X_Q] = 1.0
    st[ekf.X_MU] = 1.0
    u = np.asarray(u_hover, dtype=float)
    ekf.command_kernel(st, u, k)
    st[ekf.S_ACT:ekf.S_ACT + 6] = np.clip(u, [0, 0, 0] + [-k[ekf.K_TILT]] * 3,
                                          [k[ekf.K_FMAX]] * 3 + [k[ekf.K_TILT]] * 3)
    t = np.empty(3)
    ekf.thrust_model_k(st[ekf.S_ACT:ekf.S_ACT + 6], k, t, np.empty((3, 3)))
    return st, k, t


def error_model(config: EkfConfig, u_hover: np.ndarray, update_every: int = 1) -> tuple:
    """``(F, H, Qd, R)`` of the EKF's error state at hover, restricted to :data:`STATES`.

    ``update_every``: samples between two measurement updates; ``F`` and ``Qd`` are then those
    of that many samples (``F^n``, ``sum F^i Qd F^iT``).
    """
    st, k, f = hover_nominal(config, u_hover)
    dt = 1.0 / config.imu_rate_hz
    c = np.eye(3)                                    # level
    fb = np.zeros((3, 3, 3))                         # the blocks of predict_kernel, w = 0
    fb[0] = np.eye(3)
    for i in range(3):
        fb[1, i, 0] = -(c[i, 1] * f[2] - c[i, 2] * f[1]) * dt
        fb[1, i, 1] = -(c[i, 2] * f[0] - c[i, 0] * f[2]) * dt
        fb[1, i, 2] = -(c[i, 0] * f[1] - c[i, 1] * f[0]) * dt
        fb[2, i] = -c[i] * dt
    full = np.empty((ekf.NE, ekf.NE))
    ekf._apply_f(fb, dt, np.eye(ekf.NE), full, ekf.NE)
    rows = np.empty((2, 1 + ekf.NE))
    if not ekf.specific_force_rows(st, k, rows):
        raise ValueError('ekf: the hover command is below the ground threshold '
                         '(ground_thrust_fraction): no airborne model to linearise')
    idx = np.array(STATES)
    F = full[np.ix_(idx, idx)]
    H = rows[:, 1:][:, idx]
    q = np.diag(np.array([k[ekf.K_QG]] * 2 + [k[ekf.K_QA]] * 2 + [k[ekf.K_QBG]] * 2) * dt)
    Fn, Qn = np.eye(NS), np.zeros((NS, NS))
    for _ in range(int(update_every)):
        Fn, Qn = F @ Fn, F @ Qn @ F.T + q
    return Fn, H, Qn, np.eye(NM) * k[ekf.K_RSF]


def design(config: EkfConfig | None = None, u_hover: np.ndarray | None = None,
           update_every: int = UPDATE_EVERY) -> SteadyGain:
    """The steady-state gain of the EKF at hover (module docstring); a :class:`SteadyGain`.

    ``update_every``: samples between two specific-force updates (the firmware's
    :data:`UPDATE_EVERY`; 1 is the EKF's own rate).
    """
    from scipy.linalg import solve_discrete_are

    config = config if config is not None else ekf.EkfConfig()
    if u_hover is None:
        raise ValueError('design: the hover command u_hover [F1 F2 F3 a1 a2 a3] is needed')
    u = np.asarray(u_hover, dtype=float).reshape(-1)
    if u.shape != (6,) or not np.all(np.isfinite(u)):
        raise ValueError(f'design: u_hover must be 6 finite numbers, got {u_hover!r}')
    if isinstance(update_every, bool) or int(update_every) != update_every or update_every < 1:
        raise ValueError(f'design: update_every must be a positive integer, got {update_every!r}')
    F, H, Qd, R = error_model(config, u, int(update_every))
    P = solve_discrete_are(F.T, H.T, Qd, R)
    P = 0.5 * (P + P.T)
    S = H @ P @ H.T + R
    K = np.linalg.solve(S, H @ P).T
    P_post = (np.eye(NS) - K @ H) @ P
    if not (np.all(np.isfinite(K)) and np.all(np.linalg.eigvalsh(P) > 0.0)):
        raise ValueError('design: no stabilising steady-state solution at this hover')
    return SteadyGain(K=K, P_prior=P, P_post=P_post, S=S, F=F, H=H, u_hover=u.copy(),
                      config=config, update_every=int(update_every))


def hover_command(controller_config: str | None = None, vehicle: str | None = None,
                  lqr_config: str | None = None) -> np.ndarray:
    """The hover command the controller flies: the LQR design's trim ``u0`` (``trt lqr``)."""
    from trt_control import lqr
    from trt_sim.params import load_params

    params = load_params(vehicle) if vehicle else load_params()
    cfg = lqr.load_config(lqr_config)
    _A, _B, u0 = lqr.plant(params, str(cfg.get('linearization', 'thesis_u2')))
    return np.asarray(u0, dtype=float)


def actuator_model(c: EkfConfig, dt: float) -> tuple[float, float, float, float]:
    """``(kf, alpha, servo_step, tilt)`` of the model the filter and the firmware's header use.

    ``kf = thrust_scale / mass_kg`` [1/kg]; ``alpha`` the motor lag per sample
    ``1 - exp(-dt / motor_time_constant_s)`` (1: no lag); ``servo_step`` the servo slew per
    sample [rad]; ``tilt`` the tilt limit [rad].
    """
    alpha = (1.0 - math.exp(-dt / c.motor_time_constant_s)
             if c.motor_time_constant_s > 0.0 else 1.0)
    return (c.thrust_scale / c.mass_kg, alpha, math.radians(c.servo_rate_deg_s) * dt,
            math.radians(c.tilt_limit_deg))


def firmware_constants(gain: SteadyGain) -> dict:
    """The constants of the firmware's header: name -> (value, unit and meaning).

    ValueError naming the parameter if one does not fit the firmware's integer formats
    (trt_core.h ``trt_ekf_t``).
    """
    c = gain.config
    dt = gain.dt
    kf, alpha, servo_step, tilt = actuator_model(c, dt)
    out = {
        'TRT_EKF_DT': (dt, 'IMU period [s] (ekf.imu_rate_hz)'),
        'TRT_EKF_KF': (kf, 'thrust_scale / mass_kg [1/kg]'),
        'TRT_EKF_DRAG_COEFF': (c.rotor_drag_coeff, 'rotor_drag_coeff [s/m]'),
        'TRT_EKF_MOTOR_ALPHA': (alpha, '1 - exp(-dt / motor_time_constant_s) [-]'),
        'TRT_EKF_SERVO_STEP_RAD': (servo_step, 'servo_rate_deg_s per sample [rad]'),
        'TRT_EKF_TILT_LIMIT_RAD': (tilt, 'tilt_limit_deg [rad]'),
        'TRT_EKF_THRUST_MAX_N': (c.thrust_max_n, 'thrust_max_n [N]'),
        'TRT_EKF_GROUND_N': (c.ground_thrust_fraction * G0 / kf,
                             'sum F_i below which on the ground: ground_thrust_fraction g / kf '
                             '[N]'),
        'TRT_EKF_GATE_X': (float(gain.gate[0]), 'innovation_gate sqrt(S_xx) [m/s^2]'),
        'TRT_EKF_GATE_Y': (float(gain.gate[1]), 'innovation_gate sqrt(S_yy) [m/s^2]'),
        'TRT_EKF_G': (G0, 'gravity [m/s^2]'),
    }
    checks = (
        ('ekf.thrust_max_n', c.thrust_max_n < 8.0, 'below 8 N (Q28)'),
        ('ekf.thrust_scale / ekf.mass_kg', kf < 8.0, 'below 8 1/kg (Q28)'),
        ('ekf.imu_rate_hz', c.imu_rate_hz > 256.0, 'above 256 Hz (the period in Q39)'),
        ('ekf.rotor_drag_coeff * thrust_scale / mass_kg', c.rotor_drag_coeff * kf < 0.0625,
         'below 0.0625 (Q35)'),
        ('ekf.motor_time_constant_s', alpha < 0.5, 'at least dt / ln 2 (the lag in Q32)'),
        ('ekf.innovation_gate', float(np.max(gain.gate)) < 2.0,
         'small enough for a gate below 2 m/s^2 (Q30 innovations)'),
        ('the attitude gain', float(np.max(np.abs(gain.K[0:2]))) < 0.25, 'below 0.25 (Q34)'),
        ('the velocity gain', float(np.max(np.abs(gain.K[2:4]))) < 8.0, 'below 8 (Q28)'),
        ('the gyro bias gain', float(np.max(np.abs(gain.K[4:6]))) < 0.125, 'below 0.125 (Q34)'),
    )
    for name, ok, what in checks:
        if not ok:
            raise ValueError(f"{name}: must be {what} for the firmware's integer formats")
    return out


# ---------------------------------------------------------------------- the filter
def sin_firmware(a: float | np.ndarray) -> float | np.ndarray:
    """``a - a^3 / 6``: the firmware's sine of a tilt [rad] (error <= a^5 / 120)."""
    return a - a * a * a / 6.0


def dcm(q: np.ndarray) -> np.ndarray:
    """``C_b^n`` of a unit quaternion ``[w, x, y, z]`` (the EKF's ``dcm_k``)."""
    c = np.empty((3, 3))
    ekf.dcm_k(np.asarray(q, dtype=float), c)
    return c


class SteadyStateEkf:
    """The filter of the module docstring (float64), with the EKF's node interface."""

    def __init__(self, gain: SteadyGain) -> None:
        self.gain = gain
        c = gain.config
        self.config = c
        self.dt = gain.dt
        self.kf, self.alpha, self.servo_step, self.tilt = actuator_model(c, self.dt)
        self.ground = c.ground_thrust_fraction * G0
        self.gate = gain.gate
        self.K = gain.K
        self.st = np.zeros(ekf.N_ST)
        self.P = np.zeros((ekf.NE, ekf.NE))
        idx = np.array(STATES)
        self.P[np.ix_(idx, idx)] = gain.P_post
        self.x = self.st[0:ekf.NX]
        self.rates = self.st[ekf.S_RATES:ekf.S_RATES + 3]
        self.act = np.zeros(6)
        self.cmd = np.zeros(6)
        self.reset()

    def reset(self) -> None:
        """Start-up state: uncalibrated, counters zeroed, actuators at rest."""
        self.st[:] = 0.0
        self.st[ekf.X_Q] = 1.0
        self.act[:] = 0.0
        self.cmd[:] = 0.0
        self.calibrated = False
        self.t_ns = None
        self.t_cmd_ns = None
        self._cal_w, self._cal_a, self._n = np.zeros(3), np.zeros(3), 0
        self._rejected = {'command': 0, 'baro': 0, 'mag': 0}
        self.gated = 0
        self._phase_reset()

    def _phase_reset(self) -> None:
        """The 100 Hz schedule back to its start (the calibration's end)."""
        self.phase = 0
        self.airborne = self._have_r = False
        self._as = np.zeros(3)
        self._ht = np.zeros(2)
        self._gd = 0.0
        self._r = np.zeros(2)

    # read-outs (views and the EKF's names)
    @property
    def q(self) -> np.ndarray:
        """Attitude quaternion ``[w, x, y, z]`` body to world (a view)."""
        return self.x[ekf.X_Q:ekf.X_Q + 4]

    @property
    def velocity(self) -> np.ndarray:
        """World velocity [m/s] (3,); z is not estimated (0)."""
        return self.x[ekf.X_V:ekf.X_V + 3]

    @property
    def position(self) -> np.ndarray:
        """World position [m] (3,): not estimated (NaN)."""
        return np.full(3, math.nan)

    def std(self) -> np.ndarray:
        """Standard deviations of the EKF's error state (NE,): the steady-state ones.

        NaN for the states this filter does not have.
        """
        sd = np.full(ekf.NE, math.nan)
        sd[list(STATES)] = np.sqrt(np.diag(self.gain.P_post))
        return sd

    @property
    def gyro_bias(self) -> np.ndarray:
        """Gyro bias [rad/s] (3,)."""
        return self.x[ekf.X_BG:ekf.X_BG + 3]

    @property
    def accel_bias(self) -> np.ndarray:
        """Accelerometer bias [m/s^2] (3,) (the calibration's)."""
        return self.x[ekf.X_BA:ekf.X_BA + 3]

    @property
    def valid(self) -> bool:
        """True once calibrated."""
        return self.calibrated

    @property
    def resets(self) -> int:
        """Always 0: a constant gain has no covariance to break."""
        return 0

    @property
    def dropped_samples(self) -> int:
        """IMU samples rejected so far."""
        return int(self.st[ekf.S_REJ_IMU])

    def euler(self) -> np.ndarray:
        """Euler angles ``[phi, theta, psi]`` [rad] (thesis eq. 3.2)."""
        return euler_from_quat(self.q)

    # inputs
    def sample_valid(self, sample: np.ndarray) -> bool:
        """True if an IMU sample (6,) is finite and within the sensor ranges."""
        s = np.asarray(sample, dtype=float)
        return bool(np.all(np.abs(s[:3]) <= self.config.gyro_range_rad_s)
                    and np.all(np.abs(s[3:6]) <= self.config.acc_range_m_s2))

    @staticmethod
    def command_valid(u: np.ndarray) -> bool:
        """True if a command (6,) is finite with no negative thrust."""
        u = np.asarray(u, dtype=float)
        return bool(np.all(np.isfinite(u)) and np.all(u[:3] >= 0.0))

    baro_valid = staticmethod(ekf.ThrustDragEkf.baro_valid)
    mag_valid = staticmethod(ekf.ThrustDragEkf.mag_valid)

    def count_rejected_imu(self) -> None:
        """Count an IMU sample a caller rejected."""
        self.st[ekf.S_REJ_IMU] += 1

    def count_rejected(self, stream: str) -> None:
        """Count a ``'command'``, ``'baro'`` or ``'mag'`` sample a caller rejected."""
        self._rejected[stream] += 1

    @property
    def rejected(self) -> dict:
        """Samples rejected: imu, command, baro, mag."""
        return {'imu': self.dropped_samples, **self._rejected}

    def take_command(self, t_ns: int, u: np.ndarray) -> bool:
        """The command sent ``[F1 F2 F3 a1 a2 a3]`` [N, rad]: drives the actuator model."""
        if (self.t_cmd_ns is not None and t_ns < self.t_cmd_ns) or not self.command_valid(u):
            self._rejected['command'] += 1
            return False
        self.t_cmd_ns = t_ns
        self.cmd[:] = u
        return True

    command = take_command

    def baro(self, t_ns: int, z: float) -> bool:
        """Not fused (the firmware has no barometer): False."""
        return False

    def take_mag(self, t_ns: int, m: np.ndarray) -> bool:
        """Not fused (the firmware has no magnetometer): False."""
        return False

    mag = take_mag

    def imu(self, t_ns: int, sample: Sequence[float] | np.ndarray) -> bool:
        """:meth:`step` for any sequence."""
        s = np.asarray(sample, dtype=float).reshape(-1)
        if s.shape != (6,):
            self.st[ekf.S_REJ_IMU] += 1
            return False
        return self.step(int(t_ns), s)

    def step(self, t_ns: int, s: np.ndarray) -> bool:
        """One IMU sample ``[gyro rad/s, accel m/s^2]``; True when there is an estimate."""
        if (self.t_ns is not None and t_ns <= self.t_ns) or not self.sample_valid(s):
            self.st[ekf.S_REJ_IMU] += 1
            return False
        self.t_ns = t_ns
        if not self.calibrated:
            return self._calibrate(s)
        self.update(s[:3], s[3:6])
        return True

    def _calibrate(self, s: np.ndarray) -> bool:
        c = self.config
        self._cal_w += s[:3]
        self._cal_a += s[3:6]
        self._n += 1
        if self._n < c.calibrate_samples:
            return False
        q0 = quat_from_euler(*np.radians(c.initial_attitude_deg))
        self.q[:] = q0
        self.gyro_bias[:] = self._cal_w / self._n
        self.accel_bias[:] = self._cal_a / self._n - dcm(q0).T @ np.array([0.0, 0.0, G0])
        self.velocity[:] = 0.0
        self.rates[:] = s[:3] - self.gyro_bias
        self._phase_reset()
        self.calibrated = True
        self.st[ekf.S_CALIBRATED] = 1.0
        self.st[ekf.S_VALID] = 1.0
        return True

    def update(self, w: np.ndarray, a: np.ndarray) -> None:
        """The per-sample step of the module docstring (calibrated, valid sample)."""
        dt, act, cmd = self.dt, self.act, self.cmd
        wc = w - self.gyro_bias
        self.rates[:] = wc
        t = wc * dt * 0.5
        ac = a - self.accel_bias
        self._as += ac
        fmax = self.config.thrust_max_n
        for i in range(3):
            act[i] += self.alpha * (min(max(cmd[i], 0.0), fmax) - act[i])
            d = min(max(cmd[3 + i], -self.tilt), self.tilt) - act[3 + i]
            act[3 + i] += min(max(d, -self.servo_step), self.servo_step)
        v = self.velocity
        if self.phase == 0:
            C = dcm(self.q)
            f = C @ self._as
            v[0] += f[0] * dt
            v[1] += f[1] * dt
            self._as[:] = 0.0
            self._have_r = self.airborne
            if self.airborne:
                vb0 = C[0, 0] * v[0] + C[1, 0] * v[1]
                vb1 = C[0, 1] * v[0] + C[1, 1] * v[1]
                r = np.array([ac[0] - self._ht[0] - self._gd * vb0,
                              ac[1] - self._ht[1] - self._gd * vb1])
                for j in range(NM):
                    if abs(r[j]) > self.gate[j]:
                        r[j] = 0.0
                        self.gated += 1
                self._r = r
            else:
                v[0] = v[1] = 0.0
            self.phase = 1
        elif self.phase == 1:
            if self._have_r:
                dx = self.K @ self._r
                t[0] += 0.5 * dx[0]
                t[1] += 0.5 * dx[1]
                v[0] += dx[2]
                v[1] += dx[3]
                self.gyro_bias[0] += dx[4]
                self.gyro_bias[1] += dx[5]
            self.phase = 2
        else:
            total = act[0] + act[1] + act[2]
            self.airborne = self.kf * total >= self.ground
            s = sin_firmware(act[3:6])
            self._ht = self.kf * np.array([act[0] * s[0] + act[1] * s[1], -act[2] * s[2]])
            self._gd = -self.config.rotor_drag_coeff * self.kf * total
            self.phase = 0
        q = self.q.copy()
        n = q + np.array([-q[1] * t[0] - q[2] * t[1] - q[3] * t[2],
                          q[0] * t[0] + q[2] * t[2] - q[3] * t[1],
                          q[0] * t[1] - q[1] * t[2] + q[3] * t[0],
                          q[0] * t[2] + q[1] * t[1] - q[2] * t[0]])
        self.q[:] = n / np.linalg.norm(n)


def filter_from_config(cfg: dict | str | None = None,
                       u_hover: np.ndarray | None = None) -> SteadyStateEkf:
    """:class:`SteadyStateEkf` from controller.yaml's ``ekf`` section at the hover trim."""
    config = ekf.ekf_config_from(cfg)
    return SteadyStateEkf(design(config, hover_command() if u_hover is None else u_hover))
