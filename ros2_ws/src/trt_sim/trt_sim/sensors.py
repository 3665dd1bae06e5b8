"""Sensor models of the MultiWii Mega board (thesis sec. 2.2): MPU6050, HMC5883L, MS5611.

All noise comes from one seeded ``numpy.random.Generator`` per model, so a run is reproducible.
``ideal=True`` turns off noise, bias, clipping and quantisation: the outputs are then the truth.

- MPU6050 gyro: ``w_m = q(clip(w + b_g + n_g))``, ``n_g ~ N(0, (N_g / sqrt(dt))^2)`` with ``N_g``
  the noise density (rad/s/sqrt(Hz)) and ``dt`` the sample period; ``b_g`` a turn-on bias
  (``N(0, bias_std^2)``) plus a random walk ``b_{k+1} = b_k + sigma_w sqrt(dt) n``.
- MPU6050 accelerometer: specific force in body axes ``C_n^b (a - [0 0 -g])`` (m/s^2), same
  noise, bias, range and quantisation structure.
- HMC5883L: ``m = q(clip(C_n^b B_world + n))`` in T.
- MS5611: ISA pressure ``p = p0 (1 - L h / T0)^(g0 M / (R L))`` of the altitude above sea level,
  plus noise, quantised, in Pa; ``altitude_from_pressure`` inverts it.
"""
import math

import numpy as np

from .jit import njit
from .params import default_params
from .rotations import rotate_to_body, rotate_to_body_k

G0 = 9.80665            # m/s^2, standard gravity (ISA)
M_AIR = 0.0289644       # kg/mol, molar mass of dry air
R_GAS = 8.3144598       # J/(mol K)


def specific_force(quat, accel_world, g):
    """Specific force (3,) in body axes, m/s^2: ``C_n^b (a_world + [0 0 g])`` (world z up)."""
    ax, ay, az = np.asarray(accel_world, float).tolist()
    return np.array(rotate_to_body(np.asarray(quat, float).tolist(), (ax, ay, az + g)))


def _quantise(v, lsb, full_scale):
    """Clip ``v`` to +-full_scale and round to multiples of ``lsb`` (array form).

    The models use :func:`_quantise_float`; this is the reference test_sensors.py holds it to.
    """
    return np.round(np.clip(v, -full_scale, full_scale) / lsb) * lsb


def _quantise_float(v, lsb, full_scale):
    """``_quantise`` of one float, bit for bit (NaN passes, halves to even, a zero's sign kept).

    The sensor models run per sample on three values, where numpy's per-call cost would be
    most of the time.
    """
    if v != v:
        return v
    v = -full_scale if v < -full_scale else (full_scale if v > full_scale else v)
    r = round(v / lsb)
    return r * lsb if r else 0.0 * v


class Mpu6050:
    """MPU6050 gyro + accelerometer with noise density, bias, bias random walk, range, LSB."""

    def __init__(self, params=None, seed=0, ideal=False):
        self.cfg = (params if params is not None else default_params()).sensors.imu
        self.ideal = ideal
        self.rng = np.random.default_rng(seed)
        c = self.cfg
        self._bias = np.zeros(6)        # gyro bias [rad/s] (3), accel bias [m/s^2] (3)
        if not ideal:
            self._bias[:3] = self.rng.normal(0.0, c.gyro_bias_std, 3)
            self._bias[3:] = self.rng.normal(0.0, c.accel_bias_std, 3)
        self._coef = np.array([c.gyro_bias_walk, c.accel_bias_walk, c.gyro_noise_density,
                               c.accel_noise_density, c.gyro_lsb, c.gyro_range, c.accel_lsb,
                               c.accel_range])
        self._out = np.zeros(6)
        # Load (or compile) the numba kernels now, on scratch arrays (no noise drawn).
        x0 = np.zeros(13)
        x0[6] = 1.0
        imu_state_kernel(x0, np.zeros(3), 9.81, np.zeros(6), np.zeros(12), self._coef, 0.01,
                         np.zeros(6))

    @property
    def gyro_bias(self):
        """Current gyro bias (3,) in rad/s (turn-on bias plus its random walk so far)."""
        return self._bias[:3].copy()

    @property
    def accel_bias(self):
        """Current accelerometer bias (3,) in m/s^2."""
        return self._bias[3:].copy()

    def measure(self, omega_body, specific_force_body, dt):
        """Return ``(gyro rad/s (3,), accel m/s^2 (3,))`` for one sample of period ``dt`` s.

        Per axis, in this order (the module docstring's model): bias walk ``b += sigma_w
        sqrt(dt) n``, reading ``w + b + N / sqrt(dt) n``, clip and quantise, in one numba
        call (:func:`imu_kernel`; test_sensors.py holds it bit-identical to the array form).
        """
        w = np.asarray(omega_body, float)
        a = np.asarray(specific_force_body, float)
        out = self._out
        if self.ideal:
            out[:3], out[3:] = w, a
        else:
            # One draw of 12 normals is the same stream as four draws of 3, in this order:
            # gyro bias walk, accel bias walk, gyro noise, accel noise.
            imu_kernel(w, a, self._bias, self.rng.standard_normal(12), self._coef, float(dt),
                       out)
        return out[:3].copy(), out[3:].copy()

    def measure_state(self, x, accel_world, g, dt):
        """:meth:`measure` of a simulator state ``x`` (13,) and world acceleration (3,) [m/s^2].

        The specific force ``C_n^b (a + [0 0 g])`` (:func:`specific_force`, bit for bit) and the
        body rates ``x[10:13]`` go straight to the kernel (what the plant calls each period).
        The two arrays returned are views of one (6,) array that the next sample overwrites.
        """
        out = self._out
        if self.ideal:
            out[:3] = x[10:13]
            out[3:] = specific_force(x[6:10], accel_world, g)
            return out[:3], out[3:]
        imu_state_kernel(x, accel_world, g, self._bias, self.rng.standard_normal(12),
                         self._coef, float(dt), out)
        return out[:3], out[3:]


_quantise_k = njit(cache=True)(_quantise_float)     # the same function in numba (IMU kernel)


@njit(cache=True)
def imu_kernel(w, a, bias, n, coef, dt, out):
    """The arithmetic of :meth:`Mpu6050.measure`: ``bias`` (6,) walks in place, ``out`` (6,).

    ``n``: 12 standard normals (gyro walk, accel walk, gyro noise, accel noise); ``coef``: bias
    walks, noise densities, gyro LSB and range, accel LSB and range.
    """
    sq = math.sqrt(dt)
    kg, ka = coef[0] * sq, coef[1] * sq
    ng, na = coef[2] / sq, coef[3] / sq
    for i in range(3):
        bias[i] = bias[i] + kg * n[i]
        bias[3 + i] = bias[3 + i] + ka * n[3 + i]
    for i in range(3):
        out[i] = _quantise_k(w[i] + bias[i] + ng * n[6 + i], coef[4], coef[5])
        out[3 + i] = _quantise_k(a[i] + bias[3 + i] + na * n[9 + i], coef[6], coef[7])


@njit(cache=True)
def imu_state_kernel(x, accel, g, bias, n, coef, dt, out):
    """:func:`imu_kernel` of a simulator state (rates ``x[10:13]``, specific force from q)."""
    sf = np.empty(3)
    rotate_to_body_k(x[6:10], accel[0], accel[1], accel[2] + g, sf)
    imu_kernel(x[10:13], sf, bias, n, coef, dt, out)


class Hmc5883l:
    """HMC5883L magnetometer: earth field (world, T) rotated into the body frame, with noise."""

    def __init__(self, params=None, seed=1, ideal=False):
        self.cfg = (params if params is not None else default_params()).sensors.mag
        self.ideal = ideal
        self.rng = np.random.default_rng(seed)
        self._field = np.asarray(self.cfg.earth_field, float).tolist()   # T, world

    def measure(self, quat):
        """Return the field (3,) in T, body axes, for attitude ``quat`` ([w x y z] body->world)."""
        c = self.cfg
        m = rotate_to_body(np.asarray(quat, float).tolist(), self._field)
        if self.ideal:
            return np.array(m)
        n = self.rng.standard_normal(3).tolist()
        return np.array([_quantise_float(m[i] + c.noise_std * n[i], c.lsb, c.range)
                         for i in range(3)])


def pressure_from_altitude(h, baro_params=None):
    """ISA pressure (Pa) at altitude ``h`` m above sea level (troposphere)."""
    b = baro_params if baro_params is not None else default_params().sensors.baro
    expo = G0 * M_AIR / (R_GAS * b.lapse_rate)
    if not isinstance(h, float):      # arrays; a float stays a float (per-sample in Ms5611)
        h = np.asarray(h, float)
    return b.sea_level_pressure * (1.0 - b.lapse_rate * h / b.sea_level_temperature) ** expo


def altitude_from_pressure(pressure, baro_params=None):
    """ISA altitude (m above sea level) of ``pressure`` Pa; inverse of pressure_from_altitude."""
    b = baro_params if baro_params is not None else default_params().sensors.baro
    expo = G0 * M_AIR / (R_GAS * b.lapse_rate)
    ratio = (np.asarray(pressure, float) / b.sea_level_pressure) ** (1.0 / expo)
    return b.sea_level_temperature / b.lapse_rate * (1.0 - ratio)


class Ms5611:
    """MS5611 barometer: ISA pressure of world z (plus ground altitude), noise, LSB, in Pa."""

    def __init__(self, params=None, seed=2, ideal=False):
        self.cfg = (params if params is not None else default_params()).sensors.baro
        self.ideal = ideal
        self.rng = np.random.default_rng(seed)

    def measure(self, z_world):
        """Return the pressure in Pa at world height ``z_world`` m."""
        c = self.cfg
        p = pressure_from_altitude(float(c.ground_altitude + z_world), c)
        if self.ideal:
            return p
        p += c.noise_std * float(self.rng.standard_normal())
        return float(round(p / c.lsb) * c.lsb)

    def altitude(self, pressure):
        """World height (m) from a pressure reading (Pa), the inverse of ``measure``."""
        return float(altitude_from_pressure(pressure, self.cfg)) - self.cfg.ground_altitude


class SensorSuite:
    """IMU, magnetometer and barometer sampling a ``Simulator``; one seed for all three."""

    def __init__(self, params=None, seed=0, ideal=False):
        p = params if params is not None else default_params()
        ss = np.random.SeedSequence(seed)
        s_imu, s_mag, s_baro = ss.spawn(3)
        self.imu = Mpu6050(p, np.random.default_rng(s_imu), ideal)
        self.mag = Hmc5883l(p, np.random.default_rng(s_mag), ideal)
        self.baro = Ms5611(p, np.random.default_rng(s_baro), ideal)

    def sample(self, sim, dt):
        """Return a dict of readings from simulator ``sim`` for sample period ``dt`` s.

        Keys: ``gyro`` rad/s, ``accel`` m/s^2 (body), ``mag`` T (body), ``pressure`` Pa,
        ``baro_altitude`` m (world z from the pressure).
        """
        gyro, accel = self.imu.measure(sim.omega, sim.specific_force_body, dt)
        pressure = self.baro.measure(sim.position[2])
        return {'gyro': gyro, 'accel': accel, 'mag': self.mag.measure(sim.quaternion),
                'pressure': pressure, 'baro_altitude': self.baro.altitude(pressure)}
