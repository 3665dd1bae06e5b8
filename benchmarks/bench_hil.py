"""HIL round trip and link load of ``trt hil`` measured on a real run.

Runs ``trt hil SCENARIO`` (default ``hover``, 5 s) with the firmware ELF in simavr and reports:

* HIL round trip [ms] p50/p99/max: the bridge receiving a ``/trt/imu`` sample -> it publishing
  the ``/trt/actuator_command`` built from the firmware's HIL_ACTUATOR_CONTROLS for that sample
  (bridge -> pty -> simavr UART1 -> firmware estimator + control -> back). In the composed graph
  the plant's publish and receipt add only the executor's dispatch to this.
* Bytes per 300 Hz period on UART1 each way (the bridge's link counters ``rx_bytes`` /
  ``tx_bytes``, the same counters ``/trt/link_stats`` reports as bytes/s, over the armed
  periods) against the 1 Mbaud link's capacity of 333 B per period each way (8N1).
* The firmware's own loop cycle counts (UART0 telemetry NAMED_VALUE_INT, max) and the
  realtime factor of the lockstep run (simavr sets it, not the link).

Usage: ``python benchmarks/bench_hil.py [--json] [--scenario hover] [--duration 5] [--no-build]``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'ros2_ws/src/trt_bringup'))


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark; print a table (or one JSON object with ``--json``); return it."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    ap.add_argument('--scenario', default='hover', help='scenario (default hover)')
    ap.add_argument('--duration', type=float, default=5.0, help='sim seconds (default 5)')
    ap.add_argument('--no-build', action='store_true', help='do not run make first')
    args = ap.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from trt_bringup import hil

    with tempfile.TemporaryDirectory(prefix='bench-hil-') as tmp:
        s = hil.hil(args.scenario, out_dir=Path(tmp) / 'run', duration=args.duration,
                    build_firmware=not args.no_build)
    h = s['hil']
    bp = h.get('bytes_per_period', {})
    res = {
        'scenario': args.scenario, 'sim_time_s': s['sim_time_s'],
        'wall_time_s': s['wall_time_s'], 'realtime_factor': s['realtime_factor'],
        'round_trip_ms': h.get('round_trip_ms'),
        'bytes_per_period': bp,
        'link_utilisation': {k: bp[k] / bp['capacity_each_way']
                             for k in ('fc_to_host', 'host_to_fc') if k in bp},
        'firmware_cycles_max': (h.get('firmware_cycles') or {}).get('max'),
        'cycle_budget': (h.get('firmware_cycles') or {}).get('budget'),
        'hil_resends': h.get('hil_resends'), 'link': h.get('link'),
    }
    if args.json:
        print(json.dumps(res))
    else:
        rt = res['round_trip_ms'] or {}
        print(f"trt hil {args.scenario} {res['sim_time_s']:.1f} s sim in "
              f"{res['wall_time_s']:.1f} s wall (x{res['realtime_factor']:.2f} real time)")
        print(f"HIL round trip   p50 {rt.get('p50', float('nan')):.2f} ms   "
              f"p99 {rt.get('p99', float('nan')):.2f} ms   max {rt.get('max', float('nan')):.2f}"
              f" ms   (n = {rt.get('n')})")
        for k, label in (('host_to_fc', 'host -> FC'), ('fc_to_host', 'FC -> host')):
            if k in bp:
                print(f'{label:<11} {bp[k]:6.1f} B/period of {bp["capacity_each_way"]:.0f} '
                      f'({100 * res["link_utilisation"][k]:.1f} %)')
        print(f"firmware cycles (max) {res['firmware_cycles_max']} of {res['cycle_budget']}")
    return res


if __name__ == '__main__':
    main()
