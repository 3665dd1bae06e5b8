"""Compile the graph's numba kernels into numba's on-disk cache (``scripts/setup`` runs this).

The per-period code of the plant, estimator, controller and their message readers and writers
runs in numba kernels (``@njit(cache=True)``: ``trt_sim.integrator``, ``trt_sim.sensors``,
``trt_common.cdr_jit``, the packages' ``conversions``, ``trt_control.estimator``,
``thrust_drag_ekf`` and ``controller``). Compiling them all takes about 30 s here; cached,
each process loads them in well under a second. Each object below loads (or compiles) its
kernels when it is made, so making one of each once fills the cache: the first ``trt fly``
after set-up, and each process of ``--processes``, then start without the compile.

Usage: ``python -m trt_bringup.warm`` (prints the time taken).
"""

import sys
import time


def warm() -> float:
    """Make one of each object whose constructor loads numba kernels; returns seconds taken."""
    t0 = time.perf_counter()
    from trt_control import conversions as ccv
    from trt_control import lqr
    from trt_control.controller import Controller, controller_config_from
    from trt_control.estimator import estimator_from_config
    from trt_control.thrust_drag_ekf import ThrustDragEkf, ekf_config_from
    from trt_sim import conversions as cv
    from trt_sim.plant import PlantCore

    estimator_from_config(filter='complementary')
    ThrustDragEkf(ekf_config_from())
    Controller(lqr.design_from_config(None), controller_config_from())
    for cls in (ccv.AttitudeWriter, ccv.CommandWriter, ccv.StatusWriter, ccv.AttitudeReader,
                ccv.BaroReader, ccv.MagReader, cv.ImuReader, cv.CommandReader,
                cv.PlantMessages):
        cls()
    PlantCore()
    return time.perf_counter() - t0


def main() -> int:
    """Entry point of ``python -m trt_bringup.warm``."""
    print(f'numba kernels loaded or compiled in {warm():.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
