"""A bounded picture of a long signal for plotting: per-bucket minimum, maximum and first row.

A 10-minute flight is 60,000 rows of ``trajectory.csv``, a day 8.6 million; a plot 1,100
pixels wide shows at most a few thousand points of it. :class:`Envelope` takes rows in
chunks (first column time, then any number of value columns) and keeps at most about
``2 * max_buckets`` buckets of consecutive rows: for each, the first and the last row and
the per-column minimum and maximum. When there are too many buckets, neighbours merge (the
bucket width doubles), so the memory stays bounded and every peak survives. :meth:`rows` gives
the plot: each bucket's minimum at its first time and maximum at its last time (one row per
bucket of one row: short flights are plotted as they are); :meth:`first_rows` the first row
of each bucket and the very last row (a path in space, where mixing columns would draw points
never flown).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from trt_bringup.bagio import Series

#: Buckets kept at least (up to twice as many), each drawn by two points: the 100 Hz rows of
#: trajectory.csv are kept as they are for 40 s, a 300 Hz topic for 13 s (the report draws
#: at most 4,000 points of a trace).
MAX_BUCKETS = 2000


class Envelope:
    """Per-bucket first row, minimum, maximum and last row of a stream of rows."""

    def __init__(self, max_buckets: int | None = None) -> None:
        self.max_buckets = int(MAX_BUCKETS if max_buckets is None else max_buckets)
        self.width = 1                    # rows per full bucket
        self._first = []                  # arrays (B, k) of full buckets, in order
        self._min = []
        self._max = []
        self._last = []
        self._count = []                  # rows in each bucket (B,)
        self._buckets = 0
        self._part = None                 # rows of the bucket being filled (n < width, k)

    def add(self, rows: np.ndarray) -> None:
        """Take a chunk of rows (N x k, time in column 0, in time order)."""
        rows = np.asarray(rows, dtype=float)
        if not len(rows):
            return
        if self._part is not None:
            rows = np.vstack([self._part, rows])
            self._part = None
        w = self.width
        n = len(rows) // w * w
        if n:
            full = rows[:n].reshape(-1, w, rows.shape[1])
            # copies, not views: a view would keep the whole chunk alive
            self._append(full[:, 0].copy(), full.min(axis=1), full.max(axis=1),
                         full[:, -1].copy(), np.full(len(full), w))
        if n < len(rows):
            self._part = rows[n:].copy()
        while self._buckets > 2 * self.max_buckets:
            self._merge()

    def _append(self, first: np.ndarray, lo: np.ndarray, hi: np.ndarray, last: np.ndarray,
                count: np.ndarray) -> None:
        self._first.append(first)
        self._min.append(lo)
        self._max.append(hi)
        self._last.append(last)
        self._count.append(count)
        self._buckets += len(first)

    def _arrays(self) -> list[np.ndarray]:
        if not self._first:
            return None
        out = [np.concatenate(a) for a in (self._first, self._min, self._max, self._last,
                                           self._count)]
        self._first, self._min, self._max, self._last, self._count = ([a] for a in out)
        return out

    def _merge(self) -> None:
        """Halve the buckets: each pair becomes one (an odd last one stays as it is)."""
        first, lo, hi, last, count = self._arrays()
        m = len(first) // 2 * 2
        merged = (first[0:m:2], np.minimum(lo[0:m:2], lo[1:m:2]),
                  np.maximum(hi[0:m:2], hi[1:m:2]), last[1:m:2], count[0:m:2] + count[1:m:2])
        rest = (first[m:], lo[m:], hi[m:], last[m:], count[m:])
        self._first, self._min, self._max, self._last, self._count = (
            [a, b] for a, b in zip(merged, rest))
        self._buckets = len(merged[0]) + len(rest[0])
        self.width *= 2

    def _all(self) -> list[np.ndarray]:
        """All buckets, the partial one included: (first, min, max, last, count)."""
        arrays = self._arrays()
        if self._part is not None:
            p = self._part
            extra = (p[:1], p.min(axis=0)[None], p.max(axis=0)[None], p[-1:],
                     np.array([len(p)]))
            arrays = extra if arrays is None else [np.concatenate([a, b])
                                                   for a, b in zip(arrays, extra)]
        return arrays

    def rows(self) -> np.ndarray:
        """Rows to plot against time (see the module docstring); None without rows."""
        arrays = self._all()
        if arrays is None:
            return None
        first, lo, hi, last, count = arrays
        single = count == 1
        lo_rows, hi_rows = lo.copy(), hi.copy()
        lo_rows[:, 0] = first[:, 0]
        hi_rows[:, 0] = last[:, 0]
        pairs = np.stack([lo_rows, hi_rows], axis=1)              # (B, 2, k)
        keep = np.ones((len(first), 2), bool)
        keep[single, 1] = False
        pairs[single, 0] = first[single]
        return pairs[keep]

    def first_rows(self) -> np.ndarray:
        """The first row of each bucket and the last row seen; None without rows."""
        arrays = self._all()
        if arrays is None:
            return None
        first, last = arrays[0], arrays[3]
        if np.array_equal(first[-1], last[-1]):
            return first
        return np.vstack([first, last[-1:]])


class BoundedSeries:
    """Bounded pictures of a bag's topics, fed chunk by chunk: an :class:`Envelope` per topic.

    Every numeric field of a topic's first chunk (scalars and N x k arrays) becomes columns of
    its envelope; :meth:`series` gives ``{topic: bagio.Series}`` with the same field names and
    shapes, bounded in length, for the plots and the report (which decimate for display
    anyway). Fields named in ``unwrap`` (angles [rad]) are unwrapped across the whole stream
    first, so a bucket never mixes both sides of +-pi. A chunk without one of the fields, or
    with another shape, has NaN there.
    """

    def __init__(self, max_buckets: int | None = None,
                 unwrap: tuple = ('euler.x', 'euler.y', 'euler.z')) -> None:
        self.max_buckets = MAX_BUCKETS if max_buckets is None else max_buckets
        self.unwrap = set(unwrap)
        self._topics = {}      # topic -> [msgtype, layout [(key, start, width, 2-D)], env, {}]

    def add(self, chunk: Series) -> None:
        """Take a :class:`bagio.Series` chunk."""
        from trt_bringup.metrics import _Unwrap

        n = len(chunk)
        if not n:
            return
        entry = self._topics.get(chunk.topic)
        if entry is None:
            layout, start = [], 1
            for key in sorted(chunk.fields):
                v = np.asarray(chunk.fields[key])
                if v.dtype.kind in 'biuf' and v.ndim in (1, 2) and len(v) == n:
                    width = 1 if v.ndim == 1 else v.shape[1]
                    layout.append((key, start, width, v.ndim == 2))
                    start += width
            entry = [chunk.msgtype, layout, Envelope(self.max_buckets),
                     {key: _Unwrap() for key, *_ in layout if key in self.unwrap}]
            self._topics[chunk.topic] = entry
        _msgtype, layout, env, unwraps = entry
        width = 1 + sum(w for _k, _s, w, _2d in layout)
        rows = np.full((n, width), np.nan)
        rows[:, 0] = chunk.t
        for key, start, w, two_d in layout:
            v = chunk.fields.get(key)
            if v is None or np.shape(v) != ((n, w) if two_d else (n,)):
                continue
            v = np.asarray(v, dtype=float)
            if key in unwraps:
                v = unwraps[key].add(v)
            rows[:, start:start + w] = v.reshape(n, w)
        env.add(rows)

    def series(self) -> dict:
        """``{topic: bagio.Series}`` of the bounded pictures (topics with samples)."""
        from trt_bringup.bagio import Series

        out = {}
        for topic, (msgtype, layout, env, _u) in self._topics.items():
            rows = env.rows()
            if rows is None:
                continue
            fields = {key: rows[:, start:start + w] if two_d else rows[:, start]
                      for key, start, w, two_d in layout}
            out[topic] = Series(topic, msgtype, rows[:, 0], rows[:, 0], fields)
        return out
