"""The graph's loop without ROS: plant core, its sensors and schedule, estimator, controller.

What ``trt fly`` runs, period by period, in one Python loop (no middleware, no recorder): the
plant (``trt_sim.plant.PlantCore``: start hold, IMU at 300 Hz, magnetometer at 75 Hz, barometer
at 50 Hz, ground truth), an estimator fed the samples the plant publishes (the EKF also gets
the barometer, magnetometer and the command of the period before), the controller on the
estimate (or on ground truth with ``estimator=None``), and the setpoint of ``setpoint_fn``.
For the estimator's tests and benchmarks: seeds, model mismatch and faults in seconds, not
minutes. The scripted pilot's RC frames and the setpoint mapper are left out: the setpoint
reaches the controller each period as the pilot's 50 Hz frames would (``setpoint_hz``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from trt_control.controller import Controller, ControllerConfig, Setpoint
from trt_control.thrust_drag_ekf import NE
from trt_control.velocity_hold import VelocityHold
from trt_sim.sensors import DUE_BARO, DUE_IMU, DUE_MAG, altitude_from_pressure

if TYPE_CHECKING:
    from collections.abc import Callable

    from trt_control.estimator import AttitudeEstimator
    from trt_control.lqr import GainSet
    from trt_control.steady_ekf import SteadyStateEkf
    from trt_control.thrust_drag_ekf import ThrustDragEkf
    from trt_control.velocity_hold import VelocityHoldConfig
    from trt_sim.params import VehicleParams


@dataclass
class LoopTrace:
    """A run, one row per control period (``n``): what happened and what was estimated.

    t [s]; truth: position, velocity [m/s] world, euler [rad] (eq. 3.2), q (n, 4); estimate:
    est_euler [rad], est_velocity, est_position, est_q, est_std (n, NE) error-state sigmas
    (NaN for filters without them), valid (bool); u (n, 6) commands; mode (controller).
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    euler: np.ndarray
    q: np.ndarray
    est_euler: np.ndarray
    est_velocity: np.ndarray
    est_position: np.ndarray
    est_q: np.ndarray
    est_std: np.ndarray
    valid: np.ndarray
    u: np.ndarray
    mode: np.ndarray


def attitude_error(q_true: np.ndarray, q_est: np.ndarray) -> np.ndarray:
    """Attitude error [rad] (n, 3): the rotation vector of ``q_true^-1 (x) q_est`` (body)."""
    qt = np.asarray(q_true, float)
    qe = np.asarray(q_est, float)
    w1, x1, y1, z1 = qt[:, 0], -qt[:, 1], -qt[:, 2], -qt[:, 3]
    w2, x2, y2, z2 = qe.T
    w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    x = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    y = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    z = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
    sign = np.where(w < 0, -1.0, 1.0)
    v = np.stack([x, y, z], axis=1) * sign[:, None]
    s = np.linalg.norm(v, axis=1)
    ang = 2 * np.arctan2(s, np.abs(w))
    scale = np.where(s > 1e-15, ang / np.where(s > 1e-15, s, 1.0), 2.0)
    return v * scale[:, None]


class _Ekf:
    """Adapter: the EKF as the loop's estimator."""

    def __init__(self, ekf: ThrustDragEkf) -> None:
        self.f = ekf

    def feed(self, t_ns: int, due: int, r: np.ndarray) -> None:
        f = self.f
        if due & DUE_IMU:
            f.imu(t_ns, r[0:6])
        if due & DUE_MAG:
            f.mag(t_ns, r[6:9])
        if due & DUE_BARO:
            f.baro(t_ns, altitude_from_pressure(float(r[9])))

    def command(self, t_ns: int, u: np.ndarray) -> None:
        self.f.command(t_ns, u)

    def estimate(self) -> tuple:
        f = self.f
        return (f.valid, f.euler(), f.rates, f.velocity, f.position, f.q, f.std())


class _Attitude:
    """Adapter: a complementary, Mahony or Madgwick ``AttitudeEstimator``."""

    def __init__(self, est: AttitudeEstimator, dt: float) -> None:
        self.e, self.dt = est, dt
        self._nan = np.full(3, math.nan)

    def feed(self, t_ns: int, due: int, r: np.ndarray) -> None:
        if due & DUE_IMU:
            self.e.step(np.array(r[0:6]), self.dt)

    def command(self, t_ns: int, u: np.ndarray) -> None:
        pass

    def estimate(self) -> tuple:
        e = self.e
        return (e.calibrated, e.euler, e.rates, self._nan, self._nan, e.q,
                np.full(NE, math.nan))


def make_estimator(estimator: AttitudeEstimator | ThrustDragEkf | SteadyStateEkf,
                   dt: float = 1.0 / 300.0) -> _Attitude | _Ekf:
    """The loop's adapter for an ``AttitudeEstimator``, ``ThrustDragEkf`` or ``SteadyStateEkf``.

    (``SteadyStateEkf``, the firmware's filter, has the EKF's interface.)
    """
    from trt_control.steady_ekf import SteadyStateEkf
    from trt_control.thrust_drag_ekf import ThrustDragEkf

    if isinstance(estimator, (ThrustDragEkf, SteadyStateEkf)):
        return _Ekf(estimator)
    return _Attitude(estimator, dt)


def run_sensor_loop(duration: float, estimator: AttitudeEstimator | ThrustDragEkf | None = None,
                    params: VehicleParams | None = None, seed: int = 0,
                    setpoint_fn: Callable[[float], Setpoint] | None = None,
                    gains: GainSet | None = None, hold_s: float = 0.5,
                    position0: tuple = (0.0, 0.0, 1.0), euler0: tuple = (0.0, 0.0, 0.0),
                    ideal_sensors: bool = False, velocity_hold: VelocityHoldConfig | None = None,
                    fault: Callable | None = None,
                    sensor_fault: Callable | None = None) -> LoopTrace:
    """Fly ``duration`` s of sim time (after ``hold_s``'s start hold is part of it).

    ``estimator``: a ``ThrustDragEkf`` or ``AttitudeEstimator`` (None: the controller flies on
    ground truth); ``params``: the plant's ``VehicleParams`` (default: the defaults with rotor
    drag, as ``trt fly``); ``setpoint_fn(t) -> Setpoint`` (default hover); ``velocity_hold``: a
    :class:`~trt_control.velocity_hold.VelocityHold` config to fly with (None: off);
    ``fault(t, estimator)``: called each period before the estimator is fed;
    ``sensor_fault(t, due, readings)``: may change the period's readings (10,) in place
    (gyro, accel, field, pressure) before the estimator sees them (fault injection).
    Returns a :class:`LoopTrace`.
    """
    from trt_control import lqr
    from trt_sim.params import default_params
    from trt_sim.plant import PlantConfig, PlantCore

    p = params if params is not None else default_params().with_effects(rotor_drag=True)
    gains = gains if gains is not None else lqr.design_from_config()
    plant = PlantCore(p, PlantConfig(seed=int(seed), ideal_sensors=bool(ideal_sensors),
                                     initial_position=tuple(position0),
                                     initial_attitude=tuple(euler0), hold_s=float(hold_s)))
    cfg = ControllerConfig(thrust_max=float(p.actuators.thrust_max))
    ctrl = Controller(gains, cfg, velocity_hold=(VelocityHold(velocity_hold)
                                                 if velocity_hold is not None else None))
    est = make_estimator(estimator, cfg.dt) if estimator is not None else None
    n = int(round(duration * cfg.loop_hz))
    rows = {k: np.zeros((n, w)) for k, w in (
        ('position', 3), ('velocity', 3), ('euler', 3), ('q', 4), ('est_euler', 3),
        ('est_velocity', 3), ('est_position', 3), ('est_q', 4), ('est_std', NE), ('u', 6))}
    t_arr, valid, mode = np.zeros(n), np.zeros(n, bool), np.zeros(n, int)
    att = np.zeros(6)
    sp_last = None
    for i in range(n):
        t_ns, due, x, _acc, _act, r = plant.sample_period()
        t = t_ns * 1e-9
        if fault is not None:
            fault(t, estimator)
        sp = setpoint_fn(t) if setpoint_fn is not None else Setpoint()
        if sensor_fault is not None:
            r = r.copy()
            sensor_fault(t, due, r)
        if est is not None:
            est.feed(t_ns, due, r)
            ok, eul, rates, v_est, p_est, q_est, std = est.estimate()
            rows['est_euler'][i] = eul
            rows['est_velocity'][i] = v_est
            rows['est_position'][i] = p_est
            rows['est_q'][i] = q_est
            rows['est_std'][i] = std
            valid[i] = ok
            if ok:
                att[0:3], att[3:6] = eul, rates
            attitude = att if ok else None
            velocity = v_est if ok and np.all(np.isfinite(v_est)) else None
        else:
            att[0:3] = plant.sim.attitude_euler
            att[3:6] = x[10:13]
            attitude, velocity = att, x[3:6]
            valid[i] = True
        mode[i] = ctrl.run_period(t, attitude, sp if sp is not sp_last else None, x[2],
                                  velocity=velocity)
        sp_last = sp
        u = ctrl.u.copy()
        t_arr[i] = t
        rows['position'][i] = x[0:3]
        rows['velocity'][i] = x[3:6]
        rows['q'][i] = x[6:10]
        rows['euler'][i] = plant.sim.attitude_euler
        rows['u'][i] = u
        if est is not None:
            est.command(t_ns, u)
        plant.submit(u)
        plant.advance()
    return LoopTrace(t=t_arr, valid=valid, mode=mode, **rows)
