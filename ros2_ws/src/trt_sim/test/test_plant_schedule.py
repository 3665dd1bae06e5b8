"""trt_sim.plant_schedule without ROS: start hold, lockstep, resend, real-time order, step."""

import pytest

from trt_common.node_params import START_LOG_S
from trt_sim.plant import PlantConfig, PlantCore
from trt_sim.plant_schedule import STREAMS, PlantSchedule


class Clock:
    """A wall clock the test moves."""

    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


class Gate:
    def __init__(self):
        self.waiting = ['estimator']

    def blockers(self):
        return [f'not heard: {n}' for n in self.waiting]

    @property
    def is_open(self):
        return not self.waiting


@pytest.fixture
def core():
    return PlantCore(config=PlantConfig(ideal_sensors=True))


def _schedule(core, **kw):
    made = []

    def outputs():                     # every stream every period, tagged with its period
        made.append(core.k)
        return [(s, (s, core.k)) for s in STREAMS]
    clock = kw.pop('clock', Clock())
    return PlantSchedule(core, kw.pop('lockstep', True), outputs, clock=clock, **kw), made


def _u(core):
    return core.hover_u[:6]


def test_lockstep_publishes_a_period_per_accepted_command_in_stream_order(core):
    sch, made = _schedule(core)
    out, note = sch.start_check()
    assert note is None and out == [(s, (s, 0)) for s in STREAMS]
    assert sch.start_check() == ([], None)                      # once
    t = core.time_ns
    verdict, out = sch.command(t, _u(core), True)
    assert verdict == 'use' and [d for _s, d in out] == [(s, 1) for s in STREAMS]
    assert sch.command(t, _u(core), True)[1] == []              # the same again: old
    assert sch.command(core.time_ns + 10**9, _u(core), True)[1] == []     # from the future
    bad = _u(core).copy()
    bad[0] = float('nan')
    assert sch.command(core.time_ns, bad, True) == ('invalid', [])        # not accepted
    assert core.k == 1 and made == [0, 1] and sch.published_periods == 2


def test_resend_is_timed_from_the_last_publish_and_repeats_the_same_outputs(core):
    clock = Clock()
    sch, made = _schedule(core, resend_s=0.5, clock=clock)
    first, _ = sch.start_check()
    clock.t += 0.49
    assert sch.resend() == []
    clock.t += 0.02
    assert sch.resend() == first and made == [0]                # made once, sent twice
    assert sch.resend() == []                                   # timed from that resend


def test_realtime_sends_the_first_streams_then_the_rest_when_the_command_comes(core):
    sch, _ = _schedule(core, lockstep=False, realtime_first=('imu',))
    out, _ = sch.start_check()
    assert out == [('imu', ('imu', 0))]
    verdict, out = sch.command(core.time_ns, _u(core), True)
    assert verdict == 'use' and [s for s, _d in out] == ['clock', 'ground_truth', 'mag', 'baro']
    out = sch.tick()                                            # period 1, no command
    assert out == [('imu', ('imu', 1))]
    out = sch.tick()                                            # period 1's rest, then 2's IMU
    assert [d for _s, d in out] == [('clock', 1), ('ground_truth', 1), ('mag', 1),
                                    ('baro', 1), ('imu', 2)]
    assert [s for s, _d in sch.pause()] == ['clock', 'ground_truth', 'mag', 'baro']
    assert sch.tick() == []                                     # paused
    with pytest.raises(ValueError, match='realtime_first'):
        _schedule(core, lockstep=False, realtime_first=('gps',))


def test_the_start_hold_says_why_and_times_out(core):
    clock = Clock()
    gate = Gate()
    sch, _ = _schedule(core, paused=True, gate=gate, start_timeout_s=10.0, clock=clock)
    assert sch.start_check() == ([], None)                      # (quiet at first)
    clock.t += START_LOG_S
    out, (level, text) = sch.start_check()
    assert out == [] and level == 'info' and 'RESUME' in text and 'estimator' in text
    assert sch.resume() == [] and not sch.paused                # the gate still holds it
    clock.t += 10.0
    out, (level, text) = sch.start_check()
    assert level == 'warning' and 'start_timeout_s' in text and len(out) == len(STREAMS)
    assert sch.resume() == []                                   # running: nothing to resume


def test_the_gate_opening_starts_it(core):
    gate = Gate()
    sch, _ = _schedule(core, gate=gate)
    assert sch.start_check()[0] == []
    gate.waiting = []
    assert len(sch.start_check()[0]) == len(STREAMS) and sch.started


def test_step_needs_a_pause_and_from_the_hold_sends_period_0_first(core):
    sch, _ = _schedule(core, paused=True)
    out = sch.step(3)
    assert [d[1] for _s, d in out if _s == 'clock'] == [0, 1, 2, 3] and core.k == 3
    with pytest.raises(ValueError, match='periods'):
        sch.step(0)
    sch.resume()
    with pytest.raises(ValueError, match='paused first'):
        sch.step(1)


def test_published_callbacks_see_each_period(core):
    sch, _ = _schedule(core)
    seen = []
    sch.on_published.append(lambda k, t_ns: seen.append((k, t_ns)))
    sch.start_check()
    sch.command(core.time_ns, _u(core), True)
    assert seen == [(0, 0), (1, core.period_start_ns(1))]


def test_reset_sends_the_held_rest_and_makes_the_next_outputs_anew(core):
    sch, made = _schedule(core, lockstep=False)
    sch.start_check()
    out = sch.reset()
    assert [s for s, _d in out] == ['clock', 'ground_truth', 'mag', 'baro']
    sch.tick()
    assert made == [0, 1]


def test_the_end_period_is_published_then_nothing_more(core):
    """With ``end_ns`` the period starting there goes out, then the schedule pauses itself."""
    end = core.period_start_ns(3)
    sch, made = _schedule(core, end_ns=end)
    sch.start_check()
    for _ in range(5):
        sch.command(core.time_ns, _u(core), True)
    assert made == [0, 1, 2, 3] and sch.paused and core.time_ns == end
    assert sch.resend() == []                                   # paused: no resend either
