"""Declare a node's parameters once, with descriptors, defaults from the package's YAML.

Used by every TRT node: a spec table ``{name: (unit, description, (lo, hi) or None)}`` and the
defaults from ``<pkg>/config/<file>.yaml`` (ROS 2 parameter-file format, keyed by node name).
Nested YAML keys become dotted parameter names (``effects.drag``). Parameters passed at start-up
(``--ros-args -p``, a params file, or ``parameter_overrides``) override the YAML defaults.
"""

from __future__ import annotations

import pathlib
from time import monotonic
from typing import TYPE_CHECKING, Any

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

# in a pure module: the plant's schedule reads START_LOG_S without importing ROS
from trt_common.start_timing import START_LOG_S as START_LOG_S
from trt_common.start_timing import START_SETTLE_S

if TYPE_CHECKING:
    from collections.abc import Callable
    from types import ModuleType

    from rclpy.context import Context
    from rclpy.executors import Executor
    from rclpy.node import Node

#: Reliable, keep-last QoS for the graph's topics (lockstep must not lose a sample).
GRAPH_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST)


def node_names(text: str) -> tuple:
    """A ``wait_for_nodes`` parameter -> tuple of node names (split at spaces and commas).

    Names without a namespace: a node counts as there when a node of that name is discovered.
    """
    if not isinstance(text, str):
        raise ValueError(f'wait_for_nodes: expected a string of node names, got {text!r}')
    return tuple(n for n in text.replace(',', ' ').split() if n)


def start_blockers(wanted: tuple, discovered: list[str], endpoints: list) -> list:
    """What still keeps a :class:`StartGate` closed (an empty list: nothing).

    ``wanted``: node names to wait for; ``discovered``: node names in the graph;
    ``endpoints``: ``(topic, matched, required)`` of each of the node's publishers
    (subscriptions) with its matched subscriptions (publishers) and the number of those that
    the ``wanted`` nodes have on the topic. Returns readable reasons: missing nodes, then
    topics with an endpoint of a wanted node not matched yet.
    """
    reasons = []
    discovered = set(discovered)
    missing = [n for n in wanted if n not in discovered]
    if missing:
        reasons.append(f'nodes not discovered: {missing}')
    short = sorted({t for t, matched, required in endpoints if matched < required})
    if short:
        reasons.append(f'not matched yet on {short}')
    return reasons


class StartGate:
    """Holds a node's start until named nodes are up and its endpoints matched to theirs.

    Open once every node of ``wanted`` is discovered, each of ``endpoints()``'s
    ``(topic, matched count)`` (the node's publishers with their matched subscriptions, or its
    subscriptions with their matched publishers) is matched to at least the endpoints the
    ``wanted`` nodes have on that topic (their ``peers``: ``'subscriptions'`` or
    ``'publishers'``; other nodes' endpoints, which may never match, are not waited for), and
    that has held with the graph unchanged for ``settle_s``. For processes started in any
    order (a launch file): the plant holds period 0 and the recorder its go-ahead until nobody
    would miss the first messages. Stays open once open. Poll :meth:`blockers` from a
    wall-time timer.
    """

    def __init__(self, node: Node, wanted: list, endpoints: Callable | type, peers: str,
                 settle_s: float = START_SETTLE_S) -> None:
        if peers not in ('subscriptions', 'publishers'):
            raise ValueError(f"peers: expected 'subscriptions' or 'publishers', got {peers!r}")
        self.node, self.wanted, self.endpoints = node, tuple(wanted), endpoints
        self._info = getattr(node, f'get_{peers}_info_by_topic')
        self.settle_s = settle_s
        self.is_open = False
        self._since = None          # monotonic [s] since the condition and graph have held
        self._graph = None          # (node names, endpoints) when _since was set

    def required(self, topic: str) -> int:
        """Endpoints [count] of the ``wanted`` nodes on ``topic`` that the graph shows."""
        wanted = set(self.wanted)
        return sum(1 for info in self._info(topic) if info.node_name in wanted)

    def blockers(self) -> list:
        """Check now: what keeps the gate closed (empty once it is open; it stays open)."""
        if self.is_open:
            return []
        now = monotonic()
        names = sorted(self.node.get_node_names())
        endpoints = sorted((t, n, self.required(t)) for t, n in self.endpoints())
        reasons = start_blockers(self.wanted, names, endpoints)
        if reasons:
            self._since = None
            return reasons
        if self._since is None or (names, endpoints) != self._graph:
            self._since, self._graph = now, (names, endpoints)
        self.is_open = now - self._since >= self.settle_s
        return [] if self.is_open else [f'the graph settling ({self.settle_s:g} s unchanged)']


def flatten(mapping: dict, prefix: str = '') -> dict:
    """Nested dict -> ``{'a.b': value}``."""
    out = {}
    for key, value in mapping.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out.update(flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def load_defaults(config_path: pathlib.Path, node_name: str) -> dict:
    """Defaults for ``node_name`` from a ROS 2 parameter file, flattened to dotted names."""
    with open(pathlib.Path(config_path), encoding='utf-8') as fh:
        data = yaml.safe_load(fh) or {}
    try:
        params = data[node_name]['ros__parameters']
    except (KeyError, TypeError):
        raise ValueError(f'{config_path}: no {node_name}.ros__parameters section') from None
    return flatten(params)


def load_commented_yaml(path: pathlib.Path, sections: set[str] | None = None) -> tuple:
    """Defaults and specs from a plain YAML whose lines read ``key: value  # [unit] text``.

    Returns ``(defaults, specs)`` with dotted names ``section.key``; ``sections`` limits which
    top-level sections are taken. The comment is the parameter's description, so the unit and
    meaning are written once, next to the default.
    """
    text = pathlib.Path(path).read_text(encoding='utf-8')
    data = yaml.safe_load(text) or {}
    comments = {}
    section = None
    for line in text.splitlines():
        stripped = line.split('#', 1)[0].rstrip()
        if not stripped:
            continue
        key = stripped.split(':', 1)[0].strip()
        if not line.startswith(' '):
            section = key
            continue
        comment = line.split('#', 1)[1].strip() if '#' in line else ''
        comments[f'{section}.{key}'] = comment
    defaults = {}
    specs = {}
    for sec, values in data.items():
        if (sections is not None and sec not in sections) or not isinstance(values, dict):
            continue
        for name, value in flatten(values, f'{sec}.').items():
            defaults[name] = value
            comment = comments.get(name, '')
            unit = '-'
            if comment.startswith('['):
                unit, _, comment = comment[1:].partition(']')
            specs[name] = (unit.strip() or '-', comment.strip() or name, None)
    return defaults, specs


def unflatten(values: dict) -> dict:
    """``{'a.b': v}`` -> ``{'a': {'b': v}}`` (inverse of :func:`flatten`)."""
    out = {}
    for name, value in values.items():
        node = out
        parts = name.split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out


def descriptor(name: str, unit: str, description: str, value_range: tuple | None = None,
               read_only: bool = False) -> ParameterDescriptor:
    """``ParameterDescriptor`` with the unit in the description and an optional range."""
    desc = ParameterDescriptor(name=name, description=f'{description} [{unit}]',
                               read_only=read_only)
    if value_range is not None:
        lo, hi = value_range
        if isinstance(lo, int) and isinstance(hi, int):
            desc.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=0)]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                            to_value=float(hi), step=0.0)]
    return desc


def declare_all(node: Any, specs: dict, defaults: dict, read_only: bool = False) -> dict:
    """Declare every parameter of ``specs`` on ``node`` with its YAML default; return values.

    ``specs`` maps name -> ``(unit, description, range_or_None)``. A YAML default without a
    spec, or a spec without a default, is a programming error and raises ``KeyError``.
    """
    missing = set(specs) ^ set(defaults)
    if missing:
        raise KeyError(f'parameter specs and YAML defaults differ: {sorted(missing)}')
    for name, (unit, text, value_range) in specs.items():
        node.declare_parameter(name, defaults[name],
                               descriptor(name, unit, text, value_range, read_only))
    return {name: node.get_parameter(name).value for name in specs}


def warm_logging() -> None:
    """Fill ``inspect``'s module cache now, so the first rclpy log call does not stall the loop.

    rclpy's logger finds its caller with ``inspect.getframeinfo`` on every call; the first such
    call in a process resolves the file of every loaded module (about 1,700 realpaths with
    numpy, scipy and rclpy loaded: 0.4 s here), later calls only those imported since. Nodes
    call this once before spinning (``run_node``, ``trt fly``), so a warning or the pilot's
    "finished" line in flight costs about a millisecond, not a 0.4 s stall of the graph.
    """
    import inspect

    inspect.getframeinfo(inspect.currentframe())


def make_executor(context: Context | None = None) -> Executor:
    """The EventsExecutor of rclpy (about 6 times faster here), else the single-threaded one.

    The fallback is for an rclpy without ``rclpy.experimental``.
    """
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)


def spin(node: Node, slice_s: float = 1.0) -> None:
    """Spin ``node`` on :func:`make_executor` until its context shuts down (Ctrl-C).

    The executor waits in slices of ``slice_s`` seconds: rclpy 7.1's EventsExecutor, waiting
    with no timeout (its ``spin()``), never took a message or a service request from another
    process here (one from this process arrived); with a timeout both arrive at once
    (tests/test_msgs_dds.py). The slice only bounds how long an idle node waits to see a
    shutdown. A ``RuntimeError`` from the executor once the context has shut down ends the
    spin like the shutdown itself.
    """
    import rclpy
    from rclpy.task import Future

    executor = make_executor(node.context)
    executor.add_node(node)
    never = Future()
    try:
        while rclpy.ok(context=node.context):
            try:
                executor.spin_until_future_complete(never, timeout_sec=slice_s)
            except RuntimeError:
                # Ctrl-C shuts the context down under a running EventsExecutor, which then
                # can fail to call a callback ("Unable to convert call argument '0' to
                # Python object"; seen with a launched graph): a shutdown, not a failure.
                if rclpy.ok(context=node.context):
                    raise
    finally:
        executor.shutdown(timeout_sec=0)
        executor.remove_node(node)


def _init_with_signals_held(rclpy: ModuleType, args: list[str] | None) -> None:
    """``rclpy.init`` with SIGINT and SIGTERM held until it returns, then delivered.

    rclpy installs its signal handlers during ``init`` and shuts down the contexts it knows
    when a signal comes; a Ctrl-C between the two was consumed with no context to shut down,
    and the node then spun on, deaf to it (seen once in about 30 Ctrl-C's at start-up). Held,
    the signal arrives once the context exists, and shuts it down.
    """
    import signal

    held = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        rclpy.init(args=args)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def run_node(node_class: type[Node], prog: str, args: list[str] | None = None) -> int:
    """``main()`` of every TRT node: init, build, spin until Ctrl-C, shut down; exit status.

    A ``ValueError`` from the constructor (a bad parameter) is printed as ``prog: error: ...``
    and gives status 2. Ctrl-C or SIGTERM ends the node quietly at any stage: status 0 once it
    spins, 130 while it is still starting (a first Ctrl-C while it builds the node and loads
    its kernels is held until that is done, :class:`trt_common.entry.DeferredInterrupt`),
    never a ``KeyboardInterrupt`` traceback. (Before this function runs,
    :mod:`trt_common.entry` keeps the imports quiet.)
    """
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from trt_common.entry import DeferredInterrupt

    node = None
    status = 0
    try:
        with DeferredInterrupt() as held:          # (building: numba loads its kernels)
            _init_with_signals_held(rclpy, args)
            try:
                node = node_class()
            except ValueError as exc:
                print(f'{prog}: error: {exc}', file=sys.stderr)
                return 2
            except Exception:
                if rclpy.ok():
                    raise
                return 130             # (a shutdown while building it: Ctrl-C, SIGTERM)
            warm_logging()
        if held.count or not rclpy.ok():
            return 130                 # Ctrl-C while it was starting
        spin(node)
    except KeyboardInterrupt:
        status = 0 if node is not None else 130
    except ExternalShutdownException:
        pass
    finally:
        try:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        except KeyboardInterrupt:      # a second Ctrl-C while shutting down
            pass
    return status
