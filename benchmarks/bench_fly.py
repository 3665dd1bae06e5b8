"""Speed of ``trt fly``: the whole ROS 2 graph.

Usage: ``python benchmarks/bench_fly.py [--sim-s S] [--minutes N] [--realtime-s S]
[--skip composed-dds,processes,realtime,memory] [--breakdown] [--json]`` (``source
scripts/env.sh`` first).

Measures, each on the ``hover`` scenario:

- composed lockstep (the default of ``trt fly``): real-time factor of the spin loop
  (``run.loop_realtime_factor``: sim time / wall time from the plant's first period to the
  last) and the process CPU time per control period, over ``--sim-s`` (20) s of sim time;
  ``composed-dds``: the same with ``trt fly --dds`` (every message through the middleware,
  no intra-process delivery), right after it;
- ``ring``: the reference ring, right after the composed flight: three nodes passing
  ``std_msgs/Empty`` around a ring on the same executor (``bench_graph_floor.run_ring``;
  its reference figure is 9,700 cycles/s here), which says how fast the host is at that moment;
- the ROS floor (``bench_graph_floor.py`` with the recorder: the same topics, no work in the
  nodes) over DDS (``floor``) and over the intra-process delivery (``floor-intra``);
- ``--processes`` lockstep: every node its own process over DDS. The run summary has only the
  whole wall time (start-up, discovery and the output files included), so two flights of
  different length are timed and the loop's factor is their sim-time difference over their
  wall-time difference (start-up and shutdown cancel);
- ``--realtime`` at 300 Hz, composed: latency from an IMU sample (wall time when the plant
  publishes it) to the actuator command stamped for that sample (wall time when the plant's
  command callback receives it), p50/p99/max, and the control period jitter: the deviation of
  the wall-clock intervals between successive plant periods from 1/300 s (std, max). Probes
  are timestamps taken by wrapping the plant node's own methods in this process (nothing in
  the graph changes);
- memory: resident set size (``/proc/self/status`` VmRSS) sampled once per wall second during
  a ``--minutes`` (10) minute composed lockstep hover, while the sim clock moves (not while
  the output files are made afterwards): start (first sample after the loop started), end,
  max and the least-squares slope in MB per sim minute over the samples after
  the first 10 %, which shows whether the recorder streams to disk;
- ``--breakdown`` (only when asked; it slows the flight a little): where a composed lockstep
  period's time goes, as wall microseconds per period inside each node's subscription and
  timer callbacks (named ``node:topic``; a callback's time includes the publishes it makes)
  and inside each topic's ``publish`` calls, over ``--sim-s`` of hover.

Every measurement also reports the host's steal time while it ran (``host_steal_pct``: the
share of all CPUs' time the hypervisor gave to other guests, from ``/proc/stat``); on a shared
VM a slow result with high steal is the host, not the code.

Prints the machine, Python and rclpy versions and the command, then a markdown table; with
``--json`` one JSON object instead.
"""

import argparse
import contextlib
import importlib.metadata
import json
import math
import os
import pathlib
import platform
import shutil
import sys
import tempfile
import threading
import time

import numpy as np

PERIOD_NS = 1_000_000_000 // 300
MEASUREMENTS = ('composed', 'ring', 'composed-dds', 'floor', 'floor-intra', 'processes',
                'realtime', 'memory')


def machine():
    """CPU model, cores, Python, rclpy and RMW, as printed with the results."""
    model = 'unknown'
    with contextlib.suppress(OSError):
        for line in pathlib.Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    rclpy_version = 'unknown'
    for dist in ('rclpy', 'ros-jazzy-rclpy', 'ros-rclpy'):
        with contextlib.suppress(importlib.metadata.PackageNotFoundError):
            rclpy_version = importlib.metadata.version(dist)
            break
    return {'cpu': model, 'cores': os.cpu_count(), 'python': platform.python_version(),
            'rclpy': rclpy_version, 'rmw': os.environ.get('RMW_IMPLEMENTATION', 'default'),
            'command': ' '.join([os.path.basename(sys.executable), *sys.argv])}


def _cpu_jiffies():
    """``(steal, total)`` jiffies of all CPUs from ``/proc/stat`` (None where it is missing)."""
    with contextlib.suppress(OSError, ValueError, IndexError):
        fields = [int(v) for v in pathlib.Path('/proc/stat').read_text().split('\n', 1)[0]
                  .split()[1:9]]
        return fields[7], sum(fields)
    return None


def python_loop_ms(n=300_000, repeat=3):
    """Wall milliseconds of a fixed pure-Python float loop (the fastest of ``repeat``).

    A yardstick of the machine's speed at the moment of a measurement: on a shared VM it
    changed by 1.6 times within minutes here while the steal time stayed under 0.5 %.
    """
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        acc = 0.0
        for i in range(n):
            acc += math.sqrt(i * 0.5) * 1.0001
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def _with_steal(fn, *args):
    """Run ``fn(*args)``; add ``host_steal_pct`` and ``python_loop_ms`` to its result dict.

    ``host_steal_pct``: the share of the machine's CPU time the hypervisor gave to other guests
    while it ran (``/proc/stat`` steal over all CPUs' time; on 2 cores a busy single thread is
    at most 50 % of it). ``python_loop_ms``: :func:`python_loop_ms` just before and just after,
    averaged. Together they say how much of a slow result is the shared host rather than this
    code.
    """
    loop_before = python_loop_ms()
    before = _cpu_jiffies()
    res = fn(*args)
    after = _cpu_jiffies()
    res['python_loop_ms'] = (loop_before + python_loop_ms()) / 2
    if before and after and after[1] > before[1]:
        res['host_steal_pct'] = 100.0 * (after[0] - before[0]) / (after[1] - before[1])
    return res


def _steal(r):
    pct = r.get('host_steal_pct')
    text = '' if pct is None else f'; host steal {pct:.1f} % of CPU time'
    loop = r.get('python_loop_ms')
    return text if loop is None else f'{text}; Python yardstick {loop:.0f} ms'


@contextlib.contextmanager
def _out_dir():
    tmp = tempfile.mkdtemp(prefix='bench-fly-')
    try:
        yield pathlib.Path(tmp) / 'run'
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def bench_composed(sim_s, dds=False):
    """Composed lockstep: loop real-time factor and CPU per period (``dds``: ``trt fly --dds``)."""
    from trt_bringup import fly

    with _out_dir() as out:
        s = fly.fly('hover', out_dir=out, duration=sim_s, dds=dds)
    run = s['run']
    return {'sim_s': run['sim_time_s'], 'loop_wall_s': run['loop_wall_s'],
            'loop_realtime_factor': run['loop_realtime_factor'],
            'cpu_us_per_period': run['loop_cpu_s'] / run['periods'] * 1e6,
            'whole_run_realtime_factor': s['realtime_factor']}


def bench_floor(periods, intra=False):
    """The graph's ROS floor (``bench_graph_floor.py``, with the recorder) at this moment.

    ``intra``: its messages through ``trt_common.intra_process``, as ``trt fly``'s default.
    """
    return _graph_floor().run(periods, recorder=True, intra=intra)


def bench_ring(cycles=20000):
    """The reference ring of three empty-message nodes (``bench_graph_floor``)."""
    return _graph_floor().run_ring(cycles)


def _graph_floor():
    """The ``bench_graph_floor`` module beside this file."""
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
    import bench_graph_floor

    return bench_graph_floor


def bench_processes(sim_s):
    """``--processes``: loop factor from two flights of different length (see module doc)."""
    from trt_bringup import fly

    walls = {}
    short = max(2.0, sim_s / 4)
    for dur in (short, sim_s):
        with _out_dir() as out:
            t0 = time.monotonic()
            s = fly.fly('hover', out_dir=out, duration=dur, processes=True)
            walls[dur] = (s['sim_time_s'], time.monotonic() - t0)
    (s1, w1), (s2, w2) = walls[short], walls[sim_s]
    return {'sim_s': [s1, s2], 'wall_s': [w1, w2],
            'loop_realtime_factor': (s2 - s1) / (w2 - w1) if w2 > w1 else None,
            'whole_run_realtime_factor': s2 / w2}


class _Probe:
    """Wall-clock timestamps of the plant node's periods, IMU publishes and received commands."""

    def __init__(self):
        self.imu_wall = {}        # IMU stamp [ns] -> wall [ns] when published (first time)
        self.cmd_wall = {}        # command stamp [ns] -> wall [ns] when received (first time)
        self.period_wall = []     # wall [ns] of every period advance
        self.plant = None

    def install(self):
        """Wrap PlantNode and PlantSchedule methods (this process only); returns an undo."""
        from trt_sim.conversions import actuator_command_to_u
        from trt_sim.plant_node import PlantNode
        from trt_sim.plant_schedule import PlantSchedule

        probe = self
        orig_init, orig_cmd, orig_send = (PlantNode.__init__, PlantNode._on_command,
                                          PlantNode._send)
        orig_adv = PlantSchedule._advance
        now = time.monotonic_ns

        def init(self, *a, **k):
            orig_init(self, *a, **k)
            probe.plant = self

        def on_command(self, msg):
            probe.cmd_wall.setdefault(actuator_command_to_u(msg)[2], now())
            return orig_cmd(self, msg)

        def advance(self):
            probe.period_wall.append(now())
            return orig_adv(self)

        def send(self, out):
            if any(stream == 'imu' for stream, _data in out):
                probe.imu_wall.setdefault(self.core.time_ns, now())   # (its first publish)
            return orig_send(self, out)

        PlantNode.__init__, PlantNode._on_command, PlantNode._send = init, on_command, send
        PlantSchedule._advance = advance

        def undo():
            PlantNode.__init__, PlantNode._on_command, PlantNode._send = (orig_init, orig_cmd,
                                                                          orig_send)
            PlantSchedule._advance = orig_adv
        return undo


def _pct(values, q):
    return float(np.percentile(values, q)) if len(values) else None


def bench_realtime(sim_s):
    """``--realtime`` at 300 Hz: IMU -> command latency and period jitter (composed)."""
    from trt_bringup import fly

    probe = _Probe()
    undo = probe.install()
    try:
        with _out_dir() as out:
            fly.fly('hover', out_dir=out, duration=sim_s, realtime=True)
    finally:
        undo()
    lat = np.array([(probe.cmd_wall[t] - w) * 1e-6 for t, w in probe.imu_wall.items()
                    if t in probe.cmd_wall and probe.cmd_wall[t] >= w])
    missed = sum(1 for t in probe.imu_wall if t not in probe.cmd_wall)
    period = np.diff(np.array(probe.period_wall, dtype=np.int64)) * 1e-6   # ms
    dev = period - PERIOD_NS * 1e-6
    return {'sim_s': sim_s, 'samples': int(len(lat)), 'unanswered_samples': int(missed),
            'latency_ms': {'p50': _pct(lat, 50), 'p99': _pct(lat, 99),
                           'max': float(lat.max()) if len(lat) else None},
            'period_ms': {'mean': float(period.mean()), 'std': float(period.std()),
                          'max_abs_deviation': float(np.abs(dev).max()),
                          'p99_abs_deviation': _pct(np.abs(dev), 99)}}


def bench_breakdown(sim_s):
    """Wall time per period in each callback and publish of a composed lockstep flight."""
    import collections

    import rclpy.node
    import rclpy.publisher

    from trt_bringup import fly

    spent, calls = collections.Counter(), collections.Counter()
    clock = time.perf_counter_ns

    def timed(name, fn):
        def call(*a, **k):
            t = clock()
            try:
                return fn(*a, **k)
            finally:
                spent[name] += clock() - t
                calls[name] += 1
        return call

    node_cls, pub_cls = rclpy.node.Node, rclpy.publisher.Publisher
    orig = (node_cls.create_subscription, node_cls.create_timer, pub_cls.publish)

    def create_subscription(self, msg_type, topic, callback, *a, **k):
        return orig[0](self, msg_type, topic, timed(f'{self.get_name()}:{topic}', callback),
                       *a, **k)

    def create_timer(self, period, callback, *a, **k):
        return orig[1](self, period, timed(f'{self.get_name()}:timer {period:g} s', callback),
                       *a, **k)

    def publish(self, msg):
        return timed(f'publish {self.topic_name}', orig[2])(self, msg)

    node_cls.create_subscription, node_cls.create_timer = create_subscription, create_timer
    pub_cls.publish = publish
    try:
        with _out_dir() as out:
            s = fly.fly('hover', out_dir=out, duration=sim_s)
    finally:
        node_cls.create_subscription, node_cls.create_timer, pub_cls.publish = orig
    periods = s['run']['periods']
    rows = sorted(spent.items(), key=lambda kv: -kv[1])
    callbacks = sum(v for k, v in spent.items() if not k.startswith('publish '))
    return {'sim_s': sim_s, 'periods': periods,
            'cpu_us_per_period': s['run']['loop_cpu_s'] / periods * 1e6,
            'callbacks_us_per_period': callbacks / periods * 1e-3,
            'us_per_period': {k: v / periods * 1e-3 for k, v in rows},
            'calls_per_period': {k: calls[k] / periods for k, _v in rows}}


def _rss_mb():
    for line in pathlib.Path('/proc/self/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return float('nan')


def bench_memory(minutes):
    """RSS during a long composed lockstep hover (``minutes`` of sim time)."""
    from trt_bringup import fly
    from trt_sim.plant_node import PlantNode

    plants = []               # the flight's plant node (only captured: no per-period probe)
    orig_init = PlantNode.__init__

    def init(self, *a, **k):
        orig_init(self, *a, **k)
        plants.append(self)

    PlantNode.__init__ = init

    def undo():
        PlantNode.__init__ = orig_init

    samples = []              # (sim s, rss MB) while the sim clock moves (not the output files)
    stop = threading.Event()

    def sample():
        while not stop.wait(1.0):
            if plants and plants[0].core.k > 0:
                t = plants[0].core.time_ns * 1e-9
                if not samples or t > samples[-1][0]:
                    samples.append((t, _rss_mb()))

    thread = threading.Thread(target=sample, daemon=True)
    thread.start()
    try:
        with _out_dir() as out:
            s = fly.fly('hover', out_dir=out, duration=minutes * 60.0)
            bag_mb = sum(f.stat().st_size for f in (out / 'bag').iterdir()) / 2**20
    finally:
        stop.set()
        thread.join()
        undo()
    data = np.array([x for x in samples if x[0] < minutes * 60.0])
    fit = data[len(data) // 10:]
    slope = (float(np.polyfit(fit[:, 0] / 60.0, fit[:, 1], 1)[0]) if len(fit) >= 3
             else None)
    return {'sim_min': minutes, 'samples': int(len(data)),
            'rss_mb': {'start': float(data[0, 1]), 'end': float(data[-1, 1]),
                       'max': float(data[:, 1].max())},
            'slope_mb_per_sim_min': slope, 'bag_mb': bag_mb,
            'loop_realtime_factor': s['run']['loop_realtime_factor']}


def _fmt(v, digits=2):
    return '-' if v is None else f'{v:.{digits}f}'


def table(res):
    """Markdown table of the results."""
    m = res['machine']
    rows = [f"Machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, rclpy "
            f"{m['rclpy']}, {m['rmw']}. Command: `{m['command']}`", '',
            '| measurement | result |', '|---|---|']
    c = res.get('composed')
    if c:
        rows.append(f"| composed lockstep, hover {c['sim_s']:.0f} s sim: loop real-time factor "
                    f"| {_fmt(c['loop_realtime_factor'])}x ({c['cpu_us_per_period']:.0f} us CPU "
                    f"per 3.33 ms period{_steal(c)}) |")
    g = res.get('ring')
    if g:
        rows.append(f"| the reference: a ring of three empty-message nodes, same executor "
                    f"| {g['cycles_per_s']:,.0f} cycles/s (reference 9,700 here{_steal(g)}) |")
    c = res.get('composed-dds')
    if c:
        rows.append(f"| composed lockstep with `--dds` (every message through the middleware): "
                    f"loop real-time factor | {_fmt(c['loop_realtime_factor'])}x "
                    f"({c['cpu_us_per_period']:.0f} us CPU per period{_steal(c)}) |")
    f = res.get('floor')
    if f:
        rows.append(f"| ROS floor: stand-in nodes, same topics, no work, with the recorder "
                    f"(`bench_graph_floor.py`) | {_fmt(f['realtime_factor'])}x "
                    f"({f['us_per_period']:.0f} us per period{_steal(f)}) |")
    f = res.get('floor-intra')
    if f:
        rows.append(f"| ROS floor as above, over the intra-process delivery of `trt fly` "
                    f"| {_fmt(f['realtime_factor'])}x ({f['us_per_period']:.0f} us per "
                    f"period{_steal(f)}) |")
    p = res.get('processes')
    if p:
        rows.append(f"| `--processes` lockstep: loop real-time factor | "
                    f"{_fmt(p['loop_realtime_factor'])}x (whole run incl. start-up "
                    f"{_fmt(p['whole_run_realtime_factor'])}x{_steal(p)}) |")
    r = res.get('realtime')
    if r:
        la, pe = r['latency_ms'], r['period_ms']
        rows.append(f"| `--realtime` 300 Hz: IMU sample -> actuator command latency | p50 "
                    f"{_fmt(la['p50'], 3)} ms, p99 {_fmt(la['p99'], 3)} ms, max "
                    f"{_fmt(la['max'], 3)} ms ({r['samples']} samples{_steal(r)}) |")
        rows.append(f"| `--realtime` 300 Hz: control period jitter | std "
                    f"{_fmt(pe['std'], 3)} ms, max deviation {_fmt(pe['max_abs_deviation'], 3)}"
                    f" ms (mean period {_fmt(pe['mean'], 3)} ms) |")
    b = res.get('breakdown')
    if b:
        rows.append(f"| breakdown, hover {b['sim_s']:.0f} s: CPU per period | "
                    f"{b['cpu_us_per_period']:.0f} us, of which {b['callbacks_us_per_period']:.0f}"
                    f" us inside callbacks{_steal(b)} |")
        for name, us in list(b['us_per_period'].items())[:14]:
            rows.append(f"| &nbsp; {name} ({b['calls_per_period'][name]:.2f} per period) | "
                        f"{us:.0f} us per period |")
    mem = res.get('memory')
    if mem:
        rss = mem['rss_mb']
        rows.append(f"| memory, {mem['sim_min']:g} min hover (composed): RSS | start "
                    f"{rss['start']:.0f} MB, end {rss['end']:.0f} MB, max {rss['max']:.0f} MB, "
                    f"slope {_fmt(mem['slope_mb_per_sim_min'])} MB/min (bag "
                    f"{mem['bag_mb']:.0f} MB on disk{_steal(mem)}) |")
    return '\n'.join(rows)


def main(argv=None):
    """Run the selected measurements; print the table or one JSON object."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--sim-s', type=float, default=20.0,
                    help='sim seconds of the lockstep flights (default 20)')
    ap.add_argument('--realtime-s', type=float, default=20.0,
                    help='seconds of the --realtime flight (default 20)')
    ap.add_argument('--minutes', type=float, default=10.0,
                    help='sim minutes of the memory flight (default 10)')
    ap.add_argument('--skip', default='',
                    help='comma list of ' + ','.join(MEASUREMENTS))
    ap.add_argument('--breakdown', action='store_true',
                    help='also time every callback and publish of a composed flight')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    args = ap.parse_args(argv)
    skip = {s.strip() for s in args.skip.split(',') if s.strip()}
    unknown = skip - set(MEASUREMENTS)
    if unknown:
        ap.error(f'--skip: unknown {sorted(unknown)}')
    res = {'machine': machine()}
    if 'composed' not in skip:
        res['composed'] = _with_steal(bench_composed, args.sim_s)
    if 'ring' not in skip:
        res['ring'] = _with_steal(bench_ring)
    if 'composed-dds' not in skip:
        res['composed-dds'] = _with_steal(bench_composed, args.sim_s, True)
    if 'floor' not in skip:
        res['floor'] = _with_steal(bench_floor, int(round(args.sim_s * 300)))
    if 'floor-intra' not in skip:
        res['floor-intra'] = _with_steal(bench_floor, int(round(args.sim_s * 300)), True)
    if 'processes' not in skip:
        res['processes'] = _with_steal(bench_processes, args.sim_s)
    if 'realtime' not in skip:
        res['realtime'] = _with_steal(bench_realtime, args.realtime_s)
    if 'memory' not in skip:
        res['memory'] = _with_steal(bench_memory, args.minutes)
    if args.breakdown:
        res['breakdown'] = _with_steal(bench_breakdown, args.sim_s)
    print(json.dumps(res, indent=2) if args.json else table(res))
    return 0


if __name__ == '__main__':
    sys.exit(main())
