<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>strainbeam_ros</name>
  <version>0.1.0</version>
  <description>
    Real-time simulation of very flexible wings with the strain-based
    geometrically nonlinear beam formulation of Su and Cesnik (2011):
    a solver library and a command line (static, modes, transient,
    flutter, linearize); the ROS 2 node wing_node (inputs: wrenches,
    nodal_loads, flight-stack body motion on body_imu / body_accel, and
    air data, flaps and gust; outputs: poses, strain, gauges,
    root_wrench, virtual imu, markers with lift, diagnostics); the
    players load_player and motion_player; and an optional rerun mirror,
    which needs the pip package rerun-sdk (not a rosdep key:
    pip install "rerun-sdk==0.41.*").  The load campaigns (strainbeam
    campaign / envelope) need dask.distributed, pyarrow and matplotlib:
    pip install "dask[distributed]" pyarrow matplotlib (Ubuntu 24.04 also
    packages python3-dask and python3-distributed, 2022.12; pyarrow only
    from pip); they are optional and not declared as rosdep keys.
  </description>
  <maintainer email="maintainers@users.noreply.strainbeamros.example">Strainbeamros maintainers</maintainer>
  <license file="LICENSE">Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>
  <!-- the build compiles the numba kernels into the package (setup.py
       build_py: python -m strainbeam_ros.node.precompile, docs/performance.md) -->
  <build_depend>python3-numpy</build_depend>
  <build_depend>python3-scipy</build_depend>
  <build_depend>python3-numba</build_depend>
  <build_depend>python3-yaml</build_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- the compiled kinematics kernels (beam/_kernels.py) -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- only for launch/wing.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
