/* link.h - MAVLink 2 link: channel 0 = UART0 telemetry (115200), channel 1 = UART1 HIL (1 Mbaud). */
#ifndef TRT_LINK_H
#define TRT_LINK_H
#include <stdint.h>

#include "mavlink_cfg.h"
#include "trt_core.h"

/* telemetry streams of UART0 whose rate MAV_CMD_SET_MESSAGE_INTERVAL sets (link.c STREAMS) */
enum { LINK_ST_ATTITUDE, LINK_ST_SYS_STATUS, LINK_ST_SERVO, LINK_ST_RC, LINK_ST_TIMING,
       LINK_NSTREAMS };
/* one-shot answers (MAV_CMD_REQUEST_MESSAGE and the older request commands), link_t.req bits;
 * the stream bits (1 << LINK_ST_*) request one instance of a stream message */
#define LINK_REQ_HEARTBEAT 0x20u
#define LINK_REQ_AUTOPILOT_VERSION 0x40u
#define LINK_REQ_PROTOCOL_VERSION 0x80u
#define LINK_REQ_MESSAGE_INTERVAL 0x100u

typedef struct {
    /* inputs collected from the links since the last control step */
    uint8_t hil;           /* HIL mode (latched: first HIL_SENSOR while disarmed) */
    uint8_t imu_ok;        /* the MPU6050 answered at boot (main.c) */
    uint8_t hil_chan;      /* channel of the HIL peer */
    uint8_t hil_new;       /* a HIL_SENSOR is waiting in hil_gyro/hil_acc */
    uint8_t hil_fresh;     /* ... and its time_usec passed the freshness rule (link.c) */
    uint64_t hil_time_us;  /* time_usec of the last HIL_SENSOR received (echoed in the reply) */
    float hil_gyro[3], hil_acc[3]; /* converted to body FLU */
    uint8_t hil_answered;  /* hil_reply holds the answer to hil_time_us */
    uint16_t hil_dups;     /* resent HIL_SENSOR frames (answered from the cache) */
    mavlink_hil_actuator_controls_t hil_reply; /* last HIL_ACTUATOR_CONTROLS sent */
    /* sensor freshness (link_sensor_loop): every sample source, HIL or the MPU6050 */
    trt_fresh_t fresh;     /* the rule's state: last used stamp, clock, age */
    uint16_t rej_time;     /* HIL samples rejected by time (not newer / in the future) */
    uint16_t rej_since;    /* samples rejected since the last used one (the failsafe text) */
    uint8_t rc_new;
    uint16_t rc_us[8];
    int8_t arm_cmd;        /* TRT_ARM / TRT_DISARM / TRT_DISARM_FORCE for the next step */
    uint8_t ack_pending;   /* arm_cmd's COMMAND_ACK waits for the state machine's result */
    uint8_t ack_chan, ack_sys, ack_comp;
    uint8_t stall;         /* test hook: stop kicking the watchdog */
    uint8_t reboot;
    uint16_t rx_errors;    /* frames the parser rejected (CRC, impossible header) */
    /* parameter streaming */
    int16_t param_next;    /* next index of a PARAM_REQUEST_LIST stream, -1 idle */
    uint8_t param_chan;
    /* telemetry inputs */
    uint8_t reset_cause;
    uint32_t loop_cyc, ctrl_cyc, est_cyc; /* maxima over the last report window (32 bit) */
    uint32_t link_cyc, tx_cyc;            /* link_poll (receive) and telemetry/HIL send maxima */
    uint32_t load_cyc;                    /* loop maximum since the last SYS_STATUS */
    uint16_t overruns;
    /* telemetry schedule: slot = loop index within the second; time_boot_ms kept by counting */
    uint16_t slot;
    uint16_t ms_frac;
    uint32_t ms;
    uint16_t period[LINK_NSTREAMS]; /* stream periods in loops, 0 = off */
    uint16_t count[LINK_NSTREAMS];  /* loops to the next one */
    uint8_t due;                    /* streams due (bit 1 << LINK_ST_*) */
    uint16_t req;                   /* one-shot answers pending (LINK_REQ_*, stream bits) */
    uint8_t req_chan;               /* where the one-shot answers go */
    uint32_t req_interval_id;       /* the message id of a pending MESSAGE_INTERVAL */
    uint8_t timing_k;               /* next NAMED_VALUE_INT of a timing burst (6 = none) */
    int32_t report[6];     /* LOOP_CYC CTRL_CYC EST_CYC OVERRUN LINK_CYC TX_CYC, one per loop */
    uint16_t ev_pending;   /* state-machine events not yet sent as STATUSTEXT (one per loop) */
} link_t;

void link_init(link_t *l, uint8_t reset_cause);
void link_poll(link_t *l, trt_fc_t *fc);                  /* parse received bytes */
/* end of the loop's sensor part: used = a sample went into the estimator; a rejected one
 * (present but not used) is counted; the age and the time allowance advance */
void link_sensor_loop(link_t *l, uint8_t used, uint8_t rejected);
uint8_t link_sensor_lost(const link_t *l, const trt_fc_t *fc);
void link_arm_ack(link_t *l, trt_fc_t *fc);               /* after the state machine ran */
void link_send_hil(link_t *l, const trt_fc_out_t *o);     /* HIL_ACTUATOR_CONTROLS */
void link_telemetry(link_t *l, trt_fc_t *fc, const trt_fc_out_t *o);
void link_statustext(uint8_t chan, uint8_t severity, const char *text);
#endif
