"""trt_common.sim_time: one raw /clock subscription drives every composed node's sim time.

The adapter uses rclpy internals (its module docstring lists them); the first test fails if a
newer rclpy drops or renames one, the second checks the behaviour.
"""

import pytest

from trt_common.sim_time import share_time_source

pytestmark = pytest.mark.ros


def test_the_rclpy_internals_the_adapter_uses_are_there():
    import rclpy
    from graphtest import ros_context
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.parameter import Parameter

    with ros_context() as ctx:
        node = rclpy.create_node('probe', context=ctx,
                                 parameter_overrides=[Parameter('use_sim_time', value=True)])
        ts = node._time_source
        assert ts is not None and node._clock is node.get_clock()
        for name in ('_associated_clocks', '_clock_sub', '_get_node', '_last_time_set',
                     'detach_node', 'attach_clock'):
            assert hasattr(ts, name), name
        assert hasattr(node.get_clock().handle, 'set_ros_time_override')
        assert hasattr(rclpy_implementation, 'rcl_time_point_t')
        node.destroy_node()


def test_shared_time_source_is_one_raw_clock_subscription():
    """Composed: one raw ``/clock`` subscription sets every sim-time node's clock."""
    import rclpy
    from graphtest import make_executor, ros_context, spin_until
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    from trt_common.node_params import GRAPH_QOS

    with ros_context() as ctx:
        sim = [Parameter('use_sim_time', value=True)]
        nodes = [rclpy.create_node(f'n{i}', context=ctx, parameter_overrides=sim)
                 for i in range(3)]
        ticks = []
        own = nodes[1].get_clock()
        nodes[1].create_timer(1.0, lambda: ticks.append(own.now().nanoseconds))
        talker = rclpy.create_node('clock_talker', context=ctx)
        ex = make_executor(ctx)
        for n in (*nodes, talker):
            ex.add_node(n)
        try:
            share_time_source(nodes)
            subs = [s for n in nodes for s in n.subscriptions if s.topic_name == '/clock']
            assert len(subs) == 1 and subs[0].raw
            # one clock for the nodes without a timer on theirs; the timer's clock is kept
            assert nodes[2].get_clock() is nodes[0].get_clock()
            assert nodes[1].get_clock() is own
            assert len(nodes[0]._time_source._associated_clocks) == 2
            pub = talker.create_publisher(Clock, '/clock', GRAPH_QOS)
            assert spin_until(ex, lambda: pub.get_subscription_count() == 1)
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = 12, 345
            pub.publish(msg)
            assert spin_until(ex, lambda: all(
                n.get_clock().now().nanoseconds == 12_000_000_345 for n in nodes))
            source = nodes[0]._time_source
            assert source._last_time_set.nanoseconds == 12_000_000_345
            late = rclpy.create_node('late', context=ctx, parameter_overrides=sim)
            source.attach_clock(late.get_clock())  # a clock attached later starts there
            assert late.get_clock().now().nanoseconds == 12_000_000_345
            late.destroy_node()
            msg.clock.sec = 14
            pub.publish(msg)                               # the kept clock's timer runs
            assert spin_until(ex, lambda: ticks and ticks[-1] == 14_000_000_345), ticks
            assert all(n.get_clock().now().nanoseconds == 14_000_000_345 for n in nodes)
        finally:
            ex.shutdown()
            for n in (*nodes, talker):
                n.destroy_node()

