"""Open-loop runs (thesis sec. 5.2, fig. 5.1 and 5.2): a held input from rest at the origin."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .simulator import DEFAULT_DT, Simulator

if TYPE_CHECKING:
    from trt_sim.params import VehicleParams


@dataclass
class OpenLoopResult:
    """Final pose after holding ``u`` for ``duration`` s from rest, level, at the origin."""

    position: np.ndarray       # (3,) m, world
    attitude: np.ndarray       # (3,) rad, Euler angles of eq. 3.2
    velocity: np.ndarray       # (3,) m/s, world
    duration: float            # s
    horizontal_drift: float    # m, |(x, y)| at the end (what fig. 5.1 / 5.2 show)

    def as_dict(self) -> dict:
        """JSON-able dict (positions in m, attitude in deg)."""
        return {'position': [float(v) for v in self.position],
                'attitude_deg': [math.degrees(v) for v in self.attitude],
                'velocity': [float(v) for v in self.velocity],
                'duration': float(self.duration),
                'horizontal_drift': float(self.horizontal_drift)}


def openloop(u: np.ndarray, duration: float, params: VehicleParams | None = None,
             dt: float = DEFAULT_DT) -> OpenLoopResult:
    """Hold ``u`` (6,) [F1 F2 F3 a1 a2 a3] (N, rad) for ``duration`` s from rest; return result."""
    u = np.asarray(u, dtype=float)
    if u.shape != (6,) or not np.all(np.isfinite(u)):
        raise ValueError('u: expected 6 finite values F1,F2,F3,a1,a2,a3')
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f'duration: must be > 0 s, got {duration}')
    sim = Simulator(params, dt=dt)
    sim.advance_to(u, duration)
    pos = sim.position
    return OpenLoopResult(position=pos, attitude=sim.attitude_euler, velocity=sim.velocity,
                          duration=sim.time, horizontal_drift=float(np.hypot(pos[0], pos[1])))
