"""Velocity hold (trt_control.velocity_hold): the law, its limits and signs, and in the loop."""

import math

import numpy as np
import pytest

from trt_control.controller import Setpoint
from trt_control.sensor_loop import run_sensor_loop
from trt_control.velocity_hold import (
    SP_FORWARD,
    SP_PITCH,
    SP_ROLL,
    SP_SIDEWAYS,
    VelocityHold,
    VelocityHoldConfig,
    velocity_hold_from_config,
)

CFG = VelocityHoldConfig(kp=0.5, ki=0.0, accel_limit=2.0, tilt_limit=math.radians(5.0),
                         attitude_limit=math.radians(2.0), accel_per_rad_forward=8.0,
                         accel_per_rad_sideways=2.0, g=10.0)


def _hold(v, yaw=0.0, sp=(0.0,) * 5, cfg=CFG, dt=0.01):
    h = VelocityHold(cfg)
    out = np.zeros(5)
    active = h.update(dt, v, yaw, np.array(sp, float), out)
    return active, out, h


def test_small_velocity_uses_the_rotor_tilt_only():
    """0.1 m/s in +x and -y: a = -kp v -> forward -0.05 / 8 rad, sideways +0.05 / 2 rad."""
    active, out, _ = _hold([0.1, -0.1, 0.0])
    assert active
    assert out[SP_FORWARD] == pytest.approx(-0.05 / 8.0)
    assert out[SP_SIDEWAYS] == pytest.approx(0.05 / 2.0)
    assert out[SP_PITCH] == 0.0 and out[SP_ROLL] == 0.0


def test_beyond_the_tilt_limit_the_body_attitude_takes_the_rest():
    """2 m/s in +y: the rear tilt saturates at 5 deg, the roll takes the rest.

    a_y = -1 m/s^2; the rear tilt gives 2 m/s^2 per rad; +y is moved by negative roll, so
    stopping a +y velocity rolls positive.
    """
    _, out, _ = _hold([0.0, 2.0, 0.0])
    side = -math.radians(5.0)
    assert out[SP_SIDEWAYS] == pytest.approx(side)
    rest = -1.0 - side * 2.0
    assert out[SP_ROLL] == pytest.approx(min(-rest / 10.0, math.radians(2.0)))
    assert out[SP_ROLL] > 0
    _, out, _ = _hold([-3.0, 0.0, 0.0])                    # pitch saturates too
    assert out[SP_FORWARD] == pytest.approx(1.5 / 8.0 if math.radians(5) > 1.5 / 8.0 else
                                            math.radians(5.0))
    assert out[SP_PITCH] == pytest.approx(math.radians(2.0))


def test_heading_frame():
    """At yaw 90 deg the body x axis is world y: world +x velocity is body -y."""
    _, out, _ = _hold([0.1, 0.0, 0.0], yaw=math.pi / 2)
    assert out[SP_FORWARD] == pytest.approx(0.0, abs=1e-12)
    assert out[SP_SIDEWAYS] == pytest.approx(0.05 / 2.0)


def test_moved_stick_or_no_velocity_hands_back_and_clears_the_integral():
    cfg = VelocityHoldConfig(ki=0.5)
    h = VelocityHold(cfg)
    out = np.zeros(5)
    for _ in range(10):
        assert h.update(0.1, [0.2, 0.0, 0.0], 0.0, np.zeros(5), out)
    assert h.ix > 0
    sp = np.array([0.0, 0.01, 0.0, 0.0, 0.0])              # pitch stick moved
    assert not h.update(0.1, [0.2, 0.0, 0.0], 0.0, sp, out)
    assert np.array_equal(out, sp) and h.ix == 0.0 and not h.active
    assert not h.update(0.1, None, 0.0, np.zeros(5), out)
    assert not h.update(0.1, [math.nan, 0.0, 0.0], 0.0, np.zeros(5), out)


def test_config_validation_and_yaml():
    with pytest.raises(ValueError, match=r'velocity_hold\.kp'):
        VelocityHoldConfig(kp=-1.0)
    with pytest.raises(ValueError, match='tilt_limit'):
        VelocityHoldConfig(tilt_limit=1.0)
    assert velocity_hold_from_config() is None               # off by default
    from trt_control.config import load_controller_config

    cfg = load_controller_config()
    cfg['velocity_hold']['enabled'] = True
    c = velocity_hold_from_config(cfg)
    # the trim of the TRT (sec. 5.2): F1 + F2 = 9.61 N, F3 = 2.35 N over 1.22 kg
    assert c.accel_per_rad_forward == pytest.approx(9.611 / 1.22, rel=1e-3)
    assert c.accel_per_rad_sideways == pytest.approx(2.353 / 1.22, rel=1e-3)


def _push(t):
    """A sideways and forward push 1 to 3 s, then sticks centred."""
    if 1.0 <= t < 3.0:
        return Setpoint(sideways=math.radians(3.0), forward=math.radians(1.0))
    return Setpoint()


def test_in_the_loop_on_ground_truth_it_stops_the_vehicle():
    """After a push, the hold brings the speed down faster than rotor drag alone.

    Drag alone decays the speed with 1 / (c g) = 3.4 s: 6 s after the push it keeps
    exp(-6 / 3.4) = 17 %. With the hold, ``v' = -(kp + c g) v - ki x``: poles at -0.79 and
    -0.10 1/s; the fast one is gone after 6 s (1 %), the slow one (the integral bringing
    the vehicle back toward where the push started) leaves a few per cent: under 10 %.
    """
    free = run_sensor_loop(9.0, None, setpoint_fn=_push)
    held = run_sensor_loop(9.0, None, setpoint_fn=_push, velocity_hold=VelocityHoldConfig())

    def speed(tr):
        return np.hypot(tr.velocity[:, 0], tr.velocity[:, 1])

    peak = speed(free)[free.t < 3.1].max()
    assert peak > 0.1
    assert speed(free)[-1] > 0.1 * peak
    assert speed(held)[-1] < 0.1 * peak


def test_hover_60_s_on_the_ekf_drifts_little():
    """60 s hover with the hold on the EKF's velocity (seed 0): drift below 3 m.

    The drift is the EKF's velocity error integrated; that error is the accelerometer bias
    random walk (1e-3 m/s^2/sqrt(s)) seen through the drag, b / (c g), which the filter
    cannot tell from a velocity (docs/ESTIMATOR.md): about 1.1 m per axis expected in 60 s.
    The goal (benchmarks/) is 1.5 m over seeds 0-4; without the hold the EKF alone drifts
    about as far (1.1 to 1.9 m), since the hold can only null the velocity it estimates.
    """
    from trt_control.thrust_drag_ekf import EkfConfig, ThrustDragEkf

    tr = run_sensor_loop(60.0, ThrustDragEkf(EkfConfig()), seed=0,
                         velocity_hold=VelocityHoldConfig())
    d = tr.position[:, :2] - tr.position[0, :2]
    assert np.hypot(d[:, 0], d[:, 1]).max() < 3.0
    v = np.hypot(tr.velocity[:, 0], tr.velocity[:, 1])
    assert v[tr.t > 5.0].max() < 0.15
