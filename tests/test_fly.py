"""``trt fly``: every built-in scenario, the bag's completeness, outputs, bad input, processes."""

import csv
import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from trt_bringup import bagio, scenario
from trt_bringup.fly import fly, parse_effects

pytestmark = pytest.mark.ros


@pytest.fixture
def domain(ros_env):
    """Run the in-process graph on the test's own DDS domain."""
    old = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = ros_env['ROS_DOMAIN_ID']
    yield ros_env
    if old is not None:
        os.environ['ROS_DOMAIN_ID'] = old


def _check_outputs(out, summary):
    """The run directory holds a readable bag, the CSV at 100 Hz, plots and the summary."""
    assert (out / 'bag' / 'metadata.yaml').is_file()
    assert json.loads((out / 'summary.json').read_text())['scenario'] == summary['scenario']
    with open(out / 'trajectory.csv') as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ['t', 'x', 'y', 'z', 'roll', 'pitch', 'yaw', 'p', 'q', 'r',
                       'F1', 'F2', 'F3', 'a1', 'a2', 'a3']
    t = np.array([float(r[0]) for r in rows[1:]])
    assert np.allclose(np.diff(t), 0.01)
    for name in ('flight.png', 'path3d.png'):
        assert (out / 'plots' / name).stat().st_size > 10_000


def test_bag_holds_every_message_published(domain, tmp_path, monkeypatch):
    """The recorder loses nothing: per-topic bag counts equal what the nodes published.

    And the bag reads back as numpy columns (``trt_common.cdr_columns``) exactly as rosbags
    decodes it message by message.
    """
    summary = fly('hover', out_dir=tmp_path / 'run', duration=2.0)
    published = {t: n for t, n in summary['run']['published'].items() if t != '/parameter_events'}
    recorded = summary['run']['recorded']
    for topic, n in published.items():
        assert recorded[topic] == n, topic
    info = bagio.bag_info(tmp_path / 'run' / 'bag')
    for topic, n in published.items():
        assert info['topics'][topic]['count'] == n, topic
    imu = bagio.read_bag(tmp_path / 'run' / 'bag', topics=['/trt/imu'])['/trt/imu']
    assert len(np.unique(imu['header.stamp.sec'] * 10**9 + imu['header.stamp.nanosec'])) == 601
    _check_outputs(tmp_path / 'run', summary)
    _check_columns(tmp_path / 'run' / 'bag', monkeypatch)
    assert summary['complete'] and summary['warnings'] == []
    assert summary['metrics']['controller']['final_mode'] == 'active'


def _check_columns(bag, monkeypatch):
    """Every topic of the bag reads as columns, and as rosbags' message-by-message values."""
    decoded = []
    columns = bagio._columns
    monkeypatch.setattr(bagio, '_columns', lambda ts, t, raws: decoded.append(t) or columns(
        ts, t, raws))
    fast = bagio.read_bag(bag)
    slow = bagio.read_bag(bag, columns=False)
    assert sorted(decoded) == sorted(s.msgtype for s in fast.values() if len(s))
    assert fast.keys() == slow.keys()
    for topic, f in fast.items():
        s = slow[topic]
        assert f.fields.keys() == s.fields.keys(), topic
        assert np.array_equal(f.t, s.t) and np.array_equal(f.log_t, s.log_t), topic
        for key, v in s.fields.items():               # (an invalid estimate is NaN)
            assert f[key].dtype == v.dtype and np.array_equal(
                f[key], v, equal_nan=v.dtype.kind in 'fc'), (topic, key)


def test_realtime_flight_answers_every_sample_and_loses_nothing(domain, tmp_path):
    """``--realtime``: the IMU goes out first and the rest after the command, none lost.

    Every ground-truth and ``/clock`` period of the flight is in the bag (the plant's
    deferred messages are published, the last one at the end of the run), and the bag holds
    exactly what was published. No wall-time bound is checked (speed is for benchmarks/).
    """
    summary = fly('hover', out_dir=tmp_path / 'run', duration=1.5, realtime=True)
    run = summary['run']
    published = {t: n for t, n in run['published'].items() if t != '/parameter_events'}
    for topic, n in published.items():
        assert run['recorded'][topic] == n, topic
    bag = bagio.read_bag(tmp_path / 'run' / 'bag',
                         topics=['/trt/imu', '/trt/ground_truth', '/clock'])
    stamps = {t: set((d['header.stamp.sec'] * 10**9 + d['header.stamp.nanosec']).tolist())
              for t, d in bag.items() if t != '/clock'}
    clock = set((bag['/clock']['clock.sec'] * 10**9 + bag['/clock']['clock.nanosec']).tolist())
    assert len(stamps['/trt/imu']) == run['periods'] + 1
    assert stamps['/trt/ground_truth'] == stamps['/trt/imu'] == clock
    assert summary['metrics']['peak_roll_deg']['abs'] < 5.0          # it hovered
    _check_outputs(tmp_path / 'run', summary)


def test_recorder_hears_each_message_after_the_next_stage(domain, tmp_path, monkeypatch):
    """Each IMU sample reaches the estimator, and each command the plant, before the recorder.

    Its subscriptions are made last, so its callbacks queue last: it never sits between a
    message and the node that acts on it (in real time that would add its callback to the
    IMU -> command latency). The first period is not checked: its messages can still arrive
    through the DDS transport, in either order, a few milliseconds apart.
    """
    from trt_bringup.recorder_node import RecorderNode
    from trt_control.estimator_node import EstimatorNode
    from trt_sim.plant_node import PlantNode

    seen = {'/trt/imu': [0, 0], '/trt/actuator_command': [0, 0]}
    late = []

    def consumer(cls, name, topic):
        original = getattr(cls, name)

        def wrapped(self, msg):
            seen[topic][0] += 1
            return original(self, msg)
        monkeypatch.setattr(cls, name, wrapped)

    consumer(EstimatorNode, '_on_imu', '/trt/imu')
    consumer(PlantNode, '_on_command', '/trt/actuator_command')
    on_message = RecorderNode._on_message

    def recorded(self, topic, data):
        if topic in seen:
            seen[topic][1] += 1
            if seen[topic][1] > max(seen[topic][0], 1):
                late.append((topic, seen[topic][1]))
        return on_message(self, topic, data)
    monkeypatch.setattr(RecorderNode, '_on_message', recorded)
    fly('hover', out_dir=tmp_path / 'run', duration=0.5)
    assert all(n[1] >= 150 for n in seen.values()), seen
    assert late == []


def test_the_graph_waits_until_every_subscription_is_matched(domain):
    """The plant starts only once each publisher has all the graph's readers of its topic.

    A reader that can never match (reliable reader, best-effort writer) is a clear error.
    """
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Empty

    from trt_bringup.fly import wait_for_graph
    from trt_common.node_params import make_executor

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(domain['ROS_DOMAIN_ID']))
    try:
        a, b = (rclpy.create_node(n, context=ctx) for n in ('a', 'b'))
        ex = make_executor(ctx)
        for n in (a, b):
            ex.add_node(n)
        best = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        reliable = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
        pub = a.create_publisher(Empty, '/trt/x', reliable)
        for node in (a, b):
            node.create_subscription(Empty, '/trt/x', lambda _m: None, best)
        wait_for_graph(ex, [a, b])
        assert pub.get_subscription_count() == 2
        a.create_publisher(Empty, '/trt/y', best)
        b.create_subscription(Empty, '/trt/y', lambda _m: None, reliable)
        with pytest.raises(RuntimeError, match=r"\['/trt/y'\]"):
            wait_for_graph(ex, [a, b], timeout_s=0.5)
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('ideal', [False, True])
def test_realtime_plant_sends_first_what_the_controller_reads(ideal):
    """The stream the controller's attitude comes from is in the plant's ``realtime_first``.

    Otherwise, in real time, that stream would wait for a command that waits for it, and each
    command would reach the plant one period late.
    """
    from trt_bringup.fly import run_parameters
    from trt_common.node_params import load_defaults
    from trt_sim.plant_node import CONFIG_DIR
    params = run_parameters(scenario.load('hover'), ideal_sensors=ideal, realtime=True)
    first = params['plant'].get(
        'realtime_first', load_defaults(CONFIG_DIR / 'plant.yaml', 'plant')['realtime_first'])
    source = params['controller'].get('attitude_source', 'estimator')
    assert ('ground_truth' if source == 'ground_truth' else 'imu') in first
    assert source == ('ground_truth' if ideal else 'estimator')



def test_attitude_scenario_matches_the_thesis_signs(domain, tmp_path):
    """Fig. 6.1 with ideal sensors on the thesis model: -roll moves +y, +pitch moves +x."""
    s = fly('attitude', out_dir=tmp_path / 'run', ideal_sensors=True,
            effects=parse_effects('none'), duration=31.0)
    m = s['metrics']
    assert 0.5 < abs(m['peak_roll_deg']['min']) < 1.5        # thesis: about 0.8 deg
    assert 0.8 < m['peak_pitch_deg']['max'] < 2.0            # thesis: about 1.4 deg
    assert m['displacement_m']['y'] > 0.5 and m['displacement_m']['x'] > 1.0
    assert s['run']['commands_rejected'] == 0


#: Peak |roll|, |pitch| [deg] a scenario's setpoints ask for (its YAML), and how far from it
#: the flown peak may be: the controller alone overshoots sec. 5.8's sine by its gain (1.11).
#: In ``altitude`` the altitude hold flies on the EKF's height and climb rate; on the raw
#: barometer (0.1 m noise) its thrust corrections pitched the body by up to 0.7 deg.
SETPOINT_PEAKS = {'attitude': ((0.8, 1.4), 0.4), 'pitch-tracking': ((0.0, 5.73), 1.2),
                  'hover': ((0.0, 0.0), 0.5), 'tilt': ((0.0, 0.0), 0.5),
                  'altitude': ((0.0, 0.0), 0.5)}


@pytest.mark.parametrize('name', ['attitude', 'hover', 'tilt', 'altitude', 'pitch-tracking'])
def test_builtin_scenarios_fly_with_the_estimator(domain, tmp_path, name):
    """Each built-in scenario flies end to end with sensors, the EKF and rotor drag.

    The EKF's estimation error (``metrics.estimation``, estimate minus truth from the bag):
    roll and pitch within 0.5 deg, RMS within 0.2 deg. Its floor is the accelerometer's bias
    random walk seen as a tilt (b / g: 1e-3 m/s^2/sqrt(s) over 40 s is 0.04 deg) and the
    level-start assumption; the goals (0.3 deg, 0.1 deg RMS, benchmarks/) are tighter. The
    flown peaks are those the setpoints ask for (the complementary filter's were off by 2 to
    5 deg). No covariance reset, every estimate after the start hold valid.
    """
    summary = fly(name, out_dir=tmp_path / name)
    m = summary['metrics']
    assert summary['sim_time_s'] >= summary['duration_s'] - 1e-6
    assert summary['options']['estimator'] == 'ekf'
    (roll, pitch), tol = SETPOINT_PEAKS[name]
    assert abs(m['peak_roll_deg']['abs'] - roll) < tol
    assert abs(m['peak_pitch_deg']['abs'] - pitch) < tol
    est = m['estimation']
    assert est['estimator'] == 'ekf' and est['resets'] == 0
    assert est['valid_fraction'] > 1.0 - 0.52 / summary['duration_s']     # (the 0.5 s hold)
    for axis in ('roll', 'pitch'):
        assert est['attitude_error_deg'][axis]['max'] < 0.5, est
        assert est['attitude_error_deg'][axis]['rms'] < 0.2, est
    assert summary['run']['controller_mode'] == 'active'
    assert summary['run']['commands_rejected'] == 0
    if name == 'altitude':       # on the EKF's height: 0.04 m; on the raw barometer 0.39 m
        assert m['altitude_hold']['max_abs_error_m'] < 0.1
    _check_outputs(tmp_path / name, summary)


@pytest.mark.parametrize('name', ['tilt', 'altitude', 'pitch-tracking'])
def test_builtin_scenarios_on_the_thesis_model(domain, tmp_path, name):
    """Ideal sensors, thesis model: the chapter 6 / sec. 5.8 behaviour."""
    s = fly(name, out_dir=tmp_path / name, ideal_sensors=True, effects=parse_effects('none'))
    m = s['metrics']
    if name in ('tilt', 'altitude'):   # sec. 6.2 / 6.3: motion by motor tilt, body level
        assert m['max_tilt_deg'] > 1.0
        assert m['max_horizontal_excursion_m'] > 1.0
        assert m['peak_roll_deg']['abs'] < 0.5 and m['peak_pitch_deg']['abs'] < 0.5
    if name == 'altitude':             # sec. 6.3: 2 m held during the tilt motion
        assert m['altitude_hold']['setpoint_m'] == pytest.approx(2.0)
        assert m['altitude_hold']['max_abs_error_m'] < 0.1
    if name == 'pitch-tracking':       # sec. 5.8: 0.1 rad sine tracked, with some lag
        assert 0.08 < np.radians(m['peak_pitch_deg']['abs']) < 0.13
        for w in ('0:pitch_deg', '1:pitch_deg'):
            tracking = m['windows'][w]['tracking']
            assert 1.0 < tracking['phase_lag_deg'] < 15.0 and 0.8 < tracking['gain'] < 1.3
        _compare_with_the_controller_alone(m['windows']['0:pitch_deg']['tracking'],
                                           scenario.load(name).segments[0])


def _compare_with_the_controller_alone(tracking, segment):
    """The graph adds to the controller's own lag only the delays of its signal path.

    ``trt_control.closed_loop`` (the controller and the plant, no ROS) flies the same first
    sine period from rest and is measured the same way: the gain must agree, and the graph
    lags by the 50 Hz RC frame's hold (half a frame, 10 ms) plus about a control period of
    transport (3.3 ms), 1.0 deg at 0.25 Hz. Each extra period of delay would add 0.3 deg.
    """
    import math

    from trt_control import closed_loop, lqr
    from trt_control.controller import Setpoint

    t0, t1, amp = segment.t0, segment.t1, math.radians(segment.amplitude)
    period = t1 - t0

    def setpoint(t):
        return Setpoint(pitch=amp * math.sin(2 * math.pi * (t - t0) / period)
                        if t0 <= t < t1 else 0.0)

    tr = closed_loop.run_closed_loop(lqr.design_from_config(), t1 + 0.1, setpoint_fn=setpoint)
    m = (tr.t >= t0) & (tr.t < t1)
    lag, gain = closed_loop.phase_lag(tr.t[m] - t0, amp * np.sin(2 * np.pi * (tr.t[m] - t0)
                                                                 / period),
                                      tr.euler[m, 1], period)
    extra_ms = (tracking['phase_lag_deg'] - lag) / 360 * period * 1e3
    assert tracking['gain'] == pytest.approx(gain, rel=0.01)
    assert 8.0 < extra_ms < 17.0, (tracking, lag, extra_ms)


def test_start_hold_parameters_cover_every_node():
    """Processes started in any order: the plant waits for all, the recorder resumes it."""
    from trt_bringup.fly import start_hold_parameters

    assert start_hold_parameters(['estimator', 'recorder'], listeners=['trt_fly']) == {
        'plant': {'wait_for_nodes': 'estimator recorder trt_fly', 'start_paused': True},
        'recorder': {'resume_plant': '/plant/step', 'wait_for_nodes': 'plant estimator'}}
    assert start_hold_parameters(['estimator']) == {'plant': {'wait_for_nodes': 'estimator'}}


def test_bad_scenario_is_refused_before_anything_starts(tmp_path):
    """An unknown channel names the segment; nothing is created."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('duration_s: 5\nsegments:\n  - {channel: warp, shape: sine, t0: 0, t1: 1,'
                   ' amplitude: 1}\n')
    out = tmp_path / 'out'
    proc = subprocess.run([shutil.which('trt'), 'fly', str(bad), '--out', str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert 'segment 0' in proc.stderr and 'warp' in proc.stderr
    assert not out.exists()


def test_processes_mode_kill_estimator_enters_failsafe(domain, tmp_path):
    """--processes: killing the estimator mid-run puts the controller in failsafe; bag closes."""
    summary = fly('hover', out_dir=tmp_path / 'run', processes=True, duration=2.5,
                  kill=('estimator', 1.5))
    assert summary['run']['killed']['node'] == 'estimator'
    series = bagio.read_bag(tmp_path / 'run' / 'bag', topics=['/trt/controller_status'])
    status = series['/trt/controller_status']
    t_kill = summary['run']['killed']['t_sim_s']
    hold = 0.5                                               # sim.yaml hold_s: calibration
    before = status['mode'][(status.t > hold + 0.1) & (status.t < t_kill - 0.2)]
    after = status['mode'][status.t > t_kill + 0.2]
    assert len(before) > 100 and set(before.tolist()) == {1}   # MODE_ACTIVE
    assert len(after) > 10 and set(after.tolist()) == {2}    # MODE_FAILSAFE
    _check_outputs(tmp_path / 'run', summary)
    first = {t: float(s.t[0]) for t, s in bagio.read_bag(tmp_path / 'run' / 'bag').items()
             if len(s) and t != '/trt/odometry/estimate'}   # (that one: once valid)
    # the recorder held period 0 for all
    assert max(first.values()) <= 2 / 300 + 1e-9, first
    # ... and the run reports it (summary and the terminal table), from the bag
    c = summary['metrics']['controller']
    [entry] = c['failsafe_entries_t_s']
    assert c['final_mode'] == 'failsafe' and t_kill < entry < t_kill + 0.2
    assert c['modes']['failsafe'] >= 2.5 - entry - 0.01
    # a killed node is not a clean run: a warning, not complete (exit status 1)
    assert not summary['complete']
    assert summary['warnings'][0] == f'estimator was killed at t = {t_kill:.3f} s (--kill)'
    from trt_bringup.fly_cli import render_table
    assert f'failsafe in flight from t = {entry:.3f} s' in render_table(summary)


def test_processes_mode_killed_controller_stalls_and_says_so(domain, tmp_path):
    """Lockstep without its controller stops: the outputs so far, a warning, exit status 1."""
    out = tmp_path / 'run'
    proc = subprocess.run([shutil.which('trt'), 'fly', 'hover', '--processes', '--duration',
                           '3', '--kill', 'controller@1.5', '--out', str(out), '--json'],
                          capture_output=True, text=True, timeout=300, env=domain)
    assert proc.returncode == 1, proc.stderr
    summary = json.loads(proc.stdout)
    assert not summary['complete'] and 1.5 <= summary['run']['stalled_at_s'] < 1.6
    assert summary['warnings'][0].startswith('controller was killed at t = 1.5')
    assert 'the graph stopped at t = 1.5' in summary['warnings'][1]
    assert 'controller was killed' in proc.stderr and 'Traceback' not in proc.stderr
    _check_outputs(out, summary)


def test_the_plant_holds_at_the_end_period():
    """The end hook holds the plant at the period that ends the run, then completes."""
    from trt_bringup.fly import Progress, _end_future

    class Plant:
        paused = False

        def __init__(self):
            self.core = type('Core', (), {'time_ns': 0})()
            self.schedule = type('Schedule', (), {'on_published': []})()
            self.published = 0

        def publish(self):
            self.published += 1
            for callback in self.schedule.on_published:
                callback(self.published, self.core.time_ns)

    plant = Plant()
    done = _end_future(plant, 10, Progress(1.0, False))
    plant.publish()
    assert not done.done() and not plant.paused
    plant.core.time_ns = 10
    plant.publish()
    assert done.done() and plant.paused and plant.published == 2


def test_run_warnings_name_what_is_missing():
    """A lost message, a bag that ends early, a stall: one sentence each; none when whole."""
    from trt_bringup.fly import run_warnings
    from trt_bringup.scenario import load

    scn = load('hover')
    whole = {'sim_time_s': 4.0, 'published': {'/trt/imu': 1201, '/clock': 1201},
             'recorded': {'/trt/imu': 1201, '/clock': 1201}}
    assert run_warnings(scn, whole, {'end_s': 4.0}) == []
    lost = dict(whole, recorded={'/trt/imu': 1200, '/clock': 1201})
    assert run_warnings(scn, lost, {'end_s': 4.0}) == [
        '/trt/imu: 1201 messages published, 1200 in the bag']
    short = dict(whole, published=None, recorded=None,
                 killed={'node': 'recorder', 't_sim_s': 1.5})
    killed, w = run_warnings(scn, short, {'end_s': 1.6})
    assert killed == 'recorder was killed at t = 1.500 s (--kill)'
    assert 'the bag ends at t = 1.600 s' in w and 'recorder was killed' in w
    died = dict(whole, sim_time_s=2.0, published=None, recorded=None, died=[
        {'node': 'recorder', 't_sim_s': 2.0, 'returncode': 1,
         'last_log_line': 'OSError: [Errno 28] No space left on device'}],
        stop_failures=['pilot exited with SIGSEGV when stopped'])
    assert run_warnings(scn, died, {'end_s': 1.9}) == [
        'recorder died at t = 2.000 s (exit status 1): OSError: [Errno 28] No space left on '
        'device', 'pilot exited with SIGSEGV when stopped',
        'the run ended at t = 2.000 s of 20 s (without the recorder)',
        'the bag ends at t = 1.900 s, the run at 2.000 s (the recorder died)']
    stall = dict(whole, sim_time_s=1.5, stalled_at_s=1.5, published=None, recorded=None)
    [w] = run_warnings(scn, stall, {'end_s': 1.5})
    assert w.startswith('the graph stopped at t = 1.500 s of 20 s')
    [w] = run_warnings(scn, whole, {'end_s': 4.0, 'late_topics': {'/trt/imu': 3.38}})
    assert w == 'the bag misses the start of /trt/imu (from 3.38 s)'
    [w] = run_warnings(scn, dict(whole, foreign_publishers={'/clock': 1}), {'end_s': 4.0})
    assert 'other processes published' in w and '/clock: 1' in w and 'ROS_DOMAIN_ID' in w


def test_trt_fly_prints_one_json_object_or_the_table(domain, tmp_path, capfd):
    """``trt fly --json``: one JSON object on stdout; without it the table, the bar to the end."""
    from trt_bringup import cli

    assert cli.main(['fly', 'hover', '--duration', '1', '--out', str(tmp_path / 'j'),
                     '--json']) == 0
    out = capfd.readouterr().out
    summary = json.loads(out)
    assert summary['complete'] and out.count('\n') == 1
    assert json.loads((tmp_path / 'j' / 'summary.json').read_text())['sim_time_s'] == 1.0
    assert cli.main(['fly', 'hover', '--duration', '1', '--out', str(tmp_path / 't')]) == 0
    captured = capfd.readouterr()
    for line in (r'sim / wall time +1\.00 s', r'peak_roll_deg +abs \d',
                 'controller +active at the end'):
        assert re.search(line, captured.out), line
    assert re.search(r'100%.*\| 1\.0/1\.0 sim s', captured.err), captured.err


def test_ctrl_c_leaves_a_readable_bag_and_says_where(domain, tmp_path):
    """SIGINT mid-flight: exit status 130, the message names the bag, the bag reads."""
    import signal
    import time

    out = tmp_path / 'run'
    # A shell that starts the tests in the background (CI) makes them ignore SIGINT, and its
    # children would too: the child gets the default disposition back, as in a terminal.
    proc = subprocess.Popen([shutil.which('trt'), 'fly', 'hover', '--duration', '600', '--out',
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=domain,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # Some seconds of flight in the bag: 1 MB of it (about 0.4 MB per sim second, 300 IMU
    # samples a second), whatever the machine's speed; the deadline only bounds a failure.
    deadline = time.monotonic() + 300
    while sum(p.stat().st_size for p in out.glob('bag/*.mcap')) < 1_000_000:
        assert proc.poll() is None and time.monotonic() < deadline, 'no flight recorded'
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert f'the bag so far is in {out / "bag"}' in err and 'trt plot' in err
    imu = bagio.read_bag(out / 'bag', topics=['/trt/imu'])['/trt/imu']
    assert len(imu) > 300


def _topic_hashes(bag):
    """Per topic: message count and the SHA-256 of its messages' bytes, in bag order."""
    import hashlib

    from rosbags.rosbag2 import Reader

    out = {}
    with Reader(bag) as reader:
        for conn, _t, raw in reader.messages():
            n, h = out.setdefault(conn.topic, [0, hashlib.sha256()])
            out[conn.topic][0] = n + 1
            h.update(raw)
    return {t: (n, h.hexdigest()) for t, (n, h) in out.items()}


def test_lockstep_runs_are_deterministic_and_the_seed_matters(domain, tmp_path):
    """Two composed runs with one seed record the same bytes on every topic.

    Another seed changes the sensor noise (and so what the estimator and controller did), not
    the clock.
    """
    runs = [tmp_path / name for name in ('a', 'b', 'c')]
    for out, seed in zip(runs, (0, 0, 1)):
        fly('attitude', out_dir=out, duration=3.0, seed=seed)
    a, b, c = (_topic_hashes(out / 'bag') for out in runs)
    assert a == b and len(a) >= 10
    assert a['/clock'] == c['/clock']
    for topic in ('/trt/imu', '/trt/attitude', '/trt/actuator_command', '/trt/ground_truth'):
        assert a[topic][0] == c[topic][0] and a[topic][1] != c[topic][1], topic


@pytest.mark.parametrize('t', [-1.0, 0.0, 20.0, 99.0])
def test_kill_outside_the_run_is_refused_before_anything_starts(tmp_path, t):
    with pytest.raises(ValueError, match=r'--kill: estimator@.* is not within the run'):
        fly('hover', out_dir=tmp_path / 'run', processes=True, kill=('estimator', t))
    assert not (tmp_path / 'run').exists()


def test_a_composed_run_that_gets_no_command_stops_and_says_so(domain, tmp_path, monkeypatch):
    """No controller in the stack: the lockstep plant waits; after STALL_S the run ends."""
    import trt_bringup.fly as fly_mod

    monkeypatch.setattr(fly_mod, 'STALL_S', 1.0)
    summary = fly('hover', out_dir=tmp_path / 'run', duration=5.0, stack=lambda ctx, p: [])
    assert not summary['complete'] and summary['run']['stalled_at_s'] == 0.0
    assert summary['warnings'][0].startswith('the graph stopped at t = 0.000 s of 5 s')
    assert (tmp_path / 'run' / 'summary.json').is_file()


def test_velocity_hold_in_the_graph_stops_a_push(domain, tmp_path):
    """A scenario's ``velocity_hold: true`` reaches the controller through ``trt fly``.

    A sideways push (rear rotor tilted 3 deg, 1 to 3 s), then the sticks centred. Without the
    hold only the rotor drag slows the vehicle (1 / (c g) = 3.4 s; the EKF's tilt error
    keeps some of it going): about half the push's speed is left at 8 s. With it, the hold
    nulls the EKF's velocity, so what is left is that estimate's error, 0.01 to 0.05 m/s
    (docs/ESTIMATOR.md): under 0.05 m/s and under half of the speed without the hold.
    """
    from trt_bringup.scenario import from_dict

    def push(hold):
        return from_dict({'duration_s': 8, 'velocity_hold': hold, 'segments': [
            {'channel': 'sideways_deg', 'shape': 'pulse', 't0': 1, 't1': 3, 'amplitude': 3}]},
            name=f'push-{hold}')

    speeds = {}
    for hold in (False, True):
        s = fly(push(hold), out_dir=tmp_path / str(hold))
        assert s['complete'], s['warnings']
        gt = bagio.read_bag(tmp_path / str(hold) / 'bag',
                            topics=[bagio.GROUND_TRUTH])[bagio.GROUND_TRUTH]
        v = np.hypot(gt['velocity.x'], gt['velocity.y'])
        speeds[hold] = (v[(gt.t > 2.9) & (gt.t < 3.1)].max(), v[-1])
    peak, end = speeds[False]
    assert peak > 0.1 and end > 0.3 * peak                    # drag alone
    assert speeds[True][1] < min(0.05, 0.5 * end)               # the hold
