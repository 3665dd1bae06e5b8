"""Sensor models of the MultiWii Mega board (thesis sec. 2.2): MPU6050, HMC5883L, MS5611.

All noise comes from one seeded ``numpy.random.Generator`` per model, so a run is reproducible
(drawn in blocks, :class:`NormalStream`: the same values in the same order as draws per sample).
``ideal=True`` turns off noise, bias, clipping and quantisation: the outputs are then the truth.
The arithmetic of each model is one numba kernel, which the plant calls for all three at once
(:meth:`SensorSuite.sample_state`, one call per control period).

- MPU6050 gyro: ``w_m = q(clip(w + b_g + n_g))``, ``n_g ~ N(0, (N_g / sqrt(dt))^2)`` with ``N_g``
  the noise density (rad/s/sqrt(Hz)) and ``dt`` the sample period; ``b_g`` a turn-on bias
  (``N(0, bias_std^2)``) plus a random walk ``b_{k+1} = b_k + sigma_w sqrt(dt) n``.
- MPU6050 accelerometer: specific force in body axes ``C_n^b (a - [0 0 -g])`` (m/s^2), same
  noise, bias, range and quantisation structure.
- HMC5883L: ``m = q(clip(C_n^b B_world + n))`` in T.
- MS5611: ISA pressure ``p = p0 (1 - L h / T0)^(g0 M / (R L))`` of the altitude above sea level,
  plus noise, quantised, in Pa; ``altitude_from_pressure`` inverts it.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from trt_common.constants import G0, isa_altitude, isa_exponent, isa_pressure
from trt_common.jit import njit

from .params import default_params
from .rotations import rotate_to_body, rotate_to_body_k

if TYPE_CHECKING:
    from collections.abc import Sequence

    from trt_sim.params import BaroParams, VehicleParams
    from trt_sim.simulator import Simulator

#: Bits of a plant period's ``due`` (``PlantCore.sample_period``): the streams with a sample at
#: that period. :meth:`SensorSuite.sample_state` reads the first three; ground truth is the last.
DUE_IMU, DUE_MAG, DUE_BARO, DUE_TRUTH = 1, 2, 4, 8
_NO_NOISE = np.zeros(0)


class NormalStream:
    """The standard normals of one generator, drawn ``block`` at a time and handed out in order.

    ``take(n)`` returns the next ``n`` values of the generator's stream: the values that
    ``rng.standard_normal(n)`` calls in the same order would give (numpy fills an array one
    value after the other, so one draw of 1,200 is 100 draws of 12), for a fraction of the cost
    of a draw per sample (about 3 us here, a tenth of a plant period's sensor work). The view
    returned is valid until the next ``take``. Nothing else may draw from ``rng`` meanwhile.
    """

    def __init__(self, rng: np.random.Generator, block: int = 1200) -> None:
        self.rng = rng
        self._block = int(block)
        self._buf = _NO_NOISE
        self._pos = 0

    def take(self, n: int) -> np.ndarray:
        """The next ``n`` standard normals (a view of the block)."""
        pos = self._pos
        if pos + n > len(self._buf):
            fresh = self.rng.standard_normal(max(self._block, n))
            self._buf = np.concatenate((self._buf[pos:], fresh))    # the leftover comes first
            pos = 0
        self._pos = pos + n
        return self._buf[pos:pos + n]


def specific_force(quat: Sequence[float], accel_world: Sequence[float], g: float) -> np.ndarray:
    """Specific force (3,) in body axes, m/s^2: ``C_n^b (a_world + [0 0 g])`` (world z up)."""
    ax, ay, az = np.asarray(accel_world, float).tolist()
    return np.array(rotate_to_body(np.asarray(quat, float).tolist(), (ax, ay, az + g)))


def _quantise(v: np.ndarray, lsb: float, full_scale: float) -> np.ndarray:
    """Clip ``v`` to +-full_scale and round to multiples of ``lsb`` (array form).

    The models use :func:`_quantise_float`; this is the reference test_sensors.py holds it to.
    """
    return np.round(np.clip(v, -full_scale, full_scale) / lsb) * lsb


def _quantise_float(v: float, lsb: float, full_scale: float) -> float:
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

    def __init__(self, params: VehicleParams | None = None, seed: int = 0,
                 ideal: bool = False) -> None:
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
        self._normals = NormalStream(self.rng)     # after the turn-on bias: the same stream
        self._out = np.zeros(6)
        # Load (or compile) the numba kernels now, on scratch arrays (no noise drawn).
        x0 = np.zeros(13)
        x0[6] = 1.0
        imu_state_kernel(x0, np.zeros(3), G0, np.zeros(6), np.zeros(12), self._coef, 0.01,
                         np.zeros(6))

    @property
    def gyro_bias(self) -> np.ndarray:
        """Current gyro bias (3,) in rad/s (turn-on bias plus its random walk so far)."""
        return self._bias[:3].copy()

    @property
    def accel_bias(self) -> np.ndarray:
        """Current accelerometer bias (3,) in m/s^2."""
        return self._bias[3:].copy()

    def measure(self, omega_body: np.ndarray, specific_force_body: np.ndarray,
                dt: float) -> tuple[np.ndarray, np.ndarray]:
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
            # 12 normals of the stream, in this order: gyro bias walk, accel bias walk, gyro
            # noise, accel noise.
            imu_kernel(w, a, self._bias, self._normals.take(12), self._coef, float(dt), out)
        return out[:3].copy(), out[3:].copy()

    def measure_state(self, x: np.ndarray, accel_world: np.ndarray, g: float,
                      dt: float) -> tuple[np.ndarray, np.ndarray]:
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
        imu_state_kernel(x, accel_world, g, self._bias, self._normals.take(12), self._coef,
                         float(dt), out)
        return out[:3], out[3:]


_quantise_k = njit(cache=True)(_quantise_float)     # the same function in numba (IMU kernel)


@njit(cache=True)
def imu_kernel(w: np.ndarray, a: np.ndarray, bias: np.ndarray, n: np.ndarray, coef: np.ndarray,
               dt: float, out: np.ndarray) -> None:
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
def imu_state_kernel(x: np.ndarray, accel: np.ndarray, g: float, bias: np.ndarray, n: np.ndarray,
                     coef: np.ndarray, dt: float, out: np.ndarray) -> None:
    """:func:`imu_kernel` of a simulator state (rates ``x[10:13]``, specific force from q)."""
    sf = np.empty(3)
    rotate_to_body_k(x[6:10], accel[0], accel[1], accel[2] + g, sf)
    imu_kernel(x[10:13], sf, bias, n, coef, dt, out)


class Hmc5883l:
    """HMC5883L magnetometer: earth field (world, T) rotated into the body frame, with noise."""

    def __init__(self, params: VehicleParams | None = None, seed: int = 1,
                 ideal: bool = False) -> None:
        self.cfg = (params if params is not None else default_params()).sensors.mag
        self.ideal = ideal
        self.rng = np.random.default_rng(seed)
        self._normals = NormalStream(self.rng)
        c = self.cfg
        self._coef = np.array([*np.asarray(c.earth_field, float).tolist(), c.noise_std, c.lsb,
                               c.range])
        mag_kernel(np.array([1.0, 0.0, 0.0, 0.0]), self._coef, _NO_NOISE, np.empty(3))  # load

    def measure(self, quat: Sequence[float]) -> np.ndarray:
        """Return the field (3,) in T, body axes, for attitude ``quat`` ([w x y z] body->world)."""
        out = np.empty(3)
        mag_kernel(np.asarray(quat, float), self._coef,
                   _NO_NOISE if self.ideal else self._normals.take(3), out)
        return out


@njit(cache=True)
def mag_kernel(q: np.ndarray, coef: np.ndarray, n: np.ndarray, out: np.ndarray) -> None:
    """The arithmetic of :meth:`Hmc5883l.measure` into ``out`` (3,) [T].

    ``coef``: earth field (3, world, T), noise std [T], LSB [T], range [T]; ``n``: 3 standard
    normals, or none for the ideal sensor (the rotated field itself).
    """
    rotate_to_body_k(q, coef[0], coef[1], coef[2], out)
    if len(n):
        for i in range(3):
            out[i] = _quantise_k(out[i] + coef[3] * n[i], coef[4], coef[5])


def pressure_from_altitude(h: float | np.ndarray,
                           baro_params: BaroParams | None = None) -> float | np.ndarray:
    """ISA pressure (Pa) at altitude ``h`` m above sea level, with the barometer's sea level."""
    b = baro_params if baro_params is not None else default_params().sensors.baro
    return isa_pressure(h, b.sea_level_pressure, b.sea_level_temperature, b.lapse_rate)


def altitude_from_pressure(pressure: float, baro_params: BaroParams | None = None) -> float:
    """ISA altitude (m above sea level) of ``pressure`` Pa; inverse of pressure_from_altitude.

    A float gives a float, in scalar arithmetic (the altitude inputs of the controller and
    the mapper call it per barometer sample); arrays give arrays.
    """
    b = baro_params if baro_params is not None else default_params().sensors.baro
    return isa_altitude(pressure, b.sea_level_pressure, b.sea_level_temperature, b.lapse_rate)


class Ms5611:
    """MS5611 barometer: ISA pressure of world z (plus ground altitude), noise, LSB, in Pa."""

    def __init__(self, params: VehicleParams | None = None, seed: int = 2,
                 ideal: bool = False) -> None:
        self.cfg = (params if params is not None else default_params()).sensors.baro
        self.ideal = ideal
        self.rng = np.random.default_rng(seed)
        self._normals = NormalStream(self.rng)
        c = self.cfg
        self._coef = np.array([c.ground_altitude, c.sea_level_pressure, c.lapse_rate,
                               c.sea_level_temperature, isa_exponent(c.lapse_rate),
                               c.noise_std, c.lsb])
        baro_kernel(0.0, self._coef, _NO_NOISE)          # load (or compile) the kernel now

    def measure(self, z_world: float) -> float:
        """Return the pressure in Pa at world height ``z_world`` m."""
        return baro_kernel(float(z_world), self._coef,
                           _NO_NOISE if self.ideal else self._normals.take(1))

    def altitude(self, pressure: float) -> float:
        """World height (m) from a pressure reading (Pa), the inverse of ``measure``."""
        return float(altitude_from_pressure(pressure, self.cfg)) - self.cfg.ground_altitude


@njit(cache=True)
def baro_kernel(z: float, coef: np.ndarray, n: np.ndarray) -> float:
    """The arithmetic of :meth:`Ms5611.measure` [Pa]: :func:`pressure_from_altitude`, bit for bit.

    ``coef``: ground altitude [m], ISA p0 [Pa], lapse rate [K/m], T0 [K], the ISA exponent,
    noise std [Pa], LSB [Pa]; ``n``: one standard normal, or none for the ideal sensor.
    """
    p = coef[1] * (1.0 - coef[2] * (coef[0] + z) / coef[3]) ** coef[4]
    if not len(n):
        return p
    p += coef[5] * n[0]
    if not math.isfinite(p):
        return p                               # (numba's round of NaN or Inf is undefined)
    return round(p / coef[6]) * coef[6]


class SensorSuite:
    """IMU, magnetometer and barometer sampling a ``Simulator``; one seed for all three."""

    def __init__(self, params: VehicleParams | None = None, seed: int = 0,
                 ideal: bool = False) -> None:
        p = params if params is not None else default_params()
        ss = np.random.SeedSequence(seed)
        s_imu, s_mag, s_baro = ss.spawn(3)
        self.imu = Mpu6050(p, np.random.default_rng(s_imu), ideal)
        self.mag = Hmc5883l(p, np.random.default_rng(s_mag), ideal)
        self.baro = Ms5611(p, np.random.default_rng(s_baro), ideal)

        self._coef = np.concatenate((self.imu._coef, self.mag._coef, self.baro._coef))
        self.out = np.zeros(10)
        x0 = np.zeros(13)
        x0[6] = 1.0
        self.sample_state(x0, np.zeros(3), G0, 0, 0.01)    # load the kernel (nothing due)

    def variances(self, imu_dt: float) -> dict[str, float]:
        """Measurement variances of the three models, for the messages' covariance fields.

        Per axis: white noise plus quantisation (``lsb^2 / 12``). Gyro and accelerometer
        ``(N / sqrt(dt))^2 + lsb^2 / 12`` for the IMU sample period ``imu_dt`` [s]
        [(rad/s)^2, (m/s^2)^2]; magnetometer ``noise_std^2 + lsb^2 / 12`` [T^2]; barometer the
        same [Pa^2]. The turn-on bias and its walk are not in them (a consumer that
        estimates the bias, as the estimator does, wants the noise). Ideal sensors: 0.
        Returns ``{'gyro', 'accel', 'mag', 'baro'}``.
        """
        def var(noise: float, lsb: float, ideal: bool) -> float:
            return 0.0 if ideal else float(noise) ** 2 + float(lsb) ** 2 / 12.0

        imu, mag, baro = self.imu.cfg, self.mag.cfg, self.baro.cfg
        root = math.sqrt(float(imu_dt))
        return {'gyro': var(imu.gyro_noise_density / root, imu.gyro_lsb, self.imu.ideal),
                'accel': var(imu.accel_noise_density / root, imu.accel_lsb, self.imu.ideal),
                'mag': var(mag.noise_std, mag.lsb, self.mag.ideal),
                'baro': var(baro.noise_std, baro.lsb, self.baro.ideal)}

    def sample(self, sim: Simulator, dt: float) -> dict:
        """Return a dict of readings from simulator ``sim`` for sample period ``dt`` s.

        Keys: ``gyro`` rad/s, ``accel`` m/s^2 (body), ``mag`` T (body), ``pressure`` Pa,
        ``baro_altitude`` m (world z from the pressure).
        """
        gyro, accel = self.imu.measure(sim.omega, sim.specific_force_body, dt)
        pressure = self.baro.measure(sim.position[2])
        return {'gyro': gyro, 'accel': accel, 'mag': self.mag.measure(sim.quaternion),
                'pressure': pressure, 'baro_altitude': self.baro.altitude(pressure)}

    def sample_state(self, x: np.ndarray, accel_world: np.ndarray, g: float, due: int,
                     dt: float) -> np.ndarray:
        """The models due this period, of a simulator state, in one numba call (the plant's).

        ``x`` (13,) state, ``accel_world`` (3,) [m/s^2], ``g`` [m/s^2], ``due`` bits of
        ``DUE_IMU | DUE_MAG | DUE_BARO``, ``dt`` the IMU sample period [s]. Returns
        ``out`` (10,): gyro [rad/s] (3), accel [m/s^2] (3), field [T] (3), pressure [Pa],
        each the value of ``measure_state`` / ``measure`` for the same state and stream
        (entries of models not due keep their last value). The array is reused.
        """
        imu, mag, baro = self.imu, self.mag, self.baro
        n_imu = imu._normals.take(12) if due & DUE_IMU and not imu.ideal else _NO_NOISE
        n_mag = mag._normals.take(3) if due & DUE_MAG and not mag.ideal else _NO_NOISE
        n_baro = baro._normals.take(1) if due & DUE_BARO and not baro.ideal else _NO_NOISE
        suite_kernel(x, accel_world, float(g), float(dt), due, imu._bias, n_imu, n_mag, n_baro,
                     self._coef, self.out)
        return self.out


@njit(cache=True)
def suite_kernel(x: np.ndarray, accel: np.ndarray, g: float, dt: float, due: int, bias: np.ndarray,
                 n_imu: np.ndarray, n_mag: np.ndarray, n_baro: np.ndarray, coef: np.ndarray,
                 out: np.ndarray) -> None:
    """The kernel of :meth:`SensorSuite.sample_state` (no noise given: that model is ideal).

    ``coef``: the IMU's 8 coefficients, the magnetometer's 6, the barometer's 7.
    """
    if due & DUE_IMU:
        if len(n_imu):
            imu_state_kernel(x, accel, g, bias, n_imu, coef[0:8], dt, out[0:6])
        else:
            out[0:3] = x[10:13]
            rotate_to_body_k(x[6:10], accel[0], accel[1], accel[2] + g, out[3:6])
    if due & DUE_MAG:
        mag_kernel(x[6:10], coef[8:14], n_mag, out[6:9])
    if due & DUE_BARO:
        out[9] = baro_kernel(x[2], coef[14:21], n_baro)
