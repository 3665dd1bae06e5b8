"""Summary metrics of a flight, for comparison with the thesis chapter 6 results (no rclpy).

Inputs are plain arrays (SI, rad), so the functions serve the sim's ground truth and a real
flight's estimator/actuator logs alike. Outputs are in the units people read: degrees, metres,
newtons, seconds. :func:`summarize` picks what a bag has (``/trt/ground_truth`` if present,
otherwise ``/trt/attitude`` and ``/trt/actuator_command``) and returns one JSON-able dict.
"""

import math

import numpy as np

#: Defaults from thesis sec. 2.1 (tilt +-50 deg) and fig. 2.2 (about 650 g = 6.4 N per motor).
THRUST_MAX_N = 6.4
TILT_LIMIT_RAD = math.radians(50.0)
THRUST_TOL_N = 1e-3
TILT_TOL_RAD = 1e-4


def _deg(x):
    return float(np.degrees(x))


def _dt(t):
    """Per-sample durations [s]: forward differences, the last repeats the previous one."""
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return np.zeros(len(t))
    d = np.diff(t)
    return np.append(d, d[-1])


def _mask(t, t0, t1):
    t = np.asarray(t, dtype=float)
    return (t >= t0) & (t < t1) if t1 > t0 else np.zeros(len(t), bool)


def _at(t, values, when):
    """Value at time ``when`` [s] by linear interpolation (clamped to the recorded span)."""
    return float(np.interp(when, t, values))


def peak(values):
    """``{'abs': max |v|, 'signed': the value where |v| peaks, 'max': max v, 'min': min v}``."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return None
    i = int(np.argmax(np.abs(v)))
    return {'abs': float(abs(v[i])), 'signed': float(v[i]), 'max': float(v.max()),
            'min': float(v.min())}


def _peak_deg(values):
    p = peak(values)
    return None if p is None else {k: _deg(v) for k, v in p.items()}


def attitude_metrics(t, roll, pitch, yaw, windows=()):
    """Peak roll/pitch [deg], final yaw change and max yaw deviation [deg], per window too.

    ``windows``: iterable of ``{'name', 't0', 't1'}`` [s]. Yaw is unwrapped first. The yaw
    deviation of a window is max |yaw(t) - yaw(t0)| over [t0, t1).
    """
    t = np.asarray(t, dtype=float)
    yaw = np.unwrap(np.asarray(yaw, dtype=float))
    out = {
        'peak_roll_deg': _peak_deg(roll),
        'peak_pitch_deg': _peak_deg(pitch),
        'final_yaw_change_deg': _deg(yaw[-1] - yaw[0]) if len(yaw) else None,
        'max_yaw_deviation_deg': _deg(np.max(np.abs(yaw - yaw[0]))) if len(yaw) else None,
    }
    per = {}
    for w in windows or ():
        m = _mask(t, w['t0'], w['t1'])
        if not m.any():
            continue
        y0 = _at(t, yaw, w['t0'])
        per[w['name']] = {
            'peak_roll_deg': _peak_deg(np.asarray(roll)[m]),
            'peak_pitch_deg': _peak_deg(np.asarray(pitch)[m]),
            'yaw_change_deg': _deg(_at(t, yaw, w['t1']) - y0),
            'max_yaw_deviation_deg': _deg(np.max(np.abs(yaw[m] - y0))),
        }
        angle = {'roll_deg': roll, 'pitch_deg': pitch}.get(w.get('channel'))
        if w.get('shape') == 'sine' and angle is not None and w.get('amplitude'):
            tracking = sine_tracking(t[m], np.asarray(angle)[m], w)
            if tracking is not None:
                per[w['name']]['tracking'] = tracking
    if per:
        out['windows'] = per
    return out


def sine_tracking(t, angle, window):
    """How an angle [rad] followed a sine segment's setpoint over its window (sec. 5.8).

    ``window``: ``{'t0', 't1', 'amplitude'}`` (amplitude in deg, one period over [t0, t1)).
    Returns ``phase_lag_deg`` (> 0: the angle lags; ``trt_control.closed_loop.phase_lag``,
    a Fourier fit at the segment's frequency) and ``gain`` (the angle's amplitude over the
    setpoint's). None unless the samples cover the whole period (a run cut short inside it,
    or a window of one sample, would give a wrong lag or none).
    """
    from trt_control.closed_loop import phase_lag

    period = window['t1'] - window['t0']
    if len(t) < 3:
        return None
    dt = float(np.median(np.diff(t)))
    if not (t[0] - window['t0'] <= 1.5 * dt and window['t1'] - t[-1] <= 1.5 * dt):
        return None
    ref = math.radians(window['amplitude']) * np.sin(2 * np.pi * (t - window['t0']) / period)
    lag, gain = phase_lag(t, ref, angle, period)
    return {'phase_lag_deg': lag, 'gain': gain}


def _displacement(t, x, y, z, t0, t1):
    d = [_at(t, c, t1) - _at(t, c, t0) for c in (x, y, z)]
    return {'x': d[0], 'y': d[1], 'z': d[2], 'horizontal': math.hypot(d[0], d[1])}


def position_metrics(t, x, y, z, windows=()):
    """Displacement [m] end minus start (x, y, z, horizontal), max horizontal excursion, windows.

    A window's displacement is position at t1 minus position at t0 (interpolated).
    """
    t = np.asarray(t, dtype=float)
    x, y, z = (np.asarray(c, dtype=float) for c in (x, y, z))
    out = {'displacement_m': _displacement(t, x, y, z, t[0], t[-1]),
           'max_horizontal_excursion_m': float(np.max(np.hypot(x - x[0], y - y[0])))}
    per = {w['name']: _displacement(t, x, y, z, w['t0'], w['t1'])
           for w in windows or () if _mask(t, w['t0'], w['t1']).any()}
    if per:
        out['windows_displacement_m'] = per
    return out


def actuator_metrics(t, thrust, tilt, thrust_max=THRUST_MAX_N, tilt_limit=TILT_LIMIT_RAD):
    """Max tilt [deg], max thrust [N], saturation time [s].

    ``thrust``, ``tilt``: N x 3 [N], [rad]. A sample is saturated when any thrust is within
    1e-3 N of 0 or ``thrust_max``, or any |tilt| within 1e-4 rad of ``tilt_limit``; the
    saturation time sums the durations of saturated samples.
    """
    thrust = np.asarray(thrust, dtype=float).reshape(len(t), -1)
    tilt = np.asarray(tilt, dtype=float).reshape(len(t), -1)
    f_sat = (thrust <= THRUST_TOL_N) | (thrust >= thrust_max - THRUST_TOL_N)
    a_sat = np.abs(tilt) >= tilt_limit - TILT_TOL_RAD
    dt = _dt(t)
    return {
        'max_tilt_deg': _deg(np.max(np.abs(tilt))) if tilt.size else None,
        'max_thrust_n': float(np.max(thrust)) if thrust.size else None,
        'saturation_time_s': float(np.sum(dt[(f_sat | a_sat).any(axis=1)])),
        'thrust_saturation_time_s': float(np.sum(dt[f_sat.any(axis=1)])),
        'tilt_saturation_time_s': float(np.sum(dt[a_sat.any(axis=1)])),
    }


def altitude_metrics(t, z, sp_t, sp_altitude, sp_hold):
    """Altitude held: mean and max |z - setpoint| [m] while hold is on; None if never on.

    The setpoint (times ``sp_t``) is held piecewise constant (last value) onto ``t``.
    """
    t = np.asarray(t, dtype=float)
    sp_t = np.asarray(sp_t, dtype=float)
    if len(sp_t) == 0:
        return None
    idx = np.clip(np.searchsorted(sp_t, t, side='right') - 1, 0, len(sp_t) - 1)
    alt = np.asarray(sp_altitude, dtype=float)[idx]
    hold = np.asarray(sp_hold, dtype=bool)[idx] & (t >= sp_t[0])
    if not hold.any():
        return None
    err = np.abs(np.asarray(z, dtype=float)[hold] - alt[hold])
    return {'mean_abs_error_m': float(err.mean()), 'max_abs_error_m': float(err.max()),
            'hold_time_s': float(np.sum(_dt(t)[hold])), 'setpoint_m': float(alt[hold][-1])}


def scenario_setpoint_series(scenario, t):
    """(t, altitude [m], altitude_hold) of a scenario sampled at the times ``t``."""
    sps = [scenario.setpoint(float(ti)) for ti in t]
    return (np.asarray(t, dtype=float), np.array([s['altitude'] for s in sps]),
            np.array([s['altitude_hold'] for s in sps]))


def trajectory_metrics(traj, windows=(), setpoint=None, thrust_max=THRUST_MAX_N,
                       tilt_limit=TILT_LIMIT_RAD):
    """All metrics from a ``trajectory.csv`` array (N x 16, :data:`bagio.CSV_HEADER` order).

    ``setpoint``: optional (t, altitude, altitude_hold) arrays for the altitude-hold metric.
    """
    traj = np.asarray(traj, dtype=float)
    t = traj[:, 0]
    out = {'duration_s': float(t[-1] - t[0])}
    out.update(attitude_metrics(t, traj[:, 4], traj[:, 5], traj[:, 6], windows))
    out.update(position_metrics(t, traj[:, 1], traj[:, 2], traj[:, 3], windows))
    out.update(actuator_metrics(t, traj[:, 10:13], traj[:, 13:16], thrust_max, tilt_limit))
    if setpoint is not None:
        out['altitude_hold'] = altitude_metrics(t, traj[:, 3], *setpoint)
    return out


#: trt_msgs/ControllerStatus ``mode`` values.
CONTROLLER_MODES = {0: 'disarmed', 1: 'active', 2: 'failsafe'}
CONTROLLER_STATUS = '/trt/controller_status'


def controller_metrics(t, mode, max_changes=20):
    """What the controller did, from its status stream: ``t`` [s], ``mode`` (N,) values.

    ``final_mode``; ``modes``: time [s] in each mode seen (a sample lasts until the next);
    ``failsafe_s``: the time in failsafe; ``failsafe_entries_t_s``: sim times [s] it went from
    active into failsafe (lost its attitude input in flight; not the failsafe of the start,
    before the first attitude); ``changes``: the first ``max_changes`` mode changes as
    ``{'t_s', 'mode'}``.
    """
    t = np.asarray(t, dtype=float)
    order = np.argsort(t, kind='stable')
    t, mode = t[order], np.asarray(mode)[order].astype(int)
    names = [CONTROLLER_MODES.get(m, f'mode {m}') for m in mode.tolist()]
    modes = {}
    for name, d in zip(names, _dt(t)):
        modes[name] = modes.get(name, 0.0) + float(d)
    change = np.flatnonzero(np.diff(mode)) + 1
    entries = [float(t[i]) for i in change if mode[i] == 2 and mode[i - 1] == 1]
    return {'final_mode': names[-1], 'modes': modes, 'failsafe_s': modes.get('failsafe', 0.0),
            'failsafe_entries_t_s': entries,
            'changes': [{'t_s': float(t[i]), 'mode': names[i]} for i in change[:max_changes]]}


#: ``trt_msgs/Attitude.estimator`` codes.
ESTIMATOR_NAMES = {0: 'unknown', 1: 'complementary', 2: 'mahony', 3: 'madgwick', 4: 'ekf'}


def _stats(err):
    """``{'rms', 'max'}`` of an error column (max of the absolute value)."""
    return {'rms': float(np.sqrt(np.mean(err ** 2))), 'max': float(np.max(np.abs(err)))}


def matched_estimate(series):
    """``(t, truth, estimate, valid)`` arrays of the periods both streams have, or None.

    ``t`` [s] the periods' stamps; ``truth``, ``estimate``: dicts of ``euler`` (N x 3) [rad]
    and ``velocity`` (N x 3) [m/s] (the estimate's NaN where it has none); matched on the
    header stamp (both are stamped with the control period they describe). ``valid``: the
    estimate's flag (N,).
    """
    from trt_bringup.bagio import GROUND_TRUTH

    gt, att = series.get(GROUND_TRUTH), series.get('/trt/attitude')
    if gt is None or att is None or len(gt) < 2 or len(att) < 2 or 'euler.x' not in att:
        return None
    _, ig, ia = np.intersect1d(np.round(gt.t * 1e9).astype(np.int64),
                               np.round(att.t * 1e9).astype(np.int64), return_indices=True)
    if len(ig) < 2:
        return None

    def vec(s, name, idx):
        if f'{name}.x' not in s:
            return np.full((len(idx), 3), np.nan)
        return np.stack([np.asarray(s[f'{name}.{a}'], float)[idx] for a in 'xyz'], axis=1)

    valid = np.ones(len(ia), bool)
    if 'valid' in att:
        valid = np.asarray(att['valid'])[ia].astype(bool)
    v_est = vec(att, 'velocity', ia)
    if 'velocity_covariance' in att:
        has_v = np.asarray(att['velocity_covariance'], float).reshape(len(att), -1)[ia, 0] > 0
        v_est[~has_v] = np.nan
    else:
        v_est[:] = np.nan
    return (np.asarray(gt.t)[ig], {'euler': vec(gt, 'euler', ig),
                                   'velocity': vec(gt, 'velocity', ig)},
            {'euler': vec(att, 'euler', ia), 'velocity': v_est}, valid)


def estimation_metrics(series):
    """Estimation error from a bag with ground truth and ``/trt/attitude``; None otherwise.

    Over the periods with a valid estimate: RMS and max of estimate minus truth per axis, the
    Euler angles (thesis convention; yaw wrapped) in deg and, for an estimator with a
    velocity (the EKF's), the world velocity in m/s. Also the share of periods with a valid
    estimate, the estimator's name and its covariance resets.
    """
    matched = matched_estimate(series)
    if matched is None:
        return None
    _t, truth, est, valid = matched
    err = est['euler'] - truth['euler']
    err = (err + np.pi) % (2 * np.pi) - np.pi
    ok = valid & np.all(np.isfinite(err), axis=1)
    out = {'periods': int(len(valid)), 'valid_fraction': float(np.mean(valid))}
    att = series['/trt/attitude']
    if 'estimator' in att:
        out['estimator'] = ESTIMATOR_NAMES.get(int(np.asarray(att['estimator'])[-1]), 'unknown')
    if 'resets' in att:
        out['resets'] = int(np.max(att['resets']))
    if not ok.any():
        return out
    out['attitude_error_deg'] = {a: _stats(np.degrees(err[ok, i]))
                                 for i, a in enumerate(('roll', 'pitch', 'yaw'))}
    dv = est['velocity'] - truth['velocity']
    okv = ok & np.all(np.isfinite(dv), axis=1)
    if okv.any():
        out['velocity_error_m_s'] = {a: _stats(dv[okv, i]) for i, a in enumerate('xyz')}
    return out


def summarize(series, windows=(), scenario=None, thrust_max=THRUST_MAX_N,
              tilt_limit=TILT_LIMIT_RAD):
    """Metrics from ``bagio.read_bag`` output; uses whatever the bag has. JSON-able dict.

    With ``/trt/ground_truth``: everything of :func:`trajectory_metrics` (source
    ``ground_truth``). Otherwise attitude from ``/trt/attitude`` and actuators from
    ``/trt/actuator_command`` (source ``estimate``); no position metrics. Altitude hold uses
    ``/trt/setpoint`` if recorded, else ``scenario``. ``windows`` default to the scenario's.
    With ``/trt/controller_status``: ``controller`` (:func:`controller_metrics`). With ground
    truth and ``/trt/attitude``: ``estimation`` (:func:`estimation_metrics`).
    """
    out = _summarize(series, windows, scenario, thrust_max, tilt_limit)
    estimation = estimation_metrics(series)
    if estimation is not None:
        out['estimation'] = estimation
    status = series.get(CONTROLLER_STATUS)
    if status is not None and len(status) and 'mode' in status:
        out['controller'] = controller_metrics(status.t, status['mode'])
    return out


def _summarize(series, windows, scenario, thrust_max, tilt_limit):
    from trt_bringup.bagio import GROUND_TRUTH, trajectory
    if scenario is not None and not windows:
        windows = scenario.windows()
    gt = series.get(GROUND_TRUTH)
    sp = series.get('/trt/setpoint')
    if gt is not None and len(gt) > 1:
        traj = trajectory(gt)
        setpoint = None
        if sp is not None and len(sp) and 'altitude' in sp:
            order = np.argsort(sp.t, kind='stable')
            setpoint = (sp.t[order], sp['altitude'][order], sp['altitude_hold'][order])
        elif scenario is not None:
            setpoint = scenario_setpoint_series(scenario, traj[:, 0])
        out = {'source': 'ground_truth'}
        out.update(trajectory_metrics(traj, windows, setpoint, thrust_max, tilt_limit))
        return out
    out = {'source': 'estimate'}
    att = series.get('/trt/attitude')
    if att is not None and len(att) > 1:
        out['duration_s'] = float(att.t[-1] - att.t[0])
        out.update(attitude_metrics(att.t, att['euler.x'], att['euler.y'], att['euler.z'],
                                    windows))
    cmd = series.get('/trt/actuator_command')
    if cmd is not None and len(cmd) > 1:
        out.update(actuator_metrics(cmd.t, cmd['thrust'], cmd['tilt'], thrust_max, tilt_limit))
    return out
