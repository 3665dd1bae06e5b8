"""Peak memory of the post-flight read (``trt plot``, the end of ``trt fly``) by flight length.

Usage: ``python benchmarks/bench_postflight_memory.py [--sim-s 60,600] [--bag DIR ...]
[--src DIR] [--json]`` (``source scripts/env.sh`` first; flying needs
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID``).

Flies ``trt fly hover`` for each ``--sim-s`` into a temporary directory (or takes the bags
``--bag``), then runs ``plot_cli.make_outputs`` on each bag in a fresh Python process and
reports that process's peak resident set (``ru_maxrss``), and the peak of a process that only
imports the same modules (the baseline: Python, numpy, matplotlib, rosbags). The difference
is what the read itself takes; it should not grow with the flight's length. ``--src DIR``
runs another checkout's ``trt_bringup`` (its ``ros2_ws/src/trt_bringup``) for a before/after
comparison. Wall times are printed too, for information only.
"""

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile

_CHILD = r"""
import json, resource, sys, tempfile, time
if sys.argv[1]:
    sys.path.insert(0, sys.argv[1])
import trt_bringup.plot_cli as plot_cli
from trt_bringup import plotting  # noqa: F401  (matplotlib, as make_outputs imports it)
from trt_bringup.scenario import load
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
if sys.argv[2]:
    with tempfile.TemporaryDirectory() as out:
        plot_cli.make_outputs(sys.argv[2], out, scenario=load('hover'))
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({'imports_kb': base, 'peak_kb': peak, 'wall_s': time.perf_counter() - t,
                  'module': plot_cli.__file__}))
"""


def measure(bag, src=''):
    """Peak RSS [kB] of ``make_outputs(bag)`` in a fresh process, and of its imports alone."""
    def run(bag_arg):
        out = subprocess.run([sys.executable, '-c', _CHILD, src, bag_arg], capture_output=True,
                             text=True, check=True)
        return json.loads(out.stdout)

    alone = run('')
    read = run(str(bag))
    size = sum(p.stat().st_size for p in pathlib.Path(bag).glob('*.mcap'))
    return {'bag': str(bag), 'bag_mb': size / 1e6, 'baseline_kb': alone['peak_kb'],
            'peak_kb': read['peak_kb'], 'read_kb': read['peak_kb'] - alone['peak_kb'],
            'wall_s': read['wall_s'], 'module': read['module']}


def main(argv=None):
    """Print the table (or JSON)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--sim-s', default='60,600',
                    help='comma list of hover lengths [sim s] to fly (default 60,600)')
    ap.add_argument('--bag', type=pathlib.Path, action='append', default=[],
                    help='read this bag (repeatable) instead of flying')
    ap.add_argument('--src', default='', help="another checkout's ros2_ws/src/trt_bringup")
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        bags = list(args.bag)
        if not bags:
            from trt_bringup import fly
            for s in (float(x) for x in args.sim_s.split(',')):
                out = pathlib.Path(tmp) / f'hover-{s:g}'
                fly.fly('hover', out_dir=out, duration=s)
                bags.append(out / 'bag')
        for bag in bags:
            rows.append(measure(bag, args.src))
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"Command: `{' '.join([os.path.basename(sys.executable), *sys.argv])}`\n")
    print('| bag | MB | peak RSS [MB] | imports alone [MB] | the read [MB] | wall [s] |')
    print('|---|---|---|---|---|---|')
    for r in rows:
        print(f"| {r['bag']} | {r['bag_mb']:.0f} | {r['peak_kb'] / 1024:.0f} | "
              f"{r['baseline_kb'] / 1024:.0f} | {r['read_kb'] / 1024:.0f} | {r['wall_s']:.1f} |")
    return 0


if __name__ == '__main__':
    sys.exit(main())
