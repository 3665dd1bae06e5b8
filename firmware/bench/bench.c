/*
 * bench.c - cycle counts of the core's stages on the AVR (simavr), without interrupts.
 * make -C firmware bench; build/sim/trt_simavr --max-s 2 build/bench.elf
 * Each line: name, cycles of one call (Timer1 clk/1, the 4-cycle read overhead removed).
 */
#include <avr/io.h>
#include <math.h>
#include <stdio.h>

#include "trt_core.h"

static int uput(char c, FILE *f)
{
    (void)f;
    while (!(UCSR0A & (1 << UDRE0)))
        ;
    UDR0 = c;
    return 0;
}
static FILE uout = FDEV_SETUP_STREAM(uput, NULL, _FDEV_SETUP_WRITE);

static trt_fc_t fc;
static trt_fc_in_t in;
static trt_fc_out_t out;
static volatile uint16_t sink;

#define T0() (TCNT1 = 0)
#define T1() (TCNT1 - 4)

static void rep(const char *n, uint16_t c) { fprintf(&uout, "%s %u\n", n, c); }

int main(void)
{
    uint16_t c, i, k, mx;
    int32_t uq[6];
    int16_t e2[2];
    float e[2];
    TCCR1A = 0;
    TCCR1B = 1;
    UBRR0 = 8;
    UCSR0B = 1 << TXEN0;
    trt_fc_init(&fc, 0);
    in.imu_new = 1;
    for (i = 0; i < 3; i++) {
        in.gyro[i] = 0.0f;
        in.acc[i] = 0.0f;
    }
    in.acc[2] = 9.81f;
    mx = 0;
    for (i = 0; i < 1000 && !fc.att.ready; i++) {
        T0();
        trt_fc_estimate(&fc, &in);
        c = T1();
        if (c > mx)
            mx = c;
    }
    rep("calibration_end_max", mx);
    /* arm */
    for (i = 0; i < 6; i++)
        in.rc_us[i] = 1500;
    in.rc_us[2] = 1000;
    in.rc_new = 1;
    in.arm_cmd = 1;
    trt_fc_control(&fc, &in, &out);
    in.arm_cmd = 0;
    in.rc_us[2] = 1833;
    trt_fc_control(&fc, &in, &out); /* hover outputs: the EKF's command (airborne) */
    trt_fc_sent(&fc, &out);
    rep("state", out.state);
    mx = 0;
    for (k = 0; k < 64; k++) {
        in.gyro[0] = 0.3f * sinf(0.1f * k);
        in.gyro[1] = 0.2f * sinf(0.13f * k);
        in.gyro[2] = 0.1f * cosf(0.07f * k);
        in.acc[0] = 0.5f * sinf(0.05f * k);
        in.acc[1] = -0.4f * cosf(0.11f * k);
        in.rc_us[0] = 1500 + 3 * k;
        in.rc_new = k & 1;
        T0();
        trt_fc_estimate(&fc, &in);
        c = T1();
        if (c > mx)
            mx = c;
    }
    rep("fc_estimate_max", mx);
#ifdef TRT_EST_EKF
    T0();
    (void)trt_ekf_update(&fc.ekf, &fc.att, in.gyro, in.acc);
    c = T1();
    rep("ekf_update", c);
    rep("ekf_airborne", fc.ekf.airborne);
    {
        int32_t t[3] = {1000, -2000, 500};
        T0();
        trt_att_step_q(&fc.att, t);
        c = T1();
        rep("att_step_q", c);
    }
#endif
    mx = 0;
    for (k = 0; k < 64; k++) {
        in.rc_new = 1;
        in.rc_us[0] = 1400 + 3 * k;
        T0();
        trt_fc_control(&fc, &in, &out);
        c = T1();
        if (c > mx)
            mx = c;
    }
    rep("fc_control_max_rcnew", mx);
    in.rc_new = 0;
    T0();
    trt_fc_control(&fc, &in, &out);
    c = T1();
    rep("fc_control_norc", c);
    T0();
    trt_fc_tick(&fc, &in, &out);
    c = T1();
    rep("fc_tick_norc", c);
    T0();
    trt_lqr_update_q(&fc.lqr, fc.xq, &fc.spq, uq);
    c = T1();
    rep("lqr_update_q_armed", c);
    T0();
    trt_outputs_q(&fc.outq, uq, out.esc, out.servo);
    c = T1();
    rep("outputs_q", c);
    {
        extern void trt_lqr_pre_avr(trt_lqr_t *, const int16_t *, const trt_spq_t *);
        extern uint8_t trt_lqr_rows_avr(const trt_lqr_t *, const trt_spq_t *, int32_t *);
        T0();
        trt_lqr_pre_avr(&fc.lqr, fc.xq, &fc.spq);
        c = T1();
        rep("lqr_pre_asm", c);
        T0();
        sink = trt_lqr_rows_avr(&fc.lqr, &fc.spq, uq);
        c = T1();
        rep("lqr_rows_asm", c);
    }
    T0();
    (void)trt_att_update(&fc.att, in.gyro, in.acc);
    c = T1();
    rep("att_update", c);
    T0();
    trt_att_tilt(&fc.att, e);
    c = T1();
    rep("att_tilt_float", c);
    T0();
    trt_att_tilt_q(&fc.att, e2);
    c = T1();
    rep("att_tilt_q", c);
    {
        /* worst-case branch of the integer asin (|theta| > 30 deg) */
        T0();
        sink = (uint16_t)trt_asin_q29(0x30000000L);
        c = T1();
        rep("asin_q29_sqrt_branch", c);
        T0();
        sink = (uint16_t)trt_asin_q29(0x08000000L);
        c = T1();
        rep("asin_q29_poly_branch", c);
        T0();
        sink = (uint16_t)trt_atan2_q29(0x01234567L, 0x1A000000L);
        c = T1();
        rep("atan2_q29", c);
    }
    sink = (uint16_t)(e[0] * 1000.0f);
    T0();
    sink = (uint16_t)trt_att_yaw(&fc.att);
    c = T1();
    rep("att_yaw", c);
    T0();
    sink = (uint16_t)trt_att_yaw_q(&fc.att);
    c = T1();
    rep("att_yaw_q", c);
    (void)e2;
    T0();
    trt_lqr_update_q(&fc.lqr, fc.xq, &fc.spq, uq);
    c = T1();
    rep("lqr_update_q", c);
    {
        /* worst case of the C fallback: S_5 < 16 found by the assembly in the last row */
        int8_t ks = fc.lqr.kshift[5];
        fc.lqr.kshift[5] = 15;
        T0();
        trt_lqr_update_q(&fc.lqr, fc.xq, &fc.spq, uq);
        c = T1();
        rep("lqr_update_q_fallback", c);
        fc.lqr.kshift[5] = ks;
    }
    T0();
    sink = trt_pe_counts_q(&fc.outq, uq[0]);
    c = T1();
    rep("pe_counts_q", c);
    T0();
    sink = trt_servo_counts_q(&fc.outq, 0, uq[3]);
    c = T1();
    rep("servo_counts_q", c);
    T0();
    trt_spq_from_rc_us(&fc.rcq, in.rc_us, &fc.spq);
    c = T1();
    rep("spq_from_rc_us", c);
    {
        trt_fsm_in_t fi = {0, 0, 1, 0, 0, 0, 0, 0};
        int32_t th = 1L << 24;
        fi.rc_new = 1;
        T0();
        sink = trt_fsm_update(&fc.fsm, &fi, &th);
        c = T1();
        rep("fsm_update", c);
    }
    T0();
    trt_fc_out_float(&out);
    c = T1();
    rep("fc_out_float", c);
    rep("end", 0);
    for (;;)
        ;
}
