"""Console scripts of trt_sim, quiet on Ctrl-C from their first line (:mod:`trt_common.entry`)."""

from trt_common.entry import quiet_main

plant = quiet_main('trt_sim.plant_node:main')
