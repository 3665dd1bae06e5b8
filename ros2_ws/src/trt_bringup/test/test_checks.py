"""The summary's checks: thresholds, setpoints the RC link clips, warnings from the metrics."""
import math

import numpy as np
import pytest

from trt_bringup import checks, scenario
from trt_control.setpoint import MapperConfig, mapper_config_from

LIMITS = checks.thresholds()


def _scn(*segments, **top):
    return scenario.from_dict({'duration_s': 20, 'segments': list(segments), **top})


def seg(channel, shape, t0, t1, amplitude):
    return {'channel': channel, 'shape': shape, 't0': t0, 't1': t1, 'amplitude': amplitude}


def test_thresholds_are_documented_and_overridable():
    spec = checks.specs()
    assert set(spec) == set(LIMITS) and all(s['unit'] and s['description'] for s in
                                            spec.values())
    assert checks.thresholds({'max_attitude_deg': 45})['max_attitude_deg'] == 45
    with pytest.raises(ValueError, match=r'--check: unknown check max_bank; choose from'):
        checks.thresholds({'max_bank': 1})
    for bad in (-1.0, math.inf, math.nan, True, 'x'):
        with pytest.raises(ValueError, match=r'--check max_saturation_s: expected a finite'):
            checks.thresholds({'max_saturation_s': bad})
    assert checks.parse_check('max_attitude_deg=45.5') == ('max_attitude_deg', 45.5)
    for bad in ('max_attitude_deg', '=3', 'max_attitude_deg=lots'):
        with pytest.raises(ValueError, match='--check'):
            checks.parse_check(bad)


@pytest.mark.parametrize('seed', range(6))
def test_a_channel_range_is_that_of_the_pilot_ticks(seed):
    """The block evaluation equals the scenario evaluated tick by tick (Scenario.channel)."""
    rng = np.random.default_rng(seed)
    shapes = ('sine', 'pulse', 'step', 'ramp')
    segments = []
    for _ in range(8):
        t0 = float(rng.uniform(0, 18))
        segments.append(seg('roll_deg', shapes[rng.integers(4)], t0,
                            t0 + float(rng.uniform(0.1, 6)), float(rng.normal(0, 10))))
    scn = _scn(*segments)
    ticks = np.arange(0, int(20 * 50) + 1) / 50
    values = np.array([scn.channel('roll_deg', t) for t in ticks])
    lo, hi, t_lo, t_hi = checks.channel_range(scn, 'roll_deg', 50.0, block=97)
    assert lo == pytest.approx(values.min(), abs=1e-9)
    assert hi == pytest.approx(values.max(), abs=1e-9)
    assert values[round(t_lo * 50)] == pytest.approx(lo) and values[round(t_hi * 50)] == (
        pytest.approx(hi))


def test_a_1000_m_step_and_a_1e308_deg_sine_are_clipped_and_said():
    scn = _scn(seg('altitude_m', 'step', 5, 6, 1000.0), seg('roll_deg', 'sine', 2, 4, 1e308),
               altitude_hold=True)
    clips = {(c['channel'], c['limit'] > 0): c for c in checks.setpoint_clips(
        scn, mapper_config_from())}
    alt = clips[('altitude_m', True)]
    assert alt['asked'] == 1001.0 and alt['limit'] == 10.0 and alt['t_s'] == 5.0
    assert alt['message'] == ("altitude_m: the scenario asks for 1001 m at t = 5 s, beyond the "
                              "altitude knob's full scale (receiver.altitude_range_m 10 m in "
                              'controller.yaml): flown as 10 m')
    roll = clips[('roll_deg', True)]
    assert roll['asked'] == pytest.approx(1e308) and roll['limit'] == pytest.approx(
        math.degrees(0.3))
    assert 'flown as 17.19 deg' in roll['message'] and 'receiver.roll_gain 0.3 rad' in \
        roll['message']
    assert clips[('roll_deg', False)]['limit'] == pytest.approx(-math.degrees(0.3))


def test_what_the_sticks_reach_is_not_clipped():
    cfg = MapperConfig()
    full = math.degrees(cfg.roll_gain)
    assert checks.setpoint_clips(_scn(seg('roll_deg', 'pulse', 1, 2, full)), cfg) == []
    [c] = checks.setpoint_clips(_scn(seg('roll_deg', 'pulse', 1, 2, full * 1.01)), cfg)
    assert c['channel'] == 'roll_deg'
    # thrust_scale: 1 (hover) + 0.3 is beyond the full throttle's 1.2
    [c] = checks.setpoint_clips(_scn(seg('thrust_scale', 'step', 1, 2, 0.3)), cfg)
    assert c['asked'] == pytest.approx(1.3) and c['limit'] == 1.2
    # altitude counts only with hold on; a start above the knob's range is clipped too
    assert checks.setpoint_clips(_scn(initial={'position_m': [0, 0, 20]}), cfg) == []
    [c] = checks.setpoint_clips(_scn(initial={'position_m': [0, 0, 20]}, altitude_hold=True),
                                cfg)
    assert c['channel'] == 'altitude_m' and c['t_s'] == 0.0
    for name in scenario.builtin_names():
        assert checks.setpoint_clips(scenario.load(name), cfg) == [], name


def _metrics(**over):
    m = {'source': 'ground_truth', 'peak_roll_deg': {'abs': 2.0, 'signed': -2.0},
         'peak_pitch_deg': {'abs': 1.0, 'signed': 1.0}, 'saturation_time_s': 0.0,
         'thrust_saturation_time_s': 0.0, 'tilt_saturation_time_s': 0.0,
         'max_altitude_change_m': 0.2, 'displacement_m': {'z': 0.1},
         'controller': {'startup': {'duration_s': 0.33, 'modes': ['failsafe'], 'ended': True,
                                    'stale_periods': 98},
                        'in_flight': {'failsafe_s': 0.0, 'stale_periods': 0},
                        'failsafe_entries_t_s': []},
         'rc': {'startup_s': 0.02, 'in_flight_s': 0.0, 'episodes': 0, 'episode_starts_t_s': [],
                'found': True}}
    m.update(over)
    return m


def test_a_clean_flight_has_no_warning_and_the_start_up_is_not_one():
    assert checks.flight_warnings(_metrics(), _scn(), LIMITS) == []


@pytest.mark.parametrize('over, words', [
    ({'peak_roll_deg': {'abs': 70.0, 'signed': -70.0}},
     ['roll reached -70.0 deg (truth), beyond 30 deg (max_attitude_deg)']),
    ({'saturation_time_s': 2.5, 'thrust_saturation_time_s': 2.5},
     ['actuators at a limit for 2.50 s (thrust 2.50 s, tilt 0.00 s), over 0.5 s']),
    ({'max_altitude_change_m': 46.0, 'displacement_m': {'z': 45.7}},
     ['the hover changed altitude by up to 46.00 m (+45.70 m at the end), over 1 m']),
    ({'altitude_hold': {'max_abs_error_m': 9.0}},
     ['altitude hold was off its setpoint by up to 9.00 m, over 1 m']),
    ({'controller': {'startup': {'duration_s': 20.0, 'modes': ['failsafe'], 'ended': False},
                     'in_flight': {}, 'failsafe_entries_t_s': []}},
     ['the controller never became active (failsafe for the whole run, 20.00 s)']),
    ({'controller': {'startup': {'duration_s': 2.5, 'modes': ['failsafe'], 'ended': True},
                     'in_flight': {'failsafe_s': 0.0}, 'failsafe_entries_t_s': []}},
     ['the start-up phase (failsafe before the first attitude) took 2.50 s, over 1 s']),
    ({'controller': {'startup': {'duration_s': 0.33, 'modes': ['failsafe'], 'ended': True},
                     'in_flight': {'failsafe_s': 0.5, 'stale_periods': 150,
                                   'failsafe_reasons_s': {'attitude': 0.5}},
                     'failsafe_entries_t_s': [2.007]}},
     ['failsafe in flight for 0.50 s (attitude 0.50 s), 150 control periods; entered at '
      't = 2.007 s, over 0 s (max_in_flight_failsafe_s)']),
    ({'controller': {'startup': {'duration_s': 0.5, 'modes': ['failsafe'], 'ended': True},
                     'in_flight': {'failsafe_s': 0.0, 'altitude_stale_s': 9.64,
                                   'altitude_stale_episodes': 1,
                                   'altitude_stale_starts_t_s': [18.363]},
                     'failsafe_entries_t_s': []}},
     ["altitude hold without an altitude for 9.64 s (1 episode, from t = 18.363 s): it flew "
      "the stick's thrust, over 0 s (max_altitude_stale_s)"]),
    ({'rc': {'in_flight_s': 0.17, 'episodes': 1, 'episode_starts_t_s': [3.63], 'found': True,
             'startup_s': 0.0}},
     ['RC lost in flight for 0.17 s (1 episode, from t = 3.630 s)']),
    ({'rc': {'in_flight_s': 0.0, 'episodes': 0, 'episode_starts_t_s': [], 'found': False,
             'startup_s': 20.0}},
     ['no valid RC frame in the whole run']),
])
def test_each_check_says_what_went_wrong(over, words):
    [w] = checks.flight_warnings(_metrics(**over), _scn(), LIMITS)
    for word in words:
        assert word in w, w


def test_the_hover_check_is_for_hovers_only():
    m = _metrics(max_altitude_change_m=3.3)
    assert checks.flight_warnings(m, _scn(seg('roll_deg', 'sine', 5, 15, 1)), LIMITS) == []
    assert len(checks.flight_warnings(m, _scn(), LIMITS)) == 1
    loose = dict(LIMITS, max_hover_altitude_change_m=5.0)
    assert checks.flight_warnings(m, _scn(), loose) == []
