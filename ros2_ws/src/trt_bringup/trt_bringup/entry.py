"""Console scripts of trt_bringup, quiet on Ctrl-C from their first line (trt_common.entry)."""

from trt_common.entry import quiet_main

trt = quiet_main('trt_bringup.cli:main')
pilot = quiet_main('trt_bringup.pilot_node:main')
recorder = quiet_main('trt_bringup.recorder_node:main')
state_publisher = quiet_main('trt_bringup.state_publisher_node:main')
