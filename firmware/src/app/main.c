/*
 * main.c - the 300 Hz loop of the TRT flight controller (thesis sec. 6.4, Appendix C).
 *
 * Per loop (period F_CPU / TRT_LOOP_HZ = 53,333 cycles, Timer1):
 *   apply the outputs computed in the previous loop (synchronous update, as Appendix C),
 *   parse MAVLink, read the IMU (or take the HIL_SENSOR sample), estimator (EST_CYC),
 *   setpoint + state machine + LQR + output scaling (CTRL_CYC), telemetry, EEPROM write-behind,
 *   then sleep until the next period. LOOP_CYC = busy cycles of the loop. All stage timings are
 *   32-bit (Timer1 plus its overflow count), so a stage longer than 65,536 cycles is reported
 *   as it is and not modulo 2^16.
 * HIL mode (lock-step): the estimator and control run once per received HIL_SENSOR and answer
 * with HIL_ACTUATOR_CONTROLS; the real ESC/servo outputs stay at idle/centre. A resent
 * HIL_SENSOR (time_usec already answered) gets the cached answer (link.c), no step.
 * Sensor samples (HIL_SENSOR or the MPU6050) are used only if valid and fresh (link.c, the
 * freshness and validity rule; trt_att_update for the values). A rejected sample moves neither
 * the filter nor the sensor clock: no estimator and control step, the state machine alone
 * (trt_fc_tick), and in HIL the answer carries the outputs in effect. No valid sample for
 * fs_rc_timeout_s (150 loops) -> sensor_lost: trt_fc_tick() every loop (FAILSAFE; open-loop
 * level descent, the state machine's RC timeout and failsafe timeout go on in wall loops).
 */
#include <avr/interrupt.h>

#include "hal_rc.h"
#include "hal_timer.h"
#include "hal_twi.h"
#include "hal_uart.h"
#include "hal_wdt.h"
#include "imu.h"
#include "link.h"
#include "mavlink_cfg.h"
#include "store.h"
#include "trt_core.h"
#include "trt_gains.h"

#define PERIOD ((uint16_t)(F_CPU / (uint32_t)TRT_LOOP_HZ))

static trt_fc_t fc;
static trt_fc_in_t in;
static trt_fc_out_t out;
static link_t lk;

static void rc_to_in(const uint16_t us[8])
{
    uint8_t i;
    for (i = 0; i < 6; i++)
        in.rc_us[i] = us[i]; /* AETR + aux: the core scales the pulse widths (integer) */
    in.rc_new = 1;
}

int main(void)
{
    uint8_t imu_ok, i, pending = 0;
    uint16_t ppm[8];
    uint32_t t0, ts, t1, c;

    hal_timer_init();
    hal_uart_init(0, 115200);
    hal_uart_init(1, 1000000);
    hal_rc_init();
    hal_twi_init(400000);
    sei();
    trt_fc_init(&fc, 0);
    link_init(&lk, hal_reset_cause());
    i = store_load(&fc);
    imu_ok = imu_init() == 0;
    lk.imu_ok = imu_ok;
    link_statustext(0, MAV_SEVERITY_INFO,
                    (lk.reset_cause & HAL_RESET_WATCHDOG) ? "TRT boot: WATCHDOG reset, disarmed"
                                                          : "TRT boot: disarmed");
    if (!imu_ok)
        link_statustext(0, MAV_SEVERITY_WARNING, "no MPU6050: waiting for HIL_SENSOR");
    (void)i;
    hal_wdt_start();

    t0 = hal_cycles32();
    for (;;) {
        uint8_t sample = 0, fresh = 0, used = 0, ran = 0;
        ts = hal_cycles32();
        if (!lk.stall)
            hal_wdt_kick();
        if (pending && !lk.hil) {
            for (i = 0; i < 3; i++) {
                hal_pwm_set((uint8_t)(HAL_PWM_ESC1 + i), out.esc[i]);
                hal_pwm_set((uint8_t)(HAL_PWM_SERVO1 + i), out.servo[i]);
            }
        }
        pending = 0;

        t1 = hal_cycles32();
        link_poll(&lk, &fc);
        c = hal_cycles32() - t1;
        if (c > lk.link_cyc)
            lk.link_cyc = c;
        if (lk.reboot)
            hal_wdt_reboot();
        if (hal_rc_read(ppm))
            rc_to_in(ppm);
        if (lk.rc_new) {
            rc_to_in(lk.rc_us);
            lk.rc_new = 0;
        }
        if (lk.arm_cmd) {
            in.arm_cmd = lk.arm_cmd;
            lk.arm_cmd = 0;
        }

        /* this loop's sensor sample: the HIL_SENSOR received (HIL mode) or the MPU6050 */
        if (lk.hil) {
            if (lk.hil_new) {
                for (i = 0; i < 3; i++) {
                    in.gyro[i] = lk.hil_gyro[i];
                    in.acc[i] = lk.hil_acc[i];
                }
                lk.hil_new = 0;
                sample = 1;
                fresh = lk.hil_fresh; /* the time rule, checked at reception */
            }
        } else if (imu_ok && imu_read(in.gyro, in.acc) == 0) {
            sample = fresh = 1;
        }
        in.imu_new = fresh;
        if (fresh) {
            t1 = hal_cycles32();
            used = trt_fc_estimate(&fc, &in) == 0; /* the values rule (trt_att_update) */
            c = hal_cycles32() - t1;
            if (c > lk.est_cyc)
                lk.est_cyc = c;
        }
        if (sample && !fresh && lk.rej_time < 0xFFFF)
            lk.rej_time++;
        link_sensor_loop(&lk, used, sample && !used);
        in.sensor_lost = link_sensor_lost(&lk, &fc);

        if (used) {
            t1 = hal_cycles32();
            trt_fc_control(&fc, &in, &out);
            c = hal_cycles32() - t1;
            if (c > lk.ctrl_cyc)
                lk.ctrl_cyc = c;
            trt_fc_sent(&fc, &out); /* the EKF's command: these outputs */
            ran = 1;
        } else if (sample || in.sensor_lost || !lk.hil) {
            /* no valid sample: the state machine alone (HIL: once per sample, lock-step, and
             * every loop once the sensors are lost; the MPU6050 path every loop) */
            trt_fc_tick(&fc, &in, &out);
            ran = 1;
        }
        if (ran) {
            if (in.arm_cmd)
                link_arm_ack(&lk, &fc); /* COMMAND_ACK with the state machine's answer */
            in.rc_new = 0;
            in.arm_cmd = 0;
            pending = 1;
        }
        t1 = hal_cycles32();
        /* telemetry first, the HIL reply last: the UDRE interrupts of its 93 bytes at 1 Mbaud
         * (one per 160 cycles) then fall mostly into the idle time, not into the loop */
        link_telemetry(&lk, &fc, &out);
        if (sample && lk.hil) {
            trt_fc_out_float(&out); /* N, rad for HIL_ACTUATOR_CONTROLS */
            link_send_hil(&lk, &out);
        }
        c = hal_cycles32() - t1;
        if (c > lk.tx_cyc)
            lk.tx_cyc = c;
        store_step(&fc);

#ifdef TRT_TEST_HOOKS
        while (lk.stall) {
            /* test hook: a stalled loop; the watchdog must reset the MCU */
        }
#endif
        t1 = hal_cycles32();
        c = t1 - ts;
        if (c > lk.loop_cyc)
            lk.loop_cyc = c;
        if (c > lk.load_cyc)
            lk.load_cyc = c;
        /* 32-bit elapsed time: an overrun longer than the 16-bit timer period is still seen */
        if (t1 - t0 >= PERIOD || hal_loop_wait((uint16_t)t0, PERIOD)) {
            lk.overruns++;
            t0 = hal_cycles32(); /* resynchronise after an overrun */
        } else {
            t0 += PERIOD;
        }
    }
}
