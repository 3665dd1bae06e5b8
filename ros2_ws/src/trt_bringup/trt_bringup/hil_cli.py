"""``trt hil SCENARIO``: fly a scenario with the firmware ELF in simavr (``trt_bringup.hil``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse
    from collections.abc import Sequence


def _hil(args: argparse.Namespace) -> int:
    """Run ``trt hil``; print the metrics table and the HIL facts unless ``--json``."""
    from trt_bringup import fly as fly_mod
    from trt_bringup import hil as hil_mod
    from trt_bringup.cli import CommandFailed
    from trt_bringup.fly_cli import render_table, report

    options = dict(seed=args.seed, ideal_sensors=args.ideal_sensors, duration=args.duration,
                   effects=fly_mod.parse_effects(args.effects))
    try:
        summary = hil_mod.hil(args.scenario, out_dir=args.out, progress=not args.json,
                              build_firmware=not args.no_build, elf=args.elf, **options)
        if args.compare:
            hil_mod.compare_with_fly(summary, args.scenario, **options)
    except RuntimeError as exc:          # the firmware did not build, a process exited
        raise CommandFailed(exc) from None
    text = [render_table(summary), render_hil(summary['hil'])]
    if args.compare:
        text.append(render_compare(summary['compare']))
    return report(summary, '\n'.join(text))


def render_compare(rows: Sequence[tuple]) -> str:
    """The HIL run against its ``trt fly`` twin, one metric a line (README table)."""
    lines = [f"{'metric':<28} {'HIL':>10} {'trt fly':>10} {'diff':>8}"]
    lines += [f"{r['metric']:<28} {r['hil']:10.4f} {r['fly']:10.4f} {100 * r['relative']:+7.1f} %"
              for r in rows]
    return '\n'.join(lines)


def render_hil(h: dict) -> str:
    """A few lines of HIL facts for the terminal."""
    rows = [('firmware states', ', '.join(f'{s} @ {t:.2f} s' for t, s in h.get('fc_states', [])))]
    rt = h.get('round_trip_ms')
    if rt:
        rows.append(('HIL round trip', f"p50 {rt['p50']:.2f} ms, p99 {rt['p99']:.2f} ms"))
    bp = h.get('bytes_per_period')
    if bp:
        rows.append(('bytes / period',
                     f"FC->host {bp['fc_to_host']:.1f}, host->FC {bp['host_to_fc']:.1f} "
                     f"of {bp['capacity_each_way']:.0f}"))
    cyc = (h.get('firmware_cycles') or {}).get('max')
    if cyc:
        rows.append(('firmware cycles (max)', ', '.join(f'{k} {v}' for k, v in cyc.items())
                     + f" (budget {h['firmware_cycles']['budget']})"))
    rows.append(('link', ', '.join(f'{k} {v}' for k, v in h.get('link', {}).items())))
    width = max(len(k) for k, _ in rows)
    return '\n'.join(f'{k:<{width}}  {v}' for k, v in rows)


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``trt hil``."""
    from trt_bringup.fly_cli import add_scenario_args

    p = subparsers.add_parser(
        'hil', help='fly a scenario with the firmware in simavr (hardware in the loop)',
        description='Hardware in the loop: the plant, pilot and recorder of trt fly, with the '
                    'flight stack replaced by the firmware ELF running in simavr behind the '
                    'serial bridge (UART1 pty, 1 Mbaud, HIL_SENSOR / HIL_ACTUATOR_CONTROLS). '
                    'Same outputs as trt fly, plus HIL facts in summary.json.')
    add_scenario_args(p)
    p.add_argument('--ideal-sensors', action='store_true',
                   help='the plant reports true sensor values (the firmware still estimates)')
    p.add_argument('--no-build', action='store_true',
                   help='do not run make -C firmware all hil first')
    p.add_argument('--compare', action='store_true',
                   help='also fly the scenario with trt fly (same plant options, seed) and '
                        'compare peak attitude and displacement')
    p.add_argument('--elf', default=None, help='firmware ELF (default firmware/build/trt_fc.elf)')
    p.set_defaults(func=_hil)
    return p
