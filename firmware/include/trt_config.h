/*
 * trt_config.h - board facts and failsafe constants that are not part of the control design.
 *
 * The control design (K, u0, PE polynomial, servo scale, limits, loop rate, filter gain, receiver
 * gains, mass, g) comes ONLY from the generated build/trt_gains.h (see Makefile GAINS_CMD).
 * Everything here may be overridden with -D on the make command line.
 */
#ifndef TRT_CONFIG_H
#define TRT_CONFIG_H

/* Servo mounting signs, Appendix C: Servo1_pwm = -a1, Servo2_pwm = a2, Servo3_pwm = -a3. */
#ifndef TRT_SERVO_SIGN_1
#define TRT_SERVO_SIGN_1 (-1.0f)
#endif
#ifndef TRT_SERVO_SIGN_2
#define TRT_SERVO_SIGN_2 (1.0f)
#endif
#ifndef TRT_SERVO_SIGN_3
#define TRT_SERVO_SIGN_3 (-1.0f)
#endif

/* Failsafe: no valid RC for 0.5 s -> level + descend, disarm when landed. */
#ifndef TRT_FS_RC_TIMEOUT_S
#define TRT_FS_RC_TIMEOUT_S 0.5f
#endif
#ifndef TRT_FS_THRUST_SCALE /* thrust scale during the descent; 1.0 = hover thrust u0 */
#define TRT_FS_THRUST_SCALE 0.95f
#endif
#ifndef TRT_FS_MAX_S /* disarm after this long in failsafe even if no landing was detected */
#define TRT_FS_MAX_S 30.0f
#endif
#ifndef TRT_FS_LANDED_S /* landed condition must hold this long (and failsafe last this long) */
#define TRT_FS_LANDED_S 1.0f
#endif

#ifndef TRT_FS_RAMP_S /* failsafe thrust scale ramps to its value over this time */
#define TRT_FS_RAMP_S 1.0f
#endif

/* Controller limits (trt_control controller.yaml: integral_limit, yaw_error_limit). Not yet in
 * the `trt lqr --emit-c` interface; the placeholder generator emits them, these are fallbacks. */
#ifndef TRT_INTEGRAL_LIMIT
#define TRT_INTEGRAL_LIMIT 0.5f
#endif
#ifndef TRT_YAW_ERROR_LIMIT
#define TRT_YAW_ERROR_LIMIT 0.5f
#endif

/* MPU6050 full scale as configured by the driver (+-2000 deg/s, +-8 g): larger readings are
 * treated as invalid samples by the estimator. */
#ifndef TRT_GYRO_RANGE_RAD_S
#define TRT_GYRO_RANGE_RAD_S 34.906585f
#endif
#ifndef TRT_ACC_RANGE_G
#define TRT_ACC_RANGE_G 8.0f
#endif

#endif
