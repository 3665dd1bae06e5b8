"""The plant node: the simulated TRT on ROS topics (``ros2 run trt_sim plant``).

Subscribes ``/trt/actuator_command`` (trt_msgs/ActuatorCommand); publishes ``/clock``,
``/trt/imu`` (sensor_msgs/Imu), ``/trt/mag`` (sensor_msgs/MagneticField), ``/trt/baro``
(sensor_msgs/FluidPressure) and ``/trt/ground_truth`` (trt_msgs/VehicleState). Services:
``~/reset`` (std_srvs/Trigger) and ``~/step`` (trt_msgs/Step: pause, resume, step N periods).

Timing modes and command checks: see ``trt_sim.plant``. Messages go out as CDR bytes and the
command comes in through a raw subscription (``trt_common.cdr``; the same bytes on the wire).

Start. Period 0 goes out as soon as the node spins, unless ``start_paused`` (then at
``~/step`` RESUME, as the composed ``trt fly`` sends once its graph is matched) or
``wait_for_nodes`` names nodes: then also not before each of them is discovered and their
subscriptions of the plant's topics are matched (``trt_common.node_params.StartGate``), so that
in a launched graph the estimator and the recorder hear period 0 whatever order the processes
start in. A held plant logs why every 5 s; ``start_timeout_s`` makes it start anyway (with a
warning) after that much wall time (a RESUME that comes later changes nothing). No command
advances it and no real-time tick runs before period 0 is out; a ``~/step`` STEP does, as an
explicit request: it publishes period 0 first, gate or not.

Order of a period's messages. Lockstep: ``/clock`` first, then ground truth, mag, baro and the
IMU sample. Real time: the streams named in ``realtime_first`` first (default the IMU sample;
``trt fly --ideal-sensors`` names the ground truth, which its controller reads instead), and
the period's other messages (stamped the same) once the command stamped for that period has
arrived, or at the next tick if none came, or when the plant pauses, steps, resets or
``publish_deferred`` is called. An executor takes events first in, first out, so this keeps
the IMU -> estimator -> controller -> command path from queueing behind the recorder's, the
pilot's and the clock subscribers' callbacks (as a flight controller runs its control loop
first and logging in the slack). The altitude controller and the setpoint mapper then see
each barometer sample one period later than in lockstep, and the controller gets a period's
``/clock`` tick after its attitude.
"""

import math
import pathlib
import sys
from time import monotonic

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, MagneticField
from std_srvs.srv import Trigger

from trt_common.freshness import FUTURE, INVALID, OLD, REPEAT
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
from .params import load_params
from .plant import PlantConfig, PlantCore

CONFIG_DIR = pathlib.Path(__file__).resolve().parent / 'config'

STREAMS = cv.PERIOD_STREAMS    # ('clock', 'ground_truth', 'mag', 'baro', 'imu'): lockstep order

EFFECTS = ('motor_lag', 'servo_slew', 'servo_saturation', 'thrust_saturation', 'drag',
           'rotor_drag', 'rotor_gyro', 'ground', 'wind')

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


def plant_from_parameters(values):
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
    """ROS shell around ``PlantCore``: unpack commands, call the core, publish its outputs."""

    def __init__(self, name='plant', **kwargs):
        super().__init__(name, **kwargs)
        defaults = load_defaults(CONFIG_DIR / 'plant.yaml', 'plant')
        self.values = declare_all(self, PARAM_SPECS, defaults, read_only=True)
        self.core = plant_from_parameters(self.values)
        self.lockstep = self.values['mode'] == 'lockstep'
        self.paused = bool(self.values['start_paused'])
        self.published_periods = 0
        self._pub_clock = self.create_publisher(Clock, '/clock', GRAPH_QOS)
        self._pub_imu = self.create_publisher(Imu, '/trt/imu', GRAPH_QOS)
        self._pub_mag = self.create_publisher(MagneticField, '/trt/mag', GRAPH_QOS)
        self._pub_baro = self.create_publisher(FluidPressure, '/trt/baro', GRAPH_QOS)
        self._pub_truth = self.create_publisher(VehicleState, '/trt/ground_truth', GRAPH_QOS)
        self._stream_pubs = (self._pub_clock, self._pub_truth, self._pub_mag, self._pub_baro,
                             self._pub_imu)                    # STREAMS order
        self.create_subscription(ActuatorCommand, '/trt/actuator_command', self._on_command,
                                 GRAPH_QOS, raw=True)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(Step, '~/step', self._on_step)
        period = 1.0 / self.core.config.control_rate_hz
        self._resend_s = float(self.values['lockstep_resend_s'])
        self._last_publish = -math.inf      # monotonic [s] of the last period published
        if self.lockstep:
            # checked twice per resend interval: a resend comes 1 to 1.5 intervals after
            self._resend_timer = self.create_timer(self._resend_s / 2, self._resend)
        else:
            self.create_timer(period, self._tick)
        self._started = False
        self._msgs = cv.PlantMessages(self.core.sensors.variances(
            1.0 / self.core.config.imu_rate_hz))          # covariances of the models
        self._command = cv.CommandReader()
        self._period_k = None           # period whose outputs are in self._period_out
        self._period_out = ()           # (publisher, message) of that period, in order
        self._deferred = []             # real time: the period's messages after its command
        self._period_names = ()         # stream name of each pair of self._period_out
        self._first = set(self.values['realtime_first'])
        unknown = self._first - set(STREAMS)
        if unknown:
            raise ValueError(f'realtime_first: unknown streams {sorted(unknown)}; expected '
                             f'some of {list(STREAMS)}')
        wait_for = node_names(self.values['wait_for_nodes'])
        self._gate = (StartGate(self, wait_for, self._endpoints, 'subscriptions')
                      if wait_for else None)
        self._start_timeout = float(self.values['start_timeout_s'])
        self._held_since = None         # monotonic [s] of the first start check
        # Polled while held (paused, gated): its log lines and timeout need a running check.
        self._start_timer = self.create_timer(
            0.0 if self._gate is None and not self.paused else 0.05, self._start_once)

    # ------------------------------------------------------------------ callbacks
    def _start_once(self):
        """Publish period 0 once nothing holds it any more, then stop polling.

        Held by ``start_paused`` (until ``~/step`` RESUME) and by the ``wait_for_nodes`` gate;
        logs why every ``START_LOG_S`` after the first; ``start_timeout_s`` ends the hold.
        """
        if self._started:
            self._start_timer.cancel()
            return
        now = monotonic()
        if self._held_since is None:
            self._held_since = now
        reasons = ['start_paused: waiting for ~/step RESUME'] if self.paused else []
        if self._gate is not None:
            reasons += self._gate.blockers()
        held = now - self._held_since
        if reasons and self._start_timeout and held >= self._start_timeout:
            self.get_logger().warning(f'starting after {held:.1f} s held (start_timeout_s) '
                                      'although: ' + '; '.join(reasons))
            self.paused = False
        elif reasons:
            if held >= START_LOG_S:
                self.get_logger().info('period 0 held: ' + '; '.join(reasons),
                                       throttle_duration_sec=START_LOG_S)
            return
        self._run_from_here()

    def _run_from_here(self):
        """Leave the start-up hold (if in it) and publish the pending period."""
        self._started = True
        self._start_timer.cancel()
        self._publish_outputs()

    def _endpoints(self):
        """``(topic, matched subscriptions)`` of each publisher (for the start gate)."""
        return [(p.topic_name, p.get_subscription_count()) for p in self._stream_pubs]

    def _on_command(self, data):
        """Check and hold a command (CDR); in lockstep an accepted one releases the period."""
        t_ns = self._command.read(data)
        sample = self._command.sample
        core = self.core
        verdict = core.offer(t_ns, sample[:6], sample[6] != 0.0)
        if not self.lockstep and t_ns == core.time_ns:
            self.publish_deferred()            # the period is answered: now its other streams
        if verdict is REPEAT or verdict is OLD:
            return                             # the answer to an earlier (resent) period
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
        elif (self.lockstep and t_ns >= core.time_ns and self._started
              and not self.paused):
            self._advance_and_publish()

    def _tick(self):
        """Real-time mode: one period per wall-clock timer tick (once period 0 is out)."""
        if self._started and not self.paused:
            self._advance_and_publish()

    def _resend(self):
        """Lockstep: resend the pending period's outputs once ``lockstep_resend_s`` has passed.

        Timed from the last publish (wall time), not by counting timer ticks: ticks that
        queued up while the executor was busy (the graph's start-up) would otherwise run back
        to back and resend a period that was only just published.
        """
        if (self._started and not self.paused
                and monotonic() - self._last_publish >= self._resend_s):
            self._publish_outputs()

    def _on_reset(self, request, response):
        """Put the vehicle back at its initial state (sim time keeps running forward)."""
        self.publish_deferred()
        self.core.reset()
        self._period_k = None
        response.success = True
        response.message = f'reset at t = {self.core.time_ns / 1e9:.6f} s'
        return response

    def _on_step(self, request, response):
        """Pause, resume, or advance N periods with the held command while paused."""
        if request.action == Step.Request.ACTION_PAUSE:
            self.pause()
        elif request.action == Step.Request.ACTION_RESUME:
            self.resume()
        elif request.action == Step.Request.ACTION_STEP:
            if not self.paused:
                response.success = False
                response.message = 'step needs the plant paused first'
                response.sim_time = self.core.time_ns / 1e9
                return response
            if not 1 <= request.periods <= 100000:
                response.success = False
                response.message = f'periods must be in [1, 100000], got {request.periods}'
                response.sim_time = self.core.time_ns / 1e9
                return response
            if not self._started:              # from the start-up hold: period 0 first
                self._run_from_here()
            for _ in range(request.periods):
                self._advance_and_publish()
            self.publish_deferred()            # paused: nothing waits for a command
        else:
            response.success = False
            response.message = f'unknown action {request.action}'
            response.sim_time = self.core.time_ns / 1e9
            return response
        response.success = True
        response.message = 'paused' if self.paused else 'running'
        response.sim_time = self.core.time_ns / 1e9
        return response

    def pause(self):
        """Stop advancing; the current period's held messages (real time) go out now."""
        self.paused = True
        self.publish_deferred()

    def resume(self):
        """Leave pause and publish the pending period; or leave the start-up hold.

        Period 0 then goes out at once, or when the ``wait_for_nodes`` gate opens (a launched
        recorder resumes the plant when it hears everyone; the plant still waits until the
        nodes it waits for hear it).
        """
        if self._started and not self.paused:
            return                  # running (start_timeout_s started it): nothing to resume
        self.paused = False
        if self._started or self._gate is None or self._gate.is_open:
            self._run_from_here()

    # ------------------------------------------------------------------ publishing
    def _advance_and_publish(self):
        self.core.advance()
        self._publish_outputs()

    def _publish_outputs(self):
        """Publish the current period: every stream due (lockstep), or ``realtime_first``.

        In real time the rest waits in ``_deferred`` for :meth:`publish_deferred`. The outputs
        of a period are computed once (the sensor models draw their noise then); a resend or a
        resume of the same period publishes the same messages again, so resends never change
        a run.
        """
        self._last_publish = monotonic()
        if self._period_k != self.core.k:
            self.publish_deferred()            # real time: the last period got no command
            self._period_out = self._period_outputs()
            self._period_k = self.core.k
        out = self._period_out
        if not self.lockstep:
            first, rest = [], []
            for pair, name in zip(out, self._period_names):
                (first if name in self._first else rest).append(pair)
            if first:                          # else nothing this period waits: send it all
                out, self._deferred = first, rest
        for pub, msg in out:
            pub.publish(msg)
        self.published_periods += 1

    def publish_deferred(self):
        """Real time: publish the current period's messages held back behind the first ones."""
        deferred, self._deferred = self._deferred, []
        for pub, msg in deferred:
            pub.publish(msg)

    def _period_outputs(self):
        """The current period's ``(publisher, message)`` pairs in ``STREAMS`` order."""
        data = self._msgs.period_bytes(*self.core.sample_period())
        if not self.lockstep:                  # (the names sort real time's first streams)
            self._period_names = tuple(n for n, d in zip(STREAMS, data) if d is not None)
        return [(pub, d) for pub, d in zip(self._stream_pubs, data) if d is not None]


def main(args=None):
    """Run the plant node until Ctrl-C (``ros2 run`` entry point)."""
    return run_node(PlantNode, 'plant', args)


if __name__ == '__main__':
    sys.exit(main())
