"""The recorder's message path against the ``mcap`` package's ``Writer`` (recorder.py says why).

Usage: ``python benchmarks/bench_recorder.py [--messages N] [--json]`` (``source
scripts/env.sh`` first).

Writes ``N`` (200,000) messages of 200 bytes on 7 channels (the composed graph records about 7
messages per control period) into a bag in a temporary directory, three ways, each timed as
wall microseconds per message (the fastest of three runs):

- ``recorder``: :class:`trt_bringup.recorder.BagWriter` (256 KiB chunks, no compression);
- ``recorder-zstd``: the same with ``compression='zstd'``;
- ``mcap-writer``: ``mcap.writer.Writer`` (256 KiB chunks, no compression) through
  ``add_message``, flushed every 64 KiB of messages as the recorder's deadline would, which is
  what a recorder on the package's writer would do per message.

Prints one line per way, or a JSON object with ``--json``.
"""

import argparse
import json
import pathlib
import sys
import tempfile
import time

PAYLOAD = bytes(range(200))
CHANNELS = 7


def _recorder(path, n, compression=''):
    from trt_bringup.recorder import BagWriter

    w = BagWriter(path, chunk_bytes=256 * 1024, compression=compression)
    writers = []
    for i in range(CHANNELS):
        w.add_topic(f'/t{i}', 'std_msgs/msg/String')
        writers.append(w.message_writer(f'/t{i}'))
    t0 = time.perf_counter()
    for k in range(n):
        writers[k % CHANNELS](k, PAYLOAD, k)
    w.close()
    return time.perf_counter() - t0


def _mcap_writer(path, n):
    from mcap.writer import CompressionType, Writer

    path.mkdir()
    with open(path / 'x.mcap', 'wb') as f:
        w = Writer(f, chunk_size=256 * 1024, compression=CompressionType.NONE)
        w.start('ros2', 'bench')
        sid = w.register_schema('std_msgs/msg/String', 'ros2msg', b'string data')
        cids = [w.register_channel(f'/t{i}', 'cdr', sid) for i in range(CHANNELS)]
        per_flush = 64 * 1024 // (len(PAYLOAD) + 31)
        t0 = time.perf_counter()
        for k in range(n):
            w.add_message(cids[k % CHANNELS], k, PAYLOAD, k, k)
            if k % per_flush == per_flush - 1:
                w.flush()
        w.finish()
        return time.perf_counter() - t0


def main(argv=None):
    """Run the three and print microseconds per message."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--messages', type=int, default=200_000)
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    ways = {'recorder': lambda p, n: _recorder(p, n),
            'recorder-zstd': lambda p, n: _recorder(p, n, 'zstd'),
            'mcap-writer': _mcap_writer}
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, run in ways.items():
            best = min(run(pathlib.Path(tmp) / f'{name}-{i}', args.messages) for i in range(3))
            out[name] = {'us_per_message': best / args.messages * 1e6}
    if args.json:
        print(json.dumps(out))
    else:
        print(f'python benchmarks/bench_recorder.py --messages {args.messages}')
        for name, v in out.items():
            print(f"{name:14s} {v['us_per_message']:6.2f} us per message")
    return 0


if __name__ == '__main__':
    sys.exit(main())
