"""Conversions of the bridge node: eq. 2.2 / 2.3 inversion, RC, setpoints, HIL, status."""
import math

import pytest
from builtin_interfaces.msg import Time
from sensor_msgs.msg import FluidPressure, Imu, MagneticField

from trt_bridge import codec, framing
from trt_bridge import conversions as cv
from trt_common.constants import isa_altitude
from trt_msgs.msg import RcInput, Setpoint
from trt_sim.params import default_params
from trt_sim.rotations import dcm_from_quat, euler_from_quat

S = cv.scaling_from_params(default_params())


def test_scaling_constants_are_the_firmware_ones():
    assert S.pe_poly == (39.3005, -603.7002, 4758.5445, 34.4823)
    assert S.pe_max == 16000.0 and S.servo_center_counts == 8000.0
    assert S.servo_counts_per_rad == pytest.approx(16000 / (100 * math.pi / 180))
    assert S.servo_sign == (-1.0, 1.0, -1.0)
    with pytest.raises(ValueError, match='servo_sign'):
        cv.scaling_from_params(default_params(), (1.0, 0.5, 1.0))


def test_eq_2_2_golden_and_inverse():
    # PE(F) = p0 F^3 + p1 F^2 + p2 F + p3, by hand at F = 2 N
    assert cv.pe_counts(2.0, S) == round(39.3005 * 8 - 603.7002 * 4 + 4758.5445 * 2 + 34.4823)
    assert cv.pe_counts(0.0, S) == 34 and cv.pe_counts(100.0, S) == 16000
    for f in (0.0, 0.5, 3.9885, 6.0):
        assert cv.thrust_from_pe(cv._pe(f, S), S) == pytest.approx(f, abs=1e-9)
    assert cv.thrust_from_pe(0, S) == 0.0  # below PE(0) = p3


def test_servo_eq_2_3_signs_and_inverse():
    a = 0.2
    assert cv.servo_counts(0, a, S) == round(8000 - a * S.servo_counts_per_rad)  # mirrored
    assert cv.servo_counts(1, a, S) == round(8000 + a * S.servo_counts_per_rad)
    for i in range(3):
        assert cv.tilt_from_servo(i, cv.servo_counts(i, a, S), S) == pytest.approx(a, abs=1e-4)
        assert cv.tilt_from_servo(i, 8000, S) == 0.0


def test_servo_output_round_trip_within_one_microsecond():
    u = (3.9, 4.05, 0.0, 0.3, -0.25, 0.0)
    raw = cv.u_to_servo_output(u, S)
    assert raw.servo_raw[2] == 1000 + 34 // 16 and raw.servo_raw[5] == 1500
    thrust, tilt = cv.servo_output_to_u(raw, S)
    # 1 us = 16 counts: < 16 / (dPE/dF) N of thrust, < 16 / 9167 rad of tilt
    for f_true, f in zip(u[:3], thrust):
        assert abs(f - f_true) < 16 / 1500.0
    for a_true, a in zip(u[3:], tilt):
        assert abs(a - a_true) <= 16 / S.servo_counts_per_rad


def test_attitude_message_turns_mavlink_into_thesis_euler():
    """ATTITUDE is MAVLink's (FRD/NED ZYX); /trt/fc/attitude carries the thesis angles."""
    phi, theta, psi = 0.1, -0.2, 0.3
    att = cv.attitude_from_thesis(10, (phi, theta, psi), (0.01, 0.02, 0.03))
    assert (att.rollspeed, att.pitchspeed, att.yawspeed) == (0.01, -0.02, -0.03)  # FRD rates
    msg = cv.attitude_msg(att, 5_000_000_000)
    q = (msg.orientation.w, msg.orientation.x, msg.orientation.y, msg.orientation.z)
    assert euler_from_quat(q) == pytest.approx([phi, theta, psi])
    assert (msg.euler.x, msg.euler.y, msg.euler.z) == pytest.approx((phi, theta, psi))
    c = dcm_from_quat(q)
    assert math.asin(c[0, 2]) == pytest.approx(theta)  # theta = asin C02 (CONVENTIONS.md)
    assert (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z) == \
        pytest.approx((0.01, 0.02, 0.03))
    assert msg.header.stamp.sec == 5 and msg.header.frame_id == 'base_link'
    # nose up (thesis theta < 0) is a positive MAVLink pitch; east (psi = 0) is yaw 90 deg
    nose_up = cv.attitude_from_thesis(0, (0.0, -0.2, 0.0), (0.0, 0.0, 0.0))
    assert (nose_up.roll, nose_up.pitch, nose_up.yaw) == pytest.approx((0.0, 0.2, math.pi / 2))


def test_rc_channels_normalised_like_the_firmware():
    rc = codec.RcChannels(0, 8, (2000, 1250, 1600, 1500, 1000, 2100, 2000, 0) + (0,) * 10)
    msg = cv.rc_input_msg(rc, 0, 7)
    assert list(msg.raw) == [2000, 1250, 1600, 1500, 1000, 2100, 2000, 0]
    assert msg.normalized[:7] == pytest.approx([1.0, -0.5, 0.6, 0.0, -1.0, 1.0, 1.0])
    assert math.isnan(msg.normalized[7]) and msg.valid and msg.frame_count == 7
    bad = codec.RcChannels(0, 8, (0,) * 18)
    assert not cv.rc_input_msg(bad, 0, 1).valid


def test_rc_input_forwarded_raw_or_from_normalized_and_invalid_dropped():
    m = RcInput(raw=[1100, 1200, 1300, 1400, 1500, 1600], normalized=[], valid=True)
    o = cv.rc_override_from_input(m)
    assert o.chan_raw[:8] == (1100, 1200, 1300, 1400, 1500, 1600, 65535, 65535)
    assert o.chan_raw[8:] == (0,) * 10 and o.target_system == 1
    m = RcInput(normalized=[0.5, -1.0, 0.25, 0.0, 0.0, 0.0, 1.0, 0.0], valid=True)
    assert cv.rc_override_from_input(m).chan_raw[:8] == (1750, 1000, 1250, 1500, 1500, 1500,
                                                          2000, 1000)
    assert cv.rc_override_from_input(RcInput(raw=[1500] * 8, valid=False)) is None
    assert cv.rc_override_from_input(RcInput(normalized=[math.nan] * 8, valid=True)) is None


def firmware_sp_from_rc(us, gains, tilt):
    """The firmware's main.c rc_to_in + lqr.c trt_sp_from_rc, written out independently."""
    def stick(v):
        return min(max((v - 1500) / 500, -1.0), 1.0)
    thr = min(max((us[2] - 1000) / 1000, 0.0), 1.0)
    return (stick(us[0]) * gains['RC_GAIN_ROLL'], stick(us[1]) * gains['RC_GAIN_PITCH'],
            -stick(us[3]) * gains['RC_GAIN_YAW'], thr * gains['RC_GAIN_THR'],
            stick(us[4]) * tilt, stick(us[5]) * tilt)


def test_setpoint_inverts_the_firmware_receiver_mapping():
    gains = {'RC_GAIN_ROLL': 0.3, 'RC_GAIN_PITCH': 0.25, 'RC_GAIN_YAW': 0.5, 'RC_GAIN_THR': 1.2}
    sp = Setpoint(roll=0.1, pitch=-0.2, yaw_rate=0.4, thrust_scale=1.0, forward=0.3,
                  sideways=-0.1, altitude_hold=True)
    o = cv.rc_override_from_setpoint(sp, gains, S.tilt_limit)
    got = firmware_sp_from_rc(o.chan_raw, gains, S.tilt_limit)
    want = (0.1, -0.2, 0.4, 1.0, 0.3, -0.1)
    res = (0.3 / 500, 0.25 / 500, 0.5 / 500, 1.2 / 1000, S.tilt_limit / 500, S.tilt_limit / 500)
    for g, w, r in zip(got, want, res):
        assert abs(g - w) <= r
    assert o.chan_raw[6] == 2000 and o.chan_raw[7] == 65535
    assert cv.rc_override_from_setpoint(sp, {}, S.tilt_limit) is None


def test_hil_sensor_frd_units_and_flags():
    imu = Imu()
    imu.header.stamp = Time(sec=12, nanosec=345_678_901)
    imu.linear_acceleration.x, imu.linear_acceleration.y = 0.5, 0.25
    imu.linear_acceleration.z = 9.80665
    imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = 0.1, 0.2, 0.3
    mag = MagneticField()
    mag.magnetic_field.x, mag.magnetic_field.y, mag.magnetic_field.z = 1e-5, 2e-5, -4e-5
    baro = FluidPressure(fluid_pressure=101325.0)
    h = cv.hil_sensor(imu, mag, baro, mag_new=True, baro_new=False)
    assert h.time_usec == 12_345_678
    assert h.acc == (0.5, -0.25, -9.80665) and h.gyro == (0.1, -0.2, -0.3)
    assert h.mag == pytest.approx((0.1, -0.2, 0.4))  # gauss, FRD
    assert h.abs_pressure == pytest.approx(1013.25) and h.pressure_alt == pytest.approx(0.0)
    assert h.fields_updated == codec.HIL_SENSOR_ACCEL | codec.HIL_SENSOR_GYRO | \
        codec.HIL_SENSOR_MAG
    assert cv.hil_sensor(imu).fields_updated == 0x3F
    assert isa_altitude(89874.6) == pytest.approx(1000.0, abs=0.5)  # ISA table, 1 km


def test_hil_answer_to_actuator_command():
    stamp = Time(sec=3, nanosec=7)
    hac = codec.HilActuatorControls.from_inputs(3_000_000, [1, 2, 3, 0.1, 0.2, 0.3], mode=160)
    cmd = cv.actuator_command_from_hil(hac, stamp)
    assert list(cmd.thrust) == [1, 2, 3] and list(cmd.tilt) == [0.1, 0.2, 0.3]
    assert cmd.armed and cmd.header.stamp == stamp
    assert not cv.actuator_command_from_hil(
        codec.HilActuatorControls.from_inputs(0, [0] * 6, mode=32), stamp).armed


def test_status_decodes_heartbeat():
    hb = codec.Heartbeat(15, 0, 0x80 | 0x20 | 0x10 | 0x01, 9, 5, 3)
    d = cv.status_dict(hb)
    assert d['armed'] and d['hil'] and d['state'] == 'failsafe' and d['mode'] == 'LAND'
    assert d['system_status_name'] == 'CRITICAL'
    assert d['mode_flags'] == ['SAFETY_ARMED', 'HIL_ENABLED', 'STABILIZE_ENABLED',
                               'CUSTOM_MODE_ENABLED']
    assert cv.status_dict(codec.Heartbeat(15, 0, 0x81, 0, 4, 3))['state'] == 'armed'
    assert cv.status_dict(codec.Heartbeat(15, 0, 0x01, 0, 3, 3))['mode'] == 'STABILIZE'
    # SYS_STATUS: health, load, reset and failsafe causes, rejected samples
    ss = codec.SysStatus(0x10010003, 0x10010003, 0x10000001, 250, 0xFFFF, -1, -1, 0, 3, 8, 2,
                         17, 4)
    d = cv.status_dict(hb, ss)
    assert d['sensors_present'] == ['gyro', 'accel', 'rc_receiver', 'prearm_check']
    assert d['sensors_healthy'] == ['gyro', 'prearm_check']
    assert d['load'] == 0.25 and d['reset_flags'] == ['watchdog']
    assert d['failsafe_cause'] == ['sensors_lost']
    assert d['rejected_samples'] == {'value': 17, 'time': 4} and d['rx_errors'] == 3


def test_statustext_and_timing():
    raw = framing.encode(codec.Statustext(4, 'PARAM_SET refused'), 0, 1, 1)
    fr = framing.StreamDecoder().feed(raw)[0]
    assert cv.statustext(fr.msg) == ('WARNING', 'PARAM_SET refused')
    assert cv.statustext(codec.Attitude()) is None
    d = cv.timing_dict(codec.NamedValueInt(500, 'LOOP_CYC', 32000))
    assert d == {'time_boot_ms': 500, 'name': 'LOOP_CYC', 'value': 32000, 'us': 2000.0}
