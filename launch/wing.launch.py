"""Launch wing_node with the example parameters (for ROS 2 installs that
have ``launch`` and ``launch_ros``; the PyPI wheels do not).

    ros2 launch strainbeam_ros wing.launch.py
    ros2 launch strainbeam_ros wing.launch.py namespace:=left_wing \
        params_file:=/path/to/my_wing_node.yaml rerun_mode:=spawn
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("strainbeam_ros")
    default_params = os.path.join(share, "config", "wing_node.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the node, e.g. left_wing"),
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="wing_node parameters (YAML)"),
        DeclareLaunchArgument("rerun_mode", default_value="off",
                              description="off | spawn | connect | save | serve"),
        Node(
            package="strainbeam_ros",
            executable="wing_node",
            name="wing_node",
            namespace=LaunchConfiguration("namespace"),
            parameters=[LaunchConfiguration("params_file"),
                        {"rerun_mode": LaunchConfiguration("rerun_mode")}],
            output="screen",
            emulate_tty=True,
        ),
    ])
