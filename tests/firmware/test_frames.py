"""MAVLink's ATTITUDE frames: the firmware's conversion against the Python one, both ways.

The firmware reports its attitude as MAVLink defines ATTITUDE (FRD body, NED world, ZYX Euler;
``trt_att_mavlink`` / ``trt_fc_attitude_mavlink``); the bridge turns it back into the thesis
angles with ``trt_bridge.frames`` (docs/CONVENTIONS.md, "MAVLink frames"). Here the host builds
of the core (float and fixed) and the Python module are held to each other on random attitudes,
in both directions, and both to the analytic cases the convention is defined by.
"""
import math

import numpy as np
import pytest
import trt_fw

from trt_bridge import frames
from trt_sim.rotations import dcm_from_quat, euler_from_quat, quat_from_euler

DEG = math.pi / 180.0
# error bounds of the firmware's functions (trt_core.h, tests/firmware/test_accuracy.py):
# float build trt_atan2_fast 2.5e-6 / trt_asin_fast 3e-7 rad plus float32 rounding; fixed
# build trt_atan2_q29 1.45e-5, trt_asin_q29 2.1e-5 rad, and the heading from q in Q15
# 1.5e-5 + 7.6e-5 / |(x, y)| with |(x, y)| = cos(pitch) / 2 >= 1/4 for |pitch| <= 60 deg
BOUND = {False: (1e-5, 1e-5), True: (5e-5, 1.5e-5 + 7.6e-5 / 0.25 + 1e-5)}


def c_mavlink(core, fixed, q):
    """trt_att_mavlink of the filter state holding the unit quaternion ``q`` [w x y z]."""
    w, x, y, z = (float(v) for v in q)
    att = trt_fw.Att()
    att.q[:] = [w, x, y, z]
    prods = (x * z, w * y, y * z, w * x, x * x + y * y)
    att.pxz, att.pwy, att.pyz, att.pwx, att.pxy2 = prods
    att.qi[:] = [round(v * 2**30) for v in (w, x, y, z)]
    att.pq[:] = [round(v * 2**28) for v in prods]
    out = trt_fw.farr([0, 0, 0])
    core.lib.trt_att_mavlink(att, out)
    return np.array(out[:])


def random_attitudes(n, seed):
    """Thesis Euler angles with |MAVLink pitch| <= 60 deg (away from the gimbal lock)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        e = rng.uniform([-math.pi, -math.pi / 2, -math.pi], [math.pi, math.pi / 2, math.pi])
        if abs(frames.attitude_to_mavlink(*e)[1]) <= 60 * DEG:
            out.append(e)
    return out


def angle_err(a, b):
    return np.abs((np.asarray(a) - np.asarray(b) + math.pi) % (2 * math.pi) - math.pi)


@pytest.mark.parametrize('fixed', [False, True], ids=['float', 'fixed'])
def test_firmware_attitude_matches_python_both_ways(cores, fixed):
    core = cores[1] if fixed else cores[0]
    tilt_bound, yaw_bound = BOUND[fixed]
    worst = np.zeros(3)
    for e in random_attitudes(400, seed=int(fixed)):
        q = quat_from_euler(*e)
        c = c_mavlink(core, fixed, q)
        # thesis -> MAVLink: the firmware's angles are the Python conversion's
        err = angle_err(c, frames.attitude_to_mavlink(*e))
        worst = np.maximum(worst, err)
        # MAVLink -> thesis: the bridge's inverse gives back the attitude the firmware had
        back = frames.attitude_from_mavlink(*c)
        c_back = dcm_from_quat(quat_from_euler(*back))
        assert np.abs(c_back - dcm_from_quat(q)).max() < 2 * yaw_bound
    print(f'firmware vs Python ({"fixed" if fixed else "float"}): roll {worst[0]:.2e}, '
          f'pitch {worst[1]:.2e}, yaw {worst[2]:.2e} rad')
    assert worst[0] < tilt_bound and worst[1] < tilt_bound and worst[2] < yaw_bound


@pytest.mark.parametrize('fixed', [False, True], ids=['float', 'fixed'])
def test_defining_cases(cores, fixed):
    """Nose up, right wing down and a clockwise turn are positive; east is heading 90 deg."""
    core = cores[1] if fixed else cores[0]
    tol = 1e-4
    nose_up = quat_from_euler(0.0, -10 * DEG, 0.0)  # thesis theta < 0: nose up (FLU, y left)
    assert c_mavlink(core, fixed, nose_up) == pytest.approx([0, 10 * DEG, 90 * DEG], abs=tol)
    right_down = quat_from_euler(10 * DEG, 0.0, 0.0)  # about x forward: y (left wing) up
    assert c_mavlink(core, fixed, right_down) == pytest.approx([10 * DEG, 0, 90 * DEG],
                                                               abs=tol)
    north = quat_from_euler(0.0, 0.0, 90 * DEG)  # x forward along ENU y = north
    assert c_mavlink(core, fixed, north) == pytest.approx([0, 0, 0], abs=tol)
    turned_right = quat_from_euler(0.0, 0.0, 60 * DEG)  # from north, 30 deg clockwise
    assert c_mavlink(core, fixed, turned_right) == pytest.approx([0, 0, 30 * DEG], abs=tol)


def test_python_conversion_is_its_own_inverse_and_zyx():
    for e in random_attitudes(200, seed=7):
        m = frames.attitude_to_mavlink(*e)
        assert angle_err(frames.attitude_from_mavlink(*m), e).max() < 1e-9
        r = frames.dcm_zyx(*m)
        assert np.allclose(r, frames.dcm_ned_from_enu(dcm_from_quat(quat_from_euler(*e))))
        # a body vector: FRD in NED equals FLU in ENU, mapped
        v = np.array([0.3, -1.2, 0.7])
        world_enu = dcm_from_quat(quat_from_euler(*e)) @ v
        assert np.allclose(frames.M_NED_ENU @ world_enu, r @ np.array(frames.flu_to_frd(v)))
    assert frames.rates_to_mavlink(0.1, 0.2, 0.3) == (0.1, -0.2, -0.3)
    assert euler_from_quat(quat_from_euler(0.1, 0.2, 0.3)) == pytest.approx([0.1, 0.2, 0.3])


def test_fc_reports_frd_rates(core):
    """trt_fc_attitude_mavlink: the bias-corrected FLU rates as FRD (p, -q, -r)."""
    cfg = core.cfg()
    fc = core.new_fc()
    level = ([0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
    for _ in range(int(cfg.gyro_cal_samples)):
        core.fc_step(fc, *level)
    o = core.fc_step(fc, [0.2, -0.1, 0.05], [0.0, 0.0, 9.81])
    att = trt_fw.farr([0] * 6)
    core.lib.trt_fc_attitude_mavlink(fc, att)
    assert list(att[3:]) == pytest.approx(list(frames.rates_to_mavlink(*o.pqr)), abs=1e-7)
    assert list(att[3:]) == pytest.approx([0.2, 0.1, -0.05], abs=1e-6)
