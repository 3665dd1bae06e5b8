"""The bridge's observer interface (no ROS): what a program running the bridge can watch.

``trt hil`` uses it for its round trips, firmware states, telemetry facts and the "no HIL frames"
fault, instead of replacing the bridge's callbacks.
"""


from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sensor_msgs.msg import Imu

    from trt_bridge import codec
    from trt_bridge.framing import Frame


class BridgeObserver:
    """What a program running the bridge can watch (``BridgeNode.add_observer``).

    Subclass it and override what you need (these defaults do nothing). The methods run in the
    bridge's callbacks, so they must be quick and must not raise.
    """

    def on_frame(self, link: str, frame: Frame) -> None:
        """A ``framing.Frame`` from the FC on ``link`` (``'fc'`` or ``'telemetry'``)."""

    def hil_sample(self, msg: Imu) -> bool:
        """A ``/trt/imu`` sample about to become a HIL_SENSOR; False withholds it."""
        return True

    def on_hil_sent(self, time_usec: int) -> None:
        """A HIL_SENSOR with ``time_usec`` [us] was written to the port."""

    def on_hil_answer(self, hac: codec.Message) -> None:
        """A HIL_ACTUATOR_CONTROLS (``codec.HilActuatorControls``) arrived."""
