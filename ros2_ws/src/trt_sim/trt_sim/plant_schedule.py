"""When the plant node publishes what (pure, no ROS): start hold, pause and step, resend, order.

The plant node (``trt_sim.plant_node``) wires topics, services and timers to this schedule and
publishes what its methods return: lists of ``(stream, data)`` pairs, ``stream`` one of
:data:`STREAMS`, in the order to publish them.

Start. Period 0 goes out at the first :meth:`PlantSchedule.start_check` unless the schedule is
*paused* (``start_paused``: until :meth:`resume`) or a *gate* holds it (``wait_for_nodes``: an
object with ``blockers()`` and ``is_open``, :class:`trt_common.node_params.StartGate`). While
held, ``start_check`` says why every ``START_LOG_S``; after ``start_timeout_s`` (> 0) it starts
anyway, with a warning. A :meth:`resume` that comes later changes nothing; a :meth:`step` from
the hold publishes period 0 first.

Lockstep: an accepted command stamped for the current period or later (:meth:`command`,
through :meth:`trt_sim.plant.PlantCore.offer`) advances one period and publishes it, all its
streams in :data:`STREAMS` order (``/clock`` first, the IMU sample last). :meth:`resend`
publishes the pending period again once ``resend_s`` of wall time has passed since the last
publish (timed from it, not by counting timer ticks, which queue up while the executor is
busy).

Real time: :meth:`tick` advances one period per wall-clock tick. The streams named in
``realtime_first`` go out first; the period's other messages (stamped the same) once a command
stamped for that period arrives, or at the next tick if none came, or when the plant pauses,
steps or resets (:meth:`publish_deferred`). An executor takes events first in, first out, so
this keeps the IMU -> estimator -> controller -> command path from queueing behind the
recorder's, the pilot's and the clock subscribers' callbacks.

A period's outputs are made once (``period_outputs()``: the sensor models draw their noise
then); a resend or a resume publishes the same bytes again, so resends never change a run.
``on_published`` callbacks run after a period is published (``f(k, t_ns)``): ``trt fly``'s end of
run, a progress bar.
"""

from __future__ import annotations

import math
from time import monotonic
from typing import TYPE_CHECKING

from trt_common.freshness import USE
from trt_common.start_timing import START_LOG_S

if TYPE_CHECKING:
    from collections.abc import Callable

    import numpy as np

    from trt_common.node_params import StartGate
    from trt_sim.plant import PlantCore

STREAMS = ('clock', 'ground_truth', 'mag', 'baro', 'imu')       # lockstep order


class PlantSchedule:
    """The plant node's timing (module docstring).

    Args:
        core: the :class:`trt_sim.plant.PlantCore`.
        lockstep: lockstep (True) or real time.
        period_outputs: ``f() -> [(stream, data), ...]``, the current period's due streams in
            :data:`STREAMS` order.
        paused: start paused (``start_paused``).
        realtime_first: streams sent before the command in real time.
        resend_s: lockstep resend interval [s wall].
        start_timeout_s: start anyway after this long held [s wall]; 0: never.
        gate: the start gate or None.
        clock: wall clock [s] (``time.monotonic``).
        end_ns: sim time [ns] of the last period: once it is published the schedule pauses
            (the command answering it advances nothing); None: runs on.
    """

    def __init__(self, core: PlantCore, lockstep: bool, period_outputs: Callable,
                 paused: bool = False, realtime_first: tuple = ('imu',), resend_s: float = 0.5,
                 start_timeout_s: float = 0.0, gate: StartGate | None = None,
                 clock: Callable = monotonic, end_ns: int | None = None) -> None:
        unknown = set(realtime_first) - set(STREAMS)
        if unknown:
            raise ValueError(f'realtime_first: unknown streams {sorted(unknown)}; expected '
                             f'some of {list(STREAMS)}')
        self.core = core
        self.lockstep = bool(lockstep)
        self.paused = bool(paused)
        self.started = False
        self.published_periods = 0
        self.on_published = []
        self._outputs = period_outputs
        self._first = frozenset(realtime_first)
        self._resend_s = float(resend_s)
        self._start_timeout = float(start_timeout_s)
        self._gate = gate
        self._clock = clock
        self._end_ns = end_ns
        self._last_publish = -math.inf
        self._held_since = None
        self._period_k = None          # period whose outputs are in _period_out
        self._period_out = ()
        self._deferred = []

    @property
    def held(self) -> bool:
        """True while the start hold (pause or gate) may still hold period 0."""
        return not self.started

    # ------------------------------------------------------------------ start
    def start_check(self) -> tuple:
        """``(out, note)``: period 0 once nothing holds it; ``note`` ``(level, text)`` or None."""
        if self.started:
            return [], None
        now = self._clock()
        if self._held_since is None:
            self._held_since = now
        reasons = ['start_paused: waiting for ~/step RESUME'] if self.paused else []
        if self._gate is not None:
            reasons += self._gate.blockers()
        held = now - self._held_since
        if reasons and self._start_timeout and held >= self._start_timeout:
            self.paused = False
            note = ('warning', f'starting after {held:.1f} s held (start_timeout_s) although: '
                    + '; '.join(reasons))
            return self._run_from_here(), note
        if reasons:
            note = ('info', 'period 0 held: ' + '; '.join(reasons)) if held >= START_LOG_S \
                else None
            return [], note
        return self._run_from_here(), None

    def _run_from_here(self) -> list:
        self.started = True
        return self._publish()

    # ------------------------------------------------------------------ events
    def command(self, t_ns: int, u: np.ndarray, armed: bool) -> tuple:
        """A command stamped ``t_ns``: ``(verdict, out)`` (verdicts of ``PlantCore.offer``)."""
        core = self.core
        verdict = core.offer(t_ns, u, armed)
        out = []
        if not self.lockstep and t_ns == core.time_ns:
            out = self.publish_deferred()      # the period is answered: now its other streams
        if (verdict is USE and self.lockstep and t_ns >= core.time_ns and self.started
                and not self.paused):
            out += self._advance()
        return verdict, out

    def tick(self) -> list:
        """Real time: one period per wall-clock tick (once period 0 is out)."""
        if self.started and not self.paused:
            return self._advance()
        return []

    def resend(self) -> list:
        """Lockstep: the pending period again once ``resend_s`` has passed since the last."""
        if (self.started and not self.paused
                and self._clock() - self._last_publish >= self._resend_s):
            return self._publish()
        return []

    def pause(self) -> list:
        """Stop advancing; the current period's held messages (real time) go out now."""
        self.paused = True
        return self.publish_deferred()

    def resume(self) -> list:
        """Leave pause and publish the pending period; or leave the start-up hold.

        Period 0 then goes out at once, or when the gate opens (a launched recorder resumes
        the plant when it hears everyone; the plant still waits until the nodes it waits for
        hear it).
        """
        if self.started and not self.paused:
            return []             # running (start_timeout_s started it): nothing to resume
        self.paused = False
        if self.started or self._gate is None or self._gate.is_open:
            return self._run_from_here()
        return []

    def step(self, periods: int) -> list:
        """Advance ``periods`` with the held command while paused; ValueError otherwise."""
        if not self.paused:
            raise ValueError('step needs the plant paused first')
        if not 1 <= periods <= 100000:
            raise ValueError(f'periods must be in [1, 100000], got {periods}')
        out = [] if self.started else self._run_from_here()   # from the hold: period 0 first
        for _ in range(periods):
            out += self._advance()
        return out + self.publish_deferred()  # paused: nothing waits for a command

    def reset(self) -> list:
        """Put the vehicle back at its initial state (sim time runs on); the held rest first."""
        out = self.publish_deferred()
        self.core.reset()
        self._period_k = None
        return out

    def publish_deferred(self) -> list:
        """Real time: the current period's messages held back behind the first ones."""
        out, self._deferred = self._deferred, []
        return out

    # ------------------------------------------------------------------ publishing
    def _advance(self) -> list:
        self.core.advance()
        return self._publish()

    def _publish(self) -> list:
        """The current period: every stream due (lockstep), or ``realtime_first`` first."""
        self._last_publish = self._clock()
        out = []
        if self._period_k != self.core.k:
            out = self.publish_deferred()      # real time: the last period got no command
            self._period_out = tuple(self._outputs())
            self._period_k = self.core.k
        period = list(self._period_out)
        if not self.lockstep:
            first = [p for p in period if p[0] in self._first]
            if first:                          # else nothing this period waits: send it all
                self._deferred = [p for p in period if p[0] not in self._first]
                period = first
        self.published_periods += 1
        out += period
        for callback in self.on_published:
            callback(self.core.k, self.core.time_ns)
        if self._end_ns is not None and self.core.time_ns >= self._end_ns:
            self.paused = True                 # the run's last period: nothing after it
        return out
