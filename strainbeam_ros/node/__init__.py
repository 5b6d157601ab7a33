"""The ROS 2 layer.  Plain Python (no rclpy): ``params`` (the parameter
table), ``sim`` (``WingSim``, the simulation core) with ``inputs`` (input
types and message checks), ``diagnostics``, ``startup`` (model and stepper
from the parameters), ``stepper`` (the Stepper protocol), ``drive`` (held
inputs into the stepper), ``outputs`` (``TickOutput``), ``lockstep``
(lockstep ticks, tentative steps, lag); ``flight``,
``load_schedule`` and ``motion_schedule`` (what the players publish when),
``common``.  ROS adapters over them: ``wing_node`` (``WingNode``),
``load_player`` (``LoadPlayer``), ``motion_player`` (``MotionPlayer``),
``player`` (what the two players share), ``messages``."""
