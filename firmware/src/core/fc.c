/*
 * fc.c - one loop of the flight controller: estimator, setpoint, state machine, LQR, outputs.
 *
 * LQR=fixed (TRT_LQR_FIXED, the AVR default): the estimator (float) hands its state over in the
 * controller's Q formats (phi, theta, psi Q13 rad; p, q, r Q11 rad/s; the quantisation is
 * counted in the estimator stage), and the control step is integer only: setpoint from the
 * pulse widths (recomputed when a frame arrives), state machine, LQR, eq. 2.2 table and eq. 2.3.
 * out->u (float N, rad) is filled by trt_fc_out_float() from out->uq, which the HIL reply and
 * the host tests call; the flight path needs only the counts.
 * LQR=float: the same steps in float (the reference for the fixed build).
 * The estimator: EST=ekf (TRT_EST_EKF, the default with LQR=fixed) the thrust-drag EKF with its
 * steady-state gain (ekf.c), fed with the outputs of the loop before; EST=comp the
 * complementary filter (att.c, QuatCalc; the float build's only one).
 */
#include <math.h>
#include <stddef.h>

#include "trt_core.h"
#include "trt_fixmath.h"

#if defined(TRT_EST_EKF) && !defined(TRT_LQR_FIXED)
#error "EST=ekf needs LQR=fixed (the EKF runs on the integer attitude of the fixed build)"
#endif

#define LANDED_ACC 0.02f /* fraction of g */
#define LANDED_GYRO 0.1f /* rad/s */

static void sp_from_us(trt_fc_t *fc)
{
#ifdef TRT_LQR_FIXED
    trt_spq_from_rc_us(&fc->rcq, fc->rc_us, &fc->spq);
    {
        int32_t t = fc->spq.thrust; /* << 10 as two doublings and a byte move */
        t += t;
        t += t;
        fc->thrust_q24 = trt_asl8(t);
    }
#else
    float rc[6];
    trt_rc_normalise(fc->rc_us, rc);
    trt_sp_from_rc(&fc->cfg, rc, &fc->sp);
    fc->thrust_q24 = (int32_t)(fc->sp.thrust * 16777216.0f);
#endif
}

void trt_fc_init(trt_fc_t *fc, const trt_cfg_t *cfg)
{
    int i;
    if (cfg)
        fc->cfg = *cfg;
    else
        trt_cfg_default(&fc->cfg);
    trt_att_init(&fc->att, &fc->cfg);
#ifdef TRT_EST_EKF
    trt_ekf_init(&fc->ekf, &fc->cfg);
#endif
    trt_lqr_init(&fc->lqr, &fc->cfg);
    trt_fsm_init(&fc->fsm, &fc->cfg);
    trt_rcq_init(&fc->rcq, &fc->cfg);
    trt_outq_init(&fc->outq, &fc->cfg);
    for (i = 0; i < 6; i++) {
        fc->rc_us[i] = 1500;
        fc->xq[i] = 0;
    }
    fc->rc_us[2] = 1000;
    for (i = 0; i < 3; i++) {
        fc->euler[i] = 0.0f;
        fc->pqr[i] = 0.0f;
    }
    fc->a2 = 0.0f;
    fc->a2_lo = (1.0f - LANDED_ACC) * (1.0f - LANDED_ACC) * fc->cfg.g * fc->cfg.g;
    fc->a2_hi = (1.0f + LANDED_ACC) * (1.0f + LANDED_ACC) * fc->cfg.g * fc->cfg.g;
    sp_from_us(fc);
    fc->prev_state = TRT_DISARMED;
    fc->yaw_stale = 0;
}

void trt_fc_cfg_changed(trt_fc_t *fc)
{
    trt_fc_cfg_update(fc, TRT_CFG_LQR | TRT_CFG_RC | TRT_CFG_ATT);
}

void trt_fc_cfg_update(trt_fc_t *fc, uint8_t what)
{
    if (what & TRT_CFG_ATT)
        fc->att.acc_gain = fc->cfg.acc_gain;
    if (what & TRT_CFG_LQR)
        trt_lqr_set_gains(&fc->lqr, &fc->cfg);
    if (what & TRT_CFG_RC) {
        trt_rcq_init(&fc->rcq, &fc->cfg);
        sp_from_us(fc);
    }
}

uint32_t trt_fc_sizeof(void)
{
    return (uint32_t)sizeof(trt_fc_t);
}

/* round(v 2^fbits) (half away from zero) saturated to +-32767, straight from the IEEE-754
 * bits: the 24-bit mantissa shifted by the exponent (~100 cycles instead of a soft-float
 * multiply plus lrintf, ~500). |v| 2^fbits < 0.5 gives 0; inf/NaN bits saturate by sign. */
#ifdef TRT_EST_EKF
__attribute__((unused))
#endif
static int16_t qsat(float v, uint8_t fbits)
{
    union {
        float f;
        uint32_t u;
        uint8_t b[4]; /* little-endian */
    } b;
    int16_t e;
    uint32_t m;
    int16_t r;
    uint8_t neg;
    b.f = v;
    neg = b.b[3] & 0x80;
    /* exponent from the two top bytes (no 32-bit shift by 23, a bit loop at -Os) */
    e = (int16_t)(uint8_t)((uint8_t)(b.b[3] << 1) | (b.b[2] >> 7)) - 127 + fbits;
    if (e < -1)
        return 0;
    if (e >= 15)
        return neg ? -32767 : 32767;
    b.b[3] = 0;
    b.b[2] |= 0x80;
    m = b.u;                                           /* 1.m in Q23 */
    m = (uint32_t)trt_asr32((int32_t)m, (uint8_t)(22 - e)); /* Q1 (0 <= 22 - e <= 23) */
    m = (m + 1) >> 1;                                  /* rounded */
    r = m > 32767 ? 32767 : (int16_t)m;
    return neg ? (int16_t)-r : r;
}

#ifdef TRT_LQR_FIXED
/* v 2^-13 (exact) */
static float q13f(int16_t v)
{
    return trt_q2f(v, 13);
}
#endif

int trt_fc_estimate(trt_fc_t *fc, const trt_fc_in_t *in)
{
    int i;
    if (!in->imu_new)
        return 1;
#ifdef TRT_EST_EKF
    if (trt_ekf_update(&fc->ekf, &fc->att, in->gyro, in->acc) != 0)
        return -1;
#else
    if (trt_att_update(&fc->att, in->gyro, in->acc) != 0)
        return -1;
#endif /* rejected sample: the filter keeps its state, the caller no step */
    if (!fc->att.ready)
        return 0;
    /* phi, theta only: the law does not use psi (yaw is rate-commanded through e_psi), so
     * psi is computed on demand for telemetry (trt_fc_yaw) */
#ifdef TRT_LQR_FIXED
    /* integer atan2 / asin straight to the law's Q13 (att.c trt_att_tilt_q); the float angles
     * (telemetry, trt_fc_out_t) are the same Q13 values */
    trt_att_tilt_q(&fc->att, fc->xq);
    fc->euler[0] = q13f(fc->xq[0]);
    fc->euler[1] = q13f(fc->xq[1]);
#else
    trt_att_tilt(&fc->att, fc->euler);
#endif
    fc->yaw_stale = 1;
#ifdef TRT_EST_EKF
    /* |a|^2 only where it is used (landed(), in FAILSAFE); the law's rates Q24 -> Q11 */
    if (fc->fsm.state == TRT_FAILSAFE)
        fc->a2 = in->acc[0] * in->acc[0] + in->acc[1] * in->acc[1] + in->acc[2] * in->acc[2];
    for (i = 0; i < 3; i++) {
        int32_t w = trt_rshr32(fc->ekf.wq[i], 13);
        fc->pqr[i] = fc->att.wc[i];
        fc->xq[i + 3] = w > 32767 ? 32767 : (w < -32767 ? -32767 : (int16_t)w);
    }
#else
    fc->a2 = fc->att.a2;
    for (i = 0; i < 3; i++) {
        fc->pqr[i] = fc->att.wc[i];
#ifdef TRT_LQR_FIXED
        fc->xq[i + 3] = qsat(fc->pqr[i], 11);
#endif
    }
#endif
    return 0;
}

/* psi (telemetry only) in integers: q in Q15 (qsat), wz - xy and 1/2 - (y^2 + z^2) exact in
 * Q30 from those, trt_atan2_q29, then float (~1.9k cycles instead of ~3.7k of soft float).
 * The Q15 rounding of q (2^-16 per component) moves the two arguments by at most 2^-15 and
 * 2^-14.5, so |error| <= 1.5e-5 + 7.6e-5 / |(x, y)| rad with |(x, y)| = cos(theta) / 2
 * (1.8e-4 rad level; tests/firmware/test_accuracy.py) */
#ifdef TRT_LQR_FIXED
static int16_t q30_q15(int32_t v)
{
    v = trt_rshr32(v, 15);
    return v > 32767 ? 32767 : (v < -32767 ? -32767 : (int16_t)v);
}
#endif

static float q29f(int32_t v)
{
    return trt_q2f(v, 29); /* v 2^-29 */
}

float trt_att_yaw_q(const trt_att_t *f)
{
#ifdef TRT_LQR_FIXED
    /* the integer filter state (Q30) rounded to Q15 */
    int16_t w = q30_q15(f->qi[0]), x = q30_q15(f->qi[1]);
    int16_t y = q30_q15(f->qi[2]), z = q30_q15(f->qi[3]);
#else
    int16_t w = qsat(f->q[0], 15), x = qsat(f->q[1], 15);
    int16_t y = qsat(f->q[2], 15), z = qsat(f->q[3], 15);
#endif
    int32_t num = trt_mac16(trt_mac16(0, w, z), (int16_t)-x, y);
    int32_t den = (1L << 29) - trt_mac16(trt_mac16(0, y, y), z, z);
    return q29f(trt_atan2_q29(num, den));
}

/* ---- MAVLink attitude (ATTITUDE telemetry: FRD body, NED world, ZYX Euler) ----------------------
 * With R = M C F (trt_core.h) the angles need the third row of C (the world 'up' seen in the
 * body, the same products as the tilt angles, with the signs of the w terms flipped) and the
 * first column of C (the body x axis in the world) for the heading. */
void trt_att_mavlink(const trt_att_t *f, float rpy[3])
{
#ifdef TRT_LQR_FIXED
    /* the filter's Q28 products: up = (2 (xz - wy), 2 (yz + wx), 1 - 2 (x^2 + y^2)) */
    int32_t s = f->pq[0] - f->pq[1]; /* xz - wy, |.| <= 1/2: 2 (xz - wy) in Q30 = s * 8 */
    int32_t half = 1L << 27;
    int16_t w = q30_q15(f->qi[0]), x = q30_q15(f->qi[1]);
    int16_t y = q30_q15(f->qi[2]), z = q30_q15(f->qi[3]);
    s = s > half ? (1L << 30) : (s < -half ? -(1L << 30) : s * 8);
    rpy[0] = q29f(trt_atan2_q29(f->pq[2] + f->pq[3], half - f->pq[4]));
    rpy[1] = q29f(trt_asin_q29(s));
    /* heading: atan2(1/2 - (y^2 + z^2), xy + wz), both in Q30 from q in Q15 */
    rpy[2] = q29f(trt_atan2_q29((1L << 29) - trt_mac16(trt_mac16(0, y, y), z, z),
                                trt_mac16(trt_mac16(0, x, y), w, z)));
#else
    float w = f->q[0], x = f->q[1], y = f->q[2], z = f->q[3];
    float s = 2.0f * (f->pxz - f->pwy);
    rpy[0] = trt_atan2_fast(f->pyz + f->pwx, 0.5f - f->pxy2);
    rpy[1] = trt_asin_fast(s > 1.0f ? 1.0f : (s < -1.0f ? -1.0f : s));
    rpy[2] = trt_atan2_fast(0.5f - (y * y + z * z), x * y + w * z);
#endif
}

float trt_fc_yaw(trt_fc_t *fc)
{
    if (fc->yaw_stale) {
#ifdef TRT_LQR_FIXED
        fc->euler[2] = trt_att_yaw_q(&fc->att);
#else
        fc->euler[2] = trt_att_yaw(&fc->att);
#endif
        fc->yaw_stale = 0;
    }
    return fc->euler[2];
}

/* out of line: inlined, its float compares made fsm_step save 16 registers every loop */
static __attribute__((noinline)) uint8_t landed(const trt_fc_t *fc)
{
    /* | |a| - g | < 0.02 g  <=>  ((1 - 0.02) g)^2 < |a|^2 < ((1 + 0.02) g)^2; |w| < 0.1 rad/s */
    if (!(fc->a2 > fc->a2_lo && fc->a2 < fc->a2_hi))
        return 0;
#ifdef TRT_LQR_FIXED
    {
        const int16_t *w = fc->xq + 3; /* Q11: |w|^2 in Q22, 0.1^2 = 41943 */
        int32_t w2 = (int32_t)w[0] * w[0] + (int32_t)w[1] * w[1] + (int32_t)w[2] * w[2];
        return w2 < (int32_t)(LANDED_GYRO * LANDED_GYRO * 4194304.0f);
    }
#else
    return fc->pqr[0] * fc->pqr[0] + fc->pqr[1] * fc->pqr[1] + fc->pqr[2] * fc->pqr[2] <
           LANDED_GYRO * LANDED_GYRO;
#endif
}

static inline __attribute__((always_inline)) int32_t fsm_step(trt_fc_t *fc, const trt_fc_in_t *in,
                                                                trt_fc_out_t *out)
{
    trt_fsm_in_t fi;
    int32_t thrust;
    int i;

    if (in->rc_new) {
        for (i = 0; i < 6; i++)
            fc->rc_us[i] = in->rc_us[i];
        sp_from_us(fc);
    }
    fi.rc_new = in->rc_new;
    fi.arm_cmd = in->arm_cmd;
    fi.att_ready = fc->att.ready;
    fi.throttle_low = fc->rc_us[2] < 1050; /* throttle < 5 % */
    fi.yaw_right = fc->rc_us[3] > 1950;    /* yaw > +90 % */
    fi.yaw_left = fc->rc_us[3] < 1050;     /* yaw < -90 % */
    /* no landed detection on a stale sample (sensors lost): only fs_max_s disarms then */
    fi.landed = fc->fsm.state == TRT_FAILSAFE && !in->sensor_lost ? landed(fc) : 0;
    fi.sensor_lost = in->sensor_lost;
    thrust = fc->thrust_q24;
    out->state = trt_fsm_update(&fc->fsm, &fi, &thrust);
    return thrust;
}

static void outputs_off(trt_fc_t *fc, trt_fc_out_t *out)
{
    int i;
    trt_lqr_reset(&fc->lqr);
    for (i = 0; i < 3; i++) {
        out->u[i] = 0.0f;
        out->u[i + 3] = 0.0f;
        out->uq[i] = 0;
        out->uq[i + 3] = 0;
        out->esc[i] = 0;
        out->servo[i] = TRT_PULSE_COUNTS / 2;
    }
}

/* FAILSAFE without sensors: u = u0 with the thrust scale on F (level tilts, slow descent) */
static void outputs_open_loop(trt_fc_t *fc, int32_t thrust_q24, trt_fc_out_t *out)
{
    int i;
#ifdef TRT_LQR_FIXED
    int16_t t = (int16_t)((thrust_q24 + 512) >> 10); /* Q14 */
    for (i = 0; i < 3; i++) {
        int32_t f = (int32_t)(((int64_t)fc->lqr.u0q[i] * t) >> 14);
        out->uq[i] = f < 0 ? 0 : (f > fc->lqr.fmax_q ? fc->lqr.fmax_q : f);
        out->uq[i + 3] = fc->lqr.u0q[i + 3];
    }
    trt_outputs_q(&fc->outq, out->uq, out->esc, out->servo);
#else
    float t = (float)thrust_q24 * (1.0f / 16777216.0f);
    for (i = 0; i < 3; i++) {
        float f = fc->cfg.u0[i] * t;
        out->u[i] = f < 0.0f ? 0.0f : (f > fc->cfg.thrust_max ? fc->cfg.thrust_max : f);
        out->u[i + 3] = fc->cfg.u0[i + 3];
        out->esc[i] = trt_pe_counts(&fc->cfg, out->u[i]);
        out->servo[i] = trt_servo_counts(&fc->cfg, i, out->u[i + 3]);
    }
#endif
}

void trt_fc_tick(trt_fc_t *fc, const trt_fc_in_t *in, trt_fc_out_t *out)
{
    int32_t thrust = fsm_step(fc, in, out);
    if (out->state == TRT_DISARMED)
        outputs_off(fc, out);
    else if (out->state == TRT_FAILSAFE && in->sensor_lost)
        outputs_open_loop(fc, thrust, out);
    else {
        fc->prev_state = out->state;
        return; /* the outputs in effect stay, and so does the EKF's command */
    }
#ifdef TRT_EST_EKF
    trt_ekf_command(&fc->ekf, out->uq);
#endif
    fc->prev_state = out->state;
}

uint8_t trt_fc_arm_blockers(const trt_fc_t *fc, uint8_t sensor_lost)
{
    trt_fsm_in_t fi;
    fi.rc_new = 0;
    fi.arm_cmd = 0;
    fi.att_ready = fc->att.ready;
    fi.throttle_low = fc->rc_us[2] < 1050;
    fi.yaw_right = fi.yaw_left = 0;
    fi.landed = 0;
    fi.sensor_lost = sensor_lost;
    return trt_fsm_arm_blockers(&fc->fsm, &fi);
}

void trt_fc_attitude_mavlink(const trt_fc_t *fc, float att[6])
{
    trt_att_mavlink(&fc->att, att);
    att[3] = fc->pqr[0]; /* FLU -> FRD body rates */
    att[4] = -fc->pqr[1];
    att[5] = -fc->pqr[2];
}

void trt_fc_control(trt_fc_t *fc, const trt_fc_in_t *in, trt_fc_out_t *out)
{
    int32_t thrust = fsm_step(fc, in, out);
    int i;

    if (out->state != TRT_DISARMED) {
        if (fc->prev_state == TRT_DISARMED)
            trt_lqr_reset(&fc->lqr);
#ifdef TRT_LQR_FIXED
        {
            trt_spq_t fs, *sp = &fc->spq;
            if (out->state == TRT_FAILSAFE) { /* level, no feed-forward, ramped thrust */
                fs.roll = fs.pitch = fs.yaw_rate = 0;
                fs.forward = fs.sideways = 0;
                fs.thrust = (int16_t)((thrust + 512) >> 10);
                sp = &fs;
            }
            trt_lqr_update_q(&fc->lqr, fc->xq, sp, out->uq);
            trt_outputs_q(&fc->outq, out->uq, out->esc, out->servo);
        }
#else
        {
            trt_sp_t fs, *sp = &fc->sp;
            float x[6];
            if (out->state == TRT_FAILSAFE) {
                fs.roll = fs.pitch = fs.yaw_rate = fs.forward = fs.sideways = 0.0f;
                fs.thrust = (float)thrust * (1.0f / 16777216.0f);
                sp = &fs;
            }
            for (i = 0; i < 3; i++) {
                x[i] = fc->euler[i];
                x[i + 3] = fc->pqr[i];
            }
            trt_lqr_update(&fc->lqr, &fc->cfg, x, sp, out->u);
            for (i = 0; i < 3; i++) {
                out->esc[i] = trt_pe_counts(&fc->cfg, out->u[i]);
                out->servo[i] = trt_servo_counts(&fc->cfg, i, out->u[i + 3]);
            }
        }
#endif
    } else {
        outputs_off(fc, out);
    }
    out->sat = fc->lqr.sat;
    for (i = 0; i < 3; i++) {
        out->euler[i] = fc->euler[i];
        out->pqr[i] = fc->pqr[i];
    }
    fc->prev_state = out->state;
}

void trt_fc_sent(trt_fc_t *fc, const trt_fc_out_t *out)
{
#ifdef TRT_EST_EKF
    trt_ekf_command(&fc->ekf, out->uq); /* the actuator model's input at the next sample */
#else
    (void)fc;
    (void)out;
#endif
}

void trt_fc_out_float(trt_fc_out_t *out)
{
#ifdef TRT_LQR_FIXED
    int i;
    for (i = 0; i < TRT_CORE_NU; i++) {
        /* uq * 2^-16: int -> float, then 16 off the exponent (exact, no soft-float multiply) */
        union {
            float f;
            uint32_t u;
        } b;
        b.f = (float)out->uq[i];
        if (b.u & 0x7F800000UL)
            b.u -= 16UL << 23;
        out->u[i] = b.f;
    }
#else
    (void)out;
#endif
}

void trt_fc_step(trt_fc_t *fc, const trt_fc_in_t *in, trt_fc_out_t *out)
{
    trt_fc_estimate(fc, in);
    trt_fc_control(fc, in, out);
    trt_fc_sent(fc, out);
    trt_fc_out_float(out);
    out->euler[2] = trt_fc_yaw(fc);
}
