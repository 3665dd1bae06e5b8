# Default parameters of the bridge node (ROS 2 parameter-file format): the MAVLink 2 serial link
# to the ATmega2560 flight controller. Every parameter is read-only while running;
# the FC's own parameters appear as fc.<NAME> once the FC has listed them (those are settable).
bridge:
  ros__parameters:
    port: /dev/ttyUSB0          # pyserial URL: a device, a pty path, loop://, socket://host:port
    baud: 115200                # baud; UART0 telemetry 115200, UART1 HIL 1000000 (firmware/README)
    poll_rate_hz: 1000.0        # Hz wall clock: how often the port is read and frames published
    forward: rc                 # rc: /trt/rc -> RC_CHANNELS_OVERRIDE; setpoint: /trt/setpoint ->
                                #   RC_CHANNELS_OVERRIDE through the FC's receiver gains; none
    heartbeat_period_s: 1.0     # s, our GCS HEARTBEAT period (MAVLink convention 1 Hz)
    heartbeat_timeout_s: 3.0    # s, FC heartbeat age after which link_stats.connected is false
                                #   (the FC beats at 1 Hz, so this must be well above 1 s)
    hil: false                  # true: /trt/imu,mag,baro -> HIL_SENSOR, HIL_ACTUATOR_CONTROLS ->
                                #   /trt/actuator_command (stamped with the IMU sample's stamp)
    param_timeout_s: 1.0        # s, longest wait for the FC to echo a PARAM_SET (3 attempts)
    forward_timeout_s: 0.5      # s, an RC frame or setpoint older than this by the node's clock
                                #   (or stamped in the future, or not newer) is not forwarded
    servo_sign: [-1.0, 1.0, -1.0]  # -, servo mounting signs s1..s3 of eq. 2.3 (firmware
                                #   include/trt_config.h: servos 1 and 3 mirror-mounted)
    vehicle_config: ''          # trt_sim vehicle YAML for eq. 2.2 / 2.3; '' = trt_sim's default
    telemetry_port: ''          # pyserial URL of a second FC port read for telemetry (HIL: the
                                #   UART0 pty beside UART1); '' = none
    telemetry_baud: 115200      # baud of telemetry_port
