"""The numba message paths (trt_common.cdr_jit) read and write exactly what trt_common.cdr does.

The graph's per-period nodes read their inputs with ``*Reader.read`` and write their outputs with
the kernel writers; these must give the same values and the same bytes as the reference
``Codec``/``Writer`` path (itself checked against rclpy in test_cdr.py), for every frame-id length
(the string moves everything after it), for messages reused period after period, and must hand
other bytes (big endian, XCDR2, truncated) to the reference path.
"""

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from trt_common import cdr, cdr_jit
from trt_control import conversions as ccv
from trt_control import lqr
from trt_control.altitude import altitude_from_config
from trt_control.controller import Controller, Setpoint, controller_config_from
from trt_control.estimator import AttitudeEstimator
from trt_msgs.msg import ActuatorCommand, ControllerStatus
from trt_sim import conversions as cv
from trt_sim.rotations import euler_from_quat


def _frames():
    return ['', 'a', 'base_link', 'x' * 7, 'y' * 8, 'z' * 13, 'w' * 17, 'imu_link/0']


@pytest.mark.parametrize('frame', _frames())
def test_readers_read_what_the_codec_reads(frame):
    """ImuReader, AttitudeReader, CommandReader on rclpy's bytes, every alignment of the tail."""
    rng = np.random.default_rng(len(frame))
    imu, att, cmd = cv.ImuReader(), ccv.AttitudeReader(), cv.CommandReader()
    for k in range(20):
        t = int(rng.integers(0, 10**12))
        v = rng.normal(size=6)
        m = cv.imu_msg(t, v[:3], v[3:])
        m.header.frame_id = frame
        data = serialize_message(m)
        assert imu.read(data) == t and imu.sample.tolist() == v.tolist()
        for other in (bytearray(data), memoryview(data)):     # wrapped, not passed as bytes
            imu.sample[:] = 0.0
            assert imu.read(other) == t and imu.sample.tolist() == v.tolist()
        vel, cov = rng.normal(size=3), rng.uniform(0, 1, 9)
        pos, pos_cov = rng.normal(size=3), rng.uniform(0, 1, 9)
        a = ccv.attitude_msg(t, (1.0, 0.0, 0.0, 0.0), v[:3], v[3:], k % 2 == 0, k,
                             valid=k % 4 == 0, velocity=vel, velocity_cov=cov, position=pos,
                             position_cov=pos_cov)
        a.header.frame_id = frame
        ref = ccv.attitude_to_arrays(serialize_message(a))
        assert att.read(serialize_message(a)) == t == ref[0]
        vel_read = vel if ref[3] else [np.nan] * 3           # an invalid estimate is NaN
        pos_read = pos if ref[3] else [np.nan] * 3
        np.testing.assert_array_equal(att.sample, [*ref[1], *ref[2], 1.0 if ref[3] else 0.0,
                                                   *vel_read, *cov, *pos_read, *pos_cov])
        np.testing.assert_array_equal(att.sample[ccv.A_POSITION:ccv.A_POSITION + 3], pos_read)
        assert att.sample[ccv.A_POS_VAR + 8] == pos_cov[8]        # the height's variance
        assert np.isnan(att.sample[:6]).all() != ref[3]
        c = cv.actuator_command_msg(t, np.abs(v[:3]), v[3:], armed=k % 3 != 0)
        c.header.frame_id = frame
        u, armed, t_ref = cv.actuator_command_to_u(serialize_message(c))
        assert cmd.read(serialize_message(c)) == t == t_ref
        assert cmd.sample.tolist() == [*u, 1.0 if armed else 0.0]


def test_readers_hand_other_bytes_to_the_codec():
    """Big endian goes through trt_common.cdr; truncated bytes raise; message objects are read."""
    codec = cv.codec(ActuatorCommand)
    values = codec.flatten(cv.actuator_command_msg(5_000_000_123, (1.0, 2.0, 3.0),
                                                   (0.1, 0.2, 0.3), armed=True))
    st = codec._compile('>', (len('base_link') + 1,))[0]
    be = cdr.ENCAPSULATION_BE + st.pack(*values[:2], 10, b'base_link', *values[3:])
    reader = cdr_jit.TailReader(codec, ('thrust', 'tilt', 'armed'))
    assert reader.read(be, np.zeros(7)) == -1
    cmd = cv.CommandReader()
    assert cmd.read(be) == 5_000_000_123
    assert cmd.sample.tolist() == [1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 1.0]
    le = codec.pack(values)
    assert reader.read(le[:60], np.zeros(7)) == -1
    with pytest.raises(ValueError, match='ActuatorCommand'):
        cmd.read(le[:60])
    assert reader.read(le + bytes(8), np.zeros(7)) == 5_000_000_123   # rclpy's spare bytes
    assert cmd.read(cv.actuator_command_msg(7, (1.0,) * 3, (0.0,) * 3)) == 7
    long = cv.actuator_command_msg(9, (1.0,) * 3, (0.0,) * 3)
    long.header.frame_id = 'f' * 5000                 # beyond the buffer: the codec reads it
    assert cmd.read(serialize_message(long)) == 9
    with pytest.raises(TypeError, match=r'only header\.frame_id may be variable'):
        cdr_jit.TailReader(cv.codec(ControllerStatus), ('mode',))


def test_plant_truth_writer_is_the_field_writer():
    """vehicle_state_from(x, accel, actuator) == vehicle_state_msg with the Euler of x's q."""
    m = cv.PlantMessages()
    rng = np.random.default_rng(2)
    for _ in range(200):
        t = int(rng.integers(0, 10**12))
        x = rng.normal(size=13)
        x[6:10] /= np.linalg.norm(x[6:10]) * rng.uniform(0.9, 1.1)   # near-unit, as RK4 gives
        acc, act = rng.normal(size=3), rng.normal(size=6)
        ref = m.vehicle_state_msg(t, x[0:3], x[3:6], x[6:10], euler_from_quat(x[6:10]),
                                  x[10:13], acc, act[:3], act[3:])
        assert m.vehicle_state_from(t, x, acc, act) == ref


def test_plant_period_bytes_are_the_per_message_writers():
    """period_bytes: for every ``due`` mask, each stream due is its own writer's bytes."""
    from trt_sim.sensors import DUE_BARO, DUE_IMU, DUE_MAG, DUE_TRUTH
    m, ref = cv.PlantMessages(), cv.PlantMessages()
    rng = np.random.default_rng(3)
    for k in range(400):
        due = k % 16
        t = int(rng.integers(0, 10**12))
        x = rng.normal(size=13)
        acc, act, r = rng.normal(size=3), rng.normal(size=6), rng.normal(size=10)
        got = m.period_bytes(t, due, x, acc, act, r)
        want = (ref.clock_msg(t),
                ref.vehicle_state_from(t, x, acc, act) if due & DUE_TRUTH else None,
                ref.mag_msg(t, r[6:9]) if due & DUE_MAG else None,
                ref.baro_msg(t, r[9]) if due & DUE_BARO else None,
                ref.imu_msg(t, r[0:3], r[3:6]) if due & DUE_IMU else None)
        assert got == want, k
    assert cv.PERIOD_STREAMS == ('clock', 'ground_truth', 'mag', 'baro', 'imu')


def test_estimator_writer_and_step_are_update_and_write():
    """``step`` + ``write_state``: the bytes of ``update`` + ``write(output())``, drops too."""
    rng = np.random.default_rng(4)
    for filt in ('complementary', 'mahony', 'madgwick'):
        a = AttitudeEstimator(filter=filt, calibrate_samples=20)
        b = AttitudeEstimator(filter=filt, calibrate_samples=20)
        assert a.q.tolist() == [1.0, 0.0, 0.0, 0.0]
        wa, wb = ccv.AttitudeWriter(), ccv.AttitudeWriter()
        for k in range(600):
            s = np.r_[rng.normal(0, 0.3, 3), rng.normal(0, 1, 3) + np.array([0, 0, 9.8])]
            if k % 97 == 5:
                s[rng.integers(0, 6)] = (np.nan, np.inf, 1e6)[k % 3]
            dt = -1.0 if k % 131 == 7 else 1 / 300
            ok = a.step(s, dt)
            out = b.update(s[:3], s[3:], dt)
            assert ok == (out is not None), (filt, k)
            assert a.samples == b.samples and a.dropped_samples == b.dropped_samples
            ref = b.output()
            assert (wa.write_state(k, a.state, a.calibrated, a.dropped_samples)
                    == wb.write(k, ref.q, ref.euler, ref.rates, ref.calibrated,
                                ref.dropped_samples)), (filt, k)


def test_ekf_writer_is_the_attitude_message():
    """``write_ekf`` gives the bytes of ``write`` with the EKF's state and covariance blocks."""
    from trt_control.thrust_drag_ekf import EkfConfig, ThrustDragEkf

    rng = np.random.default_rng(5)
    f = ThrustDragEkf(EkfConfig(calibrate_samples=10))
    wa, wb = ccv.AttitudeWriter(4), ccv.AttitudeWriter()
    f.command(0, [4.8, 4.8, 2.35, 0.0, 0.0, 0.0])
    for k in range(1, 60):
        s = np.r_[rng.normal(0, 0.01, 3), rng.normal(0, 0.05, 3) + np.array([0, 0, 9.80665])]
        f.step(k * 3_333_333, s)
        q = f.q.copy()
        used = k % 7 != 0
        assert (wa.write_ekf(k, f.st, f.P, used)
                == wb.write(k, q, euler_from_quat(q), f.rates, f.calibrated,
                            f.rejected['imu'], f.valid and used, f.velocity, f.P[0:3, 0:3],
                            f.P[3:6, 3:6], 4, f.resets, f.position, f.P[6:9, 6:9])), k


def test_controller_writers_are_the_status_and_command_writers():
    """write_u / write_period give the bytes of write(status) in every mode and after renames."""
    gains = lqr.design_from_config(None)
    ctl = Controller(gains, controller_config_from(), altitude_from_config())
    cw, sw = ccv.CommandWriter(), ccv.StatusWriter()
    rng = np.random.default_rng(8)
    modes = set()
    for k in range(900):
        t = k / 300
        att = None if 300 <= k < 320 else np.r_[rng.normal(0, 0.3, 3), rng.normal(0, 2, 3)]
        sp = (Setpoint(roll=rng.normal(0, 0.3), thrust_scale=rng.uniform(0.5, 1.6),
                       forward=rng.normal(0, 0.5), altitude_hold=k > 600, altitude=1.0)
              if k % 50 == 0 else None)
        if k == 450:
            ctl.set_gains(lqr.gains_from_matrix(gains.K * 1.1, gains.u0, name='renamed-set'))
        if k == 700:
            ctl.disarm()
        ctl.run_period(t, att, sp, altitude=rng.uniform(0.5, 1.5))
        status = ctl.status()
        modes.add(status.mode)
        t_ns = int(t * 1e9)
        assert sw.write_period(t_ns, ctl) == sw.write(t_ns, status), k
        assert cw.write_u(t_ns, ctl.u, ctl.armed) == cw.write(t_ns, ctl.u[:3], ctl.u[3:],
                                                             ctl.armed), k
    assert modes == {0, 1, 2}
