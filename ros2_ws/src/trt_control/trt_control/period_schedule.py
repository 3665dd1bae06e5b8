"""When the controller node runs a control period, and with which inputs (pure, no ROS).

The control period is the plant's: each ``/clock`` tick opens a period, and the period is
*served* (one call of ``Controller.run_period``) when the attitude stamped for it arrives. The
real-time plant sends a period's tick after the command, so there the attitude usually comes
first and serves the period itself. A period whose attitude does not come is served without one:
when a later clock tick or a later attitude arrives (real time), or after ``wall_timeout_s`` of
wall time (lockstep, where the clock waits for the controller: the estimator answers every IMU
sample, valid or not, so this is only for an estimator that does not answer at all; a period
served so is counted in ``timeout_serves``, and a lockstep run with such periods depends on the
machine's speed). Once a period has been served so, the attitude source counts as *lost*: the
next periods are served at their clock tick without waiting, until an attitude arrives again,
so a dead estimator costs one ``wall_timeout_s``, not one per period.

Inputs follow :mod:`trt_common.freshness` by the controller's clock (the newest ``/clock`` tick):
an attitude or setpoint stamped in the future or out of order is rejected and counted and
serves nothing; a repeat of the attitude of the period last served (or another invalid one for
it) asks for the same command again (the lockstep plant resending a period). The setpoint is
*fresh* while one was used within ``setpoint_timeout_ns`` (and, before the first, for that long
after the first period).

Each method returns the periods to serve now, in order, as :class:`Serve` records; the node runs
them and publishes.
"""

from __future__ import annotations

from dataclasses import dataclass

from trt_common.freshness import INVALID, REPEAT, USE, InputStream


@dataclass(frozen=True)
class Serve:
    """Serve period ``t_ns``: with the newest attitude (``fresh``) or without one."""

    t_ns: int
    fresh: bool
    by_timeout: bool = False


RESEND = 'resend'


class PeriodSchedule:
    """The controller node's period logic (module docstring).

    Args:
        period_ns: control period [ns].
        stale_ns: attitude staleness timeout [ns] (for the stream's counters; the controller
            core decides its own failsafe from the attitude's age).
        setpoint_timeout_ns: no setpoint used for this long -> not fresh [ns].
        wall_timeout_s: lockstep fallback: serve a pending period without its attitude after
            this much wall time [s].
    """

    def __init__(self, period_ns: float, stale_ns: float, setpoint_timeout_ns: float,
                 wall_timeout_s: float) -> None:
        if not wall_timeout_s > 0:
            raise ValueError(f'wall_timeout_s must be > 0, got {wall_timeout_s!r}')
        self.period_ns = int(period_ns)
        self.attitude = InputStream('/trt/attitude', period_ns, stale_ns)
        self.setpoint = InputStream('/trt/setpoint', period_ns, setpoint_timeout_ns)
        self.wall_timeout_s = float(wall_timeout_s)
        self.clock_ns = None        # newest /clock tick
        self.pending_ns = None      # period waiting to be served (newest tick)
        self.pending_wall = None    # wall time [s] its tick arrived
        self.served_ns = None       # last period served
        self.first_ns = None        # first period served (setpoint grace)
        self.timeout_serves = 0
        self.source_lost = False    # served by the wall timeout; no attitude since

    def now_ns(self) -> int:
        """The controller's clock [ns]: the newest tick (or period served); 0 before any."""
        candidates = [t for t in (self.clock_ns, self.served_ns) if t is not None]
        return max(candidates) if candidates else 0

    # ------------------------------------------------------------------ events
    def on_clock(self, t_ns: int, wall_s: float) -> list:
        """A ``/clock`` tick at ``t_ns``: serves the pending period if it was missed."""
        out = self._missed(t_ns)
        if self.clock_ns is None or t_ns > self.clock_ns:
            self.clock_ns = t_ns
        if self.pending_ns is None or t_ns > self.pending_ns:
            self.pending_ns = t_ns
            self.pending_wall = wall_s
            if self.source_lost:
                out.append(self._serve(t_ns, fresh=False))
        return out

    def on_attitude(self, t_ns: int, usable: bool) -> tuple:
        """An attitude stamped ``t_ns`` (``usable``: valid flag and values).

        Returns ``(verdict, serves)``; ``serves`` is ``RESEND`` for a repeat of the period
        last served.
        """
        verdict = self.attitude.check(t_ns, self.now_ns(), usable)
        if verdict is USE or verdict is INVALID:
            self.source_lost = False        # the estimator answers again
        if verdict is REPEAT or (verdict is INVALID and t_ns == self.served_ns):
            return verdict, (RESEND if t_ns == self.served_ns else [])
        if verdict is not USE and verdict is not INVALID:
            return verdict, []
        if self.served_ns is not None and t_ns <= self.served_ns:
            return verdict, []              # its period went by (served without it)
        out = self._missed(t_ns)
        if self.pending_ns is None or t_ns >= self.pending_ns:
            out.append(self._serve(t_ns, fresh=verdict is USE))
        return verdict, out

    def on_setpoint(self, t_ns: int, valid: bool) -> str:
        """A setpoint stamped ``t_ns``; returns the verdict (use it only on ``USE``)."""
        return self.setpoint.check(t_ns, self.now_ns(), valid)

    def on_wall_timer(self, wall_s: float) -> list:
        """Lockstep fallback: the pending period, if unserved for ``wall_timeout_s``."""
        if self.pending_ns is None or self.pending_wall is None:
            return []
        if self.served_ns is not None and self.served_ns >= self.pending_ns:
            return []
        if wall_s - self.pending_wall > self.wall_timeout_s:
            self.timeout_serves += 1
            self.source_lost = True
            return [self._serve(self.pending_ns, fresh=False, by_timeout=True)]
        return []

    def setpoint_fresh(self, t_ns: int) -> bool:
        """Whether the setpoint counts as fresh at period ``t_ns`` (module docstring)."""
        if self.setpoint.last_used_ns is None:
            first = self.first_ns if self.first_ns is not None else t_ns
            return t_ns - first <= self.setpoint.timeout_ns
        return not self.setpoint.stale(t_ns)

    # ------------------------------------------------------------------ helpers
    def _missed(self, t_ns: int) -> list:
        """The pending period without an attitude, if ``t_ns`` is past it and it is unserved."""
        if (self.pending_ns is not None and t_ns > self.pending_ns
                and (self.served_ns is None or self.served_ns < self.pending_ns)):
            return [self._serve(self.pending_ns, fresh=False)]
        return []

    def _serve(self, t_ns: int, fresh: bool, by_timeout: bool = False) -> Serve:
        self.served_ns = t_ns
        if self.first_ns is None:
            self.first_ns = t_ns
        if self.pending_ns is None or self.pending_ns < t_ns:
            self.pending_ns = t_ns
        return Serve(t_ns, fresh, by_timeout)
