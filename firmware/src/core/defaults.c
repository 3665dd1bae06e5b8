/* defaults.c - fills trt_cfg_t from the generated build/trt_gains.h (trt lqr --emit-c). */
#include "trt_gains.h" /* first: it may define optional macros trt_config.h defaults */
#include "trt_config.h"
#include "trt_core.h"
#ifdef TRT_EST_EKF
#include "trt_ekf.h" /* trt ekf --emit-c: the EKF's calibration samples */
#endif

#if TRT_NX != TRT_CORE_NX || TRT_NU != TRT_CORE_NU
#error "trt_gains.h dimensions do not match the firmware (9 error states, 6 inputs)"
#endif

void trt_cfg_default(trt_cfg_t *c)
{
    int i, j;
    for (i = 0; i < TRT_NU; i++) {
        for (j = 0; j < TRT_NX; j++)
            c->K[i][j] = (float)TRT_K[i][j];
        c->u0[i] = (float)TRT_U0[i];
    }
    c->pe[0] = (float)TRT_PE_P0;
    c->pe[1] = (float)TRT_PE_P1;
    c->pe[2] = (float)TRT_PE_P2;
    c->pe[3] = (float)TRT_PE_P3;
    c->pe_max = (float)TRT_PE_MAX;
    c->servo_cpr = (float)TRT_SERVO_COUNTS_PER_RAD;
    c->servo_sign[0] = TRT_SERVO_SIGN_1;
    c->servo_sign[1] = TRT_SERVO_SIGN_2;
    c->servo_sign[2] = TRT_SERVO_SIGN_3;
    c->tilt_limit = (float)TRT_TILT_LIMIT_RAD;
    c->thrust_max = (float)TRT_THRUST_MAX_N;
    c->loop_hz = (float)TRT_LOOP_HZ;
    c->acc_gain = (float)TRT_ACC_GAIN;
#ifdef TRT_EST_EKF
    c->gyro_cal_samples = (float)TRT_EKF_CAL_SAMPLES;
#else
    c->gyro_cal_samples = (float)TRT_GYRO_CAL_SAMPLES;
#endif
    c->rc_gain[0] = (float)TRT_RC_GAIN_ROLL;
    c->rc_gain[1] = (float)TRT_RC_GAIN_PITCH;
    c->rc_gain[2] = (float)TRT_RC_GAIN_YAW;
    c->rc_gain[3] = (float)TRT_RC_GAIN_THRUST;
    c->g = (float)TRT_G;
    c->fs_thrust_scale = TRT_FS_THRUST_SCALE;
    c->fs_rc_timeout_s = TRT_FS_RC_TIMEOUT_S;
    c->fs_max_s = TRT_FS_MAX_S;
    c->fs_landed_s = TRT_FS_LANDED_S;
    c->fs_ramp_s = TRT_FS_RAMP_S;
    c->integral_limit = TRT_INTEGRAL_LIMIT;
    c->yaw_error_limit = TRT_YAW_ERROR_LIMIT;
    c->gyro_range = TRT_GYRO_RANGE_RAD_S;
    c->acc_range = TRT_ACC_RANGE_G * (float)TRT_G;
}
