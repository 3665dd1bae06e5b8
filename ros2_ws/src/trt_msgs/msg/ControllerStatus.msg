# Status of the LQR controller with integral action (thesis sec. 5.5, eq. 5.10).
# State error order is the firmware's (Appendix C):
#   [int roll, int pitch, int yaw, roll, pitch, yaw, p, q, r]
# Integral entries in [rad s]; angles in [rad]; rates in [rad/s].

std_msgs/Header header

uint8 MODE_DISARMED = 0
uint8 MODE_ACTIVE = 1
uint8 MODE_FAILSAFE = 2                   # an input stale or the command not finite: the
                                          # documented failsafe output (level, slow descent)
uint8 mode

# Why the controller is in failsafe (bitmask, 0 when ACTIVE or DISARMED):
uint8 FAILSAFE_ATTITUDE = 1               # no usable attitude for controller.stale_periods
                                          # periods (missing, invalid, out of range, stale)
uint8 FAILSAFE_SETPOINT = 2               # no fresh setpoint for setpoint_timeout_s
uint8 FAILSAFE_OUTPUT = 4                 # the control law's command was not finite
uint8 failsafe_reason

float64[] state_error                     # e = x - x_ref, 9 entries as above (fewer if configured)
float64[] integral                        # [rad s] integral states, same order as the first block
bool[6] saturated                         # per input F1 F2 F3 a1 a2 a3: limit hit this cycle
bool anti_windup_active                   # integration frozen because an actuator saturated
string gain_set                           # name of the gain set in use (e.g. "thesis-5.8")
uint32 gain_version                       # [-] increments every time gains are swapped live
float64 altitude_error                    # [m] altitude setpoint minus estimate (0 if hold off)
uint32 stale_inputs                       # [-] count of control periods served in failsafe
uint32 rejected_inputs                    # [-] attitude and setpoint messages rejected so far
                                          # (stamped in the future or out of order, values
                                          # not finite or out of range)
bool altitude_stale                       # altitude hold asked for but no fresh altitude:
                                          # thrust_scale from the setpoint instead
