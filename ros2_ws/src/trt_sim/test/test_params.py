"""Parameter loading and validation (params.py, config/vehicle.yaml)."""
import dataclasses
import math

import numpy as np
import pytest
import yaml

from trt_sim.params import DEFAULT_PATH, load_params


def test_defaults_are_the_thesis(params):
    assert params.mass == 1.22
    assert np.allclose(np.diag(params.inertia), [0.0310, 0.0325, 0.0626])
    assert np.allclose(params.arms[2], [-0.4342, 0.0, -0.0070])
    assert math.isclose(params.actuators.tilt_limit, math.radians(50))
    assert math.isclose(params.actuators.servo_rate, math.radians(60) / 0.07)
    # eq. 2.3 scale with the servo range equals the firmware's counts/rad (Appendix C)
    a = params.actuators
    assert math.isclose(16000 / (a.servo_range_deg * math.pi / 180), a.servo_counts_per_rad,
                        rel_tol=1e-9)
    assert not any(vars(params.effects).values()), 'all effects must be off by default'


def _raw():
    with open(DEFAULT_PATH, encoding='utf-8') as fh:
        return yaml.safe_load(fh)


def _write(tmp_path, raw):
    path = tmp_path / 'v.yaml'
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.mark.parametrize('key', ['mass', 'k_t', 'inertia'])
def test_missing_key_named(tmp_path, key):
    raw = _raw()
    del raw[key]
    with pytest.raises(ValueError, match=key):
        load_params(_write(tmp_path, raw))


def test_missing_nested_key_named(tmp_path):
    raw = _raw()
    del raw['actuators']['thrust_max']
    with pytest.raises(ValueError, match=r'actuators\.thrust_max'):
        load_params(_write(tmp_path, raw))


def test_unknown_key_named(tmp_path):
    raw = _raw()
    raw['effects']['antigravity'] = True
    with pytest.raises(ValueError, match=r'effects\.antigravity'):
        load_params(_write(tmp_path, raw))


@pytest.mark.parametrize('override, field', [
    ({'mass': -1.0}, 'mass'),
    ({'mass': 0.0}, 'mass'),
    ({'inertia': [[0.03, 0, 0], [0, -0.01, 0], [0, 0, 0.06]]}, 'inertia'),
    ({'inertia': [[0.03, 0.05, 0], [0.05, 0.03, 0], [0, 0, 0.06]]}, 'inertia'),
    ({'inertia': [[0.03, 0.01, 0], [0, 0.03, 0], [0, 0, 0.06]]}, 'inertia'),
    ({'actuators.tilt_limit_deg': 0.0}, 'tilt_limit'),
    ({'actuators.tilt_limit_deg': 90.0}, 'tilt_limit'),
    ({'actuators.tilt_limit_deg': -10.0}, 'tilt_limit'),
    ({'arms': [[0, 0, 0]]}, 'arms'),
    ({'effects.drag': 'yes'}, 'effects.drag'),
    ({'mass': 'heavy'}, 'mass'),
    ({'actuators.motor_time_constant': 0.0}, 'motor_time_constant'),
    ({'aero.rotor_drag_coeff': -0.01}, 'rotor_drag_coeff'),
    ({'effects.rotor_drag': 1}, 'effects.rotor_drag'),
])
def test_bad_values_name_the_field(override, field):
    with pytest.raises(ValueError, match=field):
        load_params(overrides=override)


def test_unknown_override_named():
    with pytest.raises(ValueError, match='nonsense'):
        load_params(overrides={'effects.nonsense': True})


def test_overrides_nested_and_dotted():
    p = load_params(overrides={'effects': {'drag': True}, 'mass': 1.3})
    assert p.effects.drag and p.mass == 1.3
    assert not p.effects.wind


def test_frozen(params):
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.mass = 2.0
    with pytest.raises(ValueError):
        params.inertia[0, 0] = 1.0


@pytest.mark.parametrize('text, message', [
    ('mass: 1.2\ninertia: [[1, 0],\n  x: : 3\n', ':3:6: not valid YAML: expected the node'),
    ('mass: 1' + '0' * 400 + '\n', None),
])
def test_a_broken_vehicle_file_is_one_line_naming_file_and_line(tmp_path, text, message):
    path = tmp_path / 'v.yaml'
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        load_params(path)
    if message is not None:
        assert str(info.value).startswith(f'vehicle file {path}{message}')
    assert '\n' not in str(info.value)


def test_a_number_beyond_the_float_range_names_the_field(tmp_path):
    raw = _raw()
    raw['mass'] = 10**400
    with pytest.raises(ValueError, match=r'^mass: must be finite, got <an integer of about 401 '
                                         r'digits> \(beyond the float range\)$'):
        load_params(_write(tmp_path, raw))
    raw = _raw()
    raw['aero']['wind_velocity'] = [0, 10**400, 0]
    with pytest.raises(ValueError, match=r'^aero\.wind_velocity: not an array of finite'):
        load_params(_write(tmp_path, raw))
    raw = _raw()
    raw['aero']['gust_seed'] = -1
    with pytest.raises(ValueError, match=r'^aero\.gust_seed: expected an integer in \[0, 2\^63\)'):
        load_params(_write(tmp_path, raw))


def test_a_missing_vehicle_file_is_a_value_error(tmp_path):
    with pytest.raises(ValueError, match='cannot read it: No such file'):
        load_params(tmp_path / 'none.yaml')
