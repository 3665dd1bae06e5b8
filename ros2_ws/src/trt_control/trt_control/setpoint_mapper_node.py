"""The setpoint mapper node (``ros2 run trt_control setpoint_mapper``): /trt/rc -> /trt/setpoint.

Right stick roll/pitch angles, left stick throttle and yaw rate (thesis fig. 2.7), receiver
gains, deadband and expo as ``receiver.*`` parameters, two channels for forward/sideways tilt
feed-forward (sec. 5.6) and an altitude-hold switch; mapping and RC-loss action (no valid frame
for ``receiver.rc_timeout_s``: level attitude and a slow descent) in ``trt_control.setpoint``.
A setpoint is published for every RC frame, and on a ``publish_rate_hz`` timer (sim time when
``use_sim_time`` is set) at a tick with no frame in the last 1.5 timer periods, so RC loss is
noticed even when no frame arrives at all, and frames at the timer's rate do not give two
setpoints per frame. The tick decides by the node's clock, not by counting ticks: in a fast
lockstep run ticks can come late and back to back at one sim instant (an executor busy for
several periods, ``trt_common.intra_process``), and they then give at most one setpoint.

RC frames follow :mod:`trt_common.freshness` by the frame's own stamp and the node's clock: a
frame stamped in the future, not newer than the last one used, or older than
``receiver.rc_timeout_s`` counts as an invalid frame (it is counted, its sticks are not used,
and it does not hold off the RC-loss action); a repeat of the last frame is not new evidence
of a working link either. The altitude is used only while fresh (``altitude_timeout_s``). Raw
subscription and CDR-bytes publishing (``trt_common.cdr``).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from rclpy.node import Node

from trt_common.freshness import USE, InputStream, why
from trt_common.node_params import run_node
from trt_control import conversions as cv
from trt_control.node_common import GRAPH_QOS, AltitudeInput, core_config, declare_node_params
from trt_control.setpoint import SetpointMapper, mapper_config_from
from trt_msgs.msg import RcInput, Setpoint

if TYPE_CHECKING:
    from typing import Any


class SetpointMapperNode(Node):
    """ROS shell around :class:`~trt_control.setpoint.SetpointMapper`."""

    def __init__(self, name: str = 'setpoint_mapper', **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.values = declare_node_params(self, 'setpoint_mapper', ('receiver',))
        config = mapper_config_from(core_config(self.values))
        self.core = SetpointMapper(config)
        self.altitude = AltitudeInput(self, self.values['altitude_source'], self._now_ns,
                                      timeout_s=float(self.values['altitude_timeout_s']),
                                      max_std_m=float(self.values['altitude_max_std_m']),
                                      on_reject=self._altitude_rejected)
        self.rc = InputStream('/trt/rc', 1e9 / float(self.values['publish_rate_hz']),
                              config.rc_timeout * 1e9)
        self.frames = 0
        self._period_ns = int(round(1e9 / float(self.values['publish_rate_hz'])))
        self._last_frame_ns = None     # node clock [ns] of the last RC frame
        self._last_tick_ns = None      # node clock [ns] of the last timer tick
        self._writer = cv.SetpointWriter()
        self._pub = self.create_publisher(Setpoint, '/trt/setpoint', GRAPH_QOS)
        self.create_subscription(RcInput, '/trt/rc', self._on_rc, GRAPH_QOS, raw=True)
        self.create_timer(1.0 / float(self.values['publish_rate_hz']), self._on_timer)

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _altitude_rejected(self, stream: str, verdict: str, t_ns: int) -> None:
        self.get_logger().warning(
            f'{stream} sample at t = {t_ns * 1e-9:.6f} s rejected ({why(verdict)}); '
            f'{self.altitude.rejected} so far', throttle_duration_sec=1.0)

    def _on_rc(self, msg: bytes) -> None:
        """Check and map one RC frame and publish the setpoint."""
        t_frame, valid, normalized = cv.rc_frame(msg)
        self.frames += 1
        t_ns = self._last_frame_ns = self._now_ns()
        fresh = t_ns - t_frame < self.rc.timeout_ns
        if self.rc.check(t_frame, t_ns, valid and fresh) is not USE:
            valid = False                      # counted by the core as an invalid frame
        sp = self.core.update(t_ns * 1e-9, valid, normalized, self.altitude.value_at(t_ns))
        self._pub.publish(self._writer.write(t_ns, sp, self.core.rc_lost))

    def _on_timer(self) -> None:
        """Periodic setpoint when frames have stopped (and RC-loss detection then)."""
        t_ns = self._now_ns()
        if t_ns == self._last_tick_ns:
            return                             # a late tick at the same instant as the last
        self._last_tick_ns = t_ns
        if (self._last_frame_ns is not None
                and 0 <= t_ns - self._last_frame_ns < self._period_ns * 1.5):
            return                             # the frame's own setpoint is the latest
        sp = self.core.update(t_ns * 1e-9, altitude=self.altitude.value_at(t_ns))
        self._pub.publish(self._writer.write(t_ns, sp, self.core.rc_lost))


def main(args: list[str] | None = None) -> int:
    """Run the setpoint_mapper node until Ctrl-C (``ros2 run`` entry point)."""
    return run_node(SetpointMapperNode, 'setpoint_mapper', args)


if __name__ == '__main__':
    sys.exit(main())
