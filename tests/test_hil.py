"""``trt hil``: the firmware ELF in simavr flies the plant through the bridge.

One HIL run of ``hover`` (24 s) carries the hover check and the faults, because every HIL second
costs several seconds of wall time in simavr: the attitude check uses t <= 20 s; then the UART1
pty is pulled at 20.5 s (the bridge must reconnect), the bridge stops sending HIL frames for 1 s
of wall time at 21.5 s, and RC frames stop from 22.5 s (the firmware's RC-loss failsafe).
The ``attitude`` comparison against ``trt fly`` (40 s of HIL) is marked ``slow``.
Skipped, with the reason, only if the firmware or the harness cannot be built or simavr is absent.
"""

import csv
import os
import pathlib

import numpy as np
import pytest
from domains import next_domain

# The timeout is a hang guard, not a speed check: HIL ran at 0.07 x real time on a slow machine
# here before simavr's per-cycle interrupt polling was turned off (the fixture took 6 minutes).
pytestmark = [pytest.mark.ros, pytest.mark.simavr, pytest.mark.timeout(1800)]

HOVER_S = 20.0
UNPLUG_AT = 20.5
GAP_AT, GAP_WALL = 21.5, 1.0
RC_DROP = (22.5, 24.0)
FC_TOPICS = ['/trt/fc/actuator_output', '/trt/fc/actuator_output_raw', '/trt/fc/attitude',
             '/trt/fc/rc', '/trt/fc/status', '/trt/fc/timing']


@pytest.fixture(scope='module')
def hil_mod():
    """Build ELF + harness once; skip with the reason if that is impossible."""
    from trt_bringup import hil

    if not os.path.exists('/usr/lib/x86_64-linux-gnu/libsimavr.so') and not any(
            pathlib.Path(p).glob('libsimavr.so*') for p in ('/usr/lib', '/usr/local/lib')):
        pytest.skip('libsimavr is not installed')
    try:
        hil.build()
    except RuntimeError as exc:
        pytest.skip(f'firmware or harness cannot be built: {exc}')
    return hil


@pytest.fixture(scope='module')
def domain():
    """A DDS domain of this module's own (localhost discovery from conftest)."""
    old = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = str(next_domain())
    yield
    if old is not None:
        os.environ['ROS_DOMAIN_ID'] = old


@pytest.fixture(scope='module')
def hover_run(hil_mod, domain, tmp_path_factory):
    """HIL hover with the faults after 20 s (see the module docstring); (summary, out dir)."""
    out = tmp_path_factory.mktemp('hil') / 'hover'
    summary = hil_mod.hil('hover', out_dir=out, duration=RC_DROP[1], build_firmware=False,
                          faults={'unplug_at_s': UNPLUG_AT, 'hil_gap': (GAP_AT, GAP_WALL),
                                  'rc_drop': RC_DROP})
    return summary, out


def _trajectory(out):
    with open(out / 'trajectory.csv') as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def _states(summary):
    return [(t, s) for t, s in summary['hil']['fc_states']]


def test_hil_hover_holds_attitude(hover_run):
    """Ground truth (trajectory.csv from the bag): |roll|, |pitch| < 2 deg over 20 s."""
    summary, out = hover_run
    tr = _trajectory(out)
    m = tr['t'] <= HOVER_S
    worst = np.degrees(max(np.abs(tr['roll'][m]).max(), np.abs(tr['pitch'][m]).max()))
    assert worst < 2.0, f'HIL hover attitude error {worst:.3f} deg'
    assert summary['hil']['armed_at_s'] is not None and summary['hil']['armed_at_s'] < 1.0
    cycles = summary['hil']['firmware_cycles']
    assert cycles['over_budget'] == [], cycles      # no loop's work exceeded 53,333 cycles
    for f in ('summary.json', 'trajectory.csv', 'plots/flight.png', 'bag/metadata.yaml'):
        assert (out / f).exists(), f
    assert summary['sim_time_s'] == pytest.approx(RC_DROP[1], abs=0.01)
    assert not os.path.exists(summary['hil']['pty'] + '-no') and summary['hil']['harness_exit']
    # the hover holds its height; the faults after it end in the firmware's slow descent,
    # which the summary's hover check reports (trt_bringup.checks): its only warning
    z = np.abs(tr['z'] - tr['z'][0])
    assert z[m].max() < 1.0, z[m].max()
    assert [w.split(' by up to ')[0] for w in summary['warnings']] == [
        'the hover changed altitude'] and z[~m].max() > 1.0, summary['warnings']
    assert not summary['complete']
    # the bag holds all of it, the bridge's own topics (outside the recorder's list) too: the
    # firmware's view of the flight from its UART0 telemetry (the bridge's telemetry_port)
    run = summary['run']
    fc_topics = sorted(t for t in run['published'] if t.startswith('/trt/fc/'))
    assert fc_topics == FC_TOPICS, fc_topics
    repeats = run.get('repeats_not_recorded') or {}
    for t in FC_TOPICS:  # (a message byte for byte its topic's previous one is written once)
        heard = run['recorded'][t] + repeats.get(t, 0)
        assert run['published'][t] == heard and run['recorded'][t] > 0, (
            t, run['published'][t], run['recorded'][t], repeats.get(t, 0))
    # the firmware's ATTITUDE (MAVLink FRD/NED, back in thesis angles) follows the truth
    from trt_bringup import bagio

    att = bagio.read_bag(out / 'bag', topics=['/trt/fc/attitude'])['/trt/fc/attitude']
    valid = np.asarray(att['valid'], bool)
    assert not valid[0] and valid[-1]  # no estimate before the calibration (values NaN)
    assert np.isnan(att['euler.x'][~valid]).all()
    m = (att.t <= HOVER_S) & valid
    assert m.sum() > 100
    assert np.degrees(np.abs(att['euler.x'][m]).max()) < 3.0


def test_pty_unplugged_bridge_reconnects(hover_run):
    """The UART1 pty closed and replaced: the bridge reopens it, link_stats counts it."""
    from trt_bringup import bagio

    summary, out = hover_run
    assert summary['hil']['harness_unplugs'] == 1
    assert summary['hil']['link']['reconnects'] >= 1
    assert summary['hil']['link']['port_errors'] >= 1
    stats = bagio.read_bag(out / 'bag', topics=['/trt/link_stats'])['/trt/link_stats']
    assert int(np.max(stats['reconnects'])) >= 1
    # and the flight went on to the end in lockstep with the firmware
    assert summary['hil']['answers'] >= int(RC_DROP[1] * 300) - 5


def test_rc_loss_enters_failsafe(hover_run):
    """No RC frame for 0.5 s of HIL periods -> the firmware reports FAILSAFE (controls[6])."""
    summary, _ = hover_run
    fs = [t for t, s in _states(summary) if s == 'failsafe' and t >= RC_DROP[0]]
    assert fs, _states(summary)
    assert RC_DROP[0] + 0.5 - 0.02 <= fs[0] <= RC_DROP[0] + 0.5 + 0.05


def test_missing_hil_frames_enter_failsafe(hover_run):
    """No HIL frames for > 0.5 s of wall time while armed -> FAILSAFE.

    fc_states lists state *changes* (stamped with the plant time of the answer); the state in
    effect over the gap is the last change at or before GAP_AT plus the changes inside it. The
    pty unplug at 20.5 s already stops the HIL frames for longer than 0.5 s of firmware loops,
    so the firmware can already be in FAILSAFE at GAP_AT; the gap then restarts its recovery:
    ARMED comes back only 1 s (2 x 0.5 s of valid RC and HIL frames) of plant time after the
    gap (plant time stands still while the bridge drops the frames).
    """
    summary, _ = hover_run
    assert summary['hil']['blocked_imu_samples'] >= 1
    changes = _states(summary)
    in_effect = ([s for t, s in changes if t <= GAP_AT][-1:]
                 + [s for t, s in changes if GAP_AT < t < RC_DROP[0]])
    assert 'failsafe' in in_effect, changes
    back = [t for t, s in changes if s == 'armed' and t > GAP_AT]
    assert back and back[0] >= GAP_AT + 1.0 - 0.02, changes


@pytest.mark.slow
def test_hil_attitude_matches_trt_fly(hil_mod, domain, tmp_path):
    """Fig. 6.1 under HIL: peak roll, pitch and displacement within 10 % of ``trt fly``."""
    h = hil_mod.hil('attitude', out_dir=tmp_path / 'hil', build_firmware=False,
                    telemetry=False)
    rows = hil_mod.compare_with_fly(h, 'attitude')
    table = '\n'.join(f"{r['metric']:<28} hil {r['hil']:9.4f}  fly {r['fly']:9.4f}  "
                      f"{100 * r['relative']:+6.1f} %" for r in rows)
    print(table)
    bad = [r for r in rows if abs(r['relative']) > 0.10]
    assert not bad, table


def test_cli_compare_prints_hil_next_to_trt_fly(hil_mod, domain, tmp_path):
    """``trt hil hover --compare``: the HIL run and its ``trt fly`` twin side by side."""
    import json
    import subprocess

    res = subprocess.run(['trt', 'hil', 'hover', '--duration', '2', '--no-build', '--compare',
                          '--out', str(tmp_path / 'run')], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert 'trt fly' in res.stdout and 'peak_roll_deg.abs' in res.stdout, res.stdout
    assert (tmp_path / 'run' / 'trt_fly' / 'summary.json').exists()
    saved = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    assert [r['metric'] for r in saved['compare']][:2] == ['peak_roll_deg.abs',
                                                           'peak_pitch_deg.abs']
