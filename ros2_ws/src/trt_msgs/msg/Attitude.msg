# Attitude (and velocity, position) estimate from the estimator node (thesis sec. 2.2, QuatCalc
# of App. C; trt_control.thrust_drag_ekf for the EKF). World frame: z up (REP 103); body frame base_link.

uint8 ESTIMATOR_UNKNOWN = 0               # (a source that does not say: the flight controller)
uint8 ESTIMATOR_COMPLEMENTARY = 1         # the thesis firmware's QuatCalc, bit for bit
uint8 ESTIMATOR_MAHONY = 2
uint8 ESTIMATOR_MADGWICK = 3
uint8 ESTIMATOR_EKF = 4                   # thrust-aware, drag-aided error-state EKF
uint8 ESTIMATOR_EKF_STEADY = 5            # the same with its steady-state gain (the firmware's)

std_msgs/Header header                    # frame_id: base_link; stamp: the IMU sample's stamp

geometry_msgs/Quaternion orientation      # [-] unit quaternion, body to world (z up)
geometry_msgs/Vector3 euler               # [rad] roll, pitch, yaw; C_b^n = Rx Ry Rz (eq. 3.2);
                                          #   roll, yaw in (-pi, pi], pitch in [-pi/2, pi/2]
geometry_msgs/Vector3 angular_velocity    # [rad/s] bias-corrected body rates p, q, r
bool calibrated                           # false while the at-rest calibration runs
bool valid                                # true: a current estimate from a valid IMU sample.
                                          # false: no usable estimate at this stamp (the sample
                                          # was rejected, the filter is calibrating or was
                                          # reset and has not converged again); orientation,
                                          # euler, angular_velocity, velocity and position
                                          # are then NaN and must not be used
uint32 dropped_samples                    # [-] IMU samples rejected so far: NaN, Inf, out of
                                          # range, stamped in the future or out of order
geometry_msgs/Vector3 velocity            # [m/s] world frame; range [-50, 50]; an estimate
                                          #   only if velocity_covariance[0] > 0 (else 0)
float64[9] orientation_covariance         # [rad^2] attitude error about base_link x, y, z,
                                          #   row-major; all 0: not estimated
float64[9] velocity_covariance            # [m^2/s^2] velocity error, world x, y, z, row-major;
                                          #   all 0: no velocity estimate
geometry_msgs/Point position              # [m] world frame, z up: z the barometer-aided height
                                          #   (the barometer's ISA altitude datum), x and y
                                          #   dead-reckoned from the start; range +-1e5; an
                                          #   estimate only where position_covariance's
                                          #   diagonal entry is > 0 (else 0)
float64[9] position_covariance            # [m^2] position error, world x, y, z, row-major;
                                          #   all 0: no position estimate
uint8 estimator                           # [-] ESTIMATOR_* above
uint32 resets                             # [-] covariance resets since start (EKF)
