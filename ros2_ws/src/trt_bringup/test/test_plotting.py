"""Plots (Agg) are written and non-empty, with and without ground truth."""
import pathlib
import sys

import pytest

from trt_bringup import bagio, plotting

sys.path.insert(0, str(pathlib.Path(__file__).parent))  # the synthetic helper
from synthetic import write_bag  # noqa: E402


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
