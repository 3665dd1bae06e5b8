"""Column decoding of the messages rclpy serialises: rosbags' values for every recorded type."""

import numpy as np
import pytest
from msg_samples import sample
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, MagneticField

from trt_bringup import msgdefs
from trt_common import cdr_columns
from trt_msgs.msg import (
    ActuatorCommand,
    Attitude,
    ControllerStatus,
    LinkStats,
    RcInput,
    Setpoint,
    VehicleState,
)

TYPES = (Clock, Imu, MagneticField, FluidPressure, ActuatorCommand, Attitude, ControllerStatus,
         LinkStats, RcInput, Setpoint, VehicleState)


def _name(cls):
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


@pytest.mark.parametrize('cls', TYPES, ids=lambda c: c.__name__)
def test_columns_of_rclpy_bytes_equal_rosbags(cls):
    """Each type the graph records, filled at random: columns equal rosbags' decoding."""
    ts = msgdefs.make_typestore()
    name = _name(cls)
    msgdefs.ensure_type(ts, name)
    for seed in range(4):
        raw = serialize_message(sample(cls, seed))
        raws = [raw] * 3
        cols = cdr_columns.decode(ts.fielddefs, name, raws)
        values = {}
        for r in raws:
            cdr_columns.flatten(ts.deserialize_cdr(r, name), '', values)
        assert cols.keys() == values.keys() and cols
        for key, v in values.items():
            ref = cdr_columns.stack(v)
            assert cols[key].dtype == ref.dtype and np.array_equal(cols[key], ref,
                                                                   equal_nan=True), key
