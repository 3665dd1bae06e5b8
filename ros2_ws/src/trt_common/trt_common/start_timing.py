"""Wall-clock timing of a node held at its start (pure: no ROS).

The node side (:class:`trt_common.node_params.StartGate`, the nodes' logs) and the pure
schedules (:mod:`trt_sim.plant_schedule`) read these from here, so a schedule does not import
the ROS parameter and QoS module to learn a number.
"""

#: Wall time [s] a :class:`~trt_common.node_params.StartGate`'s condition must hold, with the
#: graph unchanged: a node appears in the graph before all its endpoints do, and two other nodes
#: match each other a little after this node sees both.
START_SETTLE_S = 0.5
#: Wall time [s] between the log lines of a node held at its start.
START_LOG_S = 5.0
