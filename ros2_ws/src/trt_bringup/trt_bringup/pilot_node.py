"""Scripted pilot node: flies a scenario by RC (``/trt/rc``) or setpoints, at 50 Hz of sim time.

With ``output: rc`` (the default, what ``trt fly`` runs) the pilot is the transmitter: it sends
the stick positions that the setpoint mapper turns into the scenario's setpoint (the mapper's
exact inverse, ``trt_control.setpoint.rc_from_setpoint``), so the whole graph of fig. 5.5 is
flown. With ``output: setpoint`` it publishes ``trt_msgs/Setpoint`` on ``setpoint_topic``
directly (no mapper needed).

Driven by ``/clock``: every clock message advances the pilot core
(:class:`trt_bringup.pilot.ScriptedPilot`), which publishes on each 50 Hz tick of sim time. In
lockstep the clock only advances when the plant steps, so the pilot never runs ahead of the
plant; before the first ``/clock`` nothing is published (sim time is 0 and the plant waits for
its first command, not for a setpoint, so this does not deadlock). Parameters: ``scenario``
(built-in name or YAML path), ``rate_hz`` (50), ``output`` (rc | setpoint), ``setpoint_topic``
(``/trt/setpoint``); ``use_sim_time`` is forced on.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from trt_bringup import node_specs
from trt_bringup.conversions import setpoint_to_msg
from trt_bringup.pilot import ScriptedPilot
from trt_common.node_params import run_node
from trt_control.conversions import RcWriter, clock_to_ns
from trt_control.setpoint import mapper_config_from, rc_from_setpoint
from trt_msgs.msg import RcInput, Setpoint

if TYPE_CHECKING:
    from typing import Any

    from trt_bringup.scenario import Scenario


class PilotNode(Node):
    """Publishes the scenario setpoint on ``/trt/setpoint`` at ``rate_hz`` [Hz] of sim time."""

    def __init__(self, scenario: Scenario | None = None, **kwargs: Any) -> None:
        kwargs.setdefault('parameter_overrides', [])
        kwargs['parameter_overrides'] = [
            *kwargs['parameter_overrides'], Parameter('use_sim_time', value=True)]
        super().__init__('pilot', **kwargs)
        self.values = node_specs.declare(self, 'pilot', node_specs.PILOT)
        spec = scenario if scenario is not None else self.values['scenario']
        self.pilot = ScriptedPilot(spec, self.values['rate_hz'])
        self.output = self.values['output']
        if self.output not in ('rc', 'setpoint'):
            raise ValueError(f"output: expected 'rc' or 'setpoint', got {self.output!r}")
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        if self.output == 'rc':
            self._mapper_config = mapper_config_from()
            self._rc_writer = RcWriter()
            self._pub = self.create_publisher(RcInput, '/trt/rc', reliable)
        else:
            self._pub = self.create_publisher(
                Setpoint, self.values['setpoint_topic'], reliable)
        # Best effort matches a /clock publisher of either reliability; a lost tick only delays
        # the next setpoint to the following clock message.
        clock_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        self._clock_sub = self.create_subscription(Clock, '/clock', self._on_clock, clock_qos,
                                                   raw=True)
        self._done_logged = False

    def _on_clock(self, msg: bytes) -> None:
        """Unpack the sim time (CDR), ask the core for a setpoint, publish it if one is due."""
        stamp_ns = clock_to_ns(msg)
        t = stamp_ns * 1e-9
        values = self.pilot.update(t)
        if values is not None:
            if self.output == 'rc':
                self._frames = getattr(self, '_frames', 0) + 1
                channels = rc_from_setpoint(values, self._mapper_config)
                self._pub.publish(self._rc_writer.write(stamp_ns, channels, True, self._frames))
            else:
                self._pub.publish(setpoint_to_msg(values, stamp_ns))
        if not self._done_logged and self.pilot.finished(t):
            self._done_logged = True
            self.get_logger().info(
                f'scenario {self.pilot.scenario.name} finished at t = {t:.3f} s '
                '(holding the last setpoint)')


def main(argv: list[str] | None = None) -> int:
    """Run the pilot node until interrupted (``pilot`` console script)."""
    return run_node(PilotNode, 'pilot', argv)
