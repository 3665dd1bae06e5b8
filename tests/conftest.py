"""Shared fixtures: keep DDS on this machine, give each ROS test its own domain."""
import itertools
import os

import pytest

# Nothing in the test suite may talk to another host.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))

_BASE = int(os.environ['ROS_DOMAIN_ID'])
_counter = itertools.count(1)


@pytest.fixture
def ros_env():
    """Environment for child processes: localhost discovery and a domain unique to the test.

    Domains are drawn from [1, 232] (Fast DDS's valid range), offset from the run's
    ``ROS_DOMAIN_ID`` so sequential tests never hear each other's late messages.
    """
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(1 + (_BASE + next(_counter)) % 232)
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture
def load_bench(ros_env, monkeypatch):
    """``load_bench(name)``: the module ``benchmarks/<name>.py``, on the test's own DDS domain."""
    import importlib.util
    import pathlib

    monkeypatch.setenv('ROS_DOMAIN_ID', ros_env['ROS_DOMAIN_ID'])
    bench_dir = pathlib.Path(__file__).resolve().parents[1] / 'benchmarks'

    def load(name):
        spec = importlib.util.spec_from_file_location(name, bench_dir / f'{name}.py')
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod
    return load
