"""Console scripts of trt_bridge, quiet on Ctrl-C from their first line (trt_common.entry)."""

from trt_common.entry import quiet_main

bridge = quiet_main('trt_bridge.bridge_node:main')
