# Defaults of the trt_bringup nodes' parameters (ROS 2 parameter-file format). Each node
# declares these, with the unit and range of its spec table; sim.yaml and the launch files set
# what a run changes.
pilot:
  ros__parameters:
    scenario: hover              # built-in name or scenario YAML path
    rate_hz: 50.0                # [Hz] of sim time: RC frames / setpoints (thesis sec. 2.2)
    setpoint_topic: /trt/setpoint  # output setpoint: the topic published on
    output: rc                   # rc: /trt/rc through the setpoint mapper; setpoint: direct
recorder:
  ros__parameters:
    output: bag                  # bag directory to create ('' = rosbag2_<date>-<time>)
    topics: ['']                 # name or name=pkg/msg/Type entries; [''] = none listed
    record_all_trt: true         # also record any other /trt/* topic discovered
    discovery_period_s: 0.2      # [s] wall time between graph discoveries
    flush_interval_s: 0.2        # [s] wall time: the chunk in memory goes out at least this often
    chunk_bytes: 262144          # [B] MCAP chunk size
    compression: ''              # '' or zstd: MCAP chunk compression
    derive_rate_hz: 25.0         # [Hz] sim time: odometry and /tf written into the bag; 0 = none
    vehicle_config: ''           # vehicle YAML (rotor arms of the /tf frames); '' = default
    flush_after: ['']            # topics after whose message the chunk is flushed early
    resume_plant: ''             # the held plant's ~/step service to RESUME once all are heard
    wait_for_nodes: ''           # space-separated node names heard before resume_plant
state_publisher:
  ros__parameters:
    rate_hz: 25.0                # [Hz] of sim time: odometry (and /tf) published
    vehicle_config: ''           # vehicle YAML (rotor arms of the /tf frames); '' = default
