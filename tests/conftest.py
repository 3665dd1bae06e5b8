"""Shared fixtures: keep DDS on this machine, give each ROS test its own domain."""
import os

import pytest

# Nothing in the test suite may talk to another host.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# The tests' own domains (100..232): not a checkout's (scripts/env.sh gives it one of 1..99,
# where the user's nodes may be running), nor 0.
_domain = os.environ.get('ROS_DOMAIN_ID', '')
if not (_domain.isdigit() and 100 <= int(_domain) <= 232):
    os.environ['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 100)

from domains import next_domain  # noqa: E402  (reads the ROS_DOMAIN_ID set just above)


@pytest.fixture
def ros_env():
    """Environment for child processes: localhost discovery and a domain unique to the test.

    Domains come from :func:`domains.next_domain`, the one allocator of the test process, so
    no two tests share one and none hears another's late messages.
    """
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(next_domain())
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


def pytest_terminal_summary(terminalreporter):
    """Say how many DDS domains the run used: past 133 they repeat (see ``domains``)."""
    if next_domain.issued:
        shared = (f'; {next_domain.shared} shared with other runs holding every other one'
                  if next_domain.shared else '')
        terminalreporter.write_line(f'DDS domains used: {next_domain.issued} of 133{shared}')
