"""The ``trt`` command: one entry point for the TRT stack's tools.

Sub-commands are contributed by the packages (``<pkg>/cli.py`` exposing
``register(subparsers)``); each sub-command's function takes the parsed arguments and returns a
JSON-able dict. With ``--json`` that dict is printed as one JSON object on stdout; otherwise it
is printed as readable text. A command that renders its own text, warns or sets the exit status
(``trt fly``, ``trt hil``) returns a :class:`Report`. Bad input raises ``ValueError`` and exits
with status 2; a run that could not be carried out raises :class:`CommandFailed` and exits
with status 1. Either way the reason goes to stderr as ``trt CMD: error: ...`` (a failed node
process adds the tail of its log), not as a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import math
import sys
from typing import TYPE_CHECKING

from trt_bringup import __version__

if TYPE_CHECKING:
    from argparse import ArgumentParser
    from typing import Any, NoReturn

#: Modules that may contribute sub-commands, in help order. A module that is absent (an optional
#: package not built) is skipped; one that fails to import for another reason is an error.
COMMAND_MODULES = (
    'trt_sim.cli',
    'trt_control.cli',
    'trt_bringup.fly_cli',
    'trt_bringup.plot_cli',
    'trt_bridge.firmware_cli',
    'trt_bringup.hil_cli',
)


class CommandFailed(Exception):
    """A run could not be carried out (a node process died, the graph did not start): exit 1."""


@dataclasses.dataclass
class Report:
    """A command's result with its own terminal text, warnings and exit status.

    ``result`` is printed as JSON with ``--json``, else ``text``; each warning goes to stderr
    as ``trt CMD: warning: ...``; ``status`` is the exit status (a run that is not complete: 1).
    """

    result: dict
    text: str
    warnings: tuple = ()
    status: int = 0


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors name the offending command and exit with status 2."""

    def error(self, message: str) -> NoReturn:
        """Print the usage and ``trt: error: message`` to stderr, then exit 2."""
        self.print_usage(sys.stderr)
        self.exit(2, f'{self.prog}: error: {message}\n')


def _json_default(obj: Any) -> Any:
    """Convert numpy scalars and arrays (and anything with ``tolist``) for ``json.dumps``."""
    if hasattr(obj, 'tolist'):
        return obj.tolist()
    raise TypeError(f'{type(obj).__name__} is not JSON serialisable')


def _finite(obj: Any) -> Any:
    """Replace NaN/Inf (not valid JSON) by None, recursively."""
    if isinstance(obj, float):
        return obj + 0.0 if math.isfinite(obj) else None   # + 0.0 turns -0.0 into 0.0
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def to_json(result: Any) -> str:
    """Serialise a sub-command result as one line of strict JSON."""
    plain = json.loads(json.dumps(result, default=_json_default))
    return json.dumps(_finite(plain), allow_nan=False)


def format_text(result: Any, indent: int = 0) -> str:
    """Render a result dict as indented ``key: value`` lines for a terminal."""
    lines = []
    pad = '  ' * indent
    for key, value in result.items():
        if isinstance(value, dict) and value:
            lines.append(f'{pad}{key}:')
            lines.append(format_text(value, indent + 1))
        elif isinstance(value, (list, tuple, dict)) and not value:
            lines.append(f'{pad}{key}: (none)')
        elif isinstance(value, (list, tuple)) and all(isinstance(v, dict) for v in value):
            lines.append(f'{pad}{key}:')            # records, e.g. mode changes: one per line
            for row in value:
                lines.append(pad + '  - ' + ', '.join(f'{k} {_fmt(v)}' for k, v in row.items()))
        elif isinstance(value, (list, tuple)) and value and isinstance(value[0], (list, tuple)):
            lines.append(f'{pad}{key}:')
            for row in value:
                lines.append(pad + '  ' + ' '.join(_fmt(v) for v in row))
        elif isinstance(value, (list, tuple)):
            lines.append(f'{pad}{key}: ' + ' '.join(_fmt(v) for v in value))
        else:
            lines.append(f'{pad}{key}: {_fmt(value)}')
    return '\n'.join(lines)


def _fmt(value: Any) -> str:
    """Format one scalar compactly."""
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


def build_parser() -> argparse.ArgumentParser:
    """Build the ``trt`` argument parser with every available sub-command registered."""
    # --json is accepted before or after the sub-command; SUPPRESS keeps a sub-parser from
    # resetting a --json given before it.
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument('--json', action='store_true', default=argparse.SUPPRESS,
                        help='print the result as one JSON object on stdout')
    parser = _Parser(prog='trt',
                     description='Tilt Rotor Tricopter stack: model, control, fly, firmware, HIL.')
    parser.add_argument('--json', action='store_true',
                        help='print the result as one JSON object on stdout')
    parser.add_argument('--version', action='version', version=f'trt {__version__}')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', parser_class=_Parser)
    sub.required = True
    _install_common_parent(sub, common)
    info = sub.add_parser('info', help='show the installation: versions, ROS, DDS settings')
    info.set_defaults(func=_info)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name and (name == exc.name or name.startswith(exc.name + '.')):
                continue
            raise
        module.register(sub)
    return parser


def _install_common_parent(subparsers: argparse._SubParsersAction, common: ArgumentParser) -> None:
    """Make every ``add_parser`` call on ``subparsers`` (and nested ones) inherit ``common``."""
    original = subparsers.add_parser

    def add_parser(name: str, **kwargs: Any) -> ArgumentParser:
        parents = [*kwargs.pop('parents', []), common]
        child = original(name, parents=parents, **kwargs)
        original_add_subparsers = child.add_subparsers

        def add_subparsers(**skw: Any) -> argparse._SubParsersAction:
            skw.setdefault('parser_class', _Parser)
            nested = original_add_subparsers(**skw)
            _install_common_parent(nested, common)
            return nested

        child.add_subparsers = add_subparsers
        return child

    subparsers.add_parser = add_parser


def _info(args: argparse.Namespace) -> dict:
    """Describe this installation (``trt info``)."""
    import os
    import platform

    result = {
        'trt_version': __version__,
        'python': platform.python_version(),
        'ros_distro': os.environ.get('ROS_DISTRO', ''),
        'rmw_implementation': os.environ.get('RMW_IMPLEMENTATION', ''),
        'ros_domain_id': os.environ.get('ROS_DOMAIN_ID', ''),
        'ros_automatic_discovery_range': os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', ''),
        'packages': {},
    }
    for pkg in ('trt_msgs', 'trt_common', 'trt_sim', 'trt_control', 'trt_bridge', 'trt_bringup',
                'rclpy'):
        try:
            module = importlib.import_module(pkg)
            result['packages'][pkg] = getattr(module, '__version__', 'installed')
        except ImportError:
            result['packages'][pkg] = 'missing'
    return result


def main(argv: list[str] | None = None) -> int:
    """Run the ``trt`` command; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, 'func', None)
    if func is None:
        parser.parse_args([*(argv if argv is not None else sys.argv[1:]), '--help'])
        return 2
    try:
        result = func(args)
    except ValueError as exc:
        print(f'trt {args.command}: error: {exc}', file=sys.stderr)
        return 2
    except CommandFailed as exc:
        print(f'trt {args.command}: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('trt: interrupted', file=sys.stderr)
        return 130
    if isinstance(result, int):
        return result
    if isinstance(result, Report):
        if _emit(to_json(result.result) if args.json else result.text):
            for warning in result.warnings:
                print(f'trt {args.command}: warning: {warning}', file=sys.stderr)
        return result.status
    if result is not None:
        _emit(to_json(result) if args.json else format_text(result))
    return 0


def _emit(text: str) -> bool:
    """Print ``text`` on stdout; False if the reader has gone (``trt ... | head``)."""
    try:
        print(text)
        sys.stdout.flush()
        return True
    except BrokenPipeError:
        sys.stderr.close()
        return False


if __name__ == '__main__':
    sys.exit(main())
