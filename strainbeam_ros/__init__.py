"""strainbeam_ros: strain-based geometrically nonlinear beams (Su & Cesnik 2011).

The solver library (model, kinematics, assembly, loads, static, modal,
transient, constraints, sensors) imports numpy/scipy/PyYAML only; the ROS
node (``wing_node``), the rerun mirror and the load player are thin layers
on top and import rclpy/rerun lazily.
"""

__version__ = "0.1.0"
