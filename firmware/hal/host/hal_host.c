/* hal_host.c - host stubs of the HAL (no hardware): a RAM EEPROM, a cycle counter that counts
 * calls, UARTs that are byte queues (hal_host_uart_feed / hal_host_uart_take, for the host
 * build of the link code), no RC, no sensors. Lets the application layer compile on the host. */
#include <string.h>

#include "hal_eeprom.h"
#include "hal_rc.h"
#include "hal_timer.h"
#include "hal_twi.h"
#include "hal_uart.h"
#include "hal_wdt.h"

static uint8_t ee[4096];
static uint16_t cyc;
static uint16_t pwm[6];

uint8_t hal_eeprom_read(uint16_t addr) { return ee[addr & 4095]; }
uint8_t hal_eeprom_ready(void) { return 1; }
void hal_eeprom_write(uint16_t addr, uint8_t val) { ee[addr & 4095] = val; }
void hal_rc_init(void) {}
uint8_t hal_rc_read(uint16_t us[HAL_RC_CHANNELS]) { (void)us; return 0; }
void hal_timer_init(void) { memset(pwm, 0, sizeof pwm); }
uint16_t hal_cycles(void) { return cyc++; }
uint32_t hal_cycles32(void) { return cyc++; }
uint8_t hal_loop_wait(uint16_t start, uint16_t period) { cyc = (uint16_t)(start + period); return 0; }
void hal_pwm_set(uint8_t ch, uint16_t counts) { if (ch < 6) pwm[ch] = counts; }
void hal_twi_init(uint32_t hz) { (void)hz; }
int8_t hal_twi_write_reg(uint8_t a, uint8_t r, uint8_t v) { (void)a; (void)r; (void)v; return -1; }
int8_t hal_twi_read_regs(uint8_t a, uint8_t r, uint8_t *b, uint8_t n)
{ (void)a; (void)r; (void)b; (void)n; return -1; }
/* per port: bytes fed by a test waiting to be read, bytes written waiting to be taken */
#define HQ 65536
static uint8_t urx[2][HQ], utx[2][HQ];
static uint32_t urx_h[2], urx_t[2], utx_n[2];
static uint16_t utx_free = 255;

void hal_uart_init(uint8_t port, uint32_t baud) { (void)port; (void)baud; }
int16_t hal_uart_getc(uint8_t port)
{
    if (port > 1 || urx_t[port] == urx_h[port])
        return -1;
    return urx[port][urx_t[port]++ % HQ];
}
uint16_t hal_uart_read(uint8_t port, uint8_t *buf, uint16_t max)
{
    uint16_t n = 0;
    while (n < max && port < 2 && urx_t[port] != urx_h[port])
        buf[n++] = urx[port][urx_t[port]++ % HQ];
    return n;
}
uint16_t hal_uart_tx_free(uint8_t port) { (void)port; return utx_free; }
void hal_uart_write(uint8_t port, const uint8_t *p, uint16_t n)
{
    while (n-- && port < 2 && utx_n[port] < HQ)
        utx[port][utx_n[port]++] = *p++;
}
/* test side: queue bytes for the firmware to read (returns how many fit) */
uint32_t hal_host_uart_feed(uint8_t port, const uint8_t *p, uint32_t n)
{
    uint32_t k = 0;
    while (k < n && port < 2 && urx_h[port] - urx_t[port] < HQ)
        urx[port][urx_h[port]++ % HQ] = p[k++];
    return k;
}
/* test side: take what the firmware wrote (returns the number of bytes) */
uint32_t hal_host_uart_take(uint8_t port, uint8_t *buf, uint32_t max)
{
    uint32_t n = port < 2 ? utx_n[port] : 0, i;
    if (n > max)
        n = max;
    for (i = 0; i < n; i++)
        buf[i] = utx[port][i];
    for (i = n; i < utx_n[port]; i++)
        utx[port][i - n] = utx[port][i];
    if (port < 2)
        utx_n[port] -= n;
    return n;
}
/* test side: what hal_uart_tx_free reports (a nearly full ring) */
void hal_host_uart_set_tx_free(uint16_t n) { utx_free = n; }
uint8_t hal_uart_rx_overruns(uint8_t port) { (void)port; return 0; }
uint8_t hal_reset_cause(void) { return HAL_RESET_POWER; }
void hal_wdt_start(void) {}
void hal_wdt_kick(void) {}
void hal_wdt_reboot(void) {}
