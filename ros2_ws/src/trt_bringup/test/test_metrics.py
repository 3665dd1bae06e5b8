"""Metrics on synthetic series with known answers."""
import math
import pathlib
import sys

import numpy as np
import pytest

from trt_bringup import bagio, metrics
from trt_bringup.scenario import from_dict

sys.path.insert(0, str(pathlib.Path(__file__).parent))  # the synthetic helper
from synthetic import write_bag  # noqa: E402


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
