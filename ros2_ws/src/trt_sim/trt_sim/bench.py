"""Physics-only speed of the TRT plant (used by ``trt bench plant`` and benchmarks/)."""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from .linearize import U2_THESIS
from .simulator import Simulator

if TYPE_CHECKING:
    from trt_sim.params import VehicleParams


def bench_plant(steps: int = 1_000_000, dt: float = 1e-3, per_call: int | None = None,
                params: VehicleParams | None = None) -> dict:
    """Time ``steps`` physics steps of ``Simulator.step``; return steps/s and realtime factor.

    ``per_call`` is the number of steps per ``step`` call (default: all in one call, the physics
    core alone; 1 = worst-case Python overhead; the plant node calls with 3 or 4 steps per
    300 Hz control period). The numba core is compiled
    (or loaded from cache) before timing.
    """
    steps = int(steps)
    per_call = steps if per_call is None else max(1, int(per_call))
    sim = Simulator(params, dt=dt)
    u = np.array(U2_THESIS)
    sim.step(u, 2)  # compile / load cache
    sim.reset()
    calls = max(1, steps // per_call)
    t0 = time.perf_counter()
    if per_call == steps or calls == 1:
        sim.step(u, steps)
        done = steps
    else:
        for _ in range(calls):
            sim.step(u, per_call)
        done = calls * per_call
    elapsed = time.perf_counter() - t0
    sps = done / elapsed
    return {'steps': done, 'steps_per_call': per_call if calls > 1 else done,
            'seconds': elapsed, 'steps_per_s': sps, 'realtime_factor': sps * dt, 'dt': dt}
