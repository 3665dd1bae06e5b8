"""The plant core behind the plant node: schedule, command checking, lockstep (no ROS).

Start-up hold: for the first ``hold_s`` seconds the vehicle is held still (time and sensors
run, physics does not), so the estimator's gyro calibration sees a vehicle at rest.

One control period is ``1 / control_rate_hz`` (300 Hz, the thesis loop). Period ``k`` starts
at sim time ``t_k = floor(k * 1e9 / control_rate_hz)`` ns; the plant publishes what is due at
``t_k`` (IMU every period at 300 Hz, magnetometer and barometer at their lower rates, ground
truth), then holds the actuator command for that period while the physics advances to
``t_{k+1}`` in RK4 steps of ``physics_dt`` (``Simulator.advance_to``: the physics tick nearest
each period boundary, so the sim clock never drifts).

Lockstep (as PX4 SITL's lockstep): the plant advances period ``k`` only once it has *accepted*
a command stamped ``>= t_k``, so a run is deterministic and as fast as the graph can go. Real
time: a wall-clock timer advances one period each ``1 / control_rate_hz`` s with the latest
command.

Commands (:meth:`PlantCore.offer`) follow :mod:`trt_common.freshness` by the plant's clock: a
command stamped more than a period and a half after the current period, or not newer than the
last one accepted, is rejected and counted (a resend of the last one is a repeat and is
ignored). Commands with NaN/Inf, negative thrust, thrust above ``thrust_max`` or tilt beyond
``tilt_limit`` are rejected and counted; the last valid command is held. Before the first valid
command the plant holds the thesis TRT trim ``u0`` (sec. 5.2), so it hovers (ideally) on its own.

Command loss (``command_timeout_s`` > 0, the real-time plant): when no command has been accepted
for longer than that (sim time, counted from the start before the first), the motors stop as
ESCs do on signal loss (thrust 0, servos hold their last tilt) until a command is accepted
again; ``stats.command_lost_periods`` and ``stats.command_loss_episodes`` count it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from trt_common.freshness import INVALID, USE, InputStream
from trt_common.jit import njit

from .params import default_params
from .sensors import DUE_BARO, DUE_IMU, DUE_MAG, DUE_TRUTH, SensorSuite
from .simulator import Simulator, initial_state
from .trim import trim

if TYPE_CHECKING:
    from collections.abc import Sequence

    from trt_sim.params import VehicleParams

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class PlantConfig:
    """Timing, sensor and initial-state settings of the plant (defaults: config/plant.yaml)."""

    control_rate_hz: int = 300               # Hz, control period (thesis main loop, sec. 6.4)
    physics_dt: float = 1e-3                 # s, RK4 step (1 kHz)
    imu_rate_hz: int = 300                   # Hz, MPU6050 sample rate (must divide the above)
    mag_rate_hz: int = 75                    # Hz, HMC5883L output rate (75 Hz max)
    baro_rate_hz: int = 50                   # Hz, MS5611 conversions at OSR 4096
    ground_truth_rate_hz: int = 300          # Hz, /trt/ground_truth
    seed: int = 0                            # sensor noise seed
    ideal_sensors: bool = False              # True: sensors report the truth
    initial_position: tuple = (0.0, 0.0, 1.0)   # m, world
    initial_attitude: tuple = (0.0, 0.0, 0.0)   # rad, thesis Euler convention (eq. 3.2)
    hold_s: float = 0.0                      # s, vehicle held still at the start (on a stand)
    command_timeout_s: float = 0.0           # s, command loss -> motors stop; 0 = never

    def __post_init__(self) -> None:
        """Validate rates and the initial state; errors name the field."""
        if not (isinstance(self.control_rate_hz, int) and 1 <= self.control_rate_hz <= 10000):
            raise ValueError('control_rate_hz: integer in [1, 10000], '
                             f'got {self.control_rate_hz}')
        if not (0 < self.physics_dt <= 1.0 / self.control_rate_hz):
            raise ValueError('physics_dt: must be in (0, 1/control_rate_hz], '
                             f'got {self.physics_dt}')
        for name in ('imu_rate_hz', 'mag_rate_hz', 'baro_rate_hz', 'ground_truth_rate_hz'):
            rate = getattr(self, name)
            if not (isinstance(rate, int) and rate > 0 and self.control_rate_hz % rate == 0):
                raise ValueError(f'{name}: must be a positive integer dividing control_rate_hz '
                                 f'({self.control_rate_hz}), got {rate}')
        if not (0.0 <= self.hold_s < 1e6):
            raise ValueError(f'hold_s: must be >= 0 s, got {self.hold_s}')
        if not (0.0 <= self.command_timeout_s < 1e6):
            raise ValueError(f'command_timeout_s: must be >= 0 s, got {self.command_timeout_s}')
        for name in ('initial_position', 'initial_attitude'):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f'{name}: expected 3 finite numbers, got {getattr(self, name)}')

    def decimation(self, rate_hz: int) -> int:
        """Control periods between samples of a stream at ``rate_hz``."""
        return self.control_rate_hz // rate_hz


@dataclass
class CommandStats:
    """Counts of commands received by the plant."""

    accepted: int = 0
    rejected: int = 0
    last_reject_reason: str = ''
    reasons: dict = field(default_factory=dict)
    command_lost_periods: int = 0     # periods flown with the motors stopped (command loss)
    command_loss_episodes: int = 0


class PlantCore:
    """Simulator + sensors + schedule + command checks; the plant node is a thin shell on it."""

    def __init__(self, params: VehicleParams | None = None,
                 config: PlantConfig | None = None) -> None:
        self.params = params if params is not None else default_params()
        self.config = config if config is not None else PlantConfig()
        self.sim = Simulator(self.params, dt=self.config.physics_dt)
        self.sensors = SensorSuite(self.params, seed=self.config.seed,
                                   ideal=self.config.ideal_sensors)
        self.hover_u = trim(self.params, 'trt').u0
        command_ok(np.zeros(6), 1.0, 1.0)        # load the numba kernel now, not mid-flight
        self.stats = CommandStats()
        self.k = 0
        self._hold_end_ns = int(round(self.config.hold_s * NS_PER_S))
        c = self.config
        self._streams = tuple((bit, c.decimation(rate)) for bit, rate in (
            (DUE_IMU, c.imu_rate_hz), (DUE_MAG, c.mag_rate_hz), (DUE_BARO, c.baro_rate_hz),
            (DUE_TRUTH, c.ground_truth_rate_hz)))
        self._imu_dt = 1.0 / c.imu_rate_hz
        self._rate_hz = c.control_rate_hz
        a = self.params.actuators
        self._limits = (a.thrust_max * (1 + 1e-9), a.tilt_limit * (1 + 1e-9))  # (N, rad)
        self._held = None              # the command held (N, rad), see held_u
        self._held_checked = False     # True: submit() checked and copied it
        self._held_view = None         # held_u's read-only view of it, made when asked
        period_ns = NS_PER_S / c.control_rate_hz
        self.commands = InputStream('/trt/actuator_command', period_ns,
                                    max(c.command_timeout_s, 1.0 / c.control_rate_hz) * NS_PER_S)
        self._timeout = c.command_timeout_s > 0
        self._lost = False
        self.reset()

    # ------------------------------------------------------------------ time
    def period_start_ns(self, k: int) -> int:
        """Sim time [ns] at which control period ``k`` starts."""
        return (k * NS_PER_S) // self._rate_hz

    @property
    def time_ns(self) -> int:
        """Sim time [ns] of the current period's start (what the next outputs are stamped)."""
        return (self.k * NS_PER_S) // self._rate_hz

    # ------------------------------------------------------------------ commands
    def check_command(self, u: np.ndarray, armed: bool = True) -> str:
        """Return '' if ``u`` = [F1 F2 F3 a1 a2 a3] (N, rad) is acceptable, else the reason."""
        u = np.asarray(u, dtype=float)
        if u.shape != (6,):
            return f'expected 6 values, got {u.shape}'
        vals = u.tolist()              # six Python floats: the checks below without numpy calls
        if not all(map(math.isfinite, vals)):
            return 'NaN or Inf in command'
        a = self.params.actuators
        thrust, tilt = vals[:3], [abs(v) for v in vals[3:]]
        if min(thrust) < 0.0:
            return f'negative thrust {min(thrust):.4g} N'
        if max(thrust) > a.thrust_max * (1 + 1e-9):
            return f'thrust {max(thrust):.4g} N above thrust_max {a.thrust_max:.4g} N'
        if max(tilt) > a.tilt_limit * (1 + 1e-9):
            return (f'tilt {math.degrees(max(tilt)):.3g} deg beyond the limit '
                    f'{math.degrees(a.tilt_limit):.3g} deg')
        return ''

    def offer(self, t_ns: int, u: np.ndarray, armed: bool = True) -> str:
        """A command stamped ``t_ns`` [ns]: the freshness rule, then :meth:`submit`.

        Returns the verdict of :mod:`trt_common.freshness`: ``USE`` (accepted and held),
        ``INVALID`` (values rejected, counted in ``stats``), ``REPEAT``, ``OLD`` or ``FUTURE``
        (ignored; counted in ``commands.counts``).
        """
        u = np.asarray(u, dtype=float)
        ok = u.shape == (6,) and command_ok(u, *self._limits)
        verdict = self.commands.check(t_ns, self.time_ns, ok)
        if verdict is USE:
            self.submit(u, armed)
        elif verdict is INVALID:
            self.submit(u, armed)             # counts the rejection and its reason
        return verdict

    def submit(self, u: np.ndarray, armed: bool = True) -> bool:
        """Offer a command; returns True if accepted (then held), False if rejected (counted)."""
        u = np.asarray(u, dtype=float)
        if u.shape == (6,) and command_ok(u, *self._limits):
            reason = ''                        # the common case, without check_command's cost
        else:
            reason = self.check_command(u, armed)
        if reason:
            self.stats.rejected += 1
            self.stats.last_reject_reason = reason
            key = reason.split(' ')[0]
            self.stats.reasons[key] = self.stats.reasons.get(key, 0) + 1
            return False
        u = np.array(u, dtype=float)
        if not armed:
            u[:3] = 0.0
            u[3:] = 0.0
        self._held, self._held_checked, self._held_view = u, True, None
        self.stats.accepted += 1
        return True

    @property
    def held_u(self) -> np.ndarray:
        """The command held, ``[F1 F2 F3 a1 a2 a3]`` (N, rad): a read-only view.

        Set it to hold another command without :meth:`submit`'s checks and counts (it is then
        checked at each :meth:`advance`, as any command given to the simulator).
        """
        view = self._held_view
        if view is None:
            view = self._held_view = np.asarray(self._held, dtype=float).view()
            view.flags.writeable = False
        return view

    @held_u.setter
    def held_u(self, u: np.ndarray) -> None:
        self._held, self._held_checked, self._held_view = u, False, None

    # ------------------------------------------------------------------ stepping
    @property
    def holding(self) -> bool:
        """True while the vehicle is held still at the start (``hold_s``)."""
        return self.time_ns < self._hold_end_ns

    def advance(self) -> int:
        """Advance one control period with the held command; returns the new period index.

        During the start-up hold the vehicle stays where it is (as on a stand: sensors sample a
        still vehicle, so the estimator calibrates on honest data) and only time moves on.
        """
        self.k = k = self.k + 1
        t_ns = (k * NS_PER_S) // self._rate_hz           # self.time_ns
        if t_ns < self._hold_end_ns:                      # self.holding
            self._reset_ns = t_ns
            return k
        held, checked = self._held, self._held_checked
        if self._timeout and self._command_lost():
            held, checked = self._stopped(held), False
        # a command submit() checked is not checked again; one set from outside is
        self.sim.advance_to(held, (t_ns - self._reset_ns) / NS_PER_S, check=not checked)
        return k

    def _command_lost(self) -> bool:
        """Command loss at the period just ended (module docstring); counts it."""
        c = self.commands
        start = self.time_ns - (NS_PER_S // self._rate_hz)     # the period just flown
        age = start - (c.last_used_ns if c.last_used_ns is not None else 0)
        lost = age > c.timeout_ns
        if lost:
            self.stats.command_lost_periods += 1
            if not self._lost:
                self.stats.command_loss_episodes += 1
        self._lost = lost
        return lost

    @staticmethod
    def _stopped(u: np.ndarray) -> np.ndarray:
        """``u`` with the motors stopped and the servos where they were."""
        out = np.array(u, dtype=float)
        out[:3] = 0.0
        return out

    def reset(self, position: Sequence[float] | None = None,
              attitude: Sequence[float] | None = None) -> None:
        """Put the vehicle back at rest at the initial state; sim time keeps running forward."""
        c = self.config
        pos = c.initial_position if position is None else position
        att = c.initial_attitude if attitude is None else attitude
        self._reset_ns = self.time_ns
        self.sim.reset(initial_state(position=pos, euler=att), actuator0=self.hover_u)
        self.held_u = self.hover_u.copy()

    # ------------------------------------------------------------------ outputs
    def outputs(self) -> dict:
        """What is due at the current period, as arrays in SI units.

        Keys (present only when due): ``imu`` (gyro rad/s, accel m/s^2), ``mag`` (T),
        ``baro`` (Pa), ``ground_truth`` (``(x (13,), world acceleration (3,), actuator (6,))``,
        see :meth:`ground_truth` for it by name); always ``t_ns``. The arrays are live views
        that the next period overwrites. Draws the sensors' noise: call once per period
        (:meth:`sample_period` is the same without the dict).
        """
        t_ns, due, x, accel, act, r = self.sample_period()
        out = {'t_ns': t_ns}
        if due & DUE_IMU:
            out['imu'] = (r[0:3], r[3:6])
        if due & DUE_MAG:
            out['mag'] = r[6:9]
        if due & DUE_BARO:
            out['baro'] = float(r[9])
        if due & DUE_TRUTH:
            out['ground_truth'] = (x, accel, act)
        return out

    def sample_period(self) -> tuple:
        """The current period's samples: ``(t_ns, due, x, accel, actuator, readings)``.

        ``due``: bits ``DUE_IMU | DUE_MAG | DUE_BARO | DUE_TRUTH`` of the streams with a sample
        at this period (each at its rate). ``x`` (13,), ``accel`` (3,) world acceleration
        [m/s^2] and ``actuator`` (6,) are the simulator's live arrays; ``readings`` (10,) is
        :meth:`SensorSuite.sample_state`'s (gyro, accel, field, pressure; entries of streams not
        due are stale). All in one numba call for the sensors, so the plant node's period is a
        few calls; it draws the sensors' noise, so call it once per period.
        """
        k = self.k
        due = 0
        for bit, decimation in self._streams:
            if k % decimation == 0:
                due |= bit
        x, accel, act = self.sim.live_arrays()
        readings = self.sensors.sample_state(x, accel, self.params.g, due, self._imu_dt)
        return self.time_ns, due, x, accel, act, readings

    def ground_truth(self) -> dict:
        """Ground-truth state: position, velocity, quaternion, Euler, rates, accel, actuators."""
        sim = self.sim
        act = sim.actuator
        return {'position': sim.position, 'velocity': sim.velocity,
                'quaternion': sim.quaternion, 'euler': sim.attitude_euler,
                'omega': sim.omega, 'acceleration': sim.acceleration_world,
                'thrust': act[:3], 'tilt': act[3:]}


@njit(cache=True)
def command_ok(u: np.ndarray, thrust_max: float, tilt_limit: float) -> bool:
    """True exactly when :meth:`PlantCore.check_command` accepts ``u`` (6,).

    Finite, thrust in ``[0, thrust_max]``, ``|tilt| <= tilt_limit`` (the bounds given with
    check_command's tolerance).
    """
    for i in range(6):
        if not math.isfinite(u[i]):
            return False
    for i in range(3):
        if u[i] < 0.0 or u[i] > thrust_max or abs(u[3 + i]) > tilt_limit:
            return False
    return True
