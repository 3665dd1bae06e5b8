"""Flight plots in the layout of thesis fig. 6.1, plus a 3D path (matplotlib, Agg backend).

``flight.png``: four panels stacked over time: position x, y, z [m]; attitude roll, pitch,
yaw [deg] with the roll and pitch setpoints; motor angle a1, a2, a3 [deg]; motor thrust F1, F2,
F3 [N]; and, when the run commands them, the forward and sideways tilt setpoints [rad] (the
input of thesis fig. 6.2); with ground truth and an estimate in the bag, the estimate minus
the truth (attitude [deg], and velocity [m/s] for an estimator that has one; gaps where the
estimate was invalid). Each legend stands beside its panel, outside the data; the three
traces of a panel differ in colour and line style (solid, dashed, dotted: F1 and F2 of a
hover overlap and stay visible). The title names the sensor mode
(:func:`trt_bringup.report.sensor_mode`). The interactive report is
:mod:`trt_bringup.report`. ``path3d.png``: the
ground-truth path in the world frame (z up). From a bag without ground truth (the real flight
controller through the bridge) the panels that have data are drawn (attitude from
``/trt/attitude``, motor angle and thrust from ``/trt/actuator_command``) and the rest is left
out; the 3D path is skipped.
"""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use('Agg')
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt  # backend first
import numpy as np

from trt_bringup.bagio import GROUND_TRUTH, trajectory

if TYPE_CHECKING:
    from matplotlib.axes import Axes

_COLOURS = ('tab:blue', 'tab:orange', 'tab:green')
_STYLES = ('-', '--', ':')


def _panel(ax: Axes, t: np.ndarray, columns: np.ndarray, labels: tuple, ylabel: str) -> None:
    for col, label, colour, style in zip(columns, labels, _COLOURS, _STYLES):
        ax.plot(t, col, label=label, color=colour, linestyle=style,
                linewidth=1.6 if style == ':' else 1.2)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def _legend(ax: Axes) -> None:
    """The panel's legend beside it, right of the axes (never over the data)."""
    ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize='small', borderaxespad=0)


def _panels_from_series(series: dict, traj: np.ndarray | None = None) -> list:
    """List of (title, t, columns, labels, ylabel) for the panels the data supports."""
    panels = []
    gt = series.get(GROUND_TRUTH)
    if traj is None and gt is not None and len(gt) > 1:
        traj = trajectory(gt)
    if traj is not None and len(traj) > 1:
        tr = traj
        t = tr[:, 0]
        panels.append(('Position', t, tr[:, 1:4].T, ('x', 'y', 'z'), 'position [m]'))
        panels.append(('Attitude', t, np.degrees(tr[:, 4:7]).T, ('roll', 'pitch', 'yaw'),
                       'attitude [deg]'))
        panels.append(('Motor angle', t, np.degrees(tr[:, 13:16]).T, ('a1', 'a2', 'a3'),
                       'motor angle [deg]'))
        panels.append(('Motor thrust', t, tr[:, 10:13].T, ('F1', 'F2', 'F3'),
                       'motor thrust [N]'))
        return panels
    att = series.get('/trt/attitude')
    if att is not None and len(att) > 1 and 'euler.x' in att:
        panels.append(('Attitude (estimate)', att.t,
                       [np.degrees(att[f'euler.{a}']) for a in 'xyz'],
                       ('roll', 'pitch', 'yaw'), 'attitude [deg]'))
    cmd = series.get('/trt/actuator_command')
    if cmd is not None and len(cmd) > 1 and 'tilt' in cmd:
        panels.append(('Motor angle (command)', cmd.t, np.degrees(cmd['tilt']).T,
                       ('a1', 'a2', 'a3'), 'motor angle [deg]'))
        panels.append(('Motor thrust (command)', cmd.t, np.asarray(cmd['thrust']).T,
                       ('F1', 'F2', 'F3'), 'motor thrust [N]'))
    return panels


def _tilt_setpoint_panel(series: dict) -> tuple | None:
    """``('Tilt setpoint', ...)`` if the run commands a forward or sideways tilt, else None."""
    sp = series.get('/trt/setpoint')
    if sp is None or len(sp) < 2 or 'forward' not in sp:
        return None
    if not (np.any(sp['forward']) or np.any(sp['sideways'])):
        return None
    return ('Tilt setpoint', sp.t, [sp['forward'], sp['sideways']], ('forward', 'sideways'),
            'tilt setpoint [rad]')


def _estimation_panels(series: dict) -> list:
    """Panels of estimate minus truth (attitude [deg]; velocity [m/s] if estimated), or []."""
    from trt_bringup.metrics import matched_estimate

    matched = matched_estimate(series)
    if matched is None:
        return []
    t, truth, est, valid = matched
    err = (est['euler'] - truth['euler'] + np.pi) % (2 * np.pi) - np.pi
    err[~valid] = np.nan
    panels = [('Estimate minus truth: attitude', t, np.degrees(err).T,
               ('roll', 'pitch', 'yaw'), 'estimation error [deg]')]
    dv = est['velocity'] - truth['velocity']
    if np.isfinite(dv).any():
        dv[~valid] = np.nan
        panels.append(('Estimate minus truth: velocity (world)', t, dv.T, ('x', 'y', 'z'),
                       'estimation error [m/s]'))
    return panels


def _full_title(title: str, mode: str) -> str:
    return f'{title} ({mode})' if title and mode else title or mode


def plot_flight(series: dict, out_dir: pathlib.Path, title: str = '', mode: str = '',
                traj: np.ndarray | None = None) -> pathlib.Path:
    """Write ``flight.png`` (fig. 6.1 layout) into ``out_dir``; returns its path or None.

    ``series``: ``bagio.read_bag`` output (or, for a long flight, its bounded picture,
    :class:`trt_bringup.envelope.BoundedSeries`); ``mode``: the sensor mode, put in the
    title; ``traj``: the ``trajectory.csv`` rows to plot instead of resampling the ground
    truth. None if the bag has nothing to plot.
    """
    panels = _panels_from_series(series, traj)
    if not panels:
        return None
    panels += _estimation_panels(series)
    tilt = _tilt_setpoint_panel(series)
    if tilt is not None:
        panels.append(tilt)
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(10, 2.4 * len(panels) + 0.8),
                             squeeze=False)
    for ax, (name, t, cols, labels, ylabel) in zip(axes[:, 0], panels):
        _panel(ax, t, cols, labels, ylabel)
        ax.set_title(name, fontsize='medium', loc='left')
    sp = series.get('/trt/setpoint')
    if sp is not None and len(sp) > 1 and 'roll' in sp:
        for ax, (name, *_rest) in zip(axes[:, 0], panels):
            if name.startswith('Attitude'):
                ax.step(sp.t, np.degrees(sp['roll']), where='post', color=_COLOURS[0],
                        linestyle='-.', linewidth=0.8, label='roll setpoint')
                ax.step(sp.t, np.degrees(sp['pitch']), where='post', color=_COLOURS[1],
                        linestyle='-.', linewidth=0.8, label='pitch setpoint')
    for ax in axes[:, 0]:
        _legend(ax)
    axes[-1, 0].set_xlabel('time [s]')
    full = _full_title(title, mode)
    if full:
        fig.suptitle(full)
    fig.tight_layout()
    path = out_dir / 'flight.png'
    fig.savefig(path, dpi=110, bbox_inches='tight')
    plt.close(fig)
    return path


def plot_path_3d(series: dict, out_dir: pathlib.Path, title: str = '', mode: str = '',
                 path_rows: np.ndarray | None = None) -> pathlib.Path:
    """Write ``path3d.png`` (ground-truth path, world frame z up); None without ground truth.

    ``path_rows``: ``trajectory.csv`` rows to draw instead of resampling the ground truth.
    """
    gt = series.get(GROUND_TRUTH)
    if path_rows is None and gt is not None and len(gt) > 1:
        path_rows = trajectory(gt)
    if path_rows is None or len(path_rows) < 2:
        return None
    tr = path_rows
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection='3d')
    ax.plot(tr[:, 1], tr[:, 2], tr[:, 3], color='tab:blue', linewidth=1.2, label='path')
    ax.scatter(*tr[0, 1:4], color='tab:green', label='start')
    ax.scatter(*tr[-1, 1:4], color='tab:red', label='end')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_zlabel('z [m]')
    ax.legend(loc='upper left', fontsize='small')
    ax.set_title(_full_title(title, mode) or 'Path (world frame, z up)')
    fig.tight_layout()
    path = out_dir / 'path3d.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_all(series: dict, out_dir: pathlib.Path, title: str = '', mode: str = '',
             traj: np.ndarray | None = None, path_rows: np.ndarray | None = None) -> list:
    """Write every plot the data supports into ``out_dir``; returns the list of paths.

    ``traj``, ``path_rows``: rows for the time panels and the 3D path (see
    :func:`plot_flight`).
    """
    return [p for p in (plot_flight(series, out_dir, title, mode, traj),
                        plot_path_3d(series, out_dir, title, mode, path_rows)) if p is not None]
