"""Vehicle parameters of the TRT: one frozen dataclass tree, loaded and validated from YAML.

Defaults live in ``trt_sim/config/vehicle.yaml`` (package data). Every field carries its unit and
the thesis section it comes from. All effects the thesis left out (sec. 3.3) are switched off by
default, so the defaults reproduce the thesis model (eq. 3.5 to 3.10).

``load_params(path=None, overrides=None)`` reads the YAML, applies overrides (nested dicts or
dotted keys such as ``{'effects.motor_lag': True}``) and validates: a missing key, an unknown key,
a non-positive mass, an inertia that is not symmetric positive definite, a tilt limit outside
(0, 90) deg, a number beyond the float range, ... raise ``ValueError`` naming the field. The
file is read within the limits of :mod:`trt_common.safe_yaml` (size, aliases; a syntax error or
a missing file is a one-line ``ValueError`` naming the file and line). Nothing runs on bad
input.
"""
import copy
import dataclasses
import math
import os
import pathlib
from collections.abc import Iterator
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from trt_common.safe_yaml import load_file, short

DEFAULT_PATH = pathlib.Path(__file__).resolve().parent / 'config' / 'vehicle.yaml'


def _ro(a: list, shape: tuple, name: str) -> np.ndarray:
    """Return a read-only float array of ``shape`` from ``a``; ValueError naming ``name``."""
    try:
        arr = np.array(a, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f'{name}: not an array of finite numbers, got {short(a)}') from None
    if arr.shape != shape:
        raise ValueError(f'{name}: expected shape {shape}, got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name}: must be finite')
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class EffectSwitches:
    """Switches for the effects the thesis left out (sec. 3.3); all False reproduces the thesis."""

    motor_lag: bool           # first-order thrust lag, tau = actuators.motor_time_constant
    servo_slew: bool          # servo rate limit actuators.servo_rate (60 deg / 0.07 s, sec. 2.1)
    servo_saturation: bool    # tilt clipped to +-actuators.tilt_limit (+-50 deg, sec. 2.1)
    thrust_saturation: bool   # thrust clipped to [0, actuators.thrust_max] (650 g, fig. 2.2)
    drag: bool                # quadratic drag, eq. 3.11, on air-relative body velocity
    rotor_gyro: bool          # rotor gyroscopic torques M1 (eq. 3.12) and M2 (eq. 3.13)
    ground: bool              # ground plane z >= ground.height: rests on it, never falls through
    wind: bool                # constant wind + seeded Gauss-Markov gusts (acts through drag)
    rotor_drag: bool          # rotor (induced / blade-flapping) drag, -c F_i (I - e_i e_i^T) v_i


#: The effect names, in the order of :class:`EffectSwitches` (the one list of them).
EFFECTS = tuple(f.name for f in fields(EffectSwitches))


@dataclass(frozen=True, eq=False)
class ActuatorParams:
    """Motor and servo figures (ch. 2.1)."""

    tilt_limit: float           # rad, servo tilt +-50 deg (sec. 2.1); must be in (0, 90) deg
    servo_rate: float           # rad/s, 60 deg / 0.07 s at 4.8 V no load (sec. 2.1)
    servo_range_deg: float      # deg, sr of eq. 2.3; 100 deg gives 9167.32 counts/rad
    servo_counts_per_rad: float  # timer counts/rad, firmware scaling (Appendix C)
    servo_center_counts: float  # counts, 8000 = 1.5 ms centre pulse of eq. 2.3
    motor_time_constant: float  # s, first-order thrust lag (fig. 2.3 shape; value assumed)
    thrust_max: float           # N per motor, about 650 g at 8600 rpm (fig. 2.2)
    rotor_speed_max: float      # rad/s, about 8600 rpm at thrust_max (fig. 2.2)
    pe_poly: np.ndarray         # (4,) p0..p3 of eq. 2.2, PE counts from thrust F in N
    pe_max: float               # counts, PE cap 16000 (= 1 ms at 16 MHz, sec. 2.1)


@dataclass(frozen=True, eq=False)
class AeroParams:
    """Drag (eq. 3.11), wind (sec. 3.3 'Atmospheric parameters'), rotor drag (not in thesis)."""

    rho: float                  # kg/m^3, air density (ISA sea level 1.225)
    drag_area: np.ndarray       # (3,) m^2, reference areas A_x, A_y, A_z of eq. 3.11 (body axes)
    drag_coeff: np.ndarray      # (3,) -, drag coefficients C_x, C_y, C_z of eq. 3.11
    wind_velocity: np.ndarray   # (3,) m/s, constant wind in the world frame
    gust_std: float             # m/s, standard deviation of each gust component (world)
    gust_time_constant: float   # s, correlation time of the first-order Gauss-Markov gusts
    gust_seed: int              # seed of the gust generator (reproducible runs)
    rotor_drag_coeff: float     # s/m, rotor drag per N of thrust per m/s of in-plane air speed


@dataclass(frozen=True, eq=False)
class RotorParams:
    """Rotor inertias for the gyroscopic torques of eq. 3.12 (Jm) and eq. 3.13 (Jms)."""

    jm: np.ndarray              # (3,) kg m^2, diag of Jm: rotor (prop + bell) inertia, eq. 3.12
    jms: np.ndarray             # (3,) kg m^2, diag of Jms: motor assembly about the tilt axis
    spin: np.ndarray            # (3,) +-1, spin sign of rotor i about its thrust axis (eq. 3.8)


@dataclass(frozen=True, eq=False)
class GroundParams:
    """Ground plane (not in the thesis)."""

    height: float               # m, world z of the ground plane under the centre of gravity


@dataclass(frozen=True, eq=False)
class ImuParams:
    """MPU6050 gyro and accelerometer (sec. 2.2; datasheet figures)."""

    gyro_noise_density: float   # rad/s/sqrt(Hz), 0.005 deg/s/sqrt(Hz)
    gyro_bias_std: float        # rad/s, 1-sigma of the turn-on bias
    gyro_bias_walk: float       # rad/s/sqrt(s), bias random walk
    gyro_range: float           # rad/s, full scale (+-2000 deg/s as MultiWii sets it)
    gyro_lsb: float             # rad/s per LSB (1/16.4 deg/s at +-2000 deg/s)
    accel_noise_density: float  # m/s^2/sqrt(Hz), 400 ug/sqrt(Hz)
    accel_bias_std: float       # m/s^2, 1-sigma of the turn-on bias
    accel_bias_walk: float      # m/s^2/sqrt(s), bias random walk
    accel_range: float          # m/s^2, full scale (+-8 g)
    accel_lsb: float            # m/s^2 per LSB (1/4096 g at +-8 g)


@dataclass(frozen=True, eq=False)
class MagParams:
    """HMC5883L magnetometer (sec. 2.2; datasheet figures)."""

    earth_field: np.ndarray     # (3,) T, earth field in the world frame (ENU), Grimstad NO
    noise_std: float            # T, 1-sigma noise per axis (about 2 mG)
    range: float                # T, full scale (+-1.3 G)
    lsb: float                  # T per LSB (0.92 mG at gain 1090 LSB/G)


@dataclass(frozen=True, eq=False)
class BaroParams:
    """MS5611 barometer (sec. 2.2; datasheet figures), ISA troposphere."""

    noise_std: float            # Pa, 1-sigma pressure noise (about 0.012 mbar at OSR 4096)
    lsb: float                  # Pa per LSB (0.012 mbar resolution)
    sea_level_pressure: float   # Pa, ISA p0
    sea_level_temperature: float  # K, ISA T0
    lapse_rate: float           # K/m, ISA tropospheric lapse rate
    ground_altitude: float      # m above sea level of world z = 0


@dataclass(frozen=True, eq=False)
class SensorParams:
    """All sensor figures (sec. 2.2)."""

    imu: ImuParams
    mag: MagParams
    baro: BaroParams


@dataclass(frozen=True, eq=False)
class VehicleParams:
    """Physical parameters of the TRT (Table 4.1, ch. 2, eq. 3.5 to 3.14)."""

    mass: float                 # kg, m_body (Table 4.1)
    inertia: np.ndarray         # (3, 3) kg m^2, J_body about the COG (Table 4.1, diagonal)
    arms: np.ndarray            # (3, 3) m, rows L1, L2, L3 from COG to rotor i (Table 4.1)
    k_t: float                  # m, reaction torque per thrust K_t (eq. 3.8), fitted to App. B
    g: float                    # m/s^2, gravity (eq. 3.5)
    actuators: ActuatorParams
    aero: AeroParams
    rotor: RotorParams
    ground: GroundParams
    sensors: SensorParams
    effects: EffectSwitches

    @property
    def inertia_inv(self) -> np.ndarray:
        """Inverse of J_body (kg^-1 m^-2)."""
        return np.linalg.inv(self.inertia)

    def with_effects(self, **switches: bool) -> 'VehicleParams':
        """Return a copy with the given effect switches changed, e.g. ``motor_lag=True``."""
        return dataclasses.replace(self, effects=dataclasses.replace(self.effects, **switches))

    def replace(self, **fields: Any) -> 'VehicleParams':
        """Return a copy with top-level fields replaced (``dataclasses.replace``)."""
        return dataclasses.replace(self, **fields)


# Field conversion/validation rules: name -> (shape or None for scalar/bool, unit conversion).
_DEG = math.pi / 180.0


def _scalar(v: float, name: str, positive: bool = False, nonneg: bool = False) -> float:
    """Return a finite float from ``v``; ValueError naming ``name`` otherwise."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f'{name}: expected a number, got {short(v)}')
    try:
        v = float(v)
    except OverflowError:
        raise ValueError(f'{name}: must be finite, got {short(v)} (beyond the float range)'
                         ) from None
    if not math.isfinite(v):
        raise ValueError(f'{name}: must be finite, got {v}')
    if positive and v <= 0:
        raise ValueError(f'{name}: must be > 0, got {v}')
    if nonneg and v < 0:
        raise ValueError(f'{name}: must be >= 0, got {v}')
    return v


# YAML keys in degrees are converted to rad: the YAML says '_deg' in the key name.
_YAML_NAME = {'tilt_limit': 'tilt_limit_deg', 'servo_rate': 'servo_rate_deg_s'}


def _build(cls: type, d: dict, prefix: str) -> Any:
    """Build dataclass ``cls`` from YAML mapping ``d`` (validated, units converted)."""
    yaml_names = {f.name: _YAML_NAME.get(f.name, f.name) for f in dataclasses.fields(cls)}
    _check_keys(d, _YamlView(yaml_names), prefix)
    out = {}
    for f in dataclasses.fields(cls):
        key = yaml_names[f.name]
        v = d[key]
        name = prefix + key
        if dataclasses.is_dataclass(f.type):
            out[f.name] = _build(f.type, v, name + '.')
        elif f.type is bool:
            if not isinstance(v, bool):
                raise ValueError(f'{name}: expected true/false, got {short(v)}')
            out[f.name] = v
        elif f.type is int:
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**63:
                raise ValueError(f'{name}: expected an integer in [0, 2^63), got {short(v)}')
            out[f.name] = v
        elif f.type is np.ndarray:
            out[f.name] = v  # shape checked in _validate
        else:
            out[f.name] = _scalar(v, name)
        if f.name in _YAML_NAME:  # YAML in deg or deg/s, stored in rad or rad/s
            out[f.name] = out[f.name] * _DEG
    return cls(**out)


class _YamlView:
    """Adapter so ``_check_keys`` sees the YAML key names of a dataclass."""

    def __init__(self, names: dict[str, str]) -> None:
        self._names = names

    def __iter__(self) -> Iterator[str]:
        return iter(self._names.values())


def _fields_of(view: type | _YamlView) -> list[str]:
    """Return the YAML names of a dataclass or a ``_YamlView``."""
    if isinstance(view, _YamlView):
        return list(view)
    return [f.name for f in dataclasses.fields(view)]


def _check_keys(d: dict, cls: type | _YamlView, prefix: str) -> None:
    """Raise ValueError naming missing or unknown keys of mapping ``d``."""
    if not isinstance(d, dict):
        raise ValueError(f'{prefix.rstrip(".") or "vehicle"}: expected a mapping, '
                         f'got {type(d).__name__}')
    names = _fields_of(cls)
    for n in names:
        if n not in d:
            raise ValueError(f'{prefix}{n}: missing key')
    for k in d:
        if k not in names:
            raise ValueError(f'{prefix}{k[:40] if isinstance(k, str) else short(k, 40)}: '
                             'unknown key')


def _validate(p: VehicleParams) -> VehicleParams:
    """Check physical sanity of a built ``VehicleParams``; return a copy with arrays frozen."""
    if p.mass <= 0:
        raise ValueError(f'mass: must be > 0 kg, got {p.mass}')
    inertia = _ro(p.inertia, (3, 3), 'inertia')
    if not np.allclose(inertia, inertia.T, atol=1e-12):
        raise ValueError('inertia: must be symmetric')
    if np.min(np.linalg.eigvalsh(inertia)) <= 0:
        raise ValueError('inertia: must be positive definite')
    arms = _ro(p.arms, (3, 3), 'arms')
    if p.g <= 0:
        raise ValueError(f'g: must be > 0, got {p.g}')
    if p.k_t < 0:
        raise ValueError(f'k_t: must be >= 0, got {p.k_t}')
    a = p.actuators
    if not 0 < a.tilt_limit < math.pi / 2:
        raise ValueError(f'actuators.tilt_limit_deg: must be in (0, 90) deg, '
                         f'got {math.degrees(a.tilt_limit):g}')
    for name in ('servo_rate', 'servo_range_deg', 'servo_counts_per_rad', 'motor_time_constant',
                 'thrust_max', 'rotor_speed_max', 'pe_max'):
        if getattr(a, name) <= 0:
            key = _YAML_NAME.get(name, name)
            raise ValueError(f'actuators.{key}: must be > 0, got {getattr(a, name)}')
    a = dataclasses.replace(a, pe_poly=_ro(a.pe_poly, (4,), 'actuators.pe_poly'))
    ae = p.aero
    if ae.rho <= 0:
        raise ValueError(f'aero.rho: must be > 0, got {ae.rho}')
    area = _ro(ae.drag_area, (3,), 'aero.drag_area')
    cd = _ro(ae.drag_coeff, (3,), 'aero.drag_coeff')
    if np.any(area < 0):
        raise ValueError('aero.drag_area: must be >= 0')
    if np.any(cd < 0):
        raise ValueError('aero.drag_coeff: must be >= 0')
    if ae.gust_std < 0:
        raise ValueError(f'aero.gust_std: must be >= 0, got {ae.gust_std}')
    if ae.rotor_drag_coeff < 0:
        raise ValueError(f'aero.rotor_drag_coeff: must be >= 0, got {ae.rotor_drag_coeff}')
    if ae.gust_time_constant <= 0:
        raise ValueError(f'aero.gust_time_constant: must be > 0, got {ae.gust_time_constant}')
    ae = dataclasses.replace(ae, drag_area=area, drag_coeff=cd,
                             wind_velocity=_ro(ae.wind_velocity, (3,), 'aero.wind_velocity'))
    r = p.rotor
    jm = _ro(r.jm, (3,), 'rotor.jm')
    jms = _ro(r.jms, (3,), 'rotor.jms')
    spin = _ro(r.spin, (3,), 'rotor.spin')
    if np.any(jm < 0):
        raise ValueError('rotor.jm: must be >= 0')
    if np.any(jms < 0):
        raise ValueError('rotor.jms: must be >= 0')
    if not np.all(np.abs(spin) == 1):
        raise ValueError('rotor.spin: entries must be +1 or -1')
    r = dataclasses.replace(r, jm=jm, jms=jms, spin=spin)
    s = p.sensors
    imu = s.imu
    for f in dataclasses.fields(imu):
        v = getattr(imu, f.name)
        pos = f.name.endswith(('range', 'lsb'))
        if (pos and v <= 0) or v < 0:
            raise ValueError(f'sensors.imu.{f.name}: must be {">" if pos else ">="} 0, got {v}')
    mag = s.mag
    if mag.noise_std < 0 or mag.range <= 0 or mag.lsb <= 0:
        raise ValueError('sensors.mag: noise_std must be >= 0, range and lsb > 0')
    mag = dataclasses.replace(mag, earth_field=_ro(mag.earth_field, (3,),
                                                   'sensors.mag.earth_field'))
    b = s.baro
    if b.noise_std < 0:
        raise ValueError(f'sensors.baro.noise_std: must be >= 0, got {b.noise_std}')
    for name in ('lsb', 'sea_level_pressure', 'sea_level_temperature', 'lapse_rate'):
        if getattr(b, name) <= 0:
            raise ValueError(f'sensors.baro.{name}: must be > 0, got {getattr(b, name)}')
    s = dataclasses.replace(s, mag=mag)
    return dataclasses.replace(p, inertia=inertia, arms=arms, actuators=a, aero=ae, rotor=r,
                               sensors=s)


def _apply_overrides(raw: dict, overrides: dict) -> dict:
    """Merge ``overrides`` (nested dict and/or dotted keys) into the YAML mapping ``raw``."""
    for key, value in overrides.items():
        if isinstance(value, dict) and '.' not in key and isinstance(raw.get(key), dict):
            _apply_overrides(raw[key], value)
            continue
        parts = key.split('.')
        node = raw
        for i, part in enumerate(parts[:-1]):
            if not isinstance(node, dict) or part not in node:
                raise ValueError(f'{".".join(parts[:i + 1])}: unknown key (override)')
            node = node[part]
        if not isinstance(node, dict) or parts[-1] not in node:
            raise ValueError(f'{key}: unknown key (override)')
        node[parts[-1]] = value
    return raw


def params_from_dict(raw: dict) -> VehicleParams:
    """Build and validate ``VehicleParams`` from a YAML-shaped mapping (see vehicle.yaml)."""
    return _validate(_build(VehicleParams, raw, ''))


def load_params(path: str | os.PathLike | None = None,
                overrides: dict | None = None) -> VehicleParams:
    """Load ``VehicleParams`` from YAML (default: the package's config/vehicle.yaml).

    ``overrides`` is a mapping merged onto the YAML before validation; keys may be nested
    dicts or dotted paths (``{'effects.drag': True, 'mass': 1.3}``). Units as in the YAML
    (degrees where the key says ``_deg``). Raises ``ValueError`` naming the offending field.
    """
    p = pathlib.Path(path) if path is not None else DEFAULT_PATH
    raw = load_file(p, 'vehicle file')
    if raw is None:
        raw = {}
    if overrides:
        raw = _apply_overrides(copy.deepcopy(raw), overrides)
    return params_from_dict(raw)


_DEFAULT = None


def default_params() -> VehicleParams:
    """Return the (cached) default parameters from the package's vehicle.yaml."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = load_params()
    return _DEFAULT
