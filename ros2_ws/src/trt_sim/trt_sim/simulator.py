"""Simulator: the TRT plant stepped at a fixed physics rate (no ROS), for the plant node and tests.

Typical use at 300 Hz control / 1 kHz physics::

    sim = Simulator(load_params(), dt=1e-3)
    sim.reset()                      # at rest at the origin, level
    sim.advance_to(u, sim.time + 1 / 300)   # 3 or 4 physics steps, no drift of the clock
    sim.state, sim.attitude_euler, sim.actuator, sim.specific_force_body

State layout and equations: ``dynamics.py``; stepping core and actuator model: ``integrator.py``.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .integrator import FL_WIND, pack_params, run_steps
from .params import default_params
from .rotations import euler_from_quat, quat_from_euler
from .sensors import specific_force

if TYPE_CHECKING:
    from trt_sim.params import VehicleParams

DEFAULT_DT = 1e-3  # s, 1 kHz physics


def initial_state(position: tuple = (0.0, 0.0, 0.0), euler: np.ndarray | tuple = (0.0, 0.0, 0.0),
                  velocity: tuple = (0.0, 0.0, 0.0), omega: tuple = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Build a 13-state vector from position (m), Euler angles (rad, eq. 3.2), velocity, rates."""
    return np.concatenate([np.asarray(position, float), np.asarray(velocity, float),
                           quat_from_euler(*euler), np.asarray(omega, float)])


def _checked(u: np.ndarray) -> np.ndarray:
    """``u`` as a (6,) float array of finite values, or ``ValueError``."""
    u = np.asarray(u, dtype=float)
    if u.shape != (6,) or not all(map(math.isfinite, u.tolist())):
        raise ValueError('u: expected 6 finite values [F1, F2, F3, a1, a2, a3]')
    return u


class Simulator:
    """Fixed-step RK4 plant of eq. 3.5 to 3.10 with the optional effects of sec. 3.3.

    ``params`` VehicleParams (default: package YAML); ``dt`` physics step in s (default 1e-3);
    ``seed`` seeds the gust generator (default ``params.aero.gust_seed``).
    """

    def __init__(self, params: VehicleParams | None = None, dt: float = DEFAULT_DT,
                 seed: int | None = None) -> None:
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError(f'dt: must be > 0 s, got {dt}')
        self.params = params if params is not None else default_params()
        self.dt = float(dt)
        self._P, self._flags = pack_params(self.params)
        self._seed = self.params.aero.gust_seed if seed is None else seed
        self._x = np.zeros(13)
        self._act = np.zeros(6)
        self._gust = np.zeros(3)
        self._v_prev = np.zeros(3)
        self._no_noise = np.zeros((0, 3))
        self._zero3 = np.zeros(3)
        self._acc = np.zeros(3)        # mean world acceleration of the last step (run_steps)
        self.reset()
        # Load (or compile) the numba kernel now: a zero-step call on scratch copies. Otherwise
        # the first step() pays it, e.g. 100+ ms in the middle of a --realtime flight.
        run_steps(self._x.copy(), self._act.copy(), np.zeros(6), 0, self.dt, self._P, self._flags,
                  self._gust.copy(), self._no_noise, self._v_prev.copy(), np.zeros(3))

    def reset(self, x0: np.ndarray | None = None, actuator0: np.ndarray | None = None,
              time: float = 0.0) -> None:
        """Reset to state ``x0`` (13,) (default: rest at the origin, level) and actuator (6,).

        ``actuator0`` is the initial effective ``[F1 F2 F3 a1 a2 a3]`` (N, rad; default zeros),
        which matters only when motor lag or servo slew is on.
        """
        x0 = initial_state() if x0 is None else np.array(x0, dtype=float)
        if x0.shape != (13,) or not np.all(np.isfinite(x0)):
            raise ValueError('x0: expected 13 finite values [pos, vel, quat wxyz, omega]')
        n = np.linalg.norm(x0[6:10])
        if n == 0:
            raise ValueError('x0: quaternion must be non-zero')
        x0[6:10] /= n
        self._x[:] = x0
        self._act[:] = 0.0 if actuator0 is None else np.asarray(actuator0, float)
        self._v_prev[:] = self._x[3:6]
        self._gust[:] = 0.0
        self._rng = np.random.default_rng(self._seed)
        self._steps = 0
        self._t0 = float(time)
        self._accel = None

    def step(self, u: np.ndarray, n_steps: int = 1) -> np.ndarray:
        """Hold command ``u`` (6,) = [F1 F2 F3 a1 a2 a3] (N, rad) for ``n_steps`` physics steps."""
        n_steps = int(n_steps)
        if n_steps < 0:
            raise ValueError(f'n_steps: must be >= 0, got {n_steps}')
        self._run(_checked(u), n_steps)
        return self._x.copy()

    def _run(self, u: np.ndarray, n: int) -> None:
        """``n`` >= 0 steps of a checked command ``u`` (6,) float array."""
        if n == 0:
            return
        noise = self._rng.standard_normal((n, 3)) if self._flags[FL_WIND] else self._no_noise
        run_steps(self._x, self._act, u, n, self.dt, self._P, self._flags, self._gust, noise,
                  self._v_prev, self._acc)
        self._steps += n
        self._accel = self._acc

    def advance_to(self, u: np.ndarray, t_target: float, check: bool = True) -> int:
        """Step with ``u`` until ``time`` is the tick nearest ``t_target`` (s); return steps.

        ``u`` is checked as in :meth:`step` (without its copy of the state); ``check=False``
        is for a caller that has checked it already: a (6,) float array of finite values.
        """
        n = int(round((t_target - self._t0) / self.dt)) - self._steps
        if n > 0:
            self._run(_checked(u) if check else u, n)
        return n if n > 0 else 0

    def live_arrays(self) -> tuple:
        """``(state (13,), acceleration_world (3,), actuator (6,))`` without copies.

        The simulator's own arrays (zeros for the acceleration before the first step): the
        next step overwrites them, so read them at once (the plant does, once per period).
        """
        return self._x, (self._zero3 if self._accel is None else self._accel), self._act

    @property
    def time(self) -> float:
        """Simulated time in s (steps times dt, no accumulated rounding)."""
        return self._t0 + self._steps * self.dt

    @property
    def state(self) -> np.ndarray:
        """Copy of the 13-state ``[pos, vel, quat wxyz, omega]`` (world m, m/s; body rad/s)."""
        return self._x.copy()

    @property
    def position(self) -> np.ndarray:
        """World position (3,) in m."""
        return self._x[0:3].copy()

    @property
    def velocity(self) -> np.ndarray:
        """World velocity (3,) in m/s."""
        return self._x[3:6].copy()

    @property
    def quaternion(self) -> np.ndarray:
        """Attitude quaternion ``[w, x, y, z]`` body to world."""
        return self._x[6:10].copy()

    @property
    def omega(self) -> np.ndarray:
        """Body rates ``[p, q, r]`` in rad/s."""
        return self._x[10:13].copy()

    @property
    def attitude_euler(self) -> np.ndarray:
        """Euler angles ``[phi, theta, psi]`` in rad, thesis convention ``Rx Ry Rz`` (eq. 3.2)."""
        return euler_from_quat(self._x[6:10])

    @property
    def actuator(self) -> np.ndarray:
        """Effective actuator state ``[F1 F2 F3 a1 a2 a3]`` (N, rad) after lag/slew/saturation."""
        return self._act.copy()

    @property
    def gust(self) -> np.ndarray:
        """Current gust velocity (3,) in m/s, world frame (zero unless effects.wind)."""
        return self._gust.copy()

    @property
    def acceleration_world(self) -> np.ndarray:
        """Mean world acceleration over the last step (3,), m/s^2 (0 on the ground, at rest)."""
        if self._accel is None:
            return np.zeros(3)
        return self._accel.copy()

    @property
    def specific_force_body(self) -> np.ndarray:
        """Specific force ``C_n^b (a - [0 0 -g])`` (3,) in m/s^2, what an accelerometer senses.

        Before the first step the body is assumed at rest (reads ``+g`` on the body z axis when
        level).
        """
        accel = (0.0, 0.0, 0.0) if self._accel is None else self._accel
        return specific_force(self._x[6:10], accel, self.params.g)
