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


def _stop(proc):
    """SIGTERM a peer process; SIGKILL it if it has not exited within 10 s.

    Seen once under load: the shutdown, not the messages, was slow.
    """
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def test_package_defines_the_contract():
    """The interface package carries at least the messages the graph contract names."""
    assert set(_types()) >= EXPECTED_TYPES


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
        _stop(talker)
    assert listener.returncode == 0, listener.stderr[-2000:]
    got = json.loads(listener.stdout.strip().splitlines()[-1])
    for name, cls in _types().items():
        assert got[name] == to_plain(sample(cls, seed)), name


SPUN_NODE = r"""
import sys, rclpy
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trt_common.node_params import spin

rclpy.init()
node = Node('spun')
got = []
sub = node.create_subscription(String, '/trt/test_spin', lambda m: got.append(m.data), 100)

def count(request, response):
    # messages heard, and the publishers this subscription has matched
    response.success = True
    response.message = f'{len(got)} {sub.get_publisher_count()}'
    return response

node.create_service(Trigger, '~/count', count)
print('spun ready', flush=True)
try:
    spin(node)
except KeyboardInterrupt:
    pass
"""


def _ask(ex, client):
    """The spun node's ``(messages heard, publishers matched)``."""
    from graphtest import spin_until
    from std_srvs.srv import Trigger

    future = client.call_async(Trigger.Request())
    assert spin_until(ex, future.done, timeout_s=5), 'service request not answered'
    heard, publishers = future.result().message.split()
    return int(heard), int(publishers)


@pytest.mark.ros
def test_spin_takes_messages_and_requests_from_another_process(ros_env):
    """``node_params.spin`` (every node's ``main``) hears other processes' messages and calls.

    rclpy 7.1's EventsExecutor, waiting with no timeout, got neither here; this is the test
    that the nodes' spin loop does not rely on that.
    """
    import time

    import rclpy
    from graphtest import spin_until
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    proc = subprocess.Popen([sys.executable, '-c', SPUN_NODE], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('caller', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        assert 'spun ready' in proc.stdout.readline()
        pub = node.create_publisher(String, '/trt/test_spin', 100)
        client = node.create_client(Trigger, '/spun/count')
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0
                          and client.service_is_ready(), timeout_s=20)
        assert spin_until(ex, lambda: _ask(ex, client)[1] > 0, timeout_s=20), \
            'the other process never matched the publisher'
        for i in range(25):
            pub.publish(String(data=str(i)))
        counts = []
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and counts[-1:] != [25]:
            counts.append(_ask(ex, client)[0])
        assert counts[-1] == 25, counts
    finally:
        _stop(proc)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
