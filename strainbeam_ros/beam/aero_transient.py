"""Compatibility name for the aeroelastic transient.

The beam and its Peters inflow states are stepped together by
:class:`~strainbeam_ros.beam.transient.Transient` itself (one
generalized-alpha step for every model; see its module docstring and
docs/theory/time-integration.md Sec. 3).  :class:`AeroTransient` is that class, refusing a model without
``aero`` as it always did; new code can call ``Transient`` directly.
"""

from __future__ import annotations

from ..errors import ModelError
from .system import BeamSystem
from .transient import Transient

__all__ = ["AeroTransient"]


class AeroTransient(Transient):
    """:class:`Transient` of a model that must have ``aero`` (same
    arguments: ``speed`` [m/s], ``mu`` initial inflow states (n_strips, N),
    ``gust``)."""

    def __init__(self, model, loads=None, rho_inf: float = 0.9, tol: float = 1e-6,
                 max_iter: int = 12, eps=None, eps_dot=None, system: BeamSystem = None,
                 speed: float = None, mu=None, gust=None):
        system = system or BeamSystem(model)
        if system.aero is None:
            raise ModelError(model.source, "aero", "AeroTransient needs a model with 'aero'")
        super().__init__(model, loads, rho_inf, tol, max_iter, eps, eps_dot, system=system,
                         speed=speed, mu=mu, gust=gust)
