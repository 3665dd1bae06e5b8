"""RC -> setpoint mapper (thesis fig. 2.7, sec. 5.6; receiver gains of Appendix C).

Channels (trt_msgs/RcInput, Mode 2, ``normalized``): 0 roll (right stick x), 1 pitch (right
stick y), 2 throttle (left stick y, [0, 1]), 3 yaw (left stick x), 4 forward tilt, 5 sideways
tilt, 6 altitude-hold switch ([0, 1], on above 0.5), 7 arm switch. Sticks are in [-1, 1].

Shaping of a stick value ``x`` (roll, pitch, yaw, forward, sideways)::

    d = 0                                   if |x| <= deadband
    d = sign(x) (|x| - deadband) / (1 - deadband)   otherwise    (continuous, d(1) = 1)
    y = (1 - expo) d + expo d^3                                  (expo in [0, 1])

Outputs (trt_msgs/Setpoint): ``roll = roll_gain y_roll`` [rad], ``pitch = pitch_gain y_pitch``
[rad], ``yaw_rate = yaw_gain y_yaw`` [rad/s], ``thrust_scale = thrust_gain throttle`` [-] (the
firmware's ``Ctrl.Thrust = RecThrustGain * throttle``: hover at throttle 1/1.2 = 0.83),
``forward = forward_gain y_fwd``, ``sideways = sideways_gain y_side`` [rad].
Altitude hold: on the switch's rising edge the altitude estimate (or ``default_altitude`` when
none is given) is latched as the setpoint; while on, ``altitude_hold = True``. An optional
channel 8 (an altitude knob, [0, 1]) sets the held altitude to ``knob * altitude_range`` [m].

RC loss: no *valid* frame (``valid`` true, at least 7 channels, each finite and within
``+-RC_RANGE``) for ``rc_timeout`` s
(0.5 s; also before the first valid frame) -> level attitude, zero yaw rate and tilts, and a slow
descent: with an altitude estimate, altitude hold with the setpoint ramping down at
``loss_descent_rate`` [m/s] from the altitude at the moment of loss; without one,
``thrust_scale = loss_thrust_scale``. ``rc_lost`` is reported; a valid frame ends it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from trt_control.controller import Setpoint, clamp

if TYPE_CHECKING:
    from typing import Any

CH_ROLL, CH_PITCH, CH_THROTTLE, CH_YAW, CH_FORWARD, CH_SIDEWAYS, CH_ALT_HOLD, CH_ARM = range(8)
CH_ALT_KNOB = 8          # optional altitude knob [0, 1] -> [0, altitude_range] m while holding
MIN_CHANNELS = 7
RC_RANGE = 1.1           # |normalized| beyond this: a broken frame (rejected)


def unshape_stick(y: float, deadband: float = 0.0, expo: float = 0.0) -> float:
    """Inverse of :func:`shape_stick`: the stick value in [-1, 1] that gives ``y`` in [-1, 1].

    Solves ``(1 - expo) d + expo d^3 = |y|`` for d in [0, 1] by Newton's method from an upper
    bound of the root (``|y| / (1 - expo)`` and ``(|y| / expo)^(1/3)`` both are, the left
    side being increasing and convex for d >= 0, so the iterates fall monotonically onto the
    root), stopping when an iterate no longer falls (at the root to rounding, in about six
    steps where 60 halvings of a bisection took ten times as long: the scripted pilot inverts
    five sticks per RC frame). Then undoes the deadband.
    """
    y = clamp(float(y), -1.0, 1.0)
    if y == 0.0:
        return 0.0
    a = abs(y)
    e = float(expo)
    d = 1.0
    if e < 1.0:
        d = min(d, a / (1.0 - e))
    if e > 0.0:
        d = min(d, (a / e) ** (1.0 / 3.0))
    for _ in range(100):
        f = (1.0 - e) * d + e * d * d * d - a
        if f <= 0.0:
            break                              # at (or, by rounding, just under) the root
        nxt = d - f / ((1.0 - e) + 3.0 * e * d * d)
        if not nxt < d:
            break
        d = nxt
    return math.copysign(deadband + d * (1.0 - deadband), y)


def rc_from_setpoint(sp: dict[str, float], config: MapperConfig,
                     armed: bool = True) -> list[float]:
    """Normalised RC channels (9, see module docstring) that the mapper turns into ``sp``.

    ``sp``: mapping with roll, pitch [rad], yaw_rate [rad/s], thrust_scale [-], forward,
    sideways [rad], altitude_hold [bool], altitude [m]; ``config``: :class:`MapperConfig`.
    Values beyond what the sticks reach are clipped to full deflection.
    """
    c = config

    def stick(value: float, gain: float) -> float:
        return unshape_stick(float(value) / gain, c.deadband, c.expo) if gain > 0 else 0.0

    n = [0.0] * 9
    n[CH_ROLL] = stick(sp['roll'], c.roll_gain)
    n[CH_PITCH] = stick(sp['pitch'], c.pitch_gain)
    n[CH_YAW] = stick(sp['yaw_rate'], c.yaw_gain)
    n[CH_THROTTLE] = clamp(float(sp['thrust_scale']) / c.thrust_gain, 0.0, 1.0)
    n[CH_FORWARD] = stick(sp['forward'], c.forward_gain)
    n[CH_SIDEWAYS] = stick(sp['sideways'], c.sideways_gain)
    n[CH_ALT_HOLD] = 1.0 if sp.get('altitude_hold') else 0.0
    n[CH_ARM] = 1.0 if armed else 0.0
    n[CH_ALT_KNOB] = clamp(float(sp.get('altitude', 0.0)) / c.altitude_range, 0.0, 1.0)
    return n


def shape_stick(x: float, deadband: float = 0.0, expo: float = 0.0) -> float:
    """Deadband then expo on a stick value in [-1, 1] (see module docstring); returns [-1, 1]."""
    x = clamp(float(x), -1.0, 1.0)
    a = abs(x)
    if a <= deadband:
        return 0.0
    d = math.copysign((a - deadband) / (1.0 - deadband), x)
    return (1.0 - expo) * d + expo * d ** 3


@dataclass(frozen=True)
class MapperConfig:
    """Receiver gains and shaping (controller.yaml ``receiver``; Appendix C Rx._Rec*Gain).

    roll_gain, pitch_gain [rad], yaw_gain [rad/s], thrust_gain [-], forward_gain,
    sideways_gain [rad], deadband [-] in [0, 1), expo [-] in [0, 1], rc_timeout [s],
    loss_descent_rate [m/s], loss_thrust_scale [-], default_altitude [m], altitude_range [m]
    (full scale of the altitude knob, channel 8).
    """

    roll_gain: float = 0.3
    pitch_gain: float = 0.3
    yaw_gain: float = 0.5
    thrust_gain: float = 1.2
    forward_gain: float = 0.35
    sideways_gain: float = 0.35
    deadband: float = 0.02
    expo: float = 0.3
    rc_timeout: float = 0.5
    loss_descent_rate: float = 0.3
    loss_thrust_scale: float = 0.95
    default_altitude: float = 1.0
    altitude_range: float = 10.0

    def __post_init__(self) -> None:
        """Validate (ValueError)."""
        for name in ('roll_gain', 'pitch_gain', 'yaw_gain', 'thrust_gain', 'forward_gain',
                     'sideways_gain', 'rc_timeout', 'loss_descent_rate', 'loss_thrust_scale',
                     'default_altitude'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f'receiver {name} must be finite and >= 0, got {v!r}')
        if not 0 <= self.deadband < 1:
            raise ValueError('receiver deadband must be in [0, 1)')
        if not 0 <= self.expo <= 1:
            raise ValueError('receiver expo must be in [0, 1]')
        if self.rc_timeout <= 0:
            raise ValueError('receiver rc_timeout must be > 0')
        if not self.altitude_range > 0:
            raise ValueError('receiver altitude_range must be > 0')


class SetpointMapper:
    """Map RC frames to :class:`~trt_control.controller.Setpoint` (module docstring)."""

    def __init__(self, config: MapperConfig | None = None) -> None:
        self.config = config if config is not None else MapperConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the last frame (RC counts as lost until a valid frame arrives)."""
        self._t_valid = None
        self._last = Setpoint(thrust_scale=0.0)
        self._hold_prev = False
        self._hold_alt = self.config.default_altitude
        self._loss_t0 = None
        self._loss_alt = None
        self.rc_lost = True
        self.armed = False
        self.invalid_frames = 0

    @staticmethod
    def frame_valid(valid: bool, normalized: tuple) -> bool:
        """True for a frame flagged valid with at least 7 channels, each within +-RC_RANGE.

        (NaN fails the range test too.) Channels are [-1, 1] or [0, 1]; a receiver's end
        points may overshoot a little, a value beyond ``RC_RANGE`` is a broken frame.
        """
        if not valid or normalized is None or len(normalized) < MIN_CHANNELS:
            return False
        return all(-RC_RANGE <= v <= RC_RANGE for v in normalized)

    def update(self, t: float, valid: bool | None = None, normalized: tuple | None = None,
               altitude: float | None = None) -> Setpoint:
        """Process an RC frame at time ``t`` [s] (or just a clock tick with ``normalized=None``).

        Args:
            t: time [s]. valid: the frame's valid flag. normalized: channel values (see module).
            altitude: current height estimate [m] or None.

        Returns:
            the :class:`Setpoint` to publish.
        """
        c = self.config
        if normalized is not None:
            if self.frame_valid(valid, normalized):
                self._t_valid = float(t)
                self._last = self._map(normalized, altitude)
                if len(normalized) > CH_ARM:
                    self.armed = float(normalized[CH_ARM]) > 0.5
            else:
                self.invalid_frames += 1
        lost = self._t_valid is None or (t - self._t_valid) >= c.rc_timeout
        if not lost:
            self.rc_lost = False
            self._loss_t0 = None
            return self._last
        if not self.rc_lost or self._loss_t0 is None:
            self._loss_t0 = float(t)
            self._loss_alt = altitude
        self.rc_lost = True
        if altitude is not None and self._loss_alt is not None and math.isfinite(altitude):
            z_ref = self._loss_alt - c.loss_descent_rate * (t - self._loss_t0)
            return Setpoint(thrust_scale=1.0, altitude_hold=True, altitude=z_ref)
        return Setpoint(thrust_scale=c.loss_thrust_scale)

    def _map(self, n: tuple, altitude: float) -> Setpoint:
        """Map one valid frame's normalized channels."""
        c = self.config

        def stick(i: int) -> float:
            return shape_stick(n[i], c.deadband, c.expo) if len(n) > i else 0.0

        throttle = clamp(float(n[CH_THROTTLE]), 0.0, 1.0)
        hold = float(n[CH_ALT_HOLD]) > 0.5
        if hold and not self._hold_prev:
            self._hold_alt = (float(altitude) if altitude is not None and math.isfinite(altitude)
                              else c.default_altitude)
        if hold and len(n) > CH_ALT_KNOB:
            knob = clamp(float(n[CH_ALT_KNOB]), 0.0, 1.0)
            self._hold_alt = knob * c.altitude_range
        self._hold_prev = hold
        return Setpoint(roll=c.roll_gain * stick(CH_ROLL), pitch=c.pitch_gain * stick(CH_PITCH),
                        yaw_rate=c.yaw_gain * stick(CH_YAW),
                        thrust_scale=c.thrust_gain * throttle,
                        forward=c.forward_gain * stick(CH_FORWARD),
                        sideways=c.sideways_gain * stick(CH_SIDEWAYS),
                        altitude_hold=hold, altitude=self._hold_alt)


def mapper_config_from(cfg: dict | None = None, **overrides: Any) -> MapperConfig:
    """:class:`MapperConfig` from the ``receiver`` block of controller.yaml (plus overrides)."""
    from trt_control.config import load_controller_config

    r = load_controller_config(cfg)['receiver']
    kw = dict(roll_gain=r['roll_gain'], pitch_gain=r['pitch_gain'], yaw_gain=r['yaw_gain'],
              thrust_gain=r['thrust_gain'], forward_gain=r['forward_gain'],
              sideways_gain=r['sideways_gain'], deadband=r['deadband'], expo=r['expo'],
              rc_timeout=r['rc_timeout_s'], loss_descent_rate=r['loss_descent_rate_m_s'],
              loss_thrust_scale=r['loss_thrust_scale'],
              altitude_range=r['altitude_range_m'])
    kw.update(overrides)
    return MapperConfig(**kw)
