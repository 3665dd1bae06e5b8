"""Reading a flight's bag back: what ``trt fly`` does after the flight and ``trt plot`` does.

Usage: ``python benchmarks/bench_bagio.py [--sim-s S | --bag DIR] [--json]`` (``source
scripts/env.sh`` first; set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a
``ROS_DOMAIN_ID``).

Flies ``trt fly hover`` for ``--sim-s`` (default 120) s of sim time into a temporary directory
(or takes the bag ``--bag``), then times, on the topics ``trt plot`` decodes
(``plot_cli.PLOT_TOPICS``):

- ``bagio.read_bag`` as it is: numpy columns (``trt_common.cdr_columns``);
- the same with every message decoded by rosbags one by one (how it read before the columns);
- rosbags' reader alone, iterating over the messages without decoding them (the floor);
- the whole of ``plot_cli.make_outputs`` (read, trajectory.csv, plots, metrics).
"""

import argparse
import json
import os
import pathlib
import sys
import tempfile
import time


def _timed(fn, *args):
    t = time.perf_counter()
    out = fn(*args)
    return time.perf_counter() - t, out


def measure(bag):
    """Seconds for each way of reading ``bag``; the messages read."""
    from rosbags.rosbag2 import Reader

    from trt_bringup import bagio, plot_cli

    topics = plot_cli.PLOT_TOPICS
    bagio.read_bag(bag, topics=topics)                 # warm: imports and the OS file cache
    columns_s, series = _timed(bagio.read_bag, bag, topics)
    one_by_one_s, _ = _timed(lambda: bagio.read_bag(bag, topics, columns=False))

    def iterate():
        with Reader(bag) as reader:
            conns = [c for c in reader.connections if c.topic in topics]
            return sum(1 for _ in reader.messages(connections=conns))

    iterate_s, n = _timed(iterate)
    with tempfile.TemporaryDirectory() as out:
        outputs_s, _ = _timed(plot_cli.make_outputs, bag, out)
    assert n == sum(len(s) for s in series.values())
    return {'messages': n, 'columns_s': columns_s, 'one_by_one_s': one_by_one_s,
            'iterate_only_s': iterate_s, 'make_outputs_s': outputs_s,
            'speedup': one_by_one_s / columns_s,
            'columns_us_per_message': columns_s / n * 1e6,
            'one_by_one_us_per_message': one_by_one_s / n * 1e6}


def main(argv=None):
    """Print the table (or JSON)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--sim-s', type=float, default=120.0,
                    help='sim seconds of hover to record (default 120)')
    ap.add_argument('--bag', type=pathlib.Path, default=None,
                    help='read this bag instead of flying one')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        bag = args.bag
        if bag is None:
            from trt_bringup import fly
            fly.fly('hover', out_dir=pathlib.Path(tmp) / 'run', duration=args.sim_s)
            bag = pathlib.Path(tmp) / 'run' / 'bag'
        res = dict(measure(bag), bag=str(args.bag) if args.bag else f'hover {args.sim_s:g} s')
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"Command: `{' '.join([os.path.basename(sys.executable), *sys.argv])}`\n")
    print(f"| reading {res['messages']:,} messages ({res['bag']}) | s | us per message |")
    print('|---|---|---|')
    for key, label in (('columns_s', 'read_bag, numpy columns'),
                       ('one_by_one_s', 'read_bag, each message by rosbags (before)'),
                       ('iterate_only_s', "rosbags' reader alone, no decoding")):
        print(f"| {label} | {res[key]:.2f} | {res[key] / res['messages'] * 1e6:.2f} |")
    print(f"| make_outputs (read, CSV, plots, metrics) | {res['make_outputs_s']:.2f} | |")
    return 0


if __name__ == '__main__':
    sys.exit(main())
