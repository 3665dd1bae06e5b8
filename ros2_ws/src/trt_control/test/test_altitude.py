"""Altitude hold (sec. 5.7) on the vertical model z'' = g (s cos(phi) cos(theta) - 1)."""
import math

import pytest

from trt_control.altitude import AltitudeController, altitude_from_config

G = 9.80665


def fly(ctrl, z0, z_ref, t_end, dt=1 / 300, phi=0.0, bias=0.0):
    z, v, s = z0, 0.0, 1.0
    for _ in range(int(t_end / dt)):
        s = ctrl.update(dt, z_ref, z, phi, 0.0)
        acc = G * ((1 + bias) * s * math.cos(phi) - 1)
        v += acc * dt
        z += v * dt
    return z, v, s


def test_reaches_setpoint_with_thrust_bias():
    """10 % thrust deficit: the integral removes the steady error."""
    z, v, _ = fly(altitude_from_config(), 1.0, 2.0, 30.0, bias=-0.1)
    assert z == pytest.approx(2.0, abs=0.02) and abs(v) < 0.02


def test_tilt_compensation_holds_altitude_at_a_tilt():
    z, _, s = fly(AltitudeController(ki=0.0), 2.0, 2.0, 10.0, phi=0.3)
    assert z == pytest.approx(2.0, abs=1e-3)
    assert s == pytest.approx(1 / math.cos(0.3), rel=1e-3)


def test_limits_and_anti_windup():
    c = AltitudeController(scale_max=1.1, ki=0.5, integral_limit=0.2)
    for _ in range(3000):
        s = c.update(1 / 300, 100.0, 0.0)
    assert s == pytest.approx(1.1) and c.saturated
    assert c.integral == pytest.approx(0.0)      # no growth while pushing into the limit
    c2 = AltitudeController(ki=10.0, integral_limit=0.2)
    for _ in range(300):
        c2.update(1 / 300, 0.01, 0.0)
    assert abs(c2.integral) <= 0.2 + 1e-12


def test_bad_input():
    with pytest.raises(ValueError):
        AltitudeController(kp=-1.0)
    with pytest.raises(ValueError):
        AltitudeController(scale_min=2.0, scale_max=1.0)
    with pytest.raises(ValueError):
        AltitudeController().update(0.0, 1.0, 1.0)


def test_a_given_climb_rate_is_the_derivative():
    """With the estimator's climb rate the D term uses it, not the difference of z."""
    c = AltitudeController(kp=0.0, ki=0.0, kd=0.5, tilt_compensation=False)
    c.update(1 / 300, 2.0, 2.0, climb_rate=0.0)
    # z jumps 0.3 m (a barometer glitch) while the rate says 0.2 m/s: only the rate counts
    assert c.update(1 / 300, 2.0, 2.3, climb_rate=0.2) == pytest.approx(1.0 - 0.5 * 0.2)
    assert c.velocity == 0.2
    d = AltitudeController(kp=0.0, ki=0.0, kd=0.5, tilt_compensation=False)
    d.update(1 / 300, 2.0, 2.0)
    assert d.update(1 / 300, 2.0, 2.3) < 0.6        # differentiated: a 90 m/s climb
    with pytest.raises(ValueError, match='climb_rate'):
        c.update(1 / 300, 2.0, 2.0, climb_rate=math.nan)

