"""Velocity hold (beyond the thesis): zero horizontal velocity with the sticks centred.

The TRT can push itself sideways without tilting its body (thesis sec. 6.2), so the hold
asks the rotors first and the body second. Each control period, while every horizontal
stick (roll, pitch, forward, sideways setpoints) is centred (within ``stick_deadband``) and
a velocity estimate is there:

1. the world velocity estimate into the heading frame (yaw only, ``C = Rz(psi)`` for a
   level body): ``v_b = Rz(psi)^T [v_x, v_y]``;
2. a PI law on it, the wanted horizontal acceleration [m/s^2] per body axis::

       i <- clip(i + v_b dt, +-integral_limit)
       a = clip(-kp v_b - ki i, +-accel_limit)

3. the rotor tilt takes what it can: ``forward = a_x / accel_per_rad_forward`` (both front
   rotors, ``Ry(a)``: ``(F1 + F2) / m`` m/s^2 per rad), ``sideways = a_y /
   accel_per_rad_sideways`` (the rear rotor, ``F3 / m`` per rad; positive moves +y), each
   clipped to ``+-tilt_limit``;
4. the rest goes to the body attitude: ``pitch = (a_x - forward_part) / g`` (positive pitch
   moves +x), ``roll = -(a_y - sideways_part) / g`` (positive roll moves -y), each clipped to
   ``+-attitude_limit``.

A moved stick (or no velocity estimate) hands the setpoint back to the pilot unchanged and
clears the integral, so the hold starts afresh when the sticks come back to centre. The
loop: ``v' = a - c g v`` with the rotor drag ``c g`` (about 0.3 1/s) on top of ``kp``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from trt_common.constants import G0

if TYPE_CHECKING:
    import numpy as np

    from trt_control.lqr import GainSet
    from trt_sim.params import VehicleParams

#: Setpoint array layout (as the controller's kernel takes it).
SP_ROLL, SP_PITCH, SP_YAW_RATE, SP_FORWARD, SP_SIDEWAYS = range(5)


@dataclass(frozen=True)
class VelocityHoldConfig:
    """Gains and limits of the hold (controller.yaml ``velocity_hold``).

    kp [1/s], ki [1/s^2], integral_limit [m], accel_limit [m/s^2], tilt_limit [rad] (rotor
    tilt it may add), attitude_limit [rad] (body angle it may add), stick_deadband [rad]
    (setpoints within count as centred), accel_per_rad_forward / _sideways [m/s^2 per rad]
    (the vehicle's: hover thrust of the front pair / rear rotor over the mass), g [m/s^2].
    """

    kp: float = 0.6
    ki: float = 0.08
    integral_limit: float = 2.0
    accel_limit: float = 1.0
    tilt_limit: float = math.radians(8.0)
    attitude_limit: float = math.radians(3.0)
    stick_deadband: float = math.radians(0.05)
    accel_per_rad_forward: float = 7.88
    accel_per_rad_sideways: float = 1.93
    g: float = G0

    def __post_init__(self) -> None:
        """Validate: every value finite and >= 0, the two authorities > 0 (ValueError)."""
        for name in ('kp', 'ki', 'integral_limit', 'accel_limit', 'tilt_limit',
                     'attitude_limit', 'stick_deadband', 'accel_per_rad_forward',
                     'accel_per_rad_sideways', 'g'):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and v >= 0):
                raise ValueError(f'velocity_hold.{name}: must be finite and >= 0, got {v!r}')
        for name in ('accel_per_rad_forward', 'accel_per_rad_sideways', 'g'):
            if not getattr(self, name) > 0:
                raise ValueError(f'velocity_hold.{name}: must be > 0')
        if self.tilt_limit >= math.radians(50.0) or self.attitude_limit >= 0.5:
            raise ValueError('velocity_hold: tilt_limit must be < 50 deg and attitude_limit '
                             '< 0.5 rad (the servo and setpoint ranges)')


def _clip(x: float, lim: float) -> float:
    return -lim if x < -lim else (lim if x > lim else x)


class VelocityHold:
    """The hold of the module docstring; :meth:`update` once per control period."""

    def __init__(self, config: VelocityHoldConfig | None = None) -> None:
        self.config = config if config is not None else VelocityHoldConfig()
        self.reset()

    def reset(self) -> None:
        """Clear the integral and mark the hold inactive."""
        self.ix = self.iy = 0.0
        self.active = False
        self.accel = (0.0, 0.0)

    def centred(self, sp: np.ndarray) -> bool:
        """True if the pilot's horizontal setpoints (array, see ``SP_*``) are all centred."""
        d = self.config.stick_deadband
        return (abs(sp[SP_ROLL]) <= d and abs(sp[SP_PITCH]) <= d and abs(sp[SP_FORWARD]) <= d
                and abs(sp[SP_SIDEWAYS]) <= d)

    def update(self, dt: float, velocity: np.ndarray, yaw: float, sp: np.ndarray,
               out: np.ndarray) -> bool:
        """One period: ``out`` (5,) gets the setpoint to fly (the pilot's ``sp`` or the hold's).

        ``velocity``: world velocity estimate [m/s] (x, y used) or None; ``yaw`` [rad];
        ``sp``: the pilot's setpoint array (``SP_*`` layout). Returns True while holding.
        """
        out[:] = sp
        if velocity is None or not self.centred(sp):
            if self.active or self.ix or self.iy:
                self.reset()
            return False
        c = self.config
        cy, sy = math.cos(yaw), math.sin(yaw)
        vx, vy = float(velocity[0]), float(velocity[1])
        bx, by = cy * vx + sy * vy, -sy * vx + cy * vy
        if not (math.isfinite(bx) and math.isfinite(by)):
            self.reset()
            return False
        self.ix = _clip(self.ix + bx * dt, c.integral_limit)
        self.iy = _clip(self.iy + by * dt, c.integral_limit)
        ax = _clip(-c.kp * bx - c.ki * self.ix, c.accel_limit)
        ay = _clip(-c.kp * by - c.ki * self.iy, c.accel_limit)
        fwd = _clip(ax / c.accel_per_rad_forward, c.tilt_limit)
        side = _clip(ay / c.accel_per_rad_sideways, c.tilt_limit)
        pitch = _clip((ax - fwd * c.accel_per_rad_forward) / c.g, c.attitude_limit)
        roll = _clip(-(ay - side * c.accel_per_rad_sideways) / c.g, c.attitude_limit)
        out[SP_FORWARD] = sp[SP_FORWARD] + fwd
        out[SP_SIDEWAYS] = sp[SP_SIDEWAYS] + side
        out[SP_PITCH] = sp[SP_PITCH] + pitch
        out[SP_ROLL] = sp[SP_ROLL] + roll
        self.active = True
        self.accel = (ax, ay)
        return True


def velocity_hold_from_config(cfg: dict | None = None, gains: GainSet | None = None,
                              params: VehicleParams | None = None) -> VelocityHoldConfig | None:
    """:class:`VelocityHoldConfig` from controller.yaml ``velocity_hold``, or None if disabled.

    The tilt authorities come from the controller's design model: the trim thrusts ``u0`` of
    ``gains`` (default: the LQR of lqr.yaml) over the vehicle mass of ``params`` (trt_sim's).
    """
    from trt_control.config import load_controller_config

    c = load_controller_config(cfg)['velocity_hold']
    if not c['enabled']:
        return None
    if gains is None:
        from trt_control.lqr import design_from_config

        gains = design_from_config()
    if params is None:
        from trt_sim.params import load_params

        params = load_params()
    u0, m = gains.u0, float(params.mass)
    return VelocityHoldConfig(
        kp=float(c['kp']), ki=float(c['ki']), integral_limit=float(c['integral_limit_m']),
        accel_limit=float(c['accel_limit_m_s2']),
        tilt_limit=math.radians(float(c['tilt_limit_deg'])),
        attitude_limit=math.radians(float(c['attitude_limit_deg'])),
        stick_deadband=math.radians(float(c['stick_deadband_deg'])),
        accel_per_rad_forward=float(u0[0] + u0[1]) / m,
        accel_per_rad_sideways=float(u0[2]) / m, g=float(params.g))
