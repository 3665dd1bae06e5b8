/* hal_avr.c - ATmega2560 implementations of the HAL headers. */
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <util/twi.h>

#include "hal_eeprom.h"
#include "hal_rc.h"
#include "hal_timer.h"
#include "hal_twi.h"
#include "hal_uart.h"
#include "hal_wdt.h"

/* ---- watchdog / reset cause ---------------------------------------------------------------- */
static uint8_t mcusr_saved __attribute__((section(".noinit")));

void wdt_init_early(void) __attribute__((naked, used, section(".init3")));
void wdt_init_early(void)
{
    mcusr_saved = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

uint8_t hal_reset_cause(void)
{
    uint8_t r = 0;
    if (mcusr_saved & _BV(PORF))
        r |= HAL_RESET_POWER;
    if (mcusr_saved & _BV(EXTRF))
        r |= HAL_RESET_EXTERNAL;
    if (mcusr_saved & _BV(BORF))
        r |= HAL_RESET_BROWNOUT;
    if (mcusr_saved & _BV(WDRF))
        r |= HAL_RESET_WATCHDOG;
    return r;
}

void hal_wdt_start(void)
{
    wdt_enable(WDTO_60MS);
}

void hal_wdt_kick(void)
{
    wdt_reset();
}

void hal_wdt_reboot(void)
{
    cli();
    wdt_enable(WDTO_15MS);
    for (;;) {
    }
}

/* ---- timers ---------------------------------------------------------------------------------*/
static volatile uint8_t t1_due;
static volatile uint16_t t1_ovf; /* Timer1 overflows: high half of hal_cycles32() */

ISR(TIMER1_COMPA_vect)
{
    t1_due = 1;
}

ISR(TIMER1_OVF_vect)
{
    t1_ovf++;
}

void hal_timer_init(void)
{
    /* Timer1: normal mode, clk/1 */
    TCCR1A = 0;
    TCCR1B = _BV(CS10);
    TIMSK1 |= _BV(TOIE1);
    /* Timer3/4: fast PWM mode 14 (TOP = ICRn), clk/8 (2 ticks per us), 20 ms frame */
    TCCR3A = _BV(COM3A1) | _BV(COM3B1) | _BV(COM3C1) | _BV(WGM31);
    TCCR3B = _BV(WGM33) | _BV(WGM32) | _BV(CS31);
    ICR3 = 40000 - 1;
    TCCR4A = _BV(COM4A1) | _BV(COM4B1) | _BV(COM4C1) | _BV(WGM41);
    TCCR4B = _BV(WGM43) | _BV(WGM42) | _BV(CS41);
    ICR4 = 40000 - 1;
    OCR3A = OCR3B = OCR3C = 2000; /* 1 ms: ESC idle */
    OCR4A = OCR4B = OCR4C = 3000; /* 1.5 ms: servo centre */
    DDRE |= _BV(PE3) | _BV(PE4) | _BV(PE5);
    DDRH |= _BV(PH3) | _BV(PH4) | _BV(PH5);
}

uint16_t hal_cycles(void)
{
    return TCNT1; /* 16-bit read through TEMP; atomic unless an ISR reads TCNT1 too */
}

uint32_t hal_cycles32(void)
{
    /* TCNT1 and the overflow count read together with interrupts off: an overflow that has
     * happened but whose ISR has not run yet (its TOV1 flag still set) is counted here. And
     * the count never goes back: simavr (1.6) can drop a Timer1 overflow when OCR1A is written
     * just before the wrap (hal_loop_wait at the end of a loop), which made the next loop start
     * 65,536 cycles "before" the previous one ended and counted a false overrun. The loop reads
     * the counter at least once per period (< 65,536 cycles), so a value below the last one is
     * such a lost overflow; on the MCU this never fires. */
    static uint32_t last;
    uint8_t sreg = SREG;
    uint16_t hi, lo;
    uint32_t v;
    cli();
    hi = t1_ovf;
    lo = TCNT1;
    if ((TIFR1 & _BV(TOV1)) && lo < 0x8000)
        hi++;
    v = ((uint32_t)hi << 16) | lo;
    if (v < last) {
        t1_ovf++; /* the lost overflow */
        v += 65536UL;
    }
    last = v;
    SREG = sreg;
    return v;
}

uint8_t hal_loop_wait(uint16_t start, uint16_t period)
{
    uint16_t el = TCNT1 - start;
    if (el >= period)
        return 1;
    if (period - el < 200) {
        while ((uint16_t)(TCNT1 - start) < period) {
        }
        return 0;
    }
    cli();
    t1_due = 0;
    OCR1A = start + period;
    TIFR1 = _BV(OCF1A);
    TIMSK1 |= _BV(OCIE1A);
    set_sleep_mode(SLEEP_MODE_IDLE);
    while (!t1_due) {
        sleep_enable();
        sei();
        sleep_cpu();
        sleep_disable();
        cli();
    }
    TIMSK1 &= (uint8_t)~_BV(OCIE1A);
    sei();
    return 0;
}

void hal_pwm_set(uint8_t ch, uint16_t counts)
{
    uint16_t ocr;
    if (counts > 16000)
        counts = 16000;
    ocr = (uint16_t)(2000 + counts / 8); /* 1 ms + counts (62.5 ns) at 0.5 us per tick */
    switch (ch) {
    case 0: OCR3A = ocr; break;
    case 1: OCR3B = ocr; break;
    case 2: OCR3C = ocr; break;
    case 3: OCR4A = ocr; break;
    case 4: OCR4B = ocr; break;
    case 5: OCR4C = ocr; break;
    default: break;
    }
}

/* ---- UART ---------------------------------------------------------------------------------- */
typedef struct {
    volatile uint8_t rx[256];
    volatile uint8_t tx[256];
    volatile uint8_t rh, rt, th, tt; /* head (write) / tail (read) */
    volatile uint8_t ovr;
} ring_t;
static ring_t ur[2];

/* The UART ISRs in hand-written assembly (naked): only SREG, r24, r25, r30, r31 are saved
 * (gcc's prologue also saves r0, r1, RAMPZ and r18). At 1 Mbaud the HIL link takes one RX or
 * UDRE interrupt every 160 cycles while a frame moves, so this is ~20 cycles per byte less
 * load on whatever the loop is doing. Same logic as the C versions:
 *   RX:   c = UDR; h = rh + 1; if (h != rt) { rx[rh] = c; rh = h; } else if (ovr < 255) ovr++;
 *   UDRE: if (th == tt) UDRIE off; else { UDR = tx[tt]; tt++; } */
#define UART_RX_ISR(n)                                                                            \
    ISR(USART##n##_RX_vect, ISR_NAKED)                                                            \
    {                                                                                             \
        __asm__ volatile("push r24\n\t"                                                           \
                         "in r24, __SREG__\n\t"                                                   \
                         "push r24\n\t"                                                           \
                         "push r25\n\t"                                                           \
                         "push r30\n\t"                                                           \
                         "push r31\n\t"                                                           \
                         "lds r25, %[udr]\n\t"                                                    \
                         "lds r30, %[rh]\n\t"                                                     \
                         "mov r24, r30\n\t"                                                       \
                         "inc r24\n\t"                                                            \
                         "lds r31, %[rt]\n\t"                                                     \
                         "cp r24, r31\n\t"                                                        \
                         "breq 1f\n\t"                                                            \
                         "ldi r31, 0\n\t"                                                         \
                         "subi r30, lo8(-(%[rx]))\n\t"                                            \
                         "sbci r31, hi8(-(%[rx]))\n\t"                                            \
                         "st Z, r25\n\t"                                                          \
                         "sts %[rh], r24\n\t"                                                     \
                         "rjmp 2f\n"                                                              \
                         "1:\n\t"                                                                 \
                         "lds r24, %[ovr]\n\t"                                                    \
                         "cpi r24, 255\n\t"                                                       \
                         "breq 2f\n\t"                                                            \
                         "inc r24\n\t"                                                            \
                         "sts %[ovr], r24\n"                                                      \
                         "2:\n\t"                                                                 \
                         "pop r31\n\t"                                                            \
                         "pop r30\n\t"                                                            \
                         "pop r25\n\t"                                                            \
                         "pop r24\n\t"                                                            \
                         "out __SREG__, r24\n\t"                                                  \
                         "pop r24\n\t"                                                            \
                         "reti" ::[udr] "n"(_SFR_MEM_ADDR(UDR##n)),                               \
                         [rh] "i"(&ur[n].rh), [rt] "i"(&ur[n].rt), [rx] "i"(&ur[n].rx[0]),        \
                         [ovr] "i"(&ur[n].ovr));                                                  \
    }                                                                                             \
    ISR(USART##n##_UDRE_vect, ISR_NAKED)                                                          \
    {                                                                                             \
        __asm__ volatile("push r24\n\t"                                                           \
                         "in r24, __SREG__\n\t"                                                   \
                         "push r24\n\t"                                                           \
                         "push r30\n\t"                                                           \
                         "push r31\n\t"                                                           \
                         "lds r30, %[tt]\n\t"                                                     \
                         "lds r24, %[th]\n\t"                                                     \
                         "cp r30, r24\n\t"                                                        \
                         "breq 1f\n\t"                                                            \
                         "mov r24, r30\n\t"                                                       \
                         "inc r24\n\t"                                                            \
                         "sts %[tt], r24\n\t"                                                     \
                         "ldi r31, 0\n\t"                                                         \
                         "subi r30, lo8(-(%[tx]))\n\t"                                            \
                         "sbci r31, hi8(-(%[tx]))\n\t"                                            \
                         "ld r24, Z\n\t"                                                          \
                         "sts %[udr], r24\n\t"                                                    \
                         "rjmp 2f\n"                                                              \
                         "1:\n\t"                                                                 \
                         "lds r24, %[ucsrb]\n\t"                                                  \
                         "andi r24, %[nudrie]\n\t"                                                \
                         "sts %[ucsrb], r24\n"                                                    \
                         "2:\n\t"                                                                 \
                         "pop r31\n\t"                                                            \
                         "pop r30\n\t"                                                            \
                         "pop r24\n\t"                                                            \
                         "out __SREG__, r24\n\t"                                                  \
                         "pop r24\n\t"                                                            \
                         "reti" ::[udr] "n"(_SFR_MEM_ADDR(UDR##n)),                               \
                         [ucsrb] "n"(_SFR_MEM_ADDR(UCSR##n##B)),                                  \
                         [nudrie] "n"(0xFF & ~_BV(UDRIE##n)), [th] "i"(&ur[n].th),              \
                         [tt] "i"(&ur[n].tt), [tx] "i"(&ur[n].tx[0]));                            \
    }
UART_RX_ISR(0)
UART_RX_ISR(1)

void hal_uart_init(uint8_t port, uint32_t baud)
{
    uint16_t ubrr = (uint16_t)((F_CPU + 4UL * baud) / (8UL * baud) - 1UL);
    if (port == 0) {
        UBRR0 = ubrr;
        UCSR0A = _BV(U2X0);
        UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
        UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
    } else {
        UBRR1 = ubrr;
        UCSR1A = _BV(U2X1);
        UCSR1C = _BV(UCSZ11) | _BV(UCSZ10);
        UCSR1B = _BV(RXEN1) | _BV(TXEN1) | _BV(RXCIE1);
    }
}

int16_t hal_uart_getc(uint8_t port)
{
    ring_t *r = &ur[port & 1];
    uint8_t c;
    if (r->rh == r->rt)
        return -1;
    c = r->rx[r->rt];
    r->rt++;
    return c;
}

uint16_t hal_uart_read(uint8_t port, uint8_t *buf, uint16_t max)
{
    ring_t *r = &ur[port & 1];
    uint8_t t = r->rt, h = r->rh; /* head read once: the RX ISR only advances it */
    uint8_t n = (uint8_t)(h - t);
    uint8_t k;
    const uint8_t *rx = (const uint8_t *)r->rx; /* bytes [t, h) are stable: the ISR is past them */
    if (max < n)
        n = (uint8_t)max;
    for (k = n; k; k--)
        *buf++ = rx[t++];
    r->rt = t;
    return n;
}

uint16_t hal_uart_tx_free(uint8_t port)
{
    ring_t *r = &ur[port & 1];
    return (uint16_t)(255 - (uint8_t)(r->th - r->tt));
}

void hal_uart_write(uint8_t port, const uint8_t *p, uint16_t n)
{
    ring_t *r = &ur[port & 1];
    /* free space read once (the UDRE ISR only advances tt, so it can only grow), the head kept
     * in a register and published once: ~8 cycles per byte instead of ~20 (volatile loop) */
    uint8_t h = r->th, k;
    uint8_t room = (uint8_t)(255 - (uint8_t)(h - r->tt));
    uint8_t *tx = (uint8_t *)r->tx;
    if (n > room)
        n = room;
    for (k = (uint8_t)n; k; k--)
        tx[h++] = *p++;
    r->th = h;
    if (port == 0)
        UCSR0B |= _BV(UDRIE0);
    else
        UCSR1B |= _BV(UDRIE1);
}

uint8_t hal_uart_rx_overruns(uint8_t port)
{
    return ur[port & 1].ovr;
}

/* ---- RC: PPM sum on PK0 (PCINT16), Timer5 at clk/8 (0.5 us) --------------------------------- */
static volatile uint16_t rc_frame[HAL_RC_CHANNELS], rc_work[HAL_RC_CHANNELS];
static volatile uint8_t rc_idx, rc_new;
static volatile uint16_t rc_last;

ISR(PCINT2_vect)
{
    uint16_t now = TCNT5, w;
    if (!(PINK & _BV(PK0)))
        return; /* measure rising edge to rising edge */
    w = (uint16_t)((uint16_t)(now - rc_last) / 2); /* us */
    rc_last = now;
    if (w > 3000) { /* sync gap */
        if (rc_idx >= 4) {
            uint8_t i;
            for (i = 0; i < HAL_RC_CHANNELS; i++)
                rc_frame[i] = i < rc_idx ? rc_work[i] : 0;
            rc_new = 1;
        }
        rc_idx = 0;
    } else if (rc_idx < HAL_RC_CHANNELS) {
        if (w < 800 || w > 2200)
            rc_idx = HAL_RC_CHANNELS + 1; /* corrupt frame: drop until next sync */
        else
            rc_work[rc_idx++] = w;
    }
}

void hal_rc_init(void)
{
    TCCR5A = 0;
    TCCR5B = _BV(CS51);
    DDRK &= (uint8_t)~_BV(PK0);
    PORTK |= _BV(PK0);
    PCMSK2 |= _BV(PCINT16);
    PCICR |= _BV(PCIE2);
}

uint8_t hal_rc_read(uint16_t us[HAL_RC_CHANNELS])
{
    uint8_t i, got;
    cli();
    got = rc_new;
    if (got) {
        for (i = 0; i < HAL_RC_CHANNELS; i++)
            us[i] = rc_frame[i];
        rc_new = 0;
    }
    sei();
    return got;
}

/* ---- TWI ------------------------------------------------------------------------------------*/
#define TWI_TIMEOUT 2000

static int8_t twi_wait(void)
{
    uint16_t n = TWI_TIMEOUT;
    while (!(TWCR & _BV(TWINT)))
        if (--n == 0)
            return -1;
    return 0;
}

static int8_t twi_start(uint8_t sla)
{
    TWCR = _BV(TWINT) | _BV(TWSTA) | _BV(TWEN);
    if (twi_wait() || (TW_STATUS != TW_START && TW_STATUS != TW_REP_START))
        return -1;
    TWDR = sla;
    TWCR = _BV(TWINT) | _BV(TWEN);
    if (twi_wait())
        return -2;
    if (TW_STATUS != TW_MT_SLA_ACK && TW_STATUS != TW_MR_SLA_ACK)
        return -3;
    return 0;
}

static void twi_stop(void)
{
    TWCR = _BV(TWINT) | _BV(TWSTO) | _BV(TWEN);
}

void hal_twi_init(uint32_t hz)
{
    PORTD |= _BV(PD0) | _BV(PD1); /* internal pull-ups (I2C_PULLUPS_ENABLE) */
    TWSR = 0;
    TWBR = (uint8_t)((F_CPU / hz - 16) / 2);
    TWCR = _BV(TWEN);
}

int8_t hal_twi_write_reg(uint8_t addr, uint8_t reg, uint8_t val)
{
    int8_t r = twi_start((uint8_t)(addr << 1));
    if (!r) {
        TWDR = reg;
        TWCR = _BV(TWINT) | _BV(TWEN);
        r = twi_wait();
    }
    if (!r) {
        TWDR = val;
        TWCR = _BV(TWINT) | _BV(TWEN);
        r = twi_wait();
    }
    twi_stop();
    return r;
}

int8_t hal_twi_read_regs(uint8_t addr, uint8_t reg, uint8_t *buf, uint8_t n)
{
    int8_t r = twi_start((uint8_t)(addr << 1));
    if (!r) {
        TWDR = reg;
        TWCR = _BV(TWINT) | _BV(TWEN);
        r = twi_wait();
    }
    if (!r)
        r = twi_start((uint8_t)((addr << 1) | 1));
    while (!r && n) {
        TWCR = _BV(TWINT) | _BV(TWEN) | (n > 1 ? _BV(TWEA) : 0);
        r = twi_wait();
        *buf++ = TWDR;
        n--;
    }
    twi_stop();
    return r;
}

/* ---- EEPROM ---------------------------------------------------------------------------------*/
uint8_t hal_eeprom_read(uint16_t addr)
{
    return eeprom_read_byte((const uint8_t *)(uintptr_t)addr);
}

uint8_t hal_eeprom_ready(void)
{
    return eeprom_is_ready() ? 1 : 0;
}

void hal_eeprom_write(uint16_t addr, uint8_t val)
{
    eeprom_write_byte((uint8_t *)(uintptr_t)addr, val); /* returns once the write is started */
}
