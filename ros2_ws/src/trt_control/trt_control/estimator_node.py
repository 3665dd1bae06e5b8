"""The estimator node (``ros2 run trt_control estimator``): sensors -> /trt/attitude.

``estimator.filter`` chooses the filter: ``ekf`` (default; ``trt_control.thrust_drag_ekf``:
/trt/imu, /trt/actuator_command, /trt/baro and /trt/mag in; attitude, velocity and their
covariances out), ``ekf_steady`` (the firmware's: the EKF with its steady-state gain at hover,
``trt_control.steady_ekf``; /trt/imu and /trt/actuator_command, the barometer and magnetometer
taken and not fused), or one of the attitude filters of ``trt_control.estimator``
(``complementary`` as the thesis firmware's QuatCalc, ``mahony`` or ``madgwick``: /trt/imu only,
after a gyro-bias calibration). It never reads /trt/ground_truth (a real vehicle has none).

Inputs follow the rule of :mod:`trt_common.freshness`, by the node's clock (sim time in the
graph): a sample stamped more than a period and a half ahead of the clock, or not newer than
the last one used, is rejected and counted and changes nothing. Every other IMU sample is
answered with one Attitude stamped like it: the new estimate (``valid`` true) for a valid
sample, and an *invalid* one (``valid`` false, NaN orientation, rates and velocity) for a NaN,
Inf or out-of-range sample, which the filter does not use and whose stamp does not move the
filter's clock (the next valid sample's step spans the gap: at most ``imu_timeout_s`` for the
attitude filters, after which the step restarts at the nominal period; at most the EKF's
``max_dt_s``). So a lockstep graph keeps moving on bad samples, and the controller sees the
bad period as one without an attitude. A sample with the same stamp as the last one used (the
lockstep plant resending a period) gets the same answer again, and a resent invalid sample
another invalid answer. Nothing from an earlier sample is ever published with a newer stamp.
While calibrating (``calibrated`` false) the estimate is invalid too (published when
``publish_during_calibration``). The EKF's estimate is also invalid after a covariance reset
(logged) until the filter has converged again; the controller holds its failsafe meanwhile.

The EKF's other inputs go through the same rule: the actuator command (judged against the
newest IMU stamp used, as a command answers an IMU period; a disarmed command means the
motors stop), the barometer and the magnetometer (by the node's clock). The counts
(``dropped_samples`` in the message; ``counts`` of :attr:`EstimatorNode.imu` and the other
streams) and a throttled warning say what was rejected and why. Raw subscriptions and
CDR-bytes publishing (``trt_common.cdr``).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, Imu, MagneticField

from trt_common.freshness import INVALID, REPEAT, USE, InputStream, why
from trt_common.node_params import run_node
from trt_control import conversions as cv
from trt_control import steady_ekf
from trt_control.estimator import estimator_from_config
from trt_control.node_common import GRAPH_QOS, core_config, declare_node_params
from trt_control.thrust_drag_ekf import ThrustDragEkf, ekf_config_from
from trt_msgs.msg import ActuatorCommand, Attitude
from trt_sim.params import default_params
from trt_sim.sensors import altitude_from_pressure

#: The filters with the EKF's interface: the EKF, and its steady-state form (the firmware's,
#: ``trt_control.steady_ekf``: no barometer or magnetometer, a constant gain).
EKF_FILTERS = ('ekf', 'ekf_steady')

if TYPE_CHECKING:
    from collections.abc import Callable
    from typing import Any

    import numpy as np

#: Nominal periods [s] of the EKF's other inputs (plant.yaml: 75 Hz magnetometer, 50 Hz
#: barometer) for their freshness rule; stale after 10 of them (not used for now).
MAG_PERIOD_S, BARO_PERIOD_S = 1.0 / 75.0, 1.0 / 50.0


class EstimatorNode(Node):
    """ROS shell around the EKF or an :class:`~trt_control.estimator.AttitudeEstimator`."""

    def __init__(self, name: str = 'estimator', **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.values = declare_node_params(self, 'estimator',
                                          ('controller.loop_hz', 'estimator', 'ekf'))
        cfg = core_config(self.values)
        self.filter = cfg['estimator']['filter']
        self.nominal_dt = 1.0 / float(cfg['controller']['loop_hz'])
        self.imu = InputStream('/trt/imu', self.nominal_dt * 1e9,
                               float(self.values['imu_timeout_s']) * 1e9)
        self._last_msg = None       # the answer to the last sample answered (for repeats)
        self._last_msg_ns = None    # its stamp
        self._writer = cv.AttitudeWriter(cv.ESTIMATOR_CODES.get(self.filter, 0))
        self._imu = cv.ImuReader()
        self._pub = self.create_publisher(Attitude, '/trt/attitude', GRAPH_QOS)
        if self.filter in EKF_FILTERS:
            self.core = (ThrustDragEkf(ekf_config_from(cfg)) if self.filter == 'ekf'
                         else steady_ekf.filter_from_config(cfg))
            self.resets = 0             # the filter's resets already logged
            period = self.nominal_dt * 1e9
            self.command = InputStream('/trt/actuator_command', period, 10 * period)
            self.baro = InputStream('/trt/baro', BARO_PERIOD_S * 1e9, 10 * BARO_PERIOD_S * 1e9)
            self.mag = InputStream('/trt/mag', MAG_PERIOD_S * 1e9, 10 * MAG_PERIOD_S * 1e9)
            self._cmd = cv.CommandReader()
            self._u = self._cmd.sample[0:6]     # (a view: the reader fills it in place)
            self._baro = cv.BaroReader()
            self._mag = cv.MagReader()
            self._baro_params = default_params().sensors.baro   # the ISA of the altitude
            self.create_subscription(ActuatorCommand, '/trt/actuator_command',
                                     self._on_command, GRAPH_QOS, raw=True)
            self.create_subscription(FluidPressure, '/trt/baro', self._on_baro, GRAPH_QOS,
                                     raw=True)
            self.create_subscription(MagneticField, '/trt/mag', self._on_mag, GRAPH_QOS,
                                     raw=True)
        else:
            self.core = estimator_from_config(cfg)
        self.create_subscription(Imu, '/trt/imu', self._on_imu, GRAPH_QOS, raw=True)

    def _now_ns(self) -> int:
        """The node's clock [ns] (sim time in the graph).

        ``Clock.now()`` without its ``Time`` object and handle guard (7 us against 2 us
        here, per IMU sample); the handle is used from the executor's thread, which also
        destroys the node, as ``trt_bringup.fly``'s shared time source does.
        """
        return self.get_clock().handle.get_now().nanoseconds

    def _on_imu(self, data: bytes) -> None:
        """One IMU sample (CDR bytes): the EKF's path or the attitude filter's."""
        if self.filter in EKF_FILTERS:
            self._on_imu_ekf(data)
        else:
            self._on_imu_filter(data)

    def _on_imu_filter(self, data: bytes) -> None:
        """Attitude filter: unpack the sample (CDR bytes), check it, step, publish the answer."""
        t_ns = self._imu.read(data)
        core = self.core
        last_used = self.imu.last_used_ns
        verdict = self.imu.check(t_ns, self._now_ns(),
                                 core.sample_valid(self._imu.sample))
        if verdict is USE:
            dt = self.nominal_dt
            if last_used is not None and t_ns - last_used <= self.imu.timeout_ns:
                dt = (t_ns - last_used) * 1e-9
            if not core.step(self._imu.sample, dt) and not (
                    core.calibrated or self.values['publish_during_calibration']):
                return                                 # calibrating, quietly
            self._answer(t_ns, core.calibrated)
        elif verdict is INVALID:
            core.dropped_samples += 1
            self._answer(t_ns, False)
        else:
            self._not_used(verdict, t_ns)

    def _on_imu_ekf(self, data: bytes) -> None:
        """EKF: the sample through the rule and the filter, publish the answer."""
        t_ns = self._imu.read(data)
        core = self.core
        verdict = self.imu.check(t_ns, self._now_ns(),
                                 core.sample_valid(self._imu.sample))
        if verdict is USE:
            if not core.step(t_ns, self._imu.sample) and not (
                    core.calibrated or self.values['publish_during_calibration']):
                return                                 # calibrating, quietly
            if core.resets != self.resets:
                self.resets = core.resets
                self.get_logger().warning(
                    f'EKF covariance not positive definite at t = {t_ns * 1e-9:.3f} s: reset '
                    f'to the rest state (reset {core.resets}); invalid until it converges')
            used = True
        elif verdict is INVALID:
            core.count_rejected_imu()
            used = False
        else:
            self._not_used(verdict, t_ns)
            return
        self._last_msg = msg = self._writer.write_ekf(t_ns, core.st, core.P, used)
        self._last_msg_ns = t_ns
        self._pub.publish(msg)

    def _not_used(self, verdict: str, t_ns: int) -> None:
        """A repeat gets the last answer again; an old or future sample is counted."""
        if verdict is REPEAT:
            if self._last_msg_ns == t_ns:
                self._pub.publish(self._last_msg)      # lockstep resend: the same answer
            return
        if self.filter in EKF_FILTERS:
            self.core.count_rejected_imu()
        else:
            self.core.dropped_samples += 1
        self._warn_rejected(verdict, t_ns)

    def _answer(self, t_ns: int, valid: bool) -> None:
        """Publish the estimate at ``t_ns`` (``valid``) or an invalid one; keep it for repeats."""
        core = self.core
        self._last_msg = msg = self._writer.write_state(t_ns, core.state, core.calibrated,
                                                        core.dropped_samples, valid)
        self._last_msg_ns = t_ns
        self._pub.publish(msg)


    def _warn_rejected(self, verdict: str, t_ns: int) -> None:
        c = self.imu.counts
        self.get_logger().warning(
            f'IMU sample at t = {t_ns * 1e-9:.6f} s rejected ({why(verdict)}); '
            f'{c.future} future, {c.old} old, {c.invalid} invalid so far',
            throttle_duration_sec=1.0)

    def _on_command(self, data: bytes) -> None:
        """The command sent, for the EKF's actuator model (disarmed: the motors stop)."""
        t_ns = self._cmd.read(data)
        u, core = self._u, self.core
        if self._cmd.sample[6] == 0.0:
            u[:] = 0.0
        ref = self.imu.last_used_ns
        verdict = self.command.check(t_ns, t_ns if ref is None else ref, core.command_valid(u))
        if verdict is USE:
            core.take_command(t_ns, u)
        elif verdict is not REPEAT:
            core.count_rejected('command')

    def _on_baro(self, data: bytes) -> None:
        t_ns = self._baro.read(data)
        z = altitude_from_pressure(float(self._baro.sample[0]), self._baro_params)
        self._offer(self.baro, t_ns, self.core.baro_valid(z), self.core.baro, z, 'baro')

    def _on_mag(self, data: bytes) -> None:
        t_ns = self._mag.read(data)
        m = self._mag.sample
        self._offer(self.mag, t_ns, self.core.mag_valid(m), self.core.take_mag, m, 'mag')

    def _offer(self, stream: InputStream, t_ns: int, valid: bool, take: Callable,
               value: np.ndarray | float, name: str) -> None:
        """A sample of one of the EKF's aiding streams through the rule, then ``take`` it."""
        verdict = stream.check(t_ns, self._now_ns(), valid)
        if verdict is USE:
            take(t_ns, value)
        elif verdict is not REPEAT:
            self.core.count_rejected(name)


def main(args: list[str] | None = None) -> int:
    """Run the estimator node until Ctrl-C (``ros2 run`` entry point)."""
    return run_node(EstimatorNode, 'estimator', args)


if __name__ == '__main__':
    sys.exit(main())
