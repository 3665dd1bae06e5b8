"""Launch the simulated TRT graph: plant, estimator, controller, pilot, recorder (ROS 2 Jazzy).

Usage (a real ROS 2 install; launch is not available from the PyPI wheels)::

    ros2 launch trt_bringup sim.launch.py scenario:=attitude output:=runs/attitude/bag
    ros2 launch trt_bringup sim.launch.py pilot:=false  # your own RC source on /trt/rc

Every node reads the shared parameter file ``share/trt_bringup/config/sim.yaml`` (argument
``params_file``), the same file ``trt fly`` uses, and the scenario sets what it sets in
``trt fly`` (``trt_bringup.fly.scenario_parameters``: the plant's initial position and
attitude; the pilot reads the scenario itself). As in ``trt fly``, the scripted pilot is the
transmitter: it publishes ``/trt/rc`` and the setpoint mapper turns it into ``/trt/setpoint``.
With ``pilot:=false`` the pilot is not started and any other RC source on ``/trt/rc`` flies.
Unlike ``trt fly``, the graph runs on after the scenario's ``duration_s`` (the pilot holds the
last setpoint) until Ctrl-C, as launched graphs do.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    """The nodes, with what the scenario sets (read when the arguments are known)."""
    from trt_bringup import fly, scenario

    params = LaunchConfiguration('params_file')
    name = LaunchConfiguration('scenario').perform(context)
    per_node = fly.scenario_parameters(scenario.load(name))
    return [
        Node(package='trt_sim', executable='plant', name='plant',
             parameters=[params, per_node['plant']], output='screen'),
        Node(package='trt_control', executable='estimator', name='estimator',
             parameters=[params], output='screen'),
        Node(package='trt_control', executable='controller', name='controller',
             parameters=[params], output='screen'),
        Node(package='trt_control', executable='setpoint_mapper', name='setpoint_mapper',
             parameters=[params], output='screen'),
        Node(package='trt_bringup', executable='pilot', name='pilot',
             parameters=[params, {'scenario': name}],
             output='screen', condition=IfCondition(LaunchConfiguration('pilot'))),
        Node(package='trt_bringup', executable='recorder', name='recorder',
             parameters=[params, {'output': LaunchConfiguration('output')}],
             output='screen', condition=IfCondition(LaunchConfiguration('record'))),
    ]


def generate_launch_description():
    """Nodes of the sim graph with the shared parameters and the launch arguments."""
    default_params = os.path.join(get_package_share_directory('trt_bringup'), 'config',
                                  'sim.yaml')
    args = [
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='shared ROS 2 parameter file (also read by trt fly)'),
        DeclareLaunchArgument('scenario', default_value='hover',
                              description='built-in scenario name or scenario YAML path'),
        DeclareLaunchArgument('output', default_value='bag',
                              description='bag directory the recorder creates'),
        DeclareLaunchArgument('record', default_value='true', description='start the recorder'),
        DeclareLaunchArgument('pilot', default_value='true',
                              description='start the scripted pilot (RC on /trt/rc)'),
    ]
    return LaunchDescription(args + [OpaqueFunction(function=_nodes)])
