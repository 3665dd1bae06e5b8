"""Every trt_msgs message crosses DDS intact between two OS processes (localhost discovery)."""
import json
import pathlib
import subprocess
import sys

import pytest
from msg_samples import sample, to_plain

import trt_msgs.msg

PEER = pathlib.Path(__file__).parent / 'tools' / 'dds_peer.py'
EXPECTED_TYPES = {'ActuatorCommand', 'Attitude', 'ControllerStatus', 'LinkStats', 'RcInput',
                  'Setpoint', 'VehicleState'}


def _types():
    return {name: cls for name, cls in vars(trt_msgs.msg).items()
            if isinstance(cls, type) and hasattr(cls, 'get_fields_and_field_types')}


def test_package_defines_the_contract():
    """The interface package carries at least the messages the graph contract names."""
    assert EXPECTED_TYPES <= set(_types())


def test_samples_differ_by_seed():
    """The sample generator is not constant (otherwise the DDS test could not fail)."""
    for cls in _types().values():
        assert to_plain(sample(cls, 1)) != to_plain(sample(cls, 2)), cls.__name__


@pytest.mark.ros
def test_every_message_crosses_processes(ros_env):
    """A talker process publishes each type; a separate listener process gets it unchanged."""
    seed = 4242
    talker = subprocess.Popen([sys.executable, str(PEER), 'talk', str(seed)], env=ros_env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert 'talker ready' in talker.stdout.readline()
        listener = subprocess.run([sys.executable, str(PEER), 'listen', str(seed), '30'],
                                  env=ros_env, capture_output=True, text=True, timeout=60)
    finally:
        talker.terminate()
        try:
            talker.wait(timeout=10)
        except subprocess.TimeoutExpired:   # seen once under load: shutdown, not the messages
            talker.kill()
            talker.wait()
    assert listener.returncode == 0, listener.stderr[-2000:]
    got = json.loads(listener.stdout.strip().splitlines()[-1])
    for name, cls in _types().items():
        assert got[name] == to_plain(sample(cls, seed)), name
