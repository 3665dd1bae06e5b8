"""Intra-process delivery for nodes composed on one executor (rclcpp's intra-process comms).

rclcpp can hand a message from a publisher to the subscriptions of the same process without
the middleware (``use_intra_process_comms``); rclpy cannot. In a composed graph every message
then costs a DDS write, a listener event, a take and a Python callback per reader: about
three quarters of a composed ``trt fly`` period here. :class:`IntraProcess` gives the nodes of
one executor that shortcut and keeps what the middleware guarantees them:

- **Same subscriptions, same callbacks.** The nodes are not changed: their publishers'
  ``publish`` is wrapped after they are made (as a counter or a profiler would wrap it). A
  raw subscription gets the serialised CDR bytes, a typed one a message of its own,
  deserialised at delivery from bytes taken at ``publish`` (so a publisher may reuse its
  message object, as with DDS).
- **Only when every matched reader is local.** A publisher asks the middleware how many
  readers its writer has matched, at most every :data:`MATCH_CHECK_S` of wall time (the call
  took about 5 % of a composed period when made at every ``publish``, and 3 % every 10 ms).
  If that is more than the compatible subscriptions of the composed nodes on the topic (a
  ``ros2 bag record``, an ``rviz`` or a node in another process has joined), the message goes
  through DDS to all of them, so nobody receives it twice and external tools see the graph as
  it is. A reader that joins gets the messages published from at most that long after its
  match (DDS promises nothing before it). Publishers with transient-local durability,
  subscriptions whose callback takes a ``MessageInfo``, and incompatible QoS pairs always use
  DDS.
- **Executor order.** Deliveries run in executor tasks (``Executor.create_task``), in publish
  order. A task delivers in rounds: what was queued when the round began, then what those
  callbacks published, until nothing is left or :data:`TASK_BUDGET_S` (2 ms) of wall time
  has passed; the rest goes in the next task, which the executor queues behind the events
  that arrived meanwhile (timers, services, messages from other processes). So those wait
  at most about 2 ms: in real time a period's IMU -> attitude -> command chain is one task
  and the queue then empties, but a lockstep run never empties it, and its timers (sim-time
  ones too) run every 2 ms of wall time, several periods of sim time apart at 10 x real
  time. Yielding costs: a task boundary cost about 110 us of main-thread CPU here (a composed
  lockstep hover with one round per task, three boundaries per period, took 320 us more CPU
  per period than with the budget, which has one every seven or so periods), so a budget of
  3 rounds per task (one boundary a period) had a composed period at about 480 us, the time
  budget at 250 to 380.
- **Keep-last depth per subscription.** A subscription gets at most its QoS depth of the
  samples waiting for it (keep-all: all): each sample is numbered per subscription, and the
  drain skips one that is ``depth`` or more behind the subscription's newest, so a slow
  reader loses the oldest samples as it would with DDS. In a composed graph the queue is
  drained by the next task, so nothing is lost. Skipped samples are held until a drain
  passes them: a publisher that runs on while nothing spins the executor grows the queue
  (DDS would hold only ``depth``).
- **Threads.** ``publish`` may be called from any thread. A sample is one entry of one
  queue, ``(reader, bytes, number)``, appended in one step (a drain never sees half a
  sample; a publish to several readers is one entry each), and only the task scheduling
  and the route refreshes take a lock. The per-subscription numbers and the counters rely
  on CPython's global interpreter lock (no thread switch inside ``x.n += 1``), as tested
  on 3.11; a free-threaded build would need them under a lock.
- **Not carried over:** deadline and lifespan QoS (an intra-process sample never reaches the
  DDS reader, so its deadline events do not fire), and a local reader that DDS has not matched
  yet hides one outside reader from the count until it is matched.
- **The EventsExecutor only** (:meth:`IntraProcess.supports`); ``trt fly`` uses DDS on any
  other executor.

Subscriptions and publishers made or destroyed after :meth:`IntraProcess.attach` are seen: the
nodes' ``create_*``/``destroy_*`` are wrapped to refresh the routes.
"""

from __future__ import annotations

import collections
import math
import threading
from time import monotonic
from typing import TYPE_CHECKING, Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSCompatibility, qos_check_compatible
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.subscription import Subscription

from trt_common.method_wrap import Wraps

if TYPE_CHECKING:
    from collections.abc import Callable

    from rclpy.executors import Executor
    from rclpy.publisher import Publisher

#: How often [s, wall] a publisher asks the middleware for its matched readers.
MATCH_CHECK_S = 0.1
#: Wall time [s] one delivery task may take before it yields to the executor's other events.
TASK_BUDGET_S = 0.002


class _Reader:
    """One local subscription: its QoS depth, its samples waiting, how it wants its data."""

    __slots__ = ('alive', 'callback', 'depth', 'msg_type', 'raw', 'seq', 'subscription')

    def __init__(self, subscription: Subscription) -> None:
        qos = subscription.qos_profile
        self.depth = None if qos.history == HistoryPolicy.KEEP_ALL else max(1, int(qos.depth))
        self.seq = 0                   # number of the last sample queued for it
        self.subscription = subscription
        self.callback = subscription.callback
        self.msg_type = subscription.msg_type
        self.raw = bool(subscription.raw)
        self.alive = True


class _Route:
    """A publisher's local readers, valid while its matched-reader count stays the same."""

    __slots__ = ('calls', 'external', 'matched', 'next_check', 'readers')

    def __init__(self) -> None:
        self.calls = 0                     # publish calls (either path), for publish_calls()
        self.readers = ()
        self.matched = -1
        self.external = True
        self.next_check = -math.inf


class IntraProcess:
    """Deliver messages between the nodes of one executor without the middleware.

    ``executor``: the executor the nodes spin on (its ``create_task`` schedules deliveries).
    Call :meth:`attach` with the nodes once they are made (before other wrappers of
    ``publish`` that should see every call, and before :meth:`publish_calls` is asked), and
    :meth:`close` when done. ``delivered`` counts deliveries (callbacks called, with the
    message deserialised for a typed reader), ``published_dds`` the messages that went
    through DDS instead.
    """

    def __init__(self, executor: Executor) -> None:
        if not self.supports(executor):
            raise ValueError(f"intra-process delivery needs rclpy's EventsExecutor (one queue "
                             f'for tasks and messages, one thread), not {type(executor).__name__}')
        self._executor = executor
        self._nodes = []
        self._readers = {}                 # id(subscription) -> _Reader
        self._ready = collections.deque()  # (_Reader, CDR bytes, its number), publish order
        self._scheduled = False
        self._lock = threading.Lock()      # task scheduling (publishes from any thread)
        self._route_lock = threading.Lock()  # routes and readers (refreshes from any thread)
        self._wrapped = Wraps()            # the methods attach wrapped, for close()
        self._routes = {}                  # id(publisher) -> its _Route
        self._closed = False
        self.delivered = 0
        self.published_dds = 0

    @staticmethod
    def supports(executor: Executor) -> bool:
        """True for an executor this bus keeps the middleware's order on (the EventsExecutor).

        The EventsExecutor runs tasks and message events from one FIFO queue in one thread, so
        a topic going back from DDS to intra-process delivery keeps its order and callback
        groups need no care. rclpy's wait-set executors take tasks before messages (a DDS
        backlog would come after newer intra-process samples), and the multi-threaded one
        would run callbacks outside their callback groups.
        """
        return type(executor).__name__ == 'EventsExecutor'

    def attach(self, nodes: list) -> None:
        """Route the publishers of ``nodes`` (and those they make later) through this bus.

        Every node must already be added to this bus's executor (``ValueError`` otherwise).
        """
        for node in nodes:
            if node.executor is not self._executor:
                raise ValueError(f"node {node.get_name()} does not spin on this bus's executor")
        for node in nodes:
            if node in self._nodes:
                continue
            self._nodes.append(node)
            for pub in list(node.publishers):
                self._wrap_publisher(pub)
            self._wrap_node(node)
        self._invalidate()

    def close(self) -> None:
        """Give the nodes back their methods as before :meth:`attach`; drop every reference.

        Idempotent; may be called from a callback, or while another thread publishes.
        Samples still queued are dropped (one that another thread queues while this runs may
        stay queued, or be delivered by a drain running then); a publish through a wrapper
        kept elsewhere goes to DDS. Wrappers set on the same attributes after ``attach`` go
        too.

        The wrappers and the bus refer to each other (a reference cycle through the nodes), so
        without this the bus, the nodes and their executor live until the garbage collector
        runs; an executor left alive that way slowed a later real-time flight in the process.
        """
        with self._lock:                   # (a publisher scheduling a task then sees it closed)
            self._closed = True
            self._ready.clear()
            self._executor = None
        self._wrapped.restore()
        self._nodes.clear()
        with self._route_lock:
            self._readers.clear()
            for route in self._routes.values():
                route.readers = ()         # (publish_calls functions outlive the bus)
            self._routes.clear()

    def publish_calls(self, pub: Publisher) -> Callable:
        """A zero-argument function giving the number of ``pub.publish`` calls this bus has seen.

        None for a publisher the bus does not route (transient local, or not attached). Every
        call of the bus's ``publish`` is counted, whichever path it takes (and one that
        raises), so a caller that counts publishes (``PublishCounter``) needs no wrapper of
        its own. After :meth:`close` the node's own ``publish`` is back, so only a wrapper
        kept from before still counts.
        """
        route = self._routes.get(id(pub))
        return None if route is None else (lambda: route.calls)

    # -- internals

    def _set(self, obj: Any, name: str, value: Callable) -> None:
        """Set ``obj.name = value`` (:mod:`trt_common.method_wrap`); :meth:`close` restores."""
        self._wrapped.wrap(obj, name, lambda _original: value)

    def _wrap_node(self, node: Any) -> None:
        """Refresh the routes whenever ``node`` makes or destroys an endpoint."""
        create_pub, create_sub = node.create_publisher, node.create_subscription
        destroy_pub, destroy_sub = node.destroy_publisher, node.destroy_subscription

        def create_publisher(*args: Any, **kwargs: Any) -> Publisher:
            pub = create_pub(*args, **kwargs)
            self._wrap_publisher(pub)
            return pub

        def create_subscription(*args: Any, **kwargs: Any) -> Subscription:
            sub = create_sub(*args, **kwargs)
            self._invalidate()
            return sub

        def destroy_publisher(pub: Publisher) -> bool:
            with self._route_lock:
                route = self._routes.pop(id(pub), None)
                if route is not None:          # its publish goes to rclpy, which raises
                    route.external, route.next_check = True, math.inf
            return destroy_pub(pub)

        def destroy_subscription(sub: Subscription) -> bool:
            if sub not in node.subscriptions:  # another node's: rclpy refuses, the bus too
                return destroy_sub(sub)
            with self._route_lock:             # (no refresh may see it half destroyed)
                reader = self._readers.pop(id(sub), None)
                if reader is not None:
                    reader.alive = False
                self._invalidate_locked()
                return destroy_sub(sub)

        self._set(node, 'create_publisher', create_publisher)
        self._set(node, 'create_subscription', create_subscription)
        self._set(node, 'destroy_publisher', destroy_publisher)
        self._set(node, 'destroy_subscription', destroy_subscription)

    def _invalidate(self) -> None:
        with self._route_lock:
            self._invalidate_locked()

    def _invalidate_locked(self) -> None:
        for route in self._routes.values():
            route.matched = -1
            route.next_check = -math.inf

    def _wrap_publisher(self, pub: Publisher) -> None:
        """Replace ``pub.publish`` by the intra-process path (volatile publishers only)."""
        if pub.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL:
            return
        route = _Route()
        topic = pub.topic_name
        dds_publish = pub.publish
        count = pub.get_subscription_count
        msg_type = pub.msg_type
        append, lock = self._ready.append, self._lock

        def publish(msg: Any) -> None:
            route.calls += 1
            if monotonic() >= route.next_check:
                with self._route_lock:
                    matched = count()
                    if matched != route.matched:
                        self._refresh(route, pub, topic, matched)
                    route.next_check = monotonic() + MATCH_CHECK_S
            if route.external or self._closed or not isinstance(msg, (bytes, msg_type)):
                self.published_dds += 1
                return dds_publish(msg)         # (a wrong type raises there, as before)
            readers = route.readers
            if not readers:
                return None
            data = msg if isinstance(msg, bytes) else serialize_message(msg)
            for reader in readers:
                reader.seq = n = reader.seq + 1
                append((reader, data, n))       # (one step: the drain sees all or nothing)
            if not self._scheduled:             # (see _drain's finally for why this is safe)
                with lock:
                    if not self._scheduled and not self._closed:
                        self._schedule()
            return None

        self._set(pub, 'publish', publish)
        with self._route_lock:
            self._routes[id(pub)] = route

    def _schedule(self) -> None:
        """Queue a drain task (``_lock`` held); if that raises, the next publish tries again."""
        self._scheduled = True                 # (first: a publish made inside create_task,
        #                                        by a finalizer say, does not lock again)
        try:
            self._executor.create_task(self._drain)
        except BaseException:
            self._scheduled = False
            raise

    def _refresh(self, route: _Route, pub: Publisher, topic: str, matched: int) -> None:
        """Recompute ``route`` for a publisher whose matched-reader count is ``matched``."""
        readers, external = [], False
        for node in self._nodes:
            for sub in node.subscriptions:
                if sub.topic_name != topic:
                    continue
                if not _compatible(pub, sub):
                    continue
                if sub._callback_type != Subscription.CallbackType.MessageOnly:
                    external = True            # wants a MessageInfo: DDS for everyone
                    continue
                reader = self._readers.get(id(sub))
                if reader is None or reader.subscription is not sub:
                    reader = self._readers[id(sub)] = _Reader(sub)
                readers.append(reader)
        route.readers = tuple(readers)
        route.external = external or matched > len(readers)
        route.matched = matched

    def _drain(self) -> None:
        """Deliver round after round for up to :data:`TASK_BUDGET_S`; the rest in a new task.

        A round is what was queued when it began; what its callbacks publish is the next
        round. The budget is checked after each round.

        No lock is taken per sample: an entry is appended whole, and ``_scheduled`` stays
        True while this runs, so a publish meanwhile (from a callback, or another thread)
        only appends. The ``finally`` clears ``_scheduled`` and then looks at the queue, under
        the lock a publisher takes to schedule: a publisher that read True appended before
        the clear, so the look sees its entry; one that reads False schedules a task itself.
        """
        ready = self._ready
        popleft = ready.popleft
        self._scheduled = True               # what the callbacks publish waits for a round
        deadline = monotonic() + TASK_BUDGET_S
        try:
            while ready:
                for _ in range(len(ready)):
                    try:
                        reader, data, n = popleft()
                    except IndexError:             # (closed by a callback of this round)
                        break
                    depth = reader.depth
                    if depth is not None and reader.seq - n >= depth:
                        continue                   # keep-last: newer samples took its place
                    if reader.alive:               # (else its subscription was destroyed)
                        msg = data if reader.raw else deserialize_message(data, reader.msg_type)
                        self.delivered += 1
                        reader.callback(msg)
                if monotonic() >= deadline:
                    break
        finally:
            with self._lock:
                self._scheduled = False
                if ready and not self._closed:
                    self._schedule()


def _compatible(pub: Publisher, sub: Subscription) -> bool:
    """Same type and QoS the middleware would match."""
    if sub.msg_type is not pub.msg_type:
        return False
    return qos_check_compatible(pub.qos_profile, sub.qos_profile)[0] != QoSCompatibility.ERROR
