# What `trt fly` (and `trt hil`) check in a flight's summary (trt_bringup.checks). A check that
# fails is a warning (in summary.json and on stderr) and makes the run incomplete: exit status
# 1. Override one for a run with `trt fly ... --check NAME=VALUE` (repeatable).
# docs/RUNNING.md ("Failsafes and warnings") says what each means.
max_attitude_deg:
  value: 30.0
  unit: deg
  description: largest |roll| or |pitch| (the truth, else the estimate)
max_saturation_s:
  value: 0.5
  unit: s
  description: time with any actuator at a limit (thrust at 0 or its maximum, tilt at its stop)
max_hover_altitude_change_m:
  value: 1.0
  unit: m
  description: largest |z - z(start)| in a hover (a scenario without segments)
max_altitude_error_m:
  value: 1.0
  unit: m
  description: largest |z - setpoint| while altitude hold is on
max_startup_s:
  value: 1.0
  unit: s
  description: the start-up phase (failsafe until the first attitude, the estimator's calibration)
max_in_flight_failsafe_s:
  value: 0.0
  unit: s
  description: time in failsafe after the start-up phase
max_altitude_stale_s:
  value: 0.0
  unit: s
  description: time in flight the altitude hold had no fresh, valid altitude (altitude_stale)
max_rc_lost_s:
  value: 0.0
  unit: s
  description: time the setpoint mapper flew its RC-loss action after the first valid frame
