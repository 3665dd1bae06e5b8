"""Scripted pilot core: a scenario's setpoint at sim time t, on a fixed-rate tick (no rclpy).

The node (:mod:`trt_bringup.pilot_node`) feeds it every sim-time update (each ``/clock``
message); :meth:`ScriptedPilot.update` returns a setpoint whenever a new tick of the publish rate
(50 Hz by default, the RC frame rate of thesis sec. 2.2) has been reached, at most one per call,
so a clock that jumps several ticks publishes once, with the setpoint of the current time.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from trt_bringup.scenario import load

if TYPE_CHECKING:
    from trt_bringup.scenario import Scenario


class ScriptedPilot:
    """Setpoints of a :class:`~trt_bringup.scenario.Scenario` sampled at ``rate_hz`` of sim time.

    ``scenario`` is a Scenario, a built-in name or a YAML path; ``rate_hz`` [Hz] > 0.
    """

    def __init__(self, scenario: Scenario, rate_hz: float = 50.0) -> None:
        if isinstance(scenario, (str, bytes)) or hasattr(scenario, '__fspath__'):
            scenario = load(scenario)
        rate_hz = float(rate_hz)
        if not math.isfinite(rate_hz) or rate_hz <= 0.0:
            raise ValueError(f'pilot rate_hz must be a positive number, got {rate_hz!r}')
        self.scenario = scenario
        self.period_s = 1.0 / rate_hz
        self._next_tick = 0
        self.published = 0

    def setpoint(self, t: float) -> dict[str, float]:
        """Setpoint dict at sim time ``t`` [s] (see :meth:`Scenario.setpoint`)."""
        return self.scenario.setpoint(t)

    def update(self, t: float) -> dict[str, float] | None:
        """Return the setpoint at ``t`` [s] if a publish tick is due at or before ``t``, else None.

        Ticks are at ``k / rate_hz``; after a publish the next tick is the first one after ``t``.
        Time going backwards (a plant reset) restarts the tick sequence from ``t``.
        """
        k = math.floor(t / self.period_s + 1e-9)
        if self.published and k < self._next_tick - 1:
            self._next_tick = k
        if k < self._next_tick:
            return None
        self._next_tick = k + 1
        self.published += 1
        return self.setpoint(t)

    def finished(self, t: float) -> bool:
        """True once ``t`` [s] has reached the scenario duration."""
        return t >= self.scenario.duration_s
