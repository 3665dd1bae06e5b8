"""Accuracy of the firmware's fast arithmetic against float64, over thousands of random inputs.

Each bound is derived from the arithmetic, not fitted to the measurement:
* eq. 2.2 PE table (257 entries, F = k/32 N, Q2 counts, linear interpolation):
  interpolation <= |PE''| h^2 / 8 = 2 |p1| / 8192 = 0.147 counts, table rounding 0.125, final
  rounding 0.5, Q16 input 1.5e-5 N * PE' (< 0.08): <= 0.85 counts from the unrounded polynomial.
* eq. 2.3 servo (counts = 8000 + alpha_q16 * c >> (16 + k), c = round(sign cpr 2^k)):
  constant rounding 0.5 / 2^k per rad (<= 0.22 counts at the 0.87 rad limit), floor of the
  16-bit product 2^-k, Q16 input 0.5 * 2^-16 rad * cpr = 0.07, final rounding 0.5: <= 1.3.
* trt_atan2_fast: degree-11 polynomial, 1.7e-6 rad, plus float32 rounding of pi/2 - p and
  pi - p (2.4e-7): < 2.5e-6 rad. trt_asin_fast: 5e-8 rad (x 2 above |x| = 0.5) plus float32
  rounding near pi/2 (1.2e-7) and of sqrt: < 3e-7 rad.
* Integer tilt (fixed build, att.c trt_att_tilt_q; angles in Q29 before the rounding to Q13):
  atan2: polynomial fit 1.66e-6 (the coefficients of trt_atan2_fast in Q30), r = min/max
  rounded to 2^-17 (atan' <= 1: 7.63e-6), r^2 rounded to Q15 (2^-16 times |r P'(r^2)| <= 1/3:
  5.09e-6), Horner / product floors and constants (< 5e-8): < 1.45e-5 rad.
  asin, |s| <= 1/2: fit 2.2e-8, x in Q17 (rounded, saturated at 0.5: 2^-17 times
  asin' <= 1.1547: 8.81e-6), x^2 in Q15 (2^-16 times |x P'(x^2)| <= 0.5 * 0.215: 1.64e-6):
  < 1.05e-5; |s| > 1/2 (pi/2 - 2 asin(sqrt((1 - |s|) / 2)), rounded integer square root):
  twice that: < 2.1e-5 rad. Tilt: plus the quantisation of the products (the fixed build's
  filter keeps them in Q28: 2^-29 each, so 2^-28 on each atan2 argument and 2^-27 on
  2 (xz + wy), times the angle's sensitivity 1 / |(x, y)| or 1 / cos(theta)) and the final
  rounding to Q13 (2^-14): the reference is the float64 angle of the same products.
* Telemetry yaw of the fixed build (fc.c trt_att_yaw_q): q rounded to Q15 (2^-16 per
  component) moves wz - xy by <= 2^-15 and 1/2 - (y^2 + z^2) by <= 2^-14.5 (sum of |q_i| <= 2),
  so |d psi| <= ATAN2_Q_BOUND + (2^-15 + 2^-14.5) / |(x, y)| plus the float conversion
  (2^-24 relative).
* Q-format LQR: per row i, sum over j of |K_ij| times the input quantisation of e_j (angles and
  setpoints Q13: one LSB for their difference; rates Q11; integrals and e_psi Q14), plus |e_j|
  times the gain rounding 0.5 * 2^(EQ_j - S_i), plus the Q16 output LSB; times the thrust scale
  for F. Computed from the gains the firmware picked (kshift) for every sample.
"""
import math

import numpy as np
import trt_fw

N = 5000
EQ = np.array([14, 14, 14, 13, 13, 14, 11, 11, 11])  # lqr.c error formats


def test_pe_table_vs_eq_2_2(cores):
    core = cores[1]
    cfg = core.cfg()
    oq = core.outq(cfg)
    p0, p1, p2, p3 = (float(v) for v in cfg.pe)
    rng = np.random.default_rng(1)
    fs = np.concatenate([rng.uniform(0.0, 8.0, N), np.linspace(0, 8, 257)])
    worst = 0.0
    for f in fs:
        fq = int(round(f * 65536))
        ref = min(max(p0 * f ** 3 + p1 * f ** 2 + p2 * f + p3, 0.0), float(cfg.pe_max))
        worst = max(worst, abs(core.lib.trt_pe_counts_q(oq, fq) - ref))
    bound = 2 * abs(p1) / 8192 + 0.125 + 0.5 + 0.08
    print(f'PE table vs eq. 2.2: max {worst:.3f} counts (bound {bound:.3f})')
    assert worst <= bound


def test_servo_q_vs_eq_2_3(cores):
    core = cores[1]
    cfg = core.cfg()
    oq = core.outq(cfg)
    rng = np.random.default_rng(2)
    cpr = 16000.0 / (100.0 * math.pi / 180.0)  # eq. 2.3 with sr = 100 deg
    worst = 0.0
    for i in range(3):
        for a in rng.uniform(-cfg.tilt_limit, cfg.tilt_limit, N // 3):
            aq = int(round(a * 65536))
            ref = min(max(8000.0 + cfg.servo_sign[i] * a * cpr, 0.0), 16000.0)
            worst = max(worst, abs(core.lib.trt_servo_counts_q(oq, i, aq) - ref))
    print(f'servo (Q16) vs eq. 2.3: max {worst:.3f} counts')
    assert worst <= 1.3


def test_atan2_asin_approximations(cores):
    lib = cores[0].lib
    rng = np.random.default_rng(3)
    ang = rng.uniform(-math.pi, math.pi, N)
    rad = 10.0 ** rng.uniform(-3, 1, N)
    worst = 0.0
    for t, r in zip(ang, rad):
        y, x = float(np.float32(r * math.sin(t))), float(np.float32(r * math.cos(t)))
        worst = max(worst, abs(lib.trt_atan2_fast(y, x) - math.atan2(y, x)))
    for y, x in ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (1.0, 1.0)):
        worst = max(worst, abs(lib.trt_atan2_fast(y, x) - math.atan2(y, x)))
    assert lib.trt_atan2_fast(0.0, 0.0) == 0.0
    worst_as = 0.0
    for x in np.concatenate([rng.uniform(-1, 1, N), [-1.0, -0.5, 0.0, 0.5, 1.0]]):
        x = float(np.float32(x))
        worst_as = max(worst_as, abs(lib.trt_asin_fast(x) - math.asin(x)))
    print(f'atan2 max {worst:.2e} rad, asin max {worst_as:.2e} rad')
    assert worst < 2.5e-6 and worst_as < 3e-7


def test_q_format_lqr_vs_float64(cores):
    core = cores[1]
    cfg = core.cfg()
    K = np.array(cfg.K[:], float).reshape(6, 9)
    u0 = np.array(cfg.u0[:], float)
    dt = 1.0 / cfg.loop_hz
    lqr = trt_fw.Lqr()
    core.lib.trt_lqr_init(lqr, cfg)
    S = np.array(lqr.kshift[:], float)
    u = (trt_fw.C.c_float * 6)()
    rng = np.random.default_rng(4)
    lsb = 2.0 ** -EQ
    dq = np.array([lsb[0] / 2, lsb[1] / 2, lsb[2] / 2, lsb[3], lsb[4], lsb[5] / 2 + 1e-9,
                   lsb[6] / 2, lsb[7] / 2, lsb[8]])  # e_j quantisation (see module doc)
    worst_f = worst_a = 0.0
    ratio = 0.0
    for _ in range(N):
        x = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-3.0, 3.0, 3)])
        sp = dict(roll=rng.uniform(-0.3, 0.3), pitch=rng.uniform(-0.3, 0.3),
                  yaw_rate=rng.uniform(-0.5, 0.5), thrust=rng.uniform(0.2, 1.2),
                  forward=rng.uniform(-0.2, 0.2), sideways=rng.uniform(-0.2, 0.2))
        core.lib.trt_lqr_reset(lqr)
        core.lib.trt_lqr_update(lqr, cfg, trt_fw.farr(x), trt_fw.Sp(**sp), u)
        e_phi, e_th, e_r = x[0] - sp['roll'], x[1] - sp['pitch'], x[5] - sp['yaw_rate']
        e_psi = e_r * dt
        e = np.array([e_phi * dt, e_th * dt, e_psi * dt, e_phi, e_th, e_psi, x[3], x[4], e_r])
        v = u0 - K @ e
        raw = np.concatenate([v[:3] * sp['thrust'], v[3:5] + sp['forward'],
                              [v[5] - sp['sideways']]])
        ref = np.clip(raw, [0] * 3 + [-cfg.tilt_limit] * 3, [cfg.thrust_max] * 3 +
                      [cfg.tilt_limit] * 3)
        bound = (np.abs(K) @ dq + (0.5 * 2.0 ** (EQ[None, :] - S[:, None]) * np.abs(K > 0)
                                   ) @ np.abs(e) + 2.0 ** -15)
        bound[:3] = bound[:3] * sp['thrust'] + 2.0 ** -15
        bound[3:] += 2.0 ** -16  # forward / sideways Q16
        err = np.abs(np.array(u[:]) - ref)
        ratio = max(ratio, float(np.max(err / bound)))
        worst_f, worst_a = max(worst_f, err[:3].max()), max(worst_a, err[3:].max())
    print(f'Q-format LQR vs float64: max |dF| {worst_f:.2e} N, max |da| {worst_a:.2e} rad, '
          f'max err/bound {ratio:.2f}')
    assert ratio <= 1.0
    assert worst_f < 4e-3 and worst_a < 3.5e-4


#: integer atan2 / asin before the Q13 rounding (derived in the module docstring)
ATAN2_Q_BOUND = 1.45e-5
ASIN_Q_BOUND = 2.1e-5


def test_integer_atan2_asin(cores):
    """trt_atan2_q29 / trt_asin_q29 (Q29 rad) against math.atan2 / math.asin."""
    for core in cores:  # the same integer code in both libraries
        lib = core.lib
        rng = np.random.default_rng(5)
        worst = 0.0
        for t, r in zip(rng.uniform(-math.pi, math.pi, N), 10.0 ** rng.uniform(-6, 0, N)):
            for scale in (2.0 ** 29, 2.0 ** 30.99):
                y, x = int(round(r * scale * math.sin(t))), int(round(r * scale * math.cos(t)))
                worst = max(worst, abs(lib.trt_atan2_q29(y, x) / 2.0 ** 29 - math.atan2(y, x)))
        for y, x in ((0, 1), (1, 0), (0, -1), (-1, 0), (5, 5), (-7, 7), (2 ** 30, -2 ** 30)):
            worst = max(worst, abs(lib.trt_atan2_q29(y, x) / 2.0 ** 29 - math.atan2(y, x)))
        assert lib.trt_atan2_q29(0, 0) == 0
        worst_as = 0.0
        ss = np.concatenate([rng.uniform(-1, 1, N), 1 - 10.0 ** rng.uniform(-9, -0.3, N // 2),
                             -(1 - 10.0 ** rng.uniform(-9, -0.3, N // 2)),
                             [-1.0, -0.5, 0.0, 0.5, 1.0, 0.5 + 2 ** -30, 0.5 - 2 ** -30]])
        for s in ss:
            sq = int(round(s * 2.0 ** 30))
            ref = math.asin(max(-1.0, min(1.0, sq / 2.0 ** 30)))
            worst_as = max(worst_as, abs(lib.trt_asin_q29(sq) / 2.0 ** 29 - ref))
        print(f'integer atan2 max {worst:.2e} rad (bound {ATAN2_Q_BOUND:.2e}), '
              f'asin max {worst_as:.2e} rad (bound {ASIN_Q_BOUND:.2e})')
        assert worst < ATAN2_Q_BOUND and worst_as < ASIN_Q_BOUND


def test_integer_tilt_q13(cores):
    """trt_att_tilt_q (Q13) against the float64 angles of the same float32 products of q."""
    lib = cores[1].lib
    rng = np.random.default_rng(6)
    att = trt_fw.Att()
    xq = (trt_fw.C.c_int16 * 2)()
    f32 = np.float32
    worst = [0.0, 0.0]
    ratio = 0.0
    qs = rng.normal(size=(N, 4))
    qs[: N // 2, 1:3] *= 0.2  # half of them near level, where the vehicle flies
    for q in qs:
        w, x, y, z = (q / np.linalg.norm(q)).astype(f32)
        att.pxz, att.pwy, att.pyz, att.pwx = x * z, w * y, y * z, w * x
        att.pxy2 = x * x + y * y  # float32, as att.c products()
        # the fixed build's filter keeps the products as integers (Q28): the same values
        att.pq[:] = [int(round(float(v) * 2.0 ** 28)) for v in
                     (att.pxz, att.pwy, att.pyz, att.pwx, att.pxy2)]
        lib.trt_att_tilt_q(att, xq)
        yy, xx = float(att.pwx) - float(att.pyz), 0.5 - float(att.pxy2)
        ss = 2.0 * (float(att.pxz) + float(att.pwy))
        phi, theta = math.atan2(yy, xx), math.asin(max(-1.0, min(1.0, ss)))
        rxy = math.hypot(xx, yy)
        cth = max(math.sqrt(max(0.0, 1.0 - ss * ss)), 1e-9)
        b = (2.0 ** -14 + ATAN2_Q_BOUND + 2.0 ** -27 / max(rxy, 1e-9),
             2.0 ** -14 + ASIN_Q_BOUND + 2.0 ** -26 / cth)
        err = (abs(xq[0] / 8192.0 - phi), abs(xq[1] / 8192.0 - theta))
        if cth < 1e-3:
            continue  # |theta| within 0.06 deg of 90: phi is not defined there
        worst = [max(worst[0], err[0]), max(worst[1], err[1])]
        ratio = max(ratio, err[0] / b[0], err[1] / b[1])
    print(f'integer tilt (Q13) vs float64: max |d phi| {worst[0]:.2e}, '
          f'max |d theta| {worst[1]:.2e} rad '
          f'({worst[0] * 8192:.2f} / {worst[1] * 8192:.2f} LSB), max err/bound {ratio:.2f}')
    assert ratio <= 1.0


def test_integer_yaw_telemetry(cores):
    """trt_att_yaw_q (the fixed build's ATTITUDE yaw) against the float64 psi of q."""
    lib = cores[1].lib
    rng = np.random.default_rng(7)
    att = trt_fw.Att()
    worst, ratio = 0.0, 0.0
    for q in rng.normal(size=(N, 4)):
        q = (q / np.linalg.norm(q)).astype(np.float32)
        att.q[:] = [float(v) for v in q]
        att.qi[:] = [int(round(float(v) * 2.0 ** 30)) for v in q]  # fixed build's state
        w, x, y, z = (float(v) for v in q)
        yy, xx = w * z - x * y, 0.5 - (y * y + z * z)
        rxy = math.hypot(xx, yy)
        if rxy < 1e-3:
            continue  # theta within 0.1 deg of 90: psi is not defined there
        err = abs(lib.trt_att_yaw_q(att) - math.atan2(yy, xx))
        err = min(err, 2 * math.pi - err)  # +-pi wrap
        bound = ATAN2_Q_BOUND + (2.0 ** -15 + 2.0 ** -14.5) / rxy + 4e-7
        worst, ratio = max(worst, err), max(ratio, err / bound)
    print(f'integer yaw (telemetry) vs float64: max {worst:.2e} rad, max err/bound {ratio:.2f}')
    assert ratio <= 1.0


def _mulq(a, b):
    """att.c mulq: ah bh + (ah bl) >> 16 + (al bh) >> 16 (exact integer emulation)."""
    ah, al, bh, bl = a >> 16, a & 0xFFFF, b >> 16, b & 0xFFFF
    return ah * bh + ((ah * bl) >> 16) + ((al * bh) >> 16)


#: one step of the fixed build's integer filter vs float64, per quaternion component
#: (derivation in test_integer_filter_step)
FILTER_STEP_BOUND = 5e-8


def test_integer_filter_step(cores):
    """One trt_att_update of the fixed build (integer q) against float64 from the same state.

    Per component of q, from the arithmetic in att.c: the q update sums three mulq per
    component (each within 3 LSB of Q30 below the exact product: 9 * 2^-30); |q|^2 from four
    mulq in Q28 (12 * 2^-28) enters the Newton factor halved (6 * 2^-28), plus the mulq of the
    factor (3 * 2^-30); the half rotation vector t is the float32 product w_c dt/2 (2^-24
    relative, |t| <= 0.12) rounded to Q32 (2^-33), the accelerometer term adds the float32
    k a (3 * 2^-24 relative, |k a| <= 0.005) and its two mulq in Q30 (6 * 2^-30, x 4 into Q32):
    (9 + 3 + 24 + 6) * 2^-30 + 0.12 * 2^-24 + 0.005 * 3 * 2^-24 + 2^-33 = 4.6e-8 < 5e-8.
    The reference uses the same one-step Newton normalisation (its own error, 3 (s-1)^2 / 8,
    is the same in both builds). A float32 step rounds each of the 16 q operations at 2^-25
    relative, so this is not worse than the float filter that the 1e-5 rad Python bound of
    test_cross_python.py was set for (measured there: 3.7e-6 fixed, 1.8e-6 float).
    """
    lib = cores[1].lib
    cfg = cores[1].cfg()
    rng = np.random.default_rng(8)
    att = trt_fw.Att()
    f32 = np.float32
    worst = 0.0
    for _ in range(N):
        lib.trt_att_init(att, cfg)
        att.ready = 1
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        qi = [int(round(v * 2.0 ** 30)) for v in q]
        att.qi[:] = qi
        att.pq[:] = [_mulq(qi[1], qi[3]), _mulq(qi[0], qi[2]), _mulq(qi[2], qi[3]),
                     _mulq(qi[0], qi[1]), _mulq(qi[1], qi[1]) + _mulq(qi[2], qi[2])]
        g = rng.uniform(-30.0, 30.0, 3).astype(f32)
        a = rng.normal(size=3)
        a = (a / np.linalg.norm(a) * cfg.g * rng.uniform(0.3, 1.7)).astype(f32)
        assert lib.trt_att_update(att, trt_fw.farr(g), trt_fw.farr(a)) == 0
        got = np.array(att.qi[:], float) / 2.0 ** 30
        # float64 reference from the same (integer) starting state
        w, x, y, z = np.array(qi, float) / 2.0 ** 30
        th = g.astype(float) * float(f32(att.hdt))
        ad = a.astype(float)
        a2 = float(f32(ad @ ad))  # the gate is evaluated in float32 in both
        if att.a2_lo <= a2 <= att.a2_hi:
            k = float(cfg.acc_gain) / math.sqrt(ad @ ad)
            v = np.array([x * z - w * y, y * z + w * x, 0.5 - (x * x + y * y)])
            th = th + k * np.cross(ad, v)
        tx, ty, tz = th
        n = np.array([w - x * tx - y * ty - z * tz, x + w * tx + y * tz - z * ty,
                      y + w * ty - x * tz + z * tx, z + w * tz + x * ty - y * tx])
        s = n @ n
        ref = n * (1.5 - 0.5 * s)
        worst = max(worst, float(np.max(np.abs(got - ref))))
    print(f'integer filter step vs float64: max {worst:.2e} per component '
          f'(bound {FILTER_STEP_BOUND:.1e})')
    assert worst < FILTER_STEP_BOUND


def test_calibration_attitude_without_trig(cores):
    """Fixed build: the calibration-end attitude by half-angle formulas (no atan2f/sinf/cosf).

    q = qx(phi0) qy(theta0), phi0 = atan2(a_y, sqrt(a_x^2 + a_z^2)), theta0 = atan2(-a_x, a_z),
    against float64. Each half-angle cosine / sine is <= 6 float32 operations (squares, sums,
    sqrt, divides; every intermediate <= 1 in size after the division, the divisor of the sine
    >= 1/sqrt(2)), each <= 2^-24 relative, and q takes one more product: <= 16 * 2^-24 = 9.5e-7
    per component (q and -q are the same attitude).
    """
    lib = cores[1].lib
    cfg = cores[1].cfg()
    rng = np.random.default_rng(9)
    att = trt_fw.Att()
    worst = 0.0
    acc = [rng.normal(size=3) * 9.8 for _ in range(N)]
    acc += [np.array(v, float) for v in ((0, 0, -9.8), (0, 0, 9.8), (0, 9.8, 0), (9.8, 0, 0),
                                        (-9.8, 0, 0), (0.3, 0, -9.8), (-0.3, 0.1, -9.8))]
    for a in acc:
        lib.trt_att_init(att, cfg)
        att.ncal_target = 1
        af = a.astype(np.float32)
        assert lib.trt_att_update(att, trt_fw.farr([0, 0, 0]), trt_fw.farr(af)) == 0
        assert att.ready
        ax, ay, az = (float(v) for v in af)
        phi, th = math.atan2(ay, math.hypot(ax, az)), math.atan2(-ax, az)
        c1, s1, c2, s2 = math.cos(phi / 2), math.sin(phi / 2), math.cos(th / 2), math.sin(th / 2)
        ref = np.array([c1 * c2, s1 * c2, c1 * s2, s1 * s2])
        got = np.array(att.qi[:], float) / 2.0 ** 30
        worst = max(worst, min(np.max(np.abs(got - ref)), np.max(np.abs(got + ref))))
    print(f'calibration attitude (no trig) vs float64: max {worst:.2e}')
    assert worst < 16 * 2.0 ** -24
