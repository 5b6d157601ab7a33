"""strainbeam_ros: strain-based geometrically nonlinear beams (Su & Cesnik 2011).

Layers: ``beam`` (the solver library: model, kinematics, assembly, loads,
static, modal, transient, constraints, outputs and sensors) imports numpy,
scipy and numba only; ``aero`` (strip-theory air loads and gusts) sits above
it; ``formats`` (YAML model, load and aero files) adds PyYAML; ``cli`` is the
``strainbeam`` command; the ROS node (``wing_node``) and the players in
``node`` are thin rclpy adapters over plain Python cores (``node.sim``,
``node.load_schedule``); ``viz`` imports rerun only when a mirror is made.
Dependencies and why: docs/dependencies.md.
"""

__version__ = "0.1.0"
