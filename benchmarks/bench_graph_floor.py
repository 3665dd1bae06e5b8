"""The ROS 2 floor of ``trt fly``'s graph: the same topics with no work in the nodes.

Usage: ``python benchmarks/bench_graph_floor.py [--periods N] [--json]`` (``source
scripts/env.sh`` first; set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a
``ROS_DOMAIN_ID``).

Stand-in nodes with the composed lockstep graph's topology, message types and sizes (CDR bytes
made by the real nodes' writers), QoS (``GRAPH_QOS``), raw subscriptions and executor
(``trt_common.node_params.make_executor``, rclpy's EventsExecutor), but whose callbacks only
publish what the real node would publish next:

- plant: on ``/trt/actuator_command`` publishes ``/clock``, ``/trt/ground_truth``, ``/trt/mag``
  (every 4th period), ``/trt/baro`` (every 6th) and ``/trt/imu``;
- estimator: on ``/trt/imu`` publishes ``/trt/attitude``;
- controller: on ``/trt/attitude`` publishes ``/trt/actuator_command`` and
  ``/trt/controller_status``; also subscribes ``/clock``, ``/trt/baro`` and ``/trt/setpoint``;
- pilot: on ``/clock`` publishes ``/trt/rc`` every 6th period (50 Hz);
- setpoint mapper: on ``/trt/rc`` publishes ``/trt/setpoint``; also subscribes ``/trt/baro``;
- recorder: subscribes every topic (and ``/clock`` twice, as the shared sim-time source
  does in ``trt fly``) and counts.

The lockstep loop then costs only rclpy, rmw_fastrtps and the executor: the fastest the
composed graph can be on this machine without fewer messages or deliveries. Measured with and
without the recorder, and with the recorder over ``trt_common.intra_process`` (``trt fly``'s
default: the DDS write, take and listener event skipped), over ``--periods`` (6,000 = 20 s of
sim time at 300 Hz) each. Beside them, the reference ring (:func:`run_ring`): three
empty-message nodes in a ring, which tells how fast the host is at that moment.
"""

import argparse
import json
import os
import sys
import time

PERIOD_S = 1.0 / 300


def payloads():
    """CDR bytes of one message per topic, from the nodes' own writers (period 0)."""
    import numpy as np

    from trt_control import conversions as ccv
    from trt_control.controller import ControllerStatus, Setpoint
    from trt_sim import conversions as cv

    z3 = np.zeros(3)
    m = cv.PlantMessages()
    status = ControllerStatus(mode=1, state_error=np.zeros(9), integral=z3, saturated=(False,) * 6,
                              anti_windup_active=False, gain_set='thesis-5.8', gain_version=0,
                              altitude_error=0.0, stale_inputs=0, thrust_scale=1.0)
    return {
        '/clock': m.clock_msg(0),
        '/trt/ground_truth': m.vehicle_state_msg(0, z3, z3, (1.0, 0, 0, 0), z3, z3, z3, z3, z3),
        '/trt/mag': m.mag_msg(0, z3), '/trt/baro': m.baro_msg(0, 101325.0),
        '/trt/imu': m.imu_msg(0, z3, z3), '/trt/attitude': ccv.AttitudeWriter().write(
            0, (1.0, 0, 0, 0), z3, z3, True, 0),
        '/trt/actuator_command': ccv.CommandWriter().write(0, z3, z3),
        '/trt/controller_status': ccv.StatusWriter().write(0, status),
        '/trt/rc': ccv.RcWriter().write(0, [0.0] * 8), '/trt/setpoint':
            ccv.SetpointWriter().write(0, Setpoint()),
    }


def types():
    """Message class per topic (as the real graph's)."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure, Imu, MagneticField

    from trt_msgs.msg import (
        ActuatorCommand,
        Attitude,
        ControllerStatus,
        RcInput,
        Setpoint,
        VehicleState,
    )
    return {'/clock': Clock, '/trt/ground_truth': VehicleState, '/trt/mag': MagneticField,
            '/trt/baro': FluidPressure, '/trt/imu': Imu, '/trt/attitude': Attitude,
            '/trt/actuator_command': ActuatorCommand, '/trt/controller_status': ControllerStatus,
            '/trt/rc': RcInput, '/trt/setpoint': Setpoint}


# node -> (trigger topic, [(topic, every n-th trigger)], other subscriptions)
GRAPH = {
    'plant': ('/trt/actuator_command', [('/clock', 1), ('/trt/ground_truth', 1),
                                        ('/trt/mag', 4), ('/trt/baro', 6), ('/trt/imu', 1)], ()),
    'estimator': ('/trt/imu', [('/trt/attitude', 1)], ()),
    'controller': ('/trt/attitude', [('/trt/actuator_command', 1),
                                     ('/trt/controller_status', 1)],
                   ('/clock', '/trt/baro', '/trt/setpoint')),
    'pilot': ('/clock', [('/trt/rc', 6)], ()),
    'setpoint_mapper': ('/trt/rc', [('/trt/setpoint', 1)], ('/trt/baro',)),
}


def run(periods, recorder=True, intra=False):
    """Fly the stand-in graph for ``periods`` lockstep periods; returns timing facts.

    ``intra``: the nodes' messages go through ``trt_common.intra_process`` (as in ``trt fly``'s
    default), not the middleware.
    """
    import rclpy
    from rclpy.node import Node

    from trt_bringup.fly import wait_for_graph
    from trt_common.node_params import GRAPH_QOS, make_executor

    data, msg_types = payloads(), types()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')))
    nodes, state = [], {'periods': 0, 'received': 0}
    ex = bus = None
    try:
        for name, (trigger, outputs, others) in GRAPH.items():
            node = Node(name, context=ctx)
            pubs = [(node.create_publisher(msg_types[t], t, GRAPH_QOS), data[t], n)
                    for t, n in outputs]
            node.create_subscription(msg_types[trigger], trigger,
                                     _relay(pubs, state if name == 'plant' else None),
                                     GRAPH_QOS, raw=True)
            for topic in others:
                node.create_subscription(msg_types[topic], topic, _count(state), GRAPH_QOS,
                                         raw=True)
            nodes.append(node)
        if recorder:                          # made last, as trt fly makes it
            rec = Node('recorder', context=ctx)
            topics = [*msg_types, '/clock']
            for topic in topics:
                rec.create_subscription(msg_types[topic], topic, _count(state), GRAPH_QOS,
                                        raw=True)
            nodes.append(rec)
        ex = make_executor(ctx)
        for node in nodes:
            ex.add_node(node)
        plant = nodes[0]
        kick = plant.create_publisher(msg_types['/trt/actuator_command'],
                                      '/trt/actuator_command', GRAPH_QOS)
        wait_for_graph(ex, nodes)               # as trt fly waits before the plant starts
        bus = _bus(ex, nodes) if intra else None
        state['end'] = periods
        from rclpy.task import Future
        done = state['done'] = Future()
        t0, c0 = time.perf_counter(), time.process_time()
        kick.publish(data['/trt/actuator_command'])
        while not done.done():
            ex.spin_until_future_complete(done, timeout_sec=1.0)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        _close(ctx, nodes, ex, bus)
    n = state['periods']
    return {'periods': n, 'recorder': recorder, 'intra_process': intra, 'wall_s': wall,
            'realtime_factor': n * PERIOD_S / wall, 'us_per_period': wall / n * 1e6,
            'cpu_us_per_period': cpu / n * 1e6,
            'deliveries_per_period': state['received'] / n}


def run_ring(cycles=20000, intra=False):
    """The reference: three nodes in a ring of ``std_msgs/Empty`` messages.

    Node ``i`` publishes on ``/ring/n<i>`` when ``/ring/n<i-1>`` arrives; one cycle is one
    message around the ring. One process, the graph's executor (rclpy's EventsExecutor), messages
    through the middleware, typed callbacks. The reference figure is 9,700 cycles/s for this on
    this machine (32 x real time at 300 Hz); measured beside a flight it tells the host's state.
    ``intra``: the messages through ``trt_common.intra_process`` instead (the bus alone: one
    publish, one delivery and one typed callback per message). Returns ``{'cycles', 'wall_s',
    'cycles_per_s', 'delivered_intra'}`` (the bus's deliveries, None without it).
    """
    import rclpy
    from rclpy.node import Node
    from rclpy.task import Future
    from std_msgs.msg import Empty

    from trt_bringup.fly import wait_for_graph
    from trt_common.node_params import GRAPH_QOS, make_executor

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')))
    nodes, ex, bus = [], None, None
    state = {'n': 0}
    done = Future()
    try:
        nodes = [Node(f'ring_{i}', context=ctx) for i in range(3)]
        pubs = [n.create_publisher(Empty, f'/ring/n{i}', GRAPH_QOS) for i, n in enumerate(nodes)]
        msg = Empty()

        def relay(i):
            def cb(_msg):
                if i == 0:
                    state['n'] += 1
                    if state['n'] >= cycles:
                        done.set_result(True)
                        return
                pubs[i].publish(msg)
            return cb

        for i, node in enumerate(nodes):
            node.create_subscription(Empty, f'/ring/n{(i - 1) % 3}', relay(i), GRAPH_QOS)
        ex = make_executor(ctx)
        for node in nodes:
            ex.add_node(node)
        wait_for_graph(ex, nodes)
        bus = _bus(ex, nodes) if intra else None
        t0 = time.perf_counter()
        pubs[0].publish(msg)
        while not done.done():
            seen = state['n']
            ex.spin_until_future_complete(done, timeout_sec=2.0)
            if not done.done() and state['n'] == seen:
                raise RuntimeError(f'the ring stopped at cycle {seen} (a message was lost)')
        wall = time.perf_counter() - t0
    finally:
        _close(ctx, nodes, ex, bus)
    return {'cycles': state['n'], 'wall_s': wall, 'cycles_per_s': state['n'] / wall,
            'delivered_intra': None if bus is None else bus.delivered}


def _bus(ex, nodes):
    """``trt fly``'s intra-process delivery for ``nodes`` (on ``ex``)."""
    from trt_common.intra_process import IntraProcess

    bus = IntraProcess(ex)
    bus.attach(nodes)
    return bus


def _close(ctx, nodes, ex, bus):
    """Undo a run: the bus, the executor, the nodes and the context (each if made)."""
    import rclpy

    if bus is not None:
        bus.close()
    if ex is not None:
        ex.shutdown(timeout_sec=0)
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _count(state):
    def cb(_data):
        state['received'] += 1
    return cb


def _relay(pubs, plant_state):
    """Callback publishing ``pubs`` (every n-th call each); the plant's also counts periods."""
    calls = [0]

    def cb(_data):
        calls[0] += 1
        if plant_state is not None:
            plant_state['periods'] += 1
            if plant_state['periods'] >= plant_state['end']:
                plant_state['done'].set_result(True)
                return
        for pub, payload, every in pubs:
            if calls[0] % every == 0:
                pub.publish(payload)
    return cb


def main(argv=None):
    """Print the floor with and without the recorder (markdown table or JSON)."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    ap.add_argument('--periods', type=int, default=6000,
                    help='lockstep periods per measurement (300 per sim second)')
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    args = ap.parse_args(argv)
    if args.periods < 10:
        ap.error('--periods must be at least 10')
    res = {'with_recorder': run(args.periods, True), 'without_recorder': run(args.periods, False),
           'with_recorder_intra': run(args.periods, True, intra=True),
           'ring': run_ring(args.periods * 3), 'ring_intra': run_ring(args.periods * 3, True)}
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"Command: `python {' '.join(['benchmarks/bench_graph_floor.py', *sys.argv[1:]])}`\n")
    print('| stand-in graph (no work in the nodes), composed lockstep | result |')
    print('|---|---|')
    for key, label in (('with_recorder', 'with the recorder'),
                       ('without_recorder', 'without the recorder'),
                       ('with_recorder_intra', 'with the recorder, intra-process delivery')):
        r = res[key]
        print(f"| {label} | {r['realtime_factor']:.1f} x real time at 300 Hz "
              f"({r['us_per_period']:.0f} us wall, {r['cpu_us_per_period']:.0f} us CPU per "
              f"period; {r['deliveries_per_period']:.1f} deliveries to non-relay "
              f"subscriptions per period) |")
    ring = res['ring']
    print(f"| the reference: a ring of three empty-message nodes | "
          f"{ring['cycles_per_s']:,.0f} cycles/s (reference: 9,700 on this machine) |")
    ring = res['ring_intra']
    print(f"| the same ring through the intra-process bus | {ring['cycles_per_s']:,.0f} "
          f"cycles/s ({1e6 / 3 / ring['cycles_per_s']:.2f} us per message) |")
    return 0


if __name__ == '__main__':
    sys.exit(main())
