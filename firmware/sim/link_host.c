/* link_host.c - drives the link code on the host (make linkhost -> build/host/liblink.so) for
 * tests/firmware/test_link_parser.py: one link_t and trt_fc_t, the UARTs as byte queues
 * (hal_host_uart_feed / hal_host_uart_take in hal/host/hal_host.c). */
#include "link.h"

static link_t lk;
static trt_fc_t fc;
static trt_fc_out_t out;

void lh_init(void)
{
    trt_fc_init(&fc, 0);
    link_init(&lk, 1);
}

void lh_poll(void) { link_poll(&lk, &fc); }
void lh_telemetry(void) { link_telemetry(&lk, &fc, &out); }
uint16_t lh_rx_errors(void) { return lk.rx_errors; }
uint8_t lh_hil_new(void) { return lk.hil_new; }
uint8_t lh_rc_new(void) { return lk.rc_new; }
int8_t lh_arm_cmd(void) { return lk.arm_cmd; }
