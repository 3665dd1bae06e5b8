"""Monte Carlo robustness of the thesis LQR (sec. 5.8) to mass, inertia and K_t errors.

The gains are designed once on the nominal trt_sim model (``trt_control.lqr.design_from_config``).
Each run flies trt_sim's nonlinear plant (no ROS, true attitude fed back) with parameters drawn
independently and uniformly in ``nominal * [1 - spread, 1 + spread]`` (default spread 0.2):
the mass, each diagonal entry of the inertia (Jxx, Jyy, Jzz separately) and K_t. The run starts
hovering at ``--disturbance-deg`` roll and minus that pitch, with 0.2 rad/s roll rate.

A run is *stable* when, over ``--duration`` s (default 10), the state stays finite, roll and pitch
stay within ``--bound-deg`` (default 10 deg) and in the last second roll and pitch are within
1 deg and body rates within 5 deg/s (bounded and converged).

Usage::

    python benchmarks/bench_robustness.py [--n 200] [--seed 0] [--spread 0.2] [--json]
"""

import argparse
import json
import math
import sys
import time

import numpy as np


def run(n=200, seed=0, spread=0.2, duration=10.0, bound_deg=10.0, disturbance_deg=5.0):
    """Run the Monte Carlo; returns a JSON-able dict (fraction stable, worst cases, command)."""
    from trt_control import closed_loop, lqr
    from trt_sim.params import default_params
    from trt_sim.simulator import initial_state  # noqa: F401 (fail early if trt_sim is absent)

    nominal = default_params()
    gains = lqr.design_from_config(params=nominal)
    rng = np.random.default_rng(seed)
    d = math.radians(disturbance_deg)
    results = []
    t0 = time.perf_counter()
    for _ in range(n):
        f_m, f_jx, f_jy, f_jz, f_kt = rng.uniform(1 - spread, 1 + spread, 5)
        inertia = np.diag(np.diag(nominal.inertia) * np.array([f_jx, f_jy, f_jz]))
        p = nominal.replace(mass=nominal.mass * f_m, k_t=nominal.k_t * f_kt, inertia=inertia)
        tr = closed_loop.run_closed_loop(gains, duration, params=p, euler0=(d, -d, 0.0))
        complete = len(tr.t) == int(round(duration * 300.0))
        finite = complete and bool(np.all(np.isfinite(tr.euler)) and np.all(np.isfinite(tr.rates)))
        peak = float(np.degrees(np.max(np.abs(tr.euler[:, :2])))) if len(tr.t) else math.inf
        late = tr.t >= duration - 1.0
        final = (float(np.degrees(np.max(np.abs(tr.euler[late, :2])))) if finite else math.inf)
        rate = (float(np.degrees(np.max(np.abs(tr.rates[late])))) if finite else math.inf)
        stable = finite and peak <= bound_deg and final < 1.0 and rate < 5.0
        results.append({'mass': f_m, 'jxx': f_jx, 'jyy': f_jy, 'jzz': f_jz, 'k_t': f_kt,
                        'peak_deg': peak, 'final_deg': final, 'stable': stable})
    wall = time.perf_counter() - t0
    n_stable = sum(r['stable'] for r in results)
    worst = sorted(results, key=lambda r: -r['peak_deg'])[:3]
    return {
        'seed': seed, 'n': n, 'spread': spread, 'duration_s': duration,
        'bound_deg': bound_deg, 'disturbance_deg': disturbance_deg,
        'stable': n_stable, 'fraction_stable': n_stable / n if n else math.nan,
        'peak_deg_max': max((r['peak_deg'] for r in results), default=math.nan),
        'worst': worst, 'wall_s': wall,
        'command': ' '.join(['python', 'benchmarks/bench_robustness.py', *sys.argv[1:]]),
    }


def main(argv=None):
    """Command-line entry: prints seed, N, fraction stable and the command."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--n', type=int, default=200, help='number of runs (default 200)')
    ap.add_argument('--seed', type=int, default=0, help='random seed (default 0)')
    ap.add_argument('--spread', type=float, default=0.2, help='relative spread (default 0.2)')
    ap.add_argument('--duration', type=float, default=10.0, help='run length in s (default 10)')
    ap.add_argument('--bound-deg', type=float, default=10.0, help='attitude bound (default 10)')
    ap.add_argument('--disturbance-deg', type=float, default=5.0,
                    help='initial roll (and minus pitch) in deg (default 5)')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    args = ap.parse_args(argv)
    if args.n < 1 or not 0 <= args.spread < 1 or args.duration <= 1:
        ap.error('need --n >= 1, 0 <= --spread < 1, --duration > 1')
    res = run(args.n, args.seed, args.spread, args.duration, args.bound_deg,
              args.disturbance_deg)
    if args.json:
        print(json.dumps(res))
    else:
        print(f"seed {res['seed']}  N {res['n']}  spread +-{100 * res['spread']:.0f} %  "
              f"stable {res['stable']}/{res['n']} = {100 * res['fraction_stable']:.1f} %  "
              f"(max peak {res['peak_deg_max']:.2f} deg, {res['wall_s']:.1f} s)")
        print(f"command: {res['command']}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
