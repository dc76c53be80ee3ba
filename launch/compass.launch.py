"""Launch the Compass stack on a full ROS 2 Jazzy install: three nodes, one parameter file.

ros2 launch compass_bringup compass.launch.py [params:=/path/to/stack.yaml]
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
    params = LaunchConfiguration("params")
    return LaunchDescription([
        DeclareLaunchArgument("params", default_value=default_params, description="stack parameter file"),
        Node(package="compass_perception", executable="perception_node", parameters=[params], output="screen"),
        Node(package="compass_perception", executable="compassnet_node", parameters=[params], output="screen"),
        Node(package="compass_grasp", executable="grasp_node", parameters=[params], output="screen"),
    ])
