"""Closed loop without ROS: trt_sim's nonlinear plant + this package's controller (and estimator).

Used by the tests (hover recovery, sec. 5.8 pitch tracking) and by
``benchmarks/bench_robustness.py``. The plant is ``trt_sim.simulator.Simulator`` (RK4, 1 kHz);
the controller runs at its ``loop_hz`` (300 Hz) with zero-order hold between periods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from trt_control.controller import Controller, ControllerConfig, Setpoint

if TYPE_CHECKING:
    from collections.abc import Callable

    from trt_control.estimator import AttitudeEstimator
    from trt_control.lqr import GainSet
    from trt_sim.params import VehicleParams


@dataclass
class Trace:
    """Time series of a closed-loop run, sampled at the control rate.

    t [s] (n,), euler [rad] (n, 3), rates [rad/s] (n, 3), position [m] (n, 3), u [N, rad]
    (n, 6), reference (n, 3) (roll [rad], pitch [rad], yaw rate [rad/s]), estimate [rad] (n, 3)
    (what the controller saw), mode (n,).
    """

    t: np.ndarray
    euler: np.ndarray
    rates: np.ndarray
    position: np.ndarray
    u: np.ndarray
    reference: np.ndarray
    estimate: np.ndarray
    mode: np.ndarray


def run_closed_loop(gains: GainSet, duration: float, params: VehicleParams | None = None,
                    euler0: tuple = (0.0, 0.0, 0.0),
                    setpoint_fn: Callable[[float], Setpoint] | None = None,
                    controller_config: ControllerConfig | None = None,
                    estimator: AttitudeEstimator | None = None, sensor_seed: int = 0,
                    physics_dt: float = 1e-3, position0: tuple = (0.0, 0.0, 10.0),
                    true_params: VehicleParams | None = None) -> Trace:
    """Fly the nonlinear model under the controller for ``duration`` s.

    Args:
        gains: :class:`~trt_control.lqr.GainSet`.
        duration: run length [s].
        params: trt_sim ``VehicleParams`` of the plant (default parameters).
        euler0: initial Euler angles [rad] (eq. 3.2), rates zero.
        setpoint_fn: ``f(t) -> Setpoint`` (default hover).
        controller_config: :class:`ControllerConfig` (default: thrust_max from ``params``).
        estimator: an :class:`~trt_control.estimator.AttitudeEstimator` fed by trt_sim's
            ``SensorSuite`` (seeded by ``sensor_seed``); None feeds the true attitude and rates.
        physics_dt: plant step [s].
        position0: initial position [m] (world, z up).
        true_params: alias of ``params`` kept for clarity in robustness runs.

    Returns:
        :class:`Trace` sampled at the control rate. A run whose state goes non-finite stops early.
    """
    from trt_sim.params import default_params
    from trt_sim.simulator import Simulator, initial_state

    p = true_params if true_params is not None else (params if params is not None
                                                     else default_params())
    cfg = controller_config if controller_config is not None else ControllerConfig(
        thrust_max=float(p.actuators.thrust_max), tilt_limit=float(p.actuators.tilt_limit))
    ctrl = Controller(gains, cfg)
    sim = Simulator(p, dt=physics_dt)
    sim.reset(initial_state(position=position0, euler=euler0))
    sensors = None
    if estimator is not None:
        from trt_sim.sensors import SensorSuite
        sensors = SensorSuite(p, seed=sensor_seed)
    dt = cfg.dt
    n = int(round(duration / dt))
    rec = {k: [] for k in ('t', 'euler', 'rates', 'position', 'u', 'reference', 'estimate',
                           'mode')}
    u = np.array(gains.u0, dtype=float)
    for k in range(n):
        t = k * dt
        sp = setpoint_fn(t) if setpoint_fn is not None else Setpoint()
        if sensors is not None:
            meas = sensors.sample(sim, dt)
            out = estimator.update(meas['gyro'], meas['accel'], dt)
            if out is None:
                att, w = None, None
                if not estimator.calibrated:
                    att, w = sim.attitude_euler, sim.omega  # start-up before calibration ends
            else:
                att, w = out.euler, out.rates
        else:
            att, w = sim.attitude_euler, sim.omega
        u, status = ctrl.update(t, att, w, sp)
        rec['t'].append(t)
        rec['euler'].append(sim.attitude_euler)
        rec['rates'].append(sim.omega)
        rec['position'].append(sim.position)
        rec['u'].append(u)
        rec['reference'].append([sp.roll, sp.pitch, sp.yaw_rate])
        rec['estimate'].append(att if att is not None else [math.nan] * 3)
        rec['mode'].append(status.mode)
        try:
            sim.advance_to(u, t + dt)
        except ValueError:
            break
        if not np.all(np.isfinite(sim.state)):
            break
    return Trace(**{k: np.array(v, dtype=float) for k, v in rec.items()})


def pitch_test_reference(t: float, amplitude: float = 0.1, period: float = 4.0, t0: float = 1.0,
                         pause: float = 2.0, points: int = 9) -> float:
    """Sec. 5.8 reference: two periods of a 9-point sampled sine, split by a 2 s pause [rad].

    The sine ``A sin(2 pi (t - t_s) / period)`` is sampled at ``points`` per period (zero-order
    hold) over [t0, t0 + period) and [t0 + period + pause, t0 + 2 period + pause); 0 elsewhere.
    """
    for start in (t0, t0 + period + pause):
        if start <= t < start + period:
            k = math.floor((t - start) / period * points)
            return amplitude * math.sin(2 * math.pi * k / points)
    return 0.0


def phase_lag(t: np.ndarray, ref: np.ndarray, y: np.ndarray, period: float) -> tuple[float, float]:
    """Phase lag [deg] and gain of ``y`` behind ``ref`` at frequency 1/period (Fourier fit).

    Both signals are projected on ``sin`` and ``cos`` of ``2 pi t / period`` over the samples
    given (take whole periods); lag > 0 means ``y`` lags ``ref``.
    """
    w = 2 * math.pi / period
    s, c = np.sin(w * t), np.cos(w * t)
    zr = complex(np.dot(ref, s), np.dot(ref, c))
    zy = complex(np.dot(y, s), np.dot(y, c))
    ratio = zy / zr
    # y = |r| sin(wt - lag): projection on (sin, cos) is (cos lag, -sin lag).
    lag = -math.degrees(math.atan2(ratio.imag, ratio.real))
    return lag, abs(ratio)
