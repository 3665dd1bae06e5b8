/*
 * fresh.c - the freshness rule of sensor samples (trt_core.h; docs/FIRMWARE.md "Sensor
 * samples"): the same rule as trt_common.freshness of the nodes, in integers. The board's clock
 * for a stream stamped by the host (HIL_SENSOR.time_usec) is the last used sample's stamp plus
 * one period per loop since; a stamp up to one period and a half past it is taken.
 */
#include "trt_core.h"

void trt_fresh_init(trt_fresh_t *f, float loop_hz)
{
    f->used_us = 0;
    f->have = 0;
    f->age = 0xFFFF;
    f->period_us = (uint32_t)(1000000.0f / loop_hz + 0.999f);
    f->allow_us = 0;
}

uint8_t trt_fresh_check(const trt_fresh_t *f, uint64_t t)
{
    if (!f->have)
        return TRT_SAMPLE_USE;
    if (t <= f->used_us)
        return TRT_SAMPLE_OLD; /* not newer (an equal stamp is a resend, handled before) */
    return t - f->used_us <= f->allow_us ? TRT_SAMPLE_USE : TRT_SAMPLE_FUTURE;
}

void trt_fresh_loop(trt_fresh_t *f, uint8_t used, uint8_t stamped, uint64_t t)
{
    if (used) {
        f->age = 0;
        /* the next loop's clock (one period on) plus one period and a half */
        f->allow_us = f->period_us + f->period_us + f->period_us / 2;
        if (stamped) {
            f->used_us = t;
            f->have = 1;
        }
        return;
    }
    if (f->age < 0xFFFF)
        f->age++;
    if (f->allow_us < 0xFFFFFFFFUL - f->period_us)
        f->allow_us += f->period_us;
}
