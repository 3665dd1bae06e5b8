# Default parameters of the plant node (ROS 2 parameter-file format). The node declares every
# parameter with these defaults; `trt fly` and the launch files pass overrides on top.
plant:
  ros__parameters:
    mode: lockstep              # lockstep | realtime
    control_rate_hz: 300        # Hz, control period (thesis main loop, sec. 6.4)
    physics_rate_hz: 1000.0     # Hz, RK4 steps (physics_dt = 1 / this)
    imu_rate_hz: 300            # Hz, /trt/imu (must divide control_rate_hz)
    mag_rate_hz: 75             # Hz, /trt/mag
    baro_rate_hz: 50            # Hz, /trt/baro
    ground_truth_rate_hz: 300   # Hz, /trt/ground_truth
    seed: 0                     # sensor noise seed (a run is reproducible)
    ideal_sensors: false        # true: sensors report the truth
    initial_position: [0.0, 0.0, 1.0]   # m, world frame z up
    initial_attitude_deg: [0.0, 0.0, 0.0]  # deg, roll pitch yaw (eq. 3.2 convention)
    vehicle_config: ''          # path to a vehicle YAML; '' = trt_sim/config/vehicle.yaml
    lockstep_resend_s: 0.5      # s wall: resend the pending period this long (to 1.5 x) after its publish
    hold_s: 0.0                 # s, vehicle held still at the start (estimator calibration)
    start_paused: false         # true: publish nothing until ~/step RESUME (recorders first)
    end_s: 0.0                  # s sim time: last period, published, then the plant pauses; 0: runs on
    wait_for_nodes: ''          # 'recorder estimator ...': period 0 once they are all matched
    command_timeout_s: 0.25     # s sim time, real time only: no command for this long -> motors stop
    start_timeout_s: 0.0        # s wall: a plant held at the start starts anyway after this; 0 = never
    realtime_first: [imu]       # realtime: streams sent before the command; the rest after it
    effects:                    # effects the thesis left out (sec. 3.3); all off = the thesis
      motor_lag: false
      servo_slew: false
      servo_saturation: false
      thrust_saturation: false
      drag: false
      rotor_drag: false         # linear rotor (induced) drag: makes the accelerometer see tilt
      rotor_gyro: false
      ground: false
      wind: false
