"""The solver: strain-based geometrically nonlinear beams (Su & Cesnik 2011).

numpy, scipy and numba only (no ROS, rerun or YAML): model description, kinematics,
the system (residual, tangent), loads, constraints, the static, modal and
transient analyses (the stepper's inputs: ``step_inputs``), the sensors and
flight outputs (``outputs``), quaternions, and the aeroelastic
linearization (``flutter``, ``linear``).  The strip-theory air loads are
the ``strainbeam_ros.aero`` package, above this one: a model with
``aero`` brings its AeroModel through its spec, never by import.
"""
