"""One side of the cross-process DDS test: ``talk`` publishes samples, ``listen`` receives them.

Usage: ``python dds_peer.py talk SEED`` or ``python dds_peer.py listen SEED TIMEOUT_S``.
The listener prints one JSON object ``{type_name: plain_message}`` and exits 0 once every
trt_msgs type has arrived, or exits 1 after the timeout with what it has.
"""
import json
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

import rclpy
from msg_samples import sample, to_plain
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

import trt_msgs.msg

QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)


def message_types():
    """Every message class trt_msgs defines."""
    return {name: cls for name, cls in vars(trt_msgs.msg).items()
            if isinstance(cls, type) and hasattr(cls, 'get_fields_and_field_types')}


def talk(seed):
    """Publish one sample of every type (latched) and keep the node alive until killed."""
    rclpy.init()
    node = rclpy.create_node('dds_talker')
    pubs = []
    for name, cls in message_types().items():
        pub = node.create_publisher(cls, f'/trt_test/{name}', QOS)
        pub.publish(sample(cls, seed))
        pubs.append(pub)
    print('talker ready', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


def listen(seed, timeout):
    """Receive every type once; print what arrived as JSON."""
    rclpy.init()
    node = rclpy.create_node('dds_listener')
    types = message_types()
    got = {}

    def make_cb(name):
        return lambda msg: got.setdefault(name, to_plain(msg))

    subs = [node.create_subscription(cls, f'/trt_test/{name}', make_cb(name), QOS)
            for name, cls in types.items()]
    deadline = time.monotonic() + timeout
    while len(got) < len(types) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    del subs
    print(json.dumps(got), flush=True)
    rclpy.try_shutdown()
    return 0 if len(got) == len(types) else 1


if __name__ == '__main__':
    if sys.argv[1] == 'talk':
        talk(int(sys.argv[2]))
    else:
        sys.exit(listen(int(sys.argv[2]), float(sys.argv[3])))
