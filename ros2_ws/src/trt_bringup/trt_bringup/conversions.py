"""Message <-> plain value conversions for trt_bringup (the only module here touching msgs)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from trt_control.conversions import SETPOINT_FIELDS
from trt_msgs.msg import Setpoint

if TYPE_CHECKING:
    from rclpy.qos import QoSProfile

SETPOINT_FLOATS = tuple(f for f in SETPOINT_FIELDS if f != 'altitude_hold')   # the float fields


def setpoint_to_msg(values: dict, stamp_ns: int, frame_id: str = '') -> Setpoint:
    """Build a ``trt_msgs/Setpoint`` from a :meth:`Scenario.setpoint` dict (SI) at ``stamp_ns``."""
    msg = Setpoint()
    msg.header.stamp.sec = int(stamp_ns // 1_000_000_000)
    msg.header.stamp.nanosec = int(stamp_ns % 1_000_000_000)
    msg.header.frame_id = frame_id
    for name in SETPOINT_FLOATS:
        setattr(msg, name, float(values[name]))
    msg.altitude_hold = bool(values['altitude_hold'])
    return msg


def setpoint_from_msg(msg: Setpoint) -> dict:
    """``trt_msgs/Setpoint`` -> dict of the same keys as :meth:`Scenario.setpoint`."""
    out = {name: float(getattr(msg, name)) for name in SETPOINT_FLOATS}
    out['altitude_hold'] = bool(msg.altitude_hold)
    return out


def offered_qos(profile: QoSProfile) -> dict:
    """An rclpy ``QoSProfile`` (a publisher's offered QoS) as rosbag2's version 9 dict."""
    from trt_bringup.bag_metadata import qos_profile

    return qos_profile(
        history=profile.history.name.lower(), depth=profile.depth,
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=profile.liveliness.name.lower(),
        lease_ns=profile.liveliness_lease_duration.nanoseconds)


#: Optional ``trt_msgs/Attitude`` fields the estimate odometry takes where the estimator has
#: them: velocity [m/s, world], position [m, world], 3 x 3 covariances (row major) of
#: orientation [rad^2], velocity [(m/s)^2] and position [m^2].
ATTITUDE_OPTIONAL = ('velocity', 'orientation_covariance', 'velocity_covariance', 'position',
                     'position_covariance')
_VECTORS = ('velocity', 'position')


class AttitudeReader:
    """``/trt/attitude`` CDR (or object) -> ``FlightFrames.estimate_odometry`` keywords.

    ``q_wxyz``, ``omega`` [rad/s, body]; ``velocity`` [m/s, world] and the covariances
    (:data:`ATTITUDE_OPTIONAL`) where the installed message type has those fields, else None.
    """

    def __init__(self) -> None:
        from trt_common.messages import Reader
        from trt_msgs.msg import Attitude

        have = Attitude.get_fields_and_field_types()
        self.optional = tuple(f for f in ATTITUDE_OPTIONAL if f in have)
        self._r = Reader(Attitude, 'valid', 'orientation', 'angular_velocity', *self.optional)
        self._valid = self._r['valid'].start
        self._at = [self._r[f] for f in ('orientation', 'angular_velocity', *self.optional)]

    def read(self, msg: bytes) -> dict | None:
        """The keywords of one message (module docstring); None for an invalid estimate."""
        v = self._r.slots(msg)
        if not v[self._valid]:
            return None
        q, w, *opt = (v[s] for s in self._at)
        out = {'q_wxyz': (q[3], q[0], q[1], q[2]), 'omega': tuple(w), 'velocity': None,
               'orientation_cov': None, 'velocity_cov': None, 'position': None,
               'position_cov': None}
        for name, value in zip(self.optional, opt):
            key = name if name in _VECTORS else name.replace('_covariance', '_cov')
            out[key] = tuple(value) if len(value) == (3 if key in _VECTORS else 9) else None
        return out


class TruthReader:
    """``/trt/ground_truth`` CDR (or object) -> the values the flight's frames need."""

    def __init__(self) -> None:
        from trt_common.messages import Reader
        from trt_msgs.msg import VehicleState

        r = self._r = Reader(VehicleState, 'position', 'velocity', 'orientation',
                             'angular_velocity', 'tilt')
        self._at = tuple(r[f] for f in ('position', 'velocity', 'orientation',
                                        'angular_velocity', 'tilt'))

    def read(self, msg: bytes) -> tuple:
        """``(position, velocity, q [w x y z], omega, tilt)`` tuples (SI; world, body rates)."""
        v = self._r.slots(msg)
        p, vel, q, w, tilt = (tuple(v[s]) for s in self._at)
        return p, vel, (q[3], q[0], q[1], q[2]), w, tilt
