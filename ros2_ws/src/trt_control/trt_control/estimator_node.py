"""The estimator node (``ros2 run trt_control estimator``): sensors -> /trt/attitude.

``estimator.filter`` chooses the filter: ``ekf`` (default; ``trt_control.thrust_drag_ekf``:
/trt/imu, /trt/actuator_command, /trt/baro and /trt/mag in, attitude, velocity and their
covariances out), or one of the attitude filters of ``trt_control.estimator``
(``complementary`` as the firmware's QuatCalc, ``mahony``, ``madgwick``: /trt/imu only).
It never reads /trt/ground_truth (a real vehicle has none).

One Attitude is published per IMU sample, stamped like the sample. A NaN, Inf or
out-of-range sample is rejected and counted (``dropped_samples``) and does not move the
filter's clock; the estimate of the last good sample is published again, marked invalid for
the EKF, so a lockstep graph keeps moving and nothing non-finite ever leaves the node. A
sample with the same stamp as the last one (the lockstep plant resending a period) gets the
last answer again. The EKF's ``valid`` is false while calibrating and after a covariance
reset (logged) until the filter has converged again; the controller then holds its
failsafe. Raw subscriptions and CDR-bytes publishing (``trt_common.cdr``).
"""

import sys

from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, Imu, MagneticField

from trt_common.node_params import run_node
from trt_control import conversions as cv
from trt_control.estimator import estimator_from_config
from trt_control.node_common import GRAPH_QOS, core_config, declare_node_params
from trt_control.thrust_drag_ekf import ThrustDragEkf, ekf_config_from
from trt_msgs.msg import ActuatorCommand, Attitude
from trt_sim.params import default_params
from trt_sim.sensors import altitude_from_pressure


class EstimatorNode(Node):
    """ROS shell around the EKF or an :class:`~trt_control.estimator.AttitudeEstimator`."""

    def __init__(self, name='estimator', **kwargs):
        super().__init__(name, **kwargs)
        self.values = declare_node_params(self, 'estimator', ('controller', 'estimator', 'ekf'))
        cfg = core_config(self.values)
        self.filter = cfg['estimator']['filter']
        self.nominal_dt = 1.0 / float(cfg['controller']['loop_hz'])
        self._last_stamp = None     # ns, newest sample seen (duplicate detection)
        self._last_used = None      # ns, newest sample the filter used (its dt)
        self._last_msg = None
        self._imu = cv.ImuReader()
        self._writer = cv.AttitudeWriter(cv.ESTIMATOR_CODES.get(self.filter, 0))
        self._pub = self.create_publisher(Attitude, '/trt/attitude', GRAPH_QOS)
        if self.filter == 'ekf':
            self.core = ThrustDragEkf(ekf_config_from(cfg))
            self.resets = 0             # the filter's resets already logged
            self._cmd = cv.CommandReader()
            self._baro = cv.BaroReader()
            self._mag = cv.MagReader()
            self._baro_params = default_params().sensors.baro   # the ISA of the altitude
            self._on_imu = self._on_imu_ekf
            self.create_subscription(ActuatorCommand, '/trt/actuator_command',
                                     self._on_command, GRAPH_QOS, raw=True)
            self.create_subscription(FluidPressure, '/trt/baro', self._on_baro, GRAPH_QOS,
                                     raw=True)
            self.create_subscription(MagneticField, '/trt/mag', self._on_mag, GRAPH_QOS,
                                     raw=True)
        else:
            self.core = estimator_from_config(cfg)
            self._on_imu = self._on_imu_filter
        self.create_subscription(Imu, '/trt/imu', self._on_imu, GRAPH_QOS, raw=True)

    def _new_stamp(self, t_ns):
        """False for a repeated or older stamp (a repeat gets the last answer again)."""
        if self._last_stamp is not None and t_ns <= self._last_stamp:
            if t_ns == self._last_stamp and self._last_msg is not None:
                self._pub.publish(self._last_msg)      # lockstep resend: same answer
            return False
        self._last_stamp = t_ns
        return True

    def _on_imu_filter(self, data):
        """Attitude filter: unpack the sample (CDR bytes), step, publish the estimate."""
        t_ns = self._imu.read(data)
        if not self._new_stamp(t_ns):
            return
        dt = self.nominal_dt if self._last_used is None else (t_ns - self._last_used) * 1e-9
        core = self.core
        if core.step(self._imu.sample, dt):
            self._last_used = t_ns
        elif not (core.calibrated or self.values['publish_during_calibration']):
            return
        # (after a dropped sample this is the previous estimate again)
        self._last_msg = self._writer.write_state(t_ns, core.state, core.calibrated,
                                                  core.dropped_samples)
        self._pub.publish(self._last_msg)

    def _on_imu_ekf(self, data):
        """EKF: one IMU sample through the filter, publish the estimate (or the last, invalid)."""
        t_ns = self._imu.read(data)
        if not self._new_stamp(t_ns):
            return
        core = self.core
        used = core.step(t_ns, self._imu.sample)
        if not (core.calibrated or self.values['publish_during_calibration']):
            return
        if core.resets != self.resets:
            self.resets = core.resets
            self.get_logger().warning(
                f'EKF covariance not positive definite at t = {t_ns * 1e-9:.3f} s: reset to '
                f'the rest state (reset {core.resets}); invalid until it converges again')
        self._last_msg = self._writer.write_ekf(t_ns, core.st, core.P, used)
        self._pub.publish(self._last_msg)

    def _on_command(self, data):
        """The command sent (a disarmed command means the motors stop)."""
        t_ns = self._cmd.read(data)
        u = self._cmd.sample
        if u[6] == 0.0:
            u[0:6] = 0.0
        self.core.take_command(t_ns, u[0:6])

    def _on_baro(self, data):
        t_ns = self._baro.read(data)
        self.core.baro(t_ns, altitude_from_pressure(float(self._baro.sample[0]),
                                                    self._baro_params))

    def _on_mag(self, data):
        t_ns = self._mag.read(data)
        self.core.take_mag(t_ns, self._mag.sample)


def main(args=None):
    """Run the estimator node until Ctrl-C (``ros2 run`` entry point)."""
    return run_node(EstimatorNode, 'estimator', args)


if __name__ == '__main__':
    sys.exit(main())
