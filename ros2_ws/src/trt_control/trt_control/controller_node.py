"""The controller node (``ros2 run trt_control controller``): LQR with integral action.

Inputs: ``/trt/attitude`` (or ``/trt/ground_truth`` with ``attitude_source: ground_truth``),
``/trt/setpoint``, an altitude (the estimate's height and climb rate, ``/trt/baro`` or ground
truth: ``altitude_source``) and ``/clock``. Outputs:
``/trt/actuator_command`` and ``/trt/controller_status``, one of each per control period. Raw
subscriptions and CDR-bytes publishing (``trt_common.cdr``).

Timing and inputs: :mod:`trt_control.period_schedule` (when a period is served, and the
freshness rule of :mod:`trt_common.freshness` for the attitude and the setpoint). The core
enters its failsafe (level, slow descent; ``trt_control.controller``) when the attitude has
been missing, invalid or out of range for ``controller.stale_periods`` periods, when no
setpoint has been fresh for ``setpoint_timeout_s``, or when the control law's command is not
finite; the status says ``MODE_FAILSAFE`` and why (``failsafe_reason``), and the node logs each
entry. Fresh valid input returns it to ACTIVE. An altitude (estimate, barometer or truth)
older than ``altitude_timeout_s`` is not used (``altitude_stale``). With
``velocity_hold.enabled`` the estimate's velocity (when it has one: the EKF's) feeds the
velocity hold (``trt_control.velocity_hold``).

Live tuning: setting ``lqr.q_diag`` or ``lqr.r_diag`` re-solves the LQR in a worker thread and the
new gains replace the old ones between two control periods (``gain_version`` counts swaps);
``gains.k`` (54 values) sets K directly. Invalid weights or gains are refused with the reason.
The three parameters read back what is in force: the design's Q and R diagonals and its K (at
start the ``lqr.config`` design unless the parameter file sets them; ``[0.0]`` in a file means
"from ``lqr.config``"). After a direct ``gains.k`` the weights read ``[0.0]``: no design.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TYPE_CHECKING

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from trt_common.freshness import FUTURE, OLD, REPEAT, USE, why
from trt_common.node_params import run_node
from trt_control import conversions as cv
from trt_control import lqr
from trt_control.altitude import altitude_from_config
from trt_control.controller import (
    MODE_FAILSAFE,
    Controller,
    controller_config_from,
    reason_names,
    usable6,
)
from trt_control.node_common import GRAPH_QOS, AltitudeInput, core_config, declare_node_params
from trt_control.period_schedule import RESEND, PeriodSchedule
from trt_control.velocity_hold import VelocityHold, velocity_hold_from_config
from trt_msgs.msg import ActuatorCommand, Attitude, ControllerStatus, Setpoint, VehicleState

if TYPE_CHECKING:
    from collections.abc import Callable
    from typing import Any

    from rclpy.parameter import Parameter

    from trt_control.lqr import GainSet
    from trt_control.period_schedule import Serve


def gains_from_values(values: dict, base: GainSet, changed: set | None = None,
                      design: Callable | None = None) -> GainSet:
    """The GainSet the tuning parameters ask for, or ``base`` when they ask for the default.

    ``values``: the node's ``lqr.*`` / ``gains.k`` parameter values; ``base``: the GainSet of
    ``lqr.config``; ``changed``: the names a request sets (None at start-up: every value that
    is not the ``[0.0]`` of "from lqr.config" counts); ``design``: the design in force, whose
    weights fill in one that reads ``[0.0]``. ``gains.k`` set -> that K directly; else the LQR
    of the weights. Raises ``ValueError`` (with the reason) for bad weights or gains.
    """
    k = [float(v) for v in values['gains.k']]
    manual = ('gains.k' in changed) if changed is not None else k != [0.0]
    if manual:
        if len(k) != lqr.NU * lqr.NX_FULL:
            raise ValueError(f'gains.k needs {lqr.NU * lqr.NX_FULL} values, got {len(k)}')
        return lqr.gains_from_matrix(np.reshape(k, (lqr.NU, lqr.NX_FULL)), base.u0,
                                     name='manual', integrate=base.integrate)
    Q, R = _weights(values, design if design is not None and design.Q.size else base)
    if np.array_equal(Q, base.Q) and np.array_equal(R, base.R):
        return base
    A, B, u0 = lqr.plant()
    return lqr.lqr_design(A, B, Q, R, u0, base.integrate, name=f'{base.name}-tuned')


def _weights(values: dict, fill: GainSet) -> tuple:
    """(Q, R) of the ``lqr.q_diag`` / ``lqr.r_diag`` values; ``[0.0]`` takes ``fill``'s."""
    q = [float(v) for v in values['lqr.q_diag']]
    r = [float(v) for v in values['lqr.r_diag']]
    return (np.diag(q) if q != [0.0] else fill.Q), (np.diag(r) if r != [0.0] else fill.R)


def read_back(gains: GainSet) -> dict:
    """The ``lqr.q_diag``, ``lqr.r_diag`` and ``gains.k`` values of ``gains`` (in force)."""
    q = np.diag(gains.Q).tolist() if gains.Q.size else [0.0]
    r = np.diag(gains.R).tolist() if gains.R.size else [0.0]
    return {'lqr.q_diag': q, 'lqr.r_diag': r, 'gains.k': np.ravel(gains.K).tolist()}


class ControllerNode(Node):
    """ROS shell around :class:`~trt_control.controller.Controller`."""

    def __init__(self, name: str = 'controller', **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.values = declare_node_params(self, 'controller',
                                          ('controller', 'altitude', 'velocity_hold'))
        cfg = core_config(self.values)
        if self.values['attitude_source'] not in ('estimator', 'ground_truth'):
            raise ValueError("attitude_source: expected 'estimator' or 'ground_truth', got "
                             f"{self.values['attitude_source']!r}")
        self.base_gains = lqr.design_from_config(self.values['lqr.config'] or None)
        hold = velocity_hold_from_config(cfg, self.base_gains)
        self.core = Controller(gains_from_values(self.values, self.base_gains),
                               controller_config_from(cfg), altitude_from_config(cfg),
                               armed=bool(self.values['armed']),
                               velocity_hold=VelocityHold(hold) if hold is not None else None)
        self._hold = hold is not None
        period_ns = 1e9 / float(cfg['controller']['loop_hz'])
        self.schedule = PeriodSchedule(
            period_ns, (int(cfg['controller']['stale_periods']) - 0.5) * period_ns,
            float(self.values['setpoint_timeout_s']) * 1e9, float(self.values['input_timeout_s']))
        from_attitude = self.values['attitude_source'] == 'estimator'
        self.altitude = AltitudeInput(self, self.values['altitude_source'], self.schedule.now_ns,
                                      timeout_s=float(self.values['altitude_timeout_s']),
                                      feed=from_attitude,
                                      max_std_m=float(self.values['altitude_max_std_m']),
                                      on_reject=self._rejected)
        self._feed_height = from_attitude and self.altitude.source == 'estimate'
        self.setpoint = None
        self._new_setpoint = False
        self.attitude = None          # (t_ns, [phi theta psi p q r], velocity or None)
        self.periods = 0
        self.tuning_errors = 0
        self._mode = None             # (mode, reason) of the last period, for the log
        self._tuning_lock = threading.Lock()
        self._closed = False            # destroy_node ran: a late retune must not touch the node
        self._pub_cmd = self.create_publisher(ActuatorCommand, '/trt/actuator_command', GRAPH_QOS)
        self._pub_status = self.create_publisher(ControllerStatus, '/trt/controller_status',
                                                 GRAPH_QOS)
        self._last_cmd = None
        self._cmd_writer = cv.CommandWriter()
        self._status_writer = cv.StatusWriter()
        self._att_reader = cv.AttitudeReader()
        if self.values['attitude_source'] == 'estimator':
            self.create_subscription(Attitude, '/trt/attitude', self._on_attitude, GRAPH_QOS,
                                     raw=True)
        else:
            self.create_subscription(VehicleState, '/trt/ground_truth', self._on_truth,
                                     GRAPH_QOS, raw=True)
        self.create_subscription(Setpoint, '/trt/setpoint', self._on_setpoint, GRAPH_QOS,
                                 raw=True)
        self.create_subscription(Clock, '/clock', self._on_clock, GRAPH_QOS, raw=True)
        # Wall (steady) clock: in lockstep sim time stands still until this node answers.
        self.create_timer(self.schedule.wall_timeout_s / 2.0, self._on_wall_timer,
                          clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self._writing_back = False
        self._read_back(self.core.gains)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    # ------------------------------------------------------------------ inputs
    def _on_setpoint(self, msg: bytes) -> None:
        t_ns, sp = cv.setpoint_stamped(msg)
        verdict = self.schedule.on_setpoint(t_ns, sp.in_range())
        if verdict is USE:
            self.setpoint = sp
            self._new_setpoint = True  # the core checks a setpoint once, when it is new
        elif verdict is not REPEAT:
            self._rejected('setpoint', verdict, t_ns)

    @property
    def last_status(self) -> ControllerStatus:
        """The core's ``ControllerStatus`` of the last period served (None before one)."""
        return self.core.status() if self.periods else None

    def _on_attitude(self, msg: bytes) -> None:
        t_ns = self._att_reader.read(msg)
        s = self._att_reader.sample
        velocity = None
        if self._hold and s[cv.A_VEL_VAR] > 0.0:          # (only the velocity hold uses it)
            velocity = s[cv.A_VELOCITY:cv.A_VELOCITY + 3].copy()
        self._attitude_arrived(t_ns, s, s[cv.A_VALID] != 0.0, velocity,
                               self._feed_height)

    def _on_truth(self, msg: bytes) -> None:
        g = cv.vehicle_state_to_arrays(msg)
        self._attitude_arrived(g['t_ns'], np.concatenate([g['euler'], g['omega']]), True,
                               g['velocity'])

    def _attitude_arrived(self, t_ns: int, attitude: np.ndarray, valid: bool,
                          velocity: np.ndarray | None = None, height: bool = False) -> None:
        """Check an attitude, keep it if usable, serve what the schedule says.

        ``attitude``: ``[phi, theta, psi, p, q, r]`` [rad, rad/s] (the first six entries are
        used, copied; with ``height`` the ``AttitudeReader`` sample, whose height and climb
        rate feed the altitude input when the sample is used). ``valid``: the estimator's
        flag. ``velocity``: its world velocity [m/s] (3,) or None (the velocity hold's input).
        """
        usable = bool(valid) and bool(usable6(attitude, self.core.config.max_rate))
        if valid and not usable:
            self.core.rejected_inputs += 1
        verdict, serves = self.schedule.on_attitude(t_ns, usable)
        if serves is RESEND:
            if self._last_cmd is not None:
                self._pub_cmd.publish(self._last_cmd)    # lockstep resend: same answer
            return
        if verdict is FUTURE or verdict is OLD:
            self._rejected('attitude', verdict, t_ns)
            return
        if verdict is USE:
            self.attitude = (t_ns, attitude[:6].copy(), velocity)
            if height:
                self.altitude.from_estimate(t_ns, usable, float(attitude[cv.A_POSITION + 2]),
                                            float(attitude[cv.A_POS_VAR + 8]),
                                            float(attitude[cv.A_VELOCITY + 2]))
        for serve in serves:
            self._serve(serve)

    def _on_clock(self, msg: bytes) -> None:
        for serve in self.schedule.on_clock(cv.clock_to_ns(msg), time.monotonic()):
            self._serve(serve)

    def _on_wall_timer(self) -> None:
        """Lockstep: serve a period whose attitude has not come within ``input_timeout_s``."""
        for serve in self.schedule.on_wall_timer(time.monotonic()):
            self.get_logger().warning(
                f'period t = {serve.t_ns * 1e-9:.6f} s served without its attitude after '
                f'{self.schedule.wall_timeout_s} s wall (input_timeout_s): the estimator did '
                f'not answer ({self.schedule.timeout_serves} such periods)',
                throttle_duration_sec=1.0)
            self._serve(serve)

    def _rejected(self, what: str, verdict: str, t_ns: int) -> None:
        self.core.rejected_inputs += 1
        reason = why(verdict, 'not finite, out of range or too uncertain')
        self.get_logger().warning(
            f'{what} at t = {t_ns * 1e-9:.6f} s rejected ({reason}; clock '
            f'{self.schedule.now_ns() * 1e-9:.6f} s); {self.core.rejected_inputs} inputs '
            'rejected so far', throttle_duration_sec=1.0)

    # ------------------------------------------------------------------ the period
    def _serve(self, serve: Serve) -> None:
        """One control period: unpack, call the core, publish command and status."""
        t_ns = serve.t_ns
        if serve.fresh and self.attitude is not None:
            att_t, att, velocity = self.attitude
        else:
            att_t, att, velocity = None, None, None
        setpoint, self._new_setpoint = (self.setpoint if self._new_setpoint else None), False
        core = self.core
        altitude, climb_rate = self.altitude.height_at(t_ns)
        mode = core.run_period(t_ns * 1e-9, att, setpoint, altitude,
                               attitude_time=None if att_t is None else att_t * 1e-9,
                               setpoint_fresh=self.schedule.setpoint_fresh(t_ns),
                               velocity=velocity, climb_rate=climb_rate)
        self.periods += 1
        self._last_cmd = self._cmd_writer.write_u(t_ns, core.u, core.armed)
        self._pub_cmd.publish(self._last_cmd)
        self._pub_status.publish(self._status_writer.write_period(t_ns, core))
        if (mode, core.failsafe_reason) != self._mode:
            self._log_mode(t_ns, mode, core.failsafe_reason)

    def _log_mode(self, t_ns: int, mode: int, reason: int) -> None:
        """Log entering and leaving the failsafe (not every period)."""
        previous, self._mode = self._mode, (mode, reason)
        t = t_ns * 1e-9
        if mode == MODE_FAILSAFE:
            self.get_logger().warning(f'failsafe at t = {t:.3f} s: '
                                      + ', '.join(reason_names(reason)))
        elif previous is not None and previous[0] == MODE_FAILSAFE:
            self.get_logger().info(f'failsafe ended at t = {t:.3f} s: inputs fresh again')

    # ------------------------------------------------------------------ live tuning
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate tuning changes now; re-solve in a worker thread; refuse the rest."""
        if self._writing_back:
            return SetParametersResult(successful=True)    # (the node's own read-back)
        tuning = {p.name: p.value for p in params
                  if p.name in ('lqr.q_diag', 'lqr.r_diag', 'gains.k')}
        others = [p.name for p in params if p.name not in tuning]
        if others:
            return SetParametersResult(successful=False,
                                       reason=f'read-only while running: {others}')
        values = {**self.values, **tuning}
        try:
            self._check_tuning(values, tuning)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.values = values
        threading.Thread(target=self._retune, args=(values, set(tuning)), daemon=True).start()
        return SetParametersResult(successful=True)

    def _check_tuning(self, values: dict, changed: set) -> None:
        """Cheap checks before accepting: sizes, symmetry/definiteness, finiteness."""
        n_aug = lqr.NX + len(self.base_gains.integrate)
        if 'gains.k' in changed:
            k = [float(v) for v in values['gains.k']]
            if len(k) != lqr.NU * lqr.NX_FULL or not np.all(np.isfinite(k)):
                raise ValueError(f'gains.k needs {lqr.NU * lqr.NX_FULL} finite values')
            return
        design = self.core.gains if self.core.gains.Q.size else self.base_gains
        Q, R = _weights(values, design)
        lqr.validate_weights(Q, R, n_aug)

    def _retune(self, values: dict, changed: set) -> None:
        """Worker thread: design the new gain set, hand it to the core for the next period."""
        with self._tuning_lock:
            if self._closed:
                return
            try:
                gains = gains_from_values(values, self.base_gains, changed, self.core.gains)
            except ValueError as exc:
                self.tuning_errors += 1
                self.get_logger().error(f'gain change refused: {exc}')
                return
            self.core.set_gains(gains)
            self._read_back(gains)
            self.get_logger().info(f'new gain set {gains.name!r} queued')

    def _read_back(self, gains: GainSet) -> None:
        """Make the tuning parameters read ``gains`` (the set in force, or about to be)."""
        from rclpy.parameter import Parameter

        values = read_back(gains)
        self._writing_back = True
        try:
            self.set_parameters([Parameter(n, value=v) for n, v in values.items()])
        finally:
            self._writing_back = False
        self.values.update(values)

    def destroy_node(self) -> None:
        """Wait for a gain design in progress, then destroy; later ones do nothing."""
        with self._tuning_lock:
            self._closed = True
        return super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the controller node until Ctrl-C (``ros2 run`` entry point)."""
    return run_node(ControllerNode, 'controller', args)


if __name__ == '__main__':
    sys.exit(main())
