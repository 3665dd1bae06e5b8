"""trt_sim.conversions: the plant's readers of raw CDR bytes and their fallback to rclpy."""

import pytest
from rclpy.serialization import deserialize_message


def test_readers_fall_back_to_rclpy_for_other_encodings(monkeypatch):
    """A reader hands non-plain-CDR bytes to rclpy's deserialiser and gives the same arrays."""
    import numpy as np

    from trt_sim import conversions as cv

    data = cv.PlantMessages().imu_msg(1_500_000_000, np.array([1.0, 2, 3]), np.array([4.0, 5, 6]))
    seen = []

    def fake_deserialize(raw, cls):          # stands in for an XCDR2-capable rclpy
        seen.append(raw[:4])
        return deserialize_message(b'\x00\x01' + raw[2:], cls)

    import rclpy.serialization
    monkeypatch.setattr(rclpy.serialization, 'deserialize_message', fake_deserialize)
    other = b'\x00\x07' + data[2:]           # an encapsulation id the codec does not read
    t, gyro, accel = cv.imu_to_arrays(other)
    assert seen == [b'\x00\x07\x00\x00']
    assert t == 1_500_000_000 and gyro.tolist() == [1, 2, 3] and accel.tolist() == [4, 5, 6]
    with pytest.raises(ValueError, match='Imu'):
        cv.imu_to_arrays(data[:30])
