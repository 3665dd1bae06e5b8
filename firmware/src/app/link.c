/* link.c - MAVLink 2 messages of the flight controller (see docs/FIRMWARE.md, "Links", and
 * docs/GROUND_STATION.md for what a ground station gets). */
#include "link.h"

#include <string.h>

#include <avr/pgmspace.h>

#include "hal_uart.h"
#include "hal_wdt.h"
#include "mavlink_cfg.h"
#include "trt_gains.h"
#include "trt_version.h"

#define SYSID 1
#define COMPID MAV_COMP_ID_AUTOPILOT1
#define MAV_CMD_TRT_STALL MAV_CMD_USER_1 /* test hook (TRT_TEST_HOOKS): stall the loop */
#define DISARM_FORCE_MAGIC 21196.0f      /* MAV_CMD_COMPONENT_ARM_DISARM param2: force */
/* HEARTBEAT custom_mode: the flight mode, numbered as ArduCopter numbers its modes, so that
 * ground stations that name copter modes by number (MAVProxy, pymavlink's mode_string_v10)
 * show it by name */
#define MODE_STABILIZE 0 /* the pilot's mode: sticks -> roll, pitch, yaw rate, thrust */
#define MODE_LAND 9      /* FAILSAFE: level, open-loop descent, disarm when landed */
#define LOOP_HZ ((uint16_t)TRT_LOOP_HZ)
#define LOOP_BUDGET ((uint32_t)(F_CPU / (uint32_t)TRT_LOOP_HZ))
/* the link's own STATUSTEXT events, in link_t.ev_pending above the state machine's TRT_EV_*
 * bits: sent later by link_telemetry, so that an answer never loses its room in the TX ring
 * to a text */
#define LINK_EV_PARAM_RANGE 0x2000u
#define LINK_EV_PARAM_NAME 0x4000u
#define LINK_EV_ARM_PARAM 0x8000u

/* the messages the firmware receives (the parser's CRC_EXTRA and length table), the frequent
 * ones first; frames of other ids are skipped */
#define E(name) {MAVLINK_MSG_ID_##name, MAVLINK_MSG_ID_##name##_CRC, \
                 MAVLINK_MSG_ID_##name##_MIN_LEN, MAVLINK_MSG_ID_##name##_LEN, 0, 0, 0}
static const mavlink_msg_entry_t entries[] = {
    E(HIL_SENSOR), E(RC_CHANNELS_OVERRIDE), E(HEARTBEAT), E(COMMAND_LONG), E(COMMAND_INT),
    E(PARAM_REQUEST_READ), E(PARAM_REQUEST_LIST), E(PARAM_SET), E(MISSION_REQUEST_LIST),
    E(MISSION_COUNT), E(MISSION_CLEAR_ALL),
};

const mavlink_msg_entry_t *mavlink_get_msg_entry(uint32_t msgid)
{
    uint8_t i;
    for (i = 0; i < sizeof(entries) / sizeof(entries[0]); i++)
        if (entries[i].msgid == msgid)
            return &entries[i];
    return 0;
}

/* ---- lean MAVLink 2 receiver ------------------------------------------------------------------
 * The UART RX ISR fills a 256-byte ring (hal_avr.c). Per loop and channel the bytes are moved
 * into a linear frame buffer (hal_uart_read, one tight loop), then: find STX 0xFD; once the
 * 10-byte header is there, look the message id up in the table above (unknown id, unknown
 * incompat flags, an empty payload or one longer than the message's: not a frame, skip the STX
 * and rescan); wait until the frame is there (10-byte header + len + 2 CRC); X.25 CRC over
 * header[1..9] + payload + CRC_EXTRA in one loop; only a good frame is copied into rxm and
 * dispatched to handle() (pymavlink's mavlink_msg_*_decode). A bad CRC also skips just the STX,
 * so a false 0xFD inside garbage cannot swallow a real frame behind it. A signed frame ends at
 * its CRC: the 13 signature bytes (not checked, MAVLINK_NO_SIGNATURE_CHECK) are scanned like
 * any bytes between frames, so a frame that starts among them (a signature cut short) is
 * found. This replaces mavlink_parse_char(): the generic state machine cost ~450 cycles per
 * byte on the AVR. */
#define RXB 280 /* largest MAVLink 2 frame: 10 + 255 + 2 + 13 */
static uint8_t rxb[2][RXB];
static uint16_t rxn[2];
static uint8_t txbuf[MAVLINK_MAX_PACKET_LEN];
static mavlink_message_t rxm;

/* X.25 / CRC-16-MCRF4XX (MAVLink's crc_accumulate) by a 256-entry table in flash:
 * crc' = (crc >> 8) ^ T[(crc ^ b) & 0xFF], T[i] = 8 reflected steps of poly 0x8408 on i. */
static const uint16_t crc_tab[256] PROGMEM = {
    0x0000, 0x1189, 0x2312, 0x329B, 0x4624, 0x57AD, 0x6536, 0x74BF,
    0x8C48, 0x9DC1, 0xAF5A, 0xBED3, 0xCA6C, 0xDBE5, 0xE97E, 0xF8F7,
    0x1081, 0x0108, 0x3393, 0x221A, 0x56A5, 0x472C, 0x75B7, 0x643E,
    0x9CC9, 0x8D40, 0xBFDB, 0xAE52, 0xDAED, 0xCB64, 0xF9FF, 0xE876,
    0x2102, 0x308B, 0x0210, 0x1399, 0x6726, 0x76AF, 0x4434, 0x55BD,
    0xAD4A, 0xBCC3, 0x8E58, 0x9FD1, 0xEB6E, 0xFAE7, 0xC87C, 0xD9F5,
    0x3183, 0x200A, 0x1291, 0x0318, 0x77A7, 0x662E, 0x54B5, 0x453C,
    0xBDCB, 0xAC42, 0x9ED9, 0x8F50, 0xFBEF, 0xEA66, 0xD8FD, 0xC974,
    0x4204, 0x538D, 0x6116, 0x709F, 0x0420, 0x15A9, 0x2732, 0x36BB,
    0xCE4C, 0xDFC5, 0xED5E, 0xFCD7, 0x8868, 0x99E1, 0xAB7A, 0xBAF3,
    0x5285, 0x430C, 0x7197, 0x601E, 0x14A1, 0x0528, 0x37B3, 0x263A,
    0xDECD, 0xCF44, 0xFDDF, 0xEC56, 0x98E9, 0x8960, 0xBBFB, 0xAA72,
    0x6306, 0x728F, 0x4014, 0x519D, 0x2522, 0x34AB, 0x0630, 0x17B9,
    0xEF4E, 0xFEC7, 0xCC5C, 0xDDD5, 0xA96A, 0xB8E3, 0x8A78, 0x9BF1,
    0x7387, 0x620E, 0x5095, 0x411C, 0x35A3, 0x242A, 0x16B1, 0x0738,
    0xFFCF, 0xEE46, 0xDCDD, 0xCD54, 0xB9EB, 0xA862, 0x9AF9, 0x8B70,
    0x8408, 0x9581, 0xA71A, 0xB693, 0xC22C, 0xD3A5, 0xE13E, 0xF0B7,
    0x0840, 0x19C9, 0x2B52, 0x3ADB, 0x4E64, 0x5FED, 0x6D76, 0x7CFF,
    0x9489, 0x8500, 0xB79B, 0xA612, 0xD2AD, 0xC324, 0xF1BF, 0xE036,
    0x18C1, 0x0948, 0x3BD3, 0x2A5A, 0x5EE5, 0x4F6C, 0x7DF7, 0x6C7E,
    0xA50A, 0xB483, 0x8618, 0x9791, 0xE32E, 0xF2A7, 0xC03C, 0xD1B5,
    0x2942, 0x38CB, 0x0A50, 0x1BD9, 0x6F66, 0x7EEF, 0x4C74, 0x5DFD,
    0xB58B, 0xA402, 0x9699, 0x8710, 0xF3AF, 0xE226, 0xD0BD, 0xC134,
    0x39C3, 0x284A, 0x1AD1, 0x0B58, 0x7FE7, 0x6E6E, 0x5CF5, 0x4D7C,
    0xC60C, 0xD785, 0xE51E, 0xF497, 0x8028, 0x91A1, 0xA33A, 0xB2B3,
    0x4A44, 0x5BCD, 0x6956, 0x78DF, 0x0C60, 0x1DE9, 0x2F72, 0x3EFB,
    0xD68D, 0xC704, 0xF59F, 0xE416, 0x90A9, 0x8120, 0xB3BB, 0xA232,
    0x5AC5, 0x4B4C, 0x79D7, 0x685E, 0x1CE1, 0x0D68, 0x3FF3, 0x2E7A,
    0xE70E, 0xF687, 0xC41C, 0xD595, 0xA12A, 0xB0A3, 0x8238, 0x93B1,
    0x6B46, 0x7ACF, 0x4854, 0x59DD, 0x2D62, 0x3CEB, 0x0E70, 0x1FF9,
    0xF78F, 0xE606, 0xD49D, 0xC514, 0xB1AB, 0xA022, 0x92B9, 0x8330,
    0x7BC7, 0x6A4E, 0x58D5, 0x495C, 0x3DE3, 0x2C6A, 0x1EF1, 0x0F78,
};

/* always inlined: -Os otherwise makes it a call per byte (~10 cycles of call overhead) */
static inline __attribute__((always_inline)) uint16_t crc_byte(uint16_t crc, uint8_t b)
{
    return (uint16_t)((crc >> 8) ^ pgm_read_word(&crc_tab[(uint8_t)(crc ^ b)]));
}

static uint16_t crc_frame(const uint8_t *p, uint16_t n, uint8_t extra)
{
    uint16_t crc = X25_INIT_CRC;
    do {
        crc = crc_byte(crc, *p++);
    } while (--n);
    return crc_byte(crc, extra);
}

/* Lean MAVLink 2 sender for every message the firmware sends: the payload is the generated
 * struct (wire order, little-endian, packed), trailing zeros trimmed as
 * mavlink_finalize_message does, the CRC through the flash table (pymavlink's packers cost
 * ~10,000 cycles per message with the byte-wise crc_accumulate). */
static void send_fast(uint8_t chan, uint32_t msgid, const void *payload, uint8_t len,
                      uint8_t extra)
{
    const uint8_t *pl = (const uint8_t *)payload;
    uint8_t *f = txbuf, i;
    uint16_t crc;
    mavlink_status_t *st = mavlink_get_channel_status(chan);
    while (len > 1 && pl[len - 1] == 0)
        len--;
    if (hal_uart_tx_free(chan) < (uint16_t)(len + MAVLINK_NUM_NON_PAYLOAD_BYTES))
        return;
    f[0] = MAVLINK_STX;
    f[1] = len;
    f[2] = 0;
    f[3] = 0;
    f[4] = st->current_tx_seq++;
    f[5] = SYSID;
    f[6] = COMPID;
    f[7] = (uint8_t)msgid;
    f[8] = (uint8_t)(msgid >> 8);
    f[9] = (uint8_t)(msgid >> 16);
    /* CRC over header[1..9] then the payload where it is (no copy), then CRC_EXTRA */
    crc = X25_INIT_CRC;
    for (i = 1; i < MAVLINK_NUM_HEADER_BYTES; i++)
        crc = crc_byte(crc, f[i]);
    for (i = 0; i < len; i++)
        crc = crc_byte(crc, pl[i]);
    crc = crc_byte(crc, extra);
    f[MAVLINK_NUM_HEADER_BYTES] = (uint8_t)crc;
    f[MAVLINK_NUM_HEADER_BYTES + 1] = (uint8_t)(crc >> 8);
    hal_uart_write(chan, f, MAVLINK_NUM_HEADER_BYTES);
    hal_uart_write(chan, pl, len);
    hal_uart_write(chan, f + MAVLINK_NUM_HEADER_BYTES, MAVLINK_NUM_CHECKSUM_BYTES);
}

#define SEND(chan, NAME, p) send_fast((chan), MAVLINK_MSG_ID_##NAME, (p), \
                                     MAVLINK_MSG_ID_##NAME##_LEN, MAVLINK_MSG_ID_##NAME##_CRC)


#define SEND(chan, NAME, p) send_fast((chan), MAVLINK_MSG_ID_##NAME, (p), \
                                     MAVLINK_MSG_ID_##NAME##_LEN, MAVLINK_MSG_ID_##NAME##_CRC)
/* bytes a message needs in the TX ring (full payload, before the zero trim) */
#define ROOM(NAME) (MAVLINK_MSG_ID_##NAME##_LEN + MAVLINK_NUM_NON_PAYLOAD_BYTES)

void link_statustext(uint8_t chan, uint8_t severity, const char *text)
{
    mavlink_statustext_t t;
    memset(&t, 0, sizeof t);
    t.severity = severity;
    strncpy(t.text, text, sizeof t.text);
    SEND(chan, STATUSTEXT, &t);
}

/* default stream periods in loops (300 Hz): ATTITUDE 150 Hz, SYS_STATUS 1 Hz,
 * SERVO_OUTPUT_RAW and RC_CHANNELS 10 Hz, the timing NAMED_VALUE_INTs 2 Hz; the first counts
 * spread them over the second */
static const uint32_t STREAM_ID[LINK_NSTREAMS] = {
    MAVLINK_MSG_ID_ATTITUDE, MAVLINK_MSG_ID_SYS_STATUS, MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
    MAVLINK_MSG_ID_RC_CHANNELS, MAVLINK_MSG_ID_NAMED_VALUE_INT};
static const uint16_t STREAM_DEFAULT[LINK_NSTREAMS] = {2, 300, 30, 30, 150};
static const uint16_t STREAM_MIN[LINK_NSTREAMS] = {2, 2, 2, 2, 12}; /* timing: 6 messages */
static const uint16_t STREAM_FIRST[LINK_NSTREAMS] = {2, 25, 5, 15, 7};

void link_init(link_t *l, uint8_t reset_cause)
{
    uint8_t i;
    memset(l, 0, sizeof *l);
    l->param_next = -1;
    l->reset_cause = reset_cause;
    l->timing_k = 6;
    trt_fresh_init(&l->fresh, TRT_LOOP_HZ);
    for (i = 0; i < LINK_NSTREAMS; i++) {
        l->period[i] = STREAM_DEFAULT[i];
        l->count[i] = STREAM_FIRST[i];
    }
}

static int8_t stream_of(uint32_t id)
{
    int8_t i;
    for (i = 0; i < LINK_NSTREAMS; i++)
        if (STREAM_ID[i] == id)
            return i;
    return -1;
}

/* ---- sensor samples: the freshness and validity rule --------------------------------------
 * A sample is used only if its values are finite and in range (trt_att_update) and, for a
 * HIL_SENSOR, its time_usec passes trt_fresh_check (newer than the last used sample's, at most
 * a period and a half past the board's own clock). Anything else is rejected and counted; it
 * moves neither the filter nor the rule's clock or age, so a stream that is silent or delivers
 * only rejected samples for fs_rc_timeout_s puts the board in FAILSAFE (link_sensor_lost). */
void link_sensor_loop(link_t *l, uint8_t used, uint8_t rejected)
{
    if (used)
        l->rej_since = 0;
    else if (rejected && l->rej_since < 0xFFFF)
        l->rej_since++;
    trt_fresh_loop(&l->fresh, used, l->hil, l->hil_time_us);
}

uint8_t link_sensor_lost(const link_t *l, const trt_fc_t *fc)
{
    return l->fresh.age >= fc->fsm.timeout_ticks;
}

/* ---- answers ------------------------------------------------------------------------------- */
static void param_value(uint8_t chan, const trt_fc_t *fc, uint16_t idx)
{
    char name[TRT_PARAM_NAME_LEN + 1];
    mavlink_param_value_t v;
    trt_param_name(idx, name);
    memset(&v, 0, sizeof v);
    memcpy(v.param_id, name, sizeof v.param_id); /* 16 chars, not necessarily terminated */
    v.param_value = trt_param_get(fc, idx);
    v.param_type = MAV_PARAM_TYPE_REAL32;
    v.param_count = trt_param_count();
    v.param_index = idx;
    SEND(chan, PARAM_VALUE, &v);
}

static void param_error(uint8_t chan, const mavlink_message_t *m, const char *id, int16_t idx,
                        uint8_t error)
{
    mavlink_param_error_t e;
    memset(&e, 0, sizeof e);
    e.target_system = m->sysid;
    e.target_component = m->compid;
    memcpy(e.param_id, id, sizeof e.param_id);
    e.param_index = idx;
    e.error = error;
    SEND(chan, PARAM_ERROR, &e);
}

static void command_ack(uint8_t chan, uint16_t cmd, uint8_t result, uint8_t sys, uint8_t comp)
{
    mavlink_command_ack_t a;
    memset(&a, 0, sizeof a);
    a.command = cmd;
    a.result = result;
    a.target_system = sys;
    a.target_component = comp;
    SEND(chan, COMMAND_ACK, &a);
}

static void mission_ack(uint8_t chan, const mavlink_message_t *m, uint8_t type, uint8_t mtype)
{
    mavlink_mission_ack_t a;
    memset(&a, 0, sizeof a);
    a.target_system = m->sysid;
    a.target_component = m->compid;
    a.type = type;
    a.mission_type = mtype;
    SEND(chan, MISSION_ACK, &a);
}

/* addressed to this board: its own system/component, or broadcast (0) */
static uint8_t for_us(uint8_t sys, uint8_t comp)
{
    return (sys == SYSID || sys == 0) && (comp == COMPID || comp == 0);
}

/* a float command parameter that holds a message id (0 .. 2^24 - 1, integral), else -1 */
static int32_t msg_id_param(float p)
{
    int32_t id;
    if (!(p >= 0.0f && p < 16777216.0f))
        return -1; /* also NaN */
    id = (int32_t)p;
    return (float)id == p ? id : -1;
}

/* MAV_CMD_SET_MESSAGE_INTERVAL: interval_us -1 off, 0 default, > 0 the interval */
static uint8_t set_interval(link_t *l, float id_p, float us)
{
    int32_t id = msg_id_param(id_p);
    int8_t s = id < 0 ? -1 : stream_of((uint32_t)id);
    uint16_t period;
    if (s < 0 || !(us >= -1.0f))
        return MAV_RESULT_DENIED; /* not a stream of this board (HEARTBEAT is fixed at 1 Hz) */
    if (us == -1.0f) {
        period = 0;
    } else if (us == 0.0f) {
        period = STREAM_DEFAULT[s];
    } else if (us < 0.0f) {
        return MAV_RESULT_DENIED;
    } else {
        float loops = us * (TRT_LOOP_HZ * 1e-6f) + 0.5f;
        period = loops >= 65535.0f ? 65535 : (uint16_t)loops;
        if (period < STREAM_MIN[s])
            period = STREAM_MIN[s];
    }
    l->period[s] = period;
    l->count[s] = period;
    l->due &= (uint8_t)~(1u << s);
    return MAV_RESULT_ACCEPTED;
}

/* PROTOCOL_VERSION (#300) is deprecated in the current common.xml (2025-11), and the one the
 * build's pymavlink ships no longer has it, so it is framed here from its definition: version,
 * min_version, max_version (uint16), spec_version_hash[8], library_version_hash[8] */
#define PROTOCOL_VERSION_ID 300
#define PROTOCOL_VERSION_LEN 22
#define PROTOCOL_VERSION_CRC 217
static void protocol_version(uint8_t chan)
{
    const int64_t hash = MAVLINK_PRIMARY_XML_HASH;
    uint8_t v[PROTOCOL_VERSION_LEN];
    memset(v, 0, sizeof v);
    v[0] = 200; /* version 2.0 x 100 (little-endian uint16) */
    v[2] = 200; /* min_version: MAVLink 2 only, the parser takes no MAVLink 1 frames */
    v[4] = 200; /* max_version */
    memcpy(v + 6, &hash, 8); /* spec_version_hash: the generated common.xml's */
    send_fast(chan, PROTOCOL_VERSION_ID, v, PROTOCOL_VERSION_LEN, PROTOCOL_VERSION_CRC);
}

/* MAV_CMD_REQUEST_MESSAGE (and the older requests): ACCEPTED and the answer queued */
static uint8_t request(link_t *l, uint8_t chan, float id_p, float p2)
{
    int32_t id = msg_id_param(id_p);
    int8_t s;
    uint16_t bit;
    if (id < 0)
        return MAV_RESULT_DENIED;
    switch (id) {
    case MAVLINK_MSG_ID_HEARTBEAT: bit = LINK_REQ_HEARTBEAT; break;
    case MAVLINK_MSG_ID_SYS_STATUS: bit = 1u << LINK_ST_SYS_STATUS; break;
    case MAVLINK_MSG_ID_AUTOPILOT_VERSION: bit = LINK_REQ_AUTOPILOT_VERSION; break;
    case PROTOCOL_VERSION_ID: bit = LINK_REQ_PROTOCOL_VERSION; break;
    case MAVLINK_MSG_ID_MESSAGE_INTERVAL: {
        int32_t of = msg_id_param(p2);
        if (of < 0)
            return MAV_RESULT_DENIED;
        l->req_interval_id = (uint32_t)of;
        bit = LINK_REQ_MESSAGE_INTERVAL;
        break;
    }
    default:
        s = stream_of((uint32_t)id);
        if (s < 0)
            return MAV_RESULT_DENIED; /* not a message this board sends */
        l->due |= (uint8_t)(1u << s); /* one more instance in the UART0 stream */
        return MAV_RESULT_ACCEPTED;
    }
    l->req |= bit;
    l->req_chan = chan;
    return MAV_RESULT_ACCEPTED;
}

static void command(link_t *l, trt_fc_t *fc, uint8_t chan, const mavlink_message_t *m,
                    const mavlink_command_long_t *c)
{
    uint8_t res = MAV_RESULT_ACCEPTED;
    switch (c->command) {
    case MAV_CMD_COMPONENT_ARM_DISARM:
        if (c->param1 == 1.0f) {
            l->arm_cmd = TRT_ARM;
        } else if (c->param1 == 0.0f) {
            l->arm_cmd = c->param2 == DISARM_FORCE_MAGIC ? TRT_DISARM_FORCE : TRT_DISARM;
        } else {
            l->ev_pending |= LINK_EV_ARM_PARAM;
            res = MAV_RESULT_DENIED;
            break;
        }
        /* the answer is the state machine's: COMMAND_ACK after its next step (link_arm_ack) */
        l->ack_pending = 1;
        l->ack_chan = chan;
        l->ack_sys = m->sysid;
        l->ack_comp = m->compid;
        return;
    case MAV_CMD_REQUEST_MESSAGE:
        res = request(l, chan, c->param1, c->param2);
        break;
    case MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        res = request(l, chan, (float)MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0.0f);
        break;
    case MAV_CMD_REQUEST_PROTOCOL_VERSION:
        res = request(l, chan, (float)PROTOCOL_VERSION_ID, 0.0f);
        break;
    case MAV_CMD_SET_MESSAGE_INTERVAL:
        res = set_interval(l, c->param1, c->param2);
        break;
    case MAV_CMD_GET_MESSAGE_INTERVAL:
        res = request(l, chan, (float)MAVLINK_MSG_ID_MESSAGE_INTERVAL, c->param1);
        break;
    case MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN:
        if (c->param1 != 1.0f)
            res = MAV_RESULT_UNSUPPORTED; /* only "reboot the autopilot" */
        else if (fc->fsm.state == TRT_DISARMED)
            l->reboot = 1;
        else
            res = MAV_RESULT_DENIED;
        break;
#ifdef TRT_TEST_HOOKS
    case MAV_CMD_TRT_STALL:
        l->stall = 1;
        break;
#endif
    default:
        res = MAV_RESULT_UNSUPPORTED;
        break;
    }
    command_ack(chan, c->command, res, m->sysid, m->compid);
}

void link_arm_ack(link_t *l, trt_fc_t *fc)
{
    static const uint8_t RESULT[4] = {MAV_RESULT_FAILED, MAV_RESULT_ACCEPTED,
                                      MAV_RESULT_TEMPORARILY_REJECTED, MAV_RESULT_DENIED};
    uint8_t r = fc->fsm.cmd_result;
    if (!l->ack_pending || r == TRT_CMD_NONE)
        return;
    command_ack(l->ack_chan, MAV_CMD_COMPONENT_ARM_DISARM, RESULT[r & 3], l->ack_sys,
                l->ack_comp);
    l->ack_pending = 0;
    fc->fsm.cmd_result = TRT_CMD_NONE;
}

static void handle(link_t *l, trt_fc_t *fc, uint8_t chan, const mavlink_message_t *m)
{
    switch (m->msgid) {
    case MAVLINK_MSG_ID_HIL_SENSOR: {
        mavlink_hil_sensor_t s;
        if (!l->hil && fc->fsm.state != TRT_DISARMED)
            break; /* HIL can only be entered while disarmed */
        mavlink_msg_hil_sensor_decode(m, &s);
        if (l->hil && s.time_usec == l->hil_time_us) {
            /* a resent frame: never a second controller step for the same sample */
            if (!l->hil_new && l->hil_answered) {
                send_fast(chan, MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS, &l->hil_reply,
                          MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS_LEN,
                          MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS_CRC); /* the cached answer */
            }
            l->hil_dups++;
            break; /* (pending, not answered yet: the answer is on its way) */
        }
        if (!l->hil) {
            l->hil = 1;
            link_statustext(0, MAV_SEVERITY_NOTICE, "HIL mode: sensors from HIL_SENSOR");
        }
        l->hil_chan = chan;
        l->hil_time_us = s.time_usec;
        l->hil_fresh = trt_fresh_check(&l->fresh, s.time_usec) == TRT_SAMPLE_USE;
        l->hil_answered = 0;
        /* MAVLink FRD -> body FLU: (x, -y, -z) */
        l->hil_acc[0] = s.xacc;
        l->hil_acc[1] = -s.yacc;
        l->hil_acc[2] = -s.zacc;
        l->hil_gyro[0] = s.xgyro;
        l->hil_gyro[1] = -s.ygyro;
        l->hil_gyro[2] = -s.zgyro;
        l->hil_new = 1;
        break;
    }
    case MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE: {
        mavlink_rc_channels_override_t r;
        uint16_t v[8];
        uint8_t i, ok = 1;
        mavlink_msg_rc_channels_override_decode(m, &r);
        if (!for_us(r.target_system, r.target_component))
            break;
        v[0] = r.chan1_raw; v[1] = r.chan2_raw; v[2] = r.chan3_raw; v[3] = r.chan4_raw;
        v[4] = r.chan5_raw; v[5] = r.chan6_raw; v[6] = r.chan7_raw; v[7] = r.chan8_raw;
        for (i = 0; i < 4; i++)
            if (v[i] < 800 || v[i] > 2200)
                ok = 0;
        if (!ok)
            break; /* not a valid frame: does not refresh the RC timeout */
        for (i = 4; i < 8; i++)
            if (v[i] < 800 || v[i] > 2200)
                v[i] = 1500;
        memcpy(l->rc_us, v, sizeof v);
        l->rc_new = 1;
        break;
    }
    case MAVLINK_MSG_ID_COMMAND_LONG: {
        mavlink_command_long_t c;
        mavlink_msg_command_long_decode(m, &c);
        if (for_us(c.target_system, c.target_component))
            command(l, fc, chan, m, &c);
        break;
    }
    case MAVLINK_MSG_ID_COMMAND_INT: {
        mavlink_command_int_t ci;
        mavlink_command_long_t c;
        mavlink_msg_command_int_decode(m, &ci);
        if (!for_us(ci.target_system, ci.target_component))
            break;
        c.param1 = ci.param1;
        c.param2 = ci.param2;
        c.param3 = ci.param3;
        c.param4 = ci.param4;
        c.param5 = (float)ci.x;
        c.param6 = (float)ci.y;
        c.param7 = ci.z;
        c.command = ci.command;
        command(l, fc, chan, m, &c);
        break;
    }
    case MAVLINK_MSG_ID_PARAM_REQUEST_LIST: {
        mavlink_param_request_list_t p;
        mavlink_msg_param_request_list_decode(m, &p);
        if (!for_us(p.target_system, p.target_component))
            break;
        l->param_next = 0;
        l->param_chan = chan;
        break;
    }
    case MAVLINK_MSG_ID_PARAM_REQUEST_READ: {
        mavlink_param_request_read_t p;
        int idx;
        mavlink_msg_param_request_read_decode(m, &p);
        if (!for_us(p.target_system, p.target_component))
            break;
        idx = p.param_index >= 0 ? p.param_index : trt_param_find(p.param_id);
        if (idx >= 0 && idx < (int)trt_param_count())
            param_value(chan, fc, (uint16_t)idx);
        else
            param_error(chan, m, p.param_id, p.param_index, MAV_PARAM_ERROR_DOES_NOT_EXIST);
        break;
    }
    case MAVLINK_MSG_ID_PARAM_SET: {
        mavlink_param_set_t p;
        int idx;
        mavlink_msg_param_set_decode(m, &p);
        if (!for_us(p.target_system, p.target_component))
            break;
        idx = trt_param_find(p.param_id);
        if (idx < 0) {
            param_error(chan, m, p.param_id, -1, MAV_PARAM_ERROR_DOES_NOT_EXIST);
            l->ev_pending |= LINK_EV_PARAM_NAME;
            break;
        }
        if (trt_param_set(fc, (uint16_t)idx, p.param_value) != 0) {
            param_error(chan, m, p.param_id, (int16_t)idx, MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE);
            l->ev_pending |= LINK_EV_PARAM_RANGE;
        }
        param_value(chan, fc, (uint16_t)idx); /* the value now in effect (old if refused) */
        break;
    }
    case MAVLINK_MSG_ID_MISSION_REQUEST_LIST: {
        /* no mission storage: every list (mission, fence, rally) is empty */
        mavlink_mission_request_list_t r;
        mavlink_mission_count_t n;
        mavlink_msg_mission_request_list_decode(m, &r);
        if (!for_us(r.target_system, r.target_component))
            break;
        memset(&n, 0, sizeof n);
        n.target_system = m->sysid;
        n.target_component = m->compid;
        n.mission_type = r.mission_type;
        SEND(chan, MISSION_COUNT, &n);
        break;
    }
    case MAVLINK_MSG_ID_MISSION_COUNT: { /* an upload: only an empty one fits */
        mavlink_mission_count_t n;
        mavlink_msg_mission_count_decode(m, &n);
        if (for_us(n.target_system, n.target_component))
            mission_ack(chan, m, n.count ? MAV_MISSION_NO_SPACE : MAV_MISSION_ACCEPTED,
                        n.mission_type);
        break;
    }
    case MAVLINK_MSG_ID_MISSION_CLEAR_ALL: {
        mavlink_mission_clear_all_t c;
        mavlink_msg_mission_clear_all_decode(m, &c);
        if (for_us(c.target_system, c.target_component))
            mission_ack(chan, m, MAV_MISSION_ACCEPTED, c.mission_type);
        break;
    }
    default:
        break; /* HEARTBEAT of a ground station: nothing to do */
    }
}

static void rx_channel(link_t *l, trt_fc_t *fc, uint8_t chan)
{
    uint8_t *b = rxb[chan];
    uint16_t n = rxn[chan], p = 0;
    n += hal_uart_read(chan, b + n, (uint16_t)(RXB - n));
    for (;;) {
        const mavlink_msg_entry_t *e;
        uint16_t total, crc;
        uint8_t len;
        uint32_t id;
        while (p < n && b[p] != MAVLINK_STX)
            p++;
        if (n - p < MAVLINK_NUM_HEADER_BYTES)
            break;
        len = b[p + 1];
        id = (uint32_t)b[p + 7] | ((uint32_t)b[p + 8] << 8) | ((uint32_t)b[p + 9] << 16);
        e = mavlink_get_msg_entry(id);
        if (!e || (b[p + 2] & ~MAVLINK_IFLAG_MASK) || len == 0 || len > e->max_msg_len) {
            /* not a message we know, or an impossible header: skip the STX, rescan */
            if (e && l->rx_errors < 0xFFFF)
                l->rx_errors++;
            p++;
            continue;
        }
        total = (uint16_t)(MAVLINK_NUM_HEADER_BYTES + len + MAVLINK_NUM_CHECKSUM_BYTES);
        if (n - p < total)
            break; /* incomplete: wait for the rest */
        crc = crc_frame(b + p + 1, (uint16_t)(MAVLINK_CORE_HEADER_LEN + len), e->crc_extra);
        if ((uint8_t)crc != b[p + 10 + len] || (uint8_t)(crc >> 8) != b[p + 11 + len]) {
            if (l->rx_errors < 0xFFFF)
                l->rx_errors++;
            p++;
            continue;
        }
        rxm.magic = MAVLINK_STX;
        rxm.len = len;
        rxm.incompat_flags = b[p + 2];
        rxm.compat_flags = b[p + 3];
        rxm.seq = b[p + 4];
        rxm.sysid = b[p + 5];
        rxm.compid = b[p + 6];
        rxm.msgid = id;
        rxm.checksum = crc;
        memcpy(_MAV_PAYLOAD_NON_CONST(&rxm), b + p + 10, len);
        if (len < e->max_msg_len) /* MAVLink 2 trims trailing zeros: restore them */
            memset(_MAV_PAYLOAD_NON_CONST(&rxm) + len, 0, e->max_msg_len - len);
        p += total; /* a signature after it is skipped by the scan for the next STX */
        handle(l, fc, chan, &rxm);
    }
    /* keep the unparsed tail at the start of the buffer */
    if (p) {
        n -= p;
        memmove(b, b + p, n);
    }
    rxn[chan] = n;
}

void link_poll(link_t *l, trt_fc_t *fc)
{
    rx_channel(l, fc, 0);
    rx_channel(l, fc, 1);
}

static const float SMALL_F[4] = {0.0f, 1.0f, 2.0f, 3.0f};

void link_send_hil(link_t *l, const trt_fc_out_t *o)
{
    mavlink_hil_actuator_controls_t *hp = &l->hil_reply; /* built in place: the cache */
    uint8_t i;
    memset(hp, 0, sizeof *hp);
    hp->time_usec = l->hil_time_us;
    hp->mode = MAV_MODE_FLAG_HIL_ENABLED | MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    for (i = 0; i < 6; i++)
        hp->controls[i] = o->u[i];
    hp->controls[6] = SMALL_F[o->state < 3 ? o->state : 3]; /* no int -> float conversion */
    hp->controls[7] = SMALL_F[o->sat ? 1 : 0];
    if (o->state != TRT_DISARMED)
        hp->mode |= MAV_MODE_FLAG_SAFETY_ARMED;
    /* kept: a resent HIL_SENSOR with this time_usec gets it again */
    l->hil_answered = 1;
    SEND(l->hil_chan, HIL_ACTUATOR_CONTROLS, hp);
}

/* ---- telemetry ------------------------------------------------------------------------------ */
static void heartbeat(uint8_t chan, const link_t *l, const trt_fc_t *fc)
{
    uint8_t st = fc->fsm.state;
    mavlink_heartbeat_t h;
    h.base_mode = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED |
                  MAV_MODE_FLAG_MANUAL_INPUT_ENABLED;
    if (st != TRT_DISARMED)
        h.base_mode |= MAV_MODE_FLAG_SAFETY_ARMED;
    if (l->hil)
        h.base_mode |= MAV_MODE_FLAG_HIL_ENABLED;
    h.system_status = MAV_STATE_STANDBY;
    if (st == TRT_ARMED)
        h.system_status = MAV_STATE_ACTIVE;
    else if (st == TRT_FAILSAFE)
        h.system_status = MAV_STATE_CRITICAL;
    else if (!fc->att.ready && !link_sensor_lost(l, fc))
        h.system_status = MAV_STATE_CALIBRATING; /* samples arrive, calibration not done */
    h.custom_mode = st == TRT_FAILSAFE ? MODE_LAND : MODE_STABILIZE;
    h.type = MAV_TYPE_TRICOPTER;
    h.autopilot = MAV_AUTOPILOT_GENERIC;
    h.mavlink_version = MAVLINK_VERSION;
    SEND(chan, HEARTBEAT, &h);
}

/* SYS_STATUS (docs/GROUND_STATION.md): present / enabled / healthy bits, load = the loop's
 * largest busy time since the last one over the period (per mille), battery unknown,
 * errors_comm = frames the parser rejected, errors_count1 = reset cause (HAL_RESET_* bits),
 * errors_count2 = failsafe cause (TRT_FS_* bits), errors_count3 = samples rejected by value
 * (NaN/inf/out of range), errors_count4 = HIL samples rejected by time */
#define SENS_IMU (MAV_SYS_STATUS_SENSOR_3D_GYRO | MAV_SYS_STATUS_SENSOR_3D_ACCEL)
#define SENS_CTRL (MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | \
                   MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | \
                   MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
static void sys_status(uint8_t chan, link_t *l, const trt_fc_t *fc)
{
    mavlink_sys_status_t s;
    uint8_t lost = link_sensor_lost(l, fc), st = fc->fsm.state;
    uint32_t present = MAV_SYS_STATUS_SENSOR_RC_RECEIVER | SENS_CTRL | MAV_SYS_STATUS_AHRS |
                       MAV_SYS_STATUS_PREARM_CHECK;
    uint32_t health = MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    memset(&s, 0, sizeof s);
    if (l->imu_ok || l->hil)
        present |= SENS_IMU;
    s.onboard_control_sensors_present = present;
    s.onboard_control_sensors_enabled = present & ~(uint32_t)(st == TRT_DISARMED ? SENS_CTRL : 0);
    if (!lost)
        health |= present & SENS_IMU;
    if (!lost && fc->att.ready)
        health |= MAV_SYS_STATUS_AHRS;
    if (fc->fsm.rc_seen && fc->fsm.rc_age <= fc->fsm.timeout_ticks)
        health |= MAV_SYS_STATUS_SENSOR_RC_RECEIVER;
    if (st != TRT_FAILSAFE)
        health |= SENS_CTRL;
    if (st != TRT_DISARMED || !trt_fc_arm_blockers(fc, lost))
        health |= MAV_SYS_STATUS_PREARM_CHECK; /* always healthy when armed (common.xml) */
    s.onboard_control_sensors_health = health;
    {
        uint32_t load = l->load_cyc * 1000UL / LOOP_BUDGET;
        s.load = (uint16_t)(load > 1000 ? 1000 : load);
    }
    l->load_cyc = 0;
    s.voltage_battery = UINT16_MAX;
    s.current_battery = -1;
    s.battery_remaining = -1;
    s.errors_comm = l->rx_errors;
    s.errors_count1 = l->reset_cause;
    s.errors_count2 = fc->fsm.fs_cause;
    s.errors_count3 = fc->att.dropped;
    s.errors_count4 = l->rej_time;
    SEND(chan, SYS_STATUS, &s);
}

static void autopilot_version(uint8_t chan)
{
    const uint64_t hash = TRT_GIT_HASH64; /* the commit's first 16 hex digits */
    mavlink_autopilot_version_t v;
    memset(&v, 0, sizeof v);
    v.capabilities = MAV_PROTOCOL_CAPABILITY_MAVLINK2 | MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT |
                     MAV_PROTOCOL_CAPABILITY_COMMAND_INT;
    v.flight_sw_version = ((uint32_t)TRT_FW_VERSION_MAJOR << 24) |
                          ((uint32_t)TRT_FW_VERSION_MINOR << 16) |
                          ((uint32_t)TRT_FW_VERSION_PATCH << 8) | TRT_FW_VERSION_TYPE;
    memcpy(v.flight_custom_version, &hash, sizeof hash); /* little-endian, as PX4 */
    SEND(chan, AUTOPILOT_VERSION, &v);
}

static void message_interval(uint8_t chan, const link_t *l)
{
    mavlink_message_interval_t v;
    int8_t s = stream_of(l->req_interval_id);
    v.message_id = (uint16_t)l->req_interval_id;
    if (l->req_interval_id == MAVLINK_MSG_ID_HEARTBEAT)
        v.interval_us = 1000000L;
    else if (s < 0)
        v.interval_us = 0; /* not available */
    else if (!l->period[s])
        v.interval_us = -1; /* disabled */
    else
        v.interval_us = (int32_t)((uint32_t)l->period[s] * 1000000UL / LOOP_HZ);
    SEND(chan, MESSAGE_INTERVAL, &v);
}

static void named_int(uint8_t chan, uint32_t ms, const char *name, int32_t v)
{
    mavlink_named_value_int_t m;
    memset(&m, 0, sizeof m);
    m.time_boot_ms = ms;
    m.value = v;
    strncpy(m.name, name, sizeof m.name);
    SEND(chan, NAMED_VALUE_INT, &m);
}

/* "ARM refused: no RC, calibrating, ..." from the TRT_ARM_* bits (cut at the 50 characters of
 * STATUSTEXT if all five apply) */
static void arm_refused_text(uint8_t why)
{
    static const char *const WORD[5] = {"no RC", "calibrating", "throttle up", "no sensors",
                                        "failsafe"};
    char t[MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN + 1];
    uint8_t i, n, first = 1;
    strcpy(t, "ARM refused: ");
    for (i = 0; i < 5; i++) {
        if (!(why & (1u << i)))
            continue;
        n = (uint8_t)strlen(t);
        if (!first && n < sizeof t - 1)
            t[n++] = ',';
        if (!first && n < sizeof t - 1)
            t[n++] = ' ';
        t[n] = '\0';
        strncpy(t + n, WORD[i], sizeof t - 1 - n);
        t[sizeof t - 1] = '\0';
        first = 0;
    }
    link_statustext(0, MAV_SEVERITY_WARNING, t);
}

/* the events with a fixed text, in priority order after ARMED / ARM_REFUSED / FAILSAFE */
static const struct {
    uint16_t bit;
    uint8_t severity;
    const char *text;
} EVENT_TEXT[] = {
    {TRT_EV_DISARM_REFUSED, MAV_SEVERITY_WARNING, "DISARM refused: in flight (force: 21196)"},
    {TRT_EV_RECOVERED, MAV_SEVERITY_NOTICE, "FAILSAFE cleared: RC and sensors back"},
    {TRT_EV_LANDED, MAV_SEVERITY_NOTICE, "FAILSAFE: landed"},
    {TRT_EV_FS_TIMEOUT, MAV_SEVERITY_NOTICE, "FAILSAFE: timeout"},
    {TRT_EV_DISARMED, MAV_SEVERITY_INFO, "DISARMED"},
    {LINK_EV_PARAM_RANGE, MAV_SEVERITY_WARNING, "PARAM_SET refused (NaN/range)"},
    {LINK_EV_PARAM_NAME, MAV_SEVERITY_WARNING, "PARAM_SET refused: no such name"},
    {LINK_EV_ARM_PARAM, MAV_SEVERITY_WARNING, "ARM_DISARM refused: param1 must be 0 or 1"},
};

/* one STATUSTEXT for the highest-priority pending event; returns the bits it reported */
static uint16_t event_text(const link_t *l, const trt_fc_t *fc, uint16_t ev)
{
    uint8_t i;
    if (ev & TRT_EV_ARMED) {
        link_statustext(0, MAV_SEVERITY_INFO, "ARMED");
        return TRT_EV_ARMED;
    }
    if (ev & TRT_EV_ARM_REFUSED) {
        arm_refused_text(fc->fsm.refuse);
        return TRT_EV_ARM_REFUSED;
    }
    if (ev & TRT_EV_FAILSAFE) {
        if (!(ev & TRT_EV_SENSOR_LOST))
            link_statustext(0, MAV_SEVERITY_CRITICAL, "FAILSAFE: RC lost, level + descend");
        else if (l->rej_since)
            link_statustext(0, MAV_SEVERITY_CRITICAL, "FAILSAFE: sensor data invalid, descend");
        else
            link_statustext(0, MAV_SEVERITY_CRITICAL, "FAILSAFE: sensor data lost, descend");
        return TRT_EV_FAILSAFE | TRT_EV_SENSOR_LOST;
    }
    for (i = 0; i < sizeof EVENT_TEXT / sizeof EVENT_TEXT[0]; i++) {
        if (ev & EVENT_TEXT[i].bit) {
            link_statustext(0, EVENT_TEXT[i].severity, EVENT_TEXT[i].text);
            return EVENT_TEXT[i].bit;
        }
    }
    return (uint16_t)~0u; /* a stray bit: clear all that is left */
}

/* one pending one-shot answer on req_chan, if it fits; returns 1 if one was sent */
static uint8_t one_shot(link_t *l, trt_fc_t *fc)
{
    uint8_t c = l->req_chan;
    uint16_t free = hal_uart_tx_free(c);
    if ((l->req & LINK_REQ_AUTOPILOT_VERSION) && free >= ROOM(AUTOPILOT_VERSION)) {
        autopilot_version(c);
        l->req &= (uint16_t)~LINK_REQ_AUTOPILOT_VERSION;
    } else if ((l->req & LINK_REQ_PROTOCOL_VERSION) && free >= PROTOCOL_VERSION_LEN + MAVLINK_NUM_NON_PAYLOAD_BYTES) {
        protocol_version(c);
        l->req &= (uint16_t)~LINK_REQ_PROTOCOL_VERSION;
    } else if ((l->req & LINK_REQ_MESSAGE_INTERVAL) && free >= ROOM(MESSAGE_INTERVAL)) {
        message_interval(c, l);
        l->req &= (uint16_t)~LINK_REQ_MESSAGE_INTERVAL;
    } else if ((l->req & LINK_REQ_HEARTBEAT) && free >= ROOM(HEARTBEAT)) {
        heartbeat(c, l, fc);
        l->req &= (uint16_t)~LINK_REQ_HEARTBEAT;
    } else if ((l->req & (1u << LINK_ST_SYS_STATUS)) && free >= ROOM(SYS_STATUS)) {
        sys_status(c, l, fc);
        l->req &= (uint16_t)~(1u << LINK_ST_SYS_STATUS);
    } else {
        return 0;
    }
    return 1;
}

/* Telemetry, spread so that a loop packs at most two messages: ATTITUDE on even loops (150 Hz
 * by default); on odd loops at most one of HEARTBEAT ch0 (slot 1), HEARTBEAT ch1 (slot 3),
 * SYS_STATUS ch1 (slot 5), a one-shot answer (MAV_CMD_REQUEST_MESSAGE), the next NAMED_VALUE_INT
 * of a timing burst (LOOP_CYC CTRL_CYC EST_CYC OVERRUN LINK_CYC TX_CYC, a snapshot taken at the
 * first), a due stream (SYS_STATUS, SERVO_OUTPUT_RAW, RC_CHANNELS, the timing burst), else one
 * STATUSTEXT event, else one PARAM_VALUE of a running PARAM_REQUEST_LIST. Stream periods are
 * loop counts (MAV_CMD_SET_MESSAGE_INTERVAL); counters instead of 32-bit % and /. */
#define ATT_RESERVE (MAVLINK_MSG_ID_ATTITUDE_LEN + MAVLINK_NUM_NON_PAYLOAD_BYTES + 66)
void link_telemetry(link_t *l, trt_fc_t *fc, const trt_fc_out_t *o)
{
    static const char *const NAMES[6] = {"LOOP_CYC", "CTRL_CYC", "EST_CYC", "OVERRUN",
                                         "LINK_CYC", "TX_CYC"};
    uint16_t slot = l->slot;
    uint32_t ms = l->ms;
    uint8_t i;

    l->ev_pending |= fc->fsm.events;
    fc->fsm.events = 0;
    for (i = 0; i < LINK_NSTREAMS; i++) {
        if (l->period[i] && --l->count[i] == 0) {
            l->due |= (uint8_t)(1u << i);
            l->count[i] = l->period[i];
        }
    }

    if ((slot & 1) == 0) {
        /* the 150 Hz stream yields when the ring is nearly full (a saturated link, e.g. in
         * simavr, whose UART model runs UART0 at about half the U2X rate): it keeps room for
         * the rare, larger messages (STATUSTEXT, RC_CHANNELS, PARAM_VALUE) instead of
         * starving them */
        if ((l->due & (1u << LINK_ST_ATTITUDE)) && hal_uart_tx_free(0) >= ATT_RESERVE) {
            mavlink_attitude_t a;
            float att[6];
            trt_fc_attitude_mavlink(fc, att); /* MAVLink FRD / NED (docs/CONVENTIONS.md) */
            a.time_boot_ms = ms;
            a.roll = att[0];
            a.pitch = att[1];
            a.yaw = att[2];
            a.rollspeed = att[3];
            a.pitchspeed = att[4];
            a.yawspeed = att[5];
            SEND(0, ATTITUDE, &a);
            l->due &= (uint8_t)~(1u << LINK_ST_ATTITUDE);
        }
    } else if (slot == 1 || slot == 3) {
        heartbeat(slot == 1 ? 0 : 1, l, fc);
    } else if (slot == 5) {
        sys_status(1, l, fc); /* the HIL link's 1 Hz health */
    } else if (l->req && one_shot(l, fc)) {
        /* sent */
    } else if (l->timing_k < 6) {
        uint8_t k = l->timing_k++;
        if (k == 0) {
            l->report[0] = (int32_t)l->loop_cyc;
            l->report[1] = (int32_t)l->ctrl_cyc;
            l->report[2] = (int32_t)l->est_cyc;
            l->report[3] = l->overruns;
            l->report[4] = (int32_t)l->link_cyc;
            l->report[5] = (int32_t)l->tx_cyc;
            l->loop_cyc = l->ctrl_cyc = l->est_cyc = l->link_cyc = l->tx_cyc = 0;
        }
        named_int(0, ms, NAMES[k], l->report[k]);
    } else if (l->due & (1u << LINK_ST_SYS_STATUS)) {
        sys_status(0, l, fc);
        l->due &= (uint8_t)~(1u << LINK_ST_SYS_STATUS);
    } else if (l->due & (1u << LINK_ST_SERVO)) { /* pulse widths in us */
        mavlink_servo_output_raw_t so;
        memset(&so, 0, sizeof so);
        so.time_usec = ms * 1000UL;
        so.servo1_raw = (uint16_t)(1000 + o->esc[0] / 16);
        so.servo2_raw = (uint16_t)(1000 + o->esc[1] / 16);
        so.servo3_raw = (uint16_t)(1000 + o->esc[2] / 16);
        so.servo4_raw = (uint16_t)(1000 + o->servo[0] / 16);
        so.servo5_raw = (uint16_t)(1000 + o->servo[1] / 16);
        so.servo6_raw = (uint16_t)(1000 + o->servo[2] / 16);
        SEND(0, SERVO_OUTPUT_RAW, &so);
        l->due &= (uint8_t)~(1u << LINK_ST_SERVO);
    } else if (l->due & (1u << LINK_ST_RC)) {
        const uint16_t *r = l->rc_us;
        mavlink_rc_channels_t rc;
        memset(&rc, 0, sizeof rc);
        rc.time_boot_ms = ms;
        rc.chancount = 8;
        rc.chan1_raw = r[0]; rc.chan2_raw = r[1]; rc.chan3_raw = r[2]; rc.chan4_raw = r[3];
        rc.chan5_raw = r[4]; rc.chan6_raw = r[5]; rc.chan7_raw = r[6]; rc.chan8_raw = r[7];
        rc.rssi = 255;
        SEND(0, RC_CHANNELS, &rc);
        l->due &= (uint8_t)~(1u << LINK_ST_RC);
    } else if (l->due & (1u << LINK_ST_TIMING)) {
        l->timing_k = 0; /* the burst starts at the next free odd loop */
        l->due &= (uint8_t)~(1u << LINK_ST_TIMING);
    } else if (l->ev_pending) {
        l->ev_pending = (uint16_t)(l->ev_pending & ~event_text(l, fc, l->ev_pending));
    } else if (l->param_next >= 0 && hal_uart_tx_free(l->param_chan) > 64) {
        param_value(l->param_chan, fc, (uint16_t)l->param_next);
        if (++l->param_next >= (int16_t)trt_param_count())
            l->param_next = -1;
    }

    /* advance the schedule and the boot time (ms += 1000 / hz without a division) */
    l->slot = (uint16_t)(slot + 1 >= LOOP_HZ ? 0 : slot + 1);
    l->ms_frac += 1000;
    while (l->ms_frac >= LOOP_HZ) {
        l->ms_frac -= LOOP_HZ;
        l->ms++;
    }
}
