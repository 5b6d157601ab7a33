"""The whole model's outputs for a flight stack: the body wrench, the mass
properties and the one-exchange added mass (plain Python, no rclpy).

One model may hold every lifting surface of an aircraft (several root
members, e.g. config/hale_aircraft.yaml); the flight stack then wants,
beside each member's root wrench (moment about that member's root point):

* **body wrench**: the sum over the root members of their wrenches on the
  body, the moment moved to one reference point r_ref [m, body frame B]
  (the ``wrench_reference`` parameter, default B's origin)::

      F = sum_i F_i,   M_ref = sum_i (M_i + (p_i - r_ref) x F_i)

  with p_i the root point of member i (docs/cosimulation.md
  "Conventions");
* **mass properties** (:func:`~strainbeam_ros.beam.mass_properties.
  mass_properties`): per root member (its tree) and for the whole model,
  mass [kg], centre of mass [m, B] and inertia tensor about the centre of
  mass [kg m^2, B axes], at the current shape;
* **added mass** (:func:`~strainbeam_ros.beam.coupling.added_mass`): per
  root member the 6x6 ``A_i = -dW_i/du`` of one exchange (rows [F; M about
  p_i], columns u = [a of B's origin; alpha]), and for the whole model the
  same about r_ref in rows *and* columns::

      A_ref = sum_i T(p_i -> r_ref) A_i S(r_ref),
      T(p -> r) = [[I, 0], [[p - r]x, I]]   (moment moved from p to r),
      S(r) = [[I, [r]x], [0, I]]            (u of B's origin from u of r:
                                             a_O = a_r + alpha x (O - r)),

  so that a rigid model gives its rigid mass matrix about r_ref
  (:func:`~strainbeam_ros.beam.mass_properties.spatial_inertia`), the
  matrix a flight stack writing its equations about r_ref adds to its
  own (docs/cosimulation.md "The stable recipe").

When they are computed is :class:`Every`'s business: the node publishes
them latched, at a low period, and only while something subscribes.
"""

from __future__ import annotations

import math

import numpy as np

from ..beam.mass_properties import mass_properties, wrench_transform
from ..beam.outputs import cross_rows

__all__ = ["body_wrench", "total_added_mass", "added_mass_now", "mass_properties_now",
           "Every", "WRENCH_LABELS", "ACCEL_LABELS"]

#: rows of an added-mass matrix: the wrench components (force [N], moment [N m])
WRENCH_LABELS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
#: columns: the body acceleration components (linear [m/s^2], angular [rad/s^2])
ACCEL_LABELS = ("ax", "ay", "az", "alpha_x", "alpha_y", "alpha_z")


def root_points(H, root_nodes) -> np.ndarray:
    """(n_roots, 3) root points [m, B] of the root members at the shape
    ``H`` (N, 4, 3) (a root is clamped to the body: its ``root.position``)."""
    return np.asarray(H, float)[np.asarray(root_nodes, int), 0]


def body_wrench(root_force, root_moment, points, reference=(0.0, 0.0, 0.0)):
    """``(F, M)`` (3,), (3,) [N, N m, B]: the whole model's wrench on the
    body, the moment about ``reference`` [m, B], from the members' root
    forces / moments (n_roots, 3) (moment about each root point ``points``
    (n_roots, 3) [m, B]): ``M = sum_i M_i + (p_i - r) x F_i``."""
    F = np.asarray(root_force, float)
    M = np.asarray(root_moment, float)
    d = np.asarray(points, float) - np.asarray(reference, float)[None, :]
    return F.sum(axis=0), (M + cross_rows(d, F)).sum(axis=0)


def total_added_mass(per_member: dict, points: dict, reference=(0.0, 0.0, 0.0)) \
        -> np.ndarray:
    """The whole model's 6x6 added mass [kg, kg m; kg m, kg m^2] about
    ``reference`` r [m, B] (rows: force, moment about r; columns: the
    linear acceleration of r and the angular acceleration) from the
    members' ``{name: A_i}`` (rows about their root points ``points[name]``,
    columns the acceleration of B's origin, as
    :func:`~strainbeam_ros.beam.coupling.added_mass` gives them)."""
    r = np.asarray(reference, float)
    # u_O = S u_r, S = [[I, [r]x], [0, I]] = T(0 -> r)^T
    S = wrench_transform(np.zeros(3), r).T
    A = np.zeros((6, 6))
    for name, Ai in per_member.items():
        A += wrench_transform(points[name], r) @ np.asarray(Ai, float) @ S
    return A


def mass_properties_now(model, H, system=None) -> dict:
    """:func:`~strainbeam_ros.beam.mass_properties.mass_properties` at the
    shape ``H``: ``{"members": {root member: MassProperties}, "total":
    MassProperties}``."""
    return mass_properties(model, H, system=system)


def added_mass_now(transient, dt: float, reference=(0.0, 0.0, 0.0)) -> dict:
    """The added mass of one exchange of ``dt`` [s] from the transient's
    current state and held inputs: ``{"members": {root member: (6, 6)
    about its root point, columns B's origin}, "total": (6, 6) about
    reference}`` (see :func:`total_added_mass`).  The transient is left in
    its state (a tentative step).  Raises what the step raises
    (SolverError when it needs substeps: a smaller dt)."""
    from ..beam.coupling import added_mass
    from ..beam.outputs import FlightOutputs
    members = added_mass(transient, dt, about="root")
    fo = FlightOutputs(transient.sys)
    pts = dict(zip(fo.root_members, root_points(transient.H, fo.root_nodes)))
    return {"members": members, "total": total_added_mass(members, pts, reference)}


class Every:
    """When a periodic, on-demand output is due.

    ``period`` [s] over ``rate`` [Hz] gives every ``round(period * rate)``
    ticks (at least 1); ``period`` 0: once, until :meth:`again`.  The
    first tick that asks while wanted is always due.  ``due(tick, period,
    rate)`` says whether tick number ``tick`` computes it (the caller asks
    only while something consumes the output, so a subscriber that comes
    late is served on its first tick)."""

    def __init__(self):
        self._next = 0
        self._done_once = False

    def again(self):
        """The state jumped (reset, static solution): due on the next tick."""
        self._next = 0
        self._done_once = False

    def due(self, tick: int, period: float, rate: float) -> bool:
        if period <= 0.0:
            if self._done_once:
                return False
            self._done_once = True
            return True
        if tick < self._next:
            return False
        self._next = tick + max(1, int(math.floor(period * rate + 0.5)))
        return True


#: the on-demand kinds of ``WingSim.wants``: not computed unless asked for
ON_DEMAND = ("inertia", "added_mass")


class BodyOutputs:
    """The whole-model outputs of a :class:`~strainbeam_ros.node.sim.
    WingSim`: fills a tick's :class:`~strainbeam_ros.node.outputs.
    TickOutput` with ``body_force`` / ``body_moment`` (whenever the root
    wrench is evaluated), ``mass_properties`` (every
    ``mass_properties_period``, while ``wants("inertia")``) and
    ``added_mass`` (every ``added_mass_period``, while
    ``wants("added_mass")``, for one exchange of ``1/rate_hz`` as one
    step, from a good state of a real Transient only)."""

    def __init__(self, model):
        self.root_nodes = np.array([model.member_root_node[i]
                                    for i, m in enumerate(model.members)
                                    if m.parent is None], int)
        self.mass_every = Every()
        self.added_every = Every()
        self.added_mass_failures = 0

    def again(self):
        """The state jumped (reset, static solution): both due again."""
        self.mass_every.again()
        self.added_every.again()

    def fill(self, sim, out, readings):
        p = sim.p
        ref = p["wrench_reference"]
        if readings is not None and sim.wants("body_wrench"):
            out.body_force, out.body_moment = body_wrench(
                readings.root_force, readings.root_moment,
                root_points(out.H, self.root_nodes), ref)
        rate = p["rate_hz"]
        if sim.wants("inertia") and self.mass_every.due(sim.ticks,
                                                        p["mass_properties_period"], rate):
            out.mass_properties = mass_properties_now(
                sim.model, out.H, system=getattr(sim.transient, "sys", None))
        if not sim.wants("added_mass") or sim.solver_error:
            return
        from ..beam.transient import Transient
        if not isinstance(sim.transient, Transient):
            return
        if not self.added_every.due(sim.ticks, p["added_mass_period"], rate):
            return
        from .stepper import SOLVER_ERRORS
        try:
            out.added_mass = added_mass_now(sim.transient, 1.0 / rate, ref)
        except SOLVER_ERRORS as exc:
            # not retried before the next period (0: the next reset)
            self.added_mass_failures += 1
            sim.log("warning", f"added mass not evaluated at t = {sim.t:.4f} s: {exc}",
                    throttle=True)
