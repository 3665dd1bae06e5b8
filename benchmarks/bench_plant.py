"""Physics steps per second of the TRT plant (numba RK4) side by side with RotorPy.

Usage: ``python benchmarks/bench_plant.py [--steps N] [--rotorpy-steps M] [--json]``.

Measures, in one process on one core, at dt = 1 ms:

- ``trt_sim`` core: ``Simulator.step(u, N)`` (one call, the physics alone);
- ``trt_sim`` per control period: ``Simulator.step(u, 3)`` calls (300 Hz control, 1 kHz physics);
- ``trt_sim`` per step: ``Simulator.step(u, 1)`` calls (worst-case Python overhead);
- RotorPy ``Multirotor.step(state, control, dt)`` with its default (Crazyflie) parameters and
  default integrator (scipy ``solve_ivp`` RK45), hovering at constant motor speeds.

Prints a markdown table and, with ``--json``, one JSON object.
"""
import argparse
import json
import pathlib
import platform
import sys
import time

try:
    import trt_sim  # noqa: F401
except ImportError:  # run from a source checkout without the built workspace
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'
                           / 'trt_sim'))

import numpy as np

from trt_sim.bench import bench_plant

DT = 1e-3


def bench_rotorpy(steps):
    """Return steps/s of RotorPy's ``Multirotor.step`` (default params), or an error string."""
    try:
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except Exception as exc:  # report any import failure
        return {'error': f'rotorpy not importable: {exc!r}'}
    vehicle = Multirotor(quad_params)
    state = {k: np.array(v, dtype=float) for k, v in vehicle.initial_state.items()}
    speeds = np.array(vehicle.initial_state['rotor_speeds'], dtype=float)
    control = {'cmd_motor_speeds': speeds}
    state = vehicle.step(state, control, DT)  # warm-up
    t0 = time.perf_counter()
    for _ in range(steps):
        state = vehicle.step(state, control, DT)
    elapsed = time.perf_counter() - t0
    try:
        import importlib.metadata as md
        version = md.version('rotorpy')
    except Exception:
        version = 'unknown'
    return {'steps': steps, 'seconds': elapsed, 'steps_per_s': steps / elapsed,
            'realtime_factor': steps / elapsed * DT, 'version': version,
            'integrator': vehicle.integrator_kwargs.get('method', '?')}


def main(argv=None):
    """Run the benchmark and print the table (and JSON with --json)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=2_000_000, help='trt_sim core steps')
    ap.add_argument('--rotorpy-steps', type=int, default=3000, help='RotorPy steps')
    ap.add_argument('--json', action='store_true', help='also print one JSON object')
    args = ap.parse_args(argv)
    if args.steps <= 0 or args.rotorpy_steps <= 0:
        ap.error('--steps and --rotorpy-steps must be > 0')
    core = bench_plant(args.steps, DT)
    per_period = bench_plant(min(args.steps, 300_000), DT, per_call=3)
    per_step = bench_plant(min(args.steps, 300_000), DT, per_call=1)
    rp = bench_rotorpy(args.rotorpy_steps)
    rows = [('trt_sim core, one call', core), ('trt_sim, 3 steps/call (300 Hz ctrl)', per_period),
            ('trt_sim, 1 step/call', per_step)]
    print(f'machine: {platform.processor() or platform.machine()}, '
          f'python {platform.python_version()}, dt = {DT * 1e3:g} ms, one core')
    print()
    print('| model | steps | steps/s | realtime factor | vs RotorPy |')
    print('| --- | ---: | ---: | ---: | ---: |')
    rp_sps = rp.get('steps_per_s')
    for name, r in rows:
        ratio = f'{r["steps_per_s"] / rp_sps:,.0f}x' if rp_sps else 'n/a'
        print(f'| {name} | {r["steps"]:,} | {r["steps_per_s"]:,.0f} | '
              f'{r["realtime_factor"]:,.1f} | {ratio} |')
    if rp_sps:
        print(f'| RotorPy {rp["version"]} Multirotor.step ({rp["integrator"]}) | {rp["steps"]:,} '
              f'| {rp_sps:,.0f} | {rp["realtime_factor"]:,.2f} | 1x |')
    else:
        print(f'| RotorPy | - | - | - | {rp["error"]} |')
    out = {'steps_per_s': core['steps_per_s'], 'realtime_factor': core['realtime_factor'],
           'trt_sim_core': core, 'trt_sim_3_per_call': per_period, 'trt_sim_1_per_call': per_step,
           'rotorpy': rp,
           'speedup_vs_rotorpy': core['steps_per_s'] / rp_sps if rp_sps else None}
    if args.json:
        print()
        print(json.dumps(out))
    return 0


if __name__ == '__main__':
    sys.exit(main())
