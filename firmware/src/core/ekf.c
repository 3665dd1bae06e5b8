/*
 * ekf.c - the thrust-drag EKF with its steady-state gain at hover (trt_core.h, trt_ekf_t).
 * The equations are trt_control/steady_ekf.py's (its module docstring; docs/ESTIMATOR.md "The
 * firmware's filter"); the gain and the model constants are build/trt_ekf.h (`trt ekf
 * --emit-c`). The fixed build only: the attitude is the integer q of trt_att_t (Q30), stepped
 * by trt_att_step_q with the gyro's half rotation plus the gain's attitude correction. Every
 * product is trt_mulq, (a b) >> 32 (-3..0 LSB); the formats (trt_core.h) are the ones
 * `trt ekf --emit-c` checks the constants against (steady_ekf.firmware_formats).
 *
 * Every sample: the actuator model (motor lag, servo slew and limits) toward the command sent
 * and the attitude step. The rest at 100 Hz, one part per sample (phase 0, 1, 2), so that no
 * loop carries all of it: 0: the world x, y velocity from the three samples' specific force
 * rotated by q, and (airborne) the innovation of this sample's body x, y specific force against
 * the rotors' and the drag's (gated per axis); on the ground the velocity is zero; 1: the
 * correction K r; 2: the thrust model (airborne or not, rotor thrust k [F1 s1 + F2 s2, -F3 s3]
 * with s = a - a^3/6, the drag factor G = -c k sum F).
 */
#include <math.h>

#include "trt_core.h"
#include "trt_ekf.h"
#include "trt_fixmath.h"

#ifdef TRT_LQR_FIXED
#define mulq trt_mulq

/* round(2^32 / 6): the a^3 / 6 of the sine */
#define SIXTH_Q32 715827883L

static int32_t clip32(int32_t v, int32_t lo, int32_t hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

void trt_ekf_init(trt_ekf_t *e, const trt_cfg_t *cfg)
{
    float w = TRT_EKF_Q0[0], x = TRT_EKF_Q0[1], y = TRT_EKF_Q0[2], z = TRT_EKF_Q0[3];
    int i;
    /* the per-axis entries of the gain (the others are zero at hover, steady_ekf checks) */
    e->kq[0] = trt_f2q(0.5f * TRT_EKF_K[0][1], 34); /* dth_x / 2 <- r_y */
    e->kq[1] = trt_f2q(0.5f * TRT_EKF_K[1][0], 34); /* dth_y / 2 <- r_x */
    e->kq[2] = trt_f2q(TRT_EKF_K[2][0], 28);        /* dv_x <- r_x */
    e->kq[3] = trt_f2q(TRT_EKF_K[3][1], 28);        /* dv_y <- r_y */
    e->kq[4] = trt_f2q(TRT_EKF_K[4][1], 34);        /* db_x <- r_y */
    e->kq[5] = trt_f2q(TRT_EKF_K[5][0], 34);        /* db_y <- r_x */
    for (i = 0; i < 2; i++)
        e->v[i] = e->r[i] = e->ht[i] = 0;
    for (i = 0; i < 3; i++) {
        e->bg[i] = e->ba[i] = e->f[i] = e->a[i] = e->wq[i] = e->as[i] = 0;
        e->cmd[i] = e->cmd[i + 3] = 0;
    }
    /* the rest state's constants, so that the calibration's end costs little: q0 in Q30,
     * gravity at q0 in the body (C0^T [0, 0, g], the third row of C0), 1 / samples */
    for (i = 0; i < 4; i++)
        e->q0i[i] = trt_f2q(TRT_EKF_Q0[i], 30);
    e->gb[0] = 2.0f * (x * z - w * y) * (float)TRT_EKF_G;
    e->gb[1] = 2.0f * (y * z + w * x) * (float)TRT_EKF_G;
    e->gb[2] = (1.0f - 2.0f * (x * x + y * y)) * (float)TRT_EKF_G;
    e->inv_ncal = 1.0f / (cfg->gyro_cal_samples >= 1.0f ? (float)(uint16_t)cfg->gyro_cal_samples
                                                          : 1.0f);
    e->alpha = trt_f2q(TRT_EKF_MOTOR_ALPHA, 32);
    e->step = trt_f2q(TRT_EKF_SERVO_STEP_RAD, 30);
    e->tilt = trt_f2q(TRT_EKF_TILT_LIMIT_RAD, 16);
    e->fmax = trt_f2q(TRT_EKF_THRUST_MAX_N, 16);
    e->kf = trt_f2q(TRT_EKF_KF, 28);
    e->ck = trt_f2q(TRT_EKF_DRAG_COEFF * TRT_EKF_KF, 35);
    e->ground = trt_f2q(TRT_EKF_GROUND_N, 26);
    e->gate[0] = trt_f2q(TRT_EKF_GATE_X, 22);
    e->gate[1] = trt_f2q(TRT_EKF_GATE_Y, 22);
    e->dtq = trt_f2q(TRT_EKF_DT, 39);
    e->hdtq = trt_f2q(0.5f * TRT_EKF_DT, 40);
    e->gd = 0;
    e->gated = 0;
    e->airborne = e->have_r = e->phase = 0;
}

void trt_ekf_command(trt_ekf_t *e, const int32_t uq[6])
{
    int i;
    for (i = 0; i < 6; i++)
        e->cmd[i] = uq[i];
}

/* the end of the calibration: the EKF's rest state (steady_ekf.SteadyStateEkf._calibrate) */
static void calibrated(trt_ekf_t *e, trt_att_t *f, const float gyro[3])
{
    int i;
    for (i = 0; i < 3; i++) {
        f->bias[i] = f->gsum[i] * e->inv_ncal;
        e->bg[i] = trt_f2q(f->bias[i], 32);
        e->ba[i] = trt_f2q(f->asum[i] * e->inv_ncal - e->gb[i], 22);
        e->as[i] = 0;
        e->wq[i] = trt_f2q(gyro[i], 24) - trt_asr8(e->bg[i]);
        f->wc[i] = trt_q2f(e->wq[i], 24);
    }
    for (i = 0; i < 4; i++)
        f->qi[i] = e->q0i[i];
    e->v[0] = e->v[1] = 0;
    e->phase = e->have_r = e->airborne = 0;
    trt_att_products_q(f);
    f->ready = 1;
}

int trt_ekf_update(trt_ekf_t *e, trt_att_t *f, const float gyro[3], const float acc[3])
{
    int32_t t[3], aq[3];
    const int32_t *q = f->qi, *p = f->pq;
    int i;

    if (!trt_att_sample_ok(f, gyro, acc)) {
        if (f->dropped < 0xFFFF)
            f->dropped++;
        return -1;
    }
    if (!f->ready) {
        for (i = 0; i < 3; i++) {
            f->gsum[i] += gyro[i];
            f->asum[i] += acc[i];
        }
        if (++f->ncal >= f->ncal_target)
            calibrated(e, f, gyro);
        return 0;
    }
    for (i = 0; i < 3; i++) {
        /* bias-corrected rate (Q24 rad/s; the bias Q32 -> Q24 is a byte move), its half
         * rotation over the sample (Q24 x Q40 -> Q32), the accelerometer minus its bias (Q22),
         * summed for the velocity */
        e->wq[i] = trt_f2q(gyro[i], 24) - trt_asr8(e->bg[i]);
        f->wc[i] = trt_q2f(e->wq[i], 24);
        t[i] = mulq(e->wq[i], e->hdtq);
        aq[i] = trt_f2q(acc[i], 22) - e->ba[i];
        e->as[i] += aq[i];
    }
    /* the actuator model toward the command sent, every sample */
    for (i = 0; i < 3; i++) {
        int32_t fc = trt_asl8(clip32(e->cmd[i], 0, e->fmax)) << 4;             /* Q28 */
        int32_t ac = trt_asl8(clip32(e->cmd[i + 3], -e->tilt, e->tilt)) << 6; /* Q30 */
        e->f[i] += mulq(fc - e->f[i], e->alpha);
        e->a[i] += clip32(ac - e->a[i], -e->step, e->step);
    }
    if (e->phase == 0) {
        /* the velocity over the last three samples, then the innovation of this one */
        int32_t c00, c01, c02, c10, c11, c12, xy, wz, xx, zz;
        xy = mulq(q[1], q[2]);
        wz = mulq(q[0], q[3]);
        xx = mulq(q[1], q[1]);
        zz = mulq(q[3], q[3]);
        /* rows 0 and 1 of C: C / 2 from the Q28 products (y^2 = (x^2 + y^2) - x^2), that is
         * C in Q27, times 4 -> Q29 */
        c00 = (1L << 27) - p[4] + xx - zz;
        c01 = xy - wz;
        c02 = p[0] + p[1];
        c10 = xy + wz;
        c11 = (1L << 27) - xx - zz;
        c12 = p[2] - p[3];
        c00 <<= 2;
        c01 <<= 2;
        c02 <<= 2;
        c10 <<= 2;
        c11 <<= 2;
        c12 <<= 2;
        /* (C sum a)_xy dt: Q29 x Q22 -> Q19 m/s^2, x Q39 s -> Q26 m/s */
        e->v[0] += mulq(mulq(c00, e->as[0]) + mulq(c01, e->as[1]) + mulq(c02, e->as[2]), e->dtq);
        e->v[1] += mulq(mulq(c10, e->as[0]) + mulq(c11, e->as[1]) + mulq(c12, e->as[2]), e->dtq);
        e->as[0] = e->as[1] = e->as[2] = 0;
        e->have_r = e->airborne;
        if (e->airborne) {
            /* drag G (C^T v)_xy: v_b Q23 m/s, G Q29 1/s -> Q20 m/s^2 -> Q22 */
            int32_t vb0 = mulq(c00, e->v[0]) + mulq(c10, e->v[1]);
            int32_t vb1 = mulq(c01, e->v[0]) + mulq(c11, e->v[1]);
            e->r[0] = aq[0] - e->ht[0] - (mulq(e->gd, vb0) << 2);
            e->r[1] = aq[1] - e->ht[1] - (mulq(e->gd, vb1) << 2);
            for (i = 0; i < 2; i++) {
                if (e->r[i] > e->gate[i] || e->r[i] < -e->gate[i]) {
                    e->r[i] = 0;
                    if (e->gated < 0xFFFF)
                        e->gated++;
                }
                e->r[i] = trt_asl8(e->r[i]); /* Q30 (|r| <= gate < 2 m/s^2) */
            }
        } else {
            e->v[0] = e->v[1] = 0; /* on the ground: at rest */
        }
        e->phase = 1;
    } else if (e->phase == 1) {
        /* the correction, per axis: r_x -> pitch, v_x, b_y; r_y -> roll, v_y, b_x */
        if (e->have_r) {
            int32_t rx = e->r[0], ry = e->r[1];
            t[0] += mulq(ry, e->kq[0]); /* half rotation (Q32) */
            t[1] += mulq(rx, e->kq[1]);
            e->v[0] += mulq(rx, e->kq[2]);
            e->v[1] += mulq(ry, e->kq[3]);
            e->bg[0] += mulq(ry, e->kq[4]);
            e->bg[1] += mulq(rx, e->kq[5]);
        }
        e->phase = 2;
    } else {
        /* the thrust model: airborne, the rotors' specific force (Q22), the drag factor G */
        int32_t s[3], tot = (e->f[0] >> 2) + (e->f[1] >> 2) + (e->f[2] >> 2); /* Q26 N */
        e->airborne = tot >= e->ground;
        for (i = 0; i < 3; i++) {
            int32_t a = e->a[i], a2 = mulq(a, a);           /* Q28 */
            s[i] = a - (mulq(mulq(a2, a), SIXTH_Q32) << 4); /* a - a^3/6, Q30 */
        }
        /* Q28 N x Q30 -> Q26 N, x kf (Q28) -> Q22 m/s^2 */
        e->ht[0] = mulq(mulq(e->f[0], s[0]) + mulq(e->f[1], s[1]), e->kf);
        e->ht[1] = -mulq(mulq(e->f[2], s[2]), e->kf);
        e->gd = -mulq(tot, e->ck); /* Q29 */
        e->phase = 0;
    }
    trt_att_step_q(f, t);
    return 0;
}
#else
/* the float build keeps the complementary filter (EST=comp); nothing of the EKF here */
typedef int trt_ekf_unused_t;
#endif
