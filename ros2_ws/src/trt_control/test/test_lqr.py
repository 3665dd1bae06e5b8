"""LQR design (thesis sec. 5.3 to 5.8): Appendix C gains, validation, Bryson, poles, margins."""
import math
import re
import shutil
import subprocess

import numpy as np
import pytest
import yaml

from trt_control import cli, lqr


@pytest.fixture(scope='module')
def model():
    return lqr.plant()


@pytest.fixture(scope='module')
def gains(model):
    return lqr.design_from_config(model=model)


def test_appendix_c_roll_pitch_entries_within_1_percent(gains):
    """The spec: the roll/pitch entries of the surviving thrust rows k1, k2, k3 to 1 %."""
    checked = 0
    for i, j, v in lqr.APPENDIX_C_GAINS:
        if i in (0, 1, 2) and j in lqr.ROLL_PITCH_COLUMNS:
            assert gains.K[i, j] == pytest.approx(v, rel=0.01), (i, j, gains.K[i, j], v)
            checked += 1
    assert checked == 12   # k1: 6, k2: 5 (q column lost), k3: 1


def test_sign_convention_u_equals_u0_minus_k_e(gains):
    """Positive roll error must reduce roll torque: F1 (right, y<0) up, F2 (left) down."""
    e = np.zeros(9)
    e[3] = 0.1
    du = -gains.K @ e
    assert du[0] > 0 and du[1] < 0


@pytest.mark.parametrize('integrate', [(0, 1, 2), (0, 1), ()])
def test_gains_are_python_controls_lqr_bit_for_bit(model, integrate):
    """``lqr_design`` solves the Riccati equation with the calls ``control.lqr`` makes.

    The configured weights and random ones: the same ``K`` and closed-loop poles, exactly.
    """
    import control

    A, B, _ = model
    rng = np.random.default_rng(len(integrate))
    n = 6 + len(integrate)
    cfg = lqr.design_from_config(model=model)
    weights = [(cfg.Q, cfg.R)] if len(integrate) == 3 else []
    for _ in range(3):
        M = rng.normal(size=(n, n))
        weights.append((M @ M.T + np.eye(n), np.diag(rng.uniform(0.5, 5.0, 6))))
    for Q, R in weights:
        g = lqr.lqr_design(A, B, Q, R, np.zeros(6), integrate=integrate)
        Aa, Ba = lqr.augment(A, B, g.integrate)
        K, _S, E = control.lqr(Aa, Ba, Q, R, method='scipy')   # (not Slycot, if installed)
        assert np.array_equal(g.K[:, lqr.design_columns(g.integrate)], K)
        assert np.array_equal(g.poles, np.sort_complex(E))


def test_yaml_q33_is_the_fit_optimum(model):
    A, B, u0 = model
    cfg = lqr.load_config()
    q = list(cfg['q_diag'])
    yaw = [(i, j, v) for i, j, v in lqr.APPENDIX_C_GAINS if j in lqr.YAW_COLUMNS]
    q_fit, rms = lqr.fit_q_entry(A, B, u0, q, cfg['r_diag'], 2, yaw)
    assert q[2] == pytest.approx(q_fit, rel=0.01)
    assert rms < 0.35


def test_closed_loop_stable_and_poles_consistent(model, gains):
    A, B, _ = model
    assert np.all(gains.poles.real < 0)
    np.testing.assert_allclose(np.sort_complex(lqr.closed_loop_poles(A, B, gains)),
                               gains.poles, rtol=1e-6, atol=1e-9)


def test_margins_positive_and_lqr_guarantee(model, gains):
    """Diagonal-R LQR: each input loop has PM >= 60 deg and no upward gain limit."""
    A, B, _ = model
    margins = lqr.loop_margins(A, B, gains)
    assert [m['input'] for m in margins] == list(lqr.INPUT_NAMES)
    for m in margins:
        assert m['phase_margin_deg'] >= 60.0 - 1e-6, m
        assert m['gain_margin'] > 1.0, m


def test_roll_pitch_only_design_has_zero_yaw_integral_column(model):
    A, B, u0 = model
    Q = np.diag([10, 10, 0.08, 0.08, 0.08, 0.02, 0.02, 0.02])
    R = np.diag([0.01] * 3 + [0.5] * 3)
    g = lqr.lqr_design(A, B, Q, R, u0, integrate=('phi', 'theta'))
    assert g.K.shape == (6, 9)
    assert np.all(g.K[:, 2] == 0)
    assert np.all(g.poles.real < 0)
    assert g.integrate == (0, 1)


@pytest.mark.parametrize('Q, R, msg', [
    (np.diag([1.0] * 8), np.eye(6), 'Q must be 9x9'),
    (np.eye(9), np.eye(5), 'R must be 6x6'),
    (np.eye(9) + np.triu(np.ones((9, 9)), 1), np.eye(6), 'Q is not symmetric'),
    (np.diag([1.0] * 8 + [-1.0]), np.eye(6), 'positive semi-definite'),
    (np.eye(9), np.diag([1.0] * 5 + [0.0]), 'positive definite'),
    (np.eye(9) * np.nan, np.eye(6), 'NaN'),
])
def test_validation_errors(model, Q, R, msg):
    A, B, u0 = model
    with pytest.raises(ValueError, match=msg):
        lqr.lqr_design(A, B, Q, R, u0)


def test_unstabilisable_pair_rejected(model):
    A, B, u0 = model
    B = B.copy()
    B[5, :] = 0.0     # no input moves r: yaw is uncontrollable
    with pytest.raises(ValueError, match='not stabilisable'):
        lqr.lqr_design(A, B, np.eye(9), np.eye(6), u0)


def test_bad_integrate_and_shapes(model):
    A, B, _u0 = model
    with pytest.raises(ValueError, match='cannot integrate'):
        lqr.augment(A, B, ('phi', 'r'))
    with pytest.raises(ValueError, match='A must be'):
        lqr.augment(np.eye(5), B)


def test_bryson_rule():
    Q, R = lqr.bryson([0.1, 0.5, math.inf], [2.0, 0.25])
    np.testing.assert_allclose(np.diag(Q), [100.0, 4.0, 0.0])
    np.testing.assert_allclose(np.diag(R), [0.25, 16.0])
    with pytest.raises(ValueError):
        lqr.bryson([0.0], [1.0])
    with pytest.raises(ValueError):
        lqr.bryson([1.0], [math.inf])


def test_bryson_design_is_stable(model):
    A, B, u0 = model
    Q, R = lqr.bryson([0.3] * 3 + [math.radians(10)] * 3 + [1.0] * 3, [1.0] * 3 + [0.3] * 3)
    assert np.all(lqr.lqr_design(A, B, Q, R, u0).poles.real < 0)


def test_config_errors(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump({'integrate': ['phi', 'theta', 'psi'], 'q_diag': [1.0] * 8,
                                   'r_diag': [1.0] * 6}))
    with pytest.raises(ValueError, match='q_diag needs 9'):
        lqr.weights_from_config(lqr.load_config(bad))
    with pytest.raises(ValueError, match='does not exist'):
        lqr.load_config(tmp_path / 'missing.yaml')


def test_cli_result_and_header(tmp_path):
    out = tmp_path / 'trt_gains.h'
    res = cli.run_lqr(emit_c=str(out))
    assert np.array(res['K']).shape == (6, 9)
    assert len(res['poles']) == 9 and all(p[0] < 0 for p in res['poles'])
    assert len(res['u0']) == 6 and set(res['margins']) == set(lqr.INPUT_NAMES)
    text = out.read_text()
    assert 'DO NOT EDIT' in text and 'lqr.yaml' in text
    assert '#ifndef TRT_GAINS_H' in text and '#define TRT_GAINS_H' in text
    for name in cli.C_NAMES:
        assert re.search(rf'\b{name}\b', text), name
    assert '#define TRT_NX 9' in text and '#define TRT_NU 6' in text
    assert 'static const float TRT_K[TRT_NU][TRT_NX]' in text
    assert 'static const float TRT_U0[TRT_NU]' in text
    body = text.split('TRT_K[TRT_NU][TRT_NX] = {')[1].split('};')[0]
    vals = [float(v.rstrip('f')) for v in re.findall(r'[-+0-9.e]+f', body)]
    np.testing.assert_allclose(np.array(vals).reshape(6, 9), res['K'], rtol=1e-7, atol=1e-12)
    assert re.search(r'#define TRT_GYRO_CAL_SAMPLES 100\b', text)
    gcc = shutil.which('gcc') or shutil.which('cc')
    if gcc:
        src = tmp_path / 'main.c'
        src.write_text('#include "trt_gains.h"\nint main(void){return (int)(TRT_K[0][0] * 0)'
                       ' + (int)(TRT_U0[0] * 0) + TRT_NX - 9;}\n')
        proc = subprocess.run([gcc, '-std=c11', '-Wall', '-Werror', '-Wno-unused-variable',
                               '-I', str(tmp_path), str(src), '-o', str(tmp_path / 'a.out')],
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr


def test_cli_bad_input(tmp_path):
    with pytest.raises(ValueError):
        cli.run_lqr(config=str(tmp_path / 'nope.yaml'))
    with pytest.raises(ValueError, match='does not exist'):
        cli.run_lqr(emit_c=str(tmp_path / 'no_dir' / 'x.h'))


def test_gains_from_matrix(model, gains):
    g = lqr.gains_from_matrix(gains.K, gains.u0, 'copy', model=model)
    np.testing.assert_allclose(g.poles, gains.poles, rtol=1e-6)
    with pytest.raises(ValueError, match='does not stabilise'):
        lqr.gains_from_matrix(-np.asarray(gains.K), gains.u0, model=model)
    with pytest.raises(ValueError, match='must be 6x9'):
        lqr.gains_from_matrix(np.zeros((6, 8)), gains.u0, model=model)
    with pytest.raises(ValueError, match='not integrated'):
        lqr.gains_from_matrix(gains.K, gains.u0, integrate=('phi', 'theta'), model=model)


def test_config_files_are_read_within_limits(tmp_path):
    """An alias bomb or a syntax error in an LQR or controller YAML is a one-line error."""
    from trt_control.lqr import read_yaml_mapping

    bomb = tmp_path / 'bomb.yaml'
    lines = ['a0: &a0 [x, x, x, x, x, x, x, x, x, x]']
    lines += [f'a{i}: &a{i} [' + ', '.join([f'*a{i - 1}'] * 10) + ']' for i in range(1, 9)]
    bomb.write_text('\n'.join(lines) + '\n')
    with pytest.raises(ValueError, match='LQR config') as info:
        read_yaml_mapping(bomb, 'LQR config')
    assert '\n' not in str(info.value)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('q_diag: [1, 2\nr_diag: 3\n')
    with pytest.raises(ValueError, match=r'bad\.yaml:\d+:\d+') as info:
        read_yaml_mapping(bad, 'controller config')
    assert '\n' not in str(info.value)
