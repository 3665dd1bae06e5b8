"""Altitude hold (thesis sec. 5.7, fig. 5.7): PID on height producing the thrust scale SP_u.

Near hover the vertical dynamics are ``z'' = g (s cos(phi) cos(theta) - 1)`` for a thrust scale
``s`` on the trim thrusts (their sum is ``m g``, sec. 5.2). The controller is::

    e     = z_ref - z                                   [m]
    v     = low-pass(dz/dt), first order, d_filter_hz   [m/s]  (derivative on measurement),
            or the climb rate given with z (an estimator's vertical velocity)
    s_pid = 1 + kp e + I - kd v,   I' = ki e            [-]
    s     = s_pid / (cos(phi) cos(theta))               (if tilt_compensation)
    s     = clip(s, scale_min, scale_max)

Anti-windup: the integral ``I`` is clamped to ``+-integral_limit`` and is not advanced while the
output is saturated in the direction of the error (conditional integration). With ``g`` the plant
``g / s^2``; the default ``kp = 0.41``, ``kd = 0.33`` place the closed-loop poles near
``wn = 2 rad/s``, ``zeta = 0.8``.
"""

from __future__ import annotations

import math

from trt_control.controller import clamp


class AltitudeController:
    """PID altitude hold producing ``thrust_scale`` (sec. 5.7).

    Args:
        kp [1/m], ki [1/(m s)], kd [s/m]: gains; d_filter_hz [Hz]: climb-rate low-pass;
        integral_limit [-]; scale_min, scale_max [-]: output limits;
        tilt_compensation: divide by cos(phi) cos(theta).
    """

    def __init__(self, kp: float = 0.41, ki: float = 0.10, kd: float = 0.33,
                 d_filter_hz: float = 5.0, integral_limit: float = 0.2, scale_min: float = 0.5,
                 scale_max: float = 1.5, tilt_compensation: bool = True) -> None:
        for name, v in (('kp', kp), ('ki', ki), ('kd', kd), ('integral_limit', integral_limit)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f'altitude {name} must be finite and >= 0, got {v!r}')
        if not (math.isfinite(d_filter_hz) and d_filter_hz > 0):
            raise ValueError('altitude d_filter_hz must be > 0')
        if not (0 <= scale_min < scale_max):
            raise ValueError('altitude limits need 0 <= scale_min < scale_max')
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
        self.tau = 1.0 / (2 * math.pi * float(d_filter_hz))
        self.integral_limit = float(integral_limit)
        self.scale_min, self.scale_max = float(scale_min), float(scale_max)
        self.tilt_compensation = bool(tilt_compensation)
        self.reset()

    def reset(self) -> None:
        """Clear the integral and derivative memory."""
        self.integral = 0.0
        self.velocity = 0.0
        self._z_prev = None
        self.saturated = False
        self.error = 0.0

    def update(self, dt: float, z_ref: float, z: float, phi: float = 0.0,
               theta: float = 0.0, climb_rate: float | None = None) -> float:
        """One step: returns ``thrust_scale`` [-]. dt [s], z_ref, z [m], phi, theta [rad].

        ``climb_rate`` [m/s]: the height's rate from the same source (an estimator's world
        z velocity), used as the derivative instead of the filtered difference of ``z``.
        """
        if not all(math.isfinite(v) for v in (dt, z_ref, z, phi, theta)) or dt <= 0:
            raise ValueError('altitude update needs finite inputs and dt > 0')
        if climb_rate is not None and not math.isfinite(climb_rate):
            raise ValueError('altitude update needs a finite climb_rate (or None)')
        e = z_ref - z
        self.error = e
        if climb_rate is not None:
            self.velocity = float(climb_rate)
        elif self._z_prev is not None:
            raw_v = (z - self._z_prev) / dt
            a = dt / (self.tau + dt)
            self.velocity += a * (raw_v - self.velocity)
        self._z_prev = z
        s = 1.0 + self.kp * e + self.integral - self.kd * self.velocity
        if self.tilt_compensation:
            c = math.cos(phi) * math.cos(theta)
            s = s / max(c, 0.5)
        out = clamp(s, self.scale_min, self.scale_max)
        self.saturated = out != s
        pushing_out = (s > self.scale_max and e > 0) or (s < self.scale_min and e < 0)
        if not pushing_out:
            self.integral = clamp(self.integral + self.ki * e * dt, -self.integral_limit,
                                  self.integral_limit)
        return out


def altitude_from_config(cfg: dict | None = None) -> AltitudeController:
    """Build an :class:`AltitudeController` from the ``altitude`` block of controller.yaml."""
    from trt_control.config import load_controller_config

    c = load_controller_config(cfg)['altitude']
    return AltitudeController(kp=c['kp'], ki=c['ki'], kd=c['kd'], d_filter_hz=c['d_filter_hz'],
                              integral_limit=c['integral_limit'], scale_min=c['scale_min'],
                              scale_max=c['scale_max'],
                              tilt_compensation=c['tilt_compensation'])
