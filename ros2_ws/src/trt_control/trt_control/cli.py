"""``trt lqr`` and ``trt ekf``: the control and estimation designs, and the firmware's C headers.

``trt lqr [--config FILE] [--controller-config FILE] [--vehicle FILE] [--emit-c PATH] [--json]``
returns ``{"K": 6x9, "poles": [[re, im], ...], "u0": [...], "margins": {...}, ...}``.
``--emit-c PATH`` also writes the C header the firmware includes, with K, u0, the
vehicle constants (trt_sim params) and the controller constants (controller.yaml).

``trt ekf [--config FILE] [--controller-config FILE] [--vehicle FILE] [--emit-c PATH] [--json]``
returns the steady-state gain of the EKF at hover (``trt_control.steady_ekf``):
``{"K": 6x2, "states": [...], "P": 6x6, "S": 2x2, "gate": [...], "u_hover": [...], ...}``;
``--emit-c PATH`` writes the firmware's estimator header (build/trt_ekf.h). The hover command
is the LQR's trim (``--config``, ``--vehicle`` as for ``trt lqr``); the model and noise are
controller.yaml's ``ekf`` section.
"""

from __future__ import annotations

import datetime
import math
import pathlib
from typing import TYPE_CHECKING

import numpy as np

from trt_control import lqr
from trt_control.config import load_controller_config

if TYPE_CHECKING:
    import argparse

    from trt_control.lqr import GainSet
    from trt_control.steady_ekf import SteadyGain
    from trt_sim.params import VehicleParams

C_NAMES = ('TRT_NX', 'TRT_NU', 'TRT_K', 'TRT_U0', 'TRT_PE_P0', 'TRT_PE_P1', 'TRT_PE_P2',
           'TRT_PE_P3', 'TRT_PE_MAX', 'TRT_SERVO_COUNTS_PER_RAD', 'TRT_TILT_LIMIT_RAD',
           'TRT_THRUST_MAX_N', 'TRT_LOOP_HZ', 'TRT_ACC_GAIN', 'TRT_GYRO_CAL_SAMPLES',
           'TRT_RC_GAIN_ROLL', 'TRT_RC_GAIN_PITCH', 'TRT_RC_GAIN_YAW', 'TRT_RC_GAIN_THRUST',
           'TRT_MASS_KG', 'TRT_G')


def _cf(x: float) -> str:
    """Format a float as a C float literal with 9 significant digits."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f'cannot write non-finite value {x} to the C header')
    s = f'{x:.9g}'
    if 'e' not in s and '.' not in s:
        s += '.0'
    return s + 'f'


def _c_rows(matrix: np.ndarray, comments: list[str]) -> list[str]:
    """A C array initialiser's rows, ``{a, b, ...},  /* comment */``, the last without comma."""
    n = len(matrix)
    return ['    {' + ', '.join(_cf(v) for v in row) + '}' + (',' if i < n - 1 else '')
            + f'  /* {comment} */' for i, (row, comment) in enumerate(zip(matrix, comments))]


def header_constants(params: VehicleParams, ctrl_cfg: dict) -> dict[str, tuple]:
    """Scalar constants for the header: name -> (value, is_int, comment)."""
    a = params.actuators
    c = ctrl_cfg['controller']
    est = ctrl_cfg['estimator']
    rx = ctrl_cfg['receiver']
    tilt = min(math.radians(float(c['tilt_limit_deg'])), float(a.tilt_limit))
    pe = [float(v) for v in a.pe_poly]
    n_cal = est['gyro_calibrate_samples']
    if isinstance(n_cal, bool) or not isinstance(n_cal, int) or n_cal < 1:
        raise ValueError(f'estimator.gyro_calibrate_samples must be a positive integer, '
                         f'got {n_cal!r}')
    out = {
        'TRT_PE_P0': (pe[0], False, 'PE = p0 F^3 + p1 F^2 + p2 F + p3 [counts], eq. 2.2'),
        'TRT_PE_P1': (pe[1], False, ''),
        'TRT_PE_P2': (pe[2], False, ''),
        'TRT_PE_P3': (pe[3], False, ''),
        'TRT_PE_MAX': (a.pe_max, False, 'PE cap [counts] (1 ms at 16 MHz)'),
        'TRT_SERVO_COUNTS_PER_RAD': (a.servo_counts_per_rad, False, 'servo scaling, eq. 2.3'),
        'TRT_TILT_LIMIT_RAD': (tilt, False, 'servo tilt limit [rad] (sec. 2.1)'),
        'TRT_THRUST_MAX_N': (a.thrust_max, False, 'thrust limit per motor [N] (fig. 2.2)'),
        'TRT_LOOP_HZ': (float(c['loop_hz']), False, 'control loop rate [Hz]'),
        'TRT_ACC_GAIN': (float(est['acc_gain']), False, 'QuatCalc accelerometer gain [-]'),
        'TRT_GYRO_CAL_SAMPLES': (n_cal, True, 'gyro bias calibration samples'),
        'TRT_RC_GAIN_ROLL': (float(rx['roll_gain']), False, 'roll [rad] per full stick'),
        'TRT_RC_GAIN_PITCH': (float(rx['pitch_gain']), False, 'pitch [rad] per full stick'),
        'TRT_RC_GAIN_YAW': (float(rx['yaw_gain']), False, 'yaw rate [rad/s] per full stick'),
        'TRT_RC_GAIN_THRUST': (float(rx['thrust_gain']), False, 'thrust scale at full throttle'),
        'TRT_MASS_KG': (float(params.mass), False, 'vehicle mass [kg] (Table 4.1)'),
        'TRT_G': (float(params.g), False, 'gravity [m/s^2]'),
    }
    for name, (v, is_int, _) in out.items():
        if not is_int and not math.isfinite(float(v)):
            raise ValueError(f'{name} is not finite')
    return out


def render_header(gains: GainSet, params: VehicleParams, ctrl_cfg: dict, source: str) -> str:
    """Text of the firmware header (names in :data:`C_NAMES`)."""
    K = np.asarray(gains.K, dtype=float)
    u0 = np.asarray(gains.u0, dtype=float)
    if K.shape != (lqr.NU, lqr.NX_FULL) or u0.shape != (lqr.NU,):
        raise ValueError('gain set has the wrong shape for the firmware header')
    lines = [
        '/*',
        ' * trt_gains.h -- GENERATED by `trt lqr --emit-c`, DO NOT EDIT.',
        f' * Source config: {source}',
        f' * Gain set: {gains.name}; generated {datetime.date.today().isoformat()}.',
        ' * Control law (thesis eq. 5.10, Appendix C): u = TRT_U0 - TRT_K e, with',
        ' * e = [int phi, int theta, int psi, phi, theta, psi, p, q, r] (rad s, rad, rad/s),',
        ' * u = [F1, F2, F3, a1, a2, a3] (N, rad).',
        ' */',
        '#ifndef TRT_GAINS_H',
        '#define TRT_GAINS_H',
        '',
        f'#define TRT_NX {lqr.NX_FULL}',
        f'#define TRT_NU {lqr.NU}',
        '',
        'static const float TRT_K[TRT_NU][TRT_NX] = {',
    ]
    lines += _c_rows(K, list(lqr.INPUT_NAMES))
    lines += ['};', '',
              'static const float TRT_U0[TRT_NU] = {' + ', '.join(_cf(v) for v in u0) + '};',
              '']
    for name, (v, is_int, comment) in header_constants(params, ctrl_cfg).items():
        val = str(int(v)) if is_int else _cf(v)
        lines.append(f'#define {name} {val}' + (f'  /* {comment} */' if comment else ''))
    lines += ['', '#endif  /* TRT_GAINS_H */', '']
    return '\n'.join(lines)


def run_lqr(config: str | None = None, controller_config: str | None = None,
            vehicle: str | None = None, emit_c: str | None = None) -> dict:
    """Design the LQR (and write the header); returns the JSON-able result dict."""
    from trt_sim.params import load_params

    try:
        params = load_params(vehicle) if vehicle else load_params()
    except (OSError, TypeError) as exc:
        raise ValueError(f'cannot load vehicle parameters: {exc}') from exc
    cfg = lqr.load_config(config)
    ctrl_cfg = load_controller_config(controller_config)
    Q, R, integrate, name = lqr.weights_from_config(cfg)
    A, B, u0 = lqr.plant(params, str(cfg.get('linearization', 'thesis_u2')))
    gains = lqr.lqr_design(A, B, Q, R, u0, integrate, name)
    margins = {m['input']: {k: v for k, v in m.items() if k != 'input'}
               for m in lqr.loop_margins(A, B, gains)}
    result = {
        'name': gains.name,
        'config': cfg['_path'],
        'integrate': [lqr.ANGLES[i] for i in gains.integrate],
        'K': gains.K.tolist(),
        'poles': [[float(p.real), float(p.imag)] for p in gains.poles],
        'u0': gains.u0.tolist(),
        'margins': margins,
    }
    if emit_c:
        result['header'] = write_header(emit_c, render_header(gains, params, ctrl_cfg,
                                                              cfg['_path']))
    return result


def write_header(emit_c: str | pathlib.Path, text: str) -> str:
    """Write a generated header to the ``--emit-c`` path; returns the path (ValueError if bad)."""
    path = pathlib.Path(emit_c)
    if path.is_dir():
        raise ValueError(f'--emit-c {path}: is a directory')
    if not path.parent.is_dir():
        raise ValueError(f'--emit-c {path}: directory {path.parent} does not exist')
    path.write_text(text)
    return str(path)


def _cmd_lqr(args: argparse.Namespace) -> dict:
    """Entry for ``trt lqr``."""
    return run_lqr(args.config, args.controller_config, args.vehicle, args.emit_c)


def _design_args(p: argparse.ArgumentParser, config_help: str, controller_help: str,
                 emit_help: str) -> None:
    """The options ``trt lqr`` and ``trt ekf`` share."""
    p.add_argument('--config', default=None, help=config_help)
    p.add_argument('--controller-config', default=None, help=controller_help)
    p.add_argument('--vehicle', default=None, help='trt_sim vehicle YAML (default: package)')
    p.add_argument('--emit-c', default=None, metavar='PATH', help=emit_help)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``trt lqr`` and ``trt ekf`` to the ``trt`` dispatcher."""
    p = subparsers.add_parser('lqr', help='design the LQR with integral action (thesis 5.8)')
    _design_args(p, 'LQR YAML (default: trt_control config/lqr.yaml, thesis sec. 5.8)',
                 'controller YAML for the header constants (default: controller.yaml)',
                 'also write the firmware C header to PATH')
    p.set_defaults(func=_cmd_lqr)
    p = subparsers.add_parser('ekf', help="the EKF's steady-state gain at hover (the firmware's)")
    _design_args(p, 'LQR YAML of the hover trim (default: trt_control config/lqr.yaml)',
                 'controller YAML with the ekf section (default: controller.yaml)',
                 "also write the firmware's estimator C header to PATH")
    p.set_defaults(func=_cmd_ekf)


def render_ekf_header(gain: SteadyGain, source: str) -> str:
    """Text of the firmware's estimator header (``trt ekf --emit-c``), no date: reproducible."""
    from trt_control import steady_ekf

    K = np.asarray(gain.K, dtype=float)
    if K.shape != (steady_ekf.NS, steady_ekf.NM):
        raise ValueError('steady-state gain has the wrong shape for the firmware header')
    c = gain.config
    consts = steady_ekf.firmware_constants(gain)
    q0 = steady_ekf.quat_from_euler(*np.radians(c.initial_attitude_deg))
    lines = [
        '/*',
        ' * trt_ekf.h -- GENERATED by `trt ekf --emit-c`, DO NOT EDIT.',
        f' * Source config: {source} (section ekf).',
        ' * The thrust-drag EKF with its steady-state gain at hover (trt_control/steady_ekf.py,',
        ' * docs/ESTIMATOR.md "The firmware\'s filter"): dx = TRT_EKF_K r, dx = [dth_x, dth_y,',
        ' * dv_x, dv_y, db_x, db_y] (rad, m/s, rad/s), r the body x, y specific-force innovation',
        ' * (m/s^2).',
        ' * It assumes: hover command u = [' + ', '.join(f'{v:.6g}' for v in gain.u_hover)
        + '] (N, rad),',
        f' * level at rest (initial_attitude_deg {list(c.initial_attitude_deg)}), gyro noise '
        f'{c.gyro_noise_density:g} rad/s/sqrt(Hz),',
        f' * accelerometer noise {c.accel_noise_density:g} m/s^2/sqrt(Hz), gyro bias walk '
        f'{c.gyro_bias_walk:g} rad/s/sqrt(s),',
        f' * model noise {c.model_noise_m_s2:g} m/s^2, accelerometer bias known (the '
        "calibration's).",
        ' */',
        '#ifndef TRT_EKF_H',
        '#define TRT_EKF_H',
        '',
        f'#define TRT_EKF_NS {steady_ekf.NS}',
        f'#define TRT_EKF_NM {steady_ekf.NM}',
        '',
        'static const float TRT_EKF_K[TRT_EKF_NS][TRT_EKF_NM] = {',
    ]
    lines += _c_rows(K, [f'{name} [{unit} per m/s^2]' for name, unit in
                         zip(steady_ekf.STATE_NAMES, steady_ekf.STATE_UNITS)])
    lines += ['};', '',
              'static const float TRT_EKF_Q0[4] = {' + ', '.join(_cf(v) for v in q0)
              + '};  /* attitude at rest [w x y z] */', '']
    for name, (v, comment) in consts.items():
        lines.append(f'#define {name} {_cf(v)}  /* {comment} */')
    lines.append(f'#define TRT_EKF_CAL_SAMPLES {int(c.calibrate_samples)}'
                 '  /* at-rest samples of the calibration */')
    lines += ['', '#endif  /* TRT_EKF_H */', '']
    return '\n'.join(lines)


def run_ekf(config: str | None = None, controller_config: str | None = None,
            vehicle: str | None = None, emit_c: str | None = None) -> dict:
    """The EKF's steady-state gain at hover (and the header); the JSON-able result dict."""
    from trt_control import steady_ekf
    from trt_control.config import DEFAULT_CONTROLLER_CONFIG
    from trt_control.thrust_drag_ekf import ekf_config_from

    try:
        u_hover = steady_ekf.hover_command(vehicle=vehicle, lqr_config=config)
    except (OSError, TypeError) as exc:
        raise ValueError(f'cannot load the hover trim: {exc}') from exc
    gain = steady_ekf.design(ekf_config_from(controller_config), u_hover)
    source = str(controller_config or DEFAULT_CONTROLLER_CONFIG)
    result = {
        'states': list(steady_ekf.STATE_NAMES),
        'K': gain.K.tolist(),
        'P': gain.P_post.tolist(),
        'S': gain.S.tolist(),
        'gate': gain.gate.tolist(),
        'u_hover': gain.u_hover.tolist(),
        'config': source,
    }
    if emit_c:
        result['header'] = write_header(emit_c, render_ekf_header(gain, source))
    return result


def _cmd_ekf(args: argparse.Namespace) -> dict:
    """Entry for ``trt ekf``."""
    return run_ekf(args.config, args.controller_config, args.vehicle, args.emit_c)
