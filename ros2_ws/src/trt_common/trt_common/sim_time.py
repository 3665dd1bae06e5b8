"""Sim time for nodes composed in one process: one raw ``/clock`` subscription for all.

rclpy gives every node with ``use_sim_time`` its own ``TimeSource``: a ``/clock`` subscription
per node, each taking a message object and building a ``Time`` in Python per tick. rclpy has no
public way to share one source or to take ``/clock`` raw, so this adapter uses these of its
internals, and only these: ``Node._time_source`` and ``Node._clock``;
``TimeSource._associated_clocks``, ``_clock_sub``, ``_get_node``, ``_last_time_set``,
``detach_node()`` and ``attach_clock()``; ``Clock.handle.set_ros_time_override`` and the C
``rcl_time_point_t``. ``test_sim_time.py`` fails if a newer rclpy drops or renames any of them,
and :func:`raw_clock_source` leaves a source as it is when they are missing.
"""


from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rclpy.time_source import TimeSource
    from rosgraph_msgs.msg import Clock


def share_time_source(nodes: list) -> None:
    """One ``/clock`` subscription drives the sim-time clocks of all composed nodes.

    Every node with ``use_sim_time`` has its own rclpy TimeSource, each a ``/clock``
    subscription (a delivery and a Python callback per tick per node). In one process one is
    enough: the first sim-time node's TimeSource keeps its subscription and the other nodes'
    clocks are attached to it (their own subscriptions are removed). A node with no timer on
    its own clock takes the first node's clock object instead, so one override per tick
    serves both; call this before anything keeps a node's ``get_clock()`` (the graph's nodes
    ask for it at each use). Clock values are the same; only the number of callbacks and
    overrides changes. That subscription is then made raw (:func:`raw_clock_source`).
    """
    sim = [n for n in nodes if getattr(n, '_time_source', None) is not None
           and n._time_source.ros_time_is_active]
    if not sim:
        return
    master = sim[0]._time_source
    shared = getattr(sim[0], '_clock', None)
    for node in sim[1:]:
        ts = node._time_source
        clocks = list(ts._associated_clocks)
        ts.detach_node()
        own = getattr(node, '_clock', None)
        if (shared is not None and own in clocks
                and not any(t.clock is own for n in nodes for t in n.timers)):
            # No timer runs on the node's own clock: the node takes the shared clock, so
            # one override per tick serves both (the same values; a timer the node makes
            # later runs on the shared clock).
            node._clock = shared
            clocks.remove(own)
        for clock in clocks:
            master.attach_clock(clock)
    raw_clock_source(master)


def raw_clock_source(source: TimeSource) -> None:
    """Give an rclpy ``TimeSource`` a raw ``/clock`` subscription (same QoS, same clock values).

    rclpy's own callback takes a ``rosgraph_msgs/Clock`` object (a message and a ``Time`` built
    in Python per tick) and sets each clock through ``Clock.set_ros_time_override``, which
    checks the type and takes the clock's handle as a context manager. This one reads the
    stamp from the CDR bytes (:func:`trt_common.messages.clock_to_ns`), makes the C time point
    once and sets it on each clock's handle directly: the same override on the same clocks,
    about a quarter of the time (23 against 6 us for six clocks here). The handles are used
    from the executor's thread, which is also the one that destroys the nodes (and their
    clocks), so the context manager's guard is not needed. Left as it is if this rclpy's
    TimeSource lacks the attributes used.
    """
    from rclpy.clock import ClockType
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.time import Time
    from rosgraph_msgs.msg import Clock

    from trt_common.messages import clock_to_ns

    get_node = getattr(source, '_get_node', None)
    old = getattr(source, '_clock_sub', None)
    clocks = getattr(source, '_associated_clocks', None)
    node = get_node() if get_node is not None else None
    if node is None or old is None or clocks is None:
        return
    ros_time = ClockType.ROS_TIME

    def on_clock(data: Clock) -> None:
        t = Time.__new__(Time)                # Time(nanoseconds=..., ROS_TIME) without checks
        t._time_handle = handle = _rclpy.rcl_time_point_t(clock_to_ns(data), ros_time)
        source._last_time_set = t             # what the TimeSource gives clocks attached later
        for clock in clocks:
            clock.handle.set_ros_time_override(handle)

    qos = old.qos_profile
    node.destroy_subscription(old)
    source._clock_sub = node.create_subscription(Clock, '/clock', on_clock, qos, raw=True)
