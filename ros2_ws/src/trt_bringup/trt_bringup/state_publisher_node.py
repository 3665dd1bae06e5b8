"""State publisher node: the flight's odometry and ``/tf`` live, for rviz and Foxglove.

``ros2 run trt_bringup state_publisher`` beside a running graph (``sim.launch.py``,
``trt fly --processes``).

Subscribes ``/trt/ground_truth`` and ``/trt/attitude`` (raw CDR); publishes, at ``rate_hz``
(50) of their stamps, ``/trt/odometry/ground_truth`` and ``/trt/odometry/estimate``
(nav_msgs/Odometry) and, where ``tf2_msgs`` is installed, ``/tf`` (world -> base_link ->
rotor_i). The messages and frames are those of :mod:`trt_bringup.odometry`, the same bytes
the recorder writes into the bag (which it does itself, so a bag has them whether this node
runs or not; the recorder does not record these topics from the graph).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from rclpy.node import Node

from trt_bringup import node_specs, odometry
from trt_bringup.conversions import AttitudeReader, TruthReader
from trt_common.cdr import time_ns_at
from trt_common.node_params import GRAPH_QOS, run_node

if TYPE_CHECKING:
    from typing import Any


class StatePublisherNode(Node):
    """Odometry and ``/tf`` from ground truth and the attitude estimate (module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('state_publisher', **kwargs)
        from nav_msgs.msg import Odometry

        from trt_msgs.msg import Attitude, VehicleState

        self.values = node_specs.declare(self, 'state_publisher', node_specs.STATE_PUBLISHER)
        rate = float(self.values['rate_hz'])
        from trt_sim.params import load_params

        arms = load_params(self.values['vehicle_config'] or None).arms
        self.frames = odometry.FlightFrames(arms)
        self._truth_rate = odometry.Decimator(rate)
        self._estimate_rate = odometry.Decimator(rate)
        self._truth = TruthReader()
        self._attitude = AttitudeReader()
        self._pub_truth = self.create_publisher(Odometry, odometry.ODOMETRY_TRUTH, GRAPH_QOS)
        self._pub_estimate = self.create_publisher(Odometry, odometry.ODOMETRY_ESTIMATE,
                                                   GRAPH_QOS)
        self._pub_tf = None
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            self.get_logger().info('tf2_msgs is not installed: no /tf (the recorder writes it '
                                   'into the bag)')
        else:
            self._pub_tf = self.create_publisher(TFMessage, odometry.TF_TOPIC, GRAPH_QOS)
        self.create_subscription(VehicleState, '/trt/ground_truth', self._on_truth, GRAPH_QOS,
                                 raw=True)
        self.create_subscription(Attitude, '/trt/attitude', self._on_attitude, GRAPH_QOS,
                                 raw=True)

    def _on_truth(self, data: bytes) -> None:
        """Publish the truth's odometry (and /tf) for a ground-truth sample due at rate_hz."""
        t_ns = time_ns_at(data, 4)
        if t_ns is None or not self._truth_rate(t_ns):
            return
        p, v, q, w, tilt = self._truth.read(data)
        self._pub_truth.publish(self.frames.truth_odometry(t_ns, p, v, q, w))
        if self._pub_tf is not None:
            self._pub_tf.publish(self.frames.tf(t_ns, p, q, tilt))

    def _on_attitude(self, data: bytes) -> None:
        """Publish the estimate's odometry for an attitude sample due at rate_hz."""
        t_ns = time_ns_at(data, 4)
        if t_ns is None or not self._estimate_rate(t_ns):
            return
        estimate = self._attitude.read(data)
        if estimate is not None:               # (an invalid estimate has no pose)
            self._pub_estimate.publish(self.frames.estimate_odometry(t_ns, **estimate))


def main(argv: list[str] | None = None) -> int:
    """``ros2 run trt_bringup state_publisher``."""
    return run_node(StatePublisherNode, 'state_publisher', argv)


if __name__ == '__main__':
    sys.exit(main())
