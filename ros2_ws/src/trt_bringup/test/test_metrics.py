"""Metrics on synthetic series with known answers."""
import math
import pathlib
import sys

import numpy as np
import pytest

from trt_bringup import bagio, metrics
from trt_bringup.scenario import from_dict

sys.path.insert(0, str(pathlib.Path(__file__).parent))  # the synthetic helper
from synthetic import write_bag


@pytest.mark.parametrize('lag_deg, gain', [(0.0, 1.0), (6.5, 1.1), (-3.0, 0.5)])
def test_sine_window_tracking_lag_and_gain(lag_deg, gain):
    """A pitch that is the setpoint's sine, scaled and delayed: that lag and gain back."""
    t = np.arange(0.0, 12.0, 1 / 300)
    w = {'name': 'p', 'channel': 'pitch_deg', 'shape': 'sine', 'amplitude': 5.0, 't0': 2.0,
         't1': 6.0}
    on = (t >= 2) & (t < 6)
    pitch = np.where(on, gain * math.radians(5.0) * np.sin(
        2 * np.pi * (t - 2) / 4 - math.radians(lag_deg)), 0.0)
    m = metrics.attitude_metrics(t, 0 * t, pitch, 0 * t, [w])
    tracking = m['windows']['p']['tracking']
    assert tracking['phase_lag_deg'] == pytest.approx(lag_deg, abs=0.05)
    assert tracking['gain'] == pytest.approx(gain, rel=1e-3)
    roll_window = dict(w, channel='roll_deg')            # the roll stayed at 0: gain 0
    m = metrics.attitude_metrics(t, 0 * t, pitch, 0 * t, [roll_window, dict(w, name='q',
                                                                            shape='pulse')])
    assert m['windows']['p']['tracking']['gain'] == 0.0 and 'tracking' not in m['windows']['q']


@pytest.mark.parametrize('t_end', [2.0, 2.5, 4.0, 5.9])
def test_sine_tracking_only_over_a_whole_period(t_end):
    """A run that ends inside the sine's period (or at its first sample): no tracking numbers."""
    t = np.arange(0.0, t_end + 1e-9, 1 / 300)
    w = {'name': 'p', 'channel': 'pitch_deg', 'shape': 'sine', 'amplitude': 5.0, 't0': 2.0,
         't1': 6.0}
    pitch = np.where(t >= 2, math.radians(5.0) * np.sin(2 * np.pi * (t - 2) / 4 - 0.1), 0.0)
    m = metrics.attitude_metrics(t, 0 * t, pitch, 0 * t, [w])
    assert 'tracking' not in m['windows']['p']


def test_controller_modes_and_failsafe_entries():
    """Time per mode, and only the failsafe entered from active counts as one in flight."""
    t = np.arange(0, 100) * 0.01
    mode = np.array([2] * 10 + [1] * 40 + [2] * 20 + [1] * 30)
    c = metrics.controller_metrics(t, mode)
    assert c['final_mode'] == 'active' and c['failsafe_entries_t_s'] == [0.5]
    assert c['modes']['failsafe'] == pytest.approx(0.3) and c['modes']['active'] == (
        pytest.approx(0.7))
    assert [x['mode'] for x in c['changes']] == ['active', 'failsafe', 'active']


def test_attitude_and_position_windows():
    t = np.linspace(0.0, 10.0, 1001)
    roll = np.where((t >= 2) & (t < 4), -0.02 * np.sin(np.pi * (t - 2)), 0.0)
    pitch = 0.01 * np.ones_like(t)
    yaw = np.where(t < 5, 0.0, 0.1 * (t - 5))
    m = metrics.attitude_metrics(t, roll, pitch, yaw,
                                 [{'name': 'a', 't0': 2, 't1': 4}, {'name': 'b', 't0': 5,
                                                                   't1': 7}])
    assert m['peak_roll_deg']['abs'] == pytest.approx(math.degrees(0.02), rel=1e-4)
    assert m['peak_roll_deg']['signed'] == pytest.approx(-math.degrees(0.02), rel=1e-4)
    assert m['peak_roll_deg']['min'] < 0 < m['peak_roll_deg']['max']
    assert m['peak_pitch_deg']['signed'] == pytest.approx(math.degrees(0.01))
    assert m['final_yaw_change_deg'] == pytest.approx(math.degrees(0.5))
    assert m['windows']['a']['max_yaw_deviation_deg'] == 0.0
    assert m['windows']['b']['yaw_change_deg'] == pytest.approx(math.degrees(0.2))
    p = metrics.position_metrics(t, t, 2 * t, np.ones_like(t), [{'name': 'a', 't0': 2,
                                                                 't1': 4}])
    assert p['displacement_m'] == pytest.approx({'x': 10, 'y': 20, 'z': 0,
                                                 'horizontal': math.hypot(10, 20)})
    assert p['windows_displacement_m']['a']['y'] == pytest.approx(4.0)


def test_yaw_unwrapped():
    t = np.linspace(0, 1, 101)
    yaw = np.angle(np.exp(1j * (math.pi - 0.1 + 0.2 * t)))  # crosses +-pi
    m = metrics.attitude_metrics(t, 0 * t, 0 * t, yaw)
    assert m['final_yaw_change_deg'] == pytest.approx(math.degrees(0.2))


def test_actuator_saturation():
    t = np.arange(0, 10.0, 0.01)
    thrust = np.tile([4.8, 4.8, 2.35], (len(t), 1))
    thrust[(t >= 1) & (t < 2), 0] = 6.4                    # 1 s at max
    thrust[(t >= 3) & (t < 3.5), 2] = 0.0                  # 0.5 s at zero
    tilt = np.zeros((len(t), 3))
    tilt[(t >= 5) & (t < 5.25), 1] = -math.radians(50)     # 0.25 s at the limit
    tilt[(t >= 6) & (t < 7), 0] = math.radians(30)
    m = metrics.actuator_metrics(t, thrust, tilt)
    assert m['max_thrust_n'] == 6.4
    assert m['max_tilt_deg'] == pytest.approx(50.0)
    assert m['thrust_saturation_time_s'] == pytest.approx(1.5, abs=0.011)
    assert m['tilt_saturation_time_s'] == pytest.approx(0.25, abs=0.011)
    assert m['saturation_time_s'] == pytest.approx(1.75, abs=0.021)


def test_altitude_hold():
    t = np.linspace(0, 10, 1001)
    z = 2.0 + 0.1 * np.sin(t)
    sp_t = np.array([0.0, 5.0])
    m = metrics.altitude_metrics(t, z, sp_t, [2.0, 2.0], [False, True])
    assert m['setpoint_m'] == 2.0
    assert m['max_abs_error_m'] == pytest.approx(0.1, abs=1e-3)
    assert m['hold_time_s'] == pytest.approx(5.0, abs=0.02)
    assert metrics.altitude_metrics(t, z, sp_t, [2, 2], [False, False]) is None


def test_summarize_bag(tmp_path):
    write_bag(tmp_path / 'bag')
    series = bagio.read_bag(tmp_path / 'bag')
    sc = from_dict({'duration_s': 4, 'segments': [
        {'channel': 'roll_deg', 'shape': 'pulse', 't0': 1, 't1': 3, 'amplitude': 1}]})
    m = metrics.summarize(series, scenario=sc)
    assert m['source'] == 'ground_truth'
    assert m['displacement_m']['x'] == pytest.approx(4.0)
    assert m['displacement_m']['y'] == pytest.approx(8.0)
    assert m['windows_displacement_m']['0:roll_deg']['x'] == pytest.approx(2.0)
    assert m['final_yaw_change_deg'] == pytest.approx(math.degrees(1.0), rel=1e-6)
    assert m['max_thrust_n'] == pytest.approx(6.4)
    assert m['thrust_saturation_time_s'] == pytest.approx(1.0, abs=0.02)
    assert m['max_tilt_deg'] == pytest.approx(math.degrees(0.4), rel=1e-3)
    assert m['altitude_hold']['max_abs_error_m'] == pytest.approx(0.2)   # z = 1, sp 1.2


def test_summarize_without_ground_truth(tmp_path):
    write_bag(tmp_path / 'bag', ground_truth=False)
    m = metrics.summarize(bagio.read_bag(tmp_path / 'bag'))
    assert m['source'] == 'estimate'
    assert m['peak_pitch_deg']['signed'] == pytest.approx(math.degrees(-0.05))
    assert m['max_thrust_n'] == pytest.approx(6.4)
    assert 'displacement_m' not in m


def _chunks(n, rng, pieces=7):
    """Random chunk boundaries over n samples (empty chunks and single samples included)."""
    cuts = np.sort(rng.integers(0, n + 1, size=pieces))
    return [slice(a, b) for a, b in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [n]]))]


def _same(a, b, path=''):
    """Nested dicts/lists equal, floats to 1e-9."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _same(a[k], b[k], f'{path}/{k}')
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f'{path}[{i}]')
    elif isinstance(a, float):
        assert b == pytest.approx(a, rel=1e-9, abs=1e-9), path
    else:
        assert a == b, path


@pytest.mark.parametrize('seed', range(5))
def test_streamed_metrics_equal_the_whole_series(seed):
    """Any chunking of the samples gives the metrics of the series in one piece."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, 30.0, 0.01)
    n = len(t)
    rows = np.zeros((n, 16))
    rows[:, 0] = t
    rows[:, 1:4] = np.cumsum(rng.normal(0, 0.01, (n, 3)), axis=0)
    rows[:, 4:6] = 0.02 * np.sin(t[:, None] * [1.0, 0.7]) + rng.normal(0, 0.001, (n, 2))
    rows[:, 6] = np.angle(np.exp(1j * (3.0 + 0.3 * t)))            # yaw wraps at +-pi
    rows[:, 10:13] = np.clip(4.8 + rng.normal(0, 1.0, (n, 3)), 0, 6.4)
    rows[:, 13:16] = np.clip(rng.normal(0, 0.5, (n, 3)), -math.radians(50), math.radians(50))
    windows = [{'name': 'a', 'channel': 'roll_deg', 'shape': 'sine', 'amplitude': 1.0,
                't0': 2.0, 't1': 8.0},
               {'name': 'b', 'channel': 'pitch_deg', 'shape': 'pulse', 'amplitude': 1.0,
                't0': 10.005, 't1': 29.0},
               {'name': 'c', 'channel': 'yaw_rate_dps', 'shape': 'step', 'amplitude': 1.0,
                't0': 25.0, 't1': 40.0},
               {'name': 'none', 't0': 50.0, 't1': 60.0}]
    sp_t = np.arange(0, 30.0, 0.02)
    setpoint = (sp_t, 1.0 + 0.1 * (sp_t > 12), sp_t > 5)
    whole = metrics.trajectory_metrics(rows, windows, setpoint)
    acc = metrics.TrajectoryMetrics(windows, 'stream')
    sp_parts = _chunks(len(sp_t), rng)
    for i, part in enumerate(_chunks(n, rng)):
        if i < len(sp_parts):                 # setpoints interleaved with the rows
            acc.add_setpoint(*(a[sp_parts[i]] for a in setpoint))
        acc.add(rows[part])
    for part in sp_parts[len(_chunks(n, np.random.default_rng(seed))):]:
        acc.add_setpoint(*(a[part] for a in setpoint))
    _same(whole, acc.result())
    assert whole['windows']['a']['tracking'] is not None
    mode = np.where((t > 0.33) & ((t < 12) | (t > 14)), 1, 2)
    reason = np.where(mode == 2, np.where(t > 1, 2, 1), 0)
    stale = np.cumsum(mode == 2)
    c = metrics.ControllerMetrics()
    for part in _chunks(n, rng):
        c.add(t[part], mode[part], stale[part], reason[part])
    _same(metrics.controller_metrics(t, mode, stale_inputs=stale, failsafe_reason=reason),
          c.result())


def test_the_start_up_failsafe_is_reported_apart_from_the_flight():
    """Failsafe while the estimator calibrates is the start-up phase, with its duration."""
    t = np.arange(0, 300) / 300
    mode = np.array([2] * 99 + [1] * 150 + [2] * 30 + [1] * 21)     # calibration, a dropout
    stale = np.cumsum(mode == 2)
    reason = np.where(mode == 2, 1, 0)
    c = metrics.controller_metrics(t, mode, stale_inputs=stale, failsafe_reason=reason)
    assert c['startup'] == {'duration_s': pytest.approx(0.33), 'modes': ['failsafe'],
                            'ended': True, 'stale_periods': 98}
    assert c['failsafe_entries_t_s'] == [pytest.approx(249 / 300)]
    assert c['failsafe_s'] == pytest.approx(129 / 300)
    assert c['in_flight']['failsafe_s'] == pytest.approx(30 / 300)
    assert c['in_flight']['stale_periods'] == 30
    assert c['in_flight']['failsafe_reasons_s'] == {'attitude': pytest.approx(0.1)}
    assert [(e['phase'], e['start_s'], e['end_s']) for e in c['failsafe_episodes']] == [
        ('start-up', 0.0, pytest.approx(0.33)), ('in flight', pytest.approx(0.83),
                                                 pytest.approx(0.93))]
    never = metrics.controller_metrics(t, np.full(300, 2))
    assert not never['startup']['ended'] and never['startup']['duration_s'] == t[-1]
    assert never['failsafe_episodes'][0]['end_s'] is None


def test_position_metrics_report_the_largest_altitude_change():
    t = np.linspace(0, 10, 101)
    z = 1.0 + np.where(t < 5, 0.3 * t, 1.5 - 0.5 * (t - 5))
    p = metrics.position_metrics(t, 0 * t, 0 * t, z)
    assert p['max_altitude_change_m'] == pytest.approx(1.5)
    assert p['displacement_m']['z'] == pytest.approx(-1.0)


def test_estimation_error_from_the_bag(tmp_path):
    """Estimate minus truth per axis, matched on the stamps, invalid estimates left out."""
    err, verr = (0.01, -0.02, 0.005), (0.1, 0.0, -0.05)
    write_bag(tmp_path / 'bag', duration=2.0, attitude_error=err, velocity_error=verr,
              invalid_every=10)
    est = metrics.summarize(bagio.read_bag(tmp_path / 'bag'))['estimation']
    assert est['estimator'] == 'ekf' and est['resets'] == 2
    assert est['valid_fraction'] == pytest.approx(0.9, abs=0.01)
    for axis, e in zip(('roll', 'pitch', 'yaw'), err):
        assert est['attitude_error_deg'][axis]['max'] == pytest.approx(math.degrees(abs(e)))
        assert est['attitude_error_deg'][axis]['rms'] == pytest.approx(math.degrees(abs(e)))
    for axis, e in zip('xyz', verr):
        assert est['velocity_error_m_s'][axis]['max'] == pytest.approx(abs(e), abs=1e-12)


def test_no_estimation_error_without_truth_or_velocity(tmp_path):
    write_bag(tmp_path / 'a', duration=1.0, ground_truth=False)
    assert 'estimation' not in metrics.summarize(bagio.read_bag(tmp_path / 'a'))
    write_bag(tmp_path / 'b', duration=1.0)
    est = metrics.summarize(bagio.read_bag(tmp_path / 'b'))['estimation']
    assert est['attitude_error_deg']['roll']['max'] == 0.0
    assert 'velocity_error_m_s' not in est                    # no velocity estimate in it


def _part(series, sl):
    """The messages ``sl`` of a bagio.Series, as a chunk of the stream."""
    import dataclasses

    return dataclasses.replace(series, t=series.t[sl], log_t=series.log_t[sl],
                               fields={k: v[sl] for k, v in series.fields.items()})


@pytest.mark.parametrize('seed', range(4))
def test_streamed_estimation_error_equals_the_whole_bag(tmp_path, seed):
    """Truth and estimate chunks in any interleaving give the numbers of the whole bag.

    One stream may be ahead of the other, or used up.
    """
    write_bag(tmp_path / 'bag', duration=2.0, attitude_error=(0.01, -0.02, 0.005),
              velocity_error=(0.1, 0.0, -0.05), invalid_every=7)
    series = bagio.read_bag(tmp_path / 'bag')
    gt, att = series[bagio.GROUND_TRUTH], series['/trt/attitude']
    whole = metrics.estimation_metrics(series)
    rng = np.random.default_rng(seed)
    acc = metrics.EstimationMetrics()
    parts = [('t', p) for p in _chunks(len(gt), rng)] + [('e', p) for p in _chunks(len(att),
                                                                                rng)]
    order = rng.permutation(len(parts)) if seed else range(len(parts))   # seed 0: truth first
    done = {'t': 0, 'e': 0}
    queues = {'t': [p for k, p in parts if k == 't'], 'e': [p for k, p in parts if k == 'e']}
    for i in order:
        kind = parts[i][0]
        sl = queues[kind][done[kind]]           # each stream's chunks stay in bag order
        done[kind] += 1
        (acc.add_truth if kind == 't' else acc.add_estimate)(
            _part(gt if kind == 't' else att, sl))
    _same(whole, acc.result())


@pytest.mark.parametrize('seed', [0, 1])
def test_altitude_stale_time_and_episodes_in_flight(seed):
    """The altitude hold's ``altitude_stale`` while ACTIVE in flight: time and episodes.

    Stale during the start-up or in failsafe is not counted (the hold does not fly then);
    streamed in random chunks it is the same as the whole stream.
    """
    t = np.arange(0, 900) / 300
    mode = np.where(t < 0.5, 2, np.where((t >= 2.0) & (t < 2.2), 2, 1))
    stale = ((t < 0.5) | ((t >= 1.0) & (t < 1.5)) | ((t >= 1.9) & (t < 2.5))
             | (t >= 2.9))
    c = metrics.ControllerMetrics()
    for part in _chunks(len(t), np.random.default_rng(seed)):
        c.add(t[part], mode[part], altitude_stale=stale[part])
    f = c.result()['in_flight']
    # 1.0-1.5, 1.9-2.0 and 2.2-2.5 (interrupted by the failsafe), 2.9-3.0
    assert f['altitude_stale_s'] == pytest.approx(0.5 + 0.1 + 0.3 + 0.1, abs=1e-9)
    assert f['altitude_stale_episodes'] == 4
    assert f['altitude_stale_starts_t_s'] == pytest.approx([1.0, 1.9, 2.2, 2.9])
    assert 'altitude_stale_s' not in metrics.controller_metrics(t, mode)['in_flight']
