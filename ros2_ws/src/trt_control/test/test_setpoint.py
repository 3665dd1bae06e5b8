"""RC -> setpoint mapper (fig. 2.7, sec. 5.6): gains, deadband, expo, RC loss, altitude hold."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trt_control.setpoint import MapperConfig, SetpointMapper, mapper_config_from, shape_stick


def frame(roll=0.0, pitch=0.0, throttle=0.0, yaw=0.0, fwd=0.0, side=0.0, hold=0.0, arm=1.0):
    return [roll, pitch, throttle, yaw, fwd, side, hold, arm]


def test_firmware_receiver_gains_at_full_stick():
    m = SetpointMapper(MapperConfig(deadband=0.0, expo=0.0))
    sp = m.update(0.0, True, frame(1.0, -1.0, 1.0, 1.0, 1.0, -1.0))
    assert sp.roll == pytest.approx(0.3) and sp.pitch == pytest.approx(-0.3)
    assert sp.yaw_rate == pytest.approx(0.5) and sp.thrust_scale == pytest.approx(1.2)
    assert sp.forward == pytest.approx(0.35) and sp.sideways == pytest.approx(-0.35)
    assert not m.rc_lost and m.armed


def test_default_config_file_has_firmware_gains():
    c = mapper_config_from()
    assert (c.roll_gain, c.pitch_gain, c.yaw_gain, c.thrust_gain) == (0.3, 0.3, 0.5, 1.2)
    assert c.rc_timeout == 0.5


def test_deadband_and_expo():
    assert shape_stick(0.05, deadband=0.1) == 0.0
    assert shape_stick(-0.1, deadband=0.1) == 0.0
    assert shape_stick(1.0, deadband=0.1, expo=0.7) == pytest.approx(1.0)
    assert shape_stick(-1.0, deadband=0.1, expo=0.7) == pytest.approx(-1.0)
    assert shape_stick(0.55, deadband=0.1) == pytest.approx(0.5)
    assert shape_stick(0.5, expo=1.0) == pytest.approx(0.125)
    assert shape_stick(0.5, expo=0.3) == pytest.approx(0.7 * 0.5 + 0.3 * 0.125)
    assert shape_stick(0.11, deadband=0.1) == pytest.approx(0.01 / 0.9)   # continuous
    assert shape_stick(3.0) == 1.0


def test_rc_loss_without_altitude_levels_and_descends():
    c = MapperConfig()
    m = SetpointMapper(c)
    m.update(0.0, True, frame(0.5, 0.5, 0.9, 0.5, 0.5, 0.5))
    sp = m.update(0.49, None, None)
    assert not m.rc_lost and sp.roll > 0
    sp = m.update(0.3, False, frame(1.0))            # invalid frames do not refresh
    sp = m.update(0.5, None, None)
    assert m.rc_lost and m.invalid_frames == 1
    assert (sp.roll, sp.pitch, sp.yaw_rate, sp.forward, sp.sideways) == (0, 0, 0, 0, 0)
    assert sp.thrust_scale == pytest.approx(c.loss_thrust_scale) and sp.thrust_scale < 1
    sp = m.update(0.6, True, frame(0.5, throttle=0.8))
    assert not m.rc_lost and sp.roll > 0


def test_rc_loss_with_altitude_holds_a_descending_setpoint():
    c = MapperConfig()
    m = SetpointMapper(c)
    m.update(0.0, True, frame(throttle=0.8), altitude=2.0)
    sp = m.update(0.5, None, None, altitude=2.0)
    assert m.rc_lost and sp.altitude_hold and sp.altitude == pytest.approx(2.0)
    sp = m.update(2.5, None, None, altitude=1.5)
    assert sp.altitude == pytest.approx(2.0 - 2.0 * c.loss_descent_rate)


def test_no_frame_yet_is_rc_loss():
    sp = SetpointMapper().update(0.0, None, None)
    assert sp.thrust_scale < 1 and sp.roll == 0


def test_short_or_nan_frames_invalid():
    m = SetpointMapper()
    m.update(0.0, True, [0.0] * 5)
    m.update(0.0, True, frame(roll=math.nan))
    assert m.invalid_frames == 2 and m.rc_lost


def test_altitude_hold_switch_latches_altitude():
    m = SetpointMapper()
    sp = m.update(0.0, True, frame(throttle=0.8), altitude=1.7)
    assert not sp.altitude_hold
    sp = m.update(0.1, True, frame(throttle=0.8, hold=1.0), altitude=1.8)
    assert sp.altitude_hold and sp.altitude == pytest.approx(1.8)
    sp = m.update(0.2, True, frame(throttle=0.8, hold=1.0), altitude=2.5)
    assert sp.altitude == pytest.approx(1.8)


def test_config_validation():
    with pytest.raises(ValueError):
        MapperConfig(deadband=1.0)
    with pytest.raises(ValueError):
        MapperConfig(expo=1.5)
    with pytest.raises(ValueError):
        MapperConfig(roll_gain=-0.3)


@settings(max_examples=300, deadline=None)
@given(roll=st.floats(-0.3, 0.3), pitch=st.floats(-0.3, 0.3), yaw=st.floats(-0.5, 0.5),
       scale=st.floats(0.0, 1.2), fwd=st.floats(-0.35, 0.35), side=st.floats(-0.35, 0.35),
       hold=st.booleans(), alt=st.floats(0.0, 10.0), deadband=st.floats(0.0, 0.2),
       expo=st.floats(0.0, 1.0))
def test_rc_from_setpoint_is_the_mappers_inverse(roll, pitch, yaw, scale, fwd, side, hold, alt,
                                                 deadband, expo):
    """The scripted pilot's sticks, through the mapper, give back the setpoint it wanted."""
    from trt_control.setpoint import rc_from_setpoint

    cfg = MapperConfig(deadband=deadband, expo=expo)
    want = dict(roll=roll, pitch=pitch, yaw_rate=yaw, thrust_scale=scale, forward=fwd,
                sideways=side, altitude_hold=hold, altitude=alt)
    got = SetpointMapper(cfg).update(0.0, True, rc_from_setpoint(want, cfg), altitude=1.0)
    for key in ('roll', 'pitch', 'yaw_rate', 'thrust_scale', 'forward', 'sideways'):
        assert getattr(got, key) == pytest.approx(want[key], abs=1e-9), key
    assert got.altitude_hold == hold
    if hold:
        assert got.altitude == pytest.approx(alt, abs=1e-9)


def test_unshape_stick_inverts_shape_stick_to_rounding():
    """Every expo (0 linear .. 1 cubic) and deadband, tiny and full deflections, both signs."""
    from trt_control.setpoint import shape_stick, unshape_stick

    ys = [1.0, 0.5, 1e-3, 1e-9, 1e-15, 0.999999, 0.123456789]
    for expo in (0.0, 1e-12, 0.3, 0.5, 1.0 - 1e-12, 1.0):
        for deadband in (0.0, 0.02, 0.2):
            for y in ys + [-v for v in ys]:
                x = unshape_stick(y, deadband, expo)
                assert -1.0 <= x <= 1.0 and math.copysign(1.0, x) == math.copysign(1.0, y)
                assert abs(shape_stick(x, deadband, expo) - y) <= 4e-16 + 1e-15 * abs(y), (
                    y, deadband, expo)
    assert unshape_stick(0.0, 0.1, 0.5) == 0.0
    assert unshape_stick(3.0, 0.0, 0.5) == 1.0 and unshape_stick(-3.0, 0.0, 0.5) == -1.0


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=True), st.floats(allow_nan=True), st.floats(allow_nan=True))
def test_clamp_is_min_of_max(x, lo, hi):
    """``clamp`` gives what ``min(max(x, lo), hi)`` gives, NaN and signed zeros included."""
    from trt_control.controller import clamp
    got, want = clamp(x, lo, hi), min(max(x, lo), hi)
    assert (math.isnan(got) and math.isnan(want)) or (
        got == want and math.copysign(1.0, got) == math.copysign(1.0, want))


def test_clamp_keeps_the_sign_of_zero_as_max_does():
    from trt_control.controller import clamp
    assert math.copysign(1.0, clamp(-0.0, 0.0, 1.0)) < 0        # as max(-0.0, 0.0) is -0.0
    assert math.copysign(1.0, clamp(0.0, -0.0, 1.0)) > 0
