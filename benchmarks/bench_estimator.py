"""The estimator's goals, measured through ``trt fly``: the composed ROS graph.

Usage: ``python benchmarks/bench_estimator.py [--scenarios a,b] [--seed N]
[--hold-seeds 0,1,2,3,4] [--skip complementary,mismatch,hold] [--keep DIR [--reuse]]
[--json]``
(``source scripts/env.sh`` and a ``ROS_DOMAIN_ID`` first).

Per built-in scenario (default sensors and plant effects, seed ``--seed``):

- the run with the default estimator (the EKF) and the same scenario with
  ``--ideal-sensors`` (the controller on ground truth) and a same-seed *still* twin with the
  EKF: the scenario without its segments (the same length, initial state and altitude hold,
  so the same barometer-driven thrust: its ideal twin stays level); the *attitude error due
  to estimation* is the true attitude of the sensor run minus that of the ideal run, minus
  the still twin's: ``(x_s - x_i) - x_h`` per axis, roll and pitch, from the ground truth in
  the bags, matched on the period stamps, after the 0.5 s start hold. Goal: max <= 0.3 deg,
  RMS <= 0.1 deg;
- the displacement of each segment window and of the whole run against the ideal run's.
  Goal: within 20 %;
- the estimation error itself (estimate minus truth, ``summary.json``'s
  ``metrics.estimation``);
- ``mismatch``: the EKF with its drag coefficient 30 % and its thrust scale 10 % off the
  plant's (``ekf.rotor_drag_coeff`` 0.039 and ``ekf.thrust_scale`` 1.1, and 0.021 with 0.9),
  the same error due to estimation against the same ideal and hover runs. Goal: <= 0.6 deg;
- ``complementary``: the same scenario with ``--estimator complementary`` (the firmware's
  filter), for the results table;
- ``hold``: a 60 s hover with ``velocity_hold: true`` for each of ``--hold-seeds``: the
  horizontal drift (largest distance from the start). Goal: <= 1.5 m.

Prints the machine and the command, then markdown tables; ``--json`` one JSON object instead.
"""

import argparse
import dataclasses
import json
import os
import pathlib
import platform
import sys
import tempfile

import numpy as np

SCENARIOS = ('altitude', 'attitude', 'hover', 'pitch-tracking', 'tilt')
MEASUREMENTS = ('complementary', 'mismatch', 'hold')
MISMATCH = {'drag +30 %, thrust +10 %': {'ekf.rotor_drag_coeff': 0.039, 'ekf.thrust_scale': 1.1},
            'drag -30 %, thrust -10 %': {'ekf.rotor_drag_coeff': 0.021, 'ekf.thrust_scale': 0.9}}
HOLD_S = 0.5


REUSE = False      # --reuse: a run directory with a summary.json is read, not flown again


def _fly(out, scenario, **kw):
    """``trt fly`` in this process; returns (summary, attitude truth by stamp)."""
    from trt_bringup import bagio
    from trt_bringup import fly as fly_mod

    hook_values = kw.pop('estimator_params', None)

    def hook(params):
        if hook_values:
            params['estimator'].update(hook_values)

    done = pathlib.Path(out) / 'summary.json'
    if REUSE and done.exists():
        summary = json.loads(done.read_text())
    else:
        summary = fly_mod.fly(scenario, out_dir=out, params_hook=hook, **kw)
    gt = bagio.read_bag(pathlib.Path(out) / 'bag',
                        topics=[bagio.GROUND_TRUTH])[bagio.GROUND_TRUTH]
    stamps = np.round(gt.t * 1e9).astype(np.int64)
    euler = np.stack([gt[f'euler.{a}'] for a in 'xyz'], axis=1)
    pos = np.stack([gt[f'position.{a}'] for a in 'xyz'], axis=1)
    return summary, {'t_ns': stamps, 'euler': euler, 'position': pos}


def _matched(*runs):
    """The rows of each run's truth at the stamps all of them have (after the hold)."""
    common = runs[0]['t_ns']
    for r in runs[1:]:
        common = np.intersect1d(common, r['t_ns'])
    common = common[common >= int(HOLD_S * 1e9)]
    return [{k: v[np.searchsorted(r['t_ns'], common)] for k, v in r.items()} for r in runs]


def error_due_to_estimation(sensor, ideal, hover):
    """``(x_s - x_i) - x_h`` [deg] (N, 2) of roll and pitch (module docstring)."""
    s, i, h = _matched(sensor, ideal, hover)
    d = (s['euler'] - i['euler']) - h['euler']
    d = (d + np.pi) % (2 * np.pi) - np.pi
    return np.degrees(d[:, :2])


def _err_stats(d):
    return {'max_deg': [float(v) for v in np.abs(d).max(axis=0)],
            'rms_deg': [float(v) for v in np.sqrt((d ** 2).mean(axis=0))]}


def _displacements(summary):
    m = summary['metrics']
    out = {'run': m['displacement_m']}
    out.update(m.get('windows_displacement_m', {}))
    return out


def displacement_comparison(sensor, ideal):
    """Per window (and the whole run): horizontal displacement [m] and the relative error.

    The error is ``|d_s - d_i| / |d_i|`` of the horizontal displacement vectors; None for an
    ideal displacement under 0.1 m (a hover: nothing to be relative to).
    """
    ds, di = _displacements(sensor), _displacements(ideal)
    out = {}
    for name, d in di.items():
        if name not in ds:
            continue
        a = np.array([ds[name]['x'], ds[name]['y']])
        b = np.array([d['x'], d['y']])
        nb = float(np.hypot(*b))
        out[name] = {'sensor_m': float(np.hypot(*a)), 'ideal_m': nb,
                     'difference_m': float(np.hypot(*(a - b))),
                     'relative': float(np.hypot(*(a - b)) / nb) if nb >= 0.1 else None}
    return out


def _peaks(summary):
    m = summary['metrics']
    return {'roll_deg': m['peak_roll_deg']['abs'], 'pitch_deg': m['peak_pitch_deg']['abs']}


def run(scenarios, seed, hold_seeds, skip, keep=None):
    """All the measurements; returns one JSON-able dict."""
    from trt_bringup import scenario as scenario_mod

    root = pathlib.Path(keep) if keep else pathlib.Path(tempfile.mkdtemp(prefix='bench-est-'))
    root.mkdir(parents=True, exist_ok=True)
    res = {'seed': seed, 'scenarios': {}}
    for name in scenarios:
        scn = scenario_mod.load(name)
        d = root / name
        sens, s_truth = _fly(d / 'ekf', name, seed=seed)
        ideal, i_truth = _fly(d / 'ideal', name, seed=seed, ideal_sensors=True)
        still = dataclasses.replace(scn, name=f'{name}-still', segments=())
        _, h_truth = _fly(d / 'still', still, seed=seed)
        row = {'command': f'trt fly {name} --seed {seed}',
               'ideal_command': f'trt fly {name} --ideal-sensors',
               'peaks': _peaks(sens), 'ideal_peaks': _peaks(ideal),
               'error_due_to_estimation': _err_stats(
                   error_due_to_estimation(s_truth, i_truth, h_truth)),
               'estimation': sens['metrics'].get('estimation'),
               'displacement': displacement_comparison(sens, ideal),
               'realtime_factor': sens['realtime_factor']}
        if 'mismatch' not in skip:
            row['mismatch'] = {}
            for label, values in MISMATCH.items():
                mm, m_truth = _fly(d / ('mm' + str(len(row['mismatch']))), name, seed=seed,
                                   estimator_params=values)
                row['mismatch'][label] = {
                    'error_due_to_estimation': _err_stats(
                        error_due_to_estimation(m_truth, i_truth, h_truth)),
                    'estimation': mm['metrics'].get('estimation'), 'parameters': values}
        if 'complementary' not in skip:
            cf, c_truth = _fly(d / 'complementary', name, seed=seed, estimator='complementary')
            row['complementary'] = {
                'command': f'trt fly {name} --seed {seed} --estimator complementary',
                'peaks': _peaks(cf), 'estimation': cf['metrics'].get('estimation'),
                'error_due_to_estimation': _err_stats(
                    error_due_to_estimation(c_truth, i_truth, h_truth)),
                'displacement': displacement_comparison(cf, ideal)}
        res['scenarios'][name] = row
    if 'hold' not in skip:
        import yaml

        spec = root / 'hover-hold-60s.yaml'
        spec.write_text(yaml.safe_dump({
            'description': '60 s hover with the velocity hold.', 'duration_s': 60,
            'initial': {'position_m': [0, 0, 1], 'attitude_deg': [0, 0, 0]},
            'altitude_hold': False, 'velocity_hold': True, 'segments': []}))
        res['hold'] = {'scenario': str(spec.name), 'seeds': {}}
        for s in hold_seeds:
            _summ, truth = _fly(root / f'hold-{s}', str(spec), seed=s)
            p = truth['position'][:, :2] - truth['position'][0, :2]
            dist = np.hypot(p[:, 0], p[:, 1])
            res['hold']['seeds'][s] = {'max_drift_m': float(dist.max()),
                                       'end_drift_m': float(dist[-1]),
                                       'command': f'trt fly {spec.name} --seed {s}'}
    res['out_dir'] = str(root)
    return res


def _fmt(v, d=2):
    return '-' if v is None else f'{v:.{d}f}'


def tables(res):
    """Markdown tables of :func:`run`'s result."""
    lines = ['| scenario, estimator | peak roll / pitch [deg] (ideal) | error due to estimation '
             'max / RMS, roll; pitch [deg] | estimate - truth max / RMS, roll; pitch [deg] | '
             'displacement vs ideal (windows) [m] | command |', '|---|---|---|---|---|---|']
    for name, row in res['scenarios'].items():
        for label, r in (('ekf', row), ('complementary', row.get('complementary'))):
            if r is None:
                continue
            p, ip = r['peaks'], row['ideal_peaks']
            e = r['error_due_to_estimation']
            est = (r.get('estimation') or {}).get('attitude_error_deg', {})
            est_txt = '; '.join(f"{_fmt(est[a]['max'])} / {_fmt(est[a]['rms'])}"
                                for a in ('roll', 'pitch') if a in est) or '-'
            disp = '; '.join(
                f"{w.split(':')[-1]} {_fmt(v['sensor_m'])} ({_fmt(v['ideal_m'])})"
                for w, v in r['displacement'].items())
            lines.append(
                f"| {name}, {label} | {_fmt(p['roll_deg'])} / {_fmt(p['pitch_deg'])} "
                f"({_fmt(ip['roll_deg'])} / {_fmt(ip['pitch_deg'])}) | "
                f"{_fmt(e['max_deg'][0])} / {_fmt(e['rms_deg'][0])}; "
                f"{_fmt(e['max_deg'][1])} / {_fmt(e['rms_deg'][1])} | {est_txt} | {disp} | "
                f"`{r['command']}` |")
    out = ['\n'.join(lines)]
    mm = [(n, lab, v) for n, row in res['scenarios'].items()
          for lab, v in row.get('mismatch', {}).items()]
    if mm:
        rows = ['| scenario | EKF model mismatch | error due to estimation max roll; pitch '
                '[deg] | estimate - truth max roll; pitch [deg] |', '|---|---|---|---|']
        for n, lab, v in mm:
            e = v['error_due_to_estimation']['max_deg']
            est = (v.get('estimation') or {}).get('attitude_error_deg', {})
            rows.append(f"| {n} | {lab} | {_fmt(e[0])}; {_fmt(e[1])} | "
                        f"{_fmt(est.get('roll', {}).get('max'))}; "
                        f"{_fmt(est.get('pitch', {}).get('max'))} |")
        out.append('\n'.join(rows))
    if 'hold' in res:
        rows = ['| velocity hold, 60 s hover, seed | max drift [m] | drift at the end [m] |',
                '|---|---|---|']
        for s, v in res['hold']['seeds'].items():
            rows.append(f"| {s} | {_fmt(v['max_drift_m'])} | {_fmt(v['end_drift_m'])} |")
        out.append('\n'.join(rows))
    return '\n\n'.join(out)


def main(argv=None):
    """Run and print (markdown or JSON)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--scenarios', default=','.join(SCENARIOS))
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--hold-seeds', default='0,1,2,3,4')
    ap.add_argument('--skip', default='', help=f'comma list of {", ".join(MEASUREMENTS)}')
    ap.add_argument('--keep', default=None, help='keep the runs in this directory')
    ap.add_argument('--reuse', action='store_true',
                    help='with --keep: read the runs already there instead of flying them')
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    skip = {s for s in args.skip.split(',') if s}
    if skip - set(MEASUREMENTS):
        ap.error(f'--skip: unknown {sorted(skip - set(MEASUREMENTS))}')
    scenarios = [s for s in args.scenarios.split(',') if s]
    seeds = [int(s) for s in args.hold_seeds.split(',') if s]
    global REUSE
    REUSE = bool(args.reuse and args.keep)
    res = run(scenarios, args.seed, seeds, skip, args.keep)
    res['machine'] = {'python': platform.python_version(), 'cores': os.cpu_count(),
                      'command': ' '.join([os.path.basename(sys.executable), *sys.argv])}
    if args.json:
        print(json.dumps(res, indent=2, default=float))
        return 0
    print(f"Command: `{res['machine']['command']}` (runs in {res['out_dir']})\n")
    print(tables(res))
    return 0


if __name__ == '__main__':
    sys.exit(main())
