/*
 * trt_hil.c - hardware-in-the-loop harness: the TRT firmware in simavr with its UARTs on ptys.
 *
 * Loads the ELF, runs the ATmega2560 at 16 MHz, paced by the plant (below), and exposes
 *   UART1 (HIL link, 1,000,000 baud) as a pty, always;
 *   UART0 (telemetry, 115200 baud) as a second pty with --telemetry.
 * A bridge opens the pty slave like a USB serial port (pyserial, `port: /dev/pts/N`).
 *
 *   trt_hil [--link PATH] [--tel-link PATH] [--info PATH] [--telemetry] [--unplug-ms MS]
 *           [--max-s S] [-f HZ] [-m MCU] fw.elf
 *   --link PATH      keep a symlink PATH -> the UART1 pty slave (a stable name, as udev's
 *                    /dev/serial/by-id; it is updated when the pty is replaced, see SIGUSR1)
 *   --tel-link PATH  the same for the UART0 pty (implies --telemetry)
 *   --info PATH      write "hil=/dev/pts/N" (and "telemetry=/dev/pts/M") lines, then rename
 *                    into place atomically, once the ptys exist; rewritten after a replug
 *   --unplug-ms MS   SIGUSR1 "pulls the cable": the UART1 pty master is closed (the bridge
 *                    sees a hang-up), the MCU keeps running; after MS ms of wall time a new pty
 *                    is created, the symlink and info file are updated (default 300)
 *   --max-s S        stop after S simulated seconds (default: until SIGTERM / SIGINT)
 * stdout: "HIL pty: /dev/pts/N" (and "TELEMETRY pty: ...") lines, flushed, after each (re)open.
 * stderr at exit: cycles, simulated seconds, bytes each way, replugs.
 *
 * Each pty is put in raw mode and the harness keeps its own slave fd open, so a port that the
 * bridge has not opened yet (or closed) neither echoes nor returns EIO; while nobody reads,
 * firmware output beyond the pty buffer is dropped (as a UART with no cable would).
 * Host bytes are pushed into the simulated UART as its receive FIFO accepts them (XON/XOFF irqs),
 * so the firmware sees them at the configured baud rate (as in trt_simavr.c).
 *
 * Pacing: the plant is lock-step (it waits for every HIL_ACTUATOR_CONTROLS), and the MCU must
 * not run ahead of it, or the firmware would count loops without a HIL frame that the plant
 * never had time to send. The harness reads time_usec of every HIL_SENSOR the host sends and
 * lets the MCU run to at most LEAD_PERIODS control periods past that time (time offset taken
 * at the first frame, and moved up if the MCU is past the bound when a frame arrives, so the
 * bound never holds the MCU back after a gap); idle cycles are skipped (no wall-clock sleep).
 * A frame not yet answered (no HIL_ACTUATOR_CONTROLS out since it came) lets the MCU run up to
 * OWED_PERIODS past its arrival whatever the bound: receiving it, waiting for the next loop and
 * the loop's work take up to about 2.3 periods, more than one period of plant time.
 * While no HIL_SENSOR comes for GRACE_S of wall time (before the first one, a pulled cable, a
 * stalled host), the bound moves on at real time instead, as a real board's clock would.
 * At the bound the harness waits in poll() for host bytes.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "sim_uart.h"

typedef struct {
    int used;
    char name;
    int master, slave; /* pty fds (-1 while unplugged) */
    char path[128];
    const char *link;
    sim_rxq_t rx; /* host -> AVR */
    unsigned char ob[4096];
    size_t on;
    unsigned long long rx_bytes, tx, dropped;
} pty_link_t;

static pty_link_t links[2];
static volatile sig_atomic_t stop_flag, unplug_flag;
static const char *info_path;

#define LEAD_PERIODS 2.5     /* control periods the MCU may run past the plant's HIL time */
#define CONTROL_HZ 300.0     /* the firmware's loop rate */
#define OWED_PERIODS 3.0     /* control periods an unanswered HIL_SENSOR may take */
#define GRACE_S 0.25         /* s of wall time without a HIL_SENSOR before real-time pacing */
#define MAVLINK_HIL_SENSOR 107u
#define MAVLINK_HIL_ACTUATOR_CONTROLS 93u

/* MAVLink 2 frame scanner for one message id: counts its frames and keeps the first 8 payload
 * bytes as time_usec (the first field of both HIL_SENSOR and HIL_ACTUATOR_CONTROLS). */
typedef struct {
    uint32_t msgid;        /* the message id counted */
    unsigned char hdr[10]; /* STX, len, incompat, compat, seq, sys, comp, msgid x3 */
    unsigned char pay[8];
    size_t n;              /* bytes of the current frame seen so far */
    size_t total;          /* its length (header + payload + crc + signature), 0 = unknown */
    int have_time;         /* a complete frame of msgid was seen since the last take */
    uint64_t time_usec;
    unsigned long frames;  /* frames of msgid seen */
} hil_scan_t;

static void hil_scan(hil_scan_t *sc, const unsigned char *buf, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        unsigned char c = buf[i];
        if (sc->n == 0 && c != 0xFD)
            continue; /* between frames */
        if (sc->n < sizeof sc->hdr)
            sc->hdr[sc->n] = c;
        else if (sc->n - sizeof sc->hdr < sizeof sc->pay)
            sc->pay[sc->n - sizeof sc->hdr] = c;
        sc->n++;
        if (sc->n == sizeof sc->hdr)
            sc->total = sizeof sc->hdr + sc->hdr[1] + 2 + ((sc->hdr[2] & 1) ? 13 : 0);
        if (sc->total && sc->n == sc->total) {
            uint32_t msgid = sc->hdr[7] | (uint32_t)sc->hdr[8] << 8 | (uint32_t)sc->hdr[9] << 16;
            if (msgid == sc->msgid) {
                uint64_t t = 0;
                size_t len = sc->hdr[1] < 8 ? sc->hdr[1] : 8; /* MAVLink 2 trims zero tails */
                for (size_t k = 0; k < len; k++)
                    t |= (uint64_t)sc->pay[k] << (8 * k);
                sc->time_usec = t;
                sc->have_time = 1;
                sc->frames++;
            }
            sc->n = 0;
            sc->total = 0;
        }
    }
}

static hil_scan_t scan = {.msgid = MAVLINK_HIL_SENSOR};                /* host -> MCU */
static hil_scan_t answers = {.msgid = MAVLINK_HIL_ACTUATOR_CONTROLS};  /* MCU -> host */

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int pty_open(pty_link_t *l)
{
    struct termios t;
    int m = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    const char *p;
    if (m < 0 || grantpt(m) || unlockpt(m) || !(p = ptsname(m))) {
        perror("trt_hil: posix_openpt");
        if (m >= 0)
            close(m);
        return -1;
    }
    snprintf(l->path, sizeof l->path, "%s", p);
    l->slave = open(l->path, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (l->slave < 0 || tcgetattr(l->slave, &t)) {
        perror("trt_hil: pty slave");
        close(m);
        return -1;
    }
    cfmakeraw(&t);
    tcsetattr(l->slave, TCSANOW, &t);
    l->master = m;
    if (l->link) {
        char tmp[512];
        snprintf(tmp, sizeof tmp, "%s.tmp%d", l->link, (int)getpid());
        unlink(tmp);
        if (symlink(l->path, tmp) || rename(tmp, l->link))
            perror("trt_hil: symlink");
    }
    return 0;
}

static void pty_close(pty_link_t *l)
{
    if (l->master >= 0)
        close(l->master);
    if (l->slave >= 0)
        close(l->slave);
    l->master = l->slave = -1;
    l->on = 0;
}

static void announce(void)
{
    if (links[1].master >= 0)
        printf("HIL pty: %s\n", links[1].path);
    if (links[0].used && links[0].master >= 0)
        printf("TELEMETRY pty: %s\n", links[0].path);
    fflush(stdout);
    if (info_path) {
        char tmp[512];
        FILE *f;
        snprintf(tmp, sizeof tmp, "%s.tmp", info_path);
        f = fopen(tmp, "w");
        if (!f) {
            perror("trt_hil: --info");
            return;
        }
        fprintf(f, "hil=%s\n", links[1].master >= 0 ? links[1].path : "");
        if (links[0].used)
            fprintf(f, "telemetry=%s\n", links[0].path);
        fprintf(f, "pid=%d\n", (int)getpid());
        fclose(f);
        rename(tmp, info_path);
    }
}

static void flush_out(pty_link_t *l)
{
    size_t off = 0;
    while (l->master >= 0 && off < l->on) {
        ssize_t w = write(l->master, l->ob + off, l->on - off);
        if (w < 0) {
            if (errno == EINTR)
                continue;
            break; /* EAGAIN (nobody reading, buffer full) or EIO: drop, as a loose cable */
        }
        off += (size_t)w;
    }
    l->dropped += l->on - off;
    l->tx += off;
    l->on = 0;
}

static void out_hook(struct avr_irq_t *irq, uint32_t value, void *param)
{
    pty_link_t *l = (pty_link_t *)param;
    (void)irq;
    if (l->master < 0) {
        l->dropped++;
        return;
    }
    l->ob[l->on++] = (unsigned char)value;
    if (l == &links[1])
        hil_scan(&answers, l->ob + l->on - 1, 1);
    if (l->on == sizeof l->ob)
        flush_out(l);
}

static void read_in(pty_link_t *l)
{
    unsigned char buf[4096];
    while (l->master >= 0) {
        size_t room = sim_rxq_room(&l->rx);
        ssize_t n;
        if (room == 0)
            break;
        n = read(l->master, buf, room < sizeof buf ? room : sizeof buf);
        if (n <= 0)
            break; /* EAGAIN: nothing; EIO cannot happen while we hold the slave open */
        sim_rxq_put(&l->rx, buf, (size_t)n);
        l->rx_bytes += (unsigned long long)n;
        if (l == &links[1])
            hil_scan(&scan, buf, (size_t)n);
    }
}

/* simavr's default sleep callback usleep()s the idle time to keep the MCU at wall-clock speed;
 * here idle cycles are skipped and the pacing bound (see the header) sets the speed. */
static void no_sleep(avr_t *avr, avr_cycle_count_t how_long)
{
    (void)avr;
    (void)how_long;
}

static void on_sig(int s)
{
    (void)s;
    stop_flag = 1;
}

static void on_usr1(int s)
{
    (void)s;
    unplug_flag = 1;
}

static void usage(const char *argv0)
{
    fprintf(stderr,
            "usage: %s [--link PATH] [--tel-link PATH] [--info PATH] [--telemetry]\n"
            "          [--unplug-ms MS] [--max-s S] [-f HZ] [-m MCU] fw.elf\n",
            argv0);
}

int main(int argc, char **argv)
{
    const char *mcu = "atmega2560", *elf = NULL;
    unsigned long freq = 16000000UL;
    double max_s = 0.0, unplug_ms = 300.0, replug_at = 0.0;
    unsigned long replugs = 0;
    avr_t *avr;
    struct sigaction sa;
    int i;

    memset(links, 0, sizeof links);
    for (i = 0; i < 2; i++)
        links[i].master = links[i].slave = -1;
    links[1].used = 1;
    for (i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "-m") && i + 1 < argc)
            mcu = argv[++i];
        else if (!strcmp(argv[i], "-f") && i + 1 < argc)
            freq = strtoul(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--max-s") && i + 1 < argc)
            max_s = atof(argv[++i]);
        else if (!strcmp(argv[i], "--link") && i + 1 < argc)
            links[1].link = argv[++i];
        else if (!strcmp(argv[i], "--tel-link") && i + 1 < argc) {
            links[0].link = argv[++i];
            links[0].used = 1;
        } else if (!strcmp(argv[i], "--telemetry"))
            links[0].used = 1;
        else if (!strcmp(argv[i], "--info") && i + 1 < argc)
            info_path = argv[++i];
        else if (!strcmp(argv[i], "--unplug-ms") && i + 1 < argc)
            unplug_ms = atof(argv[++i]);
        else if (argv[i][0] != '-' && !elf)
            elf = argv[i];
        else {
            usage(argv[0]);
            return 2;
        }
    }
    if (!elf) {
        usage(argv[0]);
        return 2;
    }
    avr = sim_load("trt_hil", elf, mcu, freq);
    if (!avr)
        return 1;
    sim_no_level_poll(avr);
    avr->sleep = no_sleep;

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_sig;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
    sa.sa_handler = on_usr1;
    sigaction(SIGUSR1, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    sim_uart_no_stdio(avr);
    for (i = 0; i < 2; i++) {
        pty_link_t *l = &links[i];
        if (!l->used)
            continue;
        l->name = (char)('0' + i);
        if (pty_open(l))
            return 1;
        sim_uart_attach(avr, l->name, &l->rx, out_hook, l);
    }
    announce();

    {
        avr_cycle_count_t max_cycles = max_s > 0 ? (avr_cycle_count_t)(max_s * (double)freq) : 0;
        int state = cpu_Running;
        double t_start = wall_s();
        const double cycles_per_period = (double)freq / CONTROL_HZ;
        double offset = 0.0;            /* MCU cycle of plant time 0 (set at the first frame) */
        int have_offset = 0;
        double bound = 0.0;             /* MCU cycle the plant's last HIL time allows */
        double bound_wall = t_start;    /* wall time of that frame (start: the boot) */
        avr_cycle_count_t last_cycle = 0;
        unsigned long waits = 0;
        unsigned long answered = 0;     /* answers.frames when the last HIL_SENSOR came */
        double owed_until = 0.0;        /* MCU cycle an unanswered frame may run to */
        while (!stop_flag) {
            int k;
            double now = wall_s();
            double creep = now - bound_wall - GRACE_S; /* s of real-time pacing after a gap */
            double allowed = bound + (creep > 0.0 ? creep * (double)freq : 0.0);
            if (answers.frames == answered && owed_until > allowed)
                allowed = owed_until; /* the last frame is not answered yet */
            if ((double)avr->cycle >= allowed && links[1].rx.qt == links[1].rx.qh) {
                /* at the bound with no host byte queued: wait for the plant (or the clock) */
                struct pollfd pf[2];
                int nf = 0;
                double wait_s = creep > 0.0 ? ((double)avr->cycle - allowed) / (double)freq
                                            : -creep;
                int ms = (int)(wait_s * 1e3) + 1;
                for (i = 0; i < 2; i++)
                    if (links[i].used && links[i].master >= 0) {
                        pf[nf].fd = links[i].master;
                        pf[nf].events = POLLIN;
                        nf++;
                    }
                poll(pf, (nfds_t)nf, ms > 50 ? 50 : ms);
                waits++;
            } else {
                for (k = 0; k < 2000; k++) {
                    state = avr_run(avr);
                    if (state == cpu_Done || state == cpu_Crashed)
                        break;
                }
                if (state == cpu_Done || state == cpu_Crashed)
                    break;
                if (avr->cycle < last_cycle)
                    sim_no_level_poll(avr); /* a (watchdog) reset turned the polling back on */
                last_cycle = avr->cycle;
            }
            if (unplug_flag) {
                unplug_flag = 0;
                if (links[1].master >= 0) {
                    pty_close(&links[1]);
                    replug_at = wall_s() + unplug_ms * 1e-3;
                    fprintf(stderr, "trt_hil: UART1 pty unplugged for %.0f ms\n", unplug_ms);
                }
            }
            if (links[1].master < 0 && replug_at > 0.0 && wall_s() >= replug_at) {
                replug_at = 0.0;
                if (pty_open(&links[1]) == 0) {
                    replugs++;
                    announce();
                }
            }
            for (i = 0; i < 2; i++) {
                pty_link_t *l = &links[i];
                if (!l->used)
                    continue;
                read_in(l);
                sim_rxq_push(&l->rx);
                if (l->on)
                    flush_out(l);
            }
            if (scan.have_time) {
                /* a HIL_SENSOR from the plant: the MCU may run LEAD_PERIODS past its time */
                double plant = (double)scan.time_usec * 1e-6 * (double)freq;
                scan.have_time = 0;
                if (!have_offset || offset + plant + LEAD_PERIODS * cycles_per_period
                                        < (double)avr->cycle)
                    offset = (double)avr->cycle - plant; /* first frame, or after a gap */
                have_offset = 1;
                bound = offset + plant + LEAD_PERIODS * cycles_per_period;
                bound_wall = wall_s();
                answered = answers.frames;
                owed_until = (double)avr->cycle + OWED_PERIODS * cycles_per_period;
            }
            if (max_cycles && avr->cycle >= max_cycles)
                break;
        }
        for (i = 0; i < 2; i++)
            if (links[i].used && links[i].on)
                flush_out(&links[i]);
        fprintf(stderr,
                "trt_hil: %llu cycles (%.3f s simulated in %.3f s wall), state %d, "
                "UART1 rx %llu tx %llu dropped %llu bytes, replugs %lu, pacing waits %lu\n",
                (unsigned long long)avr->cycle, (double)avr->cycle / (double)freq,
                wall_s() - t_start, state, links[1].rx_bytes, links[1].tx, links[1].dropped, replugs,
                waits);
    }
    for (i = 0; i < 2; i++) {
        if (links[i].link)
            unlink(links[i].link);
        pty_close(&links[i]);
    }
    if (info_path)
        unlink(info_path);
    return 0;
}
