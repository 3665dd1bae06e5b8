# Controller, estimator and receiver constants (thesis sec. 2.2, 5.6, 5.7, Appendix C).
# Vehicle constants (mass, g, thrust curve, thrust_max) come from trt_sim's params, not from here.
controller:
  loop_hz: 300.0              # [Hz] control rate (sec. 6.4; Appendix C LoopFreq)
  tilt_limit_deg: 50.0        # [deg] servo tilt limit (sec. 2.1)
  thrust_min_n: 0.0           # [N] lower thrust limit per motor
  stale_periods: 3            # [-] attitude older than this many periods -> failsafe
  failsafe_thrust_scale: 0.95 # [-] thrust_scale the failsafe ramps to (slow descent)
  failsafe_ramp_s: 1.0        # [s] ramp time from the last thrust_scale to the failsafe value
  integral_limit: 0.5         # [rad s] clamp on each integral state
  yaw_error_limit: 0.5        # [rad] clamp on the integrated yaw-rate error state
estimator:
  filter: ekf                 # ekf (thrust_drag_ekf), ekf_steady (steady_ekf, the firmware's),
                              # complementary (thesis firmware), mahony, madgwick
  acc_gain: 0.005             # [-] per-sample accelerometer correction (Rx.QuatAccGain)
  gyro_calibrate_samples: 100 # [-] samples averaged for the gyro bias (Rx._GyroCalibrateSamples)
  mahony_kp: 1.0              # [1/s] Mahony proportional gain
  mahony_ki: 0.05             # [1/s^2] Mahony bias-integral gain
  gyro_range_rad_s: 34.91     # [rad/s] MPU6050 +-2000 deg/s; larger samples are dropped
  acc_range_m_s2: 78.46       # [m/s^2] MPU6050 +-8 g (as MultiWii); larger ones are dropped
# The thrust-aware, drag-aided EKF (trt_control.thrust_drag_ekf; ranges in its FIELDS). Its model
# of the vehicle is its own, never read from the simulator's vehicle.yaml: a real vehicle differs.
ekf:
  mass_kg: 1.22                  # [kg] vehicle mass it assumes (thesis Table 4.1)
  thrust_scale: 1.0              # [-] delivered over commanded thrust it assumes
  rotor_drag_coeff: 0.03         # [s/m] rotor drag per N of thrust per m/s in the rotor plane
  motor_time_constant_s: 0.05    # [s] first-order thrust lag it assumes (0 = none)
  servo_rate_deg_s: 857.142857   # [deg/s] servo slew limit (60 deg / 0.07 s, sec. 2.1)
  tilt_limit_deg: 50.0           # [deg] servo tilt limit (sec. 2.1)
  thrust_max_n: 6.3765           # [N] thrust limit per motor (650 g, fig. 2.2)
  gyro_noise_density: 8.7266e-5  # [rad/s/sqrt(Hz)] MPU6050 datasheet 0.005 deg/s/sqrt(Hz)
  accel_noise_density: 3.924e-3  # [m/s^2/sqrt(Hz)] MPU6050 datasheet 400 ug/sqrt(Hz)
  gyro_bias_walk: 1.0e-4         # [rad/s/sqrt(s)] gyro bias random walk
  accel_bias_walk: 1.0e-3        # [m/s^2/sqrt(s)] accelerometer bias random walk
  model_noise_m_s2: 0.02         # [m/s^2] error of the specific-force model, 1-sigma per sample
  drag_scale_std: 0.3            # [-] 1-sigma of rotor_drag_coeff (relative) it starts with
  drag_scale_walk: 1.0e-3        # [1/sqrt(s)] random walk of the estimated drag scale
  drag_scale_min_drag_m_s2: 0.05 # [m/s^2] predicted drag below which the scale is not updated
  wind_states: false             # [-] estimate the horizontal wind (then ground speed drifts)
  wind_std_m_s: 2.0              # [m/s] wind 1-sigma at rest, per horizontal axis
  wind_walk_m_s: 0.1             # [m/s/sqrt(s)] wind random walk per horizontal axis
  baro_noise_m: 0.12             # [m] MS5611 0.012 mbar RMS at OSR 4096 (~0.1 m) and its LSB
  mag_noise_t: 2.0e-7            # [T] HMC5883L noise per axis (2 mG)
  zero_velocity_noise_m_s: 0.02  # [m/s] zero-velocity update while on the ground
  ground_thrust_fraction: 0.3    # [-] model thrust over weight below which it is on the ground
  innovation_gate: 5.0           # [-] innovations beyond this many sigma are rejected
  calibrate_samples: 150         # [-] at-rest IMU samples of the calibration (0.5 s at 300 Hz)
  initial_attitude_deg: [0.0, 0.0, 0.0]  # [deg] roll pitch yaw at rest (a level start)
  initial_attitude_std_deg: 0.2  # [deg] roll and pitch 1-sigma of that attitude (levelled)
  initial_yaw_std_deg: 0.1       # [deg] yaw 1-sigma at rest (the initial yaw defines world x)
  initial_velocity_std_m_s: 0.05 # [m/s] velocity 1-sigma at rest
  reset_attitude_std_deg: 10.0   # [deg] attitude 1-sigma after a covariance reset
  reset_velocity_std_m_s: 1.0    # [m/s] velocity 1-sigma after a covariance reset
  valid_tilt_std_deg: 3.0        # [deg] roll or pitch 1-sigma above which the estimate is invalid
  mag_heading: true              # [-] fuse the magnetometer heading
  gyro_range_rad_s: 34.91        # [rad/s] MPU6050 +-2000 deg/s; larger samples are rejected
  acc_range_m_s2: 78.46          # [m/s^2] MPU6050 +-8 g; larger samples are rejected
  max_dt_s: 0.1                  # [s] longest gap between IMU samples propagated in one step
  imu_rate_hz: 300.0             # [Hz] IMU sample rate (sets the per-sample noise)
# Velocity hold (trt_control.velocity_hold; beyond the thesis): with the sticks centred, hold zero
# horizontal velocity on the estimator's velocity, rotor tilt first, body attitude second.
velocity_hold:
  enabled: false                 # [-] on (a scenario's velocity_hold: true sets it)
  kp: 0.6                        # [1/s] acceleration per m/s of velocity
  ki: 0.08                       # [1/s^2] acceleration per m of integrated velocity
  integral_limit_m: 2.0          # [m] clamp on the integrated velocity, per axis
  accel_limit_m_s2: 1.0          # [m/s^2] clamp on the wanted acceleration, per axis
  tilt_limit_deg: 8.0            # [deg] rotor tilt (forward, sideways) the hold may add
  attitude_limit_deg: 3.0        # [deg] body roll and pitch the hold may add beyond the tilt
  stick_deadband_deg: 0.05       # [deg] roll, pitch, forward and sideways within count as centred
receiver:
  roll_gain: 0.3              # [rad] per full stick (Rx._RecRollGain)
  pitch_gain: 0.3             # [rad] per full stick (Rx._RecPitchGain)
  yaw_gain: 0.5               # [rad/s] per full stick (Rx._RecYawGain)
  thrust_gain: 1.2            # [-] thrust_scale at full throttle (Rx._RecThrustGain)
  forward_gain: 0.35          # [rad] front-pair feed-forward tilt per full deflection
  sideways_gain: 0.35         # [rad] rear-motor feed-forward tilt per full deflection
  deadband: 0.02              # [-] stick deadband (fraction of full deflection)
  expo: 0.3                   # [-] expo 0 (linear) .. 1 (cubic)
  rc_timeout_s: 0.5           # [s] no valid frame for this long -> RC-loss action
  loss_descent_rate_m_s: 0.3  # [m/s] RC loss with an altitude estimate: descend at this rate
  loss_thrust_scale: 0.95     # [-] RC loss without altitude estimate: this thrust_scale
  altitude_range_m: 10.0      # [m] altitude knob (channel 8) full scale while holding
altitude:
  kp: 0.41                    # [1/m] thrust_scale per metre of error (wn ~ 2 rad/s with g)
  ki: 0.10                    # [1/(m s)]
  kd: 0.33                    # [s/m] on the climb rate (the estimator's, or the height's
                              #   filtered difference)
  d_filter_hz: 5.0            # [Hz] first-order low-pass of that difference (a source with no
                              #   climb rate: the barometer, ground truth)
  integral_limit: 0.2         # [-] clamp on the integral contribution to thrust_scale
  scale_min: 0.5              # [-] thrust_scale limits
  scale_max: 1.5
  tilt_compensation: true     # divide by cos(phi) cos(theta) (vertical thrust at a tilt)
