"""What the nodes' own code costs per period, with no ROS delivery (against the graph's budget).

Usage: ``python benchmarks/bench_nodes.py [--periods N] [--estimator F] [--json]``
(``source scripts/env.sh`` first; set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a
``ROS_DOMAIN_ID``).

The plant, estimator, controller and recorder nodes of ``trt fly hover`` are built with
``trt fly``'s parameters, but their publishers' ``publish`` is replaced by a list append and
nothing spins: a loop calls each period's callbacks in lockstep order, with the bytes the
previous callback produced (plant ``/trt/actuator_command`` -> the period's outputs;
controller ``/clock`` and ``/trt/baro`` (with a filter that has no height); estimator
``/trt/imu`` -> ``/trt/attitude`` (the EKF also ``/trt/baro``, ``/trt/mag`` and
``/trt/actuator_command``);
controller ``/trt/attitude`` -> command and status; the recorder writes every message to a
bag in a temporary directory). So the loop is closed (the vehicle hovers), and the time per
callback is the nodes' Python (unpack, core, CDR write, bag write) without rclpy, the DDS or
the executor. Set against ``bench_graph_floor.py`` (the ROS part with no node work) it says
where a composed lockstep period's time goes; at 10 x real time a period has 333 us.

The first half of ``--periods`` (default 4,000) warms up; the second half is timed.
"""

import argparse
import json
import os
import sys
import tempfile
import time

PERIOD_US = 1e6 / 300


def run(periods=4000, estimator=None):
    """Time the node callbacks over ``periods`` closed-loop periods; returns us per period.

    ``estimator``: the estimator node's filter (``trt fly --estimator``; None: its default).
    """
    import rclpy

    from trt_bringup import fly, scenario
    from trt_bringup.recorder_node import RecorderNode
    from trt_control.controller_node import ControllerNode
    from trt_control.estimator_node import EstimatorNode
    from trt_sim.plant_node import PlantNode

    with tempfile.TemporaryDirectory() as tmp:
        params = fly.run_parameters(scenario.load('hover'), out_dir=tmp, estimator=estimator)
        # no setpoint mapper in this loop: the controller's default hover setpoint stays fresh
        params['controller']['setpoint_timeout_s'] = 3600.0
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')))
        nodes = []
        try:
            over = fly._overrides
            plant = PlantNode(context=ctx,
                              parameter_overrides=over(dict(params['plant'], start_paused=True)))
            est = EstimatorNode(context=ctx, parameter_overrides=over(params['estimator']))
            ctl = ControllerNode(context=ctx, parameter_overrides=over(params['controller']))
            rec = RecorderNode(context=ctx, parameter_overrides=over(params['recorder']))
            nodes = [plant, est, ctl, rec]
            out = []                                   # (topic, bytes) of the current step
            for node in nodes[:3]:
                for pub in node.publishers:
                    pub.publish = (lambda data, t=pub.topic_name: out.append((t, data)))
            return _loop(periods, plant, est, ctl, rec, out)
        finally:
            for node in nodes:
                node.destroy_node()
            rclpy.try_shutdown(context=ctx)


def _loop(periods, plant, est, ctl, rec, out):
    """The lockstep loop; ``out`` collects what the callbacks publish."""
    clock = time.perf_counter_ns
    names = ('plant', 'estimator', 'controller', 'recorder')
    total = dict.fromkeys(names, 0)
    warm = periods // 2
    from rclpy.time import Time

    from trt_common.messages import clock_to_ns

    sim_clock = est.get_clock()                        # the estimator checks stamps by it
    plant.resume()                                     # publishes period 0
    period, out[:] = list(out), []
    ekf = est.filter == 'ekf'
    est_inputs = {'/trt/baro': getattr(est, '_on_baro', None),
                  '/trt/mag': getattr(est, '_on_mag', None)}
    for k in range(periods):
        for topic, data in period:                     # (what its time source would do)
            if topic == '/clock':
                sim_clock.set_ros_time_override(Time(nanoseconds=clock_to_ns(data)))
        t0 = clock()
        for topic, data in period:                     # the controller's other inputs
            if topic == '/clock':
                ctl._on_clock(data)
            elif topic == '/trt/baro' and ctl.altitude.source == 'baro':
                ctl.altitude._on_baro(data)            # (the EKF's height comes with the attitude)
        t1 = clock()
        if ekf:                                        # the EKF's other inputs
            for topic, data in period:
                if topic in est_inputs:
                    est_inputs[topic](data)
        est._on_imu(next(d for t, d in period if t == '/trt/imu'))
        t2 = clock()
        ctl._on_attitude(out[0][1])                    # -> command, status
        t3 = clock()
        if ekf:
            est._on_command(out[1][1])                 # the command sent, for the EKF's model
        t3e = clock()
        plant._on_command(out[1][1])                   # -> the next period's outputs
        t4 = clock()
        for topic, data in period + out[:3]:
            if topic == '/clock':
                rec._on_clock(data)
            else:
                rec._on_message(topic, data)
        t5 = clock()
        period, out[:] = out[3:], []
        if k >= warm:
            for name, ns in zip(names, (t4 - t3e, t2 - t1 + t3e - t3, t3 - t2 + t1 - t0,
                                        t5 - t4)):
                total[name] += ns
    rec.close()
    n = periods - warm
    us = {name: ns / n / 1e3 for name, ns in total.items()}
    return {'periods': n, 'us_per_period': us, 'sum_us': sum(us.values()),
            'controller_mode': ctl.last_status.mode_name, 'calibrated': bool(est.core.calibrated),
            'position_m': plant.core.sim.position.tolist(), 'recorded': dict(rec.counts)}


def main(argv=None):
    """Print the per-node times (markdown table or JSON)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--periods', type=int, default=4000,
                    help='closed-loop periods, the first half warm-up (default 4000)')
    ap.add_argument('--estimator', default=None,
                    help="the estimator node's filter (trt fly --estimator; default ekf)")
    ap.add_argument('--json', action='store_true', help='print one JSON object')
    args = ap.parse_args(argv)
    if args.periods < 2:
        ap.error('--periods must be at least 2')
    res = run(args.periods, args.estimator)
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"Command: `{' '.join([os.path.basename(sys.executable), *sys.argv])}`\n")
    print('| node callbacks per period, no ROS delivery | us |')
    print('|---|---|')
    for name, us in res['us_per_period'].items():
        print(f'| {name} | {us:.0f} |')
    print(f"| all four ({res['periods']} periods timed) | {res['sum_us']:.0f} "
          f"({100 * res['sum_us'] / (PERIOD_US / 10):.0f} % of a period at 10 x real time) |")
    return 0


if __name__ == '__main__':
    sys.exit(main())
