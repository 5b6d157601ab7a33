"""Launch one wing_node with the example parameters (for ROS 2 installs
that have ``launch`` and ``launch_ros``; the PyPI wheels do not).

    ros2 launch strainbeam_ros wing.launch.py
    ros2 launch strainbeam_ros wing.launch.py namespace:=left_wing \
        model_file:=hale_wing_flight_left.yaml rerun_mode:=spawn

A namespace never picks a model: ``namespace:=left_wing`` without a
``model_file`` (argument or params file) is refused, since it would run the
default right wing (strainbeam_ros.node.launch_args.wing_launch_check).
A whole aircraft (both wings and a tail) runs in one node:
``ros2 launch strainbeam_ros aircraft.launch.py``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _node(context):
    from strainbeam_ros.node.launch_args import LaunchArgumentError, wing_launch_check
    from strainbeam_ros.resources import resolve_config

    def arg(name):
        return LaunchConfiguration(name).perform(context)

    ns, model_file, params_file = arg("namespace"), arg("model_file"), arg("params_file")
    problem = wing_launch_check(ns, model_file, params_file)
    if problem:
        raise LaunchArgumentError(problem)
    overrides = {"rerun_mode": arg("rerun_mode")}
    if model_file:
        overrides["model_file"] = str(resolve_config(model_file).resolve())
    return [Node(package="strainbeam_ros", executable="wing_node", name="wing_node",
                 namespace=ns, parameters=[params_file, overrides], output="screen",
                 emulate_tty=True)]


def generate_launch_description():
    # the installed share folder (ament index), as the node finds its models
    from strainbeam_ros.resources import find_config
    default_params = str(find_config("wing_node.yaml"))
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the node, e.g. left_wing"),
        DeclareLaunchArgument("model_file", default_value="",
                              description="model YAML (relative: working directory, then "
                              "the package's config/); required with a namespace"),
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="wing_node parameters (YAML)"),
        DeclareLaunchArgument("rerun_mode", default_value="off",
                              description="off | spawn | connect | save | serve"),
        OpaqueFunction(function=_node),
    ])
