/*
 * att.c - quaternion complementary attitude filter (the thesis firmware's QuatCalc).
 * Same equations as trt_control/estimator.py 'complementary' (float32 in the float build; in the
 * fixed build (TRT_LQR_FIXED) the quaternion update is integer, q in Q30, see trt_att_update):
 *
 *   sample dropped (nothing changes) if any component is NaN/inf, |w_i| > gyro_range or
 *   |a_i| > acc_range.
 *   calibration: the first N valid samples are averaged: bias = mean(w), a_m = mean(a);
 *                phi0 = atan2(a_y, sqrt(a_x^2 + a_z^2)), theta0 = atan2(-a_x, a_z), psi0 = 0,
 *                q = qx(phi0) (x) qy(theta0). No estimate during calibration.
 *   then per sample (dt = 1 / loop rate, k = acc_gain):
 *     w_c = w - bias
 *     v_p = [2(xz - wy), 2(yz + wx), 1 - 2(x^2 + y^2)]     predicted 'up' in body (C^T e_z)
 *     n = |a|;  e = (a / n) x v_p if 0.5 g <= n <= 1.5 g else 0
 *     th = w_c dt + k e                                     rotation vector (rad)
 *     q = q + 0.5 q (x) [0, th];  q = q / |q|
 *
 * Cost on the AVR (soft float, ~180 cycles per multiply, ~140 per add, ~520 per divide or
 * sqrt): the constants are folded (th / 2 = w_c dt/2 + (k/n) (a x v_p/2), the gate compares
 * |a|^2), and q / |q| uses one Newton step 1/sqrt(s) ~ (3 - s) / 2, s = |q|^2 = 1 + |th|^2/4
 * (q was unit before the step): relative error 3 (s-1)^2 / 8 <= 4.4e-6 at the 2000 deg/s gyro
 * limit, < 1e-10 below 3 rad/s, and it does not accumulate (every step pulls |q| back to 1).
 * Euler angles use polynomial atan2 / asin (trt_atan2_fast, trt_asin_fast; errors in trt_core.h
 * and tests/firmware/test_accuracy.py) instead of avr-libc's atan2f/asinf (~2,900 cycles each).
 */
#include <math.h>

#include "trt_core.h"
#include "trt_fixmath.h"

#define PI_F 3.14159265f
#define PI_2_F 1.57079633f

static void products(trt_att_t *f)
{
    float w = f->q[0], x = f->q[1], y = f->q[2], z = f->q[3];
    f->pxz = x * z;
    f->pwy = w * y;
    f->pyz = y * z;
    f->pwx = w * x;
    f->pxy2 = x * x + y * y;
}

/* round(v 2^fb) from the bits of v, |v| 2^fb < 2^31 (larger: saturated; NaN: 0). Byte
 * access to the IEEE-754 fields (no 32-bit shifts by 23) */
int32_t trt_f2q(float v, uint8_t fb)
{
    union {
        float f;
        uint32_t u;
        uint8_t b[4]; /* little-endian */
    } b;
    int8_t sh;
    int32_t m;
    uint8_t ex, neg;
    int16_t e2;
    b.f = v;
    ex = (uint8_t)((uint8_t)(b.b[3] << 1) | (b.b[2] >> 7));
    e2 = (int16_t)ex - 127 + fb; /* |v| 2^fb in [2^e2, 2^(e2 + 1)) */
    if (e2 < -1)
        return 0;
    if (ex == 255 && (b.u & 0x7FFFFFUL))
        return 0; /* NaN */
    neg = b.b[3] & 0x80;
    if (e2 >= 31)
        return neg ? -0x7FFFFFFFL : 0x7FFFFFFFL;
    b.b[3] = 0;
    b.b[2] |= 0x80;
    m = (int32_t)b.u;        /* 1.m in Q23 */
    sh = (int8_t)(e2 - 23);  /* Q23 -> Q(fb) */
    if (sh >= 0) {
        while (sh--)
            m <<= 1;
    } else {
        m = trt_rshr32(m, (uint8_t)-sh);
    }
    return neg ? -m : m;
}

#define f2q trt_f2q
#define f2q30(v) f2q((v), 30)

#ifdef TRT_LQR_FIXED
#define mulq trt_mulq

/* products of the integer q (Q30) in Q28: xz, wy, yz, wx, x^2 + y^2 */
void trt_att_products_q(trt_att_t *f)
{
    const int32_t *q = f->qi;
    f->pq[0] = mulq(q[1], q[3]);
    f->pq[1] = mulq(q[0], q[2]);
    f->pq[2] = mulq(q[2], q[3]);
    f->pq[3] = mulq(q[0], q[1]);
    f->pq[4] = mulq(q[1], q[1]) + mulq(q[2], q[2]);
}

/* q <- (q + q (x) [0, t]) normalised (one Newton step), t the half rotation vector in Q32;
 * then the products. The integer step of trt_att_update, also the EKF's (ekf.c) */
void trt_att_step_q(trt_att_t *f, const int32_t t[3])
{
    int32_t n[4], d;
    const int32_t *q = f->qi;
    int i;
    n[0] = q[0] - mulq(q[1], t[0]) - mulq(q[2], t[1]) - mulq(q[3], t[2]);
    n[1] = q[1] + mulq(q[0], t[0]) + mulq(q[2], t[2]) - mulq(q[3], t[1]);
    n[2] = q[2] + mulq(q[0], t[1]) - mulq(q[1], t[2]) + mulq(q[3], t[0]);
    n[3] = q[3] + mulq(q[0], t[2]) + mulq(q[1], t[1]) - mulq(q[2], t[0]);
    /* |n|^2 - 1 in Q28; one Newton step 1/sqrt(s) ~ 1 - (s - 1)/2 as in the float path */
    d = mulq(n[0], n[0]) + mulq(n[1], n[1]) + mulq(n[2], n[2]) + mulq(n[3], n[3]) -
        (1L << 28);
    if (d > -2684355L && d < 2684355L) { /* |s - 1| < 0.01 */
        d *= 8;                           /* (s - 1) / 2 in Q32 */
        for (i = 0; i < 4; i++)
            f->qi[i] = n[i] - mulq(n[i], d);
    } else { /* never after a unit start; kept for robustness (float) */
        float sc = 1.0f / sqrtf(ldexpf((float)d, -28) + 1.0f);
        for (i = 0; i < 4; i++)
            f->qi[i] = f2q(ldexpf((float)n[i], -30) * sc, 30);
    }
    trt_att_products_q(f);
}

/* the float q and products from the integer state (read-outs, not per step) */
static void floats_from_q(trt_att_t *f)
{
    int i;
    for (i = 0; i < 4; i++)
        f->q[i] = ldexpf((float)f->qi[i], -30);
    products(f);
}
#endif

void trt_att_init(trt_att_t *f, const trt_cfg_t *cfg)
{
    int i;
    for (i = 0; i < 3; i++) {
        f->bias[i] = 0.0f;
        f->gsum[i] = 0.0f;
        f->asum[i] = 0.0f;
        f->wc[i] = 0.0f;
    }
    f->q[0] = 1.0f;
    f->q[1] = f->q[2] = f->q[3] = 0.0f;
    f->ncal = 0;
    f->ncal_target = cfg->gyro_cal_samples >= 1.0f ? (uint16_t)cfg->gyro_cal_samples : 1;
    f->dt = 1.0f / cfg->loop_hz;
    f->hdt = 0.5f * f->dt;
    f->acc_gain = cfg->acc_gain;
    f->g = cfg->g;
    f->a2_lo = 0.25f * cfg->g * cfg->g;
    f->a2_hi = 2.25f * cfg->g * cfg->g;
    f->a2 = 0.0f;
    f->gyro_range = cfg->gyro_range;
    f->acc_range = cfg->acc_range;
    f->dropped = 0;
    f->ready = 0;
    f->acc_used = 0;
    products(f);
    f->qi[0] = 1L << 30;
    f->qi[1] = f->qi[2] = f->qi[3] = 0;
    for (i = 0; i < 5; i++)
        f->pq[i] = 0;
}

/* atan(r) / r on [0, 1] as a polynomial in r^2 (least-squares minimax fit, degree 11):
 * max |atan error| 1.66e-6 rad. */
#define AT0 0.999977219f
#define AT1 -0.332622825f
#define AT2 0.19354035f
#define AT3 -0.116426404f
#define AT4 0.0526472571f
#define AT5 -0.0117190961f

float trt_atan2_fast(float y, float x)
{
    float ax = fabsf(x), ay = fabsf(y), r, r2, p;
    uint8_t swap = ay > ax;
    if (swap)
        r = ax / ay;
    else if (ax > 0.0f)
        r = ay / ax;
    else
        return 0.0f; /* atan2(0, 0) */
    r2 = r * r;
    p = (((((AT5 * r2 + AT4) * r2 + AT3) * r2 + AT2) * r2 + AT1) * r2 + AT0) * r;
    if (swap)
        p = PI_2_F - p;
    if (x < 0.0f)
        p = PI_F - p;
    return y < 0.0f ? -p : p;
}

/* asin(x) / x on [0, 0.5] as a polynomial in x^2 (degree 9): max error 2.2e-8 rad; for
 * |x| > 0.5, asin(x) = pi/2 - 2 asin(sqrt((1 - x) / 2)) (error doubled: 4.3e-8 rad). */
#define AS0 1.00000046f
#define AS1 0.166631011f
#define AS2 0.0757618154f
#define AS3 0.0381369955f
#define AS4 0.0533216587f

static float asin_p(float x, float x2)
{
    return ((((AS4 * x2 + AS3) * x2 + AS2) * x2 + AS1) * x2 + AS0) * x;
}

float trt_asin_fast(float x)
{
    float a = fabsf(x), r;
    if (a > 1.0f)
        a = 1.0f;
    if (a <= 0.5f) {
        r = asin_p(a, a * a);
    } else {
        float s = 0.5f * (1.0f - a);
        r = PI_2_F - 2.0f * asin_p(sqrtf(s), s);
    }
    return x < 0.0f ? -r : r;
}

static void att_from_acc(trt_att_t *f, const float a[3])
{
#ifdef TRT_LQR_FIXED
    /* the same half angles without atan2f / sinf / cosf (the calibration-end step was the
     * longest estimator step, ~18k cycles): cos, sin of phi0 and theta0 from a, then
     * cos(h/2) = sqrt((1 + cos h) / 2), sin(h/2) = sin h / (2 cos(h/2)) (or the other way
     * round when cos h < 0, for theta0 up to pi) */
    float r = sqrtf(a[0] * a[0] + a[2] * a[2]);
    float n = sqrtf(r * r + a[1] * a[1]);
    float c1 = 1.0f, s1 = 0.0f, c2 = 1.0f, s2 = 0.0f, ch, sh;
    if (n > 0.0f) {
        ch = r / n; /* >= 0: |phi0| <= pi/2 */
        sh = a[1] / n;
        c1 = sqrtf(0.5f * (1.0f + ch));
        s1 = sh / (2.0f * c1);
    }
    if (r > 0.0f) {
        ch = a[2] / r;
        sh = -a[0] / r;
        if (ch >= 0.0f) {
            c2 = sqrtf(0.5f * (1.0f + ch));
            s2 = sh / (2.0f * c2);
        } else {
            s2 = sqrtf(0.5f * (1.0f - ch));
            if (sh < 0.0f)
                s2 = -s2;
            c2 = sh / (2.0f * s2);
        }
    }
#else
    float phi = atan2f(a[1], sqrtf(a[0] * a[0] + a[2] * a[2]));
    float theta = atan2f(-a[0], a[2]);
    float c1 = cosf(0.5f * phi), s1 = sinf(0.5f * phi);
    float c2 = cosf(0.5f * theta), s2 = sinf(0.5f * theta);
#endif
    f->q[0] = c1 * c2;
    f->q[1] = s1 * c2;
    f->q[2] = c1 * s2;
    f->q[3] = s1 * s2;
}

/* |x| <= r on the IEEE-754 bits: for r >= 0 the magnitude bits order like the values, and
 * NaN / inf have larger magnitude bits than any finite r, so they are rejected as before
 * (integer compares instead of soft-float compares, ~500 cycles less per sample) */
static uint32_t fbits(float x)
{
    union {
        float f;
        uint32_t u;
    } b;
    b.f = x;
    return b.u & 0x7FFFFFFFUL;
}

int trt_att_sample_ok(const trt_att_t *f, const float w[3], const float a[3])
{
    uint32_t gr = fbits(f->gyro_range), ar = fbits(f->acc_range);
    int i;
    for (i = 0; i < 3; i++) {
        if (fbits(w[i]) > gr || fbits(a[i]) > ar)
            return 0;
    }
    return 1;
}

int trt_att_update(trt_att_t *f, const float gyro[3], const float acc[3])
{
    float th[3], a2, n, qw, qx, qy, qz;
    int i;

    if (!trt_att_sample_ok(f, gyro, acc)) {
        if (f->dropped < 0xFFFF)
            f->dropped++;
        return -1;
    }
    a2 = acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2];
    f->a2 = a2;
    if (!f->ready) {
        for (i = 0; i < 3; i++) {
            f->gsum[i] += gyro[i];
            f->asum[i] += acc[i];
        }
        if (++f->ncal >= f->ncal_target) {
            float inv = 1.0f / (float)f->ncal;
            float am[3];
            for (i = 0; i < 3; i++) {
                f->bias[i] = f->gsum[i] * inv;
                am[i] = f->asum[i] * inv;
                f->wc[i] = gyro[i] - f->bias[i];
            }
            att_from_acc(f, am);
            products(f);
#ifdef TRT_LQR_FIXED
            for (i = 0; i < 4; i++)
                f->qi[i] = f2q(f->q[i], 30);
            trt_att_products_q(f);
#endif
            f->ready = 1;
        }
        return 0;
    }

#ifdef TRT_LQR_FIXED
    {
        /* integer update: the half rotation vector t in Q32 (|t| < 0.12 at the gyro limit),
         * q in Q30, every product a byte-aligned (a b) >> 32 (mulq) */
        int32_t t[3];
        const int32_t *p = f->pq;
        (void)qw;
        (void)qx;
        (void)qy;
        (void)qz;
        (void)th;
        for (i = 0; i < 3; i++) {
            f->wc[i] = gyro[i] - f->bias[i];
            t[i] = f2q(f->wc[i] * f->hdt, 32);
        }
        f->acc_used = 0;
        if (a2 >= f->a2_lo && a2 <= f->a2_hi) {
            float k = f->acc_gain / sqrtf(a2);
            /* k a in Q34 (|k a_i| <= acc_gain <= 0.1), v_p / 2 in Q28: e in Q30, << 2 = Q32 */
            int32_t ka0 = f2q(k * acc[0], 34), ka1 = f2q(k * acc[1], 34);
            int32_t ka2 = f2q(k * acc[2], 34);
            int32_t v0 = p[0] - p[1], v1 = p[2] + p[3], v2 = (1L << 27) - p[4];
            t[0] += (mulq(ka1, v2) - mulq(ka2, v1)) * 4;
            t[1] += (mulq(ka2, v0) - mulq(ka0, v2)) * 4;
            t[2] += (mulq(ka0, v1) - mulq(ka1, v0)) * 4;
            f->acc_used = 1;
        }
        trt_att_step_q(f, t);
        return 0;
    }
#endif
    qw = f->q[0];
    qx = f->q[1];
    qy = f->q[2];
    qz = f->q[3];
    for (i = 0; i < 3; i++) {
        f->wc[i] = gyro[i] - f->bias[i];
        th[i] = f->wc[i] * f->hdt; /* half rotation vector */
    }
    f->acc_used = 0;
    if (a2 >= f->a2_lo && a2 <= f->a2_hi) {
        float k = f->acc_gain / sqrtf(a2); /* (k / 2) / n times the 2 of v_p */
        float v0 = f->pxz - f->pwy; /* v_p / 2 (products of this q, from the last update) */
        float v1 = f->pyz + f->pwx;
        float v2 = 0.5f - f->pxy2;
        th[0] += k * (acc[1] * v2 - acc[2] * v1);
        th[1] += k * (acc[2] * v0 - acc[0] * v2);
        th[2] += k * (acc[0] * v1 - acc[1] * v0);
        f->acc_used = 1;
    }
    f->q[0] = qw - qx * th[0] - qy * th[1] - qz * th[2];
    f->q[1] = qx + qw * th[0] + qy * th[2] - qz * th[1];
    f->q[2] = qy + qw * th[1] - qx * th[2] + qz * th[0];
    f->q[3] = qz + qw * th[2] + qx * th[1] - qy * th[0];

    n = f->q[0] * f->q[0] + f->q[1] * f->q[1] + f->q[2] * f->q[2] + f->q[3] * f->q[3];
    if (n > 0.99f && n < 1.01f) {
        union {
            float f;
            uint32_t u;
        } h;
        h.f = n;
        h.u -= 1UL << 23;    /* 0.5 n exactly (n is normal here), no soft-float multiply */
        n = 1.5f - h.f;      /* one Newton step of 1/sqrt(n) from 1 */
    } else {
        n = 1.0f / sqrtf(n); /* never after a unit start; kept for robustness */
    }
    for (i = 0; i < 4; i++)
        f->q[i] *= n;
    products(f);
    return 0;
}

static void tilt_f(const trt_att_t *f, float e[2]);

void trt_att_tilt(const trt_att_t *f, float e[2])
{
#ifdef TRT_LQR_FIXED
    trt_att_t t = *f;
    floats_from_q(&t);
    tilt_f(&t, e);
#else
    tilt_f(f, e);
#endif
}

static void tilt_f(const trt_att_t *f, float e[2])
{
    /* atan2 is invariant to a common factor: the 2 of C12, C22 is left out. The products are
     * those of the current q (att.c products(), kept with q) */
    e[0] = trt_atan2_fast(f->pwx - f->pyz, 0.5f - f->pxy2);
    e[1] = trt_asin_fast(2.0f * (f->pxz + f->pwy));
}

float trt_att_yaw(const trt_att_t *f)
{
#ifdef TRT_LQR_FIXED
    trt_att_t t = *f;
    floats_from_q(&t);
    f = &t;
#endif
    float w = f->q[0], x = f->q[1], y = f->q[2], z = f->q[3];
    return trt_atan2_fast(w * z - x * y, 0.5f - (y * y + z * z));
}

void trt_att_euler(const trt_att_t *f, float e[3])
{
    trt_att_tilt(f, e);
    e[2] = trt_att_yaw(f);
}

/* ---- integer tilt angles (fixed build: what the Q13 control law gets) ---------------------------
 * The same angles as trt_att_tilt from the same float products of q, in integers (~1.8k cycles
 * instead of ~5k of soft float): each product is converted exactly (to 2^-31) to Q30 from its
 * IEEE-754 bits, then
 *   phi   = atan2(wx - yz, 1/2 - (x^2 + y^2))      (the common factor 2 left out)
 *   theta = asin(2 (xz + wy))
 * atan2: r = min/max of |y|, |x| by a 17-bit long division (r rounded to 2^-17), atan(r) by
 * the degree-11 polynomial of trt_atan2_fast with Q30 coefficients (Horner on r^2 in Q15,
 * trt_mul16), then the octant. asin: |s| <= 1/2 by the polynomial of trt_asin_fast on x = |s|
 * in Q17; above, pi/2 - 2 asin(sqrt((1 - |s|) / 2)) with an integer square root (Q17).
 * Error before the final rounding to Q13 (tests/firmware/test_accuracy.py derives and tests
 * it): atan2 <= 1.5e-5 rad, asin <= 3e-5 rad; with the rounding <= 0.5 LSB + that
 * (Q13 LSB 1.22e-4 rad). Angles in Q29 rad (pi < 2^31 / 2^29). */

#define Q30(v) ((int32_t)((v) * 1073741824.0 + ((v) < 0 ? -0.5 : 0.5)))
#define Q29(v) ((int32_t)((v) * 536870912.0 + ((v) < 0 ? -0.5 : 0.5)))

/* the high half of v (register moves; gcc would merge v >> 16 >> k into a bit loop) */
static inline __attribute__((always_inline)) uint16_t hi16(uint32_t v)
{
    union {
        uint32_t l;
        uint16_t h[2];
    } b;
    b.l = v;
    return b.h[1]; /* little-endian on both the AVR and the host */
}

/* x * P(x2): P by Horner with Q30 coefficients, x2 in Q15, x unsigned Q(16 + xs) (Q30 out) */
static inline __attribute__((always_inline)) int32_t poly_odd(const int32_t *c, uint8_t n,
                                                              int16_t x2, uint16_t x,
                                                              uint8_t xs)
{
    int32_t p = c[n - 1];
    int8_t i;
    for (i = (int8_t)n - 2; i >= 0; i--)
        p = c[i] + (trt_mul16(p, x2) << 1); /* Q30 * Q15 >> 16 = Q29 */
    p = trt_mul16u(p, x);                   /* Q(30 + xs) >> 16 ... */
    return p >> xs;                         /* ... = Q30 */
}

static const int32_t ATQ[6] = {Q30(0.999977219), Q30(-0.332622825), Q30(0.19354035),
                               Q30(-0.116426404), Q30(0.0526472571), Q30(-0.0117190961)};
static const int32_t ASQ[5] = {Q30(1.00000046), Q30(0.166631011), Q30(0.0757618154),
                               Q30(0.0381369955), Q30(0.0533216587)};

int32_t trt_atan2_q29(int32_t y, int32_t x)
{
    uint32_t ax = x < 0 ? (uint32_t)0 - (uint32_t)x : (uint32_t)x;
    uint32_t ay = y < 0 ? (uint32_t)0 - (uint32_t)y : (uint32_t)y;
    uint32_t num, den, rem;
    uint16_t r = 0, r2;
    uint8_t swap = ay > ax, i;
    int32_t a;
    num = swap ? ax : ay;
    den = swap ? ay : ax;
    if (den == 0)
        return 0; /* atan2(0, 0) */
    if (num == den) {
        a = Q29(0.785398163397448);
    } else {
        /* r = floor(num 2^16 / den) by long division (rem < den <= 2^31: rem << 1 fits),
         * then rounded with the next quotient bit; r < 1 (Q16) */
        rem = num;
        for (i = 0; i < 16; i++) {
            rem <<= 1;
            r <<= 1;
            if (rem >= den) {
                rem -= den;
                r |= 1;
            }
        }
        if ((rem << 1) >= den && r != 0xFFFF)
            r++;
        r2 = (hi16((uint32_t)r * r) + 1) >> 1; /* Q15: (r^2 + 2^16) >> 17 */
        a = poly_odd(ATQ, 6, (int16_t)r2, r, 0) >> 1; /* Q29 */
    }
    if (swap)
        a = Q29(1.5707963267949) - a;
    if (x < 0)
        a = Q29(3.14159265358979) - a;
    return y < 0 ? -a : a;
}

/* s in Q30, |s| <= 1 (clamped) */
int32_t trt_asin_q29(int32_t s)
{
    uint32_t a = s < 0 ? (uint32_t)0 - (uint32_t)s : (uint32_t)s;
    uint16_t x17;
    int32_t r;
    if (a > (1UL << 30))
        a = 1UL << 30;
    if (a <= (1UL << 29)) {
        /* x = |s| in Q17: (a + 2^12) >> 13, rounded; at 0.5 (65536) saturated to 65535 */
        x17 = a >= (1UL << 29) - (1UL << 12) ? 65535 : hi16((a + (1UL << 12)) << 3);
        r = poly_odd(ASQ, 5, (int16_t)((hi16((uint32_t)x17 * x17) + 4) >> 3), x17, 1) >>
            1; /* Q29 */
    } else {
        /* t = (1 - |s|) / 2 < 1/4 in Q34: (2^30 - a) << 3 < 2^32; sqrt(Q34) = Q17 < 2^16 */
        uint32_t t = ((1UL << 30) - a) << 3, root = 0, bit = 1UL << 30;
        /* integer square root, rounded: floor (bitwise), then + 1 if t - root^2 > root */
        while (bit > t)
            bit >>= 2;
        while (bit) {
            if (t >= root + bit) {
                t -= root + bit;
                root = (root >> 1) + bit;
            } else {
                root >>= 1;
            }
            bit >>= 2;
        }
        if (t > root)
            root++;
        x17 = root > 65535 ? 65535 : (uint16_t)root;
        r = poly_odd(ASQ, 5, (int16_t)((hi16((uint32_t)x17 * x17) + 4) >> 3), x17, 1);
        r = Q29(1.5707963267949) - r; /* 2 asin(x) in Q29 = asin(x) in Q30 */
    }
    return s < 0 ? -r : r;
}

void trt_att_tilt_q(const trt_att_t *f, int16_t xq[2])
{
#ifdef TRT_LQR_FIXED
    /* the filter's own integer products (Q28, no conversion) */
    int32_t pwx = f->pq[3], pyz = f->pq[2], pxy2 = f->pq[4];
    int32_t s = f->pq[0] + f->pq[1]; /* |xz + wy| <= 1/2: 2 (xz + wy) in Q30 = s * 8 */
    int32_t half = 1L << 27;
    s = s > (1L << 27) ? (1L << 30) : (s < -(1L << 27) ? -(1L << 30) : s * 8);
#else
    int32_t pwx = f2q30(f->pwx), pyz = f2q30(f->pyz), pxy2 = f2q30(f->pxy2);
    int32_t s = f2q30(f->pxz) + f2q30(f->pwy); /* |xz + wy| <= 1/2: 2 (xz + wy) fits Q30 */
    int32_t half = 1L << 29;
    s = s > (1L << 29) ? (1L << 30) : (s < -(1L << 29) ? -(1L << 30) : s * 2);
#endif
    /* Q29 -> Q13 rounded (|angle| <= pi + 2^-16: no overflow, fits int16) */
    xq[0] = (int16_t)((trt_atan2_q29(pwx - pyz, half - pxy2) + 32768L) >> 16);
    xq[1] = (int16_t)((trt_asin_q29(s) + 32768L) >> 16);
}
