# Shared parameters of the simulated TRT graph, ROS 2 params-file format keyed by node name.
# Read by `ros2 launch trt_bringup sim.launch.py` (every node gets this file) and by `trt fly`
# (the same file, so there is one copy of the run parameters). Each package keeps the defaults
# of its own parameters in its config/*.yaml; put here only what a run sets or overrides.
# Sim time: the plant publishes /clock; every other node runs on it (use_sim_time: true).
plant:
  ros__parameters:
    use_sim_time: false          # the plant is the clock source
    hold_s: 0.5                  # [s] held still at the start: the estimator's calibration
                                 # at rest (EKF 150 samples, 0.5 s at 300 Hz; the attitude
                                 # filters 100) sees a vehicle at rest, and the EKF starts
                                 # filtering when the vehicle flies (a held vehicle does not
                                 # follow the thrust model)
    # Linear rotor drag (trt_sim effect, off in the thesis model): without it the accelerometer
    # only ever sees the thrust direction and no attitude estimator can find "level" in flight.
    # `trt fly --effects none` (with --ideal-sensors) flies the thesis model exactly.
    effects:
      rotor_drag: true
estimator:
  ros__parameters:
    use_sim_time: true
controller:
  ros__parameters:
    use_sim_time: true
setpoint_mapper:
  ros__parameters:
    use_sim_time: true
pilot:
  ros__parameters:
    use_sim_time: true
    scenario: hover              # built-in name (attitude, tilt, altitude, pitch-tracking,
                                 # hover) or a YAML path; the launch argument overrides it
    rate_hz: 50.0                # [Hz] of sim time (RC frame rate, thesis sec. 2.2)
    output: rc                   # rc: fly through the setpoint mapper (/trt/rc); setpoint:
                                 # publish /trt/setpoint directly (then run no mapper)
    setpoint_topic: /trt/setpoint
recorder:
  ros__parameters:
    use_sim_time: true           # bag log time = receive time in sim time
    output: bag                  # bag directory to create (must not exist; '': rosbag2_<time>)
    record_all_trt: true         # also record any other /trt/* topic discovered
    discovery_period_s: 0.2      # [s] wall time
    flush_interval_s: 0.2        # [s] wall time: the chunk in memory goes out at least this
                                 # often (checked every 0.05 s): a SIGKILL loses at most the
                                 # last 0.25 s of messages received
    compression: ''              # '' or zstd: MCAP chunk compression
    derive_rate_hz: 25.0         # [Hz] of sim time: odometry (and /tf without tf2_msgs)
                                 # written from ground truth and attitude; 0 = none
    vehicle_config: ''           # vehicle YAML (rotor arms of the /tf rotor frames)
    flush_after: [/trt/controller_status]  # flush after the period's last message (the
                                           # controller publishes it after the command)
    chunk_bytes: 262144          # [B]
    resume_plant: ''             # the held plant's ~/step service: RESUME it once every node
                                 # of wait_for_nodes is heard (sim.launch.py sets both)
    wait_for_nodes: ''           # space-separated node names
    # The graph contract (README topic table): subscribed before the publishers start, so
    # nothing is lost to discovery latency.
    topics:
      - /clock=rosgraph_msgs/msg/Clock
      - /trt/imu=sensor_msgs/msg/Imu
      - /trt/mag=sensor_msgs/msg/MagneticField
      - /trt/baro=sensor_msgs/msg/FluidPressure
      - /trt/ground_truth=trt_msgs/msg/VehicleState
      - /trt/attitude=trt_msgs/msg/Attitude
      - /trt/rc=trt_msgs/msg/RcInput
      - /trt/setpoint=trt_msgs/msg/Setpoint
      - /trt/actuator_command=trt_msgs/msg/ActuatorCommand
      - /trt/controller_status=trt_msgs/msg/ControllerStatus
      - /trt/link_stats=trt_msgs/msg/LinkStats
