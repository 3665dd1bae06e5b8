"""The TRT control law: LQR with integral states, setpoints, limits, anti-windup, failsafe.

Implements thesis eq. 5.10 with the setpoint structure of sec. 5.6 (fig. 5.5, 5.6) as the
firmware of Appendix C does it, at a fixed rate (300 Hz, ``dt = 1 / loop_hz``). One call of
:meth:`Controller.update` is one control period:

1. A gain set handed to :meth:`Controller.set_gains` since the last call replaces the active one
   now (atomic reference swap between two cycles; ``gain_version`` += 1).
2. Inputs. An attitude is *usable* when all six entries are finite, the angles within
   ``+-pi`` and the rates within ``+-max_rate`` (the gyro's range); any other counts as none
   (and in ``rejected_inputs``). The attitude is *stale* when the age ``t - t_att`` of the last
   usable one exceeds ``(stale_periods - 0.5) / loop_hz`` (none for ``stale_periods`` periods,
   half a period of jitter allowed) -> failsafe (step 5, reason ``FAILSAFE_ATTITUDE``). The
   caller also says whether its setpoint is fresh (``setpoint_fresh``; the node's rule is
   ``controller.setpoint_timeout_s``): a stale setpoint -> failsafe (``FAILSAFE_SETPOINT``).
3. State error, firmware order ``e = [z_phi, z_theta, z_psi, e_phi, e_theta, e_psi, p, q, e_r]``::

       e_phi   = phi - SP.roll                  e_theta = theta - SP.pitch        [rad]
       e_r     = r - SP.yaw_rate                                                  [rad/s]
       e_psi   = clip(e_psi + e_r dt, +-yaw_error_limit)   (firmware Er_yaw)      [rad]
       z_cand  = clip(z + m * [e_phi, e_theta, e_psi] dt, +-integral_limit)       [rad s]

   ``m`` masks the angles the gain set integrates (others stay 0). Yaw is rate-commanded: the
   Euler yaw angle is not fed back, its place is taken by the integrated yaw-rate error.
4. Control law and SP_u (sec. 5.6; Appendix C)::

       v = u0 - K [z_cand, e_phi, e_theta, e_psi, p, q, e_r]
       F_i = s v_i (i = 1..3),  s = SP.thrust_scale (or the altitude controller's, sec. 5.7)
       a1 = v4 + SP.forward,  a2 = v5 + SP.forward,  a3 = v6 - SP.sideways

   Signs from the thrust geometry (eq. 3.5): front thrust ``Ry(a) [0 0 F] = [F sin a, 0, F cos a]``
   so equal positive a1 = a2 push toward body +x (and their yaw torques cancel); rear thrust
   ``Rx(a3) [0 0 F] = [0, -F sin a3, F cos a3]`` so -a3 pushes toward body +y.
   Then ``F_i`` is clipped to ``[thrust_min, thrust_max]`` and ``a_i`` to ``+-tilt_limit``.
   Anti-windup (conditional integration): if any actuator was clipped, ``z`` keeps its old value
   (``z_cand`` is discarded) and ``anti_windup_active`` is reported; otherwise ``z = z_cand``.
5. Failsafe (attitude or setpoint stale, or step 4 gave a non-finite command: reason
   ``FAILSAFE_OUTPUT``; the command is never non-finite): the attitude reference is level,
   rate setpoints zero and feed-forward tilts zero; the attitude and rate terms are dropped
   (the last attitude is not trusted) so ``v = u0 - K[:, :3] z`` keeps only the trim learned
   by the frozen integrators; ``s`` ramps linearly from its last value to
   ``failsafe_thrust_scale`` (a slow descent) over ``failsafe_ramp_s``; integrators and
   ``e_psi`` frozen. Fresh inputs return to ACTIVE.
6. Disarmed: thrust 0, tilt 0, integrators reset.

The class is pure (no ROS, no clock): the caller passes ``t`` [s]. Steps 3 and 4 run in one
numba call (:func:`active_kernel`, the same operations in the same order as the equations
above; test_fast_paths.py holds the two bit-identical), and :meth:`Controller.run_period` leaves
its results in arrays, so a node's period makes no Python objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from trt_common.jit import njit
from trt_control.lqr import NU, NX_FULL, GainSet

if TYPE_CHECKING:
    from trt_control.altitude import AltitudeController
    from trt_control.velocity_hold import VelocityHold
    from trt_sim.params import VehicleParams

MODE_DISARMED = 0
MODE_ACTIVE = 1
MODE_FAILSAFE = 2
MODE_NAMES = {MODE_DISARMED: 'disarmed', MODE_ACTIVE: 'active', MODE_FAILSAFE: 'failsafe'}
# Failsafe reasons (bits of ControllerStatus.failsafe_reason, trt_msgs/ControllerStatus).
FAILSAFE_ATTITUDE = 1       # no usable attitude for stale_periods periods
FAILSAFE_SETPOINT = 2       # the caller's setpoint is stale
FAILSAFE_OUTPUT = 4         # the control law gave a non-finite command
FAILSAFE_REASONS = {FAILSAFE_ATTITUDE: 'attitude', FAILSAFE_SETPOINT: 'setpoint',
                    FAILSAFE_OUTPUT: 'output'}


def reason_names(bits: int) -> list[str]:
    """Names of the failsafe reasons set in ``bits`` (``['attitude', 'setpoint']``)."""
    return [name for bit, name in FAILSAFE_REASONS.items() if int(bits) & bit]


@dataclass
class Setpoint:
    """Pilot setpoint (trt_msgs/Setpoint, sec. 5.6).

    SP_x: roll, pitch [rad], yaw_rate [rad/s]; SP_u: thrust_scale [-] (1 = hover) and
    feed-forward tilts forward, sideways [rad]; altitude_hold, altitude [m] (sec. 5.7).
    """

    roll: float = 0.0
    pitch: float = 0.0
    yaw_rate: float = 0.0
    thrust_scale: float = 1.0
    forward: float = 0.0
    sideways: float = 0.0
    altitude_hold: bool = False
    altitude: float = 0.0

    #: Ranges of trt_msgs/Setpoint; values are clipped to them.
    RANGES = {'roll': 0.5, 'pitch': 0.5, 'yaw_rate': 2.0, 'forward': 0.87, 'sideways': 0.87}

    #: Altitude beyond which a setpoint is not believed [m].
    ALTITUDE_RANGE = 1e4

    def in_range(self) -> bool:
        """True if every field is finite and within its range; the node rejects any other.

        Ranges: ``RANGES``, thrust_scale [0, 2], altitude +-``ALTITUDE_RANGE`` (NaN fails).
        """
        tol = 1.0 + 1e-9
        for name, lim in self.RANGES.items():
            if not abs(float(getattr(self, name))) <= lim * tol:
                return False
        return (0.0 <= float(self.thrust_scale) <= 2.0 * tol
                and abs(float(self.altitude)) <= self.ALTITUDE_RANGE)

    def sanitized(self, fallback: Setpoint | None = None) -> Setpoint:
        """Copy with each field clipped to its range; a non-finite field takes ``fallback``'s."""
        fb = fallback if fallback is not None else Setpoint()
        out = {}
        for name in ('roll', 'pitch', 'yaw_rate', 'thrust_scale', 'forward', 'sideways',
                     'altitude'):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                v = float(getattr(fb, name))
            if name in self.RANGES:
                lim = self.RANGES[name]
                v = clamp(v, -lim, lim)
            elif name == 'thrust_scale':
                v = clamp(v, 0.0, 2.0)
            out[name] = v
        return Setpoint(altitude_hold=bool(self.altitude_hold), **out)


@dataclass(frozen=True)
class ControllerConfig:
    """Controller constants (controller.yaml; vehicle limits from trt_sim params).

    loop_hz [Hz]; tilt_limit [rad] (sec. 2.1, 50 deg); thrust_min, thrust_max [N] per motor
    (fig. 2.2); stale_periods [-]; failsafe_thrust_scale [-]; failsafe_ramp_s [s];
    integral_limit [rad s]; yaw_error_limit [rad]; max_rate [rad/s] (a larger attitude rate is
    not usable: the gyro's range).
    """

    loop_hz: float = 300.0
    tilt_limit: float = math.radians(50.0)
    thrust_min: float = 0.0
    thrust_max: float = 6.3765
    stale_periods: int = 3
    failsafe_thrust_scale: float = 0.95
    failsafe_ramp_s: float = 1.0
    integral_limit: float = 0.5
    yaw_error_limit: float = 0.5
    max_rate: float = 34.91

    def __post_init__(self) -> None:
        """Validate ranges (ValueError)."""
        if not (self.loop_hz > 0 and math.isfinite(self.loop_hz)):
            raise ValueError('loop_hz must be > 0')
        if not 0 < self.tilt_limit < math.pi / 2:
            raise ValueError('tilt_limit must be in (0, pi/2) rad')
        if not 0 <= self.thrust_min < self.thrust_max:
            raise ValueError('thrust limits need 0 <= thrust_min < thrust_max')
        if int(self.stale_periods) < 1:
            raise ValueError('stale_periods must be >= 1')
        if not 0 <= self.failsafe_thrust_scale <= 2:
            raise ValueError('failsafe_thrust_scale must be in [0, 2]')
        if self.failsafe_ramp_s < 0 or self.integral_limit <= 0 or self.yaw_error_limit <= 0:
            raise ValueError('failsafe_ramp_s >= 0, integral_limit > 0, yaw_error_limit > 0')
        if not (math.isfinite(self.max_rate) and self.max_rate > 0):
            raise ValueError('max_rate must be finite and > 0')

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return 1.0 / self.loop_hz


@dataclass(frozen=True)
class ControllerStatus:
    """What one control period did (maps to trt_msgs/ControllerStatus)."""

    mode: int
    state_error: np.ndarray
    integral: np.ndarray
    saturated: tuple
    anti_windup_active: bool
    gain_set: str
    gain_version: int
    altitude_error: float
    stale_inputs: int
    thrust_scale: float
    t: float = 0.0
    failsafe_reason: int = 0
    rejected_inputs: int = 0
    altitude_stale: bool = False
    extra: dict = field(default_factory=dict)

    @property
    def mode_name(self) -> str:
        """``'disarmed'``, ``'active'`` or ``'failsafe'``."""
        return MODE_NAMES[self.mode]


class Controller:
    """LQR attitude controller with integral action (eq. 5.10), setpoints (sec. 5.6).

    Args:
        gains: the initial :class:`~trt_control.lqr.GainSet`.
        config: :class:`ControllerConfig`.
        altitude: optional :class:`~trt_control.altitude.AltitudeController` (sec. 5.7), used
            when the setpoint asks for altitude hold and an altitude is passed to ``update``.
        armed: start armed (True) or disarmed.
        velocity_hold: optional :class:`~trt_control.velocity_hold.VelocityHold`: with a
            velocity passed to :meth:`run_period` and the sticks centred, it turns the
            pilot's setpoint into one that holds zero horizontal velocity.
    """

    def __init__(self, gains: GainSet, config: ControllerConfig | None = None,
                 altitude: AltitudeController | None = None, armed: bool = True,
                 velocity_hold: VelocityHold | None = None) -> None:
        if not isinstance(gains, GainSet):
            raise ValueError('gains must be a GainSet')
        self.config = config if config is not None else ControllerConfig()
        self.altitude = altitude
        self.velocity_hold = velocity_hold
        self._sp_hold = np.zeros(5)     # the setpoint the velocity hold makes of the pilot's
        self._gains = gains
        self._pending = None
        self._sp = None                 # the setpoint as an array for the kernel
        self.gain_version = 0
        self.armed = bool(armed)
        self.reset()
        self._packed_for = gains        # the gain set self._packed was made from
        self._packed = pack_gains(gains, self.config)
        # Load (or compile) the numba kernels now, on scratch arrays, not in the first period
        # (tens of milliseconds: a real-time period, or a lockstep timeout).
        finite6(np.zeros(6))
        usable6(np.zeros(6), 1.0)
        active_kernel(np.zeros(3), np.zeros(6), np.zeros(5), self._packed, 0.0, 1.0,
                      np.zeros(N_OUT))

    # ----------------------------------------------------------------- gains and state
    @property
    def gains(self) -> GainSet:
        """The active gain set."""
        return self._gains

    def set_gains(self, gains: GainSet) -> None:
        """Queue ``gains`` (a GainSet); it replaces the active set at the start of the next cycle.

        A single reference assignment, so a node may call this from another thread: the next
        ``update`` uses either the old or the new set, never a mix.
        """
        if not isinstance(gains, GainSet):
            raise ValueError('set_gains needs a GainSet')
        self._pending = gains

    def reset(self) -> None:
        """Clear integrators, yaw error, failsafe and staleness memory."""
        self.z = np.zeros(3)
        self._z_saved = np.zeros(3)
        self.e_psi = 0.0
        self._t_att = None
        self._att6 = np.zeros(6)        # last usable [phi, theta, psi, p, q, r]
        self._out = np.zeros(N_OUT)     # the last period's u, saturation flags, state error
        self.u = self._out[O_U:O_U + NU]
        self._period = None             # (mode, altitude error, thrust scale, t) of it
        self.stale_inputs = 0
        self.rejected_inputs = 0
        self.failsafe_reason = 0
        self.altitude_stale = False
        self._fs_t0 = None
        self._fs_s0 = 1.0
        self._last_scale = 1.0
        self._setpoint = Setpoint()
        self._sp = None
        if self.altitude is not None:
            self.altitude.reset()
        if self.velocity_hold is not None:
            self.velocity_hold.reset()

    def arm(self) -> None:
        """Arm: the next update computes the control law."""
        self.armed = True

    def disarm(self) -> None:
        """Disarm: outputs zero thrust and zero tilt, integrators reset."""
        self.armed = False
        self.reset()

    # ----------------------------------------------------------------- one period
    def update(self, t: float, attitude_euler: np.ndarray, rates: np.ndarray,
               setpoint: Setpoint | None = None, altitude: float | None = None,
               attitude_time: float | None = None) -> tuple[np.ndarray, ControllerStatus]:
        """Run one control period (see the module docstring for the exact steps).

        Args:
            t: time of this period [s].
            attitude_euler: ``[phi, theta, psi]`` [rad] (eq. 3.2), or None when no new attitude
                arrived this period.
            rates: body rates ``[p, q, r]`` [rad/s] (None with ``attitude_euler`` None).
            setpoint: :class:`Setpoint` (None: keep the previous one).
            altitude: height estimate [m] (world z up) for altitude hold, or None.
            attitude_time: stamp of the attitude [s] (default ``t`` when an attitude is given).

        Returns:
            ``(u, status)``: ``u = [F1, F2, F3, a1, a2, a3]`` [N, rad] (6,), and
            :class:`ControllerStatus`.
        """
        att = None
        if attitude_euler is not None:
            att = np.asarray(attitude_euler, dtype=float).reshape(-1)
            w = np.asarray(rates, dtype=float).reshape(-1) if rates is not None else None
            att = (np.concatenate([att, w]) if att.shape == (3,) and w is not None
                   and w.shape == (3,) else None)
        self.run_period(t, att, setpoint, altitude, attitude_time)
        return self.u.copy(), self.status()

    def run_period(self, t: float, attitude: np.ndarray | None, setpoint: Setpoint | None = None,
                   altitude: float | None = None, attitude_time: float | None = None,
                   setpoint_fresh: bool = True, velocity: np.ndarray | None = None,
                   climb_rate: float | None = None) -> int:
        """:meth:`update` without making objects; returns the mode.

        ``climb_rate``: the rate [m/s] of ``altitude`` from the same estimate (an EKF's world
        z velocity), or None: the altitude hold then differentiates ``altitude``.

        ``velocity``: world velocity estimate [m/s] (3,) of this period's attitude, or None;
        only the velocity hold (if any) uses it.

        The results are left in ``u`` (6,) and the last period's fields (:meth:`status` builds
        the :class:`ControllerStatus` from them).

        ``attitude``: ``[phi, theta, psi, p, q, r]`` [rad, rad/s] float64 (6,), or None (no
        new attitude; one that is not usable, step 2, counts as none). ``setpoint_fresh``:
        False when the caller's setpoint input is stale (failsafe). The active mode's
        arithmetic (steps 3 and 4) is one numba call, :func:`active_kernel`.
        """
        cfg = self.config
        dt = cfg.dt
        if self._pending is not None:
            pending, self._pending = self._pending, None
            self._gains = pending
            self.gain_version += 1
            mask = np.zeros(3)
            mask[list(pending.integrate)] = 1.0
            self.z = self.z * mask
        g = self._gains
        if g is not self._packed_for:
            self._packed = pack_gains(g, cfg)
            self._packed_for = g
        if setpoint is not None:
            self._setpoint = setpoint.sanitized(self._setpoint)
            self._sp = None
        sp = self._setpoint
        if self._sp is None:
            self._sp = np.array([sp.roll, sp.pitch, sp.yaw_rate, sp.forward, sp.sideways])

        if attitude is not None:
            if usable6(attitude, cfg.max_rate):
                self._att6[:] = attitude
                self._t_att = float(t if attitude_time is None else attitude_time)
            else:
                self.rejected_inputs += 1

        out = self._out
        alt_err = 0.0
        altitude_stale = False
        reason = 0
        if self._t_att is None or (t - self._t_att) > (cfg.stale_periods - 0.5) * dt:
            reason |= FAILSAFE_ATTITUDE
        if not setpoint_fresh:
            reason |= FAILSAFE_SETPOINT
        if not self.armed:
            mode = MODE_DISARMED
            out[:] = 0.0
            scale = 0.0
            reason = 0
        else:
            mode = MODE_FAILSAFE
            if not reason:
                mode = MODE_ACTIVE
                scale = sp.thrust_scale
                if sp.altitude_hold and self.altitude is not None:
                    if altitude is not None and math.isfinite(float(altitude)):
                        phi, theta = self._att6[0], self._att6[1]
                        rate = (float(climb_rate) if climb_rate is not None
                                and math.isfinite(float(climb_rate)) else None)
                        scale = self.altitude.update(dt, sp.altitude, float(altitude),
                                                     float(phi), float(theta), rate)
                        alt_err = sp.altitude - float(altitude)
                    else:
                        altitude_stale = True
                z0, e_psi0 = self._z_saved, self.e_psi
                z0[:] = self.z
                sp_arr = self._sp
                if self.velocity_hold is not None:
                    fresh = attitude is not None and velocity is not None
                    self.velocity_hold.update(dt, velocity if fresh else None, self._att6[2],
                                              self._sp, self._sp_hold)
                    sp_arr = self._sp_hold
                e_psi = active_kernel(self.z, self._att6, sp_arr, self._packed, self.e_psi,
                                      scale, out)
                if finite6(out[O_U:O_U + NU]) and math.isfinite(e_psi):
                    self.e_psi = e_psi
                    self._fs_t0 = None
                else:
                    self.z[:], self.e_psi = z0, e_psi0      # the period did not happen
                    mode, reason, alt_err = MODE_FAILSAFE, FAILSAFE_OUTPUT, 0.0
            if mode == MODE_FAILSAFE:
                scale = self._failsafe(t, out)
                if self.velocity_hold is not None:
                    self.velocity_hold.reset()
        self.failsafe_reason = reason
        self.altitude_stale = altitude_stale
        self._last_scale = scale if mode != MODE_DISARMED else 1.0
        self.u = out[O_U:O_U + NU]
        self._period = (mode, alt_err, float(scale), float(t))
        return mode

    def _failsafe(self, t: float, out: np.ndarray) -> float:
        """Step 5 into ``out``: the failsafe output (frozen integrators, ramped thrust scale)."""
        cfg, g = self.config, self._gains
        self.stale_inputs += 1
        if self._fs_t0 is None:
            self._fs_t0, self._fs_s0 = t, self._last_scale
        ramp = 1.0 if cfg.failsafe_ramp_s == 0 else min(
            1.0, max(0.0, (t - self._fs_t0) / cfg.failsafe_ramp_s))
        scale = self._fs_s0 + (cfg.failsafe_thrust_scale - self._fs_s0) * ramp
        out[:] = 0.0
        out[O_E:O_E + 3] = self.z
        v = g.u0 - g.K[:, 0:3] @ self.z
        u, sat = self._shape(v, scale, 0.0, 0.0)
        out[O_U:O_U + NU] = u
        out[O_SAT:O_SAT + NU] = sat
        return scale

    def status(self) -> ControllerStatus:
        """:class:`ControllerStatus` of the last period (None before the first)."""
        if self._period is None:
            return None
        mode, alt_err, scale, t = self._period
        out = self._out
        sat = tuple(bool(v) for v in out[O_SAT:O_SAT + NU])
        return ControllerStatus(
            mode=mode, state_error=out[O_E:O_E + NX_FULL].copy(), integral=self.z.copy(),
            saturated=sat, anti_windup_active=mode == MODE_ACTIVE and any(sat),
            gain_set=self._gains.name, gain_version=self.gain_version, altitude_error=alt_err,
            stale_inputs=self.stale_inputs, thrust_scale=scale, t=t,
            failsafe_reason=self.failsafe_reason, rejected_inputs=self.rejected_inputs,
            altitude_stale=self.altitude_stale)

    def period_fields(self) -> tuple:
        """The last period's fields, for writing its status without building one.

        ``(mode, out, z, gain set name, gain_version, altitude error, stale_inputs,
        failsafe_reason, rejected_inputs, altitude_stale)``; ``out`` (``O_U``, ``O_SAT``,
        ``O_E`` layout) and ``z`` are the live arrays (read them before the next period).
        """
        mode, alt_err, _scale, _t = self._period
        return (mode, self._out, self.z, self._gains.name, self.gain_version, alt_err,
                self.stale_inputs, self.failsafe_reason, self.rejected_inputs,
                self.altitude_stale)

    def _shape(self, v: np.ndarray, scale: float, forward: float, sideways: float) -> tuple:
        """SP_u and limits: thrust scale, feed-forward tilts, clipping; returns (u, saturated)."""
        cfg = self.config
        v0, v1, v2, v3, v4, v5 = v.tolist()
        raw = (v0 * scale, v1 * scale, v2 * scale, v3 + forward, v4 + forward, v5 - sideways)
        lo, hi, tilt = cfg.thrust_min, cfg.thrust_max, cfg.tilt_limit
        u = [clamp(x, lo, hi) for x in raw[:3]] + [clamp(x, -tilt, tilt) for x in raw[3:]]
        return np.array(u), tuple(a != b for a, b in zip(u, raw))


# Layout of the kernel's output array: u, saturated flags (1.0/0.0), state error e.
O_U, O_SAT, O_E = 0, NU, 2 * NU
N_OUT = 2 * NU + NX_FULL
# Layout of pack_gains: K row-major, u0, integrate mask, then the config constants.
P_K, P_U0, P_MASK = 0, NU * NX_FULL, NU * NX_FULL + NU
P_CFG = P_MASK + 3          # dt, integral_limit, yaw_error_limit, thrust_min, thrust_max, tilt


def pack_gains(gains: GainSet, config: ControllerConfig) -> np.ndarray:
    """One float64 array of a gain set and the config for :func:`active_kernel`."""
    mask = np.zeros(3)
    mask[list(gains.integrate)] = 1.0
    c = config
    return np.concatenate([np.ravel(gains.K), gains.u0, mask,
                           [c.dt, c.integral_limit, c.yaw_error_limit, c.thrust_min,
                            c.thrust_max, c.tilt_limit]])


@njit(cache=True)
def finite6(x: np.ndarray) -> bool:
    """True if all six entries are finite."""
    for i in range(6):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True)
def usable6(att: np.ndarray, max_rate: float) -> bool:
    """Step 2: ``[phi, theta, psi, p, q, r]`` finite, angles within +-pi, rates within +-max_rate.

    (NaN fails every comparison, so it is not usable either.)
    """
    for i in range(3):
        if not (abs(att[i]) <= math.pi + 1e-9 and abs(att[3 + i]) <= max_rate):
            return False
    return True


@njit(cache=True)
def active_kernel(z: np.ndarray, att: np.ndarray, sp: np.ndarray, packed: np.ndarray, e_psi: float,
                  scale: float, out: np.ndarray) -> float:
    """Steps 3 and 4 of the module docstring (active mode); returns the new ``e_psi``.

    ``z`` (3,) is updated in place unless an actuator saturated (anti-windup); ``att``
    ``[phi, theta, psi, p, q, r]``; ``sp`` ``[roll, pitch, yaw_rate, forward, sideways]``;
    ``packed`` from :func:`pack_gains`; ``scale`` the thrust scale. ``out`` gets ``u``, the
    saturation flags and ``e`` (layout ``O_U``, ``O_SAT``, ``O_E``). The operations and their
    order are those of the documented equations (test_controller.py holds the two equal).
    """
    dt, lim, ylim = packed[P_CFG], packed[P_CFG + 1], packed[P_CFG + 2]
    lo, hi, tilt = packed[P_CFG + 3], packed[P_CFG + 4], packed[P_CFG + 5]
    e_r = att[5] - sp[2]
    x = e_psi + e_r * dt
    x = -ylim if -ylim > x else x          # Python's max(x, -ylim), then min(x, ylim)
    e_psi = ylim if ylim < x else x
    e = out[O_E:O_E + NX_FULL]
    e[3], e[4], e[5] = att[0] - sp[0], att[1] - sp[1], e_psi
    for i in range(3):
        e[i] = _clip_k(z[i] + packed[P_MASK + i] * e[3 + i] * dt, -lim, lim)
    e[6], e[7], e[8] = att[3], att[4], e_r
    K = packed[P_K:P_K + NU * NX_FULL].reshape((NU, NX_FULL))
    v = packed[P_U0:P_U0 + NU] - np.dot(K, e)
    raw = np.empty(NU)
    raw[0], raw[1], raw[2] = v[0] * scale, v[1] * scale, v[2] * scale
    raw[3], raw[4], raw[5] = v[3] + sp[3], v[4] + sp[3], v[5] - sp[4]
    any_sat = False
    for i in range(NU):
        u = _clip_k(raw[i], lo, hi) if i < 3 else _clip_k(raw[i], -tilt, tilt)
        out[O_U + i] = u
        s = u != raw[i]
        out[O_SAT + i] = 1.0 if s else 0.0
        any_sat = any_sat or s
    if not any_sat:
        for i in range(3):
            z[i] = e[i]
    return e_psi


def clamp(x: float, lo: float, hi: float) -> float:
    """``numpy.clip`` of one float: the same value, NaN passes, a bound equal to x keeps x.

    Also what ``min(max(x, lo), hi)`` gives, at a fifth of its cost here (Python 3.11's
    ``min`` and ``max`` parse their arguments as a tuple: about 0.5 us a pair).
    """
    if x < lo:
        x = lo
    if x > hi:
        x = hi
    return x


_clip_k = njit(cache=True)(clamp)      # the same function in numba (for active_kernel)


def controller_config_from(cfg: dict | None = None,
                           params: VehicleParams | None = None) -> ControllerConfig:
    """:class:`ControllerConfig` from controller.yaml plus trt_sim params (thrust_max).

    The tilt limit is the smaller of the config's and the vehicle's (sec. 2.1).
    """
    from trt_control.config import load_controller_config

    full = load_controller_config(cfg)
    c = full['controller']
    if params is None:
        from trt_sim.params import load_params
        params = load_params()
    tilt = min(math.radians(float(c['tilt_limit_deg'])), float(params.actuators.tilt_limit))
    return ControllerConfig(
        loop_hz=float(c['loop_hz']), tilt_limit=tilt, thrust_min=float(c['thrust_min_n']),
        thrust_max=float(params.actuators.thrust_max), stale_periods=int(c['stale_periods']),
        failsafe_thrust_scale=float(c['failsafe_thrust_scale']),
        failsafe_ramp_s=float(c['failsafe_ramp_s']),
        integral_limit=float(c['integral_limit']),
        yaw_error_limit=float(c['yaw_error_limit']),
        max_rate=float(full['estimator']['gyro_range_rad_s']))
