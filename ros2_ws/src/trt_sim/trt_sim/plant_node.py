"""The plant node: the simulated TRT on ROS topics (``ros2 run trt_sim plant``).

Subscribes ``/trt/actuator_command`` (trt_msgs/ActuatorCommand); publishes ``/clock``,
``/trt/imu`` (sensor_msgs/Imu), ``/trt/mag`` (sensor_msgs/MagneticField), ``/trt/baro``
(sensor_msgs/FluidPressure) and ``/trt/ground_truth`` (trt_msgs/VehicleState). Services:
``~/reset`` (std_srvs/Trigger) and ``~/step`` (trt_msgs/Step: pause, resume, step N periods).

Timing modes and command checks: see ``trt_sim.plant``. Messages go out as CDR bytes and the
command comes in through a raw subscription (``trt_common.cdr``; the same bytes on the wire).

Timing (start hold, pause and step, the lockstep resend, the real-time order of a period's
messages) lives in :mod:`trt_sim.plant_schedule`; this node wires its topics, services and
timers to it and publishes what it returns. ``wait_for_nodes`` makes the start gate
(``trt_common.node_params.StartGate``): period 0 only once each named node is discovered and
its subscriptions of the plant's topics are matched, so that in a launched graph the estimator
and the recorder hear period 0 whatever order the processes start in.
"""

from __future__ import annotations

import pathlib
import sys
from typing import TYPE_CHECKING

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, MagneticField
from std_srvs.srv import Trigger

from trt_common.freshness import FUTURE, INVALID
from trt_common.node_params import (
    GRAPH_QOS,
    START_LOG_S,
    StartGate,
    declare_all,
    load_defaults,
    node_names,
    run_node,
)
from trt_msgs.msg import ActuatorCommand, VehicleState
from trt_msgs.srv import Step

from . import conversions as cv
from .params import EFFECTS, load_params
from .plant import PlantConfig, PlantCore
from .plant_schedule import STREAMS, PlantSchedule

if TYPE_CHECKING:
    from collections.abc import Callable
    from typing import Any

CONFIG_DIR = pathlib.Path(__file__).resolve().parent / 'config'



PARAM_SPECS = {
    'mode': ('-', 'lockstep: advance only when the command arrives; realtime: wall clock', None),
    'control_rate_hz': ('Hz', 'control period rate (thesis main loop 300 Hz)', (1, 10000)),
    'physics_rate_hz': ('Hz', 'RK4 physics rate, at least control_rate_hz', (1.0, 1e6)),
    'imu_rate_hz': ('Hz', '/trt/imu rate, divides control_rate_hz', (1, 10000)),
    'mag_rate_hz': ('Hz', '/trt/mag rate, divides control_rate_hz', (1, 10000)),
    'baro_rate_hz': ('Hz', '/trt/baro rate, divides control_rate_hz', (1, 10000)),
    'ground_truth_rate_hz': ('Hz', '/trt/ground_truth rate, divides control_rate_hz',
                             (1, 10000)),
    'seed': ('-', 'sensor noise seed', (0, 2**31 - 1)),
    'ideal_sensors': ('-', 'sensors report the truth (no noise, bias, quantisation)', None),
    'initial_position': ('m', 'initial position, world frame z up', None),
    'initial_attitude_deg': ('deg', 'initial roll, pitch, yaw (thesis eq. 3.2 convention)', None),
    'vehicle_config': ('-', "vehicle YAML path; '' = trt_sim/config/vehicle.yaml", None),
    'lockstep_resend_s': ('s', 'wall time from a publish to a resend of the pending period '
                          '(resent 1 to 1.5 times this after)', (0.01, 60.0)),
    'hold_s': ('s', 'vehicle held still for this long at the start (estimator calibration)',
               (0.0, 3600.0)),
    'start_paused': ('-', 'wait for ~/step RESUME before publishing period 0', None),
    'end_s': ('s', 'sim time of the last period: the plant publishes it, then pauses (as '
              'after ~/step PAUSE); 0: runs on', (0.0, 86400.0)),
    'wait_for_nodes': ('-', "space-separated node names: publish period 0 only once they are "
                       "discovered and their subscriptions of the plant's topics are matched "
                       "(with start_paused: and after RESUME); '' = at once", None),
    'command_timeout_s': ('s', 'real time: no command accepted for this long (sim time) -> the '
                          'motors stop, as ESCs on signal loss; 0 = never', (0.0, 3600.0)),
    'start_timeout_s': ('s', 'wall time after which a plant held at the start (start_paused, '
                        'wait_for_nodes) starts anyway, with a warning; 0 = no limit',
                        (0.0, 86400.0)),
    'realtime_first': ('-', "real time: streams sent before the period's command (clock, "
                       'ground_truth, mag, baro, imu); the rest after it', None),
    **{f'effects.{e}': ('-', f'enable the {e} effect (thesis sec. 3.3)', None) for e in EFFECTS},
}


def plant_from_parameters(values: dict) -> PlantCore:
    """Build a ``PlantCore`` from the node's parameter values.

    The one place parameters reach the core (as PX4's ``parameters_updated()``); raises
    ``ValueError`` naming a bad parameter.
    """
    if values['mode'] not in ('lockstep', 'realtime'):
        raise ValueError(f"mode: expected 'lockstep' or 'realtime', got {values['mode']!r}")
    node_names(values['wait_for_nodes'])
    effects = {e: bool(values[f'effects.{e}']) for e in EFFECTS}
    params = load_params(values['vehicle_config'] or None, overrides={'effects': effects})
    config = PlantConfig(
        control_rate_hz=int(values['control_rate_hz']),
        physics_dt=1.0 / float(values['physics_rate_hz']),
        imu_rate_hz=int(values['imu_rate_hz']), mag_rate_hz=int(values['mag_rate_hz']),
        baro_rate_hz=int(values['baro_rate_hz']),
        ground_truth_rate_hz=int(values['ground_truth_rate_hz']),
        seed=int(values['seed']), ideal_sensors=bool(values['ideal_sensors']),
        initial_position=tuple(float(v) for v in values['initial_position']),
        initial_attitude=tuple(np.radians([float(v) for v in values['initial_attitude_deg']])),
        hold_s=float(values['hold_s']),
        command_timeout_s=(float(values['command_timeout_s']) if values['mode'] == 'realtime'
                           else 0.0))
    return PlantCore(params, config)


class PlantNode(Node):
    """ROS shell around ``PlantCore`` and ``PlantSchedule``: unpack, call, publish."""

    def __init__(self, name: str = 'plant', wall_clock: Callable[[], float] | None = None,
                 **kwargs: Any) -> None:
        """``wall_clock``: ``f() -> s`` for the lockstep resend and the start hold (tests)."""
        super().__init__(name, **kwargs)
        defaults = load_defaults(CONFIG_DIR / 'plant.yaml', 'plant')
        self.values = declare_all(self, PARAM_SPECS, defaults, read_only=True)
        self.core = plant_from_parameters(self.values)
        self.lockstep = self.values['mode'] == 'lockstep'
        self._pubs = {
            'clock': self.create_publisher(Clock, '/clock', GRAPH_QOS),
            'ground_truth': self.create_publisher(VehicleState, '/trt/ground_truth', GRAPH_QOS),
            'mag': self.create_publisher(MagneticField, '/trt/mag', GRAPH_QOS),
            'baro': self.create_publisher(FluidPressure, '/trt/baro', GRAPH_QOS),
            'imu': self.create_publisher(Imu, '/trt/imu', GRAPH_QOS)}
        self.create_subscription(ActuatorCommand, '/trt/actuator_command', self._on_command,
                                 GRAPH_QOS, raw=True)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(Step, '~/step', self._on_step)
        self._msgs = cv.PlantMessages(self.core.sensors.variances(
            1.0 / self.core.config.imu_rate_hz))          # covariances of the models
        self._command = cv.CommandReader()
        wait_for = node_names(self.values['wait_for_nodes'])
        gate = StartGate(self, wait_for, self._endpoints, 'subscriptions') if wait_for else None
        resend_s = float(self.values['lockstep_resend_s'])
        self.schedule = PlantSchedule(
            self.core, self.lockstep, self._period_outputs,
            paused=bool(self.values['start_paused']),
            realtime_first=tuple(self.values['realtime_first']), resend_s=resend_s,
            start_timeout_s=float(self.values['start_timeout_s']), gate=gate,
            end_ns=(round(float(self.values['end_s']) * 1e9) if self.values['end_s'] > 0
                    else None),
            **({'clock': wall_clock} if wall_clock is not None else {}))
        if self.lockstep:
            # checked twice per resend interval: a resend comes 1 to 1.5 intervals after
            self.create_timer(resend_s / 2, lambda: self._send(self.schedule.resend()))
        else:
            self.create_timer(1.0 / self.core.config.control_rate_hz, self._tick)
        # Polled while held (paused, gated): its log lines and timeout need a running check.
        self._start_timer = self.create_timer(
            0.0 if gate is None and not self.schedule.paused else 0.05, self._start_once)

    # The schedule's state, as the node's (``trt fly`` and the tests read and set them).
    paused = property(lambda self: self.schedule.paused,
                      lambda self, v: setattr(self.schedule, 'paused', bool(v)))
    published_periods = property(lambda self: self.schedule.published_periods)

    # ------------------------------------------------------------------ callbacks
    def _send(self, out: list) -> None:
        pubs = self._pubs
        for stream, data in out:
            pubs[stream].publish(data)

    def _start_once(self) -> None:
        """Publish period 0 once nothing holds it any more, then stop polling."""
        out, note = self.schedule.start_check()
        if note is not None:
            level, text = note
            if level == 'warning':
                self.get_logger().warning(text)
            else:
                self.get_logger().info(text, throttle_duration_sec=START_LOG_S)
        if self.schedule.started:
            self._start_timer.cancel()
        self._send(out)

    def _endpoints(self) -> list[tuple[str, int]]:
        """``(topic, matched subscriptions)`` of each publisher (for the start gate)."""
        return [(p.topic_name, p.get_subscription_count()) for p in self._pubs.values()]

    def _on_command(self, data: bytes) -> None:
        """Check and hold a command (CDR); the schedule says what that releases."""
        t_ns = self._command.read(data)
        sample = self._command.sample
        verdict, out = self.schedule.command(t_ns, sample[:6], sample[6] != 0.0)
        self._send(out)
        core = self.core
        if verdict is FUTURE:
            self.get_logger().warning(
                f'rejected actuator command stamped t = {t_ns * 1e-9:.6f} s at plant time '
                f'{core.time_ns * 1e-9:.6f} s (from the future; '
                f'{core.commands.counts.future} so far)', throttle_duration_sec=1.0)
        elif verdict is INVALID:
            self.get_logger().warning(
                f'rejected actuator command ({core.stats.rejected} so far): '
                f'{core.stats.last_reject_reason}; holding the last valid command',
                throttle_duration_sec=1.0)

    def _tick(self) -> None:
        """Real-time mode: one period per wall-clock timer tick (once period 0 is out)."""
        self._send(self.schedule.tick())

    def _resend(self) -> None:
        """Lockstep: resend the pending period once ``lockstep_resend_s`` has passed."""
        self._send(self.schedule.resend())

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Put the vehicle back at its initial state (sim time keeps running forward)."""
        self._send(self.schedule.reset())
        response.success = True
        response.message = f'reset at t = {self.core.time_ns / 1e9:.6f} s'
        return response

    def _on_step(self, request: Step.Request, response: Step.Response) -> Step.Response:
        """Pause, resume, or advance N periods with the held command while paused."""
        response.success = True
        try:
            if request.action == Step.Request.ACTION_PAUSE:
                self.pause()
            elif request.action == Step.Request.ACTION_RESUME:
                self.resume()
            elif request.action == Step.Request.ACTION_STEP:
                self._send(self.schedule.step(request.periods))
            else:
                raise ValueError(f'unknown action {request.action}')
            response.message = 'paused' if self.paused else 'running'
        except ValueError as exc:
            response.success = False
            response.message = str(exc)
        response.sim_time = self.core.time_ns / 1e9
        return response

    def pause(self) -> None:
        """Stop advancing; the current period's held messages (real time) go out now."""
        self._send(self.schedule.pause())

    def resume(self) -> None:
        """Leave pause (or the start-up hold) and publish the pending period."""
        self._send(self.schedule.resume())

    def publish_deferred(self) -> None:
        """Real time: publish the current period's messages held back behind the first ones."""
        self._send(self.schedule.publish_deferred())

    def _period_outputs(self) -> list:
        """The current period's ``(stream, bytes)`` pairs in ``STREAMS`` order."""
        data = self._msgs.period_bytes(*self.core.sample_period())
        return [(name, d) for name, d in zip(STREAMS, data) if d is not None]


def main(args: list[str] | None = None) -> int:
    """Run the plant node until Ctrl-C (``ros2 run`` entry point)."""
    return run_node(PlantNode, 'plant', args)


if __name__ == '__main__':
    sys.exit(main())
