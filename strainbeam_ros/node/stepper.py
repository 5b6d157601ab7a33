"""What :class:`~strainbeam_ros.node.sim.WingSim` needs of its stepper.

The node's stepper is a :class:`strainbeam_ros.beam.transient.Transient`
(:func:`~strainbeam_ros.node.startup.make_transient`); tests pass fakes that
implement :class:`Stepper` (test/node/test_sim.py).  The core hands the
held inputs over with ``set_inputs`` between steps (they take effect at
the next step) and reads the state after each; with ``aero`` not None the
stepper is a ``Transient`` whose air loads the core also reads back for
the lift markers (:class:`AeroStepper`).  Root wrench and IMU readings
come from steppers that also implement :class:`FlightStepper`; free flight
(``flight_mode: free``, node/free_flight.py) needs a :class:`FreeStepper`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping, Optional, Protocol, runtime_checkable

import numpy as np

from ..errors import StrainbeamError

if TYPE_CHECKING:       # annotations only: the node core needs no solver module for them
    from ..beam.loads import LoadSet

#: what the core treats as a failed solver call (anything else is a bug)
SOLVER_ERRORS = (StrainbeamError, ArithmeticError, ValueError, np.linalg.LinAlgError)


class StaticSolution(Protocol):
    """What the core reads of a static solution: its Newton iterations."""

    iterations: int


class Stepper(Protocol):
    """The stepper interface of the core.

    ``t`` simulated time [s]; ``H`` (N, 4, 3) node positions [m] and local
    axes in the body frame; ``eps`` (n_e, 4) strains (eps_x [-], k_x,
    k_y, k_z [1/m]); ``loads`` the applied loads the step uses (a
    LoadSet); ``set_inputs(loads=..., body_motion=..., air=..., gust=...,
    flaps=...)`` the inputs of the next step (keywords not given keep
    their value; see beam/step_inputs.py); ``aero`` the
    model's AeroModel or None; ``stats`` of the last step: ``iterations``,
    ``residual``, ``constraint_violation``, ``substeps``.  ``step(h)``
    advances ``h`` seconds or raises one of :data:`SOLVER_ERRORS`;
    ``reset()`` goes back to the initial state at t = 0;
    ``solve_static()`` jumps to the static equilibrium under ``loads`` at
    rest (raises one of :data:`SOLVER_ERRORS`)."""

    t: float
    H: np.ndarray
    eps: np.ndarray
    loads: "LoadSet"
    aero: Optional[object]
    stats: Mapping[str, float]

    def set_inputs(self, **inputs) -> object: ...

    def step(self, h: float) -> None: ...

    def reset(self) -> None: ...

    def solve_static(self) -> StaticSolution: ...


@runtime_checkable
class FlightStepper(Protocol):
    """A stepper that gives the flight outputs of its current state:
    ``outputs()`` the root wrench of each root member and the model's
    virtual IMU readings (``Readings``: root_members, root_force,
    root_moment [N, N m], imus, imu_specific_force [m/s^2],
    imu_angular_velocity [rad/s]); it costs about a solver step."""

    def outputs(self): ...


class AeroStepper(Stepper, Protocol):
    """A stepper with air loads (``aero`` not None): ``lift_distribution()``
    the strips' section loads of the current state, as
    ``Transient.lift_distribution`` (beam/step_inputs.py; units there)."""

    def lift_distribution(self): ...


@runtime_checkable
class FreeStepper(Protocol):
    """A stepper of a free-flying model (node/free_flight.py):
    ``flight`` B's motion now (a FlightState: position [m], quaternion
    (w, x, y, z), velocity [m/s], angular_velocity [rad/s], model frames);
    ``set_flight(flight)`` sets it; ``state`` the integrator state, saved
    and assigned back to undo a jump; ``reset(eps=...)`` back to t = 0 at
    the given strains (n_e, 4); ``set_inputs`` also takes ``thrust=`` and
    ``wind=``."""

    flight: object
    state: object

    def set_flight(self, flight=None, **kw) -> None: ...

    def reset(self, eps=None, eps_dot=None, mu=None) -> None: ...
