"""The report's estimate-error and gyro-spectrum panels, streamed, equal the whole-bag ones."""
import itertools

import numpy as np
import pytest

from trt_bringup import report
from trt_bringup.bagio import GROUND_TRUTH, Series
from trt_bringup.streamed_panels import EstimateError, GyroSpectrum


def _series(topic, t, **fields):
    return Series(topic, '', np.asarray(t, float), np.asarray(t, float), fields)


def _chunks(series, cuts):
    for a, b in itertools.pairwise(cuts):
        yield Series(series.topic, '', series.t[a:b], series.t[a:b],
                     {k: v[a:b] for k, v in series.fields.items()})


def _traces(panels):
    return [(label, t, y) for p in panels for label, t, y, _style, _colour in p.traces]


@pytest.mark.parametrize('pieces', [1, 7, 300])
def test_the_streamed_estimate_error_is_the_reports(pieces):
    rng = np.random.default_rng(pieces)
    t = np.arange(0, 10, 1 / 300)
    yaw = np.angle(np.exp(1j * (3.0 + 0.5 * t)))                     # wraps at +-pi
    gt = _series(GROUND_TRUTH, t, **{'euler.x': 0.1 * np.sin(t), 'euler.y': 0.05 * t,
                                     'euler.z': yaw})
    ta = t[::2] + 0.001
    att = _series(report.ATTITUDE, ta, **{
        'euler.x': 0.1 * np.sin(ta) + rng.normal(0, 0.01, len(ta)),
        'euler.y': 0.05 * ta, 'euler.z': np.angle(np.exp(1j * (3.02 + 0.5 * ta)))})
    whole = report.estimate_panel({GROUND_TRUTH: gt, report.ATTITUDE: att})
    err = EstimateError()
    cg = np.linspace(0, len(t), pieces + 1).astype(int)
    ca = np.linspace(0, len(ta), pieces + 1).astype(int)
    for g, a in zip(_chunks(gt, cg), _chunks(att, ca)):              # as a bag interleaves
        err.add_truth(g)
        err.add_estimate(a)
    streamed = err.panels()
    assert [p.title for p in streamed] == [p.title for p in whole]
    for (la, ta_, ya), (lb, tb, yb) in zip(_traces(whole), _traces(streamed)):
        assert la == lb and np.array_equal(ta_, tb)
        assert np.allclose(ya, yb, atol=1e-9)
    assert EstimateError().panels() == []


@pytest.mark.parametrize('pieces', [1, 5, 97])
def test_the_streamed_gyro_spectrum_is_the_reports(pieces):
    rng = np.random.default_rng(3)
    n = 300 * 60 + 123
    t = np.arange(n) / 300
    gyro = {f'angular_velocity.{a}': np.sin(2 * np.pi * f * t) + rng.normal(0, 0.1, n)
            for a, f in zip('xyz', (5.0, 20.0, 60.0))}
    imu = _series(report.IMU, t, **gyro)
    whole = report.gyro_spectrum_panel({report.IMU: imu})
    spectrum = GyroSpectrum(n)
    for chunk in _chunks(imu, np.linspace(0, n, pieces + 1).astype(int)):
        spectrum.add(chunk)
    streamed = spectrum.panels()
    assert [p.title for p in streamed] == [p.title for p in whole]
    for (la, fa, ya), (lb, fb, yb) in zip(_traces(whole), _traces(streamed)):
        assert la == lb and np.allclose(fa, fb) and np.allclose(ya, yb, atol=1e-9)
    assert GyroSpectrum(63).panels() == []
