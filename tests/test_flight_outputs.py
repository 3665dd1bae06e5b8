"""What a ``trt fly`` run leaves for its readers, checked as they would read it.

The report in a real browser, odometry and /tf in the bag (decoded by rosbags, against
trajectory.csv), the sensor covariances, the shipped viewer layouts.

One short flight (module fixture: a roll sine, then a forward tilt, as fig. 6.1 and 6.2 in
6 s) serves every test.
"""

import json
import os
import pathlib
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from domains import next_domain
from rosbags.rosbag2 import Reader

from trt_bringup import bagio, msgdefs, odometry, report
from trt_bringup.fly import fly, load_sim_params

pytestmark = pytest.mark.ros

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAYOUTS = ROOT / 'ros2_ws' / 'src' / 'trt_bringup' / 'layouts'
CHROMIUM, DRIVER = shutil.which('chromium'), shutil.which('chromedriver')
RATE = load_sim_params()['recorder']['derive_rate_hz']      # [Hz] of the derived topics


SCENARIO = """description: roll sine, then a forward tilt (report and frames test)
duration_s: 6
initial: {position_m: [0, 0, 1], attitude_deg: [0, 0, 0]}
segments:
  - {channel: roll_deg,    shape: sine, t0: 1, t1: 4, amplitude: 5}
  - {channel: forward_deg, shape: step, t0: 4, t1: 6, amplitude: 3}
"""


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    """A 6 s flight (sensor models and estimator), on its own DDS domain."""
    base = tmp_path_factory.mktemp('flight')
    (base / 'frames.yaml').write_text(SCENARIO)
    out = base / 'run'
    old = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = str(next_domain())
    try:
        summary = fly(str(base / 'frames.yaml'), out_dir=out)
    finally:
        if old is not None:
            os.environ['ROS_DOMAIN_ID'] = old
    assert summary['complete'], summary['warnings']
    return out, summary


def _messages(bag, topic):
    """(log time [ns], decoded message) of every message of ``topic``, by rosbags."""
    ts = msgdefs.make_typestore()
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        assert conns, f'{topic} not in the bag'
        for c in conns:                                  # (the bag's own definitions)
            msgdefs.register_msgdef(ts, c.msgtype, c.msgdef.data)
        return [(t, ts.deserialize_cdr(raw, c.msgtype))
                for c, t, raw in reader.messages(connections=conns)]


def _csv(out):
    data = np.loadtxt(out / 'trajectory.csv', delimiter=',', skiprows=1)
    return {name: data[:, i] for i, name in enumerate(bagio.CSV_HEADER.split(','))}


def _stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _euler(q):
    """Thesis Euler angles (eq. 3.2) of a geometry_msgs quaternion."""
    c = odometry.rotate_matrix((q.w, q.x, q.y, q.z))
    return (np.arctan2(-c[1, 2], c[2, 2]), np.arcsin(c[0, 2]), np.arctan2(-c[0, 1], c[0, 0]))


def test_ground_truth_odometry_matches_trajectory_csv(run):
    """Pose and body rates of /trt/odometry/ground_truth are trajectory.csv's, at RATE."""
    out, _summary = run
    msgs = _messages(out / 'bag', odometry.ODOMETRY_TRUTH)
    csv = _csv(out)
    t = np.array([_stamp(m) for _t, m in msgs])
    assert np.allclose(np.diff(t), 1 / RATE, atol=2e-3)        # of sim time
    assert len(msgs) == pytest.approx(6.0 * RATE, abs=2)
    for _t, m in msgs:
        assert (m.header.frame_id, m.child_frame_id) == ('world', 'base_link')
    inside = (t >= csv['t'][0]) & (t <= csv['t'][-1])
    pos = np.array([[m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z]
                    for _t, m in msgs])[inside]
    for i, axis in enumerate('xyz'):
        assert np.allclose(pos[:, i], np.interp(t[inside], csv['t'], csv[axis]), atol=2e-3)
    eul = np.array([_euler(m.pose.pose.orientation) for _t, m in msgs])[inside]
    rates = np.array([[m.twist.twist.angular.x, m.twist.twist.angular.y,
                       m.twist.twist.angular.z] for _t, m in msgs])[inside]
    for i, name in enumerate(('roll', 'pitch', 'yaw')):
        assert np.allclose(eul[:, i], np.interp(t[inside], csv['t'], csv[name]), atol=2e-3)
        assert np.allclose(rates[:, i], np.interp(t[inside], csv['t'], csv['pqr'[i]]),
                           atol=0.05)
    assert np.ptp(eul[:, 0]) > np.radians(3)                     # the scenario rolls


def test_tf_has_the_body_and_three_tilting_rotors(run):
    """/tf: world -> base_link (the truth) and base_link -> rotor_i turned by the tilt."""
    out, _summary = run
    from trt_sim.params import default_params

    arms = default_params().arms
    msgs = _messages(out / 'bag', odometry.TF_TOPIC)
    csv = _csv(out)
    assert len(msgs) == pytest.approx(6.0 * RATE, abs=2)
    tilts = []
    for _t, m in msgs:
        frames = [(tr.header.frame_id, tr.child_frame_id) for tr in m.transforms]
        assert frames == [('world', 'base_link'), ('base_link', 'rotor_1'),
                          ('base_link', 'rotor_2'), ('base_link', 'rotor_3')]
        body = m.transforms[0].transform.translation
        tilt = []
        for i, tr in enumerate(m.transforms[1:]):
            tt = tr.transform.translation
            assert np.allclose([tt.x, tt.y, tt.z], arms[i])
            q = tr.transform.rotation
            # Ry(a) for rotors 1 and 2 (y component), Rx(a) for rotor 3 (x component)
            assert (q.x if i < 2 else q.y) == 0.0 and q.z == 0.0
            tilt.append(2 * np.arctan2(q.y if i < 2 else q.x, q.w))
        tilts.append(tilt)
        t = _stamp(m.transforms[0])
        if csv['t'][0] <= t <= csv['t'][-1]:
            assert body.z == pytest.approx(np.interp(t, csv['t'], csv['z']), abs=2e-3)
    t = np.array([_stamp(m.transforms[0]) for _t, m in msgs])
    inside = (t >= csv['t'][0]) & (t <= csv['t'][-1])
    tilts = np.array(tilts)[inside]
    for i in range(3):
        assert np.allclose(tilts[:, i], np.interp(t[inside], csv['t'], csv[f'a{i + 1}']),
                           atol=2e-3)
    assert np.ptp(tilts) > np.radians(0.5)                       # they do turn


def test_estimate_odometry_is_the_attitude_estimate(run):
    """/trt/odometry/estimate: the estimator's orientation, rates, velocity and position.

    None while the estimate is invalid (the EKF's calibration: its first 150 samples, the
    plant's 0.5 s start hold). The EKF's position: its barometer-aided height within the
    barometer's noise of trajectory.csv's z, x and y dead-reckoned; the pose covariance is
    its position covariance.
    """
    out, _summary = run
    est = _messages(out / 'bag', odometry.ODOMETRY_ESTIMATE)
    att = {_stamp(m): m for _t, m in _messages(out / 'bag', '/trt/attitude')}
    first_valid = min(t for t, m in att.items() if m.valid)
    assert 149 / 300 - 1e-6 < first_valid < 151 / 300
    assert len(est) == pytest.approx((6.0 - first_valid) * RATE, abs=2)
    for _t, m in est:
        a = att[_stamp(m)]                                       # the same sample's stamp
        assert a.valid
        q = m.pose.pose.orientation
        assert (q.w, q.x, q.y, q.z) == (a.orientation.w, a.orientation.x, a.orientation.y,
                                        a.orientation.z)
        assert m.twist.twist.angular.x == a.angular_velocity.x
        p = m.pose.pose.position
        assert (p.x, p.y, p.z) == (a.position.x, a.position.y, a.position.z)
        cov = m.pose.covariance.reshape(6, 6)
        assert np.array_equal(cov[:3, :3], a.position_covariance.reshape(3, 3))
        assert np.all(np.diag(cov)[:3] > 0)
    csv = _csv(out)
    t = np.array([_stamp(m) for _t, m in est])
    z = np.array([m.pose.pose.position.z for _t, m in est])
    inside = (t >= csv['t'][0]) & (t <= csv['t'][-1])
    assert np.abs(z[inside] - np.interp(t[inside], csv['t'], csv['z'])).max() < 0.3


def test_sensor_covariances_come_from_the_sensor_models(run):
    """/trt/imu, /trt/mag and /trt/baro carry the models' variances (noise and quantisation)."""
    out, _summary = run
    from trt_sim.params import default_params

    c = default_params().sensors
    (_t, imu), = _messages(out / 'bag', '/trt/imu')[:1]
    gyro = imu.angular_velocity_covariance.reshape(3, 3)
    assert np.allclose(gyro, np.eye(3) * (c.imu.gyro_noise_density ** 2 * 300
                                          + c.imu.gyro_lsb ** 2 / 12))
    assert imu.orientation_covariance[0] == -1.0
    (_t, mag), = _messages(out / 'bag', '/trt/mag')[:1]
    assert np.allclose(np.diag(mag.magnetic_field_covariance.reshape(3, 3)),
                       c.mag.noise_std ** 2 + c.mag.lsb ** 2 / 12)
    (_t, baro), = _messages(out / 'bag', '/trt/baro')[:1]
    assert baro.variance == pytest.approx(c.baro.noise_std ** 2 + c.baro.lsb ** 2 / 12)


def _layout_topics():
    """Every topic a shipped layout names: Foxglove's JSON and PlotJuggler's XML."""
    fox = json.loads((LAYOUTS / 'foxglove.json').read_text())
    topics = set()

    def walk(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if key in ('topic', 'topicPath', 'value', 'path') and isinstance(value, str):
                    if value.startswith('/'):
                        topics.add(value.split('.')[0])
                elif key == 'topics' and isinstance(value, dict):
                    topics.update(value)
                else:
                    walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(fox['configById'])
    pj = set()
    for curve in ET.parse(LAYOUTS / 'plotjuggler.xml').iter('curve'):
        pj.add(curve.get('name'))
    return topics, pj


def test_layouts_name_only_paths_a_trt_fly_bag_has(run):
    """Each topic (and, for PlotJuggler, each field path) the layouts name is in the bag."""
    out, _summary = run
    info = bagio.bag_info(out / 'bag')
    fox, pj = _layout_topics()
    assert fox and pj
    for topic in fox:
        assert topic in info['topics'] and info['topics'][topic]['count'] > 0, topic
    series = bagio.read_bag(out / 'bag')
    for name in pj:                                    # PlotJuggler: /topic/field/path
        topic = next(t for t in sorted(info['topics'], key=len, reverse=True)
                     if name.startswith(t + '/'))
        key = name[len(topic) + 1:].replace('/', '.').split('[')[0]   # thrust[0] -> thrust
        assert key in series[topic].fields, name


@pytest.mark.skipif(CHROMIUM is None or DRIVER is None,
                    reason='chromium and chromium-driver (scripts/setup installs them)')
def test_report_renders_in_a_real_browser(run, tmp_path):
    """report.html in headless Chromium: no JavaScript error, every panel draws, offline."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    out, _summary = run
    page = out / 'plots' / 'report.html'
    text = page.read_text()
    assert 'https://' not in text.split('<body', 1)[0].replace('https://bokeh.org', '')
    assert '<script type="text/javascript" src=' not in text        # the JS is inline
    expected = len(report.panels(bagio.read_bag(out / 'bag', topics=(
        bagio.GROUND_TRUTH, *report.TOPICS))))
    os.environ['SE_OFFLINE'] = '1'                       # selenium downloads nothing
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in ('--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
                 '--no-first-run', '--disable-background-networking',
                 '--disable-component-update', '--disable-sync',
                 f'--user-data-dir={tmp_path / "profile"}', '--window-size=1400,5200'):
        opts.add_argument(flag)
    opts.set_capability('goog:loggingPrefs', {'browser': 'ALL'})
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    try:
        driver.execute_cdp_cmd('Page.addScriptToEvaluateOnNewDocument', {'source': (
            'window.__errors = [];'
            'window.addEventListener("error", e => window.__errors.push(String(e.message)));'
            'window.addEventListener("unhandledrejection",'
            ' e => window.__errors.push(String(e.reason)));')})
        driver.get(page.as_uri())
        drawn = """
            const found = [];
            const walk = root => root.querySelectorAll('*').forEach(el => {
                if (el.shadowRoot) walk(el.shadowRoot);
                if (el.tagName === 'CANVAS' && el.width > 0 && el.height > 0) found.push(el);
            });
            walk(document);
            let inked = 0;
            for (const c of found) {
                const ctx = c.getContext('2d');
                if (!ctx) continue;
                const d = ctx.getImageData(0, 0, c.width, c.height).data;
                let n = 0;
                for (let i = 3; i < d.length; i += 4 * 7) if (d[i] > 0) n++;
                if (n > 200) inked++;
            }
            return [found.length, inked,
                    document.querySelectorAll('.bk-root, [data-root-id]').length];
        """
        import time

        deadline = time.monotonic() + 90
        while True:
            canvases, inked, _roots = driver.execute_script(drawn)
            if inked >= expected or time.monotonic() > deadline:
                break
            time.sleep(0.5)
        driver.save_screenshot(str(tmp_path / 'report.png'))
        errors = driver.execute_script('return window.__errors')
        logs = [e for e in driver.get_log('browser') if e['level'] == 'SEVERE']
    finally:
        driver.quit()
    assert errors == [] and logs == [], (errors, logs)
    assert expected >= 9                                 # attitude ... gyro spectrum
    assert inked >= expected, (canvases, inked, expected)
    assert (tmp_path / 'report.png').stat().st_size > 50_000      # kept in the test's output


def test_estimate_odometry_marks_each_axis_the_estimator_does_not_estimate():
    """A world axis with variance 0 is unknown (zero, variance 1e12), not exact.

    The firmware's filter (``ekf_steady``) estimates x and y velocity only and no position;
    a level, unrotated body makes the body axes the world's.
    """
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    frames = odometry.FlightFrames(np.zeros((3, 3)))
    vel_cov = np.diag([0.01, 0.02, 0.0]).ravel()
    pos_cov = np.diag([0.0, 0.0, 0.04]).ravel()
    m = deserialize_message(frames.estimate_odometry(
        5, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), velocity=(0.3, -0.2, 0.7),
        velocity_cov=tuple(vel_cov), position=(4.0, 5.0, 2.5),
        position_cov=tuple(pos_cov)), Odometry)
    t = m.twist.twist.linear
    assert (t.x, t.y, t.z) == pytest.approx((0.3, -0.2, 0.0))
    assert np.diag(m.twist.covariance.reshape(6, 6))[:3] == pytest.approx(
        [0.01, 0.02, odometry.UNKNOWN_VARIANCE])
    p = m.pose.pose.position
    assert (p.x, p.y, p.z) == (0.0, 0.0, 2.5)
    assert np.diag(m.pose.covariance.reshape(6, 6))[:3] == pytest.approx(
        [odometry.UNKNOWN_VARIANCE, odometry.UNKNOWN_VARIANCE, 0.04])
    none = deserialize_message(frames.estimate_odometry(
        5, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), velocity=(0.3, 0.0, 0.0),
        velocity_cov=(0.0,) * 9), Odometry)
    assert none.twist.twist.linear.x == 0.0
    assert np.all(np.diag(none.twist.covariance.reshape(6, 6))[:3] == odometry.UNKNOWN_VARIANCE)
