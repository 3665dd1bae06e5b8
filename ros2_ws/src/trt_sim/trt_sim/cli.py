"""``trt model ...`` and ``trt bench plant`` sub-commands (see docs/CONVENTIONS.md, 'trt CLI').

``register(subparsers)`` adds ``model`` (trim, linearize, openloop) and the ``bench`` group with
``plant`` under it. ``bench`` is shared: other packages add ``trt bench <x>`` through
``register_bench(bench_subparsers)`` or ``bench_subparsers(subparsers)``, which returns the
existing group's sub-parsers (creating the group if needed). Each command's func returns a
JSON-able dict; bad input raises ``ValueError`` with a clear message.
"""
from __future__ import annotations

import argparse
import math

import numpy as np


def parse_floats(text: str, n: int, name: str) -> list[float]:
    """Parse ``n`` comma-separated finite floats from ``text``; ValueError naming ``name``."""
    parts = [s.strip() for s in str(text).split(',')]
    if len(parts) != n:
        raise ValueError(f'{name}: expected {n} comma-separated values, got {len(parts)} '
                         f'in {text!r}')
    out = []
    for s in parts:
        try:
            v = float(s)
        except ValueError:
            raise ValueError(f'{name}: {s!r} is not a number') from None
        if not math.isfinite(v):
            raise ValueError(f'{name}: values must be finite, got {s!r}')
        out.append(v)
    return out


def _cmd_trim(args: argparse.Namespace) -> dict:
    """``trt model trim``: trim input u0 (sec. 5.2)."""
    from .trim import trim
    att = np.radians(parse_floats(args.attitude_deg, 3, '--attitude-deg'))
    return trim(config=args.config, attitude=att).as_dict()


def _cmd_linearize(args: argparse.Namespace) -> dict:
    """``trt model linearize``: A, B of eq. 5.2 at x0 = 0 and u0 (Appendix A)."""
    from .linearize import U2_THESIS, jacobians  # (numba: not for every trt command)
    u0 = parse_floats(args.u0, 6, '--u0') if args.u0 is not None else list(U2_THESIS)
    a, b = jacobians((0.0,) * 6, u0)
    return {'A': a.tolist(), 'B': b.tolist(), 'x0': [0.0] * 6, 'u0': u0}


def _cmd_openloop(args: argparse.Namespace) -> dict:
    """``trt model openloop``: hold u for the duration from rest (fig. 5.1, 5.2)."""
    from .openloop import openloop
    u = parse_floats(args.u, 6, '--u')
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f'--duration: must be > 0 s, got {args.duration}')
    return openloop(u, args.duration).as_dict()


def _cmd_bench_plant(args: argparse.Namespace) -> dict:
    """``trt bench plant``: physics steps per second of the numba RK4 core."""
    from .bench import bench_plant
    if args.steps <= 0:
        raise ValueError(f'--steps: must be > 0, got {args.steps}')
    return bench_plant(args.steps)


def register_bench(bench_subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``plant`` to the ``trt bench`` group's sub-parsers."""
    p = bench_subparsers.add_parser('plant', help='physics steps/s of the TRT model (numba RK4)')
    p.add_argument('--steps', type=int, default=1_000_000, help='physics steps (default 1e6)')
    p.set_defaults(func=_cmd_bench_plant)
    return p


def bench_subparsers(subparsers: argparse._SubParsersAction) -> argparse._SubParsersAction:
    """Return the sub-parsers of the shared ``bench`` group, creating the group if absent."""
    parser = subparsers.choices.get('bench')
    if parser is None:
        parser = subparsers.add_parser('bench', help='benchmarks (physics, control, ...)')
        return parser.add_subparsers(dest='bench_command', required=True, metavar='BENCH')
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action
    return parser.add_subparsers(dest='bench_command', required=True, metavar='BENCH')


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``trt model {trim,linearize,openloop}`` and ``trt bench plant``."""
    model = subparsers.add_parser('model', help='TRT model: trim, linearisation, open loop')
    msub = model.add_subparsers(dest='model_command', required=True, metavar='CMD')

    p = msub.add_parser('trim', help='trim input u0 (thesis sec. 5.2)')
    p.add_argument('--config', choices=('trt', 'classical'), default='trt',
                   help='trt: rear upright, front tilted; classical: front upright')
    p.add_argument('--attitude-deg', default='0,0,0', metavar='R,P,Y',
                   help='hover attitude in deg (non-zero: all 6 inputs free)')
    p.set_defaults(func=_cmd_trim)

    p = msub.add_parser('linearize', help='A, B at x0 = 0 (eq. 5.2, Appendix A)')
    p.add_argument('--u0', default=None, metavar='F1,F2,F3,a1,a2,a3',
                   help='linearisation input, N and rad (default: thesis u2)')
    p.set_defaults(func=_cmd_linearize)

    p = msub.add_parser('openloop', help='hold an input from rest (fig. 5.1, 5.2)')
    p.add_argument('--u', required=True, metavar='F1,F2,F3,a1,a2,a3', help='input, N and rad')
    p.add_argument('--duration', type=float, required=True, help='s, > 0')
    p.set_defaults(func=_cmd_openloop)

    register_bench(bench_subparsers(subparsers))
