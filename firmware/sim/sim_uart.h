/*
 * sim_uart.h - what the two simavr harnesses (trt_simavr.c: pipes, trt_hil.c: ptys) share:
 * loading the ELF, silencing simavr's UART stdio echo, and the host -> AVR receive queue that
 * feeds a UART at its own baud rate.
 *
 * Host bytes are queued (sim_rxq_put) and pushed into the simulated UART only while it accepts
 * them: simavr raises UART_IRQ_OUT_XON when its receive FIFO has room and UART_IRQ_OUT_XOFF when
 * it is full, so the firmware sees the bytes at the configured baud rate, as from a real cable.
 * Header-only (static functions): each harness is one translation unit.
 */
#ifndef TRT_SIM_UART_H
#define TRT_SIM_UART_H

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_irq.h>
#include <avr_extint.h>
#include <avr_uart.h>

#define SIM_RXQ_SIZE 65536

typedef struct {
    avr_irq_t *irq_in; /* the UART's input irq (bytes into the AVR) */
    int xon;           /* 1 while the UART's receive FIFO accepts bytes */
    unsigned char q[SIM_RXQ_SIZE];
    size_t qh, qt; /* queue head (write), tail (read) */
} sim_rxq_t;

/* Bytes free in the queue. */
static size_t sim_rxq_room(const sim_rxq_t *r)
{
    return (r->qt + SIM_RXQ_SIZE - r->qh - 1) % SIM_RXQ_SIZE;
}

/* Queue n bytes (the caller keeps n <= sim_rxq_room()). */
static void sim_rxq_put(sim_rxq_t *r, const unsigned char *buf, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        r->q[r->qh] = buf[i];
        r->qh = (r->qh + 1) % SIM_RXQ_SIZE;
    }
}

/* Push queued bytes into the UART while it accepts them. */
static void sim_rxq_push(sim_rxq_t *r)
{
    while (r->xon && r->qt != r->qh) {
        unsigned char c = r->q[r->qt];
        r->qt = (r->qt + 1) % SIM_RXQ_SIZE;
        avr_raise_irq(r->irq_in, c); /* may call sim_rxq_xoff synchronously */
    }
}

static void sim_rxq_xon(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    ((sim_rxq_t *)param)->xon = 1;
    sim_rxq_push((sim_rxq_t *)param);
}

static void sim_rxq_xoff(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    ((sim_rxq_t *)param)->xon = 0;
}

/* Wire UART `name` ('0'..'3'): its output to out_hook(out_param), its input to the queue r. */
static void sim_uart_attach(avr_t *avr, char name, sim_rxq_t *r, avr_irq_notify_t out_hook,
                            void *out_param)
{
    r->irq_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(name), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(name), UART_IRQ_OUTPUT),
                            out_hook, out_param);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(name), UART_IRQ_OUT_XON),
                            sim_rxq_xon, r);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(name), UART_IRQ_OUT_XOFF),
                            sim_rxq_xoff, r);
}

/* No UART echoes to the host's stdio (simavr's default for every UART). */
static void sim_uart_no_stdio(avr_t *avr)
{
    for (int i = 0; i < 4; i++) {
        uint32_t f = 0;
        char n = (char)('0' + i);
        if (avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS(n), &f) == 0) {
            f &= ~AVR_UART_FLAG_STDIO;
            avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS(n), &f);
        }
    }
}

/* No cycle-by-cycle polling of low-level external interrupts. simavr emulates a low-level INTn
 * (ISC = 00, the reset default) by polling the pin every cycle while it is low, with an ioctl
 * that walks every IO module. The firmware enables no INTn (its PPM input is PCINT2), but the
 * pins also carry PWM and bus lines that sit low, so the poll ran nearly every cycle: 1,450
 * host instructions per AVR cycle (callgrind), against about 100 without it. Firmware-visible
 * behaviour is unchanged: only an enabled level-mode INTn would behave like a falling edge.
 * simavr's reset turns the polling back on, so a harness calls this again after one. trt_hil
 * uses it (it paces the MCU by the plant); trt_simavr does not (see docs/FIRMWARE.md). */
static inline void sim_no_level_poll(avr_t *avr)
{
    for (uint8_t i = 0; i < EXTINT_COUNT; i++)
        avr_extint_set_strict_lvl_trig(avr, i, 0);
}

/* simavr's own messages (its default logger prints the ELF loader's "Loaded ..." lines on
 * stdout, where trt_simavr also puts UART0 by default): warnings and errors to stderr, the
 * rest dropped */
static void sim_logger(avr_t *avr, const int level, const char *format, va_list ap)
{
    (void)avr;
    if (level <= LOG_WARNING)
        vfprintf(stderr, format, ap);
}

/* Read `elf`, make the `mcu` core at `freq` Hz and load the firmware; NULL (and a message on
 * stderr, prefixed with `who`) if the file or the core is unknown. */
static avr_t *sim_load(const char *who, const char *elf, const char *mcu, unsigned long freq)
{
    elf_firmware_t fw;
    avr_t *avr;
    avr_global_logger_set(sim_logger);
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(elf, &fw)) {
        fprintf(stderr, "%s: cannot read %s\n", who, elf);
        return NULL;
    }
    avr = avr_make_mcu_by_name(mcu);
    if (!avr) {
        fprintf(stderr, "%s: unknown mcu %s\n", who, mcu);
        return NULL;
    }
    avr_init(avr);
    avr->frequency = (uint32_t)freq;
    avr->log = 0;
    avr_load_firmware(avr, &fw);
    avr->frequency = (uint32_t)freq;
    return avr;
}

#endif /* TRT_SIM_UART_H */
