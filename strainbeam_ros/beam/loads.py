"""External loads: point and distributed forces and moments, and signals.

A load's components are either *dead* (``follower=False``: fixed in the
body frame B) or *follower* (``follower=True``: fixed in the local frame w
of the node, turning with it).  Forces in N (point) or N/m (distributed),
moments in N m or N m/m.  Each load is scaled by its signal s(t)
(dimensionless).  Parsing from YAML lives in :mod:`strainbeam_ros.formats.load_file`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np


class Signal:
    """Time history s(t) that scales a load.  Types (load file ``signal``):

    constant            s = 1
    step  {t0}          s = 0 for t < t0, 1 after
    ramp  {t0, t1}      0 before t0, linear to 1 at t1, 1 after
    sine  {omega, phase, t0}  s = sin(omega (t - t0) + phase) for t >= t0,
                              0 before (omega in rad/s, phase in rad)
    table {t, value}    piecewise-linear, held constant outside the table
    """

    def __init__(self, type="constant", t0=0.0, t1=None, omega=0.0, phase=0.0,
                 t=None, value=None):
        self.type = type
        self.t0 = float(t0)
        self.t1 = None if t1 is None else float(t1)
        self.omega = float(omega)
        self.phase = float(phase)
        self.t = None if t is None else np.asarray(t, float)
        self.value = None if value is None else np.asarray(value, float)

    def __call__(self, t: float) -> float:
        ty = self.type
        if ty == "constant":
            return 1.0
        if ty == "step":
            return 1.0 if t >= self.t0 else 0.0
        if ty == "ramp":
            if t <= self.t0:
                return 0.0
            if t >= self.t1:
                return 1.0
            return (t - self.t0) / (self.t1 - self.t0)
        if ty == "sine":
            if t < self.t0:
                return 0.0
            return float(np.sin(self.omega * (t - self.t0) + self.phase))
        if ty == "table":
            return float(np.interp(t, self.t, self.value))
        raise ValueError(f"unknown signal type {ty!r}")

    def __repr__(self):
        return f"Signal({self.type!r})"


CONSTANT = Signal()


@dataclass
class PointLoad:
    """Force (3,) [N] and moment (3,) [N m] at global node ``node``."""

    node: int
    force: np.ndarray
    moment: np.ndarray
    follower: bool = False
    signal: Signal = CONSTANT
    name: str = ""


@dataclass
class DistributedLoad:
    """Uniform force (3,) [N/m] and moment (3,) [N m/m] over ``member``,
    optionally only over arc lengths ``s_range`` = (s0, s1) [m] (applied to
    the elements lying inside the range)."""

    member: str
    force: np.ndarray
    moment: np.ndarray
    follower: bool = False
    signal: Signal = CONSTANT
    s_range: Optional[tuple] = None


@dataclass
class ThrustInput:
    """Thrust [N] of the thruster ``name`` scaled by ``signal`` (a load
    file's ``thrust`` schedule, free flight)."""

    name: str
    force: float
    signal: object


@dataclass
class LoadSet:
    """All external loads of a case.  Gravity comes from the model.

    ``body_motion``: an optional prescribed motion of the body frame
    (:class:`~strainbeam_ros.beam.body_motion.BodyMotion`), whose inertial
    loads the analyses add (static and modes at t = 0)."""

    point: list = field(default_factory=list)
    distributed: list = field(default_factory=list)
    #: air-load inputs of a model with 'aero' (strainbeam_ros/aero/gust.py): gust fields
    #: and flap deflection schedules
    gusts: list = field(default_factory=list)
    flaps: list = field(default_factory=list)
    #: prescribed motion of the body frame (beam/body_motion.py) or None
    body_motion: object = None
    #: thrust schedules of a free-flight model (ThrustInput), added to the
    #: held thrust input (beam/step_inputs.py)
    thrust: list = field(default_factory=list)

    def is_empty(self) -> bool:
        return (not self.point and not self.distributed and not self.gusts and not self.flaps
                and self.body_motion is None and not self.thrust)
