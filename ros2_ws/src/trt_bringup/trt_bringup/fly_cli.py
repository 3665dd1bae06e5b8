"""``trt fly SCENARIO``: the main job, the whole graph in simulation (see ``trt_bringup.fly``)."""

from __future__ import annotations

import pathlib
from typing import TYPE_CHECKING, Any

from trt_bringup import fly as fly_mod
from trt_bringup.checks import parse_check
from trt_bringup.cli import CommandFailed, Report

if TYPE_CHECKING:
    import argparse
    from argparse import Namespace


def _parse_kill(text: str | None) -> tuple[str, float] | None:
    """``estimator@5.0`` -> ``('estimator', 5.0)``."""
    if text is None:
        return None
    name, sep, t = text.partition('@')
    if not sep or name not in fly_mod.NODES:
        raise ValueError(f'--kill: expected NODE@SIM_SECONDS with NODE in {fly_mod.NODES}, '
                         f'got {text!r}')
    try:
        return name, float(t)
    except ValueError:
        raise ValueError(f'--kill: {t!r} is not a number of seconds') from None


def _fly(args: Namespace) -> Report:
    """Run ``trt fly``; the metrics table unless ``--json`` (see :func:`report`)."""
    try:
        summary = fly_mod.fly(
            args.scenario, out_dir=args.out, seed=args.seed, ideal_sensors=args.ideal_sensors,
            realtime=args.realtime, processes=args.processes,
            effects=fly_mod.parse_effects(args.effects), progress=not args.json,
            kill=_parse_kill(args.kill), duration=args.duration, dds=args.dds,
            faults=args.fault, estimator=args.estimator,
            checks=dict(parse_check(c) for c in args.check))
    except RuntimeError as exc:   # a node process did not start, a write failed (fly.RunFailed)
        raise CommandFailed(exc) from None
    return report(summary, render_table(summary))


def report(summary: dict[str, Any], text: str) -> Report:
    """The :class:`~trt_bringup.cli.Report` of a run (shared with ``trt hil``).

    Its warnings are the summary's; the exit status is 1 (after the outputs are written and
    printed) when the run is not complete.
    """
    return Report(summary, text, tuple(summary['warnings']), 0 if summary['complete'] else 1)


def render_table(summary: dict[str, Any]) -> str:
    """A short table of the run's metrics for the terminal."""
    m = summary['metrics']
    rows = [('scenario', summary['scenario']), ('output', summary['out_dir']),
            ('sim / wall time', f"{summary['sim_time_s']:.2f} s / {summary['wall_time_s']:.2f} s"
                                f" (x{summary['realtime_factor']:.2f} real time)")]
    for key in ('peak_roll_deg', 'peak_pitch_deg', 'final_yaw_change_deg', 'displacement_m',
                'max_tilt_deg', 'max_thrust_n', 'saturation_time_s'):
        if key in m:
            v = m[key]
            if isinstance(v, dict):
                v = ', '.join(f'{k} {x:.3g}' for k, x in v.items() if isinstance(x, (int, float)))
            elif isinstance(v, float):
                v = f'{v:.3f}'
            rows.append((key, v))
    c = m.get('controller')
    if c:
        rows.append(('controller', _controller_text(c)))
    n = len(summary.get('warnings') or ())
    if n:
        rows.append(('complete', f"no: {n} warning{'s' if n > 1 else ''} (on stderr and in "
                                 'summary.json)'))
    width = max(len(k) for k, _ in rows)
    return '\n'.join(f'{k:<{width}}  {v}' for k, v in rows)


def _controller_text(c: dict[str, Any]) -> str:
    """The controller's line: its final mode, the start-up phase, failsafes in flight."""
    text = f"{c['final_mode']} at the end"
    startup = c.get('startup')
    if startup and startup.get('ended'):
        text += (f"; start-up {startup['duration_s']:.2f} s in {', '.join(startup['modes'])} "
                 '(until the first attitude)')
    elif startup:
        text += f"; never active ({startup['duration_s']:.2f} s in {', '.join(startup['modes'])})"
    entries = c['failsafe_entries_t_s']
    if entries:
        flight = (c.get('in_flight') or {}).get('failsafe_s', c['failsafe_s'])
        text += ('; failsafe in flight from t = ' + ', '.join(f'{t:.3f}' for t in entries[:5])
                 + f' s ({flight:.2f} s in failsafe in flight)')
    return text


def add_scenario_args(p: argparse.ArgumentParser) -> None:
    """Add the arguments ``trt fly`` and ``trt hil`` share (scenario, out, seed, effects, ...)."""
    p.add_argument('scenario', help='built-in scenario name or YAML file')
    p.add_argument('--out', type=pathlib.Path, default=None,
                   help='output directory (default runs/<scenario>-<time>)')
    p.add_argument('--seed', type=int, default=0, help='sensor noise seed (default 0)')
    p.add_argument('--effects', default=None,
                   help='comma list of plant effects to enable, or none (default: sim.yaml, '
                        'rotor_drag); with --ideal-sensors, none flies the thesis model')
    p.add_argument('--duration', type=float, default=None,
                   help='override the scenario duration [s]')


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``trt fly``."""
    p = subparsers.add_parser(
        'fly', help='fly a scenario through the ROS graph (bag, CSV, plots, summary)',
        description='Fly the simulated TRT: plant, estimator, controller, setpoint mapper, '
                    'scripted pilot and recorder, composed in one process (default) or as '
                    'separate processes. Built-in scenarios: '
                    + ', '.join(fly_mod.scenario_mod.builtin_names()) + ', or a YAML file.')
    add_scenario_args(p)
    p.add_argument('--realtime', action='store_true', help='pace the plant by the wall clock')
    p.add_argument('--ideal-sensors', action='store_true',
                   help='controller on ground truth, no estimator (model checks)')
    p.add_argument('--processes', action='store_true',
                   help='each node its own OS process over DDS (localhost)')
    p.add_argument('--dds', action='store_true',
                   help='composed, but every message through DDS (default: messages between '
                        'the composed nodes skip the middleware while no other process '
                        'listens)')
    p.add_argument('--estimator', choices=fly_mod.ESTIMATORS, default=None,
                   help="the estimator node's filter (default ekf: the thrust-aware, "
                        "drag-aided EKF; ekf_steady: its hover steady-state gain, as the "
                        "firmware flies it; complementary: the thesis firmware's QuatCalc)")
    p.add_argument('--kill', default=None, metavar='NODE@T',
                   help='fault injection (--processes): SIGKILL NODE at sim time T s')
    p.add_argument('--check', action='append', default=[], metavar='NAME=VALUE',
                   help='override a summary check threshold (repeatable), e.g. '
                        'max_attitude_deg=45; the names and defaults are in '
                        'trt_bringup/config/checks.yaml')
    p.add_argument('--fault', action='append', default=[], metavar='TOPIC:KIND@T0-T1',
                   help='fault injection (composed graph): KIND nan, huge, future, past or '
                        'silent on TOPIC (imu, attitude, setpoint, rc, actuator_command, baro, '
                        'mag) for messages stamped T0 to T1 s; repeatable')
    p.set_defaults(func=_fly)
