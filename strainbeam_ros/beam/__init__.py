"""The solver: strain-based geometrically nonlinear beams (Su & Cesnik 2011).

numpy, scipy and numba only (no ROS, rerun or YAML): model description, kinematics,
the system (residual, tangent), loads, constraints, and the static, modal and
transient analyses.
"""
