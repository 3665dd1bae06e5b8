"""Helpers for in-process ROS graph tests: a private context on a private domain."""

import contextlib
import os

import rclpy
from domains import next_domain
from rclpy.executors import SingleThreadedExecutor


@contextlib.contextmanager
def ros_context():
    """Yield an initialised ``rclpy.Context`` on a fresh domain; shut it down afterwards."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=next_domain())
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def spin_until(executor, predicate, timeout_s=10.0):
    """Spin ``executor`` (or a list of them, in turn) until ``predicate()`` or ``timeout_s``."""
    import time

    executors = executor if isinstance(executor, (list, tuple)) else [executor]
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        for ex in executors:
            ex.spin_once(timeout_sec=0.01)
    return True


def make_executor(ctx, *nodes):
    """Single-threaded executor on ``ctx`` with ``nodes`` added."""
    ex = SingleThreadedExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    return ex
