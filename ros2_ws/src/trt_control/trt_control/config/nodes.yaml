# Node-only parameters of trt_control (ROS 2 parameter-file format). The control constants
# themselves are in controller.yaml and lqr.yaml; the nodes declare those too, as
# <section>.<key> (e.g. controller.stale_periods, estimator.filter, receiver.roll_gain).
estimator:
  ros__parameters:
    publish_during_calibration: true   # publish attitude (calibrated=false) while calibrating
controller:
  ros__parameters:
    attitude_source: estimator   # estimator: /trt/attitude; ground_truth: /trt/ground_truth
    altitude_source: baro        # baro: /trt/baro (MS5611 model); ground_truth; none
    input_timeout_s: 0.02        # s wall: a clock period with no attitude by then is served stale
    armed: true                  # start armed
    lqr.config: ''               # LQR YAML ('' = trt_control/config/lqr.yaml)
    lqr.q_diag: [0.0]            # Q diagonal; [0.0] = from lqr.config. Setting it re-solves live
    lqr.r_diag: [0.0]            # R diagonal; [0.0] = from lqr.config. Setting it re-solves live
    gains.k: [0.0]               # 54 values (6 x 9, firmware order) set K directly; [0.0] = LQR
setpoint_mapper:
  ros__parameters:
    altitude_source: baro        # baro | ground_truth | none (RC-loss descent, hold latch)
    publish_rate_hz: 50.0        # Hz sim time: setpoint timer (ticks with no RC frame in 1.5 periods)
