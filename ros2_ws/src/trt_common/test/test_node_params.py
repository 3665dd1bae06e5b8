"""trt_common.node_params helpers that need no running node."""

import inspect
import subprocess
import sys

import pytest

from trt_common.node_params import warm_logging


def test_warm_logging_fills_inspects_module_cache():
    """After warm_logging every loaded module file is known to inspect (so logging is cheap).

    Run in a fresh interpreter: the test process's cache is already warm from pytest.
    """
    code = ('import inspect, sys, numpy, rclpy\n'
            'from trt_common.node_params import warm_logging\n'
            'known = lambda: sum(1 for n, m in list(sys.modules.items())\n'
            '                    if getattr(m, "__file__", None)\n'
            '                    and inspect._filesbymodname.get(n) == m.__file__)\n'
            'before = known()\n'
            'warm_logging()\n'
            'total = sum(1 for m in list(sys.modules.values()) if getattr(m, "__file__", None))\n'
            'print(before, known(), total)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.split()
    before, after, total = map(int, out)
    assert before < total // 10 and after >= total - 5
    warm_logging()                                       # and it is cheap to call again
    assert inspect.getframeinfo(inspect.currentframe()).function.startswith('test_')


class _Context:
    def __init__(self):
        self.up = True


class _Executor:
    """Fails like rclpy 7.1's EventsExecutor when Ctrl-C shuts its context down mid-spin."""

    def __init__(self, context, shut_down_first):
        self.context, self.shut_down_first, self.spins = context, shut_down_first, 0

    def add_node(self, node):
        pass

    remove_node = add_node

    def shutdown(self, timeout_sec=None):
        pass

    def spin_until_future_complete(self, future, timeout_sec=None):
        self.spins += 1
        if self.spins == 3:
            if self.shut_down_first:
                self.context.up = False
            raise RuntimeError("Unable to convert call argument '0' to Python object")


def test_spin_ends_quietly_when_the_executor_fails_at_shutdown(monkeypatch):
    """A RuntimeError after the context shut down ends ``spin``; one before it is raised."""
    import pytest
    import rclpy

    from trt_common import node_params

    for shut_down_first in (True, False):
        ctx = _Context()
        ex = _Executor(ctx, shut_down_first)
        monkeypatch.setattr(node_params, 'make_executor', lambda context, ex=ex: ex)
        monkeypatch.setattr(rclpy, 'ok', lambda context=None: context.up)
        node = type('Node', (), {'context': ctx})()
        if shut_down_first:
            node_params.spin(node, slice_s=0.0)
            assert ex.spins == 3
        else:
            with pytest.raises(RuntimeError, match='convert call argument'):
                node_params.spin(node, slice_s=0.0)


class _Graph:
    """Stands in for a node's graph queries (StartGate needs nothing else)."""

    def __init__(self):
        self.names, self.matched, self.subscribers = [], {}, {}

    def get_node_names(self):
        return list(self.names)

    def get_subscriptions_info_by_topic(self, topic):
        import types

        return [types.SimpleNamespace(node_name=n) for n in self.subscribers.get(topic, ())]


def test_start_gate_opens_after_the_graph_has_settled(monkeypatch):
    """Open only when the nodes are there, their endpoints matched, and the graph held still."""
    from trt_common import node_params

    now = [100.0]
    monkeypatch.setattr(node_params, 'monotonic', lambda: now[0])
    graph = _Graph()
    gate = node_params.StartGate(graph, ['est', 'rec'], lambda: list(graph.matched.items()),
                                 'subscriptions', settle_s=0.5)

    def at(t):
        now[0] = 100.0 + t
        return gate.blockers()

    graph.names = ['plant', 'est']
    assert at(0.0) == ["nodes not discovered: ['rec']"]
    graph.names.append('rec')
    graph.subscribers = {'/imu': ['est', 'rec', 'echo']}   # echo: not waited for
    graph.matched = {'/imu': 1}
    assert at(0.1) == ["not matched yet on ['/imu']"]
    graph.matched = {'/imu': 2}                             # est and rec: enough
    assert at(0.2) and not gate.is_open                     # holds from here ...
    assert 'settling' in at(0.6)[0]
    graph.matched = {'/imu': 3}                             # ... until the graph changes
    assert at(0.8) and at(1.2)
    assert at(1.3) == [] and gate.is_open
    graph.names = []
    assert at(1.4) == []                                    # open stays open
    with pytest.raises(ValueError, match='peers'):
        node_params.StartGate(graph, [], list, 'readers')
