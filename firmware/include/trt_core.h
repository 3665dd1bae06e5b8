/*
 * trt_core.h - hardware-independent flight-control core of the TRT flight controller.
 *
 * Compiles unchanged for the ATmega2560 (avr-gcc) and for the host (gcc, shared library used by
 * the pytest suite through ctypes). No globals: every block keeps its state in a caller-owned
 * struct with *_init / *_update functions (Betaflight common/filter.h style).
 *
 * Frames and signs follow docs/CONVENTIONS.md: body FLU (x forward, y left, z up), world ENU,
 * C_b^n = Rx(phi) Ry(theta) Rz(psi), quaternions [w x y z] body-to-world (Hamilton),
 * u = [F1 F2 F3 a1 a2 a3] (N, rad), 9-state error order
 * [int phi, int theta, int psi, phi, theta, psi, p, q, r].
 *
 * The numbers of the control design are NOT in this file: trt_cfg_default() (trt_defaults.c)
 * fills a trt_cfg_t from the generated header build/trt_gains.h.
 */
#ifndef TRT_CORE_H
#define TRT_CORE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define TRT_CORE_NX 9 /* error states */
#define TRT_CORE_NU 6 /* inputs */
#define TRT_PULSE_COUNTS 16000 /* timer counts per ms of pulse (16 MHz, 1 count = 62.5 ns) */

/* ---- configuration (all float so the host test can map it as a float array) ---------------- */
typedef struct {
    float K[TRT_CORE_NU][TRT_CORE_NX]; /* LQR gain, rows F1 F2 F3 a1 a2 a3 (N or rad per unit) */
    float u0[TRT_CORE_NU];             /* linearisation point u0 (N, rad) */
    float pe[4];                       /* eq. 2.2 p0..p3 (counts per N^k) */
    float pe_max;                      /* PE cap (counts) */
    float servo_cpr;                   /* eq. 2.3 servo counts per rad */
    float servo_sign[3];               /* servo mounting sign (Appendix C: -a1, +a2, -a3) */
    float tilt_limit;                  /* |a_i| limit (rad) */
    float thrust_max;                  /* F_i limit (N) */
    float loop_hz;                     /* control loop rate (Hz) */
    float acc_gain;                    /* accelerometer correction gain per step (QuatAccGain) */
    float gyro_cal_samples;            /* gyro bias calibration samples */
    float rc_gain[4];                  /* receiver gains roll (rad), pitch (rad), yaw (rad/s), thrust */
    float g;                           /* gravity (m/s^2) */
    float fs_thrust_scale;             /* failsafe descent thrust scale (1 = hover at u0) */
    float fs_rc_timeout_s;             /* RC loss -> failsafe after this (s) */
    float fs_max_s;                    /* failsafe -> disarm at the latest after this (s) */
    float fs_landed_s;                 /* landed condition must hold this long (s) */
    float fs_ramp_s;                   /* failsafe thrust-scale ramp time (s) */
    float integral_limit;              /* clamp on each integral state (rad s) */
    float yaw_error_limit;             /* clamp on the integrated yaw-rate error (rad) */
    float gyro_range;                  /* |w_i| above this: sample dropped (rad/s) */
    float acc_range;                   /* |a_i| above this: sample dropped (m/s^2) */
} trt_cfg_t;

#define TRT_CFG_NFLOAT (sizeof(trt_cfg_t) / sizeof(float))

void trt_cfg_default(trt_cfg_t *cfg);

/* ---- eq. 2.2 / eq. 2.3 output scaling ------------------------------------------------------- */
uint16_t trt_pe_counts(const trt_cfg_t *cfg, float thrust_n);
uint16_t trt_servo_counts(const trt_cfg_t *cfg, int idx, float alpha_rad);

/* integer versions (fixed pipeline): eq. 2.2 by linear interpolation in a table of the
 * polynomial at F = k / 32 N (0..8 N, Q2 counts), eq. 2.3 by one 16x16 multiply */
#define TRT_PE_TABLE_N 257
typedef struct {
    uint16_t pe[TRT_PE_TABLE_N]; /* Q2 counts */
    int16_t srv_c[3];            /* sign * counts/rad * 2^srv_k */
    int8_t srv_k;
    uint16_t pe_max;             /* PE cap (counts), applied after the interpolation */
} trt_outq_t;
void trt_outq_init(trt_outq_t *o, const trt_cfg_t *cfg);
uint16_t trt_pe_counts_q(const trt_outq_t *o, int32_t f_q16);
uint16_t trt_servo_counts_q(const trt_outq_t *o, int idx, int32_t alpha_q16);
/* esc[i] = trt_pe_counts_q(uq[i]), servo[i] = trt_servo_counts_q(i, uq[i + 3]), one call */
void trt_outputs_q(const trt_outq_t *o, const int32_t uq[6], uint16_t esc[3], uint16_t servo[3]);

/* ---- quaternion complementary attitude filter (thesis QuatCalc) ----------------------------- */
typedef struct {
    float q[4];        /* body-to-world [w x y z] */
    float bias[3];     /* gyro bias (rad/s) */
    float gsum[3];     /* calibration sums */
    float asum[3];
    uint16_t ncal;     /* samples collected */
    uint16_t ncal_target;
    float dt;          /* s */
    float acc_gain;
    float g;
    float gyro_range;  /* rad/s, larger |w_i| -> sample dropped */
    float acc_range;   /* m/s^2, larger |a_i| -> sample dropped */
    uint16_t dropped;  /* dropped samples (NaN/inf/out of range) */
    uint8_t ready;     /* calibration done */
    uint8_t acc_used;  /* last update applied the accelerometer correction */
    float hdt;         /* dt / 2 (s) */
    float a2_lo, a2_hi; /* (0.5 g)^2, (1.5 g)^2: accelerometer gate on |a|^2 */
    float a2;          /* |a|^2 of the last used sample (m^2/s^4) */
    float wc[3];       /* bias-corrected rates of the last used sample (rad/s) */
    /* products of the current q shared by the next update's predicted 'up' and the tilt
     * angles (the same float operations as computing them twice): xz, wy, yz, wx, x^2 + y^2 */
    float pxz, pwy, pyz, pwx, pxy2;
    /* fixed build (TRT_LQR_FIXED): the filter state in integers. q in Q30 and the same five
     * products in Q28; q[] and the float products above are then not updated per step (the
     * float read-outs trt_att_euler / _tilt / _yaw convert from these) */
    int32_t qi[4];
    int32_t pq[5];
} trt_att_t;

void trt_att_init(trt_att_t *f, const trt_cfg_t *cfg);
/* gyro: body rad/s, acc: body specific force m/s^2 (reads +g on z when level and still). */
/* returns 0 if the sample was used, -1 if dropped (NaN/inf/out of range). */
int trt_att_update(trt_att_t *f, const float gyro[3], const float acc[3]);
void trt_att_euler(const trt_att_t *f, float euler[3]); /* phi, theta, psi (CONVENTIONS.md) */
void trt_att_tilt(const trt_att_t *f, float euler[2]);  /* phi, theta only (what the law uses) */
float trt_att_yaw(const trt_att_t *f);                  /* psi only */
/* Polynomial approximations used by trt_att_euler (att.c): max |error| 1.7e-6 rad (atan2) and
 * 5e-8 rad (asin, |x| <= 1) against the exact functions, plus float32 rounding. */
float trt_atan2_fast(float y, float x);
float trt_asin_fast(float x);
/* Integer tilt (the fixed build's estimator output for the law): phi, theta in Q13 rad from
 * the products of q (the filter's Q28 ones in the fixed build), within 0.5 LSB + 3e-5 rad of
 * the exact angles of those products (att.c, tests/firmware/test_accuracy.py). The integer functions it uses:
 * atan2 of any two int32 (same scale) and asin of a Q30 value, both in Q29 rad. */
void trt_att_tilt_q(const trt_att_t *f, int16_t xq[2]);
int32_t trt_atan2_q29(int32_t y, int32_t x);
int32_t trt_asin_q29(int32_t s_q30);
/* psi from q in Q15 and trt_atan2_q29 (fixed build's telemetry yaw, fc.c): within
 * 1.5e-5 + 7.6e-5 / |(x, y)| rad, |(x, y)| = cos(theta) / 2 */
float trt_att_yaw_q(const trt_att_t *f);
/* The MAVLink ZYX Euler angles of the attitude (roll, pitch, yaw, rad): the body-to-world
 * rotation C (FLU -> ENU) becomes R = M C F with F = diag(1, -1, -1) (FRD -> FLU) and M the
 * ENU -> NED swap (x <-> y, z -> -z), so with C's quaternion [w x y z]
 *   roll  = atan2(2 (yz + wx), 1 - 2 (x^2 + y^2))
 *   pitch = asin(2 (xz - wy))
 *   yaw   = atan2(1 - 2 (y^2 + z^2), 2 (xy + wz))
 * (nose up, right wing down and a clockwise turn seen from above are positive). Fixed build:
 * the integer atan2 / asin on the filter's Q28 products and q in Q15 (the bounds of
 * trt_att_tilt_q and trt_att_yaw_q); float build: trt_atan2_fast / trt_asin_fast. */
void trt_att_mavlink(const trt_att_t *f, float rpy[3]);

/* Shared with the EKF (ekf.c): the sample rule (1: finite and within the ranges), round(v 2^fb)
 * from the float bits (saturated, NaN 0), and in the fixed build the integer q step (t the
 * half rotation vector in Q32, then the products) and the products of q. */
int trt_att_sample_ok(const trt_att_t *f, const float w[3], const float a[3]);
int32_t trt_f2q(float v, uint8_t fb);
void trt_att_step_q(trt_att_t *f, const int32_t t[3]);
void trt_att_products_q(trt_att_t *f);

/* ---- the thrust-drag EKF with its steady-state gain at hover (ekf.c; build/trt_ekf.h from
 * `trt ekf --emit-c`, trt_control/steady_ekf.py; docs/ESTIMATOR.md "The firmware's filter") --
 * The fixed build's estimator (EST=ekf, the default with LQR=fixed). The attitude is the
 * trt_att_t's (q in Q30, its integer step, calibration sums, bias, rates); this struct holds the
 * rest. Integer formats: velocity Q26 m/s (world x, y), gyro bias Q32 rad/s (|b| < 0.5),
 * rates Q24 rad/s, specific force Q22 m/s^2, actuator thrust Q28 N and tilt Q30 rad, the
 * command Q16 (the law's uq). att.bias keeps the calibration's bias (float). The attitude and
 * the actuator model run every sample, the velocity and the specific-force update at a third of
 * the rate, one part per sample (ekf.c). */
#define TRT_EKF_NSTATE 6 /* dth_x dth_y dv_x dv_y db_x db_y */
typedef struct {
    int32_t kq[TRT_EKF_NSTATE];    /* per-axis gains: dth_x/2 (r_y), dth_y/2 (r_x) Q34,
                                    * dv_x (r_x), dv_y (r_y) Q28, db_x (r_y), db_y (r_x) Q34 */
    int32_t v[2];                  /* world velocity x, y (Q26 m/s) */
    int32_t bg[3];                 /* gyro bias (Q32 rad/s; z from the calibration) */
    int32_t wq[3];                 /* bias-corrected rates of the last sample (Q24 rad/s) */
    int32_t ba[3];                 /* accelerometer bias (Q22 m/s^2, the calibration's) */
    int32_t as[3];                 /* specific force summed since the last velocity step (Q22) */
    int32_t f[3];                  /* actuator model: thrust (Q28 N) */
    int32_t a[3];                  /* actuator model: tilt (Q30 rad) */
    int32_t cmd[6];                /* the command sent (the law's last uq, Q16 N / rad) */
    int32_t ht[2];                 /* the rotors' body x, y specific force (Q22 m/s^2) */
    int32_t gd;                    /* drag factor -c kf sum F (Q29 1/s) */
    int32_t r[2];                  /* innovation x, y (Q30 m/s^2), applied in phase 1 */
    int32_t alpha;                 /* motor lag 1 - exp(-dt / tau) (Q32) */
    int32_t step;                  /* servo slew per sample (Q30 rad) */
    int32_t tilt;                  /* tilt limit (Q16 rad) */
    int32_t fmax;                  /* thrust limit (Q16 N) */
    int32_t kf;                    /* thrust_scale / mass (Q28 1/kg) */
    int32_t ck;                    /* drag coefficient * kf (Q35) */
    int32_t ground;                /* sum F_i below which on the ground (Q26 N) */
    int32_t gate[2];               /* innovation gate x, y (Q22 m/s^2) */
    int32_t dtq;                   /* IMU period (Q39 s) */
    int32_t hdtq;                  /* half the IMU period (Q40 s) */
    int32_t q0i[4];                /* attitude at rest (the calibration's, Q30) */
    float gb[3];                   /* gravity in the body at rest, C0^T [0, 0, g] (m/s^2) */
    float inv_ncal;                /* 1 / calibration samples */
    uint16_t gated;                /* innovations rejected by the gate */
    uint8_t airborne;              /* the thrust model says airborne (phase 2) */
    uint8_t have_r;                /* an innovation to apply (phase 0 -> 1) */
    uint8_t phase;                 /* 0 velocity + innovation, 1 correction, 2 thrust model */
} trt_ekf_t;

void trt_ekf_init(trt_ekf_t *e, const trt_cfg_t *cfg);
/* one IMU sample through the filter (calibration first, as trt_att_update); the same returns */
int trt_ekf_update(trt_ekf_t *e, trt_att_t *f, const float gyro[3], const float acc[3]);
void trt_ekf_command(trt_ekf_t *e, const int32_t uq[6]); /* the outputs just sent */

/* ---- setpoint ---------------------------------------------------------------------------------*/
typedef struct {
    float roll;     /* rad (SP_x) */
    float pitch;    /* rad (SP_x) */
    float yaw_rate; /* rad/s (SP_x, shifts the psi reference) */
    float thrust;   /* thrust scale multiplying F (SP_u) */
    float forward;  /* rad, added to a1 and a2 (SP_u) */
    float sideways; /* rad, added to a3 (SP_u) */
} trt_sp_t;

/* rc: [roll, pitch, throttle, yaw, aux1(forward), aux2(sideways)] normalised, roll/pitch/yaw/aux
 * in [-1, 1], throttle in [0, 1]. */
void trt_sp_from_rc(const trt_cfg_t *cfg, const float rc[6], trt_sp_t *sp);
/* pulse widths (us, 1000..2000) -> normalised rc[6] as above (clipped). */
void trt_rc_normalise(const uint16_t us[6], float rc[6]);

/* fixed-point setpoint (TRT_LQR_FIXED pipeline): same quantities, integer formats */
typedef struct {
    int16_t roll, pitch;       /* Q13 rad */
    int16_t yaw_rate;          /* Q11 rad/s */
    int16_t thrust;            /* Q14 thrust scale */
    int32_t forward, sideways; /* Q16 rad */
} trt_spq_t;

/* integer constants c * 2^-k for trt_spq_from_rc_us (computed once from the configuration) */
typedef struct {
    int16_t c[6];
    int8_t k[6];
} trt_rcq_t;
void trt_rcq_init(trt_rcq_t *r, const trt_cfg_t *cfg);
void trt_spq_from_rc_us(const trt_rcq_t *r, const uint16_t us[6], trt_spq_t *sp);

/* ---- LQR with integral action and anti-windup ----------------------------------------------- */
typedef struct {
    float integ[3];   /* int phi, int theta, int psi errors (rad s) */
    float e_psi;      /* integrated yaw-rate error (rad), firmware Er_yaw */
    float e[TRT_CORE_NX]; /* last error vector (for telemetry / tests) */
    float u_raw[TRT_CORE_NU]; /* u0 - K e before thrust scale / feed-forward / limits */
    float dt;
    uint8_t sat;      /* an output saturated in the last update */
    /* fixed-point gains (used only when built with TRT_LQR_FIXED; always present so the struct
     * layout does not depend on the build) */
    int16_t kq[TRT_CORE_NU][TRT_CORE_NX];
    int8_t kshift[TRT_CORE_NU];
    float kscale[TRT_CORE_NU];
    /* integer state and constants of the fixed-point law (trt_lqr_update_q) */
    int32_t zq[3];            /* integrals, Q30 rad s */
    int32_t epsq;             /* integrated yaw-rate error, Q30 rad */
    int32_t u0q[TRT_CORE_NU]; /* Q16 */
    int32_t zlim_q, elim_q;   /* Q30 */
    int32_t fmax_q, tilt_q;   /* Q16 */
    int16_t dtq;              /* dt 2^(17 + dtsh) */
    int8_t dtsh;
    int16_t eq[TRT_CORE_NX];  /* last quantised error vector */
} trt_lqr_t;

void trt_lqr_init(trt_lqr_t *c, const trt_cfg_t *cfg);
void trt_lqr_reset(trt_lqr_t *c);
void trt_lqr_set_gains(trt_lqr_t *c, const trt_cfg_t *cfg); /* after a K change (fixed point) */
/* one row of the Q-format gains (what a PARAM_SET of one K entry changes) */
void trt_lqr_set_row(trt_lqr_t *c, const trt_cfg_t *cfg, uint8_t row);
/* x = [phi theta psi p q r]; writes u = [F1 F2 F3 a1 a2 a3] saturated. */
void trt_lqr_update(trt_lqr_t *c, const trt_cfg_t *cfg, const float x[6], const trt_sp_t *sp,
                    float u[TRT_CORE_NU]);
/* Integer law (the AVR default, LQR=fixed): xq = [phi theta psi] Q13 rad, [p q r] Q11 rad/s;
 * uq = [F1 F2 F3] Q16 N, [a1 a2 a3] Q16 rad, saturated; returns the saturation flag. In the
 * fixed build trt_lqr_update() quantises x and sp, calls this and converts uq back to float. */
uint8_t trt_lqr_update_q(trt_lqr_t *c, const int16_t xq[6], const trt_spq_t *sp,
                         int32_t uq[TRT_CORE_NU]);
void trt_spq_from_sp(const trt_sp_t *sp, trt_spq_t *q);

/* ---- arming / failsafe state machine ---------------------------------------------------------*/
enum { TRT_DISARMED = 0, TRT_ARMED = 1, TRT_FAILSAFE = 2 };
enum { /* reasons, bit field in trt_fsm_t.events (latched until read by the app) */
    TRT_EV_ARMED = 1, TRT_EV_DISARMED = 2, TRT_EV_FAILSAFE = 4, TRT_EV_RECOVERED = 8,
    TRT_EV_LANDED = 16, TRT_EV_FS_TIMEOUT = 32, TRT_EV_ARM_REFUSED = 64,
    TRT_EV_SENSOR_LOST = 128, /* with TRT_EV_FAILSAFE: no valid sensor sample for the timeout */
    TRT_EV_DISARM_REFUSED = 256 /* a disarm command in flight without the force value */
};
enum { /* trt_fsm_t.fs_cause: why FAILSAFE was entered (latched until the state is left) */
    TRT_FS_RC_LOST = 1, TRT_FS_SENSOR_LOST = 2
};
enum { /* trt_fsm_t.refuse / trt_fsm_arm_blockers(): what keeps the board from arming */
    TRT_ARM_NO_RC = 1,          /* no valid RC frame for fs_rc_timeout_s */
    TRT_ARM_NOT_CALIBRATED = 2, /* the gyro calibration (first samples) is not done */
    TRT_ARM_THROTTLE = 4,       /* throttle stick not below 5 % */
    TRT_ARM_NO_SENSORS = 8,     /* no valid sensor sample for fs_rc_timeout_s */
    TRT_ARM_FAILSAFE = 16       /* in FAILSAFE (leaves it by itself) */
};
enum { /* trt_fsm_t.cmd_result: the answer to the last arm / disarm command */
    TRT_CMD_NONE = 0, TRT_CMD_ACCEPTED = 1,
    TRT_CMD_REJECTED = 2, /* arming blocked now (trt_fsm_t.refuse says why); may work later */
    TRT_CMD_DENIED = 3    /* disarm refused: in flight, and not forced */
};
/* trt_fsm_in_t.arm_cmd / trt_fc_in_t.arm_cmd values */
#define TRT_ARM 1
#define TRT_DISARM (-1)
#define TRT_DISARM_FORCE (-2) /* MAV_CMD_COMPONENT_ARM_DISARM param2 = 21196: also in flight */

typedef struct {
    uint8_t state;
    uint16_t events;
    uint16_t rc_age;        /* loops since the last valid RC frame (saturating) */
    uint16_t stick_ticks;   /* arm/disarm stick gesture duration */
    uint16_t fs_ticks;      /* loops in failsafe */
    uint16_t landed_ticks;
    uint16_t recover_ticks;
    uint8_t rc_seen;
    /* loop counts precomputed from the configuration (no float work per loop) */
    uint16_t timeout_ticks, sec_ticks, landed_ticks_need, fs_max_ticks, ramp_ticks;
    int32_t fs_scale_q;     /* failsafe thrust scale target from cfg, Q24 */
    int32_t fs_thrust;      /* thrust scale used in failsafe (ramps to fs_target), Q24 */
    int32_t fs_target;
    int32_t fs_step;        /* ramp step per loop, Q24 */
    int32_t last_thrust;    /* last pilot thrust scale, Q24 */
    uint8_t fs_cause;       /* TRT_FS_* bits while in FAILSAFE, 0 otherwise */
    uint8_t cmd_result;     /* TRT_CMD_* of the last arm_cmd handled (the app clears it) */
    uint8_t refuse;         /* TRT_ARM_* bits of the last refused arming */
} trt_fsm_t;

typedef struct {
    uint8_t rc_new;         /* a valid RC frame arrived since the last step */
    int8_t arm_cmd;         /* TRT_ARM, TRT_DISARM, TRT_DISARM_FORCE or 0 (none) */
    uint8_t att_ready;      /* estimator calibrated */
    uint8_t throttle_low;   /* throttle stick < 5 % */
    uint8_t yaw_right;      /* yaw stick > +90 % */
    uint8_t yaw_left;       /* yaw stick < -90 % */
    uint8_t landed;         /* | |a| - g | < 0.02 g and |w| < 0.1 rad/s (squared norms) */
    uint8_t sensor_lost;    /* no valid sensor sample for fs_rc_timeout_s (silent or invalid) */
} trt_fsm_in_t;

void trt_fsm_init(trt_fsm_t *m, const trt_cfg_t *cfg);
/* TRT_ARM_* bits that would refuse an arming now (0: it would arm). rc_age is the one of the
 * last update. The DISARMED state uses it, and so do the PREARM_CHECK bit of SYS_STATUS and
 * the reason of a refused arm command. */
uint8_t trt_fsm_arm_blockers(const trt_fsm_t *m, const trt_fsm_in_t *in);
/* Advance one loop; returns the state. *thrust_q24: the pilot thrust scale (Q24) in, the
 * thrust scale to use out (the failsafe ramp in FAILSAFE; the caller levels the setpoint). */
uint8_t trt_fsm_update(trt_fsm_t *m, const trt_fsm_in_t *in, int32_t *thrust_q24);

/* ---- whole pipeline: what one loop of the flight controller computes -----------------------*/
typedef struct {
    float gyro[3];     /* body FLU rad/s */
    float acc[3];      /* body FLU m/s^2 */
    uint8_t imu_new;   /* a new IMU sample is present (estimator runs) */
    uint8_t rc_new;    /* a new valid RC frame in rc_us[] */
    uint16_t rc_us[6]; /* pulse widths (us): roll, pitch, throttle, yaw, aux1, aux2 */
    int8_t arm_cmd;    /* TRT_ARM, TRT_DISARM, TRT_DISARM_FORCE or 0 */
    uint8_t sensor_lost; /* no valid sensor sample for fs_rc_timeout_s: ARMED -> FAILSAFE */
} trt_fc_in_t;

typedef struct {
    float u[TRT_CORE_NU];  /* F1 F2 F3 (N) a1 a2 a3 (rad) actually commanded (0 when disarmed) */
    uint16_t esc[3];       /* counts above 1 ms (0..16000) */
    uint16_t servo[3];     /* counts above 1 ms (0..16000), 8000 = centre */
    float euler[3];        /* phi theta psi (rad) */
    float pqr[3];          /* bias-corrected body rates (rad/s) */
    uint8_t state;
    uint8_t sat;
    int32_t uq[TRT_CORE_NU]; /* fixed build: u in Q16 (N, rad); u[] filled by trt_fc_out_float */
} trt_fc_out_t;

typedef struct {
    trt_cfg_t cfg;
    trt_att_t att;
    trt_lqr_t lqr;
    trt_fsm_t fsm;
    trt_sp_t sp;
    trt_spq_t spq;
    trt_rcq_t rcq;
    trt_outq_t outq;
    uint16_t rc_us[6];
    int32_t thrust_q24;   /* pilot thrust scale, Q24 (FSM input) */
    int16_t xq[6];        /* fixed build: estimator output, phi theta psi Q13, p q r Q11 */
    float a2_lo, a2_hi;   /* landed window on |a|^2: ((1 -+ 0.02) g)^2 */
    float euler[3];
    float pqr[3];
    float a2;
    uint8_t prev_state;
    uint8_t yaw_stale;    /* euler[2] (psi, not used by the law) not yet computed for att.q */
    trt_ekf_t ekf;        /* EST=ekf: the estimator besides att (always present: one layout) */
} trt_fc_t;

void trt_fc_init(trt_fc_t *fc, const trt_cfg_t *cfg); /* cfg NULL: defaults */
/* returns 0 if the sample was used, -1 if it was rejected (NaN/inf/out of range: the filter
 * and everything after it keep their state), 1 if there was none (in->imu_new == 0) */
int trt_fc_estimate(trt_fc_t *fc, const trt_fc_in_t *in);
void trt_fc_control(trt_fc_t *fc, const trt_fc_in_t *in, trt_fc_out_t *out);
/* the outputs of trt_fc_control are the ones sent: the EKF's actuator model takes them as its
 * command (EST=ekf; nothing otherwise). The loop calls it after trt_fc_control, outside the
 * control stage; trt_fc_tick does it itself when it sets the outputs. */
void trt_fc_sent(trt_fc_t *fc, const trt_fc_out_t *out);
void trt_fc_step(trt_fc_t *fc, const trt_fc_in_t *in, trt_fc_out_t *out); /* + sent, out_float */
/* state machine only (no estimator, no law): the loop calls this when it has no valid sensor
 * sample, so the failsafe and the RC timeout go on. The outputs are kept, except in FAILSAFE
 * with the sensors lost: there is no attitude to control, so the outputs go open loop to the
 * linearisation point u0 with the failsafe thrust scale (level tilts, slow descent) */
void trt_fc_tick(trt_fc_t *fc, const trt_fc_in_t *in, trt_fc_out_t *out);
/* trt_fsm_arm_blockers() for the current state of fc */
uint8_t trt_fc_arm_blockers(const trt_fc_t *fc, uint8_t sensor_lost);
/* ATTITUDE as MAVLink defines it (docs/CONVENTIONS.md, "MAVLink frames"): att[0..2] roll,
 * pitch, yaw (rad) of R_ned_frd = Rz(yaw) Ry(pitch) Rx(roll), att[3..5] the FRD body rates
 * (p, -q, -r) (rad/s) */
void trt_fc_attitude_mavlink(const trt_fc_t *fc, float att[6]);
float trt_fc_yaw(trt_fc_t *fc); /* psi of the current attitude, computed on demand */
void trt_fc_out_float(trt_fc_out_t *out); /* fixed build: u[] from uq[] (HIL/telemetry only) */
uint32_t trt_fc_sizeof(void);
void trt_fc_cfg_changed(trt_fc_t *fc);
/* Only what one PARAM_SET changed: TRT_CFG_LQR (a K entry: the Q-format gains are made again),
 * TRT_CFG_RC (receiver gains: RC scaling and the current setpoint), TRT_CFG_ATT (filter gain).
 * A receiver or filter gain then costs a few hundred cycles instead of the K re-quantisation. */
#define TRT_CFG_LQR 1u
#define TRT_CFG_RC 2u
#define TRT_CFG_ATT 4u
void trt_fc_cfg_update(trt_fc_t *fc, uint8_t what);

/* ---- the freshness rule of sensor samples (trt_common.freshness for the nodes) ------
 * A HIL sample stamped t_us is used only if it is newer than the last used one and at most
 * one period and a half past the board's own clock since then (that sample's time plus one
 * period per loop); its values are checked by trt_att_update. trt_fresh_loop, once per loop,
 * advances the clock (and the age, loops since the last used sample: the sensor timeout). A
 * rejected sample changes nothing here. */
typedef struct {
    uint64_t used_us;   /* stamp of the last used sample (valid once have is set) */
    uint32_t allow_us;  /* how far past used_us a stamp may be now */
    uint32_t period_us; /* one loop period (rounded up) */
    uint16_t age;       /* loops since the last used sample (saturating; 0xFFFF: none yet) */
    uint8_t have;
} trt_fresh_t;
enum { TRT_SAMPLE_USE = 0, TRT_SAMPLE_OLD = 1, TRT_SAMPLE_FUTURE = 2 };
void trt_fresh_init(trt_fresh_t *f, float loop_hz);
uint8_t trt_fresh_check(const trt_fresh_t *f, uint64_t t_us); /* TRT_SAMPLE_* */
/* end of a loop: used = a sample stamped t_us went into the estimator (stamped: it has a
 * stamp, i.e. HIL; the MPU6050's samples are read in the loop and have none) */
void trt_fresh_loop(trt_fresh_t *f, uint8_t used, uint8_t stamped, uint64_t t_us);

/* ---- parameters (PARAM protocol): K entries, receiver gains, accelerometer gain ------------- */
#define TRT_PARAM_NAME_LEN 16
uint16_t trt_param_count(void);
/* name: buffer of TRT_PARAM_NAME_LEN + 1; returns 0 ok, -1 bad index */
int trt_param_name(uint16_t idx, char *name);
int trt_param_find(const char *name); /* at most 16 chars, need not be terminated at 16 */
float trt_param_get(const trt_fc_t *fc, uint16_t idx);
/* returns 0 when accepted, -1 bad index, -2 NaN/inf, -3 out of range (old value kept) */
int trt_param_set(trt_fc_t *fc, uint16_t idx, float value);
void trt_param_range(uint16_t idx, float *lo, float *hi);

#ifdef __cplusplus
}
#endif
#endif /* TRT_CORE_H */
