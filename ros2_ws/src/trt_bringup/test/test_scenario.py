"""Scenario loading: validation errors name the segment, shapes are analytic, units convert."""
import math

import pytest
import yaml

from trt_bringup import scenario as sc


def _doc(*segments, **top):
    data = {'duration_s': 10, 'segments': list(segments)}
    data.update(top)
    return data


def seg(**kw):
    base = {'channel': 'roll_deg', 'shape': 'sine', 't0': 1, 't1': 3, 'amplitude': 2.0}
    base.update(kw)
    return base


@pytest.mark.parametrize('bad, words', [
    (seg(channel='yaw_deg'), ['segment 1', 'yaw_deg', 'unknown channel']),
    (seg(shape='square'), ['segment 1', 'roll_deg', 'unknown shape']),
    (seg(t0=3, t1=3), ['segment 1', 'roll_deg', 't1']),
    (seg(t0=4, t1=3), ['segment 1', 'roll_deg', 't1']),
    (seg(amplitude='big'), ['segment 1', 'roll_deg', 'amplitude']),
    (seg(amplitude=float('nan')), ['segment 1', 'roll_deg', 'amplitude']),
    (seg(amplitude=True), ['segment 1', 'roll_deg', 'amplitude']),
    ({'channel': 'pitch_deg', 'shape': 'sine', 't0': 1, 'amplitude': 1}, ['segment 1',
                                                                          'pitch_deg', 't1']),
    (seg(extra=1), ['segment 1', 'extra']),
    (seg(t0=-1), ['segment 1', 't0']),
    (seg(channel=['roll_deg']), ['segment 1', 'unknown channel']),
    (seg(channel={'a': 1}), ['segment 1', 'unknown channel']),
    (seg(shape=['sine']), ['segment 1', 'roll_deg', 'unknown shape']),
    (seg(t0=10, t1=12), ['segment 1', 'roll_deg', 'duration_s']),
    (seg(channel='altitude_m'), ['segment 1', 'altitude_m', 'altitude_hold']),
])
def test_bad_segment_names_index_and_channel(bad, words):
    good = seg(channel='pitch_deg')
    with pytest.raises(ValueError) as info:
        sc.from_dict(_doc(good, bad))
    for w in words:
        assert w in str(info.value)


@pytest.mark.parametrize('data, word', [
    ({'duration_s': 10, 'segments': [], 'speed': 3}, 'speed'),
    ({'segments': []}, 'duration_s'),
    ({'duration_s': 10}, 'segments'),
    ({'duration_s': -1, 'segments': []}, 'duration_s'),
    ({'duration_s': 'x', 'segments': []}, 'duration_s'),
    ({'duration_s': 5, 'segments': [], 'initial': {'position_m': [0, 0]}}, 'position_m'),
    ({'duration_s': 5, 'segments': [], 'initial': {'velocity': [0, 0, 0]}}, 'velocity'),
    ({'duration_s': 5, 'segments': [], 'altitude_hold': 'yes'}, 'altitude_hold'),
    ([1, 2], 'mapping'),
])
def test_bad_top_level(data, word):
    with pytest.raises(ValueError, match=word):
        sc.from_dict(data)


def test_shapes_analytic():
    A = 2.0
    sine = sc.Segment('roll_deg', 'sine', 1.0, 5.0, A)
    assert sine.value(0.999) == 0.0
    assert sine.value(1.0) == pytest.approx(0.0)
    assert sine.value(2.0) == pytest.approx(A)             # quarter period
    assert sine.value(3.0) == pytest.approx(0.0, abs=1e-12)
    assert sine.value(4.0) == pytest.approx(-A)
    assert sine.value(1.5) == pytest.approx(A * math.sin(2 * math.pi * 0.5 / 4))
    assert sine.value(5.0) == 0.0                           # [t0, t1): t1 excluded
    pulse = sc.Segment('roll_deg', 'pulse', 1.0, 2.0, A)
    assert [pulse.value(t) for t in (0.9, 1.0, 1.99, 2.0)] == [0.0, A, A, 0.0]
    step = sc.Segment('roll_deg', 'step', 1.0, 2.0, A)
    assert [step.value(t) for t in (0.9, 1.0, 2.0, 100.0)] == [0.0, A, A, A]
    ramp = sc.Segment('roll_deg', 'ramp', 1.0, 3.0, A)
    assert [ramp.value(t) for t in (0.0, 1.0, 2.0, 3.0, 9.0)] == pytest.approx(
        [0.0, 0.0, A / 2, A, A])


def test_units_and_sums():
    s = sc.from_dict(_doc(
        seg(channel='roll_deg', shape='pulse', amplitude=90),
        seg(channel='pitch_deg', shape='pulse', amplitude=-45),
        seg(channel='yaw_rate_dps', shape='pulse', amplitude=180),
        seg(channel='thrust_scale', shape='pulse', amplitude=-0.25),
        seg(channel='forward_deg', shape='pulse', amplitude=10),
        seg(channel='sideways_deg', shape='pulse', amplitude=-10),
        seg(channel='altitude_m', shape='pulse', amplitude=0.5),
        seg(channel='roll_deg', shape='step', t0=2, amplitude=90),
        initial={'position_m': [1, 2, 3]}, altitude_hold=True))
    before = s.setpoint(0.5)
    assert before == {'roll': 0.0, 'pitch': 0.0, 'yaw_rate': 0.0, 'thrust_scale': 1.0,
                      'forward': 0.0, 'sideways': 0.0, 'altitude': 3.0, 'altitude_hold': True}
    sp = s.setpoint(1.5)
    assert sp['roll'] == pytest.approx(math.pi / 2)
    assert sp['pitch'] == pytest.approx(-math.pi / 4)
    assert sp['yaw_rate'] == pytest.approx(math.pi)
    assert sp['thrust_scale'] == pytest.approx(0.75)       # adds to the base 1.0
    assert sp['forward'] == pytest.approx(math.radians(10))
    assert sp['sideways'] == pytest.approx(math.radians(-10))
    assert sp['altitude'] == pytest.approx(3.5)
    assert s.setpoint(2.5)['roll'] == pytest.approx(math.pi)   # segments on a channel add
    assert s.setpoint(5.0)['roll'] == pytest.approx(math.pi / 2)


@pytest.mark.parametrize('name', ['attitude', 'tilt', 'altitude', 'pitch-tracking', 'hover'])
def test_builtins_load(name):
    s = sc.load(name)
    assert s.name == name and s.duration_s > 0
    for seg_ in s.segments:
        assert seg_.t1 <= s.duration_s
    assert name in sc.builtin_names()


def test_builtin_contents():
    att = sc.load('attitude')
    assert att.duration_s == 40
    assert att.setpoint(7.5)['roll'] == pytest.approx(math.radians(-0.8))
    assert att.setpoint(22.5)['pitch'] == pytest.approx(math.radians(1.4))
    assert att.setpoint(33)['yaw_rate'] == pytest.approx(math.radians(2.3))
    alt = sc.load('altitude')
    assert alt.altitude_hold and alt.setpoint(10)['altitude'] == 2.0
    pt = sc.load('pitch-tracking')
    assert pt.setpoint(3.0)['pitch'] == pytest.approx(0.1)
    assert pt.setpoint(7.0)['pitch'] == 0.0                # the 2 s pause
    assert pt.setpoint(9.0)['pitch'] == pytest.approx(0.1)
    assert sc.load('hover').segments == ()


def test_tilt_amplitudes_give_thesis_displacements():
    """Point mass: one-period sine of horizontal acceleration k*A gives k*A*T^2/(2 pi)."""
    tilt = sc.load('tilt')
    m, g_front, g_rear = 1.22, 4.805 * 2, 2.353
    side = next(s for s in tilt.segments if s.channel == 'sideways_deg')
    fwd = next(s for s in tilt.segments if s.channel == 'forward_deg')
    T = side.t1 - side.t0
    dy = g_rear / m * math.radians(side.amplitude) * T ** 2 / (2 * math.pi)
    dx = g_front / m * math.radians(fwd.amplitude) * (fwd.t1 - fwd.t0) ** 2 / (2 * math.pi)
    assert dy == pytest.approx(1.2, rel=0.15)
    assert dx == pytest.approx(3.0, rel=0.15)


def test_load_file_and_errors(tmp_path):
    f = tmp_path / 'mine.yaml'
    f.write_text(yaml.safe_dump(_doc(seg())))
    assert sc.load(str(f)).name == 'mine'
    with pytest.raises(ValueError, match='not a file and not a built-in'):
        sc.load('no-such-scenario')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('duration_s: [1,\n')
    with pytest.raises(ValueError, match='YAML'):
        sc.load(str(bad))
    bad.write_text(yaml.safe_dump(_doc(seg(), seg(shape='zigzag'))))
    with pytest.raises(ValueError, match=r'segment 1 \(roll_deg\)'):
        sc.load(str(bad))


def test_exponents_without_a_dot_are_numbers(tmp_path):
    """``5e-1`` and ``1e1`` are numbers (YAML 1.2); quoted they stay strings and are refused."""
    f = tmp_path / 'exp.yaml'
    f.write_text('duration_s: 1e1\nsegments:\n'
                 '  - {channel: roll_deg, shape: sine, t0: 1, t1: 2E+0, amplitude: 5e-1}\n')
    scn = sc.load(str(f))
    assert scn.duration_s == 10.0 and scn.segments[0].amplitude == 0.5
    assert scn.segments[0].t1 == 2.0
    f.write_text('duration_s: 10\nsegments:\n'
                 '  - {channel: roll_deg, shape: sine, t0: 1, t1: 2, amplitude: "5e-1"}\n')
    with pytest.raises(ValueError, match=r'segment 0 \(roll_deg\): amplitude must be a number'):
        sc.load(str(f))


def test_altitude_segments_with_hold_and_a_shortened_run_are_fine():
    scn = sc.from_dict(_doc(seg(channel='altitude_m', t0=9, t1=20), altitude_hold=True))
    assert scn.setpoint(9.5)['altitude'] > scn.base_altitude_m
    import dataclasses
    assert dataclasses.replace(sc.load('attitude'), duration_s=3.0).duration_s == 3.0


def test_initial_must_be_a_mapping_or_left_empty():
    assert sc.from_dict(_doc(initial=None)).initial_position_m == sc.DEFAULT_POSITION_M
    for bad in ([], 0, 'up'):
        with pytest.raises(ValueError, match='initial must be a mapping'):
            sc.from_dict(_doc(initial=bad))


def test_an_integer_beyond_the_float_range_names_the_field(tmp_path):
    f = tmp_path / 'big.yaml'
    f.write_text('duration_s: 10\nsegments:\n  - {channel: roll_deg, shape: step, t0: 1, '
                 't1: 2, amplitude: 1' + '0' * 400 + '}\n')
    with pytest.raises(ValueError) as info:
        sc.load(str(f))
    assert str(info.value) == ('segment 0 (roll_deg): amplitude must be finite, got <an '
                               'integer of about 401 digits> (beyond the float range)')


def test_limits_on_duration_and_segment_count():
    with pytest.raises(ValueError, match=r'duration_s must be at most 86400 s'):
        sc.from_dict(_doc(duration_s=1e300))
    assert sc.from_dict(_doc(duration_s=sc.MAX_DURATION_S)).duration_s == 86400.0
    many = [seg(t0=0.001 * i, t1=1.0) for i in range(sc.MAX_SEGMENTS + 1)]
    with pytest.raises(ValueError, match=r'1,001 segments, at most 1000 allowed'):
        sc.from_dict(_doc(*many))
    assert len(sc.from_dict(_doc(*many[:-1])).segments) == sc.MAX_SEGMENTS


def test_messages_quote_values_short(tmp_path):
    """A long or shared value in a message is cut: the error is one short line."""
    huge = 'x' * 100_000
    for data in (_doc(seg(channel=huge)), _doc(seg(), **{huge: 1}), _doc(seg(shape=[huge] * 50)),
                 _doc(seg(amplitude=[[huge] * 9] * 9)), _doc(initial={'position_m': huge})):
        with pytest.raises(ValueError) as info:
            sc.from_dict(data)
        assert len(str(info.value)) < 300 and '\n' not in str(info.value), str(info.value)[:300]
    keys = {f'k{i}': 1 for i in range(40)}
    with pytest.raises(ValueError, match=r'unknown top-level key\(s\) k0, k1, k10, k11, k12 '
                                         r'\(and 35 more\)'):
        sc.from_dict(_doc(**keys))


def test_a_scenario_alias_bomb_is_refused_quickly(tmp_path):
    """Under 563 bytes that expand to 10^9 strings: refused while parsing, in little memory."""
    import resource

    from trt_common.safe_yaml import MAX_NODES

    lines = ['duration_s: 10', 'description: an alias bomb', 'segments: []',
             'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, 9):
        p, c = chr(96 + i), chr(97 + i)
        lines.append(f'{c}: &{c} [' + ','.join([f'*{p}'] * 10) + ']')
    f = tmp_path / 'bomb.yaml'
    f.write_text('\n'.join(lines) + '\n')
    assert f.stat().st_size <= 563
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(ValueError, match=f'more than {MAX_NODES} nodes'):
        sc.load(str(f))
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 50_000   # [kB]


def test_velocity_hold_flag_reaches_the_controller_and_the_estimator_its_attitude():
    """``velocity_hold`` is off unless a scenario says true; anything else is refused."""
    from trt_bringup.fly import scenario_parameters

    base = {'duration_s': 5, 'segments': [],
            'initial': {'position_m': [0, 0, 1], 'attitude_deg': [1, -2, 30]}}
    off = sc.from_dict(base)
    assert not off.velocity_hold
    assert scenario_parameters(off)['controller'] == {'velocity_hold.enabled': False}
    on = sc.from_dict({**base, 'velocity_hold': True})
    params = scenario_parameters(on)
    assert params['controller'] == {'velocity_hold.enabled': True}
    assert params['estimator'] == {'ekf.initial_attitude_deg': [1.0, -2.0, 30.0]}
    assert on.to_dict()['velocity_hold'] is True
    with pytest.raises(ValueError, match='velocity_hold must be true or false'):
        sc.from_dict({**base, 'velocity_hold': 'yes'})
