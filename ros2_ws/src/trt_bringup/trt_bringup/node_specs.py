"""The trt_bringup nodes' parameters: one spec table per node, defaults in config/nodes.yaml.

Each entry is ``name: (unit, description, range or None)``, as
:func:`trt_common.node_params.declare_all` takes it; the defaults come from
``config/nodes.yaml`` (one source), the run's values from ``config/sim.yaml`` or the launch.
"""

from __future__ import annotations

import pathlib
from typing import TYPE_CHECKING

from trt_common.node_params import declare_all, load_defaults

if TYPE_CHECKING:
    from trt_bringup.pilot_node import PilotNode
    from trt_bringup.recorder_node import RecorderNode

CONFIG = pathlib.Path(__file__).resolve().parent / 'config' / 'nodes.yaml'

PILOT = {
    'scenario': ('-', 'built-in scenario name or scenario YAML path', None),
    'rate_hz': ('Hz', 'sim-time rate of RC frames or setpoints', (0.1, 1000.0)),
    'setpoint_topic': ('-', 'topic of the setpoints with output: setpoint', None),
    'output': ('-', 'rc (through the setpoint mapper) or setpoint (direct)', None),
}
RECORDER = {
    'output': ('-', "bag directory to create ('' = rosbag2_<date>-<time>)", None),
    'topics': ('-', 'name or name=pkg/msg/Type entries recorded from the start', None),
    'record_all_trt': ('-', 'also record any other /trt/* topic discovered', None),
    'discovery_period_s': ('s', 'wall time between graph discoveries', (0.01, 60.0)),
    'flush_interval_s': ('s', 'wall time: the chunk in memory goes out at least this often',
                         (0.01, 60.0)),
    'chunk_bytes': ('B', 'MCAP chunk size', (1024, 1 << 30)),
    'compression': ('-', "MCAP chunk compression: '' or zstd", None),
    'derive_rate_hz': ('Hz', 'sim-time rate of the odometry and /tf written; 0 = none',
                       (0.0, 1000.0)),
    'vehicle_config': ('-', "vehicle YAML (rotor arms of the /tf frames); '' = default", None),
    'flush_after': ('-', 'topics after whose message the chunk is flushed early', None),
    'resume_plant': ('-', "the held plant's ~/step service, RESUMEd once all are heard", None),
    'wait_for_nodes': ('-', 'space-separated node names heard before resume_plant', None),
}
STATE_PUBLISHER = {
    'rate_hz': ('Hz', 'sim-time rate of the odometry (and /tf) published', (0.1, 1000.0)),
    'vehicle_config': ('-', "vehicle YAML (rotor arms of the /tf frames); '' = default", None),
}


def declare(node: PilotNode | RecorderNode, node_name: str, specs: dict) -> dict:
    """Declare ``specs`` on ``node`` with the defaults of ``node_name``; returns the values."""
    return declare_all(node, specs, load_defaults(CONFIG, node_name))
