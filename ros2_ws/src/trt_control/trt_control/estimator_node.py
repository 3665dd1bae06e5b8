"""The estimator node (``ros2 run trt_control estimator``): /trt/imu -> /trt/attitude.

Gyro-bias calibration, then the filter chosen by ``estimator.filter`` (``complementary`` as the
firmware's QuatCalc, ``mahony`` or ``madgwick``); equations in ``trt_control.estimator``.

Inputs follow the rule of :mod:`trt_common.freshness`, by the node's clock (sim time in the
graph): a sample stamped more than a period and a half ahead of the clock, or not newer than
the last one used, is rejected and counted and changes nothing. Every other sample is answered
with one Attitude stamped like it: the new estimate (``valid`` true) for a valid sample, and an
*invalid* one (``valid`` false, NaN orientation and rates) for a NaN, Inf or out-of-range
sample, which the filter does not use and whose stamp does not move the filter's clock (the
next valid sample's step spans the gap, at most ``imu_timeout_s``: a longer gap restarts the
step at the nominal period). So a lockstep graph keeps moving on bad samples, and the
controller sees the bad period as one without an attitude. A sample with the same stamp as the
last one used (the lockstep plant resending a period) gets the same answer again, and a resent
invalid sample another invalid answer. Nothing from an earlier sample is ever published with a
newer stamp. While calibrating (``calibrated``
false) the estimate is invalid too (published when ``publish_during_calibration``).

The counts (``dropped_samples`` in the message; ``counts`` of :attr:`EstimatorNode.imu`) and a
throttled warning say what was rejected and why. Raw subscription and CDR-bytes publishing
(``trt_common.cdr``).
"""

import sys

from rclpy.node import Node
from sensor_msgs.msg import Imu

from trt_common.freshness import FUTURE, INVALID, OLD, REPEAT, USE, InputStream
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
        self.imu = InputStream('/trt/imu', self.nominal_dt * 1e9,
                               float(self.values['imu_timeout_s']) * 1e9)
        self._last_msg = None       # the answer to the last sample answered (for repeats)
        self._last_msg_ns = None    # its stamp
        self._writer = cv.AttitudeWriter()
        self._imu = cv.ImuReader()
        self._pub = self.create_publisher(Attitude, '/trt/attitude', GRAPH_QOS)
        self.create_subscription(Imu, '/trt/imu', self._on_imu, GRAPH_QOS, raw=True)

    def _on_imu(self, data):
        """Unpack the sample (CDR bytes), check it, step the filter, publish the answer."""
        t_ns = self._imu.read(data)
        core = self.core
        last_used = self.imu.last_used_ns
        verdict = self.imu.check(t_ns, self.get_clock().now().nanoseconds,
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
        elif verdict is REPEAT:
            if self._last_msg_ns == t_ns:
                self._pub.publish(self._last_msg)      # lockstep resend: the same answer
        else:
            core.dropped_samples += 1
            self._warn_rejected(verdict, t_ns)

    def _answer(self, t_ns, valid):
        """Publish the estimate at ``t_ns`` (``valid``) or an invalid one; keep it for repeats."""
        core = self.core
        self._last_msg = self._writer.write_state(t_ns, core.state, core.calibrated,
                                                  core.dropped_samples, valid)
        self._last_msg_ns = t_ns
        self._pub.publish(self._last_msg)

    def _warn_rejected(self, verdict, t_ns):
        why = {FUTURE: 'stamped in the future', OLD: 'not newer than the last one used'}
        c = self.imu.counts
        self.get_logger().warning(
            f'IMU sample at t = {t_ns * 1e-9:.6f} s rejected ({why[verdict]}); '
            f'{c.future} future, {c.old} old, {c.invalid} invalid so far',
            throttle_duration_sec=1.0)


def main(args=None):
    """Run the estimator node until Ctrl-C (``ros2 run`` entry point)."""
    return run_node(EstimatorNode, 'estimator', args)


if __name__ == '__main__':
    sys.exit(main())
