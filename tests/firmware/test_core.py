"""Host tests of the firmware core (firmware/src/core) through ctypes.

Reference implementations below are straightforward float64 re-implementations of the equations
documented in docs/FIRMWARE.md (eq. 2.2, eq. 2.3, QuatCalc filter, LQR law with anti-windup).
"""
import math

import numpy as np
import pytest
import trt_fw


# ---- eq. 2.2 / 2.3 --------------------------------------------------------------------------
def pe_ref(cfg, f):
    p0, p1, p2, p3 = (float(v) for v in cfg.pe)
    v = p0 * f ** 3 + p1 * f ** 2 + p2 * f + p3
    return min(max(v, 0.0), float(cfg.pe_max))


def test_pe_polynomial_matches_eq_2_2(core):
    cfg = core.cfg()
    assert list(cfg.pe) == pytest.approx([39.3005, -603.7002, 4758.5445, 34.4823], rel=1e-6)
    assert cfg.pe_max == 16000.0
    for f in np.linspace(-1.0, 8.0, 901):
        got = core.lib.trt_pe_counts(cfg, float(f))
        assert abs(got - pe_ref(cfg, f)) <= 0.5 + 1e-3 * max(1.0, pe_ref(cfg, f)) * 1e-3, f
    assert core.lib.trt_pe_counts(cfg, float('nan')) == 0
    assert core.lib.trt_pe_counts(cfg, 100.0) == 16000
    assert core.lib.trt_pe_counts(cfg, 0.0) == round(34.4823)


def test_servo_scaling_matches_eq_2_3(core):
    cfg = core.cfg()
    sr_deg = 100.0  # the servo range that makes eq. 2.3 equal the firmware's 9167.324722
    assert cfg.servo_cpr == pytest.approx(16000.0 / (sr_deg * math.pi / 180.0), rel=1e-7)
    assert cfg.servo_cpr == pytest.approx(9167.324722, rel=1e-7)
    assert list(cfg.servo_sign) == [-1.0, 1.0, -1.0]  # Appendix C: -a1, a2, -a3
    for i in range(3):
        for a in np.linspace(-1.2, 1.2, 241):
            ref = 8000.0 + cfg.servo_sign[i] * a * 16000.0 / (sr_deg * math.pi / 180.0)
            ref = min(max(ref, 0.0), 16000.0)
            assert abs(core.lib.trt_servo_counts(cfg, i, float(a)) - ref) <= 0.5 + 1e-3
    assert core.lib.trt_servo_counts(cfg, 0, 0.0) == 8000


# ---- attitude filter ----------------------------------------------------------------------------
def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def rot(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def euler(q):
    c = rot(q)
    return np.array([math.atan2(-c[1, 2], c[2, 2]), math.asin(max(-1, min(1, c[0, 2]))),
                     math.atan2(-c[0, 1], c[0, 0])])


class RefFilter:
    """float64 re-implementation of firmware/src/core/att.c (docs/FIRMWARE.md, Attitude filter)."""

    def __init__(self, dt, k, n, g, gyro_range, acc_range):
        self.dt, self.k, self.n, self.g = dt, k, n, g
        self.gr, self.ar = gyro_range, acc_range
        self.ws, self.as_ = [], []
        self.q = np.array([1.0, 0, 0, 0])
        self.bias = np.zeros(3)
        self.ready = False

    def update(self, w, a):
        w, a = np.asarray(w, float), np.asarray(a, float)
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(a))
                and np.all(np.abs(w) <= self.gr) and np.all(np.abs(a) <= self.ar)):
            return
        if not self.ready:
            self.ws.append(w)
            self.as_.append(a)
            if len(self.ws) >= self.n:
                self.bias = np.mean(self.ws, axis=0)
                am = np.mean(self.as_, axis=0)
                phi = math.atan2(am[1], math.hypot(am[0], am[2]))
                th = math.atan2(-am[0], am[2])
                self.q = qmul([math.cos(phi / 2), math.sin(phi / 2), 0, 0],
                              [math.cos(th / 2), 0, math.sin(th / 2), 0])
                self.ready = True
            return
        q = self.q
        v = rot(q)[2, :]
        n = np.linalg.norm(a)
        e = np.cross(a / n, v) if 0.5 * self.g <= n <= 1.5 * self.g else np.zeros(3)
        th = (w - self.bias) * self.dt + self.k * e
        q = q + 0.5 * qmul(q, [0.0, *th])
        self.q = q / np.linalg.norm(q)


def synthetic_imu(n_cal=100, n=900, dt=1 / 300, g=9.81, seed=6):
    """Deterministic 'recorded' IMU stream: still (tilted) for n_cal samples, then manoeuvres."""
    rng = np.random.default_rng(seed)
    bias = np.array([0.02, -0.015, 0.01])
    q = qmul([math.cos(0.025), math.sin(0.025), 0, 0], [math.cos(-0.015), 0, math.sin(-0.015), 0])
    gyro, acc, truth = [], [], []
    for k in range(n_cal + n):
        t = (k - n_cal) * dt
        w = np.zeros(3) if k < n_cal else np.array(
            [0.8 * math.sin(2.1 * t), 0.6 * math.sin(1.3 * t + 0.4), 0.4 * math.cos(0.7 * t)])
        for _ in range(10):  # fine truth integration
            q = q + 0.5 * qmul(q, [0.0, *(w * dt / 10)])
            q /= np.linalg.norm(q)
        a_lin = np.zeros(3) if k < n_cal else 0.3 * np.array([math.sin(3 * t), 0, 0])
        f = rot(q).T @ (np.array([0, 0, g]) + a_lin)
        gyro.append(w + bias + rng.normal(0, 0.003, 3))
        acc.append(f + rng.normal(0, 0.05, 3))
        truth.append(euler(q))
    return np.array(gyro), np.array(acc), np.array(truth)


def test_filter_matches_python_reimplementation(core):
    cfg = core.cfg()
    att = trt_fw.Att()
    core.lib.trt_att_init(att, cfg)
    ref = RefFilter(1 / cfg.loop_hz, cfg.acc_gain, int(cfg.gyro_cal_samples), cfg.g,
                    cfg.gyro_range, cfg.acc_range)
    gyro, acc, truth = synthetic_imu()
    e = (trt_fw.C.c_float * 3)()
    worst, worst_truth = 0.0, 0.0
    for k in range(len(gyro)):
        core.lib.trt_att_update(att, trt_fw.farr(gyro[k]), trt_fw.farr(acc[k]))
        ref.update(gyro[k], acc[k])
        assert bool(att.ready) == ref.ready
        if ref.ready:
            core.lib.trt_att_euler(att, e)
            worst = max(worst, float(np.max(np.abs(np.array(e[:]) - euler(ref.q)))))
            worst_truth = max(worst_truth, float(np.max(np.abs(euler(ref.q) - truth[k]))))
    assert np.array(att.bias[:]) == pytest.approx(ref.bias, abs=1e-6)
    assert worst < 1e-4, worst            # C (float32) vs Python (float64)
    assert worst_truth < 0.05, worst_truth  # and the filter actually tracks the attitude


def test_filter_drops_invalid_samples(core):
    cfg = core.cfg()
    att = trt_fw.Att()
    core.lib.trt_att_init(att, cfg)
    good_w, good_a = trt_fw.farr([0, 0, 0]), trt_fw.farr([0, 0, cfg.g])
    for _ in range(int(cfg.gyro_cal_samples)):
        assert core.lib.trt_att_update(att, good_w, good_a) == 0
    q0 = list(att.q)
    for w, a in (([math.nan, 0, 0], [0, 0, 9.81]), ([0, 0, 0], [0, math.inf, 9.81]),
                 ([40.0, 0, 0], [0, 0, 9.81]), ([0, 0, 0], [0, 0, 100.0])):
        assert core.lib.trt_att_update(att, trt_fw.farr(w), trt_fw.farr(a)) == -1
    assert list(att.q) == q0 and att.dropped == 4


# ---- LQR ------------------------------------------------------------------------------
class RefLqr:
    """float64 re-implementation of firmware/src/core/lqr.c (docs/FIRMWARE.md, Control law)."""

    def __init__(self, cfg):
        self.K = np.array(cfg.K[:], float).reshape(6, 9)
        self.u0 = np.array(cfg.u0[:], float)
        self.dt = 1.0 / cfg.loop_hz
        self.cfg = cfg
        self.z = np.zeros(3)
        self.e_psi = 0.0

    def update(self, x, sp):
        c = self.cfg
        e_phi, e_th, e_r = x[0] - sp['roll'], x[1] - sp['pitch'], x[5] - sp['yaw_rate']
        self.e_psi = float(np.clip(self.e_psi + e_r * self.dt, -c.yaw_error_limit,
                                   c.yaw_error_limit))
        z = np.clip(self.z + np.array([e_phi, e_th, self.e_psi]) * self.dt, -c.integral_limit,
                    c.integral_limit)
        e = np.array([*z, e_phi, e_th, self.e_psi, x[3], x[4], e_r])
        v = self.u0 - self.K @ e
        u = np.empty(6)
        u[:3] = v[:3] * sp['thrust']
        u[3] = v[3] + sp['forward']
        u[4] = v[4] + sp['forward']
        u[5] = v[5] - sp['sideways']
        lo = np.array([0, 0, 0, -c.tilt_limit, -c.tilt_limit, -c.tilt_limit])
        hi = np.array([c.thrust_max] * 3 + [c.tilt_limit] * 3)
        uc = np.clip(u, lo, hi)
        sat = bool(np.any(uc != u))
        if not sat and sp['thrust'] > 0:
            self.z = z
        return uc, sat


def lqr_sequence(n=600, seed=3):
    rng = np.random.default_rng(seed)
    xs, sps = [], []
    for k in range(n):
        big = 3.0 if 200 <= k < 260 else 1.0  # a stretch that saturates
        xs.append(np.concatenate([rng.normal(0, 0.05 * big, 3), rng.normal(0, 0.3 * big, 3)]))
        sps.append(dict(roll=0.1 * math.sin(k / 40), pitch=0.05 * math.cos(k / 30),
                        yaw_rate=0.2 * math.sin(k / 50), thrust=1.0 + 0.1 * math.sin(k / 70),
                        forward=0.05 * math.sin(k / 90), sideways=0.03 * math.cos(k / 80)))
    return xs, sps


def run_c_lqr(core, cfg, xs, sps):
    lqr = trt_fw.Lqr()
    core.lib.trt_lqr_init(lqr, cfg)
    out, sats, u = [], [], (trt_fw.C.c_float * 6)()
    for x, sp in zip(xs, sps):
        core.lib.trt_lqr_update(lqr, cfg, trt_fw.farr(x), trt_fw.Sp(**sp), u)
        out.append(list(u))
        sats.append(bool(lqr.sat))
    return np.array(out), sats


def test_lqr_matches_numpy(core):
    cfg = core.cfg()
    xs, sps = lqr_sequence()
    got, sats = run_c_lqr(core, cfg, xs, sps)
    ref = RefLqr(cfg)
    want, wsats = zip(*(ref.update(x, sp) for x, sp in zip(xs, sps)))
    want = np.array(want)
    assert sats == list(wsats)
    assert any(sats) and not all(sats)  # both regimes were exercised
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-6)


def test_anti_windup_freezes_integrals(core):
    cfg = core.cfg()
    lqr = trt_fw.Lqr()
    core.lib.trt_lqr_init(lqr, cfg)
    u = (trt_fw.C.c_float * 6)()
    sp = trt_fw.Sp(0, 0, 0, 1.0, 0, 0)
    core.lib.trt_lqr_update(lqr, cfg, trt_fw.farr([0.01, 0, 0, 0, 0, 0]), sp, u)
    z1 = list(lqr.integ)
    assert z1[0] == pytest.approx(0.01 / cfg.loop_hz, rel=1e-5) and not lqr.sat
    core.lib.trt_lqr_update(lqr, cfg, trt_fw.farr([0.6, 0, 0, 0, 0, 0]), sp, u)  # saturates F
    assert lqr.sat and list(lqr.integ) == z1


def test_fixed_point_lqr_accuracy(core, core_fixed):
    """The AVR build uses 16x16->32 bit fixed point for K e: error kept small against float."""
    cfg = core.cfg()
    xs, sps = lqr_sequence(seed=11)
    uf, _ = run_c_lqr(core, cfg, xs, sps)
    ux, _ = run_c_lqr(core_fixed, cfg, xs, sps)
    err = np.abs(uf - ux)
    assert err[:, :3].max() < 4e-3, err[:, :3].max()  # N (0.08 % of hover thrust)
    assert err[:, 3:].max() < 3.5e-4, err[:, 3:].max()  # rad (about 3 servo counts)
    print(f'fixed vs float: max |dF| = {err[:, :3].max():.2e} N, '
          f'max |da| = {err[:, 3:].max():.2e} rad')


# ---- setpoints, state machine, pipeline --------------------------------------------------------
def test_setpoint_from_rc(core):
    cfg = core.cfg()
    sp = trt_fw.Sp()
    core.lib.trt_sp_from_rc(cfg, trt_fw.farr([1, -0.5, 0.5, 1, 0.5, -1]), sp)
    assert sp.roll == pytest.approx(cfg.rc_gain[0])
    assert sp.pitch == pytest.approx(-0.5 * cfg.rc_gain[1])
    assert sp.thrust == pytest.approx(0.5 * cfg.rc_gain[3])
    assert sp.yaw_rate == pytest.approx(-cfg.rc_gain[2])  # stick right: turn right (r < 0)
    assert sp.forward == pytest.approx(0.5 * cfg.tilt_limit)
    assert sp.sideways == pytest.approx(-cfg.tilt_limit)
    assert list(cfg.rc_gain) == pytest.approx([0.3, 0.3, 0.5, 1.2])


LEVEL = ([0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
HOVER_RC = [1500, 1500, 1833, 1500, 1500, 1500]  # us; thrust scale 1.2 * 0.833 = 1.0
LOW_RC = [1500, 1500, 1000, 1500, 1500, 1500]


def arm(core, fc, cfg):
    for _ in range(int(cfg.gyro_cal_samples)):
        core.fc_step(fc, *LEVEL, rc=LOW_RC)
    o = core.fc_step(fc, *LEVEL, rc=LOW_RC, arm=1)
    assert o.state == 1
    return o


def test_arming_needs_calibration_and_low_throttle(core):
    cfg = core.cfg()
    fc = core.new_fc()
    assert core.fc_step(fc, *LEVEL, rc=LOW_RC, arm=1).state == 0  # not calibrated
    for _ in range(int(cfg.gyro_cal_samples)):
        core.fc_step(fc, *LEVEL, rc=HOVER_RC)
    assert core.fc_step(fc, *LEVEL, rc=HOVER_RC, arm=1).state == 0  # throttle up
    assert core.fc_step(fc, *LEVEL, rc=LOW_RC, arm=1).state == 1
    o = core.fc_step(fc, *LEVEL, rc=LOW_RC, arm=-1)
    assert o.state == 0 and list(o.esc) == [0, 0, 0] and list(o.servo) == [8000] * 3


def test_rc_loss_failsafe_levels_descends_and_disarms(core):
    cfg = core.cfg()
    fc = core.new_fc()
    arm(core, fc, cfg)
    for _ in range(300):
        o = core.fc_step(fc, *LEVEL, rc=HOVER_RC)
    assert o.state == 1
    assert sum(o.u[:3]) == pytest.approx(sum(cfg.u0[:3]), rel=0.02)  # about hover
    timeout = int(cfg.fs_rc_timeout_s * cfg.loop_hz)
    for k in range(timeout):
        assert core.fc_step(fc, *LEVEL).state == 1, k  # still armed within 0.5 s
    o = core.fc_step(fc, *LEVEL)
    assert o.state == 2  # failsafe after 0.5 s without a valid frame
    # descending: accelerometer reads 0.95 g (free of ground contact) -> stays in failsafe
    desc = ([0, 0, 0], [0, 0, 0.95 * 9.81])
    ramp = int(cfg.fs_ramp_s * cfg.loop_hz)
    for _ in range(ramp + 300):
        o = core.fc_step(fc, *desc)
        assert o.state == 2
    f_sum = sum(o.u[:3])
    assert f_sum == pytest.approx(cfg.fs_thrust_scale * sum(cfg.u0[:3]), rel=0.03)
    # on the ground: specific force = g, no rotation -> disarm after fs_landed_s
    n = 0
    while o.state == 2:
        o = core.fc_step(fc, *LEVEL)
        n += 1
        assert n < 2 * cfg.loop_hz
    assert o.state == 0 and n == pytest.approx(cfg.fs_landed_s * cfg.loop_hz, abs=2)


def test_failsafe_recovers_when_rc_returns(core):
    cfg = core.cfg()
    fc = core.new_fc()
    arm(core, fc, cfg)
    for _ in range(int(cfg.fs_rc_timeout_s * cfg.loop_hz) + 1):
        o = core.fc_step(fc, *LEVEL)
    assert o.state == 2
    for _ in range(int(2 * cfg.fs_rc_timeout_s * cfg.loop_hz) + 1):
        o = core.fc_step(fc, [0, 0, 0], [0, 0, 9.0], rc=HOVER_RC)
    assert o.state == 1


def test_sensors_lost_enter_failsafe_open_loop_and_recover(core):
    """No valid sensor sample (silent or only rejected samples) while armed -> FAILSAFE.

    main.c calls trt_fc_tick() (state machine only) for a loop without a valid sample, and
    with ``sensor_lost`` once none came for fs_rc_timeout_s; the core reacts at once and also
    keeps counting the RC timeout there. With the sensors lost there is no attitude to
    control: the outputs go to u0 with the failsafe thrust ramp (level tilts, slow descent).
    """
    cfg = core.cfg()
    timeout = int(cfg.fs_rc_timeout_s * cfg.loop_hz)
    ramp = int(cfg.fs_ramp_s * cfg.loop_hz)
    fc = core.new_fc()
    arm(core, fc, cfg)
    for _ in range(30):
        o = core.fc_step(fc, *LEVEL, rc=HOVER_RC)
    assert o.state == 1
    u_before = list(o.u)
    o = core.fc_tick(fc, rc=HOVER_RC, sensor_lost=1)  # RC fresh, sensor samples gone
    assert o.state == 2
    assert list(o.u[3:]) == pytest.approx(list(cfg.u0[3:]), abs=1e-6)  # tilts at u0
    for _ in range(2 * timeout + 10):  # RC still arriving: no recovery while sensors are lost
        o = core.fc_tick(fc, rc=HOVER_RC, sensor_lost=1)
        assert o.state == 2
    assert ramp < 2 * timeout + 10
    assert list(o.u[:3]) == pytest.approx([cfg.fs_thrust_scale * f for f in cfg.u0[:3]],
                                          rel=1e-5)  # the descent thrust, open loop
    # valid samples back (not on the ground: 0.92 g), RC valid: ARMED after 2 x timeout steps
    flying = ([0, 0, 0], [0, 0, 9.0])
    for k in range(2 * timeout - 1):
        o = core.fc_step(fc, *flying, rc=HOVER_RC)
        assert o.state == 2, k
    o = core.fc_step(fc, *flying, rc=HOVER_RC)
    assert o.state == 1
    assert sum(o.u[:3]) == pytest.approx(sum(u_before[:3]), rel=0.05)
    # the tick also advances the RC timeout in wall loops: no RC, no sensors -> failsafe
    # (and the failsafe timeout disarms eventually, outputs off)
    fc2 = core.new_fc()
    arm(core, fc2, cfg)
    o = core.fc_step(fc2, *LEVEL, rc=HOVER_RC)
    n = 0
    while o.state != 0:
        o = core.fc_tick(fc2, sensor_lost=1)
        n += 1
        assert n <= cfg.fs_max_s * cfg.loop_hz + 2
    assert n == pytest.approx(cfg.fs_max_s * cfg.loop_hz, abs=2)
    assert list(o.esc) == [0, 0, 0] and list(o.servo) == [8000] * 3
    # arming is refused while the sensors are lost, and the blockers say so
    fc3 = core.new_fc()
    for _ in range(int(cfg.gyro_cal_samples)):
        core.fc_step(fc3, *LEVEL, rc=LOW_RC)
    assert core.lib.trt_fc_arm_blockers(fc3, 0) == 0
    assert core.lib.trt_fc_arm_blockers(fc3, 1) == ARM_NO_SENSORS
    assert core.fc_tick(fc3, rc=LOW_RC, arm=1, sensor_lost=1).state == 0


SAMPLE_USE, SAMPLE_OLD, SAMPLE_FUTURE = 0, 1, 2


def test_freshness_rule_newer_and_not_beyond_the_clock_plus_a_period_and_a_half(core):
    """trt_fresh_*: the sample rule of the firmware (trt_common.freshness's, in C).

    Used only if newer than the last used sample and at most 1.5 periods past the board's
    clock (the last used stamp plus one period per loop since); rejected samples move nothing;
    the age counts loops since the last used sample (the sensor timeout).
    """
    f = trt_fw.Fresh()
    lib = core.lib
    lib.trt_fresh_init(f, 300.0)
    T = f.period_us
    assert T == 3334 and f.age == 0xFFFF
    assert lib.trt_fresh_check(f, 123456789) == SAMPLE_USE  # the first sample: any stamp
    lib.trt_fresh_loop(f, 1, 1, 1_000_000)
    assert (f.used_us, f.age) == (1_000_000, 0)
    # the next loop: up to 1 + 1.5 periods ahead; the same or an older stamp is not newer
    assert lib.trt_fresh_check(f, 1_000_000 + int(2.5 * T)) == SAMPLE_USE
    assert lib.trt_fresh_check(f, 1_000_000 + int(2.5 * T) + 1) == SAMPLE_FUTURE
    assert lib.trt_fresh_check(f, 1_000_000) == SAMPLE_OLD
    assert lib.trt_fresh_check(f, 999_999) == SAMPLE_OLD
    # loops without a used sample (silent, or rejected ones): the clock goes on, the last
    # used stamp stays, the age grows
    for k in range(1, 151):
        lib.trt_fresh_loop(f, 0, 1, 50_000_000)  # a rejected sample's stamp is not taken
        assert f.age == k and f.used_us == 1_000_000
    assert lib.trt_fresh_check(f, 1_000_000 + int(152.5 * T)) == SAMPLE_USE  # 151 loops on
    assert lib.trt_fresh_check(f, 1_000_000 + int(152.5 * T) + 1) == SAMPLE_FUTURE
    assert lib.trt_fresh_check(f, 50_000_000) == SAMPLE_FUTURE  # still the future
    # an unstamped source (the MPU6050, read in the loop): its age only
    g = trt_fw.Fresh()
    lib.trt_fresh_init(g, 300.0)
    lib.trt_fresh_loop(g, 1, 0, 0)
    assert g.age == 0 and not g.have


ARM_NO_RC, ARM_NOT_CALIBRATED, ARM_THROTTLE, ARM_NO_SENSORS, ARM_FAILSAFE = 1, 2, 4, 8, 16
DISARM, DISARM_FORCE = -1, -2


def test_arm_blockers_name_every_missing_condition(core):
    """trt_fc_arm_blockers: the bits the DISARMED state refuses on (and SYS_STATUS reports)."""
    cfg = core.cfg()
    fc = core.new_fc()
    assert core.lib.trt_fc_arm_blockers(fc, 0) == ARM_NO_RC | ARM_NOT_CALIBRATED
    core.fc_step(fc, *LEVEL, rc=HOVER_RC)
    assert core.lib.trt_fc_arm_blockers(fc, 1) == ARM_NOT_CALIBRATED | ARM_THROTTLE \
        | ARM_NO_SENSORS
    for _ in range(int(cfg.gyro_cal_samples)):
        core.fc_step(fc, *LEVEL, rc=LOW_RC)
    assert core.lib.trt_fc_arm_blockers(fc, 0) == 0
    for _ in range(int(cfg.fs_rc_timeout_s * cfg.loop_hz) + 1):
        core.fc_step(fc, *LEVEL)  # no RC frame
    assert core.lib.trt_fc_arm_blockers(fc, 0) == ARM_NO_RC
    assert core.fc_step(fc, *LEVEL, arm=1).state == 0  # refused without fresh RC


def test_disarm_in_flight_needs_the_force_value(core):
    """A disarm command with the throttle up is a disarm in flight: refused unless forced.

    MAV_CMD_COMPONENT_ARM_DISARM(0) with param2 = 21196 is TRT_DISARM_FORCE; with the throttle
    low it disarms. In FAILSAFE (descending, the pilot's throttle not in charge) only the
    forced one does.
    """
    cfg = core.cfg()
    fc = core.new_fc()
    arm(core, fc, cfg)
    for _ in range(10):
        o = core.fc_step(fc, *LEVEL, rc=HOVER_RC)
    assert core.fc_step(fc, *LEVEL, rc=HOVER_RC, arm=DISARM).state == 1  # refused
    o = core.fc_step(fc, *LEVEL, rc=HOVER_RC)
    assert o.state == 1 and sum(o.u[:3]) > 5.0  # still flying
    assert core.fc_step(fc, *LEVEL, rc=HOVER_RC, arm=DISARM_FORCE).state == 0
    fc = core.new_fc()
    arm(core, fc, cfg)
    assert core.fc_step(fc, *LEVEL, rc=LOW_RC, arm=DISARM).state == 0  # throttle low: landed
    fc = core.new_fc()
    arm(core, fc, cfg)
    for _ in range(int(cfg.fs_rc_timeout_s * cfg.loop_hz) + 1):
        o = core.fc_step(fc, *LEVEL)
    assert o.state == 2
    assert core.fc_step(fc, [0, 0, 0], [0, 0, 9.0], arm=DISARM).state == 2
    assert core.fc_step(fc, [0, 0, 0], [0, 0, 9.0], arm=1).state == 2  # no arm from FAILSAFE
    assert core.fc_step(fc, [0, 0, 0], [0, 0, 9.0], arm=DISARM_FORCE).state == 0


def test_params_range_checked(core):
    fc = core.new_fc()
    n = core.lib.trt_param_count()
    assert n == 59
    buf = trt_fw.C.create_string_buffer(17)
    core.lib.trt_param_name(0, buf)
    assert buf.value == b'LQR_K11'
    core.lib.trt_param_name(53, buf)
    assert buf.value == b'LQR_K69'
    i = core.lib.trt_param_find(b'RC_GAIN_ROLL')
    assert i == 54
    old = core.lib.trt_param_get(fc, i)
    assert core.lib.trt_param_set(fc, i, float('nan')) == -2
    assert core.lib.trt_param_set(fc, i, 5.0) == -3
    assert core.lib.trt_param_get(fc, i) == old
    assert core.lib.trt_param_set(fc, i, 0.25) == 0
    assert core.lib.trt_param_get(fc, i) == pytest.approx(0.25)


@pytest.mark.parametrize('fixed', [False, True], ids=['float', 'fixed'])
@pytest.mark.parametrize('name, value', [('LQR_K23', -5.5), ('RC_GAIN_ROLL', 0.2),
                                         ('RC_GAIN_THR', 1.25), ('ATT_ACC_GAIN', 0.01)])
def test_param_set_updates_what_a_full_reconfiguration_would(core, core_fixed, fixed, name,
                                                            value):
    """A PARAM_SET re-derives only its own part of the state, and that part is complete.

    A receiver gain does not re-quantise K (~200k AVR cycles), yet the whole trt_fc_t equals,
    byte for byte, the state after ``trt_fc_cfg_changed`` (everything re-derived).
    """
    c = core_fixed if fixed else core
    cfg = c.cfg()
    fc = c.new_fc()
    arm(c, fc, cfg)
    for k in range(30):                 # off-centre sticks: the setpoint depends on the gains
        c.fc_step(fc, [0.01, -0.02, 0.005], [0.1, 0.2, 9.8],
                  rc=[1600, 1420, 1833 + k, 1550, 1500, 1500])
    a = trt_fw.C.create_string_buffer(bytes(fc), len(fc))
    b = trt_fw.C.create_string_buffer(bytes(fc), len(fc))
    i = c.lib.trt_param_find(name.encode())
    assert i >= 0
    assert c.lib.trt_param_set(a, i, value) == 0
    assert c.lib.trt_param_set(b, i, value) == 0
    c.lib.trt_fc_cfg_changed(b)
    assert bytes(a) == bytes(b)
    assert bytes(a) != bytes(fc)


def test_param_find_is_the_inverse_of_param_name(core):
    """Every index's name finds that index; near-miss names find nothing."""
    buf = trt_fw.C.create_string_buffer(17)
    for i in range(core.lib.trt_param_count()):
        core.lib.trt_param_name(i, buf)
        assert core.lib.trt_param_find(buf.value) == i, buf.value
    for bad in (b'LQR_K', b'LQR_K1', b'LQR_K70', b'LQR_K10', b'LQR_K191', b'LQR_K01', b'RC_GAIN',
                b'RC_GAIN_ROLLX', b'', b'ATT_ACC_GAIN '):
        assert core.lib.trt_param_find(bad) == -1, bad


def _shift_from_30(row, eq):
    """The row shift as first written: the largest S from 30 down (float32 arithmetic)."""
    for s in range(30, -1, -1):
        k = np.abs(row).astype(np.float32) * np.float32(2.0) ** (s - eq)
        total = np.float32(0.0)
        for v in k:
            total = np.float32(total + v)
        if s == 0 or (k.max() <= 32767.0 and total < 65535.0):
            return s
    return 0


def test_row_shift_search_start_gives_the_search_from_30(core_fixed):
    """The row shift search's start at min_j(EQ_j + 15 - e_j) loses nothing.

    A PARAM_SET runs inside the loop, so trt_lqr_set_row skips the shifts that cannot fit. On
    random rows over 9 decades, zeros and powers of two it finds the same shift (so the same
    Q-format gains) as the search from S = 30.
    """
    eq = np.array([14, 14, 14, 13, 13, 14, 11, 11, 11])
    rng = np.random.default_rng(11)
    cfg = core_fixed.cfg()
    lqr = trt_fw.Lqr()
    for trial in range(300):
        K = (rng.choice([-1, 1], (6, 9)) * 10.0 ** rng.uniform(-6, 3, (6, 9))).astype(np.float32)
        K[rng.random((6, 9)) < 0.2] = 0.0
        if trial % 3 == 0:
            K[rng.integers(6), rng.integers(9)] = np.float32(2.0 ** rng.integers(-8, 10))
        K = np.clip(K, -1000, 1000)
        for n, v in enumerate(K.ravel()):
            cfg.K[n] = float(v)
        core_fixed.lib.trt_lqr_init(trt_fw.C.byref(lqr), trt_fw.C.byref(cfg))
        for i in range(6):
            assert lqr.kshift[i] == _shift_from_30(K[i], eq), (trial, i, K[i])


class _Rcq(trt_fw.C.Structure):
    _fields_ = [('c', trt_fw.C.c_int16 * 6), ('k', trt_fw.C.c_int8 * 6)]


def test_rc_scaling_shift_search_start_gives_the_search_from_zero(core_fixed):
    """trt_rcq_init's start from the exponent of v gives the k of the search from k = 0."""
    lib = core_fixed.lib
    lib.trt_rcq_init.argtypes = [trt_fw.C.c_void_p, trt_fw.C.c_void_p]
    cfg = core_fixed.cfg()
    rng = np.random.default_rng(5)
    for trial in range(400):
        gains = rng.uniform(0, 1, 4) ** rng.choice([1, 4, 12])
        gains[rng.random(4) < 0.1] = 0.0
        for n in range(4):
            cfg.rc_gain[n] = float(gains[n])
        cfg.tilt_limit = float(rng.uniform(0.01, 1.5))
        v = np.array([cfg.rc_gain[0] * 8192.0 / 500.0, cfg.rc_gain[1] * 8192.0 / 500.0,
                      cfg.rc_gain[3] * 16384.0 / 1000.0, -cfg.rc_gain[2] * 2048.0 / 500.0,
                      cfg.tilt_limit * 65536.0 / 500.0, cfg.tilt_limit * 65536.0 / 500.0],
                     dtype=np.float32)
        r = _Rcq()
        lib.trt_rcq_init(trt_fw.C.byref(r), trt_fw.C.byref(cfg))
        for i in range(6):
            k = 0
            while k < 14 and abs(v[i]) * np.float32(2.0 ** (k + 1)) <= 32767.0:
                k += 1
            assert r.k[i] == k, (trial, i, float(v[i]))
