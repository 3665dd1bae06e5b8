"""Fault injection into the flying graph, as PX4's ``failure`` command and ArduPilot's autotest.

Each input topic of the graph gets NaN, huge-finite, future-stamped, past-stamped and silent
episodes (``trt fly --fault``, :mod:`trt_bringup.faults`), in lockstep and in real time. What
must hold, read from the bag and the summary:

- the consumer notices within its timeout and says so in its status: the controller's failsafe
  with the reason (attitude for the IMU and attitude topics, setpoint for the setpoint topic),
  the mapper's ``rc_lost`` for the RC topic, the plant's command loss or a stalled lockstep run
  for the actuator command;
- the vehicle stays within bounds meanwhile (attitude faults: a failsafe flies level without
  feedback, so a few degrees; RC and setpoint faults: level);
- it comes back to ACTIVE after the episode, with fresh input;
- the summary says what happened and the exit status follows it (``complete``).

One flight per mode and kind carries an episode on each of IMU, attitude, setpoint and RC in
turn; the actuator command, whose loss stops a lockstep run, flies alone. In lockstep a silent,
future- or past-stamped IMU or attitude leaves the controller waiting for its wall-clock
fallback (``input_timeout_s``); these runs set it to 0.02 s so that they take seconds. The
barometer and magnetometer, which only the EKF reads, get the same episodes in lockstep: the
estimate must stay valid and the run clean.
"""

import math

import numpy as np
import pytest

from trt_bringup import bagio
from trt_bringup.faults import KINDS, parse_fault
from trt_bringup.fly import fly

pytestmark = [pytest.mark.ros, pytest.mark.slow]

EPISODES = {'/trt/imu': (1.0, 1.6), '/trt/attitude': (2.4, 3.0), '/trt/setpoint': (3.8, 4.4),
            '/trt/rc': (5.2, 6.2)}        # (RC loss comes after 0.5 s: a longer episode)
DURATION = 7.2
FAILSAFE, ACTIVE = 2, 1
ATTITUDE, SETPOINT = 1, 2


@pytest.fixture
def domain(ros_env, monkeypatch):
    """Run the in-process graph on the test's own DDS domain."""
    monkeypatch.setenv('ROS_DOMAIN_ID', ros_env['ROS_DOMAIN_ID'])
    return ros_env


def _fast_fallback(params):
    params['controller']['input_timeout_s'] = 0.02


def _fly(tmp_path, faults, realtime, duration=DURATION):
    summary = fly('hover', out_dir=tmp_path / 'run', duration=duration, faults=faults,
                  realtime=realtime, params_hook=_fast_fallback)
    series = bagio.read_bag(tmp_path / 'run' / 'bag', topics=[
        '/trt/controller_status', '/trt/ground_truth', '/trt/setpoint'])
    return summary, series


def _window(series, t0, t1):
    return (series.t >= t0) & (series.t < t1)


@pytest.mark.parametrize('realtime', [False, True], ids=['lockstep', 'realtime'])
@pytest.mark.parametrize('kind', KINDS)
def test_each_input_fault_is_noticed_and_survived(domain, tmp_path, kind, realtime):
    faults = [f'{topic}:{kind}@{t0}-{t1}' for topic, (t0, t1) in EPISODES.items()]
    summary, s = _fly(tmp_path, faults, realtime)
    injected = summary['run']['faults']
    assert set(injected) == {str(parse_fault(f)) for f in faults}
    assert all(n > 0 for n in injected.values()), injected
    st, truth, sp = s['/trt/controller_status'], s['/trt/ground_truth'], s['/trt/setpoint']
    mode, reason = st['mode'], st['failsafe_reason']
    stale = 3.5 / 300 + 0.02                       # controller.stale_periods, and real time
    for topic, (t0, t1) in EPISODES.items():
        inside = _window(st, t0 + 0.35, t1)
        if topic in ('/trt/imu', '/trt/attitude'):
            # Failsafe within stale_periods, for the attitude, to the episode's end.
            w = _window(st, t0 + stale, t1)
            assert np.all(mode[w] == FAILSAFE) and np.all(reason[w] & ATTITUDE), (topic, kind)
        elif topic == '/trt/setpoint':
            # Failsafe once setpoint_timeout_s (0.3 s) has passed without a fresh setpoint.
            assert np.all(mode[inside] == FAILSAFE), (topic, kind)
            assert np.all(reason[inside] & SETPOINT), (topic, kind)
        else:
            # The mapper's RC-loss action once receiver.rc_timeout_s (0.5 s) has passed.
            w = _window(sp, t0 + 0.55, t1)
            assert w.any() and np.all(sp['rc_lost'][w]), (topic, kind)
            assert np.all(sp['roll'][w] == 0.0) and np.all(sp['pitch'][w] == 0.0)
        # ... and ACTIVE again, with fresh input, before the next episode.
        back = _window(st, t1 + 0.4, t1 + 0.7)
        assert back.any() and np.all(mode[back] == ACTIVE), (topic, kind)
        assert not np.any(sp['rc_lost'][_window(sp, t1 + 0.1, t1 + 0.7)]), (topic, kind)
    # Bounds: a failsafe flies level without attitude feedback for 0.6 s. Each failsafe and
    # the RC-loss action descend slowly, and the hover has no altitude hold to climb back:
    # the sink rate they leave stays, so the height drifts down (about 1 m over the four).
    assert np.degrees(np.abs(truth['euler.x']).max()) < 15.0, kind
    assert np.degrees(np.abs(truth['euler.y']).max()) < 15.0, kind
    assert -2.5 < truth['position.z'][-1] - 1.0 < 0.2, kind
    assert summary['run']['controller_mode'] == 'active'
    # The summary says the graph went through failsafes (its warnings), so the run is not
    # reported as a clean one.
    assert summary['warnings'] and not summary['complete']


@pytest.mark.parametrize('kind', KINDS)
def test_a_bad_command_stream_stops_the_motors_in_real_time(domain, tmp_path, kind):
    """Real time: the plant stops the motors after command_timeout_s, as an ESC would.

    Until then it holds the last valid command; the summary says so and the flight resumes
    after the episode.
    """
    summary, s = _fly(tmp_path, [f'actuator_command:{kind}@1.0-1.6'], realtime=True,
                      duration=3.0)
    run = summary['run']
    assert run['command_loss_episodes'] == 1
    assert 0.3 <= run['command_lost_s'] <= 0.4          # 0.6 s episode - 0.25 s timeout
    assert any('motors stopped' in w for w in summary['warnings']) and not summary['complete']
    truth = s['/trt/ground_truth']
    stopped = _window(truth, 1.3, 1.6)
    assert np.all(np.asarray(truth['thrust'])[stopped] == 0.0)
    after = _window(truth, 2.0, 3.0)
    assert np.all(np.asarray(truth['thrust'])[after].min(axis=1) > 0.5)


@pytest.mark.parametrize('kind', KINDS)
def test_a_bad_command_stream_stalls_lockstep_and_says_so(domain, tmp_path, kind, monkeypatch):
    """Lockstep advances only on an accepted command: the run stops, and says where."""
    import trt_bringup.fly as fly_mod

    monkeypatch.setattr(fly_mod, 'STALL_S', 2.0)
    summary, _s = _fly(tmp_path, [f'actuator_command:{kind}@1.0-1.6'], realtime=False,
                       duration=3.0)
    assert not summary['complete']
    assert summary['run']['stalled_at_s'] == pytest.approx(1.0, abs=0.01)
    assert summary['warnings'][0].startswith('the graph stopped at t = 1.0')


def test_a_fault_names_a_known_topic_kind_and_window():
    """Bad --fault texts are refused with the reason."""
    assert str(parse_fault('imu:nan@1-2')) == '/trt/imu:nan@1-2'
    assert math.isinf(parse_fault('/trt/rc:silent@5').t1_s)
    for text, why in (('imu:nan', 'expected TOPIC'), ('gps:nan@1', 'unknown topic'),
                      ('imu:melt@1', 'unknown kind'), ('imu:nan@x', 'numbers'),
                      ('imu:nan@2-1', 'after start'), ('imu:nan@-1', '>= 0')):
        with pytest.raises(ValueError, match=why):
            parse_fault(text)


@pytest.mark.parametrize('kind', KINDS)
def test_a_bad_barometer_or_magnetometer_is_rejected_by_the_ekf(domain, tmp_path, kind):
    """Episodes on /trt/baro and /trt/mag: the EKF rejects them (or misses them, silent).

    Neither is an input the controller fails safe on (the hover flies no altitude hold): the
    estimate stays valid, no covariance reset, the attitude error stays that of a clean
    hover, and the run is a clean one.
    """
    faults = [f'/trt/baro:{kind}@1.0-1.6', f'/trt/mag:{kind}@2.0-2.6']
    summary = fly('hover', out_dir=tmp_path / 'run', duration=4.0, faults=faults)
    assert all(n > 0 for n in summary['run']['faults'].values()), summary['run']['faults']
    est = summary['metrics']['estimation']
    assert est['resets'] == 0
    # valid from the end of the calibration (0.5 s of the 4 s) to the end
    assert est['valid_fraction'] > 0.85, est
    assert max(v['max'] for v in est['attitude_error_deg'].values()) < 0.5, est
    assert summary['metrics']['controller']['in_flight']['failsafe_s'] == 0.0
    assert summary['complete'] and summary['warnings'] == []


@pytest.mark.parametrize('estimator', ['ekf', 'complementary'])
@pytest.mark.parametrize('kind', ['nan', 'huge', 'future', 'past'])
def test_a_bad_barometer_does_not_move_the_altitude_hold(domain, tmp_path, kind, estimator):
    """An altitude-hold hover with a bad barometer episode (1.0 to 1.6 s) holds its height.

    With the EKF the hold flies on the EKF's height, which rejects the samples and carries the
    height through: a clean run. With the complementary filter it flies on the barometer
    itself, whose input follows the freshness rule: the bad samples are rejected (a huge one
    sent the hover 9 m up), a future stamp is not adopted (adopted, it made every later
    sample look old and the hold lost its altitude for the rest of the flight), and the
    summary says the hold had no altitude during the episode, and only then.
    """
    spec = tmp_path / 'hold.yaml'
    spec.write_text('description: altitude-hold hover.\nduration_s: 4\n'
                    'initial: {position_m: [0, 0, 2], attitude_deg: [0, 0, 0]}\n'
                    'altitude_hold: true\nsegments: []\n')
    summary = fly(str(spec), out_dir=tmp_path / 'run', estimator=estimator,
                  faults=[f'/trt/baro:{kind}@1.0-1.6'])
    assert sum(summary['run']['faults'].values()) > 0
    hold = summary['metrics']['altitude_hold']
    assert hold['max_abs_error_m'] < (0.1 if estimator == 'ekf' else 0.5), hold
    series = bagio.read_bag(tmp_path / 'run' / 'bag', topics=['/trt/controller_status'])
    st = series['/trt/controller_status']
    late = st.t > 2.0                        # after the episode: the hold has its altitude
    assert not np.any(st['altitude_stale'][late] != 0)
    if estimator == 'ekf':
        assert summary['complete'] and summary['warnings'] == [], summary['warnings']
        return
    flight = summary['metrics']['controller']['in_flight']
    assert 0.2 < flight['altitude_stale_s'] <= 0.6 and flight['altitude_stale_episodes'] == 1
    assert 1.0 < flight['altitude_stale_starts_t_s'][0] < 1.6
    [warning] = summary['warnings']
    assert 'altitude hold without an altitude' in warning and not summary['complete']
