"""The ``ros2 bag info`` stand-in (scripts/bin/ros2): rosbag2's layout, ``-s mcap`` accepted."""

import pathlib
import re
import subprocess
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))  # the synthetic helper
from synthetic import write_bag

ROS2 = pathlib.Path(__file__).resolve().parents[4] / 'scripts' / 'bin' / 'ros2'


def _run(*args):
    return subprocess.run([str(ROS2), *args], capture_output=True, text=True, timeout=120)


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('info') / 'bag'
    write_bag(path, 2.0)
    return path


def test_bag_info_prints_rosbag2s_layout(bag):
    from trt_bringup import bagio

    out = _run('bag', 'info', '-s', 'mcap', str(bag))
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert _run('bag', 'info', str(bag)).stdout == text           # -s mcap is the default
    labels = [line.split(':')[0] for line in text.splitlines() if line and line[0] != ' ']
    assert labels == ['Files', 'Bag size', 'Storage id', 'ROS Distro', 'Duration', 'Start',
                      'End', 'Messages', 'Topic information', 'Service', 'Service information']
    assert re.search(r'^Files: {13}bag\.mcap$', text, re.M)
    assert re.search(r'^Storage id: {8}mcap$', text, re.M)
    assert re.search(r'^Bag size: {10}\d+\.\d (KiB|MiB)$', text, re.M)
    info = bagio.bag_info(bag)
    assert f"Messages:          {info['message_count']}\n" in text
    rows = re.findall(r'Topic: (\S+) \| Type: (\S+) \| Count: (\d+) \| Serialization Format: cdr',
                      text)
    assert {t: (typ, int(n)) for t, typ, n in rows} == {
        t: (v['type'], v['count']) for t, v in info['topics'].items()}
    assert re.search(rf"^Duration: {{10}}{info['duration_s']:.3f}s$", text, re.M)


def test_bag_info_refuses_what_it_cannot_do(bag, tmp_path):
    assert 'only mcap' in _run('bag', 'info', '-s', 'sqlite3', str(bag)).stderr
    assert _run('bag', 'info', '-s', 'sqlite3', str(bag)).returncode == 2
    missing = _run('bag', 'info', str(tmp_path / 'nope'))
    assert missing.returncode == 1 and 'does not exist' in missing.stderr
    assert _run('bag', 'info').returncode == 2
    assert _run('bag', 'info', '--verbose', str(bag)).returncode == 2
