"""Plots (Agg) are written and non-empty, with and without ground truth."""
import pathlib
import sys

import pytest

from trt_bringup import bagio, plotting

sys.path.insert(0, str(pathlib.Path(__file__).parent))  # the synthetic helper
from synthetic import write_bag


def test_plots_with_ground_truth(tmp_path):
    write_bag(tmp_path / 'bag', duration=2.0)
    paths = plotting.plot_all(bagio.read_bag(tmp_path / 'bag'), tmp_path / 'plots', 'test')
    assert sorted(p.name for p in paths) == ['flight.png', 'path3d.png']
    for p in paths:
        assert p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and p.stat().st_size > 10_000


def test_plots_without_ground_truth(tmp_path):
    write_bag(tmp_path / 'bag', duration=1.0, ground_truth=False)
    paths = plotting.plot_all(bagio.read_bag(tmp_path / 'bag'), tmp_path / 'plots')
    assert [p.name for p in paths] == ['flight.png']
    assert paths[0].stat().st_size > 10_000


def test_nothing_to_plot(tmp_path):
    assert plotting.plot_all({}, tmp_path / 'plots') == []


def test_estimate_minus_truth_panels(tmp_path):
    """With ground truth and an estimate: the estimate-minus-truth panels.

    The attitude error panel, and the velocity one when the estimate has a velocity; gaps
    (NaN) where the estimate was invalid.
    """
    import numpy as np

    write_bag(tmp_path / 'a', duration=1.0)
    assert [p[0] for p in plotting._estimation_panels(bagio.read_bag(tmp_path / 'a'))] == [
        'Estimate minus truth: attitude']
    write_bag(tmp_path / 'b', duration=1.0, attitude_error=(0.01, 0.0, 0.0),
              velocity_error=(0.1, 0.0, 0.0), invalid_every=5)
    panels = plotting._estimation_panels(bagio.read_bag(tmp_path / 'b'))
    assert len(panels) == 2
    roll = panels[0][2][0]
    assert np.nanmax(roll) == np.nanmin(roll) and np.isnan(roll).sum() > 0
    assert np.nanmax(roll) == pytest.approx(np.degrees(0.01))
    assert plotting.plot_flight(bagio.read_bag(tmp_path / 'b'), tmp_path / 'plots').exists()


def test_report_panels_decimation_and_sensor_mode(tmp_path):
    """The report's panels from a synthetic bag; min-max decimation keeps extremes in order."""
    import numpy as np

    from trt_bringup import report

    t = np.linspace(0.0, 100.0, 100_001)
    y = np.sin(t)
    y[12_345] = 50.0                                  # a spike every-n-th sampling would lose
    td, yd = report.decimate(t, y)
    assert len(td) <= report.MAX_POINTS and np.all(np.diff(td) >= 0)
    assert yd.max() == 50.0 and yd.min() == pytest.approx(-1.0, abs=1e-6)
    assert report.decimate(t[:10], y[:10])[1].tolist() == y[:10].tolist()   # short: as is
    write_bag(tmp_path / 'bag', duration=2.0)
    series = bagio.read_bag(tmp_path / 'bag')
    titles = [p.title for p in report.panels(series)]
    assert titles[0].startswith('Attitude') and any('commanded' in x for x in titles)
    assert report.sensor_mode(series) == 'estimator'   # (no /trt/imu in the synthetic bag)
    page = report.write_report(series, tmp_path / 'out', 'synthetic', {'bag': 'x'})
    text = page.read_text()
    assert 'Bokeh' in text and '<script type="text/javascript" src=' not in text
    assert report.write_report({}, tmp_path / 'none') is None


def test_flight_png_legends_beside_the_data_styles_title_and_tilt(tmp_path, monkeypatch):
    """flight.png: legends, trace styles, title and the tilt-setpoint panel.

    Legends right of their axes, F1..F3 in three line styles, the mode in the title, and a
    tilt-setpoint panel once the run commands a forward tilt.
    """
    figs = []
    monkeypatch.setattr(plotting.plt, 'close', figs.append)
    write_bag(tmp_path / 'bag', duration=2.0)
    series = bagio.read_bag(tmp_path / 'bag')
    series['/trt/setpoint'].fields['forward'] = series['/trt/setpoint']['forward'] + 0.05
    plotting.plot_flight(series, tmp_path / 'out', 'run', 'ideal sensors')
    (fig,) = figs
    fig.canvas.draw()
    axes = fig.get_axes()
    assert fig._suptitle.get_text() == 'run (ideal sensors)'
    assert [a.get_title(loc='left') for a in axes][-1] == 'Tilt setpoint'
    for ax in axes:
        legend = ax.get_legend()
        assert legend.get_window_extent().x0 >= ax.get_window_extent().x1, ax.get_title('left')
    thrust = next(a for a in axes if a.get_title(loc='left').startswith('Motor thrust'))
    assert len({line.get_linestyle() for line in thrust.get_lines()}) == 3


def test_hil_panels_draw_every_numeric_field_of_link_stats_and_fc_timing():
    """A HIL bag's link statistics and firmware timing: one trace per numeric field."""
    import numpy as np

    from trt_bringup import report

    t = np.arange(5.0)

    def series(topic, fields):
        return bagio.Series(topic, 'x/msg/Y', t, t, fields)

    stats = series(report.LINK_STATS, {'crc_errors': np.zeros(5, np.uint32),
                                       'rx_bytes_per_s': np.linspace(0, 1, 5),
                                       'header.stamp.sec': np.zeros(5, np.int32),
                                       'port': np.array(['a'] * 5)})
    timing = series(report.FC_TIMING, {'loop_cycles': np.full(5, 41_000, np.uint32)})
    panels = report.hil_panels({report.LINK_STATS: stats, report.FC_TIMING: timing})
    assert [p.title for p in panels] == ['Link statistics (/trt/link_stats)',
                                         'Firmware timing (/trt/fc/timing)']
    assert [[tr[0] for tr in p.traces] for p in panels] == [
        ['crc_errors', 'rx_bytes_per_s'], ['loop_cycles']]
    assert report.hil_panels({}) == []
    assert report.hil_panels({report.FC_TIMING: series(report.FC_TIMING, {})}) == []
