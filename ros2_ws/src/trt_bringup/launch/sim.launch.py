"""Launch the simulated TRT graph: plant, estimator, controller, pilot, recorder (ROS 2 Jazzy).

Usage (a real ROS 2 install; launch is not available from the PyPI wheels)::

    ros2 launch trt_bringup sim.launch.py scenario:=attitude output:=runs/attitude/bag
    ros2 launch trt_bringup sim.launch.py pilot:=false  # your own RC source on /trt/rc

Every node reads the shared parameter file ``share/trt_bringup/config/sim.yaml`` (argument
``params_file``), the same file ``trt fly`` uses, and the scenario sets what it sets in
``trt fly`` (``trt_bringup.fly.scenario_parameters``: the plant's initial position and
attitude, the estimator's initial attitude, the controller's velocity hold; the pilot reads
the scenario itself). As in ``trt fly``, the scripted pilot is the
transmitter: it publishes ``/trt/rc`` and the setpoint mapper turns it into ``/trt/setpoint``.
With ``pilot:=false`` the pilot is not started and any other RC source on ``/trt/rc`` flies.
Unlike ``trt fly``, the graph runs on after the scenario's ``duration_s`` (the pilot holds the
last setpoint) until Ctrl-C, as launched graphs do.

The processes start in any order, so period 0 waits until nobody would miss it: the plant
(its ``wait_for_nodes`` names every other node launched) until all of them hear its topics,
and, with the recorder, for the recorder's RESUME, sent once the recorder hears every other
node's topics. So the bag starts at sim time 0 on every topic, as a ``trt fly`` bag does. A
held plant logs what it waits for every 5 s, and starts anyway after ``START_TIMEOUT_S``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

#: Wall time [s] after which the plant starts even if a node it waits for never came (a
#: recorder that failed, say): it then says so, instead of holding the graph for ever.
START_TIMEOUT_S = 60.0


def _flag(context, name):
    """A boolean launch argument, read as launch's conditions read one ('true', '1', ...)."""
    value = LaunchConfiguration(name).perform(context).strip().lower()
    if value not in ('true', '1', 'false', '0'):
        raise ValueError(f"launch argument {name}: expected 'true' or 'false', got {value!r}")
    return value in ('true', '1')


def _nodes(context):
    """The nodes, with what the scenario sets (read when the arguments are known)."""
    from trt_bringup import fly, scenario

    params = LaunchConfiguration('params_file')
    name = LaunchConfiguration('scenario').perform(context)
    per_node = fly.scenario_parameters(scenario.load(name))
    rest = {                                     # name: (package, executable, extra params)
        'estimator': ('trt_control', 'estimator', dict(per_node['estimator'])),
        'controller': ('trt_control', 'controller', dict(per_node['controller'])),
        'setpoint_mapper': ('trt_control', 'setpoint_mapper', None),
    }
    if _flag(context, 'pilot'):
        rest['pilot'] = ('trt_bringup', 'pilot', {'scenario': name})
    if _flag(context, 'record'):
        rest['recorder'] = ('trt_bringup', 'recorder', {'output': LaunchConfiguration('output')})
    hold = fly.start_hold_parameters(rest)          # period 0 once no node would miss it
    plant_params = dict(per_node['plant'], start_timeout_s=START_TIMEOUT_S, **hold['plant'])
    if 'recorder' in hold:
        rest['recorder'][2].update(hold['recorder'])
    plant = Node(package='trt_sim', executable='plant', name='plant',
                 parameters=[params, plant_params], output='screen')
    return [plant] + [Node(package=pkg, executable=exe, name=node_name,
                           parameters=[params] + ([extra] if extra else []), output='screen')
                      for node_name, (pkg, exe, extra) in rest.items()]


def generate_launch_description():
    """Nodes of the sim graph with the shared parameters and the launch arguments."""
    default_params = os.path.join(get_package_share_directory('trt_bringup'), 'config',
                                  'sim.yaml')
    args = [
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='shared ROS 2 parameter file (also read by trt fly)'),
        DeclareLaunchArgument('scenario', default_value='hover',
                              description='built-in scenario name or scenario YAML path'),
        DeclareLaunchArgument('output', default_value='',
                              description="bag directory the recorder creates ('': "
                                          "rosbag2_<date>-<time>, as ros2 bag record)"),
        DeclareLaunchArgument('record', default_value='true', description='start the recorder'),
        DeclareLaunchArgument('pilot', default_value='true',
                              description='start the scripted pilot (RC on /trt/rc)'),
    ]
    return LaunchDescription([*args, OpaqueFunction(function=_nodes)])
