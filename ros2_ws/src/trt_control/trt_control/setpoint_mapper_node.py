"""The setpoint mapper node (``ros2 run trt_control setpoint_mapper``): /trt/rc -> /trt/setpoint.

Right stick roll/pitch angles, left stick throttle and yaw rate (thesis fig. 2.7), receiver
gains, deadband and expo as ``receiver.*`` parameters, two channels for forward/sideways tilt
feed-forward (sec. 5.6) and an altitude-hold switch; mapping and RC-loss action (no valid frame
for ``receiver.rc_timeout_s``: level attitude and a slow descent) in ``trt_control.setpoint``.
A setpoint is published for every RC frame, and on a ``publish_rate_hz`` timer (sim time when
``use_sim_time`` is set) whenever no frame came since the timer's last tick, so RC loss is
noticed even when no frame arrives at all, and frames at the timer's rate do not give two
setpoints per frame. Raw subscription and CDR-bytes publishing (``trt_sim.cdr``).
"""

import sys

from rclpy.node import Node

from trt_control import conversions as cv
from trt_control.node_common import GRAPH_QOS, AltitudeInput, core_config, declare_node_params
from trt_control.setpoint import SetpointMapper, mapper_config_from
from trt_msgs.msg import RcInput, Setpoint
from trt_sim.node_params import run_node


class SetpointMapperNode(Node):
    """ROS shell around :class:`~trt_control.setpoint.SetpointMapper`."""

    def __init__(self, name='setpoint_mapper', **kwargs):
        super().__init__(name, **kwargs)
        self.values = declare_node_params(self, 'setpoint_mapper', ('receiver',))
        self.core = SetpointMapper(mapper_config_from(core_config(self.values)))
        self.altitude = AltitudeInput(self, self.values['altitude_source'])
        self.frames = 0
        self._frame_since_tick = False
        self._writer = cv.SetpointWriter()
        self._pub = self.create_publisher(Setpoint, '/trt/setpoint', GRAPH_QOS)
        self.create_subscription(RcInput, '/trt/rc', self._on_rc, GRAPH_QOS, raw=True)
        self.create_timer(1.0 / float(self.values['publish_rate_hz']), self._on_timer)

    def _now_ns(self):
        return self.get_clock().now().nanoseconds

    def _on_rc(self, msg):
        """Map one RC frame and publish the setpoint."""
        _t, valid, normalized = cv.rc_to_arrays(msg)
        self.frames += 1
        self._frame_since_tick = True
        t_ns = self._now_ns()
        sp = self.core.update(t_ns * 1e-9, valid, normalized, self.altitude.value)
        self._pub.publish(self._writer.write(t_ns, sp))

    def _on_timer(self):
        """Periodic setpoint when frames have stopped (and RC-loss detection then)."""
        if self._frame_since_tick:
            self._frame_since_tick = False     # the frame's own setpoint is the latest
            return
        t_ns = self._now_ns()
        sp = self.core.update(t_ns * 1e-9, altitude=self.altitude.value)
        self._pub.publish(self._writer.write(t_ns, sp))


def main(args=None):
    """Run the setpoint_mapper node until Ctrl-C (``ros2 run`` entry point)."""
    return run_node(SetpointMapperNode, 'setpoint_mapper', args)


if __name__ == '__main__':
    sys.exit(main())
