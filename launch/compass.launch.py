"""Launch the Compass stack on a full ROS 2 Jazzy install: three nodes, one parameter file.

ros2 launch compass_bringup compass.launch.py [params:=/path/to/stack.yaml] [autostart:=false]

The nodes are lifecycle nodes: by default each configures and activates itself; with autostart:=false they
wait unconfigured for a lifecycle manager (their ~/change_state services).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description():
    """Perception, CompassNet and grasp nodes with config/stack.yaml."""
    default_params = os.path.join(get_package_share_directory("compass_bringup"), "config", "stack.yaml")
    params = [LaunchConfiguration("params"), {"autostart": LaunchConfiguration("autostart")}]
    return LaunchDescription([
        DeclareLaunchArgument("params", default_value=default_params, description="stack parameter file"),
        DeclareLaunchArgument("autostart", default_value="true",
                              description="configure and activate the nodes at start (false: a manager does)"),
        Node(package="compass_perception", executable="perception_node", parameters=params, output="screen"),
        Node(package="compass_perception", executable="compassnet_node", parameters=params, output="screen"),
        Node(package="compass_grasp", executable="grasp_node", parameters=params, output="screen"),
    ])
