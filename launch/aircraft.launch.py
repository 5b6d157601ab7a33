"""Launch the whole aircraft in ONE wing_node: every lifting surface in one
model (default config/hale_aircraft.yaml: the HALE wing both sides and a
tail), one root wrench per surface and the whole model's body_wrench,
inertia and added_mass (docs/node.md "Aircraft"). Replaces the three
processes (left wing, right wing, tail) of earlier releases.

    ros2 launch strainbeam_ros aircraft.launch.py
    ros2 launch strainbeam_ros aircraft.launch.py rate:=250 body_axes:=FRD \
        use_sim_time:=true namespace:=aircraft model_file:=my_aircraft.yaml

Arguments (strings, converted by strainbeam_ros.node.launch_args):
model_file (relative: the working directory, then the package's config
folder), rate [Hz], body_axes (FLU | FRD: the axes of body_imu /
body_accel; FRD for PX4 and ArduPilot), use_sim_time, namespace.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = (
    ("model_file", "hale_aircraft.yaml",
     "model YAML with every surface; relative: working directory, then the package's config/"),
    ("rate", "100.0", "tick rate rate_hz [Hz]"),
    ("body_axes", "FLU", "axes of body_imu / body_accel: FLU (REP-103) or FRD (PX4, ArduPilot)"),
    ("use_sim_time", "false", "follow /clock"),
    ("namespace", "", "namespace of the node"),
)


def _node(context):
    from strainbeam_ros.node.launch_args import aircraft_parameters

    def arg(name):
        return LaunchConfiguration(name).perform(context)

    params = aircraft_parameters(model_file=arg("model_file"), rate=arg("rate"),
                                 body_axes=arg("body_axes"), use_sim_time=arg("use_sim_time"))
    return [Node(package="strainbeam_ros", executable="wing_node", name="wing_node",
                 namespace=arg("namespace"), parameters=[params], output="screen",
                 emulate_tty=True)]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=desc)
         for name, default, desc in ARGUMENTS]
        + [OpaqueFunction(function=_node)])
