"""The two report panels that need every sample, computed as the bag streams (no rclpy).

Most of :mod:`trt_bringup.report`'s panels draw each topic's samples, and a bounded picture
of them (:class:`trt_bringup.envelope.BoundedSeries`) draws the same. Two combine samples:

- :class:`EstimateError`: the estimator's attitude minus the truth interpolated at the
  estimate's stamps (``report.estimate_panel``), computed chunk by chunk; the truth samples
  kept are those around the estimates still waiting for them;
- :class:`GyroSpectrum`: Welch's power spectral density of ``/trt/imu``'s gyro
  (``report.gyro_spectrum_panel``): segments of ``nperseg`` samples overlapping by half,
  each windowed and averaged as ``scipy.signal.welch`` does, fed a block of whole segments at a
  time, so the result is the whole signal's.

Each keeps a few thousand samples at most, whatever the flight's length, and gives report
``Panel`` objects (:meth:`panels`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from trt_bringup.envelope import Envelope
from trt_bringup.metrics import _Unwrap

if TYPE_CHECKING:
    from trt_bringup.bagio import Series

AXES = ('x', 'y', 'z')
NAMES = ('roll', 'pitch', 'yaw')


class EstimateError:
    """Attitude estimate minus truth [deg], streamed (``report.estimate_panel``'s numbers).

    :meth:`add_truth` and :meth:`add_estimate` take ``/trt/ground_truth`` and
    ``/trt/attitude`` chunks in bag order; an estimate waits until the truth has reached its
    stamp (or, past :data:`PENDING_MAX` waiting, takes the newest truth, as at the end).
    """

    PENDING_MAX = 100_000

    def __init__(self) -> None:
        self._truth = None              # (t, unwrapped euler N x 3) still needed
        self._unwrap = [_Unwrap() for _ in AXES]
        self._pending = None            # (t, euler N x 3) of estimates waiting
        self.errors = Envelope()

    def add_truth(self, series: Series) -> None:
        """A ground-truth chunk (trt_msgs/VehicleState)."""
        if not len(series) or not all(f'euler.{a}' in series for a in AXES):
            return
        order = np.argsort(series.t, kind='stable')
        t = np.asarray(series.t, float)[order]
        e = np.column_stack([u.add(np.asarray(series[f'euler.{a}'], float)[order])
                             for u, a in zip(self._unwrap, AXES)])
        self._truth = (t, e) if self._truth is None else (
            np.concatenate([self._truth[0], t]), np.vstack([self._truth[1], e]))
        self._release(final=False)

    def add_estimate(self, series: Series) -> None:
        """An attitude-estimate chunk (trt_msgs/Attitude)."""
        if not len(series) or not all(f'euler.{a}' in series for a in AXES):
            return
        t = np.asarray(series.t, float)
        e = np.column_stack([np.asarray(series[f'euler.{a}'], float) for a in AXES])
        self._pending = (t, e) if self._pending is None else (
            np.concatenate([self._pending[0], t]), np.vstack([self._pending[1], e]))
        self._release(final=False)

    def _release(self, final: bool) -> None:
        if self._truth is None or self._pending is None or not len(self._pending[0]):
            return
        t, e = self._pending
        tt, te = self._truth
        if final or len(t) > self.PENDING_MAX:
            ready = np.ones(len(t), bool)
        else:
            ready = t <= tt[-1]
        if ready.any():
            truth = np.column_stack([np.interp(t[ready], tt, te[:, i]) for i in range(3)])
            err = np.degrees(np.angle(np.exp(1j * (e[ready] - truth))))
            order = np.argsort(t[ready], kind='stable')
            self.errors.add(np.column_stack([t[ready][order], err[order]]))
            self._pending = (t[~ready], e[~ready])
        # truth before the earliest estimate still waiting (less one sample) is not needed
        first = self._pending[0].min() if len(self._pending[0]) else tt[-1]
        keep = max(int(np.searchsorted(tt, first, side='right')) - 1, 0)
        self._truth = (tt[keep:], te[keep:])

    def panels(self) -> list:
        """``[report.Panel]`` of the errors, or ``[]`` without both streams."""
        from trt_bringup.report import COLOURS, Panel

        self._release(final=True)
        rows = self.errors.rows()
        if rows is None or len(rows) < 2:
            return []
        p = Panel('Estimate minus truth (attitude)', 'error [deg]')
        for i, name in enumerate(NAMES):
            p.add(f'{name} error', rows[:, 0], rows[:, i + 1], colour=COLOURS[i])
        return [p]


class GyroSpectrum:
    """Welch's PSD of the gyro per axis [(deg/s)^2/Hz], streamed (``report`` semantics).

    ``count``: the topic's message count (the bag index has it): ``nperseg`` is
    ``min(1024, count)`` as in the report, and a topic of fewer than 64 samples gets no
    panel. The sample rate comes from the median step of the first chunk.
    """

    #: Segments handed to ``scipy.signal.welch`` at a time.
    BLOCK = 64

    def __init__(self, count: int) -> None:
        self.count = int(count)
        self.nperseg = min(1024, self.count)
        self.step = self.nperseg - self.nperseg // 2
        self._buf = None                 # samples not yet in a finished block (N x 3) [deg/s]
        self._sum = None                 # sum over segments of their periodograms (3, F)
        self._segments = 0
        self._fs = None
        self._f = None

    def add(self, series: Series) -> None:
        """An ``/trt/imu`` chunk (sensor_msgs/Imu)."""
        if self.count < 64 or not len(series) or 'angular_velocity.x' not in series:
            return
        if self._fs is None and len(series) > 1:
            dt = float(np.median(np.diff(series.t)))
            if not dt > 0:
                self.count = 0               # (no spectrum of a stream without time steps)
                return
            self._fs = 1.0 / dt
        g = np.degrees(np.column_stack([np.asarray(series[f'angular_velocity.{a}'], float)
                                        for a in AXES]))
        self._buf = g if self._buf is None else np.vstack([self._buf, g])
        block = self.nperseg + (self.BLOCK - 1) * self.step
        while self._fs is not None and len(self._buf) >= block:
            self._welch(self._buf[:block], self.BLOCK)
            self._buf = self._buf[self.BLOCK * self.step:]

    def _welch(self, x: np.ndarray, segments: int) -> None:
        from scipy.signal import welch

        f, pxx = welch(x, fs=self._fs, nperseg=self.nperseg, axis=0)
        self._f = f
        part = pxx.T * segments
        self._sum = part if self._sum is None else self._sum + part
        self._segments += segments

    def panels(self) -> list:
        """``[report.Panel]`` of the spectrum, or ``[]`` (too few samples)."""
        from trt_bringup.report import COLOURS, Panel

        if self._fs is None or self.count < 64:
            return []
        if self._buf is not None and len(self._buf) >= self.nperseg:
            n = (len(self._buf) - self.nperseg) // self.step + 1
            self._welch(self._buf[:self.nperseg + (n - 1) * self.step], n)
            self._buf = self._buf[n * self.step:]
        if not self._segments:
            return []
        pxx = self._sum / self._segments
        p = Panel('Gyro spectrum (/trt/imu, Welch)', 'PSD [(deg/s)^2/Hz] (log10)', x_axis='freq')
        for i, axis in enumerate(AXES):
            p.add(f'gyro {axis}', self._f, np.log10(np.maximum(pxx[i], 1e-12)),
                  colour=COLOURS[i])
        return [p]
