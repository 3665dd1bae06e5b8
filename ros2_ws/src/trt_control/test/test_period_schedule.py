"""trt_control.period_schedule without ROS: when a period is served, and with which input."""

import pytest

from trt_control.period_schedule import RESEND, PeriodSchedule, Serve

P = 3_333_333                 # ns, a 300 Hz period


def _schedule(wall_timeout_s=0.5, setpoint_timeout_s=0.3):
    return PeriodSchedule(P, 2.5 * P, setpoint_timeout_s * 1e9, wall_timeout_s)


def test_lockstep_serves_each_period_when_its_attitude_comes():
    s = _schedule()
    for k in range(5):
        assert s.on_clock(k * P, 0.0) == []
        verdict, serves = s.on_attitude(k * P, usable=True)
        assert verdict == 'use' and serves == [Serve(k * P, True)]
    assert s.served_ns == 4 * P and s.timeout_serves == 0


def test_an_invalid_attitude_serves_its_period_without_one_and_a_resend_gets_the_command():
    s = _schedule()
    s.on_clock(0, 0.0)
    assert s.on_attitude(0, usable=False) == ('invalid', [Serve(0, False)])
    assert s.on_attitude(0, usable=False)[1] is RESEND          # the lockstep resend
    s.on_clock(P, 0.0)
    assert s.on_attitude(P, usable=True) == ('use', [Serve(P, True)])
    assert s.on_attitude(P, usable=True) == ('repeat', RESEND)


def test_a_future_stamp_is_rejected_and_not_adopted():
    """One attitude 100 s ahead serves nothing and does not make the real ones old."""
    s = _schedule()
    s.on_clock(0, 0.0)
    assert s.on_attitude(100 * 10**9, usable=True) == ('future', [])
    assert s.on_attitude(0, usable=True) == ('use', [Serve(0, True)])
    s.on_clock(P, 0.0)
    assert s.on_attitude(P, usable=True)[1] == [Serve(P, True)]
    assert s.attitude.counts.future == 1


def test_real_time_serves_a_missed_period_when_a_later_input_comes():
    """Real time (attitude before tick): period 2's attitude lost, served at period 3's."""
    s = _schedule()
    served = []
    for k in (0, 1):
        served += s.on_attitude(k * P, usable=True)[1]
        served += s.on_clock(k * P, 0.0)
    served += s.on_clock(2 * P, 0.0)                        # no attitude for period 2
    served += s.on_attitude(3 * P, usable=True)[1]
    assert served == [Serve(0, True), Serve(P, True), Serve(2 * P, False), Serve(3 * P, True)]


def test_the_wall_timeout_serves_once_then_the_lost_source_costs_nothing_more():
    s = _schedule(wall_timeout_s=0.5)
    s.on_clock(0, 10.0)
    assert s.on_wall_timer(10.4) == []
    assert s.on_wall_timer(10.6) == [Serve(0, False, by_timeout=True)]
    assert s.source_lost and s.timeout_serves == 1
    assert s.on_clock(P, 10.61) == [Serve(P, False)]           # at its tick, no wait
    assert s.on_wall_timer(20.0) == []
    assert s.on_attitude(P, usable=True) == ('use', [])         # back: its period went by
    assert not s.source_lost
    assert s.on_clock(2 * P, 20.0) == []                        # waits for the attitude again
    assert s.on_attitude(2 * P, usable=True)[1] == [Serve(2 * P, True)]


def test_the_setpoint_is_fresh_within_its_timeout_and_for_the_grace_at_start():
    s = _schedule(setpoint_timeout_s=0.3)
    s.on_clock(0, 0.0)
    s.on_attitude(0, usable=True)
    assert s.setpoint_fresh(int(0.29e9)) and not s.setpoint_fresh(int(0.31e9))
    s.on_clock(int(0.31e9), 0.0)
    assert s.on_setpoint(int(0.31e9), valid=True) == 'use'
    assert s.setpoint_fresh(int(0.6e9)) and not s.setpoint_fresh(int(0.62e9))
    s.on_clock(int(0.7e9), 0.0)
    assert s.on_setpoint(int(0.7e9), valid=False) == 'invalid'
    assert not s.setpoint_fresh(int(0.7e9))
    assert s.on_setpoint(int(0.7e9) + 10**9, valid=True) == 'future'   # a second ahead
    assert s.setpoint.counts.stale_episodes == 1          # (the start's wait is no episode)


def test_a_bad_wall_timeout_is_refused():
    with pytest.raises(ValueError, match='wall_timeout_s'):
        _schedule(wall_timeout_s=0.0)
