"""``trt plot BAG_DIR [--out DIR]``: trajectory.csv, plots, report and metrics from any bag.

Outputs: ``trajectory.csv``, ``plots/flight.png`` and ``plots/path3d.png``
(:mod:`trt_bringup.plotting`) and ``plots/report.html``, the interactive flight report
(:mod:`trt_bringup.report`).

Works on bags from ``trt fly`` and on any rosbag2 MCAP bag with ``/trt/*`` topics (e.g. from the
real flight controller through the bridge): what the bag lacks is skipped, not an error. A bag
whose recorder was killed is repaired first (see :func:`trt_bringup.bag_repair.repair`).
"""

import pathlib

import numpy as np

from trt_bringup import bagio, metrics

#: Topics decoded for the outputs (all topics are still counted): the metrics', the plots' and
#: the report's (:data:`trt_bringup.report.TOPICS`).
PLOT_TOPICS = (bagio.GROUND_TRUTH, '/trt/attitude', '/trt/actuator_command', '/trt/setpoint',
               metrics.CONTROLLER_STATUS, '/trt/imu', '/trt/link_stats', '/trt/fc/timing')


def make_outputs(bag_dir, out_dir, scenario=None, title=''):
    """Write ``trajectory.csv`` and ``plots/*.png`` for ``bag_dir`` into ``out_dir``.

    ``scenario``: optional :class:`~trt_bringup.scenario.Scenario` for per-segment windows and
    the altitude setpoint. Returns ``{'bag', 'files', 'topics': {topic: {'type', 'count'}},
    'metrics', 'repaired', 'end_s', 'late_topics'}`` (``end_s``: the latest time [s] of the
    decoded topics; ``late_topics``: :func:`late_topics`), and ``notes`` on what is missing.
    ``ValueError`` if ``bag_dir`` is missing or not a bag.
    """
    bag_dir = pathlib.Path(bag_dir)
    from trt_bringup.bag_repair import needs_repair
    repaired = bag_dir.is_dir() and any(bag_dir.glob('*.mcap')) and needs_repair(bag_dir)
    info = bagio.bag_info(bag_dir)
    series = bagio.read_bag(bag_dir, topics=PLOT_TOPICS)
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    notes = []
    gt = series.get(bagio.GROUND_TRUTH)
    if gt is not None and len(gt) > 1:
        csv = out_dir / 'trajectory.csv'
        bagio.write_trajectory_csv(gt, csv)
        files.append(str(csv))
    else:
        notes.append('no /trt/ground_truth: trajectory.csv, position panel and 3D path skipped')
    from trt_bringup import plotting, report  # (matplotlib, bokeh: not for every trt command)

    mode = report.sensor_mode(series)
    files += [str(p) for p in plotting.plot_all(series, out_dir / 'plots', title, mode)]
    page = report.write_report(series, out_dir / 'plots', title or bag_dir.name, facts={
        'sensing': mode or 'unknown', 'bag': str(bag_dir),
        'messages': f"{info['message_count']} in {len(info['topics'])} topics",
        'duration': f"{info['duration_s']:.3f} s",
        **({'scenario': scenario.name} if scenario is not None else {})})
    if page is not None:
        files.append(str(page))
    late = late_topics(series)
    if late:
        notes.append('topics that start later than the others (their recorder or publisher '
                     'came late; metrics cover only what was recorded): '
                     + ', '.join(f'{t} at {x:.2f} s' for t, x in late.items()))
    result = {
        'bag': str(bag_dir),
        'end_s': max((float(np.max(s.t)) for s in series.values() if len(s)), default=None),
        'late_topics': late,
        'repaired': bool(repaired),
        'files': files,
        'topics': info['topics'],
        'metrics': metrics.summarize(series, scenario=scenario),
    }
    if notes:
        result['notes'] = notes
    return result


#: A decoded topic whose first message comes this much [s] after the earliest one's is late.
LATE_S = 0.5


def late_topics(series):
    """``{topic: first time [s]}`` of the decoded topics that start :data:`LATE_S` late.

    In a ``trt fly`` or ``sim.launch.py`` bag every topic starts at 0 (the plant is held until
    the recorder hears every node); a graph recorded otherwise (``ros2 bag record`` started
    after the nodes) can lose the first seconds of some topics. Topics published at a rate under
    1 / LATE_S, or only on change, would show up here too; the graph's are all faster.
    """
    first = {t: float(np.min(s.t)) for t, s in series.items() if len(s)}
    if not first:
        return {}
    start = min(first.values())
    return {t: x for t, x in sorted(first.items()) if x - start >= LATE_S}


def _plot(args):
    """Run ``trt plot``."""
    bag = pathlib.Path(args.bag_dir)
    if not bag.exists():
        raise ValueError(f'bag directory {bag} does not exist')
    out = pathlib.Path(args.out) if args.out else bag.resolve().parent
    scenario = None
    if args.scenario:
        from trt_bringup.scenario import load
        scenario = load(args.scenario)
    return make_outputs(bag, out, scenario=scenario, title=args.title or bag.name)


def register(subparsers):
    """Add the ``plot`` sub-command."""
    p = subparsers.add_parser(
        'plot', help='trajectory.csv, fig. 6.1 plots and metrics from a recorded bag')
    p.add_argument('bag_dir', metavar='BAG_DIR', help='rosbag2 directory (MCAP storage)')
    p.add_argument('--out', metavar='DIR',
                   help='output directory (default: the directory containing BAG_DIR, as trt '
                        'fly lays out a run)')
    p.add_argument('--scenario', metavar='NAME_OR_YAML',
                   help='scenario of the run, for per-segment metrics and the altitude setpoint')
    p.add_argument('--title', help='plot title (default: the bag name)')
    p.set_defaults(func=_plot)
