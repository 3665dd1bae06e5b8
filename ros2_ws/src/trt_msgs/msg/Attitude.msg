# Attitude estimate from the estimator node (thesis sec. 2.2, QuatCalc of Appendix C).

std_msgs/Header header                    # frame_id: base_link; stamp: the IMU sample's stamp

geometry_msgs/Quaternion orientation      # [-] unit quaternion, body to world (z up)
geometry_msgs/Vector3 euler               # [rad] roll, pitch, yaw; C_b^n = Rx Ry Rz (eq. 3.2)
geometry_msgs/Vector3 angular_velocity    # [rad/s] bias-corrected body rates p, q, r
bool calibrated                           # false while the gyro bias is being calibrated
bool valid                                # true: a current estimate from a valid IMU sample.
                                          # false: no usable estimate at this stamp (the sample
                                          # was rejected, the filter is calibrating or was
                                          # reset); orientation, euler and angular_velocity
                                          # are then NaN and must not be used
uint32 dropped_samples                    # [-] IMU samples rejected so far: NaN, Inf, out of
                                          # range, stamped in the future or out of order
