"""Message <-> plain value conversions for trt_bringup (the only module here touching msgs)."""

from trt_control.conversions import SETPOINT_FIELDS
from trt_msgs.msg import Setpoint

SETPOINT_FLOATS = tuple(f for f in SETPOINT_FIELDS if f != 'altitude_hold')   # the float fields


def setpoint_to_msg(values, stamp_ns, frame_id=''):
    """Build a ``trt_msgs/Setpoint`` from a :meth:`Scenario.setpoint` dict (SI) at ``stamp_ns``."""
    msg = Setpoint()
    msg.header.stamp.sec = int(stamp_ns // 1_000_000_000)
    msg.header.stamp.nanosec = int(stamp_ns % 1_000_000_000)
    msg.header.frame_id = frame_id
    for name in SETPOINT_FLOATS:
        setattr(msg, name, float(values[name]))
    msg.altitude_hold = bool(values['altitude_hold'])
    return msg


def setpoint_from_msg(msg):
    """``trt_msgs/Setpoint`` -> dict of the same keys as :meth:`Scenario.setpoint`."""
    out = {name: float(getattr(msg, name)) for name in SETPOINT_FLOATS}
    out['altitude_hold'] = bool(msg.altitude_hold)
    return out
