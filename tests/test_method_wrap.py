"""trt_common.method_wrap: the one way the graph wraps rclpy methods, and the rclpy facts it needs.

The first test fails if a newer rclpy makes the wrapped methods unwrappable (``__slots__``, a
method that is not a plain function on the class) or calls ``publish`` behind the instance;
the others check wrapping and restoring.
"""

import inspect

import pytest
from std_msgs.msg import String

from trt_common.method_wrap import WRAPPED, Wraps

pytestmark = pytest.mark.ros


def test_the_rclpy_methods_the_graph_wraps_can_be_wrapped_on_an_instance():
    import rclpy
    from graphtest import ros_context
    from rclpy.node import Node
    from rclpy.publisher import Publisher

    classes = {'Publisher': Publisher, 'Node': Node}
    for cls_name, names in WRAPPED.items():
        for name in names:
            assert inspect.isfunction(inspect.getattr_static(classes[cls_name], name)), name
    with ros_context() as ctx:
        node = rclpy.create_node('probe', context=ctx)
        pub = node.create_publisher(String, '/trt/test_wrap', 10)
        assert hasattr(node, '__dict__') and hasattr(pub, '__dict__')
        seen = []
        wraps = Wraps()
        wraps.wrap(pub, 'publish', lambda orig: lambda msg: (seen.append(msg), orig(msg))[1])
        made = []
        wraps.wrap(node, 'create_publisher',
                   lambda orig: lambda *a, **k: made.append(orig(*a, **k)) or made[-1])
        pub.publish(String(data='a'))
        other = node.create_publisher(String, '/trt/test_wrap_2', 10)
        assert [m.data for m in seen] == ['a'] and made == [other]
        assert pub in node.publishers and other in node.publishers
        wraps.restore()
        assert 'publish' not in pub.__dict__ and 'create_publisher' not in node.__dict__
        pub.publish(String(data='b'))                     # the class's method again
        assert [m.data for m in seen] == ['a']
        node.destroy_node()


class _Thing:
    def f(self, x):
        return x


def test_wrappers_stack_and_come_off_newest_first():
    t = _Thing()
    calls = []
    wraps = Wraps()
    wraps.wrap(t, 'f', lambda orig: lambda x: calls.append('inner') or orig(x) + 1)
    wraps.wrap(t, 'f', lambda orig: lambda x: calls.append('outer') or orig(x) * 10)
    assert t.f(1) == 20 and calls == ['outer', 'inner'] and len(wraps) == 2
    t.__dict__['g'] = 'own'
    wraps.wrap(t, 'g', lambda orig: orig + '!')
    assert t.g == 'own!'
    wraps.restore()
    assert t.f(1) == 1 and 'f' not in t.__dict__ and t.g == 'own' and len(wraps) == 0
    wraps.restore()                                        # idempotent
    assert t.f(2) == 2


def test_an_object_without_the_attribute_or_a_dict_is_refused():
    wraps = Wraps()
    with pytest.raises(AttributeError):
        wraps.wrap(_Thing(), 'nope', lambda orig: orig)
    with pytest.raises(AttributeError, match='cannot take a wrapper'):
        wraps.wrap(1, 'bit_length', lambda orig: orig)
    assert len(wraps) == 0
