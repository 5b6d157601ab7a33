"""What sensors on the wing read: strain gauges, root wrench of every root
member, virtual IMUs.

Strain gauges
-------------
The strain-based formulation solves directly for the quantities a strain
gauge measures.  A gauge bonded along the span at the surface point (y, z)
of the cross section (local frame, m) reads the axial surface strain
(docs/theory/beam.md Sec. 2)

    eps_axial = eps_x - y k_z + z k_y                     [-]

of the element it sits on.  A gauge at a node shared by two elements reads
the mean of both (the strain is constant per element).

Root wrench
-----------
A root member's clamp is implicit in the strain-based kinematics: every
node of its tree is ``H_n = G_n(eps) H_root``.  Extending the model with a
rigid motion of that clamp (translation du, small rotation dphi about the
root point p0) moves the nodes by ``dp_n = du + dphi x (p_n - p0)``,
``dw_i = dphi x w_i`` and leaves every strain, hence the strain energy,
unchanged.  The reaction the body applies at the clamp is therefore, by
virtual work on the exact discrete equations, minus the resultant of all
other loads conjugate to H on the tree; the wrench the wing exerts on the
body is that resultant itself:

    F = sum_n f_n0,      M = sum_n [(p_n - p0) x f_n0 + sum_i w_i x f_ni]

(body frame, moment about the root point), with f the applied loads and
gravity, the air loads of a model with ``aero`` (at the state: steady in
statics, with the inflow states in a transient), the d'Alembert inertial loads ``-M (H'' + H_b)`` (relative and
body-motion accelerations) and the constraint forces ``-(dPhi/dH)^T
lambda`` on the tree's nodes (an absolute constraint carries part of the
load to the body elsewhere; a relative one to another root member).

Virtual IMU
-----------
At node n a strapped-down IMU reads, in the node's local frame (rows w_x,
w_y, w_z of H_n), the specific force ``A_p - g`` (inertial acceleration of
the point minus gravity; in specific-force mode the given f plus the
elastic and rotational terms) and the angular velocity ``w + w_el`` with
the elastic rotation rate ``w_el = 1/2 sum_i w_i x w_i'`` (body frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._output_kernels import readings_kernel
from .body_motion import body_accel

__all__ = ["Readings", "FlightOutputs", "constraint_loads", "cross_rows", "gauge_matrix",
           "gauge_strains", "gauge_values"]


# --------------------------------------------------------------------------
# small vector sums (numpy's cross costs tens of microseconds per call on
# these small arrays, most of a 1 kHz tick's output budget)

def cross_rows(a, b) -> np.ndarray:
    """Row-wise cross products a x b of (..., 3) arrays (broadcast)."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


# --------------------------------------------------------------------------
# strain gauges

def gauge_matrix(model, gauges=None) -> np.ndarray:
    """Linear map G (n_gauges, n_strains) with readings = G @ eps.ravel().

    gauges: list of Gauge (default: the model's)."""
    gauges = model.gauges if gauges is None else gauges
    Gm = np.zeros((len(gauges), model.n_strains))
    for i, g in enumerate(gauges):
        els = _elements_at_node(model, g.node)
        for e in els:
            Gm[i, 4 * e:4 * e + 4] += np.array([1.0, 0.0, g.z, -g.y]) / len(els)
    return Gm


def _elements_at_node(model, node):
    """Elements of the node's own member that contain it (1 or 2)."""
    els = [e for e in range(model.n_elements)
           if node in (model.elem_start[e], model.elem_mid[e], model.elem_end[e])]
    return els or [int(model.node_element[node])]


def gauge_strains(model, eps, gauges=None) -> np.ndarray:
    """Surface strains [-] read by the gauges for strains eps (n_e, 4)."""
    return gauge_matrix(model, gauges) @ np.ravel(eps)


def gauge_values(model, eps, matrix=None) -> dict:
    """{gauge name: surface strain [-]} of the model's gauges for strains
    eps (n_e, 4), as the node publishes them; ``matrix``: a precomputed
    :func:`gauge_matrix`."""
    if not model.gauges:
        return {}
    G = gauge_matrix(model) if matrix is None else matrix
    vals = G @ np.ravel(np.asarray(eps, float))
    return {g.name: float(v) for g, v in zip(model.gauges, vals)}


# --------------------------------------------------------------------------
# root wrench and IMUs


@dataclass
class Readings:
    """root_members (names), root_force / root_moment (n_roots, 3) [N, N m]
    (wing on body, body frame, moment about the member's root point);
    imus (names), imu_specific_force [m/s^2] and imu_angular_velocity
    [rad/s] (n_imus, 3) in each IMU node's local frame."""

    root_members: list
    root_force: np.ndarray
    root_moment: np.ndarray
    imus: list
    imu_specific_force: np.ndarray
    imu_angular_velocity: np.ndarray

    def root_wrench(self) -> dict:
        """{member: {force: (3,), moment: (3,)}}."""
        return {m: {"force": self.root_force[i], "moment": self.root_moment[i]}
                for i, m in enumerate(self.root_members)}

    def imu_dict(self) -> dict:
        """{imu: {specific_force: (3,), angular_velocity: (3,)}}."""
        return {u: {"specific_force": self.imu_specific_force[i],
                    "angular_velocity": self.imu_angular_velocity[i]}
                for i, u in enumerate(self.imus)}


def constraint_loads(cons, st, lam) -> np.ndarray:
    """Node loads (N, 4, 3) the constraints apply to the beam,
    ``-(dPhi/dH)^T lambda`` (the loads whose J^T is ``-A^T lambda``)."""
    N = st.H.shape[0]
    f = np.zeros((N, 4, 3))
    from .constraints import _A_ROT
    for it in cons.items:
        if not it["rows"]:
            continue
        a, b, r = it["a"], it["b"], it["row"]
        lp = lam[r:r + 3]
        f[a, 0] -= lp
        if b is not None:
            f[b, 0] += lp
        if it["rows"] == 6:
            Al = np.einsum("i,iab->ab", lam[r + 3:r + 6], _A_ROT)
            if b is None:
                f[a, 1:] -= Al @ it["W0"]
            else:
                f[a, 1:] -= Al @ it["Q0"] @ st.H[b, 1:]
                f[b, 1:] -= it["Q0"].T @ Al.T @ st.H[a, 1:]
    return f


class FlightOutputs:
    """Root wrench and IMU evaluation for one BeamSystem (topology
    precomputed; every call is a few vectorized sums over the nodes)."""

    def __init__(self, system):
        self.sys = system
        model = system.model
        kin = system.kin
        roots = [i for i, m in enumerate(model.members) if m.parent is None]
        self.root_members = [model.members[i].name for i in roots]
        self.root_nodes = np.array([model.member_root_node[i] for i in roots], int)
        # S[r, n] = 1 when node n hangs (through the tree) off root member r
        self.S = (kin.group_root[None, :] == self.root_nodes[:, None]).astype(float)
        self.imus = [u.name for u in model.imus]
        self.imu_nodes = np.array([u.node for u in model.imus], np.intp)
        # the compiled kernel's operands (readings_kernel)
        self._group_root = np.ascontiguousarray(kin.group_root, np.intp)
        self._root_nodes = np.ascontiguousarray(self.root_nodes, np.intp)
        self._no_imus = np.zeros(0, np.intp)

    # ------------------------------------------------------------------
    def wrench(self, H, f):
        """(force, moment) (n_roots, 3) of node loads f (N, 4, 3) at H."""
        H = np.ascontiguousarray(H, float)
        f = np.ascontiguousarray(f, float)
        return self._evaluate(H, None, H, f, np.zeros_like(f), np.zeros(3), np.zeros(3),
                              self._no_imus)[:2]

    def _evaluate(self, H, Hd, acc, f, inert, g, w_body, imu_nodes):
        """One compiled pass (:func:`._output_kernels.readings_kernel`) over
        the loads f - inert on the trees and the IMU nodes."""
        nr, ni = self._root_nodes.shape[0], imu_nodes.shape[0]
        F, M = np.empty((nr, 3)), np.empty((nr, 3))
        fsp, om = np.empty((ni, 3)), np.empty((ni, 3))
        readings_kernel(H, H if Hd is None else Hd, Hd is not None, acc, f, inert, g,
                        w_body, self._group_root, self._root_nodes, imu_nodes, F, M, fsp, om)
        return F, M, fsp, om

    def _readings(self, H, Hd, acc, f, inert, g, w_body):
        """Readings of the node loads f - inert (N, 4, 3) at H, Hd, acc."""
        c = np.ascontiguousarray
        F, M, fsp, om = self._evaluate(c(H, float), None if Hd is None else c(Hd, float),
                                       c(acc, float), c(f, float), c(inert, float),
                                       c(g, float), c(w_body, float), self.imu_nodes)
        return Readings(self.root_members, F, M, self.imus, fsp, om)

    def static(self, st, lam, loads, t, body, cons=None, f_air=None) -> Readings:
        """Readings of a static equilibrium: st the KinState, lam the
        multipliers, loads the LoadSet, t [s], body a BodyState or None,
        f_air the steady air loads on the nodes (N, 4, 3) or None."""
        sys = self.sys
        f, _ = sys.node_load_matrix(st, loads, t)
        if f_air is not None:
            f = f + f_air
        acc = np.zeros_like(st.H) if body is None else body_accel(body, st.H)
        inert = sys.mass_times(acc)
        if cons is not None and cons.m:
            f = f + constraint_loads(cons, st, lam)
        w = np.zeros(3) if body is None else body.w
        return self._readings(st.H, None, acc, f, inert, sys.g, w)

    def transient(self, sim) -> Readings:
        """Readings of a :class:`~strainbeam_ros.beam.transient.Transient` at
        its current time (the terms of its last residual evaluation,
        :meth:`~strainbeam_ros.beam.transient.Transient.balance`)."""
        st, Hd, acc, f, inert = sim.balance()
        body = sim.body_state(sim.t)
        if sim.cons.m:
            f = f + constraint_loads(sim.cons, st, sim.lam)
        w = np.zeros(3) if body is None else body.w
        return self._readings(st.H, Hd, acc, f, inert, self.sys.g, w)
