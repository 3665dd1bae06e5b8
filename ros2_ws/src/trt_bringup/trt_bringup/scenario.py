"""Scripted flight scenarios: load, validate and evaluate setpoint time profiles (no rclpy).

A scenario is a YAML mapping (documented in the README)::

    duration_s: 40
    initial: {position_m: [0, 0, 1], attitude_deg: [0, 0, 0]}
    altitude_hold: false        # true: the altitude controller holds altitude_m
    velocity_hold: false        # true: the velocity hold with the sticks centred (optional)
    segments:                   # each adds to one setpoint channel over [t0, t1)
      - {channel: roll_deg,     shape: sine,  t0: 5,  t1: 15, amplitude: -0.8}

Channels map onto ``trt_msgs/Setpoint`` (thesis sec. 5.6): ``roll_deg``, ``pitch_deg`` [deg]
and ``yaw_rate_dps`` [deg/s] are SP_x; ``thrust_scale`` [-] (added to the base 1.0 = hover),
``forward_deg`` and ``sideways_deg`` [deg] are SP_u; ``altitude_m`` [m] is added to the base
altitude (the initial height) used while ``altitude_hold`` is true. Segments on the same channel
add. Shapes over ``[t0, t1)`` with amplitude A:

- ``sine``: one full period, ``A sin(2 pi (t - t0) / (t1 - t0))``, 0 outside;
- ``pulse``: ``A`` on ``[t0, t1)``, 0 outside;
- ``step``: ``A`` from ``t0`` on (``t1`` must still be given and be > ``t0``; it is not used);
- ``ramp``: 0 at ``t0`` rising linearly to ``A`` at ``t1``, then held at ``A``.

Besides the keys above, an optional ``description`` string is allowed at the top level;
``velocity_hold`` (default false) turns on the controller's velocity hold
(``trt_control.velocity_hold``).
Every error is a one-line ``ValueError`` raised at load time, naming the segment (index and
channel) or the field: an unknown key, channel or shape, ``t1 <= t0``, a value that is not a
finite number (``5e-1`` is one, as in YAML 1.2; an integer literal beyond the float range is
not), a segment that starts at or after ``duration_s``, an ``altitude_m`` segment without
``altitude_hold: true``, a ``duration_s`` over :data:`MAX_DURATION_S` or more than
:data:`MAX_SEGMENTS` segments. The file is read within the limits of
:mod:`trt_common.safe_yaml` (size, aliases, expanded size; a syntax error names the line), and
values quoted in messages are cut short.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import re
from typing import Any

from trt_common.safe_yaml import LimitedLoader, load_file, short

#: Longest scenario [s of sim time] (one day; a run's bag takes about 0.4 MB per second).
MAX_DURATION_S = 86400.0
#: Most segments in a scenario (the pilot sums them all at every RC frame).
MAX_SEGMENTS = 1000
#: Built-in scenarios shipped as package data (``config/scenarios/<name>.yaml``).
SCENARIO_DIR = pathlib.Path(__file__).resolve().parent / 'config' / 'scenarios'

#: Channel name -> (Setpoint field, factor from the YAML unit to SI).
CHANNELS = {
    'roll_deg': ('roll', math.pi / 180.0),
    'pitch_deg': ('pitch', math.pi / 180.0),
    'yaw_rate_dps': ('yaw_rate', math.pi / 180.0),
    'thrust_scale': ('thrust_scale', 1.0),
    'forward_deg': ('forward', math.pi / 180.0),
    'sideways_deg': ('sideways', math.pi / 180.0),
    'altitude_m': ('altitude', 1.0),
}
SHAPES = ('sine', 'pulse', 'step', 'ramp')
TOP_KEYS = {'duration_s', 'initial', 'altitude_hold', 'velocity_hold', 'segments',
            'description'}
REQUIRED_TOP_KEYS = {'duration_s', 'segments'}
SEGMENT_KEYS = {'channel', 'shape', 't0', 't1', 'amplitude'}
INITIAL_KEYS = {'position_m', 'attitude_deg'}
DEFAULT_POSITION_M = (0.0, 0.0, 1.0)


def _number(value: float, what: str) -> float:
    """Return ``value`` as a finite float, or raise ``ValueError`` naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'{what} must be a number, got {short(value)}')
    try:
        value = float(value)
    except OverflowError:
        raise ValueError(f'{what} must be finite, got {short(value)} (beyond the float '
                         'range)') from None
    if not math.isfinite(value):
        raise ValueError(f'{what} must be finite, got {value!r}')
    return value


def _vector3(value: list[int], what: str) -> tuple:
    """Return ``value`` as a tuple of three finite floats."""
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f'{what} must be a list of 3 numbers, got {short(value)}')
    return tuple(_number(v, f'{what}[{i}]') for i, v in enumerate(value))


@dataclasses.dataclass(frozen=True)
class Segment:
    """One setpoint segment: ``amplitude`` (YAML unit of ``channel``) of ``shape`` over [t0, t1).

    Times in seconds of sim time from the start of the run.
    """

    channel: str
    shape: str
    t0: float
    t1: float
    amplitude: float

    def value(self, t: float) -> float:
        """Segment contribution at time ``t`` [s], in the channel's YAML unit (deg, m or -)."""
        if t < self.t0:
            return 0.0
        if self.shape == 'step':
            return self.amplitude
        if self.shape == 'ramp':
            return self.amplitude * min(1.0, (t - self.t0) / (self.t1 - self.t0))
        if t >= self.t1:
            return 0.0
        if self.shape == 'pulse':
            return self.amplitude
        return self.amplitude * math.sin(2.0 * math.pi * (t - self.t0) / (self.t1 - self.t0))

    @classmethod
    def parse(cls, index: int, raw: dict) -> Segment:
        """Validate one YAML segment (``index`` counts from 0) and build it."""
        if not isinstance(raw, dict):
            raise ValueError(f'segment {index}: must be a mapping, got {short(raw)}')
        channel = raw.get('channel')
        label = channel[:30] if isinstance(channel, str) else short(channel, 30)
        name = f'segment {index} ({label})' if channel is not None else f'segment {index}'
        missing = sorted(SEGMENT_KEYS - set(raw))
        if missing:
            raise ValueError(f'{name}: missing key(s) {", ".join(missing)}')
        unknown = _keys(set(raw) - SEGMENT_KEYS)
        if unknown:
            raise ValueError(f'{name}: unknown key(s) {unknown}; '
                             f'allowed: {", ".join(sorted(SEGMENT_KEYS))}')
        if not isinstance(channel, str) or channel not in CHANNELS:
            raise ValueError(f'{name}: unknown channel {short(channel, 30)}; '
                             f'allowed: {", ".join(CHANNELS)}')
        if not isinstance(raw['shape'], str) or raw['shape'] not in SHAPES:
            raise ValueError(f'{name}: unknown shape {short(raw["shape"], 30)}; '
                             f'allowed: {", ".join(SHAPES)}')
        t0 = _number(raw['t0'], f'{name}: t0')
        t1 = _number(raw['t1'], f'{name}: t1')
        amplitude = _number(raw['amplitude'], f'{name}: amplitude')
        if t0 < 0.0:
            raise ValueError(f'{name}: t0 must be >= 0, got {t0}')
        if t1 <= t0:
            raise ValueError(f'{name}: t1 ({t1}) must be greater than t0 ({t0})')
        return cls(channel, raw['shape'], t0, t1, amplitude)


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A validated scenario: duration [s], initial state, altitude-hold flag and segments."""

    name: str
    duration_s: float
    initial_position_m: tuple
    initial_attitude_deg: tuple
    altitude_hold: bool
    segments: tuple
    description: str = ''
    velocity_hold: bool = False

    @property
    def initial_attitude_rad(self) -> tuple[float, float, float]:
        """Initial roll, pitch, yaw [rad] (thesis convention, eq. 3.2)."""
        return tuple(math.radians(a) for a in self.initial_attitude_deg)

    @property
    def base_altitude_m(self) -> float:
        """Altitude setpoint [m, world z up] before ``altitude_m`` segments: the initial height."""
        return self.initial_position_m[2]

    def channel(self, name: str, t: float) -> float:
        """Sum of all segments of channel ``name`` at time ``t`` [s], in the YAML unit."""
        return sum(s.value(t) for s in self.segments if s.channel == name)

    def setpoint(self, t: float) -> dict[str, float]:
        """Setpoint at sim time ``t`` [s] as a dict of ``trt_msgs/Setpoint`` fields in SI.

        Keys: roll, pitch [rad], yaw_rate [rad/s], thrust_scale [-] (1 = hover), forward,
        sideways [rad], altitude_hold [bool], altitude [m, world z up].
        """
        out = {'roll': 0.0, 'pitch': 0.0, 'yaw_rate': 0.0, 'thrust_scale': 1.0,
               'forward': 0.0, 'sideways': 0.0, 'altitude': self.base_altitude_m}
        for seg in self.segments:
            field, factor = CHANNELS[seg.channel]
            out[field] += seg.value(t) * factor
        out['altitude_hold'] = bool(self.altitude_hold)
        return out

    def windows(self) -> list:
        """Named time windows [s] of the segments, for per-segment metrics.

        Returns a list of ``{'name', 'channel', 'shape', 'amplitude', 't0', 't1'}``; a step's
        window runs to the end.
        """
        out = []
        for i, s in enumerate(self.segments):
            t1 = self.duration_s if s.shape == 'step' else s.t1
            out.append({'name': f'{i}:{s.channel}', 'channel': s.channel, 'shape': s.shape,
                        'amplitude': s.amplitude, 't0': s.t0, 't1': t1})
        return out

    def to_dict(self) -> dict:
        """The scenario as the YAML mapping it was loaded from (JSON-able)."""
        return {
            'duration_s': self.duration_s,
            'initial': {'position_m': list(self.initial_position_m),
                        'attitude_deg': list(self.initial_attitude_deg)},
            'altitude_hold': self.altitude_hold,
            'velocity_hold': self.velocity_hold,
            'segments': [dataclasses.asdict(s) for s in self.segments],
        }


def from_dict(data: dict[str, Any], name: str = 'scenario') -> Scenario:
    """Validate a scenario mapping (as parsed from YAML) and return a :class:`Scenario`."""
    if not isinstance(data, dict):
        raise ValueError(f'scenario {name}: top level must be a mapping, '
                         f'got {type(data).__name__}')
    unknown = _keys(set(data) - TOP_KEYS)
    if unknown:
        raise ValueError(f'scenario {name}: unknown top-level key(s) {unknown}; '
                         f'allowed: {", ".join(sorted(TOP_KEYS))}')
    missing = sorted(REQUIRED_TOP_KEYS - set(data))
    if missing:
        raise ValueError(f'scenario {name}: missing key(s) {", ".join(missing)}')
    duration = _number(data['duration_s'], f'scenario {name}: duration_s')
    if duration <= 0.0:
        raise ValueError(f'scenario {name}: duration_s must be positive, got {duration}')
    if duration > MAX_DURATION_S:
        raise ValueError(f'scenario {name}: duration_s must be at most {MAX_DURATION_S:g} s '
                         f'(one day of sim time), got {duration:g}')
    initial = data.get('initial')
    initial = {} if initial is None else initial          # (``initial:`` left empty)
    if not isinstance(initial, dict):
        raise ValueError(f'scenario {name}: initial must be a mapping, got {short(initial)}')
    unknown = _keys(set(initial) - INITIAL_KEYS)
    if unknown:
        raise ValueError(f'scenario {name}: unknown key(s) in initial: {unknown}')
    position = _vector3(initial.get('position_m', DEFAULT_POSITION_M),
                        f'scenario {name}: initial.position_m')
    attitude = _vector3(initial.get('attitude_deg', (0.0, 0.0, 0.0)),
                        f'scenario {name}: initial.attitude_deg')
    hold = data.get('altitude_hold', False)
    if not isinstance(hold, bool):
        raise ValueError(f'scenario {name}: altitude_hold must be true or false, got '
                         f'{short(hold)}')
    velocity_hold = data.get('velocity_hold', False)
    if not isinstance(velocity_hold, bool):
        raise ValueError(f'scenario {name}: velocity_hold must be true or false, got '
                         f'{short(velocity_hold)}')
    raw_segments = data['segments'] if data['segments'] is not None else []
    if not isinstance(raw_segments, list):
        raise ValueError(f'scenario {name}: segments must be a list, got {short(raw_segments)}')
    if len(raw_segments) > MAX_SEGMENTS:
        raise ValueError(f'scenario {name}: {len(raw_segments):,} segments, at most '
                         f'{MAX_SEGMENTS} allowed')
    segments = tuple(Segment.parse(i, s) for i, s in enumerate(raw_segments))
    for i, seg in enumerate(segments):
        if seg.t0 >= duration:
            raise ValueError(f'segment {i} ({seg.channel}): starts at t0 = {seg.t0:g} s, not '
                             f'before the end of the scenario (duration_s {duration:g} s)')
        if seg.channel == 'altitude_m' and not hold:
            raise ValueError(f'segment {i} ({seg.channel}): altitude_m acts only with '
                             'altitude_hold: true')
    description = data.get('description', '')
    if not isinstance(description, str):
        raise ValueError(f'scenario {name}: description must be a string')
    return Scenario(name, duration, position, attitude, hold, segments, description.strip(),
                    velocity_hold)


def _keys(keys: set) -> str:
    """Unknown keys for a message: a few, each cut short, and how many in all."""
    names = sorted(k[:30] if isinstance(k, str) else short(k, 30) for k in list(keys)[:1000])
    text = ', '.join(names[:5])
    return text + (f' (and {len(keys) - 5} more)' if len(keys) > 5 else '')


class _Loader(LimitedLoader):
    """The limited safe loader; ``5e-1`` and ``1e3`` are numbers (YAML 1.2; 1.1 needs a dot)."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$'),
    list('-+0123456789'))


def builtin_names() -> list[str]:
    """Names of the built-in scenarios (sorted)."""
    return sorted(p.stem for p in SCENARIO_DIR.glob('*.yaml'))


def _is_file(path: pathlib.Path) -> bool:
    """``path.is_file()``, False for a name the system refuses (too long, say)."""
    try:
        return path.is_file()
    except (OSError, ValueError):          # (ValueError: a NUL in the name)
        return False


def load(spec: str) -> Scenario:
    """Load a scenario from a built-in name (``attitude``, ``tilt``, ...) or a YAML file path.

    Raises ``ValueError`` (one line) if ``spec`` is neither, or the content is invalid.
    """
    spec = str(spec)
    builtin = SCENARIO_DIR / f'{spec}.yaml'
    path = pathlib.Path(spec)
    if _is_file(builtin) and not _is_file(path):
        path, name = builtin, spec
    elif _is_file(path):
        name = path.stem
    else:
        raise ValueError(f'no scenario {short(spec)}: not a file and not a built-in '
                         f'({", ".join(builtin_names())})')
    data = load_file(path, 'scenario', loader=_Loader)
    return from_dict(data, name)
