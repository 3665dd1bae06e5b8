# Pilot setpoint for the LQR controller (thesis sec. 5.6, fig. 5.6).
# SP_x shifts the state reference; SP_u adds thrust scaling and tilt feed-forward.
# Angles follow the thesis Euler convention: C_b^n = Rx(roll) Ry(pitch) Rz(yaw) (eq. 3.2),
# positive setpoint gives a positive angle change.

std_msgs/Header header

# SP_x: state setpoint
float64 roll                # [rad] desired roll angle; range [-0.5, 0.5]
float64 pitch               # [rad] desired pitch angle; range [-0.5, 0.5]
float64 yaw_rate            # [rad/s] desired yaw rate about body z; range [-2, 2]

# SP_u: input setpoint
float64 thrust_scale        # [-] scale of hover thrust: 1 = hover (u0), 0 = motors idle;
                            #     range [0, 2]. Multiplies F1..F3 as the firmware's Ctrl.Thrust.
float64 forward             # [rad] feed-forward tilt of the front pair (motors 1 and 2 together);
                            #     positive moves the vehicle toward body +x; range [-0.87, 0.87]
float64 sideways            # [rad] feed-forward tilt of the rear motor 3;
                            #     positive moves the vehicle toward body +y; range [-0.87, 0.87]

# Altitude hold (sec. 5.7)
bool altitude_hold          # true: the altitude controller overrides thrust_scale
float64 altitude            # [m] desired height in the world frame (z up); used if altitude_hold

# Where it comes from
bool rc_lost                # true: no valid RC frame for receiver.rc_timeout_s; this setpoint is
                            #     the mapper's RC-loss action (level, zero rates, slow descent)
