/*
 * fsm.c - arming and failsafe state machine (documented in docs/FIRMWARE.md).
 *
 *   DISARMED --(arm command or stick gesture, RC fresh, estimator ready, throttle low,
 *               sensor samples valid and fresh: trt_fsm_arm_blockers() == 0)--> ARMED
 *             (refused: TRT_EV_ARM_REFUSED, refuse = the blocking TRT_ARM_* bits)
 *   ARMED --(disarm command with the throttle low or forced, or the stick gesture)--> DISARMED
 *             (a disarm command with the throttle up counts as in flight: refused,
 *             TRT_EV_DISARM_REFUSED, unless forced, MAVLink's param2 = 21196)
 *   ARMED --(no valid RC frame for fs_rc_timeout_s, or the sensors lost)--> FAILSAFE
 *             (sensor_lost: no valid sensor sample for fs_rc_timeout_s, counted in loops by
 *             main.c; fs_cause says which, TRT_EV_SENSOR_LOST marks the event)
 *   FAILSAFE: setpoint level (roll = pitch = 0, yaw rate 0, no tilt feed-forward),
 *             thrust scale ramps linearly over fs_ramp_s from the last pilot value to
 *             min(last pilot thrust scale, fs_thrust_scale) -> slow descent
 *   FAILSAFE --(landed for fs_landed_s, after at least fs_landed_s in failsafe)--> DISARMED
 *   FAILSAFE --(fs_max_s elapsed)--> DISARMED
 *   FAILSAFE --(forced disarm command)--> DISARMED (an unforced one is refused: in flight)
 *   FAILSAFE --(valid RC frames and sensor samples again for 2 x fs_rc_timeout_s)--> ARMED
 *   cmd_result: the answer to an arm_cmd (TRT_CMD_*), for the COMMAND_ACK
 *   landed: | |a| - g | < 0.02 g and |w| < 0.1 rad/s (ground reaction cancels the thrust deficit),
 *           evaluated by the caller on squared norms (fc.c), no sqrt
 * Thrust scales are Q24 integers; every duration is a loop count computed at init.
 */
#include "trt_core.h"

/* thrust scales in Q24 (1.0 = 2^24); all loop counts precomputed here, no float per loop */
#define Q24 16777216.0f

static uint16_t ticks(float s, float hz)
{
    float t = s * hz;
    return t >= 65535.0f ? 0xFFFF : (t > 0.0f ? (uint16_t)t : 0);
}

void trt_fsm_init(trt_fsm_t *m, const trt_cfg_t *cfg)
{
    m->state = TRT_DISARMED;
    m->events = 0;
    m->rc_age = 0xFFFF;
    m->stick_ticks = 0;
    m->fs_ticks = 0;
    m->landed_ticks = 0;
    m->recover_ticks = 0;
    m->rc_seen = 0;
    m->timeout_ticks = ticks(cfg->fs_rc_timeout_s, cfg->loop_hz);
    m->sec_ticks = ticks(1.0f, cfg->loop_hz);
    m->landed_ticks_need = ticks(cfg->fs_landed_s, cfg->loop_hz);
    m->fs_max_ticks = ticks(cfg->fs_max_s, cfg->loop_hz);
    m->ramp_ticks = cfg->fs_ramp_s > 0.0f ? ticks(cfg->fs_ramp_s, cfg->loop_hz) : 1;
    if (m->ramp_ticks == 0)
        m->ramp_ticks = 1;
    m->fs_scale_q = (int32_t)(cfg->fs_thrust_scale * Q24);
    m->fs_thrust = 0;
    m->fs_target = 0;
    m->fs_step = 0;
    m->last_thrust = 0;
    m->fs_cause = 0;
    m->cmd_result = TRT_CMD_NONE;
    m->refuse = 0;
}

uint8_t trt_fsm_arm_blockers(const trt_fsm_t *m, const trt_fsm_in_t *in)
{
    uint8_t b = 0;
    if (!(m->rc_seen && m->rc_age <= m->timeout_ticks))
        b |= TRT_ARM_NO_RC;
    if (!in->att_ready)
        b |= TRT_ARM_NOT_CALIBRATED;
    if (!in->throttle_low)
        b |= TRT_ARM_THROTTLE;
    if (in->sensor_lost)
        b |= TRT_ARM_NO_SENSORS;
    if (m->state == TRT_FAILSAFE)
        b |= TRT_ARM_FAILSAFE;
    return b;
}

static void to_state(trt_fsm_t *m, uint8_t s, uint16_t ev)
{
    m->state = s;
    m->events |= ev;
    m->stick_ticks = 0;
    m->fs_ticks = 0;
    m->landed_ticks = 0;
    m->recover_ticks = 0;
    m->fs_cause = 0;
}

uint8_t trt_fsm_update(trt_fsm_t *m, const trt_fsm_in_t *in, int32_t *thrust)
{
    uint16_t timeout = m->timeout_ticks;
    uint8_t rc_ok, low, gest_arm, gest_disarm;

    if (in->rc_new) {
        m->rc_age = 0;
        m->rc_seen = 1;
    } else if (m->rc_age < 0xFFFF) {
        m->rc_age++;
    }
    rc_ok = m->rc_seen && m->rc_age <= timeout;
    low = rc_ok && in->throttle_low;
    gest_arm = low && in->yaw_right;
    gest_disarm = low && in->yaw_left;
    if ((gest_arm && m->state == TRT_DISARMED) || (gest_disarm && m->state == TRT_ARMED)) {
        if (m->stick_ticks < 0xFFFF)
            m->stick_ticks++;
    } else {
        m->stick_ticks = 0;
    }

    switch (m->state) {
    case TRT_DISARMED:
        if (in->arm_cmd > 0 || m->stick_ticks >= m->sec_ticks) {
            uint8_t b = trt_fsm_arm_blockers(m, in);
            if (!b) {
                to_state(m, TRT_ARMED, TRT_EV_ARMED);
                if (in->arm_cmd)
                    m->cmd_result = TRT_CMD_ACCEPTED;
            } else {
                m->events |= TRT_EV_ARM_REFUSED;
                m->refuse = b;
                m->stick_ticks = 0;
                if (in->arm_cmd)
                    m->cmd_result = TRT_CMD_REJECTED;
            }
        } else if (in->arm_cmd) {
            m->cmd_result = TRT_CMD_ACCEPTED; /* disarm while disarmed: nothing to do */
        }
        break;
    case TRT_ARMED:
        if (in->arm_cmd) {
            /* a disarm command with the throttle up is a disarm in flight: only forced */
            if (in->arm_cmd < 0 && !in->throttle_low && in->arm_cmd != TRT_DISARM_FORCE) {
                m->events |= TRT_EV_DISARM_REFUSED;
                m->cmd_result = TRT_CMD_DENIED;
            } else {
                m->cmd_result = TRT_CMD_ACCEPTED; /* (an arm command: already armed) */
            }
        }
        if ((in->arm_cmd < 0 && m->cmd_result == TRT_CMD_ACCEPTED) ||
            m->stick_ticks >= m->sec_ticks) {
            to_state(m, TRT_DISARMED, TRT_EV_DISARMED);
        } else if (!rc_ok || in->sensor_lost) {
            m->fs_thrust = m->last_thrust;
            m->fs_target = m->last_thrust < m->fs_scale_q ? m->last_thrust : m->fs_scale_q;
            m->fs_step = (m->fs_thrust - m->fs_target) / m->ramp_ticks;
            to_state(m, TRT_FAILSAFE,
                     (uint16_t)(TRT_EV_FAILSAFE | (in->sensor_lost ? TRT_EV_SENSOR_LOST : 0)));
            m->fs_cause = (uint8_t)((rc_ok ? 0 : TRT_FS_RC_LOST) |
                                    (in->sensor_lost ? TRT_FS_SENSOR_LOST : 0));
        } else {
            m->last_thrust = *thrust;
        }
        break;
    case TRT_FAILSAFE:
        if (m->fs_ticks < 0xFFFF)
            m->fs_ticks++;
        m->fs_thrust -= m->fs_step;
        if (m->fs_thrust < m->fs_target)
            m->fs_thrust = m->fs_target;
        if (in->landed) {
            if (m->landed_ticks < 0xFFFF)
                m->landed_ticks++;
        } else {
            m->landed_ticks = 0;
        }
        if (!rc_ok)
            m->fs_cause |= TRT_FS_RC_LOST;
        if (in->sensor_lost)
            m->fs_cause |= TRT_FS_SENSOR_LOST;
        m->recover_ticks = rc_ok && !in->sensor_lost ? (uint16_t)(m->recover_ticks + 1) : 0;
        if (in->arm_cmd > 0) {
            m->events |= TRT_EV_ARM_REFUSED;
            m->refuse = trt_fsm_arm_blockers(m, in);
            m->cmd_result = TRT_CMD_REJECTED;
        } else if (in->arm_cmd == TRT_DISARM) {
            m->events |= TRT_EV_DISARM_REFUSED; /* descending: a disarm would drop it */
            m->cmd_result = TRT_CMD_DENIED;
        }
        if (in->arm_cmd == TRT_DISARM_FORCE) {
            to_state(m, TRT_DISARMED, TRT_EV_DISARMED);
            m->cmd_result = TRT_CMD_ACCEPTED;
        } else if (m->fs_ticks >= m->landed_ticks_need && m->landed_ticks >= m->landed_ticks_need)
            to_state(m, TRT_DISARMED, TRT_EV_LANDED | TRT_EV_DISARMED);
        else if (m->fs_ticks >= m->fs_max_ticks)
            to_state(m, TRT_DISARMED, TRT_EV_FS_TIMEOUT | TRT_EV_DISARMED);
        else if (m->recover_ticks >= 2 * timeout)
            to_state(m, TRT_ARMED, TRT_EV_RECOVERED);
        break;
    default:
        to_state(m, TRT_DISARMED, TRT_EV_DISARMED);
        break;
    }
    if (m->state == TRT_FAILSAFE)
        *thrust = m->fs_thrust;
    return m->state;
}
