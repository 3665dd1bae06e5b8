"""What a flight's summary must say: its metrics checked against documented thresholds (no rclpy).

``trt fly`` (and ``trt hil``) put every failed check in the summary's ``warnings`` (and on
stderr); a run with a warning is not complete and exits with status 1, because it did not do
what was asked. The thresholds are parameters with units and descriptions in
``trt_bringup/config/checks.yaml`` (:func:`thresholds`); ``--check NAME=VALUE`` overrides one.

- :func:`setpoint_clips`, before the flight: the scenario's setpoints beyond what the RC link
  can carry (the pilot flies by RC: full stick is the receiver gain, the altitude knob's full
  scale is ``altitude_range_m``), e.g. a 1000 m altitude step flown as 10 m or a 1e308 deg
  roll flown as 17.2 deg. Said at load time and in the summary.
- :func:`flight_warnings`, after it, from the metrics (:mod:`trt_bringup.metrics`): attitude
  beyond a limit, saturation time, the altitude change of a hover, the altitude-hold error,
  a start-up phase too long (or never ended), failsafe after the start-up (a stale or
  invalid input, or a command that was not finite: the time, the reasons where the status
  has ``failsafe_reason``, the periods its ``stale_inputs`` counted, the entry times), the
  setpoint mapper's RC loss after the first valid frame.

The start-up phase is the failsafe every flight begins in (the estimator's calibration at
rest, 0.5 s for the EKF: no attitude yet, so the controller holds its failsafe output); it is
reported with its duration (``controller.startup``), apart from failsafes in flight.
"""

from __future__ import annotations

import math
import pathlib
from typing import TYPE_CHECKING, Any

import numpy as np

from trt_common.safe_yaml import load_file, short

if TYPE_CHECKING:
    from trt_bringup.scenario import Scenario
    from trt_control.setpoint import MapperConfig

CONFIG = pathlib.Path(__file__).resolve().parent / 'config' / 'checks.yaml'
def specs(path: pathlib.Path = CONFIG) -> dict:
    """``{name: {'value', 'unit', 'description'}}`` from ``checks.yaml``."""
    data = load_file(path, 'checks file') or {}
    if not isinstance(data, dict):
        raise ValueError(f'checks file {path}: expected a mapping')
    out = {}
    for name, spec in data.items():
        if not isinstance(spec, dict) or set(spec) != {'value', 'unit', 'description'}:
            raise ValueError(f'checks file {path}: {name}: expected value, unit, description')
        out[name] = spec
    return out


def thresholds(overrides: dict | None = None, path: pathlib.Path = CONFIG) -> dict[str, float]:
    """The thresholds ``{name: value}``, ``overrides`` (``{name: value}``) applied.

    Every value must be a finite number >= 0; an unknown name or a bad value is a one-line
    ``ValueError`` naming it (as ``--check``).
    """
    spec = specs(path)
    values = {name: s['value'] for name, s in spec.items()}
    for name, value in (overrides or {}).items():
        if name not in spec:
            raise ValueError(f'--check: unknown check {str(name)[:40]}; choose from '
                             f'{", ".join(spec)}')
        values[name] = value
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                math.isfinite(value) and value >= 0):
            raise ValueError(f'--check {name}: expected a finite number >= 0 '
                             f'[{spec[name]["unit"]}], got {short(value)}')
    return values


def parse_check(text: str) -> tuple[str, float]:
    """``'max_attitude_deg=45'`` -> ``('max_attitude_deg', 45.0)`` (``ValueError`` naming it)."""
    name, sep, value = str(text).partition('=')
    if not sep or not name:
        raise ValueError(f'--check: expected NAME=VALUE, got {short(text)}')
    try:
        number = float(value)
    except ValueError:
        raise ValueError(f'--check {name}: {short(value)} is not a number') from None
    return name.strip(), number


#: Scenario channel -> (YAML unit, MapperConfig field of its limit, that field's unit, what).
CLIP_CHANNELS = {
    'roll_deg': ('deg', 'roll_gain', 'rad', 'full stick'),
    'pitch_deg': ('deg', 'pitch_gain', 'rad', 'full stick'),
    'yaw_rate_dps': ('deg/s', 'yaw_gain', 'rad/s', 'full stick'),
    'forward_deg': ('deg', 'forward_gain', 'rad', 'full deflection'),
    'sideways_deg': ('deg', 'sideways_gain', 'rad', 'full deflection'),
    'thrust_scale': ('-', 'thrust_gain', '-', 'full throttle'),
    'altitude_m': ('m', 'altitude_range', 'm', "the altitude knob's full scale"),
}
#: Receiver parameter names in controller.yaml, for the messages.
_RECEIVER_KEY = {'altitude_range': 'altitude_range_m'}


def channel_range(scenario: Scenario, channel: str, rate_hz: float = 50.0,
                  block: int = 1_000_000) -> tuple:
    """``(min, max, t_min, t_max)`` of a channel's setpoint [YAML unit] at the pilot's ticks.

    The ticks are ``k / rate_hz`` over the scenario (the pilot's RC frames). The value is the
    channel's sum of segments plus its base (1 for ``thrust_scale``, the initial height for
    ``altitude_m``). Evaluated in blocks of ``block`` ticks, each segment only where it acts
    (a step's or ramp's constant tail as a running sum), so the cost is that of flying it.
    """
    segments = [s for s in scenario.segments if s.channel == channel]
    base = {'thrust_scale': 1.0, 'altitude_m': scenario.base_altitude_m}.get(channel, 0.0)
    n = int(math.floor(scenario.duration_s * rate_hz + 1e-9)) + 1
    lo = hi = None
    for k0 in range(0, n, block):
        t = np.arange(k0, min(n, k0 + block)) / rate_hz
        v = np.full(len(t), base)
        tail = np.zeros(len(t) + 1)
        for s in segments:
            i0 = int(np.searchsorted(t, s.t0, side='left'))
            i1 = int(np.searchsorted(t, s.t1, side='left'))
            a = s.amplitude
            if s.shape == 'step':
                tail[i0] += a
            elif s.shape == 'pulse':
                v[i0:i1] += a
            elif s.shape == 'sine':
                v[i0:i1] += a * np.sin(2.0 * np.pi * (t[i0:i1] - s.t0) / (s.t1 - s.t0))
            else:                                   # ramp
                v[i0:i1] += a * (t[i0:i1] - s.t0) / (s.t1 - s.t0)
                tail[i1] += a                       # (before this block: index 0)
        v += np.cumsum(tail[:-1])
        i, j = int(np.argmin(v)), int(np.argmax(v))
        if lo is None or v[i] < lo[0]:
            lo = (float(v[i]), float(t[i]))
        if hi is None or v[j] > hi[0]:
            hi = (float(v[j]), float(t[j]))
    return lo[0], hi[0], lo[1], hi[1]


def setpoint_clips(scenario: Scenario, mapper_config: MapperConfig, rate_hz: float = 50.0) -> list:
    """The scenario's setpoints the RC link clips: a list of records, one per channel.

    ``mapper_config``: the :class:`trt_control.setpoint.MapperConfig` the pilot and the mapper
    use. Each record: ``channel``, ``asked`` (the value beyond the limit, YAML unit), ``t_s``
    (when), ``limit`` (the value flown instead, YAML unit), ``unit``, ``message``. Altitude
    only counts while altitude hold is on (the knob is ignored otherwise).
    """
    out = []
    for channel, (unit, key, key_unit, what) in CLIP_CHANNELS.items():
        if channel == 'altitude_m' and not scenario.altitude_hold:
            continue
        if channel not in ('thrust_scale', 'altitude_m') and not any(
                s.channel == channel for s in scenario.segments):
            continue
        gain = float(getattr(mapper_config, key))
        factor = 180.0 / math.pi if unit.startswith('deg') else 1.0
        if channel in ('thrust_scale', 'altitude_m'):
            limits = (0.0, gain)
        else:
            limits = (-gain * factor, gain * factor)
        lo, hi, t_lo, t_hi = channel_range(scenario, channel, rate_hz)
        tol = 1e-9 * max(1.0, abs(limits[1]))
        for asked, t, limit, beyond in ((hi, t_hi, limits[1], hi > limits[1] + tol),
                                        (lo, t_lo, limits[0], lo < limits[0] - tol)):
            if not beyond:
                continue
            param = f'receiver.{_RECEIVER_KEY.get(key, key)} {gain:g} {key_unit}'
            out.append({
                'channel': channel, 'asked': asked, 't_s': t, 'limit': limit, 'unit': unit,
                'message': (f'{channel}: the scenario asks for {asked:.6g} {unit} at '
                            f't = {t:g} s, beyond {what} ({param} in controller.yaml): '
                            f'flown as {limit:.4g} {unit}')})
    return out


def flight_warnings(metrics: dict, scenario: Scenario, limits: dict[str, float]) -> list:
    """The failed checks of a flight, one sentence each (empty: it did what was asked).

    ``metrics``: the summary's metrics (:class:`trt_bringup.metrics.FlightMetrics`);
    ``scenario``: the flown :class:`~trt_bringup.scenario.Scenario`; ``limits``:
    :func:`thresholds`.
    """
    out = []
    src = 'truth' if metrics.get('source') == 'ground_truth' else 'estimate'
    for axis in ('roll', 'pitch'):
        p = metrics.get(f'peak_{axis}_deg')
        if p and p['abs'] > limits['max_attitude_deg']:
            out.append(f"{axis} reached {p['signed']:.1f} deg ({src}), beyond "
                       f"{limits['max_attitude_deg']:g} deg (max_attitude_deg)")
    sat = metrics.get('saturation_time_s')
    if sat is not None and sat > limits['max_saturation_s']:
        thrust = metrics.get('thrust_saturation_time_s', 0.0)
        tilt = metrics.get('tilt_saturation_time_s', 0.0)
        out.append(f'actuators at a limit for {sat:.2f} s (thrust {thrust:.2f} s, tilt '
                   f"{tilt:.2f} s), over {limits['max_saturation_s']:g} s (max_saturation_s)")
    climb = metrics.get('max_altitude_change_m')
    if climb is not None and not scenario.segments and \
            climb > limits['max_hover_altitude_change_m']:
        dz = (metrics.get('displacement_m') or {}).get('z', 0.0)
        out.append(f'the hover changed altitude by up to {climb:.2f} m ({dz:+.2f} m at the '
                   f"end), over {limits['max_hover_altitude_change_m']:g} m "
                   '(max_hover_altitude_change_m)')
    hold = metrics.get('altitude_hold')
    if hold and hold['max_abs_error_m'] > limits['max_altitude_error_m']:
        out.append(f"altitude hold was off its setpoint by up to {hold['max_abs_error_m']:.2f} m,"
                   f" over {limits['max_altitude_error_m']:g} m (max_altitude_error_m)")
    out += _controller_warnings(metrics.get('controller'), limits)
    rc = metrics.get('rc')
    if rc and not rc['found']:
        out.append('no valid RC frame in the whole run: the setpoint mapper flew its RC-loss '
                   'action throughout')
    elif rc and rc['in_flight_s'] > limits['max_rc_lost_s']:
        starts = rc['episode_starts_t_s']
        out.append(f"RC lost in flight for {rc['in_flight_s']:.2f} s ({rc['episodes']} "
                   f"episode{'s' if rc['episodes'] != 1 else ''}, from t = "
                   f"{', '.join(f'{t:.3f}' for t in starts[:5])} s): the setpoint mapper flew "
                   f"its RC-loss action, over {limits['max_rc_lost_s']:g} s (max_rc_lost_s)")
    return out


def _controller_warnings(c: dict[str, Any], limits: dict[str, float]) -> list:
    if not c:
        return []
    out = []
    startup = c.get('startup') or {}
    if startup and not startup.get('ended'):
        out.append(f"the controller never became active ({', '.join(startup.get('modes', []))}"
                   f" for the whole run, {startup['duration_s']:.2f} s)")
    elif startup and startup['duration_s'] > limits['max_startup_s']:
        out.append(f"the start-up phase ({', '.join(startup['modes'])} before the first "
                   f"attitude) took {startup['duration_s']:.2f} s, over "
                   f"{limits['max_startup_s']:g} s (max_startup_s)")
    flight = c.get('in_flight') or {}
    fs = flight.get('failsafe_s', 0.0)
    if startup.get('ended') and fs > limits['max_in_flight_failsafe_s']:
        entries = c.get('failsafe_entries_t_s') or []
        reasons = flight.get('failsafe_reasons_s') or {}
        why = (' (' + ', '.join(f'{r} {s:.2f} s' for r, s in reasons.items()) + ')'
               if reasons else '')
        when = (f"; entered at t = {', '.join(f'{t:.3f}' for t in entries[:5])} s"
                + (f' and {len(entries) - 5} more times' if len(entries) > 5 else '')
                if entries else '')
        stale = flight.get('stale_periods')
        periods = f', {stale} control periods' if stale is not None else ''
        out.append(f'failsafe in flight for {fs:.2f} s{why}{periods}{when}, over '
                   f"{limits['max_in_flight_failsafe_s']:g} s (max_in_flight_failsafe_s)")
    alt_s = flight.get('altitude_stale_s', 0.0)
    if alt_s > limits['max_altitude_stale_s']:
        n = flight.get('altitude_stale_episodes', 0)
        starts = flight.get('altitude_stale_starts_t_s') or []
        out.append(f"altitude hold without an altitude for {alt_s:.2f} s ({n} "
                   f"episode{'s' if n != 1 else ''}, from t = "
                   f"{', '.join(f'{t:.3f}' for t in starts[:5])} s): it flew the stick's "
                   f"thrust, over {limits['max_altitude_stale_s']:g} s (max_altitude_stale_s)")
    return out
