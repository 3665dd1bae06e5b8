"""A lockstep run is the same run however busy the machine is.

Lockstep has no wall-clock decision in its normal path: the estimator answers every IMU sample
(valid or not), the controller serves a period when that answer arrives, and the plant advances
on an accepted command. The wall-clock fallbacks (the controller's ``input_timeout_s``, the
plant's ``lockstep_resend_s``) only fire when a node has not answered for that long; a run in
which they fired says so in its log. Here the twin flights run while other processes keep both
cores busy: the bags must hold the same bytes on every topic.
"""

import contextlib
import hashlib
import os
import subprocess
import sys

import pytest

from trt_bringup.fly import fly

pytestmark = [pytest.mark.ros, pytest.mark.slow]

BURN = 'while True:\n    pass\n'


@contextlib.contextmanager
def busy_cores(n=None):
    """``n`` processes (default four per core) spinning on the CPU while inside.

    Four per core: with a 0.02 s lockstep fallback (the old ``input_timeout_s``) one twin
    pair in three differed under this load, with three burners on two cores none did.
    """
    n = 4 * (os.cpu_count() or 2) if n is None else n
    procs = [subprocess.Popen([sys.executable, '-c', BURN]) for _ in range(n)]
    try:
        yield procs
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()


def topic_hashes(bag):
    """Per topic: message count and the SHA-256 of its messages' bytes, in bag order."""
    from rosbags.rosbag2 import Reader

    out = {}
    with Reader(bag) as reader:
        for conn, _t, raw in reader.messages():
            entry = out.setdefault(conn.topic, [0, hashlib.sha256()])
            entry[0] += 1
            entry[1].update(raw)
    return {t: (n, h.hexdigest()) for t, (n, h) in out.items()}


@pytest.fixture
def domain(ros_env, monkeypatch):
    """Run the in-process graph on the test's own DDS domain."""
    monkeypatch.setenv('ROS_DOMAIN_ID', ros_env['ROS_DOMAIN_ID'])
    return ros_env


def test_busy_cores_really_load_the_machine():
    """The load is real: while inside, the burners use CPU time (the test below needs it)."""
    import time

    with busy_cores(2) as procs:
        time.sleep(0.5)
        used = []
        for p in procs:
            with open(f'/proc/{p.pid}/stat') as fh:
                fields = fh.read().rsplit(')', 1)[1].split()
            used.append(int(fields[11]) + int(fields[12]))      # utime + stime [ticks]
    assert all(u > 0 for u in used)


def test_twin_lockstep_flights_under_load_record_the_same_bytes(domain, tmp_path):
    """Seed 0 twice with every core busy: every topic's messages identical, none extra."""
    runs = [tmp_path / 'a', tmp_path / 'b']
    with busy_cores():
        summaries = [fly('attitude', out_dir=out, duration=3.0, seed=0) for out in runs]
    a, b = (topic_hashes(out / 'bag') for out in runs)
    assert len(a) >= 10 and a == b
    assert a['/trt/actuator_command'][0] == a['/clock'][0] == 901
    for s in summaries:
        assert s['complete']
