"""Console scripts of trt_control, quiet on Ctrl-C from their first line (trt_common.entry)."""

from trt_common.entry import quiet_main

estimator = quiet_main('trt_control.estimator_node:main')
controller = quiet_main('trt_control.controller_node:main')
setpoint_mapper = quiet_main('trt_control.setpoint_mapper_node:main')
