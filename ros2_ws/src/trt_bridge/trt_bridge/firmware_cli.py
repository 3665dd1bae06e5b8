"""``trt firmware``: build the ATmega2560 flight controller firmware and measure it in simavr.

``trt firmware cycles [--elf PATH] [--no-build] [--json]`` runs the ELF in simavr (HIL lock-step,
armed at hover) and returns the worst loop, control and estimator cycle counts the firmware
reports (Timer1, 16 MHz) against the 300 Hz budget of 53,333 cycles.
``trt firmware build [--json]`` runs ``make -C firmware all host sim`` and returns the size report.
"""
from __future__ import annotations

import os
import pathlib
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse
    from types import ModuleType


def _firmware_dir() -> pathlib.Path:
    """Return the firmware/ directory (TRT_ROOT, else the source tree this file lives in)."""
    root = os.environ.get('TRT_ROOT')
    cands = [pathlib.Path(root)] if root else []
    cands += [pathlib.Path(__file__).resolve().parents[4], pathlib.Path.cwd()]
    for c in cands:
        if (c / 'firmware' / 'tools' / 'trt_fw.py').exists():
            return c / 'firmware'
    raise ValueError('firmware/ not found: set TRT_ROOT to the repository root')


def _trt_fw() -> ModuleType:
    tools = str(_firmware_dir() / 'tools')
    if tools not in sys.path:
        sys.path.insert(0, tools)
    import trt_fw
    return trt_fw


def _size_report(out: str) -> dict:
    """Parse the Makefile's flash/RAM lines into a dict (bytes)."""
    res = {}
    for line in out.splitlines():
        parts = line.replace(':', ' ').split()
        if parts and parts[0] in ('flash', 'RAM') and len(parts) > 3:
            res[parts[0].lower() + '_bytes'] = int(parts[1])
            res[parts[0].lower() + '_total'] = int(parts[3])
    return res


def cmd_build(args: argparse.Namespace) -> dict:
    """Build ELF/HEX, host libraries and the simavr harness; returns the size report."""
    fw = _trt_fw()
    try:
        out = fw.build(['all', 'host', 'sim'])
    except Exception as exc:  # make's log is the message
        raise ValueError(f'firmware build failed: {getattr(exc, "stderr", exc)}') from exc
    res = {'elf': fw.ELF}
    res.update(_size_report(out))
    return res


def cmd_cycles(args: argparse.Namespace) -> dict:
    """Measure loop/control/estimator cycles of the ELF in simavr (dict, see module doc)."""
    fw = _trt_fw()
    if args.steps < 10:
        raise ValueError('--steps must be >= 10')
    if not args.no_build and args.elf is None:
        try:
            fw.build(['all', 'sim'])
        except Exception as exc:
            raise ValueError(f'firmware build failed: {getattr(exc, "stderr", exc)}') from exc
    elf = args.elf or fw.ELF
    if not os.path.exists(elf):
        raise ValueError(f'{elf}: no such ELF')
    try:
        return fw.measure_cycles(elf, steps=args.steps)
    except RuntimeError as exc:
        raise ValueError(str(exc)) from exc


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``firmware build`` and ``firmware cycles`` to the ``trt`` CLI."""
    p = subparsers.add_parser('firmware', help='ATmega2560 firmware: build, simavr cycle counts')
    sub = p.add_subparsers(dest='firmware_cmd', required=True)
    b = sub.add_parser('build', help='make -C firmware all host sim; flash/RAM report')
    b.set_defaults(func=cmd_build)
    c = sub.add_parser('cycles', help='loop/control/estimator cycles in simavr vs 53,333 budget')
    c.add_argument('--elf', default=None,
                   help='ELF to measure (default firmware/build/trt_fc.elf)')
    c.add_argument('--steps', type=int, default=300, help='armed HIL steps to run (default 300)')
    c.add_argument('--no-build', action='store_true', help='do not run make first')
    c.set_defaults(func=cmd_cycles)
    return p
