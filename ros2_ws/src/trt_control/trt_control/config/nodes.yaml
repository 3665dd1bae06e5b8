# Node-only parameters of trt_control (ROS 2 parameter-file format). The control constants
# themselves are in controller.yaml and lqr.yaml; the nodes declare those too, as
# <section>.<key> (e.g. controller.stale_periods, estimator.filter, receiver.roll_gain).
estimator:
  ros__parameters:
    publish_during_calibration: true   # publish attitude (calibrated=false) while calibrating
    imu_timeout_s: 0.05                # s sim time: longest IMU gap the filter integrates over
controller:
  ros__parameters:
    attitude_source: estimator   # estimator: /trt/attitude; ground_truth: /trt/ground_truth
    altitude_source: estimate    # estimate: the estimator's height and climb rate (the EKF's;
                                 # /trt/baro for filters without one); baro: /trt/baro (MS5611
                                 # model); ground_truth; none
    input_timeout_s: 0.5         # s wall, lockstep: a period whose attitude never came is served
                                 # without one after this (only when the estimator is silent)
    setpoint_timeout_s: 0.3      # s sim time: no fresh setpoint for this long -> failsafe
    altitude_timeout_s: 0.2      # s sim time: an older altitude is not used (baro is 50 Hz)
    altitude_max_std_m: 0.3      # m: an estimated height with a larger 1-sigma is not used
                                 # (the EKF's is about 0.02 m with the barometer)
    armed: true                  # start armed
    lqr.config: ''               # LQR YAML ('' = trt_control/config/lqr.yaml)
    lqr.q_diag: [0.0]            # Q diagonal; [0.0] = from lqr.config. Setting it re-solves live
    lqr.r_diag: [0.0]            # R diagonal; [0.0] = from lqr.config. Setting it re-solves live
    gains.k: [0.0]               # 54 values (6 x 9, firmware order) set K directly; [0.0] = LQR
setpoint_mapper:
  ros__parameters:
    altitude_source: baro        # baro | estimate | ground_truth | none (RC-loss descent, hold
                                 # latch; the barometer's datum is the EKF height's, and estimate
                                 # costs a 300 Hz /trt/attitude subscription for a 50 Hz node)
    publish_rate_hz: 50.0        # Hz sim time: setpoint timer (ticks with no RC frame in 1.5 periods)
    altitude_timeout_s: 0.2      # s sim time: an older altitude is not used (baro is 50 Hz)
    altitude_max_std_m: 0.3      # m: an estimated height with a larger 1-sigma is not used
