"""Scripted pilot core: 50 Hz ticks of sim time, one publish per due tick, scenario values."""
import itertools
import math

import pytest

from trt_bringup.pilot import ScriptedPilot


def test_ticks_at_rate():
    pilot = ScriptedPilot('attitude', rate_hz=50)
    dt = 1.0 / 300.0                                        # plant clock at 300 Hz
    published = [k * dt for k in range(300 * 2) if pilot.update(k * dt) is not None]
    assert len(published) == 100                            # 2 s at 50 Hz
    assert published[0] == 0.0
    assert all(b - a == pytest.approx(0.02, abs=dt) for a, b in itertools.pairwise(published))


def test_no_burst_after_a_jump_and_reset():
    pilot = ScriptedPilot('hover', rate_hz=50)
    assert pilot.update(0.0) is not None
    assert pilot.update(0.01) is None
    assert pilot.update(1.0) is not None                    # many ticks skipped: one publish
    assert pilot.update(1.001) is None
    assert pilot.update(0.0) is not None                    # clock went back (plant reset)


def test_values_follow_scenario():
    pilot = ScriptedPilot('attitude')
    sp = pilot.update(7.5)
    assert sp['roll'] == pytest.approx(math.radians(-0.8))
    assert not pilot.finished(39.9) and pilot.finished(40.0)


def test_bad_rate():
    with pytest.raises(ValueError, match='rate_hz'):
        ScriptedPilot('hover', rate_hz=0)


@pytest.mark.parametrize('name', ['attitude', 'tilt', 'altitude'])
def test_setpoint_message_round_trip(name):
    """Every scenario setpoint key survives a ``trt_msgs/Setpoint`` (pilot output setpoint)."""
    from trt_bringup.conversions import setpoint_from_msg, setpoint_to_msg

    pilot = ScriptedPilot(name)
    for t in (0.0, 7.5, 12.25, 33.0):
        values = pilot.scenario.setpoint(t)
        msg = setpoint_to_msg(values, 1_234_567_890_123, 'base_link')
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1234, 567_890_123)
        assert setpoint_from_msg(msg) == {k: float(v) if k != 'altitude_hold' else bool(v)
                                          for k, v in values.items()}
