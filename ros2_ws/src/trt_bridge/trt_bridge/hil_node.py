"""The HIL transmitter of ``trt hil``: the pilot's setpoints as the firmware's RC, plus arming.

Sits where a pilot's radio sits. Subscribes ``/trt/setpoint`` (the scripted pilot with
``output: setpoint``) and publishes ``/trt/rc`` (``trt_msgs/RcInput`` with ``raw`` pulses), which
the bridge (``forward: rc``) sends as RC_CHANNELS_OVERRIDE. The pulses are the exact inverse of
the firmware's linear ``trt_sp_from_rc`` with the FC's own ``RC_GAIN_*`` parameters
(``trt_bridge.conversions.rc_override_from_setpoint``; the firmware applies no deadband or expo,
so trt_control's shaped RC cannot be used, docs/FIRMWARE.md "Setpoints").

Start-up sequence (sim time, during the plant's ``hold_s``; docs/FIRMWARE.md "Arming"):
throttle closed and sticks centred until ``throttle_up_s``; from ``arm_at_s`` (after the
firmware's calibration at rest, 150 samples, 0.5 s) MAV_CMD_COMPONENT_ARM_DISARM(1) is sent every
0.1 s of sim time until an HIL answer reports SAFETY_ARMED (the firmware arms only with RC fresh,
calibration done and throttle low); then the scenario's setpoints.

Fault injection for tests: ``events`` is a list of ``(t_sim_s, callable)`` fired once each when
the setpoint stream reaches that sim time; ``rc_drop`` ``(t0, t1)`` [s] sends no RC frames in
that window (the firmware's RC-loss failsafe after 0.5 s).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rclpy.node import Node
from rclpy.parameter import Parameter

from trt_bridge import conversions as cv
from trt_common.node_params import GRAPH_QOS
from trt_msgs.msg import ActuatorCommand, RcInput, Setpoint

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping, Sequence
    from typing import Any


ARM_RETRY_S = 0.1   # [s] sim time between ARM_DISARM commands while not armed


class HilTransmitterNode(Node):
    """``/trt/setpoint`` -> ``/trt/rc`` pulses for the firmware; arms it (see module docstring).

    ``gains``: the FC's ``RC_GAIN_ROLL/PITCH/YAW/THR``; ``tilt_limit`` [rad] (ch5/ch6 full
    scale); ``arm``: callable sending the arm command; ``arm_at_s``, ``throttle_up_s`` [s].
    """

    def __init__(self, gains: Mapping[str, float], tilt_limit: float, arm: Callable[[], object],
                 arm_at_s: float = 0.6, throttle_up_s: float = 1.2, events: Sequence[tuple] = (),
                 rc_drop: tuple[float, float] | None = None, **kwargs: Any) -> None:
        kwargs.setdefault('parameter_overrides', [])
        kwargs['parameter_overrides'] = [*kwargs['parameter_overrides'],
                                         Parameter('use_sim_time', value=True)]
        super().__init__('hil_transmitter', **kwargs)
        self.gains = dict(gains)
        self.tilt_limit = float(tilt_limit)
        self._arm = arm
        self.arm_at_s = float(arm_at_s)
        self.throttle_up_s = float(throttle_up_s)
        self.events = sorted(events, key=lambda e: e[0])
        self.rc_drop = rc_drop
        self.armed = False
        self.armed_at_s = None
        self.arm_commands = 0
        self._next_arm = self.arm_at_s
        self.frames = 0
        self.dropped = 0
        self._t = 0.0
        self._pub = self.create_publisher(RcInput, '/trt/rc', GRAPH_QOS)
        self.create_subscription(Setpoint, '/trt/setpoint', self._on_setpoint, GRAPH_QOS)
        self.create_subscription(ActuatorCommand, '/trt/actuator_command', self._on_command,
                                 GRAPH_QOS)

    def _on_command(self, msg: ActuatorCommand) -> None:
        if msg.armed and not self.armed:
            self.armed = True
            self.armed_at_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        elif not msg.armed:
            self.armed = False

    def _on_setpoint(self, msg: Setpoint) -> None:
        """One RC frame per pilot setpoint (50 Hz of sim time)."""
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self._t = t
        while self.events and self.events[0][0] <= t:
            self.events.pop(0)[1]()
        if t < self.throttle_up_s:
            msg = Setpoint(header=msg.header, thrust_scale=0.0)   # closed, sticks centred
            if t >= self._next_arm and not self.armed:
                self._next_arm = t + ARM_RETRY_S
                self.arm_commands += 1
                self._arm()
        if self.rc_drop is not None and self.rc_drop[0] <= t < self.rc_drop[1]:
            self.dropped += 1
            return
        ov = cv.rc_override_from_setpoint(msg, self.gains, self.tilt_limit)
        if ov is None:
            self.get_logger().warning(f'setpoint at t = {t:.3f} s not representable as RC',
                                      throttle_duration_sec=2.0)
            return
        self.frames += 1
        raw = [int(v) for v in ov.chan_raw[:8]]
        self._pub.publish(RcInput(header=msg.header, raw=raw, normalized=[], valid=True,
                                  frame_count=self.frames))
