"""``trt plot BAG_DIR [--out DIR]``: trajectory.csv, plots, report and metrics from any bag.

Outputs: ``trajectory.csv``, ``plots/flight.png`` and ``plots/path3d.png``
(:mod:`trt_bringup.plotting`) and ``plots/report.html``, the interactive flight report
(:mod:`trt_bringup.report`).

Works on bags from ``trt fly`` and on any rosbag2 MCAP bag with ``/trt/*`` topics (e.g. from the
real flight controller through the bridge): what the bag lacks is skipped, not an error. A bag
whose recorder was killed is repaired first (see :func:`trt_bringup.bag_repair.repair`).
"""

from __future__ import annotations

import pathlib
from typing import TYPE_CHECKING, Any

import numpy as np

from trt_bringup import bagio, metrics

if TYPE_CHECKING:
    import argparse

    from trt_bringup.scenario import Scenario

#: Topics decoded for the outputs (all topics are still counted): the metrics', the plots' and
#: the report's (:data:`trt_bringup.report.TOPICS`).
PLOT_TOPICS = (bagio.GROUND_TRUTH, '/trt/attitude', '/trt/actuator_command', '/trt/setpoint',
               metrics.CONTROLLER_STATUS, '/trt/imu', '/trt/link_stats', '/trt/fc/timing')


def make_outputs(bag_dir: pathlib.Path, out_dir: pathlib.Path, scenario: Scenario | None = None,
                 title: str = '') -> dict[str, Any]:
    """Write ``trajectory.csv``, ``plots/*.png`` and the report for ``bag_dir`` into ``out_dir``.

    ``scenario``: optional :class:`~trt_bringup.scenario.Scenario` for per-segment windows and
    the altitude setpoint. Returns ``{'bag', 'files', 'topics': {topic: {'type', 'count'}},
    'metrics', 'repaired', 'end_s', 'late_topics'}`` (``end_s``: the latest time [s] of the
    decoded topics; ``late_topics``: :func:`late_topics`), and ``notes`` on what is missing.
    ``ValueError`` if ``bag_dir`` is missing or not a bag.

    The bag is read once, as a stream (:func:`bagio.iter_bag`): the CSV is written, the metrics
    (:class:`metrics.FlightMetrics`), the plots' and the report's data (bounded pictures of
    each signal, :mod:`trt_bringup.envelope`; the two report panels that need every sample,
    :mod:`trt_bringup.streamed_panels`) are gathered as the chunks come, so the memory this
    takes does not grow with the flight's length.
    """
    from trt_bringup.bag_repair import needs_repair
    from trt_bringup.envelope import BoundedSeries, Envelope
    from trt_bringup.streamed_panels import EstimateError, GyroSpectrum

    bag_dir = pathlib.Path(bag_dir)
    repaired = bag_dir.is_dir() and any(bag_dir.glob('*.mcap')) and needs_repair(bag_dir)
    info = bagio.bag_info(bag_dir)
    counts = {t: v['count'] for t, v in info['topics'].items()}
    source = 'ground_truth' if counts.get(bagio.GROUND_TRUTH, 0) > 1 else 'estimate'
    flight = metrics.FlightMetrics(
        source, scenario, setpoint='stream' if counts.get(SETPOINT) else scenario)
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    csv = bagio.TrajectoryCsv(out_dir / 'trajectory.csv')
    resampler = bagio.Resampler()
    trajectory = Envelope()                   # the CSV's rows, for flight.png and path3d.png
    bounded = BoundedSeries()                 # every decoded topic, for the plots and report
    error, spectrum = EstimateError(), GyroSpectrum(counts.get(IMU, 0))
    span = {}                                 # topic -> [first, last] time [s]

    def rows(r: int) -> None:
        csv.write(r)
        flight.add_trajectory(r)
        trajectory.add(r)

    try:
        for chunk in bagio.iter_bag(bag_dir, topics=PLOT_TOPICS):
            if len(chunk):
                lo, hi = float(np.min(chunk.t)), float(np.max(chunk.t))
                old = span.setdefault(chunk.topic, [lo, hi])
                span[chunk.topic] = [min(old[0], lo), max(old[1], hi)]
            bounded.add(chunk)
            if chunk.topic == bagio.GROUND_TRUTH:
                error.add_truth(chunk)
                flight.add_truth(chunk)
                if source == 'ground_truth':
                    rows(resampler.add(chunk))
            elif chunk.topic == SETPOINT:
                flight.add_setpoint(chunk)
            elif chunk.topic == ATTITUDE:
                flight.add_attitude(chunk)
                error.add_estimate(chunk)
            elif chunk.topic == COMMAND:
                flight.add_command(chunk)
            elif chunk.topic == metrics.CONTROLLER_STATUS:
                flight.add_status(chunk)
            elif chunk.topic == IMU:
                spectrum.add(chunk)
        if source == 'ground_truth':
            rows(resampler.finish())
    finally:
        csv.close()
    files = []
    notes = []
    if csv.rows:
        files.append(str(csv.path))
    else:
        notes.append('no /trt/ground_truth: trajectory.csv, position panel and 3D path skipped')
    from trt_bringup import plotting, report  # (matplotlib, bokeh: not for every trt command)

    series = bounded.series()
    plot_series = dict(series)
    plot_series.pop(bagio.GROUND_TRUTH, None)     # (drawn from the CSV's rows instead)
    mode = report.sensor_mode(series)
    files += [str(p) for p in plotting.plot_all(
        plot_series, out_dir / 'plots', title, mode, traj=trajectory.rows(),
        path_rows=trajectory.first_rows())]
    found = report.panels(series, builders={report.estimate_panel: error.panels,
                                            report.gyro_spectrum_panel: spectrum.panels})
    page = report.write_report(series, out_dir / 'plots', title or bag_dir.name, facts={
        'sensing': mode or 'unknown', 'bag': str(bag_dir),
        'messages': f"{info['message_count']} in {len(info['topics'])} topics",
        'duration': f"{info['duration_s']:.3f} s",
        **({'scenario': scenario.name} if scenario is not None else {})}, found=found)
    if page is not None:
        files.append(str(page))
    late = late_topics({t: s[0] for t, s in span.items()})
    if late:
        notes.append('topics that start later than the others (their recorder or publisher '
                     'came late; metrics cover only what was recorded): '
                     + ', '.join(f'{t} at {x:.2f} s' for t, x in late.items()))
    result = {
        'bag': str(bag_dir),
        'end_s': max((s[1] for s in span.values()), default=None),
        'late_topics': late,
        'repaired': bool(repaired),
        'files': files,
        'topics': info['topics'],
        'metrics': flight.result(),
    }
    if notes:
        result['notes'] = notes
    return result


SETPOINT, ATTITUDE, COMMAND, IMU = ('/trt/setpoint', '/trt/attitude', '/trt/actuator_command',
                                   '/trt/imu')


#: A decoded topic whose first message comes this much [s] after the earliest one's is late.
LATE_S = 0.5


def late_topics(series: dict[str, float]) -> dict:
    """``{topic: first time [s]}`` of the decoded topics that start :data:`LATE_S` late.

    ``series``: ``{topic: Series}`` (``bagio.read_bag``) or ``{topic: first time [s]}``.
    In a ``trt fly`` or ``sim.launch.py`` bag every topic starts at 0 (the plant is held until
    the recorder hears every node); a graph recorded otherwise (``ros2 bag record`` started
    after the nodes) can lose the first seconds of some topics. Topics published at a rate under
    1 / LATE_S, or only on change, would show up here too; the graph's are all faster.
    """
    first = {t: float(s) if isinstance(s, (int, float)) else float(np.min(s.t))
             for t, s in series.items() if isinstance(s, (int, float)) or len(s)}
    if not first:
        return {}
    start = min(first.values())
    return {t: x for t, x in sorted(first.items()) if x - start >= LATE_S}


def _plot(args: argparse.Namespace) -> dict:
    """Run ``trt plot``."""
    bag = pathlib.Path(args.bag_dir)
    if not bag.exists():
        raise ValueError(f'bag directory {bag} does not exist')
    out = pathlib.Path(args.out) if args.out else bag.resolve().parent
    scenario = None
    if args.scenario:
        from trt_bringup.scenario import load
        scenario = load(args.scenario)
    try:
        return make_outputs(bag, out, scenario=scenario, title=args.title or bag.name)
    except OSError as exc:                      # a full disk, no permission
        from trt_bringup.cli import CommandFailed

        where = f' {exc.filename}' if exc.filename else ''
        raise CommandFailed(f'writing{where} failed: {exc.strerror or exc}') from None


def register(subparsers: argparse._SubParsersAction) -> None:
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
