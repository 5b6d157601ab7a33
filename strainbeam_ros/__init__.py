"""strainbeam_ros: strain-based geometrically nonlinear beams (Su & Cesnik 2011).

The solver library (``beam``: model, kinematics, assembly, loads, static,
modal, transient, constraints, outputs and sensors; ``aero``: strip-theory
air loads and gusts above it) imports numpy/scipy/PyYAML only; the ROS
node (``wing_node``) and the load player are thin rclpy adapters over plain
Python cores (``node.sim``, ``node.load_schedule``), and the rerun mirror
imports rerun only when a mirror is made.
"""

__version__ = "0.1.0"
