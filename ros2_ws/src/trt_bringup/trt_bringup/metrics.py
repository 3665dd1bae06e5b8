"""Summary metrics of a flight, for comparison with the thesis chapter 6 results (no rclpy).

Inputs are plain arrays (SI, rad), so the functions serve the sim's ground truth and a real
flight's estimator/actuator logs alike. Outputs are in the units people read: degrees, metres,
newtons, seconds. :func:`summarize` picks what a bag has (``/trt/ground_truth`` if present,
otherwise ``/trt/attitude`` and ``/trt/actuator_command``) and returns one JSON-able dict.

Every metric is computed by an accumulator that takes the samples in chunks, in time order
(:class:`FlightMetrics` and the classes it holds), so a bag of any length is read in bounded
memory (``plot_cli.make_outputs`` feeds it :func:`bagio.iter_bag`'s chunks); the array
functions (:func:`attitude_metrics`, :func:`actuator_metrics`, ...) feed it one chunk. The
state kept is a few numbers per metric and window, whatever the flight's length. Per-sample
durations are forward differences (the last sample lasts as long as the one before it).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    from trt_bringup.bagio import Series
    from trt_bringup.scenario import Scenario

#: Defaults from thesis sec. 2.1 (tilt +-50 deg) and fig. 2.2 (about 650 g = 6.4 N per motor).
THRUST_MAX_N = 6.4
TILT_LIMIT_RAD = math.radians(50.0)
THRUST_TOL_N = 1e-3
TILT_TOL_RAD = 1e-4


def _deg(x: float) -> float:
    return float(np.degrees(x))


def _dt(t: np.ndarray) -> np.ndarray:
    """Per-sample durations [s]: forward differences, the last repeats the previous one."""
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return np.zeros(len(t))
    d = np.diff(t)
    return np.append(d, d[-1])


class _Durations:
    """Per-sample durations of a stream (:func:`_dt` over all chunks together).

    :meth:`add` returns the durations of the samples it can now time (all but the newest,
    whose duration needs the next sample) with their columns; :meth:`finish` the last one.
    """

    def __init__(self) -> None:
        self._held = None            # (t (1,), [column (1, ...)]) of the newest sample
        self._last_dt = None

    def add(self, t: np.ndarray, *columns: np.ndarray) -> tuple:
        """``(dt, columns)`` of the samples timed by this chunk (possibly none)."""
        t = np.asarray(t, dtype=float)
        columns = [np.asarray(c) for c in columns]
        if self._held is not None:
            t = np.concatenate([self._held[0], t])
            columns = [np.concatenate([h, c]) for h, c in zip(self._held[1], columns)]
        if not len(t):
            return np.zeros(0), columns
        self._held = (t[-1:], [c[-1:] for c in columns])
        if len(t) < 2:
            return np.zeros(0), [c[:0] for c in columns]
        dt = np.diff(t)
        self._last_dt = dt[-1]
        return dt, [c[:-1] for c in columns]

    def finish(self) -> tuple:
        """``(dt, columns)`` of the newest sample (empty if there was none)."""
        if self._held is None:
            return np.zeros(0), []
        dt = np.array([self._last_dt if self._last_dt is not None else 0.0])
        held, self._held = self._held, None
        return dt, held[1]


class Peak:
    """``{'abs', 'signed', 'max', 'min'}`` of a stream of values (see :func:`peak`)."""

    def __init__(self) -> None:
        self.abs = self.signed = self.max = self.min = None

    def add(self, values: np.ndarray) -> None:
        """Take a chunk of values."""
        v = np.asarray(values, dtype=float)
        if not v.size:
            return
        i = int(np.argmax(np.abs(v)))
        if self.abs is None or abs(v[i]) > self.abs:
            self.abs, self.signed = float(abs(v[i])), float(v[i])
        vmax, vmin = float(v.max()), float(v.min())
        self.max = vmax if self.max is None else max(self.max, vmax)
        self.min = vmin if self.min is None else min(self.min, vmin)

    def result(self, scale: float = 1.0) -> dict[str, float]:
        """The dict (values times ``scale``), or None without values."""
        if self.abs is None:
            return None
        return {k: float(getattr(self, k) * scale) for k in ('abs', 'signed', 'max', 'min')}


def peak(values: np.ndarray) -> dict[str, float]:
    """``{'abs': max |v|, 'signed': the value where |v| peaks, 'max': max v, 'min': min v}``."""
    p = Peak()
    p.add(values)
    return p.result()


_DEG = 180.0 / math.pi


class _Interpolated:
    """The value of a stream at one time ``when`` (linear, clamped to the span), once known."""

    def __init__(self, when: float) -> None:
        self.when = when
        self.value = None

    def add(self, t: np.ndarray, v: np.ndarray) -> None:
        """``t``, ``v``: a chunk with the sample before it prepended (if any)."""
        if self.value is None and len(t) and self.when <= t[-1]:
            self.value = float(np.interp(self.when, t, v))

    def finish(self, last: float) -> None:
        """Clamp to the last value if the stream ended before ``when``."""
        if self.value is None:
            self.value = last


class _Unwrap:
    """``np.unwrap`` across chunks: each chunk continues from the last unwrapped value."""

    def __init__(self) -> None:
        self.last = None

    def add(self, a: np.ndarray) -> np.ndarray:
        """The chunk ``a`` [rad] unwrapped."""
        a = np.asarray(a, dtype=float)
        if not len(a):
            return a
        if self.last is None:
            out = np.unwrap(a)
        else:
            out = np.unwrap(np.concatenate([[self.last], a]))[1:]
        self.last = float(out[-1])
        return out


class _SineFit:
    """Projections of a window's angle and setpoint sine for :func:`sine_tracking`."""

    def __init__(self, window: dict) -> None:
        self.window = window
        self.period = window['t1'] - window['t0']
        self.sums = np.zeros(4)            # ref.sin, ref.cos, y.sin, y.cos
        self.first = self.last = None
        self.n = 0

    def add(self, t: np.ndarray, angle: np.ndarray) -> None:
        if not len(t):
            return
        w = 2 * np.pi / self.period
        ref = math.radians(self.window['amplitude']) * np.sin(w * (t - self.window['t0']))
        s, c = np.sin(w * t), np.cos(w * t)
        self.sums += [np.dot(ref, s), np.dot(ref, c), np.dot(angle, s), np.dot(angle, c)]
        self.first = float(t[0]) if self.first is None else self.first
        self.last = float(t[-1])
        self.n += len(t)

    def result(self) -> dict | None:
        if self.n < 3:
            return None
        dt = (self.last - self.first) / (self.n - 1)
        if not (self.first - self.window['t0'] <= 1.5 * dt
                and self.window['t1'] - self.last <= 1.5 * dt):
            return None
        zr = complex(self.sums[0], self.sums[1])
        zy = complex(self.sums[2], self.sums[3])
        ratio = zy / zr
        # y = |r| sin(wt - lag): projection on (sin, cos) is (cos lag, -sin lag).
        return {'phase_lag_deg': -math.degrees(math.atan2(ratio.imag, ratio.real)),
                'gain': abs(ratio)}


def sine_tracking(t: np.ndarray, angle: np.ndarray, window: dict) -> dict | None:
    """How an angle [rad] followed a sine segment's setpoint over its window (sec. 5.8).

    ``window``: ``{'t0', 't1', 'amplitude'}`` (amplitude in deg, one period over [t0, t1)).
    Returns ``phase_lag_deg`` (> 0: the angle lags; the Fourier fit of
    ``trt_control.closed_loop.phase_lag`` at the segment's frequency, by sums over the
    samples) and ``gain`` (the angle's amplitude over the setpoint's). None unless the samples
    cover the whole period (first and last within 1.5 sample steps of its ends: a run cut
    short inside it, or a window of one sample, would give a wrong lag or none).
    """
    fit = _SineFit(window)
    fit.add(np.asarray(t, dtype=float), np.asarray(angle, dtype=float))
    return fit.result()


class _AttitudeWindow:
    """One window of :class:`AttitudeMetrics`."""

    def __init__(self, w: dict, tracked: bool) -> None:
        self.w = w
        self.roll, self.pitch = Peak(), Peak()
        self.y0, self.y1 = _Interpolated(w['t0']), _Interpolated(w['t1'])
        self.dev = None
        self.fit = _SineFit(w) if tracked else None

    def add(self, t: np.ndarray, roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray,
            te: np.ndarray, ye: np.ndarray, angle: np.ndarray | None) -> None:
        self.y0.add(te, ye)
        self.y1.add(te, ye)
        w = self.w
        m = (t >= w['t0']) & (t < w['t1']) if w['t1'] > w['t0'] else np.zeros(len(t), bool)
        if not m.any():
            return
        self.roll.add(roll[m])
        self.pitch.add(pitch[m])
        d = float(np.max(np.abs(yaw[m] - self.y0.value)))
        self.dev = d if self.dev is None else max(self.dev, d)
        if self.fit is not None:
            self.fit.add(t[m], angle[m])

    def result(self, last_yaw: float) -> dict:
        if self.dev is None:
            return None
        self.y1.finish(last_yaw)
        out = {'peak_roll_deg': self.roll.result(_DEG), 'peak_pitch_deg': self.pitch.result(_DEG),
               'yaw_change_deg': _deg(self.y1.value - self.y0.value),
               'max_yaw_deviation_deg': _deg(self.dev)}
        tracking = self.fit.result() if self.fit is not None else None
        if tracking is not None:
            out['tracking'] = tracking
        return out


class AttitudeMetrics:
    """Streaming :func:`attitude_metrics`: :meth:`add` chunks of (t, roll, pitch, yaw)."""

    def __init__(self, windows: list = ()) -> None:
        self.roll, self.pitch = Peak(), Peak()
        self._unwrap = _Unwrap()
        self._first = None                 # first unwrapped yaw
        self._prev = None                  # (t, unwrapped yaw) of the last sample
        self._dev = None
        self._windows = []
        for w in windows or ():
            angle = {'roll_deg': 0, 'pitch_deg': 1}.get(w.get('channel'))
            tracked = w.get('shape') == 'sine' and angle is not None and bool(w.get('amplitude'))
            self._windows.append((_AttitudeWindow(w, tracked), angle))

    def add(self, t: np.ndarray, roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> None:
        """Take a chunk: times [s] and angles [rad] (thesis eq. 3.2)."""
        t = np.asarray(t, dtype=float)
        if not len(t):
            return
        roll, pitch = np.asarray(roll, dtype=float), np.asarray(pitch, dtype=float)
        yaw = self._unwrap.add(yaw)
        if self._first is None:
            self._first = float(yaw[0])
        self.roll.add(roll)
        self.pitch.add(pitch)
        d = float(np.max(np.abs(yaw - self._first)))
        self._dev = d if self._dev is None else max(self._dev, d)
        te = t if self._prev is None else np.concatenate([[self._prev[0]], t])
        ye = yaw if self._prev is None else np.concatenate([[self._prev[1]], yaw])
        for window, angle in self._windows:
            window.add(t, roll, pitch, yaw, te, ye, (roll, pitch)[angle] if angle is not None
                       else None)
        self._prev = (float(t[-1]), float(yaw[-1]))

    def result(self) -> dict:
        """The :func:`attitude_metrics` dict."""
        last = self._prev[1] if self._prev is not None else None
        out = {
            'peak_roll_deg': self.roll.result(_DEG),
            'peak_pitch_deg': self.pitch.result(_DEG),
            'final_yaw_change_deg': _deg(last - self._first) if last is not None else None,
            'max_yaw_deviation_deg': _deg(self._dev) if self._dev is not None else None,
        }
        per = {}
        for window, _ in self._windows:
            r = window.result(last)
            if r is not None:
                per[window.w['name']] = r
        if per:
            out['windows'] = per
        return out


def attitude_metrics(t: np.ndarray, roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray,
                     windows: Sequence[dict] = ()) -> dict:
    """Peak roll/pitch [deg], final yaw change and max yaw deviation [deg], per window too.

    ``windows``: iterable of ``{'name', 't0', 't1'}`` [s]. Yaw is unwrapped first. The yaw
    deviation of a window is max |yaw(t) - yaw(t0)| over [t0, t1). A sine window of a roll or
    pitch segment also gets ``tracking`` (:func:`sine_tracking`).
    """
    acc = AttitudeMetrics(windows)
    acc.add(t, roll, pitch, yaw)
    return acc.result()


class PositionMetrics:
    """Streaming :func:`position_metrics`: :meth:`add` chunks of (t, x, y, z)."""

    def __init__(self, windows: list = ()) -> None:
        self._first = self._last = None
        self._excursion = 0.0
        self._climb = 0.0
        self._prev = None
        self._windows = [(w, [_Interpolated(w['t0']) for _ in range(3)],
                          [_Interpolated(w['t1']) for _ in range(3)], [False])
                         for w in windows or ()]

    def add(self, t: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> None:
        """Take a chunk: times [s], position [m] (world, z up)."""
        t = np.asarray(t, dtype=float)
        if not len(t):
            return
        xyz = np.column_stack([x, y, z]).astype(float)
        if self._first is None:
            self._first = xyz[0].copy()
        rel = xyz - self._first
        self._excursion = max(self._excursion, float(np.max(np.hypot(rel[:, 0], rel[:, 1]))))
        self._climb = max(self._climb, float(np.max(np.abs(rel[:, 2]))))
        te = t if self._prev is None else np.concatenate([[self._prev[0]], t])
        pe = xyz if self._prev is None else np.vstack([self._prev[1], xyz])
        for w, at0, at1, seen in self._windows:
            for i in range(3):
                at0[i].add(te, pe[:, i])
                at1[i].add(te, pe[:, i])
            seen[0] = seen[0] or bool(((t >= w['t0']) & (t < w['t1'])).any())
        self._last = xyz[-1].copy()
        self._prev = (float(t[-1]), xyz[-1].copy())

    def result(self) -> dict:
        """The :func:`position_metrics` dict (empty without samples)."""
        if self._first is None:
            return {}
        out = {'displacement_m': _displacement(self._first, self._last),
               'max_horizontal_excursion_m': self._excursion,
               'max_altitude_change_m': self._climb}
        per = {}
        for w, at0, at1, seen in self._windows:
            if seen[0]:
                for i in range(3):
                    at1[i].finish(float(self._last[i]))
                per[w['name']] = _displacement([a.value for a in at0], [a.value for a in at1])
        if per:
            out['windows_displacement_m'] = per
        return out


def _displacement(p0: np.ndarray, p1: np.ndarray) -> dict[str, float]:
    d = [float(b - a) for a, b in zip(p0, p1)]
    return {'x': d[0], 'y': d[1], 'z': d[2], 'horizontal': math.hypot(d[0], d[1])}


def position_metrics(t: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray,
                     windows: Sequence[dict] = ()) -> dict:
    """Displacement [m] end minus start (x, y, z, horizontal), max horizontal excursion, windows.

    ``max_altitude_change_m``: max |z - z(start)|. A window's displacement is position at t1
    minus position at t0 (interpolated).
    """
    acc = PositionMetrics(windows)
    acc.add(t, x, y, z)
    return acc.result()


class ActuatorMetrics:
    """Streaming :func:`actuator_metrics`: :meth:`add` chunks of (t, thrust, tilt)."""

    def __init__(self, thrust_max: float = THRUST_MAX_N,
                 tilt_limit: float = TILT_LIMIT_RAD) -> None:
        self.thrust_max, self.tilt_limit = thrust_max, tilt_limit
        self._times = _Durations()
        self._tilt = self._thrust = None
        self._sat = np.zeros(3)           # any, thrust, tilt [s]

    def add(self, t: np.ndarray, thrust: np.ndarray, tilt: np.ndarray) -> None:
        """Take a chunk: times [s], thrusts N x 3 [N], tilts N x 3 [rad]."""
        n = len(t)
        thrust = np.asarray(thrust, dtype=float).reshape(n, -1)
        tilt = np.asarray(tilt, dtype=float).reshape(n, -1)
        if n:
            if tilt.size:
                m = float(np.max(np.abs(tilt)))
                self._tilt = m if self._tilt is None else max(self._tilt, m)
            if thrust.size:
                m = float(np.max(thrust))
                self._thrust = m if self._thrust is None else max(self._thrust, m)
        f_sat = ((thrust <= THRUST_TOL_N) | (thrust >= self.thrust_max - THRUST_TOL_N)).any(1)
        a_sat = (np.abs(tilt) >= self.tilt_limit - TILT_TOL_RAD).any(axis=1)
        self._count(*self._times.add(t, f_sat, a_sat))

    def _count(self, dt: np.ndarray, cols: list[np.ndarray]) -> None:
        if len(dt):
            f_sat, a_sat = cols
            self._sat += [np.sum(dt[f_sat | a_sat]), np.sum(dt[f_sat]), np.sum(dt[a_sat])]

    def result(self) -> dict[str, float]:
        """The :func:`actuator_metrics` dict."""
        self._count(*self._times.finish())
        return {
            'max_tilt_deg': _deg(self._tilt) if self._tilt is not None else None,
            'max_thrust_n': self._thrust,
            'saturation_time_s': float(self._sat[0]),
            'thrust_saturation_time_s': float(self._sat[1]),
            'tilt_saturation_time_s': float(self._sat[2]),
        }


def actuator_metrics(t: np.ndarray, thrust: np.ndarray, tilt: np.ndarray,
                     thrust_max: float = THRUST_MAX_N, tilt_limit: float = TILT_LIMIT_RAD) -> dict:
    """Max tilt [deg], max thrust [N], saturation time [s].

    ``thrust``, ``tilt``: N x 3 [N], [rad]. A sample is saturated when any thrust is within
    1e-3 N of 0 or ``thrust_max``, or any |tilt| within 1e-4 rad of ``tilt_limit``; the
    saturation time sums the durations of saturated samples.
    """
    acc = ActuatorMetrics(thrust_max, tilt_limit)
    acc.add(t, thrust, tilt)
    return acc.result()


class AltitudeMetrics:
    """Streaming :func:`altitude_metrics`: setpoints and altitudes as they come, in time order.

    A sample at time t takes the last setpoint stamped at or before t, so samples at or after
    the newest setpoint wait (in a buffer of at most :data:`PENDING_MAX` samples; beyond it,
    as at the end, they take the newest) until a later setpoint says none came between.
    """

    #: Samples waiting for the next setpoint at most (a setpoint stream that stopped).
    PENDING_MAX = 100_000

    def __init__(self) -> None:
        self._sp = None                  # (t, altitude, hold) arrays not yet superseded
        self._sp_first = None
        self._pending = (np.zeros(0), np.zeros(0))
        self._times = _Durations()
        self._sum = self._max = self._hold_s = 0.0
        self._n = 0
        self._setpoint = None
        self._released = None            # time [s] of the last sample taken

    def add_setpoint(self, t: np.ndarray, altitude: np.ndarray, hold: np.ndarray) -> None:
        """Take a chunk of setpoints: times [s], altitude [m], hold flags."""
        t = np.asarray(t, dtype=float)
        if not len(t):
            return
        order = np.argsort(t, kind='stable')
        new = (t[order], np.asarray(altitude, dtype=float)[order],
               np.asarray(hold, dtype=bool)[order])
        if self._sp_first is None:
            self._sp_first = float(new[0][0])
        self._sp = new if self._sp is None else tuple(
            np.concatenate([a, b]) for a, b in zip(self._sp, new))
        self._release(final=False)

    def add(self, t: np.ndarray, z: np.ndarray) -> None:
        """Take a chunk of altitudes: times [s], z [m] (world, z up)."""
        self._pending = (np.concatenate([self._pending[0], np.asarray(t, dtype=float)]),
                         np.concatenate([self._pending[1], np.asarray(z, dtype=float)]))
        self._release(final=False)

    def _release(self, final: bool) -> None:
        t, z = self._pending
        if self._sp is None:
            if not len(t):
                return
            if final or len(t) > self.PENDING_MAX:
                self._take(t, z, None, None)       # no setpoint at all: no hold
                self._pending = (t[:0], z[:0])
            return
        sp_t = self._sp[0]
        ready = len(t) if final or len(t) > self.PENDING_MAX else int(
            np.searchsorted(t, sp_t[-1], side='left'))
        if ready:
            idx = np.clip(np.searchsorted(sp_t, t[:ready], side='right') - 1, 0, len(sp_t) - 1)
            self._take(t[:ready], z[:ready], self._sp[1][idx], self._sp[2][idx])
            self._pending = (t[ready:], z[ready:])
            self._released = float(t[ready - 1])
        if self._released is not None:
            # later samples are not earlier than the last one taken: setpoints before its own
            # are superseded (the state stays small however long the flight)
            keep = max(int(np.searchsorted(sp_t, self._released, side='right')) - 1, 0)
            self._sp = tuple(a[keep:] for a in self._sp)

    def _take(self, t: np.ndarray, z: np.ndarray, alt: np.ndarray, hold: np.ndarray) -> None:
        if hold is None:
            hold, alt = np.zeros(len(t), bool), np.zeros(len(t))
        else:
            hold = hold & (t >= self._sp_first)
        dt, (z, alt, hold) = self._times.add(t, z, alt, hold)
        self._count(dt, z, alt, hold)

    def _count(self, dt: np.ndarray, z: np.ndarray, alt: np.ndarray, hold: np.ndarray) -> None:
        if len(dt) and hold.any():
            err = np.abs(z[hold] - alt[hold])
            self._sum += float(err.sum())
            self._n += int(hold.sum())
            self._max = max(self._max, float(err.max()))
            self._hold_s += float(np.sum(dt[hold]))
            self._setpoint = float(alt[hold][-1])

    def result(self) -> dict:
        """The :func:`altitude_metrics` dict, or None if hold was never on."""
        self._release(final=True)
        dt, cols = self._times.finish()
        if len(dt):
            self._count(dt, *cols)
        if not self._n:
            return None
        return {'mean_abs_error_m': self._sum / self._n, 'max_abs_error_m': self._max,
                'hold_time_s': self._hold_s, 'setpoint_m': self._setpoint}


def altitude_metrics(t: np.ndarray, z: np.ndarray, sp_t: np.ndarray, sp_altitude: np.ndarray,
                     sp_hold: np.ndarray) -> dict | None:
    """Altitude held: mean and max |z - setpoint| [m] while hold is on; None if never on.

    The setpoint (times ``sp_t``) is held piecewise constant (last value) onto ``t``.
    """
    if len(sp_t) == 0:
        return None
    acc = AltitudeMetrics()
    acc.add_setpoint(sp_t, sp_altitude, sp_hold)
    acc.add(t, z)
    return acc.result()


def scenario_setpoint_series(scenario: Scenario,
                             t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, altitude [m], altitude_hold) of a scenario sampled at the times ``t``."""
    sps = [scenario.setpoint(float(ti)) for ti in t]
    return (np.asarray(t, dtype=float), np.array([s['altitude'] for s in sps]),
            np.array([s['altitude_hold'] for s in sps], dtype=bool))


class TrajectoryMetrics:
    """Streaming :func:`trajectory_metrics`: chunks of ``trajectory.csv`` rows (N x 16).

    ``setpoint``: ``'stream'`` (setpoints come through :meth:`add_setpoint`), a Scenario
    (its altitude setpoint, sampled at the rows' times), or None (no altitude metric).
    """

    def __init__(self, windows: list = (), setpoint: str | None = None,
                 thrust_max: float = THRUST_MAX_N, tilt_limit: float = TILT_LIMIT_RAD) -> None:
        self.attitude = AttitudeMetrics(windows)
        self.position = PositionMetrics(windows)
        self.actuators = ActuatorMetrics(thrust_max, tilt_limit)
        self.altitude = AltitudeMetrics() if setpoint is not None else None
        self._scenario = setpoint if setpoint not in (None, 'stream') else None
        self._t0 = self._t1 = None

    def add_setpoint(self, t: np.ndarray, altitude: np.ndarray, hold: np.ndarray) -> None:
        """Setpoints (with ``setpoint='stream'``): times [s], altitude [m], hold flags."""
        if self.altitude is not None and self._scenario is None:
            self.altitude.add_setpoint(t, altitude, hold)

    def add(self, rows: np.ndarray) -> None:
        """Take a chunk of rows (:data:`bagio.CSV_HEADER` columns)."""
        rows = np.asarray(rows, dtype=float)
        if not len(rows):
            return
        t = rows[:, 0]
        self._t0 = float(t[0]) if self._t0 is None else self._t0
        self._t1 = float(t[-1])
        self.attitude.add(t, rows[:, 4], rows[:, 5], rows[:, 6])
        self.position.add(t, rows[:, 1], rows[:, 2], rows[:, 3])
        self.actuators.add(t, rows[:, 10:13], rows[:, 13:16])
        if self._scenario is not None:
            self.altitude.add_setpoint(*scenario_setpoint_series(self._scenario, t))
        if self.altitude is not None:
            self.altitude.add(t, rows[:, 3])

    def result(self) -> dict:
        """The :func:`trajectory_metrics` dict."""
        out = {'duration_s': self._t1 - self._t0 if self._t0 is not None else 0.0}
        out.update(self.attitude.result())
        out.update(self.position.result())
        out.update(self.actuators.result())
        if self.altitude is not None:
            out['altitude_hold'] = self.altitude.result()
        return out


def trajectory_metrics(traj: np.ndarray, windows: Sequence[dict] = (),
                       setpoint: tuple | None = None, thrust_max: float = THRUST_MAX_N,
                       tilt_limit: float = TILT_LIMIT_RAD) -> dict:
    """All metrics from a ``trajectory.csv`` array (N x 16, :data:`bagio.CSV_HEADER` order).

    ``setpoint``: optional (t, altitude, altitude_hold) arrays for the altitude-hold metric.
    """
    acc = TrajectoryMetrics(windows, 'stream' if setpoint is not None else None, thrust_max,
                            tilt_limit)
    if setpoint is not None:
        acc.add_setpoint(*setpoint)
    acc.add(traj)
    return acc.result()


#: trt_msgs/ControllerStatus ``mode`` values.
CONTROLLER_MODES = {0: 'disarmed', 1: 'active', 2: 'failsafe'}
ACTIVE, FAILSAFE = 1, 2
#: trt_msgs/ControllerStatus ``failsafe_reason`` bits (where the message has the field).
FAILSAFE_REASONS = {1: 'attitude', 2: 'setpoint', 4: 'output'}
CONTROLLER_STATUS = '/trt/controller_status'


class ControllerMetrics:
    """Streaming :func:`controller_metrics`: chunks of the controller's status stream.

    The *start-up phase* runs from the first status to the first ACTIVE one (the estimator's
    calibration: no attitude yet, so the controller holds its failsafe output); it is
    reported as ``startup`` (``duration_s``, the modes seen, the stale periods counted in
    it), apart from what happens in flight, after it. A run that never became active is all
    start-up (``startup.ended`` false).
    """

    def __init__(self, max_changes: int = 20) -> None:
        self.max_changes = max_changes
        self._times = _Durations()
        self._modes = {}
        self._flight = {}                    # mode name -> time [s] after the start-up
        self._reasons = {}                   # reason -> time [s] in flight
        self._changes = []
        self._entries = []
        self._episodes = []                  # failsafe episodes: {'start_s', 'end_s', ...}
        self._n_episodes = 0
        self._last = None                    # (t, mode) of the last sample
        self._first_t = self._active_t = None
        self._startup_modes = set()
        self._stale = {'first': None, 'at_active': None, 'last': None}
        self._rejected = None
        self._final = None
        self._alt = None                     # altitude_stale in flight: {'s', 'episodes', ...}
        self._alt_prev = False

    def add(self, t: np.ndarray, mode: np.ndarray, stale_inputs: np.ndarray | None = None,
            failsafe_reason: np.ndarray | None = None,
            rejected_inputs: np.ndarray | None = None,
            altitude_stale: np.ndarray | None = None) -> None:
        """Take a chunk: times [s], modes and, where the message has them, the counters.

        ``altitude_stale``: the status flag (the altitude hold had no altitude and flew the
        stick's thrust); its time and episodes while ACTIVE in flight are counted.
        """
        t = np.asarray(t, dtype=float)
        if not len(t):
            return
        order = np.argsort(t, kind='stable')
        t, mode = t[order], np.asarray(mode)[order].astype(int)
        reason = (np.asarray(failsafe_reason)[order].astype(int) if failsafe_reason is not None
                  else np.zeros(len(t), int))
        if self._first_t is None:
            self._first_t = float(t[0])
        if self._active_t is None:
            active = np.flatnonzero(mode == ACTIVE)
            upto = active[0] if len(active) else len(t)
            self._startup_modes.update(CONTROLLER_MODES.get(m, f'mode {m}')
                                       for m in mode[:upto].tolist())
            if len(active):
                self._active_t = float(t[active[0]])
                if stale_inputs is not None:
                    self._stale['at_active'] = int(np.asarray(stale_inputs)[order][active[0]])
        if stale_inputs is not None:
            stale = np.asarray(stale_inputs)[order]
            if self._stale['first'] is None:
                self._stale['first'] = int(stale[0])
            self._stale['last'] = int(stale[-1])
        if rejected_inputs is not None:
            self._rejected = int(np.asarray(rejected_inputs)[order][-1])
        if altitude_stale is not None:
            alt = np.asarray(altitude_stale)[order].astype(bool)
            if self._alt is None:
                self._alt = {'s': 0.0, 'episodes': 0, 'starts_t_s': []}
        else:
            alt = np.zeros(len(t), bool)
        self._mode_changes(t, mode)
        self._count(*self._times.add(t, t, mode, reason, alt))
        self._last = (float(t[-1]), int(mode[-1]))

    def _mode_changes(self, t: np.ndarray, mode: np.ndarray) -> None:
        prev = np.concatenate([[self._last[1]], mode]) if self._last is not None else mode
        tt = np.concatenate([[self._last[0]], t]) if self._last is not None else t
        for i in np.flatnonzero(np.diff(prev)) + 1:
            name = CONTROLLER_MODES.get(int(prev[i]), f'mode {prev[i]}')
            if len(self._changes) < self.max_changes:
                self._changes.append({'t_s': float(tt[i]), 'mode': name})
            if prev[i] == FAILSAFE and prev[i - 1] == ACTIVE:
                self._entries.append(float(tt[i]))
            if prev[i] == FAILSAFE:
                self._n_episodes += 1
                if len(self._episodes) < self.max_changes:
                    self._episodes.append({'start_s': float(tt[i]), 'end_s': None})
            elif prev[i - 1] == FAILSAFE and self._episodes and \
                    self._episodes[-1]['end_s'] is None:
                self._episodes[-1]['end_s'] = float(tt[i])
        if self._last is None and len(mode) and mode[0] == FAILSAFE:
            self._n_episodes += 1
            self._episodes.insert(0, {'start_s': float(t[0]), 'end_s': None})
            ends = np.flatnonzero(mode != FAILSAFE)
            if len(ends):
                self._episodes[0]['end_s'] = float(t[ends[0]])

    def _count(self, dt: np.ndarray, cols: list[np.ndarray]) -> None:
        if not len(dt):
            return
        times, mode, reason, alt = cols
        for m in np.unique(mode):
            name = CONTROLLER_MODES.get(int(m), f'mode {m}')
            self._modes[name] = self._modes.get(name, 0.0) + float(np.sum(dt[mode == m]))
        if self._active_t is None:
            return
        flight = times >= self._active_t          # in flight: from the first ACTIVE sample
        for m in np.unique(mode[flight]):
            name = CONTROLLER_MODES.get(int(m), f'mode {m}')
            self._flight[name] = self._flight.get(name, 0.0) + float(
                np.sum(dt[flight & (mode == m)]))
        if self._alt is not None:
            hit = flight & (mode == ACTIVE) & alt
            self._alt['s'] += float(np.sum(dt[hit]))
            starts = np.flatnonzero(hit & ~np.concatenate([[self._alt_prev], hit[:-1]]))
            self._alt['episodes'] += len(starts)
            self._alt['starts_t_s'] += [float(times[i]) for i in starts][
                :max(0, self.max_changes - len(self._alt['starts_t_s']))]
            self._alt_prev = bool(hit[-1])
        fs = flight & (mode == FAILSAFE)
        for bit, name in FAILSAFE_REASONS.items():
            hit = fs & ((reason & bit) != 0)
            if hit.any():
                self._reasons[name] = self._reasons.get(name, 0.0) + float(np.sum(dt[hit]))

    def result(self) -> dict[str, Any]:
        """The :func:`controller_metrics` dict (None without a status)."""
        if self._last is None:
            return None
        self._count(*self._times.finish())
        modes = dict(sorted(self._modes.items(), key=lambda kv: -kv[1]))
        end = self._last[0]
        startup_end = self._active_t if self._active_t is not None else end
        stale = self._stale
        out = {
            'final_mode': CONTROLLER_MODES.get(self._last[1], f'mode {self._last[1]}'),
            'modes': modes, 'failsafe_s': modes.get('failsafe', 0.0),
            'startup': {'duration_s': startup_end - self._first_t,
                        'modes': sorted(self._startup_modes),
                        'ended': self._active_t is not None},
            'in_flight': {'modes': self._flight,
                          'failsafe_s': self._flight.get('failsafe', 0.0)},
            'failsafe_entries_t_s': self._entries,
            'failsafe_episodes': [dict(e, phase='start-up' if e['start_s'] < startup_end
                                       or self._active_t is None else 'in flight')
                                  for e in self._episodes],
            'failsafe_episode_count': self._n_episodes,
            'changes': self._changes,
        }
        if self._reasons:
            out['in_flight']['failsafe_reasons_s'] = self._reasons
        if self._alt is not None:
            out['in_flight']['altitude_stale_s'] = self._alt['s']
            out['in_flight']['altitude_stale_episodes'] = self._alt['episodes']
            out['in_flight']['altitude_stale_starts_t_s'] = self._alt['starts_t_s']
        if stale['last'] is not None:
            at = stale['at_active'] if stale['at_active'] is not None else stale['last']
            out['startup']['stale_periods'] = at - stale['first']
            out['in_flight']['stale_periods'] = stale['last'] - at
        if self._rejected is not None:
            out['rejected_inputs'] = self._rejected
        return out


def controller_metrics(t: np.ndarray, mode: np.ndarray, max_changes: int = 20,
                       stale_inputs: np.ndarray | None = None,
                       failsafe_reason: np.ndarray | None = None) -> dict:
    """What the controller did, from its status stream: ``t`` [s], ``mode`` (N,) values.

    ``final_mode``; ``modes``: time [s] in each mode seen (a sample lasts until the next);
    ``failsafe_s``: the time in failsafe, start-up included; ``startup``: the start-up phase
    (:class:`ControllerMetrics`); ``in_flight``: time per mode after it (and, with
    ``stale_inputs`` and ``failsafe_reason``, the stale periods and time per failsafe
    reason); ``failsafe_entries_t_s``: sim times [s] it went from active into failsafe (in
    flight); ``failsafe_episodes``: the first ``max_changes`` failsafe episodes, start-up
    included (``start_s``, ``end_s``: None if to the end, ``phase``);
    ``changes``: the first ``max_changes`` mode changes as ``{'t_s', 'mode'}``.
    """
    acc = ControllerMetrics(max_changes)
    acc.add(t, mode, stale_inputs, failsafe_reason)
    return acc.result()


class RcLossMetrics:
    """The setpoint mapper's RC loss (``/trt/setpoint`` ``rc_lost``), streamed.

    RC counts as lost until the first valid frame (the start, as for the controller); after
    that first frame, each stretch of ``rc_lost`` is an episode in flight: the mapper flew its
    RC-loss action (level, slow descent) instead of the pilot's sticks.
    """

    def __init__(self, max_episodes: int = 20) -> None:
        self.max_episodes = max_episodes
        self._times = _Durations()
        self._found = None            # time [s] of the first frame not lost
        self._first = None
        self._last = None             # rc_lost of the last sample
        self._startup_s = self._flight_s = 0.0
        self._episodes = []
        self._count = 0

    def add(self, t: np.ndarray, rc_lost: np.ndarray) -> None:
        """Take a chunk: times [s] and ``rc_lost`` flags."""
        t = np.asarray(t, dtype=float)
        if not len(t):
            return
        lost = np.asarray(rc_lost, dtype=bool)
        self._first = float(t[0]) if self._first is None else self._first
        if self._found is None and (~lost).any():
            self._found = float(t[np.argmax(~lost)])
        prev = np.concatenate([[self._last], lost]) if self._last is not None else lost
        tt = np.concatenate([[0.0], t]) if self._last is not None else t
        for i in np.flatnonzero(prev[1:] & ~prev[:-1]) + 1:   # not lost -> lost
            self._count += 1
            if len(self._episodes) < self.max_episodes:
                self._episodes.append(float(tt[i]))
        self._last = bool(lost[-1])
        self._add(*self._times.add(t, t, lost))

    def _add(self, dt: np.ndarray, cols: list[np.ndarray]) -> None:
        if len(dt):
            times, lost = cols
            flight = (times >= self._found) if self._found is not None else np.zeros(
                len(times), bool)
            self._flight_s += float(np.sum(dt[lost & flight]))
            self._startup_s += float(np.sum(dt[lost & ~flight]))

    def result(self) -> dict:
        """``{'startup_s', 'in_flight_s', 'episodes', 'episode_starts_t_s'}``; None: no data."""
        if self._first is None:
            return None
        self._add(*self._times.finish())
        return {'startup_s': self._startup_s, 'in_flight_s': self._flight_s,
                'episodes': self._count, 'episode_starts_t_s': self._episodes,
                'found': self._found is not None}


#: ``trt_msgs/Attitude.estimator`` codes.
ESTIMATOR_NAMES = {0: 'unknown', 1: 'complementary', 2: 'mahony', 3: 'madgwick', 4: 'ekf',
                   5: 'ekf_steady'}


def _xyz(series: Series, name: str, n: int) -> np.ndarray:
    """``name.x/y/z`` of a chunk as N x 3 floats (NaN where the chunk has no such field)."""
    if f'{name}.x' not in series:
        return np.full((n, 3), np.nan)
    return np.stack([np.asarray(series[f'{name}.{a}'], float) for a in 'xyz'], axis=1)


class EstimationMetrics:
    """Estimate against truth, streamed: :func:`estimation_metrics`'s numbers chunk by chunk.

    :meth:`add_truth` (``/trt/ground_truth``) and :meth:`add_estimate` (``/trt/attitude``)
    take chunks in bag order; samples are matched on their header stamp (both are stamped
    with the control period they describe). A sample not matched once the other stream has
    gone past its stamp never will be and is dropped, so what waits stays small. ``collect``:
    keep the matched samples (:func:`matched_estimate`).
    """

    def __init__(self, collect: bool = False) -> None:
        self.collect = collect
        self._truth = None              # (ns, euler, velocity) waiting for an estimate
        self._est = None                # (ns, euler, velocity, valid) waiting for a truth
        self._matched = []
        self._n = self._n_valid = 0
        self._n_truth = self._n_est = 0
        self._sq = np.zeros(3)
        self._max = np.zeros(3)
        self._n_ok = 0
        self._vsq = np.zeros(3)
        self._vmax = np.zeros(3)
        self._n_vok = 0
        self.estimator = None
        self.resets = None

    def add_truth(self, series: Series) -> None:
        """A ground-truth chunk (trt_msgs/VehicleState)."""
        n = len(series)
        if not n or 'euler.x' not in series:
            return
        self._n_truth += n
        new = (np.round(np.asarray(series.t) * 1e9).astype(np.int64), _xyz(series, 'euler', n),
               _xyz(series, 'velocity', n))
        self._truth = new if self._truth is None else tuple(
            np.concatenate([a, b]) for a, b in zip(self._truth, new))
        self._match()

    def add_estimate(self, series: Series) -> None:
        """An attitude-estimate chunk (trt_msgs/Attitude)."""
        n = len(series)
        if not n or 'euler.x' not in series:
            return
        self._n_est += n
        valid = (np.asarray(series['valid']).astype(bool) if 'valid' in series
                 else np.ones(n, bool))
        v = _xyz(series, 'velocity', n)
        if 'velocity_covariance' in series:
            v[np.asarray(series['velocity_covariance'], float).reshape(n, -1)[:, 0] <= 0] = \
                np.nan
        else:
            v[:] = np.nan
        if 'estimator' in series:
            self.estimator = ESTIMATOR_NAMES.get(int(np.asarray(series['estimator'])[-1]),
                                                 'unknown')
        if 'resets' in series:
            r = int(np.max(series['resets']))
            self.resets = r if self.resets is None else max(self.resets, r)
        new = (np.round(np.asarray(series.t) * 1e9).astype(np.int64), _xyz(series, 'euler', n),
               v, valid)
        self._est = new if self._est is None else tuple(
            np.concatenate([a, b]) for a, b in zip(self._est, new))
        self._match()

    def _match(self) -> None:
        if self._truth is None or self._est is None:
            return
        (tn, te, tv), (en, ee, ev, valid) = self._truth, self._est
        if not len(tn) or not len(en):
            return
        _, ig, ia = np.intersect1d(tn, en, return_indices=True)
        if len(ig):
            self._take(tn[ig], te[ig], tv[ig], ee[ia], ev[ia], valid[ia])
        keep_t = np.ones(len(tn), bool)
        keep_t[ig] = False
        keep_t &= tn >= en.max()            # (older ones can no longer match)
        keep_e = np.ones(len(en), bool)
        keep_e[ia] = False
        keep_e &= en >= tn.max()
        self._truth = tuple(a[keep_t] for a in self._truth)
        self._est = tuple(a[keep_e] for a in self._est)

    def _take(self, ns: np.ndarray, truth_e: np.ndarray, truth_v: np.ndarray, est_e: np.ndarray,
              est_v: np.ndarray, valid: bool) -> None:
        err = (est_e - truth_e + np.pi) % (2 * np.pi) - np.pi
        ok = valid & np.all(np.isfinite(err), axis=1)
        self._n += len(ns)
        self._n_valid += int(valid.sum())
        if ok.any():
            e = np.degrees(err[ok])
            self._sq += np.sum(e ** 2, axis=0)
            self._max = np.maximum(self._max, np.max(np.abs(e), axis=0))
            self._n_ok += int(ok.sum())
        dv = est_v - truth_v
        okv = ok & np.all(np.isfinite(dv), axis=1)
        if okv.any():
            self._vsq += np.sum(dv[okv] ** 2, axis=0)
            self._vmax = np.maximum(self._vmax, np.max(np.abs(dv[okv]), axis=0))
            self._n_vok += int(okv.sum())
        if self.collect:
            self._matched.append((ns, truth_e, truth_v, est_e, est_v, valid))

    def matched(self) -> tuple | None:
        """``(t, truth, estimate, valid)`` as :func:`matched_estimate` (with ``collect``)."""
        if self._n < 2 or not self._matched:
            return None
        ns, te, tv, ee, ev, valid = (np.concatenate(p) for p in zip(*self._matched))
        return ns * 1e-9, {'euler': te, 'velocity': tv}, {'euler': ee, 'velocity': ev}, valid

    def result(self) -> dict:
        """The :func:`estimation_metrics` dict, or None (no two matched periods)."""
        if self._n < 2 or self._n_truth < 2 or self._n_est < 2:
            return None
        out = {'periods': self._n, 'valid_fraction': self._n_valid / self._n}
        if self.estimator is not None:
            out['estimator'] = self.estimator
        if self.resets is not None:
            out['resets'] = self.resets
        if not self._n_ok:
            return out
        rms = np.sqrt(self._sq / self._n_ok)
        out['attitude_error_deg'] = {a: {'rms': float(rms[i]), 'max': float(self._max[i])}
                                     for i, a in enumerate(('roll', 'pitch', 'yaw'))}
        if self._n_vok:
            vrms = np.sqrt(self._vsq / self._n_vok)
            out['velocity_error_m_s'] = {a: {'rms': float(vrms[i]), 'max': float(self._vmax[i])}
                                         for i, a in enumerate('xyz')}
        return out


def _estimation(series: dict, collect: bool = False) -> EstimationMetrics:
    from trt_bringup.bagio import GROUND_TRUTH

    acc = EstimationMetrics(collect=collect)
    gt, att = series.get(GROUND_TRUTH), series.get('/trt/attitude')
    if gt is not None and att is not None:
        acc.add_truth(gt)
        acc.add_estimate(att)
    return acc


def matched_estimate(series: dict) -> tuple | None:
    """``(t, truth, estimate, valid)`` arrays of the periods both streams have, or None.

    ``t`` [s] the periods' stamps; ``truth``, ``estimate``: dicts of ``euler`` (N x 3) [rad]
    and ``velocity`` (N x 3) [m/s] (the estimate's NaN where it has none); matched on the
    header stamp (both are stamped with the control period they describe). ``valid``: the
    estimate's flag (N,).
    """
    return _estimation(series, collect=True).matched()


def estimation_metrics(series: dict) -> dict | None:
    """Estimation error from a bag with ground truth and ``/trt/attitude``; None otherwise.

    Over the periods with a valid estimate: RMS and max of estimate minus truth per axis, the
    Euler angles (thesis convention; yaw wrapped) in deg and, for an estimator with a
    velocity (the EKF's), the world velocity in m/s. Also the share of periods with a valid
    estimate, the estimator's name and its covariance resets. (:class:`EstimationMetrics`.)
    """
    return _estimation(series).result()


class FlightMetrics:
    """All of a bag's metrics, from its chunks in bag order (what :func:`summarize` returns).

    ``source``: ``'ground_truth'`` (:meth:`add_trajectory` takes the resampled
    ``trajectory.csv`` rows) or ``'estimate'`` (attitude from :meth:`add_attitude`,
    actuators from :meth:`add_command`). ``setpoint``: ``'stream'`` (the bag's
    ``/trt/setpoint`` through :meth:`add_setpoint`), a Scenario, or None. ``windows``
    default to the scenario's. Controller status through :meth:`add_status`; the estimate
    against the truth through :meth:`add_truth` and :meth:`add_attitude`
    (:class:`EstimationMetrics`).
    """

    def __init__(self, source: str = 'ground_truth', scenario: Scenario | None = None,
                 windows: tuple = (), setpoint: str | None = None,
                 thrust_max: float = THRUST_MAX_N, tilt_limit: float = TILT_LIMIT_RAD) -> None:
        if scenario is not None and not windows:
            windows = scenario.windows()
        self.source = source
        self.trajectory = TrajectoryMetrics(windows, setpoint, thrust_max, tilt_limit)
        self.attitude = AttitudeMetrics(windows)
        self.actuators = ActuatorMetrics(thrust_max, tilt_limit)
        self.controller = ControllerMetrics()
        self.rc = RcLossMetrics()
        self.estimation = EstimationMetrics()
        self._att_span = None

    def add_trajectory(self, rows: np.ndarray) -> None:
        """Resampled ground truth rows (``bagio.Resampler``)."""
        self.trajectory.add(rows)

    def add_truth(self, series: Series) -> None:
        """A ``/trt/ground_truth`` chunk, for the estimation error."""
        self.estimation.add_truth(series)

    def add_setpoint(self, series: Series) -> None:
        """A ``/trt/setpoint`` chunk (a :class:`bagio.Series`)."""
        if len(series) and 'rc_lost' in series:
            self.rc.add(series.t, series['rc_lost'])
        if (self.source == 'ground_truth' and len(series) and 'altitude' in series
                and 'altitude_hold' in series):
            self.trajectory.add_setpoint(series.t, series['altitude'], series['altitude_hold'])

    def add_attitude(self, series: Series) -> None:
        """A ``/trt/attitude`` chunk (the estimation error; the attitude metrics without truth)."""
        self.estimation.add_estimate(series)
        if self.source == 'estimate' and len(series) and 'euler.x' in series:
            self.attitude.add(series.t, series['euler.x'], series['euler.y'], series['euler.z'])
            t0 = self._att_span[0] if self._att_span else float(series.t[0])
            self._att_span = (t0, float(series.t[-1]))

    def add_command(self, series: Series) -> None:
        """A ``/trt/actuator_command`` chunk (used when the bag has no ground truth)."""
        if self.source == 'estimate' and len(series) and 'thrust' in series:
            self.actuators.add(series.t, series['thrust'], series['tilt'])

    def add_status(self, series: Series) -> None:
        """A ``/trt/controller_status`` chunk."""
        if len(series) and 'mode' in series:
            self.controller.add(series.t, series['mode'], series.fields.get('stale_inputs'),
                                series.fields.get('failsafe_reason'),
                                series.fields.get('rejected_inputs'),
                                series.fields.get('altitude_stale'))

    def result(self) -> dict:
        """The metrics dict (see :func:`summarize`)."""
        if self.source == 'ground_truth':
            out = {'source': 'ground_truth'}
            out.update(self.trajectory.result())
        else:
            out = {'source': 'estimate'}
            if self._att_span is not None:
                out['duration_s'] = self._att_span[1] - self._att_span[0]
                out.update(self.attitude.result())
            actuators = self.actuators.result()
            if actuators['max_thrust_n'] is not None:
                out.update(actuators)
        estimation = self.estimation.result()
        if estimation is not None:
            out['estimation'] = estimation
        controller = self.controller.result()
        if controller is not None:
            out['controller'] = controller
        rc = self.rc.result()
        if rc is not None:
            out['rc'] = rc
        return out


def summarize(series: dict, windows: Sequence[dict] = (), scenario: Scenario | None = None,
              thrust_max: float = THRUST_MAX_N, tilt_limit: float = TILT_LIMIT_RAD) -> dict:
    """Metrics from ``bagio.read_bag`` output; uses whatever the bag has. JSON-able dict.

    With ``/trt/ground_truth``: everything of :func:`trajectory_metrics` (source
    ``ground_truth``). Otherwise attitude from ``/trt/attitude`` and actuators from
    ``/trt/actuator_command`` (source ``estimate``); no position metrics. Altitude hold uses
    ``/trt/setpoint`` if recorded, else ``scenario``. ``windows`` default to the scenario's.
    With ``/trt/controller_status``: ``controller`` (:func:`controller_metrics`); with the
    setpoint's ``rc_lost``: ``rc`` (:class:`RcLossMetrics`); with ground truth and
    ``/trt/attitude``: ``estimation`` (:func:`estimation_metrics`).
    """
    from trt_bringup.bagio import GROUND_TRUTH, trajectory

    gt = series.get(GROUND_TRUTH)
    sp = series.get('/trt/setpoint')
    has_sp = sp is not None and len(sp) > 0 and 'altitude' in sp
    acc = FlightMetrics('ground_truth' if gt is not None and len(gt) > 1 else 'estimate',
                        scenario, windows, 'stream' if has_sp else scenario, thrust_max,
                        tilt_limit)
    if sp is not None:
        acc.add_setpoint(sp)
    if acc.source == 'ground_truth':
        acc.add_trajectory(trajectory(gt))
    if gt is not None:
        acc.add_truth(gt)
    for topic, add in (('/trt/attitude', acc.add_attitude),
                       ('/trt/actuator_command', acc.add_command),
                       (CONTROLLER_STATUS, acc.add_status)):
        if series.get(topic) is not None:
            add(series[topic])
    return acc.result()
