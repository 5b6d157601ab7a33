"""Rigid-body mass properties of a model at its current shape.

What a flight stack that owns the aircraft's rigid body needs to know of
the wing it carries (docs/cosimulation.md): per root member (the member
and every member hanging off it in the tree) and for the whole model, the
mass, the centre of mass and the inertia tensor, at the current node
matrices H.

They are read off the solver's own mass matrix (docs/theory/
equations-of-motion.md): the kinetic energy of the discrete beam is
``T = 1/2 sum <H'_a, M4_ab H'_b>`` over the node rows a, b (positions p and
frame vectors w_x, w_y, w_z; sections with their cg offsets and section
inertia, and the lumped masses, all live in the 4x4 nodal blocks M4).  A
material point sits at ``x = c_0 p + c_1 w_x + c_2 w_y + c_3 w_z`` (c_0 =
1) and ``M4`` holds the integrals of ``c_i c_j dm``, so for a set of nodes

    m = sum_ab M4[p_a, p_b]                  (position rows only)
    m x_cm = sum_ab M4[p_a, b] H_b
    A = sum_ab M4_ab H_a H_b^T = int x x^T dm     (3x3, body frame)
    J_O = tr(A) I - A,  J_cm = J_O - m (|x_cm|^2 I - x_cm x_cm^T).

These are exactly the inertia the transient sees when the wing moves
rigidly (body_motion.py: a body acceleration acts through ``M4``), hence
the rigid limit of :meth:`~strainbeam_ros.beam.transient.Transient.
added_mass`.  The gravity weights ``Nw`` are the row sums of the same
blocks, so ``m g`` is also the wing's weight.  For a straight uniform
member the piecewise-linear interpolation of the consistent mass matrix
integrates ``x`` and ``x x^T`` of a linear position field exactly: the
rod's closed form ``m L^2 / 12`` plus the integrated section inertia, to
round-off (test/beam/test_mass_properties.py).

Units and frames: kg, m, kg m^2; body frame B (positions and axes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .body_motion import skew

__all__ = ["MassProperties", "mass_properties", "spatial_inertia", "wrench_transform"]


@dataclass(frozen=True)
class MassProperties:
    """Rigid-body mass properties of a set of members at one shape.

    mass [kg]; center_of_mass (3,) [m, body frame B]; inertia_cm (3, 3)
    [kg m^2]: the inertia tensor about the centre of mass, B axes
    (``J = int (|r|^2 I - r r^T) dm``, r from the centre of mass: positive
    diagonal moments, products of inertia with the minus sign)."""

    mass: float
    center_of_mass: np.ndarray
    inertia_cm: np.ndarray

    def inertia_about(self, point=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Inertia tensor (3, 3) [kg m^2, B axes] about ``point`` [m, B]
        (parallel-axis theorem); default B's origin."""
        d = self.center_of_mass - np.asarray(point, float)
        return self.inertia_cm + self.mass * (d @ d * np.eye(3) - np.outer(d, d))

    def spatial_inertia(self, point=(0.0, 0.0, 0.0)) -> np.ndarray:
        """6x6 rigid-body mass matrix about ``point`` (see
        :func:`spatial_inertia`)."""
        return spatial_inertia(self, point)

    def as_dict(self) -> dict:
        """{mass, center_of_mass, inertia_cm} (the ``strainbeam static
        --json`` layout)."""
        return {"mass": float(self.mass), "center_of_mass": self.center_of_mass,
                "inertia_cm": self.inertia_cm}


def spatial_inertia(props: MassProperties, point=(0.0, 0.0, 0.0)) -> np.ndarray:
    """6x6 mass matrix [kg, kg m, kg m^2] of a rigid body about ``point``
    P [m, B]: with [a; alpha] the linear acceleration of P and the angular
    acceleration (B components, no angular velocity), the force and the
    moment about P needed to accelerate the body are ``M6 @ [a; alpha]``:

        [[m I,        -m [d]x],
         [m [d]x,  J_P      ]],   d = x_cm - P, J_P the inertia about P.

    Symmetric positive semi-definite."""
    d = props.center_of_mass - np.asarray(point, float)
    X = skew(d)
    M6 = np.zeros((6, 6))
    M6[:3, :3] = props.mass * np.eye(3)
    M6[:3, 3:] = -props.mass * X
    M6[3:, :3] = props.mass * X
    M6[3:, 3:] = props.inertia_about(point)
    return M6


def wrench_transform(point_from, point_to=(0.0, 0.0, 0.0)) -> np.ndarray:
    """6x6 T with ``[F; M_to] = T @ [F; M_from]``: a wrench's moment moved
    from ``point_from`` to ``point_to`` [m, B] (``M_to = M_from + (from -
    to) x F``)."""
    T = np.eye(6)
    T[3:, :3] = skew(np.asarray(point_from, float) - np.asarray(point_to, float))
    return T


def _props(M4, H, nodes) -> MassProperties:
    rows = (4 * np.asarray(nodes)[:, None] + np.arange(4)[None, :]).ravel()
    Ms = M4[rows][:, rows]
    X = np.asarray(H, float)[nodes].reshape(-1, 3)           # (4n, 3) rows of H
    MX = np.asarray(Ms @ X)
    pos = np.zeros(len(rows), bool)
    pos[0::4] = True
    m = float(np.asarray(Ms[pos][:, pos].sum()))
    if not m > 0.0:
        c = np.zeros(3)
        return MassProperties(m, c, np.zeros((3, 3)))
    c = MX[pos].sum(axis=0) / m
    A = X.T @ MX
    A = 0.5 * (A + A.T)
    J_O = np.trace(A) * np.eye(3) - A
    J_c = J_O - m * (c @ c * np.eye(3) - np.outer(c, c))
    return MassProperties(m, c, 0.5 * (J_c + J_c.T))


def mass_properties(model, H, system=None) -> dict:
    """Mass properties at the shape ``H`` (N, 4, 3) [m; node positions
    H[:, 0] and axes rows H[:, 1:], body frame B] of ``model``.

    Returns ``{"members": {NAME: MassProperties}, "total": MassProperties}``
    with one entry per root member (a member without a parent) holding that
    member and every member attached to it, directly or through others
    (the tree whose root wrench :class:`~strainbeam_ros.beam.outputs.
    FlightOutputs` reports under the same name).  ``system``: the model's
    BeamSystem (built when not given)."""
    if system is None:
        from .system import BeamSystem
        system = BeamSystem(model)
    H = np.asarray(H, float)
    if H.shape != (system.N, 4, 3):
        raise ValueError(f"mass_properties: H must have shape ({system.N}, 4, 3), "
                         f"got {H.shape}")
    M4 = system.M4.tocsr()
    group = system.kin.group_root
    members = {}
    for i, mem in enumerate(model.members):
        if mem.parent is None:
            nodes = np.flatnonzero(group == model.member_root_node[i])
            members[mem.name] = _props(M4, H, nodes)
    total = _props(M4, H, np.arange(system.N))
    return {"members": members, "total": total}
