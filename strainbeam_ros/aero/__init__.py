"""Aerodynamics: strip-theory air loads that follow the deformation.

numpy, scipy and numba only (no ROS, rerun or YAML).  :mod:`.strips` the
strips, Peters inflow and their generalized loads and tangents
(:class:`~.strips.AeroModel`, :class:`~.strips.AeroSpec`,
:class:`~.strips.AirData`); :mod:`._kernels` their compiled node-level
load function; :mod:`.gust` gust fields and flap schedules;
:mod:`.report` the air loads of a state as numbers (the CLI's report, the
node's lift markers).  Theory: docs/theory/aerodynamics.md and
docs/theory/gusts.md.

Layering: this package imports the beam (kinematics, body motion); the
beam never imports it.  A model with ``aero`` carries an
:class:`~.strips.AeroSpec`, whose :meth:`~.strips.AeroSpec.build` gives the
:class:`~.strips.AeroModel` that ``BeamSystem`` holds and the solvers call
(dependency injection through the model).
"""

from .strips import AeroModel, AeroSpec, AirData, BodyVelocity, Flap, Surface

__all__ = ["AeroModel", "AeroSpec", "AirData", "BodyVelocity", "Flap", "Surface"]
