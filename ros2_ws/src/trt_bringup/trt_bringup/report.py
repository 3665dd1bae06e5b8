"""The flight report: ``report.html``, one self-contained interactive page from a bag.

What PX4's Flight Review gives its users, for a ``trt fly``, ``trt hil`` or ``trt plot`` run:
stacked time plots with linked time axes (zoom or pan one and all follow), each with its
legend beside the data, and a header with the run's title, sensor mode and bag facts. Panels
(each only where the bag has its data, :data:`PANELS`):

- attitude roll, pitch, yaw [deg], truth (or estimate) against the setpoint;
- body rates p, q, r [deg/s] against the yaw-rate setpoint;
- position x, y, z [m] (altitude setpoint while altitude hold is on) and velocity [m/s];
- actuators: thrust [N] and tilt [deg] commanded (``/trt/actuator_command``) against
  delivered (the plant's motor and servo models, ``/trt/ground_truth``);
- estimate against truth: the estimator's attitude error [deg];
- controller mode (disarmed / active / failsafe), saturation per actuator and anti-windup;
- forward and sideways tilt setpoints [rad] (the thesis fig. 6.2 input);
- HIL: link statistics (``/trt/link_stats``) and the firmware's timing (``/trt/fc/timing``),
  every numeric field of each;
- the gyro spectrum: power spectral density of ``/trt/imu`` [(deg/s)^2/Hz], Welch's method.

Library: Bokeh (``bokeh.embed.file_html`` with ``bokeh.resources.INLINE``). Chosen over
Plotly because its figures share one ``Range1d`` object, so linking the time axes of any
number of separate panels (each with its own legend placed outside the plot) is one
argument, and because its inlined JavaScript is about 1.3 MB against plotly.js's 4.6 MB,
which every report carries. INLINE puts BokehJS inside the page: it opens offline, with no
CDN. Panels draw on HTML canvas (no WebGL, which headless and remote browsers often lack).

Decimation for display: a trace of more than :data:`MAX_POINTS` samples is cut into
``MAX_POINTS / 2`` buckets of equal sample count, each drawn by its minimum and its maximum in
time order (min-max decimation: spikes and saturation edges survive, which every-n-th
sampling loses); the bag keeps every sample. A 10-minute flight (180,000 samples per 300 Hz
trace) then carries 4,000 points per trace; ``benchmarks/bench_report.py`` measures the
build time and size.
"""

from __future__ import annotations

import html
import pathlib
from typing import TYPE_CHECKING

import numpy as np

from trt_bringup.bagio import GROUND_TRUTH

if TYPE_CHECKING:
    from bokeh.models.ranges import Range1d
    from bokeh.plotting import figure

    from trt_bringup.bagio import Series

#: Points per trace at most after decimation (module docstring).
MAX_POINTS = 4000
COLOURS = ('#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b')
ATTITUDE, ACTUATOR, SETPOINT, STATUS, IMU = ('/trt/attitude', '/trt/actuator_command',
                                             '/trt/setpoint', '/trt/controller_status',
                                             '/trt/imu')
LINK_STATS, FC_TIMING = '/trt/link_stats', '/trt/fc/timing'
#: The topics the report reads (besides ground truth); ``trt plot`` decodes these.
TOPICS = (ATTITUDE, ACTUATOR, SETPOINT, STATUS, IMU, LINK_STATS, FC_TIMING)
MODES = ('disarmed', 'active', 'failsafe')


def decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple:
    """Min-max decimation of ``y(t)`` to at most ``max_points`` points (module docstring).

    Returns ``(t, y)`` unchanged if short enough; else per bucket the samples of its minimum
    and maximum, in time order. NaNs are ignored within a bucket (all NaN: the bucket's
    first sample).
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    n = len(y)
    if n <= max_points:
        return t, y
    buckets = max(1, max_points // 2)
    edges = np.linspace(0, n, buckets + 1).astype(int)
    width = int(np.max(np.diff(edges)))
    idx = edges[:-1, None] + np.arange(width)[None, :]
    valid = idx < edges[1:, None]
    idx = np.minimum(idx, n - 1)
    vals = y[idx]
    lo = np.where(valid & ~np.isnan(vals), vals, np.inf)
    hi = np.where(valid & ~np.isnan(vals), vals, -np.inf)
    i_lo = idx[np.arange(buckets), np.argmin(lo, axis=1)]
    i_hi = idx[np.arange(buckets), np.argmax(hi, axis=1)]
    keep = np.sort(np.stack([i_lo, i_hi], axis=1), axis=1).ravel()
    return t[keep], y[keep]


class Panel:
    """One time panel: traces ``(label, t, y, style)``; style 'line', 'dash' or 'step'."""

    def __init__(self, title: str, ylabel: str, x_axis: str = 'time') -> None:
        self.title, self.ylabel, self.x_axis = title, ylabel, x_axis
        self.traces = []

    def add(self, label: str, t: np.ndarray, y: np.ndarray, style: str = 'line',
            colour: str | None = None) -> Panel:
        """Add a trace (skipped if it has no samples)."""
        if t is not None and len(t):
            self.traces.append((label, np.asarray(t, float), np.asarray(y, float), style,
                                colour or COLOURS[len(self.traces) % len(COLOURS)]))
        return self


def _get(series: dict, topic: str) -> Series | None:
    s = series.get(topic)
    return s if s is not None and len(s) > 1 else None


def _truth_or_estimate(series: dict) -> tuple:
    gt = _get(series, GROUND_TRUTH)
    if gt is not None and 'euler.x' in gt:
        return gt, 'truth'
    att = _get(series, ATTITUDE)
    if att is not None and 'euler.x' in att:
        return att, 'estimate'
    return None, ''


def attitude_panel(series: dict) -> list:
    """Roll, pitch, yaw [deg] against the roll and pitch setpoints."""
    src, what = _truth_or_estimate(series)
    if src is None:
        return []
    p = Panel(f'Attitude ({what}) and setpoint', 'angle [deg]')
    for i, (axis, name) in enumerate(zip('xyz', ('roll', 'pitch', 'yaw'))):
        p.add(name, src.t, np.degrees(np.unwrap(src[f'euler.{axis}'])), colour=COLOURS[i])
    sp = _get(series, SETPOINT)
    if sp is not None:
        for i, name in enumerate(('roll', 'pitch')):
            if name in sp:
                p.add(f'{name} setpoint', sp.t, np.degrees(sp[name]), 'step', COLOURS[i])
    return [p]


def rate_panel(series: dict) -> list:
    """Body rates p, q, r [deg/s] (truth and estimate) against the yaw-rate setpoint."""
    p = Panel('Body rates and yaw-rate setpoint', 'rate [deg/s]')
    for topic, what, style in ((GROUND_TRUTH, 'truth', 'line'), (ATTITUDE, 'estimate', 'dash')):
        s = _get(series, topic)
        if s is not None and 'angular_velocity.x' in s:
            for i, axis in enumerate('pqr'):
                p.add(f'{axis} ({what})', s.t, np.degrees(s[f'angular_velocity.{"xyz"[i]}']),
                      style, COLOURS[i])
    sp = _get(series, SETPOINT)
    if sp is not None and 'yaw_rate' in sp:
        p.add('r setpoint (yaw rate)', sp.t, np.degrees(sp['yaw_rate']), 'step', COLOURS[3])
    return [p] if p.traces else []


def position_panels(series: dict) -> list:
    """Position [m] (with the altitude setpoint under hold) and velocity [m/s], world frame."""
    gt = _get(series, GROUND_TRUTH)
    if gt is None or 'position.x' not in gt:
        return []
    pos = Panel('Position (world, z up)', 'position [m]')
    for i, axis in enumerate('xyz'):
        pos.add(axis, gt.t, gt[f'position.{axis}'], colour=COLOURS[i])
    sp = _get(series, SETPOINT)
    if sp is not None and 'altitude' in sp and 'altitude_hold' in sp:
        alt = np.where(np.asarray(sp['altitude_hold'], bool), sp['altitude'], np.nan)
        if np.any(np.isfinite(alt)):
            pos.add('altitude setpoint', sp.t, alt, 'step', COLOURS[2])
    vel = Panel('Velocity (world)', 'velocity [m/s]')
    for i, axis in enumerate('xyz'):
        vel.add(f'v{axis}', gt.t, gt[f'velocity.{axis}'], colour=COLOURS[i])
    return [pos, vel]


def actuator_panels(series: dict) -> list:
    """Thrust [N] and tilt [deg]: commanded against delivered, per motor."""
    cmd, gt = _get(series, ACTUATOR), _get(series, GROUND_TRUTH)
    out = []
    for key, title, unit, scale in (('thrust', 'Motor thrust: commanded and delivered',
                                     'thrust [N]', 1.0),
                                    ('tilt', 'Motor tilt: commanded and delivered',
                                     'tilt [deg]', 180.0 / np.pi)):
        p = Panel(title, unit)
        for src, what, style in ((cmd, 'cmd', 'dash'), (gt, 'delivered', 'line')):
            if src is not None and key in src:
                v = np.asarray(src[key], float) * scale
                for i in range(v.shape[1]):
                    p.add(f'{"F" if key == "thrust" else "a"}{i + 1} {what}', src.t, v[:, i],
                          style, COLOURS[i])
        if p.traces:
            out.append(p)
    return out


def estimate_panel(series: dict) -> list[Panel]:
    """The estimator's attitude error [deg]: estimate minus truth (truth at the estimate's t)."""
    att, gt = _get(series, ATTITUDE), _get(series, GROUND_TRUTH)
    if att is None or gt is None or 'euler.x' not in att or 'euler.x' not in gt:
        return []
    p = Panel('Estimate minus truth (attitude)', 'error [deg]')
    order = np.argsort(gt.t, kind='stable')
    for i, (axis, name) in enumerate(zip('xyz', ('roll', 'pitch', 'yaw'))):
        truth = np.interp(att.t, gt.t[order], np.unwrap(gt[f'euler.{axis}'][order]))
        err = np.angle(np.exp(1j * (np.asarray(att[f'euler.{axis}'], float) - truth)))
        p.add(f'{name} error', att.t, np.degrees(err), colour=COLOURS[i])
    return [p]


def controller_panel(series: dict) -> list:
    """Controller mode (0 disarmed, 1 active, 2 failsafe), saturation and anti-windup."""
    st = _get(series, STATUS)
    if st is None or 'mode' not in st:
        return []
    p = Panel('Controller: mode (0 disarmed, 1 active, 2 failsafe) and saturation', 'state')
    p.add('mode', st.t, st['mode'], 'step', COLOURS[3])
    if 'saturated' in st:
        sat = np.asarray(st['saturated'], float)
        names = ('F1', 'F2', 'F3', 'a1', 'a2', 'a3')
        for i in range(sat.shape[1]):
            # each actuator's flag drawn on its own level: 3 + 0.25 i when saturated
            p.add(f'{names[i]} saturated', st.t, np.where(sat[:, i] > 0, 3.0 + 0.25 * i,
                                                            np.nan), 'step', COLOURS[i])
    if 'anti_windup_active' in st:
        p.add('anti-windup', st.t, np.where(np.asarray(st['anti_windup_active'], bool), 4.75,
                                            np.nan), 'step', '#7f7f7f')
    return [p]


def tilt_setpoint_panel(series: dict) -> list:
    """Forward and sideways tilt setpoints [rad] (thesis fig. 6.2's input), when not all zero."""
    sp = _get(series, SETPOINT)
    if sp is None or 'forward' not in sp:
        return []
    if not (np.any(sp['forward']) or np.any(sp['sideways'])):
        return []
    p = Panel('Tilt setpoints (forward, sideways)', 'tilt [rad]')
    p.add('forward', sp.t, sp['forward'], 'step', COLOURS[0])
    p.add('sideways', sp.t, sp['sideways'], 'step', COLOURS[1])
    return [p]


def hil_panels(series: dict) -> list:
    """Every numeric field of the link statistics and of the firmware's timing (HIL bags)."""
    out = []
    for topic, title in ((LINK_STATS, 'Link statistics'), (FC_TIMING, 'Firmware timing')):
        s = _get(series, topic)
        if s is None:
            continue
        p = Panel(f'{title} ({topic})', 'value')
        for key in sorted(s.fields):
            v = np.asarray(s[key])
            if key.startswith('header.') or v.ndim != 1 or v.dtype.kind not in 'biuf':
                continue
            p.add(key, s.t, v.astype(float))
        if p.traces:
            out.append(p)
    return out


def gyro_spectrum_panel(series: dict) -> list[Panel]:
    """PSD of the gyro (``/trt/imu``) per axis [(deg/s)^2/Hz] against frequency [Hz]."""
    imu = _get(series, IMU)
    if imu is None or 'angular_velocity.x' not in imu or len(imu) < 64:
        return []
    from scipy.signal import welch

    dt = np.median(np.diff(imu.t))
    if not dt > 0:
        return []
    p = Panel('Gyro spectrum (/trt/imu, Welch)', 'PSD [(deg/s)^2/Hz] (log10)', x_axis='freq')
    for i, axis in enumerate('xyz'):
        f, pxx = welch(np.degrees(imu[f'angular_velocity.{axis}']), fs=1.0 / dt,
                       nperseg=min(1024, len(imu)))
        p.add(f'gyro {axis}', f, np.log10(np.maximum(pxx, 1e-12)), colour=COLOURS[i])
    return [p]


#: Panel builders, in page order: ``f(series) -> [Panel]``.
PANELS = [attitude_panel, rate_panel, position_panels, actuator_panels, estimate_panel,
          controller_panel, tilt_setpoint_panel, hil_panels, gyro_spectrum_panel]


def panels(series: dict, builders: dict | None = None) -> list:
    """Every panel the bag's data supports, in :data:`PANELS` order.

    ``builders``: ``{builder: replacement}``, a replacement being a function of no argument
    that returns the panels (``plot_cli.make_outputs`` gives the two that need every sample
    from :mod:`trt_bringup.streamed_panels`, and ``series`` is then a bounded picture of
    the bag, :class:`trt_bringup.envelope.BoundedSeries`).
    """
    builders = builders or {}
    return [p for build in PANELS
            for p in (builders[build]() if build in builders else build(series))]


def _figure(panel: Panel, x_range: Range1d, width: int) -> figure:
    from bokeh.models import Legend, LegendItem
    from bokeh.plotting import figure

    kw = {'x_range': x_range} if panel.x_axis == 'time' else {}
    fig = figure(title=panel.title, height=260, width=width, sizing_mode='stretch_width',
                 tools='xpan,xwheel_zoom,box_zoom,reset,save,hover', active_scroll='xwheel_zoom',
                 x_axis_label='time [s]' if panel.x_axis == 'time' else 'frequency [Hz]',
                 y_axis_label=panel.ylabel, output_backend='canvas', **kw)
    items = []
    for label, t, y, style, colour in panel.traces:
        t, y = decimate(t, y)
        if style == 'step':
            r = fig.step(t, y, mode='after', line_color=colour, line_width=1.2,
                         line_dash='dashed')
        else:
            r = fig.line(t, y, line_color=colour, line_width=1.4 if style == 'line' else 1.1,
                         line_dash='solid' if style == 'line' else 'dashed')
        items.append(LegendItem(label=label, renderers=[r]))
    legend = Legend(items=items, click_policy='hide', label_text_font_size='8pt',
                    spacing=0, padding=4)
    fig.add_layout(legend, 'right')            # beside the data, never over it
    return fig


def build_html(series: dict, title: str = '', facts: dict[str, str] | None = None,
               found: list | None = None) -> str:
    """The report page (HTML text) for ``series`` (``bagio.read_bag`` output).

    ``facts``: ``{label: text}`` shown in the header (sensor mode, bag, counts, ...);
    ``found``: the panels, if already built (:func:`panels`). ``ValueError`` if the bag has
    nothing to plot.
    """
    from bokeh.embed import file_html
    from bokeh.layouts import column
    from bokeh.models import Div, Range1d
    from bokeh.resources import INLINE

    found = panels(series) if found is None else found
    if not found:
        raise ValueError('nothing to plot in the bag')
    starts = [p.traces[0][1][0] for p in found if p.x_axis == 'time']
    ends = [p.traces[0][1][-1] for p in found if p.x_axis == 'time']
    x_range = Range1d(min(starts, default=0.0), max(ends, default=1.0))
    head = f'<h2 style="margin:4px 0">{html.escape(title or "Flight report")}</h2>'
    if facts:
        head += '<table style="font-size:90%">' + ''.join(
            f'<tr><td style="padding-right:12px"><b>{html.escape(str(k))}</b></td>'
            f'<td>{html.escape(str(v))}</td></tr>' for k, v in facts.items()) + '</table>'
    head += ('<p style="font-size:85%;color:#555">Time axes are linked: drag to pan, scroll '
             'to zoom, click a legend entry to hide its trace.</p>')
    layout = column([Div(text=head, sizing_mode='stretch_width')]
                    + [_figure(p, x_range, 1100) for p in found], sizing_mode='stretch_width')
    return file_html(layout, resources=INLINE, title=title or 'Flight report')


def write_report(series: dict, out_dir: pathlib.Path, title: str = '',
                 facts: dict[str, str] | None = None, found: list | None = None) -> pathlib.Path:
    """Write ``out_dir/report.html``; returns its path, or None if there is nothing to plot."""
    try:
        text = build_html(series, title, facts, found)
    except ValueError:
        return None
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / 'report.html'
    path.write_text(text, encoding='utf-8')
    return path


def sensor_mode(series: dict) -> str:
    """How the run sensed its state, from the bag: e.g. ``sensor models, estimator``.

    Ideal sensors publish zero covariances (the truth); the sensor models their noise
    (``/trt/imu``'s gyro covariance). ``/trt/attitude`` present: an estimator ran; absent
    with ground truth: the controller flew on the truth.
    """
    imu = _get(series, IMU)
    parts = []
    if imu is not None and 'angular_velocity_covariance' in imu:
        cov = np.asarray(imu['angular_velocity_covariance'], float)
        parts.append('sensor models (noise, bias)' if np.any(cov > 0) else 'ideal sensors')
    if _get(series, ATTITUDE) is not None:
        parts.append('estimator')
    elif _get(series, GROUND_TRUTH) is not None:
        parts.append('no estimator (attitude from ground truth)')
    return ', '.join(parts)
