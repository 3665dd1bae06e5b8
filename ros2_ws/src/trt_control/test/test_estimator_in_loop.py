"""Estimator in the loop: with rotor drag the accelerometer observes tilt and hover stays level.

Setup: 30 s hover under the LQR, the complementary filter fed by trt_sim's noisy MPU6050
(seeds 0..2), the plant with ``effects.rotor_drag`` (trt_sim dynamics.rotor_drag, coefficient
``c = aero.rotor_drag_coeff`` s/m).

Why the thesis model (no drag) cannot work: the accelerometer measures the specific force
``sum f_i / m`` in body axes, i.e. always the thrust direction, so a tilt error never shows up;
with the integral action the true tilt drifts (~0.4 deg/s) and the vehicle accelerates away.

With rotor drag (small angles, thrust ~ m g, estimate held at level by the controller; per
tilt axis, signs as for roll with ``v`` the velocity it drives):

- the drag force per unit weight is ``-c v`` in the rotor plane, so the accelerometer's tilt
  reading is ``phi_m = c v + beta`` (``beta`` the accelerometer turn-on bias angle, ``b / g``);
- the filter rotates the estimate toward it at the rate ``K = acc_gain * loop_hz`` (1.5 1/s);
  the controller cancels that, so the true tilt moves as ``phi' = -K (c v + beta)``;
- the translation is ``v' = g phi - c g v``.

Steady state (no filter dynamics needed): the measured specific force (with bias) lies along
the estimated up = body z, so ``-c (T / m) v_h + b_h = 0`` with ``T ~ m g``:
``v_h = b_h / (c g)`` (body axes; yaw stays ~0), and the true roll,
pitch are the bias angle ``(-b_y / g, b_x / g)`` (the residual error of any accelerometer-aided
estimator). The loop
``s^2 + c g s + K c g`` has ``w_n = 0.66 rad/s``, ``zeta = 0.22``. Calibration at rest puts the
bias into the initial estimate, so the loop starts at ``phi = -beta``, ``v = 0``; the tilt peaks
at ``(1 + (K / w_d) exp(-sigma t_p) sin(w_d t_p)) |beta|`` = 2.66 ``|beta|`` at ``t_p`` = 2.1 s.
Bounds: per seed ``max tilt <= 1.1 * 2.66 |beta| + 0.2 deg`` (10 % for the non-ideal inner
loop, 0.2 deg for noise, gyro-bias residual ~0.02 deg and accelerometer bias walk ~0.03 deg);
overall 3 deg (a 3-sigma bias 0.15 / g = 0.88 deg per axis gives 2.34 deg per axis). The drift
speed is a first-order lag of the tilt (gain ``1 / c``), so ``|v| <= max tilt / c``.
"""
import math

import numpy as np
import pytest

from trt_control import lqr
from trt_control.closed_loop import run_closed_loop
from trt_control.estimator import estimator_from_config

DURATION = 30.0  # s


@pytest.fixture(scope='module')
def gains():
    return lqr.design_from_config()


def _run(gains, params, seed):
    """Closed loop with the estimator; returns trace, tilt (rad) per sample, 1 s mean velocity."""
    est = estimator_from_config(filter='complementary')
    tr = run_closed_loop(gains, DURATION, params=params, estimator=est, sensor_seed=seed)
    assert tr.t[-1] == pytest.approx(DURATION - est.dt)  # the run did not stop early
    tilt = np.arccos(np.cos(tr.euler[:, 0]) * np.cos(tr.euler[:, 1]))
    n = int(round(1.0 / est.dt))
    v = (tr.position[n:] - tr.position[:-n]) / (n * est.dt)
    return tr, tilt, v, est


def _peak_factor(k, c, g):
    """Peak |tilt| / |beta| of the drag + filter loop (module docstring)."""
    sigma = 0.5 * c * g
    wn = math.sqrt(k * c * g)
    wd = math.sqrt(wn * wn - sigma * sigma)
    tp = math.atan2(wd, sigma) / wd
    return 1.0 + k / wd * math.exp(-sigma * tp) * math.sin(wd * tp)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_rotor_drag_makes_tilt_observable(gains, seed):
    from trt_sim.params import load_params
    from trt_sim.sensors import SensorSuite

    p = load_params().with_effects(rotor_drag=True)
    c, g = p.aero.rotor_drag_coeff, p.g
    b = SensorSuite(p, seed=seed).imu.accel_bias  # the turn-on bias the run's IMU has
    beta = np.array([-b[1] / g, b[0] / g])        # rad, roll and pitch it makes the filter hold
    tr, tilt, v, est = _run(gains, p, seed)
    factor = _peak_factor(est.acc_gain / est.dt, c, g)
    assert 2.5 < factor < 2.8  # 2.66 with the default gains and coefficient
    assert np.max(tilt) <= 1.1 * factor * np.linalg.norm(beta) + math.radians(0.2)
    assert np.max(np.abs(tr.euler[:, :2])) <= math.radians(3.0)
    # steady state (t > 15 s): true attitude = accelerometer-bias angle, v = b_h / (c g)
    late = tr.t > 15.0
    assert np.allclose(tr.euler[late, :2].mean(axis=0), beta, atol=math.radians(0.15))
    late_v = tr.t[:len(v)] > 15.0
    assert np.allclose(v[late_v, :2].mean(axis=0), b[:2] / (c * g), atol=0.05)
    # drift speed bounded by the tilt through the drag lag, and not growing
    speed = np.hypot(v[:, 0], v[:, 1])
    assert np.max(speed) <= 1.1 * np.max(tilt) / c
    assert np.max(speed[late_v]) <= 1.5 * np.linalg.norm(b[:2]) / (c * g) + 0.1


def test_without_rotor_drag_tilt_is_unobservable(gains):
    """The thesis model: same run, seed 0, the true tilt leaves the bound and the drift grows."""
    from trt_sim.params import load_params

    _tr, tilt, v, _ = _run(gains, load_params(), 0)
    assert np.max(tilt) > math.radians(3.0)
    speed = np.hypot(v[:, 0], v[:, 1])
    assert speed[-1] > 5.0 and speed[-1] > 2.0 * speed[len(speed) // 2]
