"""The estimator node (``ros2 run trt_control estimator``): /trt/imu -> /trt/attitude.

Gyro-bias calibration, then the filter chosen by ``estimator.filter`` (``complementary`` as the
firmware's QuatCalc, ``mahony`` or ``madgwick``); equations in ``trt_control.estimator``.
One Attitude is published per IMU sample, stamped like the sample. A NaN, Inf or out-of-range
sample is dropped and counted (``dropped_samples``); the previous estimate is republished so a
lockstep graph keeps moving, and nothing non-finite ever leaves the node. A sample with the
same stamp as the last one (the lockstep plant resending a period) gets the last answer again.
Raw subscription and CDR-bytes publishing (``trt_common.cdr``).
"""

import sys

from rclpy.node import Node
from sensor_msgs.msg import Imu

from trt_common.node_params import run_node
from trt_control import conversions as cv
from trt_control.estimator import estimator_from_config
from trt_control.node_common import GRAPH_QOS, core_config, declare_node_params
from trt_msgs.msg import Attitude


class EstimatorNode(Node):
    """ROS shell around :class:`~trt_control.estimator.AttitudeEstimator`."""

    def __init__(self, name='estimator', **kwargs):
        super().__init__(name, **kwargs)
        self.values = declare_node_params(self, 'estimator', ('controller', 'estimator'))
        cfg = core_config(self.values)
        self.core = estimator_from_config(cfg)
        self.nominal_dt = 1.0 / float(cfg['controller']['loop_hz'])
        self._last_stamp = None     # ns, newest sample seen (duplicate detection)
        self._last_used = None      # ns, newest sample the filter used (its dt)
        self._last_msg = None
        self._writer = cv.AttitudeWriter()
        self._imu = cv.ImuReader()
        self._pub = self.create_publisher(Attitude, '/trt/attitude', GRAPH_QOS)
        self.create_subscription(Imu, '/trt/imu', self._on_imu, GRAPH_QOS, raw=True)

    def _on_imu(self, data):
        """Unpack the sample (CDR bytes), step the filter, publish the estimate."""
        t_ns = self._imu.read(data)
        if self._last_stamp is not None and t_ns <= self._last_stamp:
            if t_ns == self._last_stamp and self._last_msg is not None:
                self._pub.publish(self._last_msg)      # lockstep resend: same answer
            return
        self._last_stamp = t_ns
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


def main(args=None):
    """Run the estimator node until Ctrl-C (``ros2 run`` entry point)."""
    return run_node(EstimatorNode, 'estimator', args)


if __name__ == '__main__':
    sys.exit(main())
