"""The nodes' CDR writers give exactly the messages the conversion functions build."""

import numpy as np
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, MagneticField

from trt_common import messages
from trt_control import conversions as ccv
from trt_control.controller import ControllerStatus as CoreStatus
from trt_control.controller import Setpoint
from trt_msgs.msg import ActuatorCommand, Attitude, ControllerStatus, RcInput, VehicleState
from trt_msgs.msg import Setpoint as SetpointMsg
from trt_sim import conversions as cv


def test_plant_messages_equal_fresh_messages():
    """Every PlantMessages write deserialises to the freshly built message, after earlier ones."""
    rng = np.random.default_rng(3)
    m = cv.PlantMessages()
    for _ in range(50):
        t = int(rng.integers(0, 10**12))
        v = [rng.normal(size=3) for _ in range(6)]
        q = rng.normal(size=4)
        p = float(rng.uniform(9e4, 1e5))
        assert deserialize_message(m.clock_msg(t), Clock) == cv.clock_msg(t)
        assert deserialize_message(m.imu_msg(t, v[0], v[1]), Imu) == cv.imu_msg(t, v[0], v[1])
        assert deserialize_message(m.mag_msg(t, v[2]), MagneticField) == cv.mag_msg(t, v[2])
        assert deserialize_message(m.baro_msg(t, p), FluidPressure) == cv.baro_msg(t, p)
        assert (deserialize_message(
            m.vehicle_state_msg(t, v[0], v[1], q, v[2], v[3], v[4], v[5], v[0]), VehicleState)
            == cv.vehicle_state_msg(t, v[0], v[1], q, v[2], v[3], v[4], v[5], v[0]))
        # and the readers give the arrays back from the bytes
        t2, g, a = cv.imu_to_arrays(m.imu_msg(t, v[0], v[1]))
        assert t2 == t and np.array_equal(g, v[0]) and np.array_equal(a, v[1])
        s = cv.vehicle_state_to_arrays(
            m.vehicle_state_msg(t, v[0], v[1], q, v[2], v[3], v[4], v[5], v[0]))
        assert np.array_equal(s['quaternion'], q) and np.array_equal(s['tilt'], v[0])
        assert messages.clock_to_ns(m.clock_msg(t)) == t


def test_control_writers_equal_fresh_messages():
    """Attitude, command, status, RC and setpoint writers equal the functions' messages."""
    rng = np.random.default_rng(4)
    att, cmd = ccv.AttitudeWriter(), ccv.CommandWriter()
    status, setpoint = ccv.StatusWriter(), ccv.SetpointWriter()
    rc = ccv.RcWriter()
    for i in range(50):
        t = int(rng.integers(0, 10**12))
        q, e, w = rng.normal(size=4), rng.normal(size=3), rng.normal(size=3)
        data = att.write(t, q, e, w, True, i)
        assert deserialize_message(data, Attitude) == ccv.attitude_msg(t, q, e, w, True, i)
        t2, e2, w2, valid = ccv.attitude_to_arrays(data)
        assert (t2, valid) == (t, True) and np.array_equal(e2, e) and np.array_equal(w2, w)
        # invalid (calibrating, or a rejected sample): NaN values, flags as given
        calibrated = i % 2 == 0
        m = deserialize_message(att.write(t, q, e, w, calibrated, i, valid=False), Attitude)
        assert (m.calibrated, m.valid, m.dropped_samples) == (calibrated, False, i)
        assert np.isnan([m.orientation.w, m.euler.x, m.angular_velocity.z]).all()
        assert np.isnan([m.velocity.x, m.velocity.y, m.velocity.z]).all()
        # the EKF's fields: velocity, covariances, estimator, resets
        v, pc, vc = rng.normal(size=3), rng.normal(size=9), rng.normal(size=9)
        data = att.write(t, q, e, w, True, i, valid=True, velocity=v, orientation_cov=pc,
                         velocity_cov=vc, estimator=4, resets=i)
        assert deserialize_message(data, Attitude) == ccv.attitude_msg(
            t, q, e, w, True, i, True, v, pc, vc, 4, i)
        f, a = rng.uniform(0, 6, 3), rng.normal(size=3)
        data = cmd.write(t, f, a, armed=i % 3 != 0)
        assert (deserialize_message(data, ActuatorCommand)
                == cv.actuator_command_msg(t, f, a, armed=i % 3 != 0))
        u, armed, t3 = cv.actuator_command_to_u(data)
        assert np.array_equal(u, np.r_[f, a]) and armed == (i % 3 != 0) and t3 == t
        n = int(rng.integers(0, 10))
        st = CoreStatus(mode=i % 3, state_error=rng.normal(size=n), integral=rng.normal(size=3),
                        saturated=rng.random(6) < 0.5, anti_windup_active=i % 2 == 1,
                        gain_set=f'set-{i}', gain_version=i, altitude_error=float(e[0]),
                        stale_inputs=i * 7, thrust_scale=1.0, failsafe_reason=i % 8,
                        rejected_inputs=3 * i, altitude_stale=i % 5 == 0)
        assert (deserialize_message(status.write(t, st), ControllerStatus)
                == ccv.status_msg(t, st))
        sp = Setpoint(roll=e[0], pitch=e[1], yaw_rate=e[2], thrust_scale=float(f[0]),
                      forward=w[0], sideways=w[1], altitude_hold=i % 2 == 0, altitude=w[2])
        channels = rng.uniform(-1.2, 1.2, size=int(rng.integers(0, 12)))
        data = rc.write(t, channels, i % 2 == 0, 2**32 + i)
        assert (deserialize_message(data, RcInput)
                == ccv.rc_msg(t, channels, i % 2 == 0, 2**32 + i))
        frame = ccv.rc_frame(data)
        assert frame == (t, i % 2 == 0, tuple(channels.tolist()))
        assert all(type(v) is float for v in frame[2])
        t4, valid, arr = ccv.rc_to_arrays(deserialize_message(data, RcInput))
        assert (t4, valid) == frame[:2] and np.array_equal(arr, channels)
        data = setpoint.write(t, sp, rc_lost=i % 3 == 0)
        assert deserialize_message(data, SetpointMsg) == ccv.setpoint_msg(t, sp, i % 3 == 0)
        assert ccv.setpoint_from_msg(data) == ccv.setpoint_from_msg(ccv.setpoint_msg(t, sp))


def test_the_sensor_models_variances_go_into_the_covariance_fields():
    """PlantMessages(variances) writes them once; the kernels' writes keep them."""
    from trt_sim.sensors import SensorSuite

    v = SensorSuite(seed=3).variances(1 / 300)
    assert all(x > 0 for x in v.values())
    assert SensorSuite(ideal=True).variances(1 / 300) == dict.fromkeys(v, 0.0)
    m = cv.PlantMessages(v)
    x = np.zeros(13)
    x[6] = 1.0
    for k in range(3):
        readings = np.arange(10.0) + k
        mag_b, baro_b, imu_b = m.period_bytes(k * 1000, 7, x, x[:3], np.zeros(6), readings)[2:]
        imu = deserialize_message(imu_b, Imu)
        assert imu == cv.imu_msg(k * 1000, readings[0:3], readings[3:6], v['gyro'], v['accel'])
        assert list(imu.angular_velocity_covariance[[0, 4, 8]]) == [v['gyro']] * 3
        assert deserialize_message(mag_b, MagneticField) == cv.mag_msg(k * 1000, readings[6:9],
                                                                       v['mag'])
        assert deserialize_message(baro_b, FluidPressure) == cv.baro_msg(k * 1000, readings[9],
                                                                         v['baro'])
