"""Where a composed ``trt fly`` loop's wall time goes, from a py-spy profile.

Usage::

    .venv/bin/pip install -r requirements-bench.txt        # py-spy
    py-spy record --idle -r 500 -f raw -o spy.txt -- trt fly hover --duration 20
    python benchmarks/spy_summary.py spy.txt [--loop _spin_until] [--json]

py-spy samples the Python stacks; while the main thread is inside rclpy's C++ (the
EventsExecutor waiting, taking and dispatching, or a ``publish`` handing a message to the
DDS), the innermost Python frame is the one that called into C++. So, over the samples taken
inside the lockstep loop (a stack containing the ``--loop`` frame, ``fly._spin_until``):

- ``executor``: the loop frame itself is innermost (the executor's C++, between callbacks);
- ``publish``: ``Publisher.publish`` is innermost (rcl, the serialised message handed to the
  DDS, its delivery to the local readers);
- each callback (the first frame below the loop frame): the rest, the nodes' Python.

Shares of the loop's samples, not absolute times (py-spy slows the process a little).
"""

import argparse
import collections
import json
import sys


def summarize(lines, loop='_spin_until'):
    """Shares of the loop's samples from py-spy ``raw`` (folded) lines; see the module doc."""
    total = 0
    groups = collections.Counter()
    for line in lines:
        line = line.strip()
        if not line:
            continue
        stack, _, count = line.rpartition(' ')
        try:
            n = int(count)
        except ValueError:
            raise ValueError(f'not a py-spy raw line: {line[:80]!r}') from None
        frames = [f.split(' (', 1)[0] for f in stack.split(';')]
        inside = [i for i, f in enumerate(frames) if f == loop or f.endswith('.' + loop)]
        if not inside:
            continue
        total += n
        below = frames[inside[-1] + 1:]
        if not below:
            groups['executor'] += n
        elif below[-1] in ('Publisher.publish', 'publish'):
            groups['publish'] += n
        else:
            groups[below[0]] += n
    if total == 0:
        raise ValueError(f'no samples inside a {loop!r} frame')
    return {'samples': total,
            'shares': {k: v / total for k, v in groups.most_common()}}


def main(argv=None):
    """Print the shares (markdown table or JSON)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('profile', help='py-spy record -f raw output')
    ap.add_argument('--loop', default='_spin_until', help='frame of the loop (default '
                    '_spin_until, trt fly composed)')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    args = ap.parse_args(argv)
    try:
        with open(args.profile) as fh:
            res = summarize(fh, args.loop)
    except (OSError, ValueError) as exc:
        ap.error(str(exc))
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"| where the loop's wall time goes ({res['samples']} samples) | share |")
    print('|---|---|')
    for name, share in res['shares'].items():
        print(f'| {name} | {100 * share:.1f} % |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
