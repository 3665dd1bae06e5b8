"""Build time and size of the flight report (``report.html``) and of ``trt plot``'s outputs.

Usage: ``python benchmarks/bench_report.py BAG_DIR [--json]`` (``source scripts/env.sh``
first), e.g. on the bag of ``trt fly hover --duration 600 --out /tmp/ten``.

Measures, on the bag given: the decode of the report's topics (``bagio.read_bag``), the
report's build (``report.build_html``: panels, decimation, Bokeh's serialisation), the
report's size, and the whole ``trt plot`` (``plot_cli.make_outputs``: CSV, PNGs, report,
metrics) into a temporary directory. Wall seconds, one run each.
"""

import argparse
import json
import sys
import tempfile
import time


def main(argv=None):
    """Time the report of ``BAG_DIR`` and print the numbers."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('bag_dir')
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    from trt_bringup import bagio, plot_cli, report

    t0 = time.perf_counter()
    series = bagio.read_bag(args.bag_dir, topics=(bagio.GROUND_TRUTH, *report.TOPICS))
    t1 = time.perf_counter()
    text = report.build_html(series, 'bench', {'bag': args.bag_dir})
    t2 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        plot_cli.make_outputs(args.bag_dir, tmp)
    t3 = time.perf_counter()
    n = max(len(s) for s in series.values())
    out = {'bag': args.bag_dir, 'samples_longest_topic': n, 'decode_s': t1 - t0,
           'report_build_s': t2 - t1, 'report_bytes': len(text.encode()),
           'trt_plot_s': t3 - t2}
    if args.json:
        print(json.dumps(out))
    else:
        print(f'python benchmarks/bench_report.py {args.bag_dir}')
        for k, v in out.items():
            print(f'{k:22s} {v:.3f}' if isinstance(v, float) else f'{k:22s} {v}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
