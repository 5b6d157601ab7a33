"""The integrator state of a :class:`~strainbeam_ros.beam.transient.Transient`
and its consistent initial value (docs/theory/time-integration.md Sec. 4).

:class:`StepState` is everything a generalized-alpha step reads from the
previous one; a step builds a new StepState and never writes the arrays of
the old one, so a failed step is undone by assigning the saved object back.

A state given by the user (strain, rate, multipliers) is made consistent
before the first step: the strains that move no mass are put at their
quasi-static balance (:func:`settle_massless`) and the accelerations solve
Eq. 68 at that state (:func:`initial_acceleration`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

__all__ = ["StepState", "initial_acceleration", "mass_null_space", "settle_massless"]


@dataclass
class StepState:
    """The state of the integrator at time ``t`` [s]: strains ``q``, rates
    ``v`` [1/s], accelerations ``qdd`` [1/s^2] and the generalized-alpha
    auxiliary acceleration ``a`` (n_s,), constraint multipliers ``lam``
    (m,); the last step's accelerations ``qdd_prev`` and size ``h_prev``
    [s] (the predictor's extrapolation; None after a reset); aero models:
    inflow states ``mu`` (n_strips, N) [m/s], their rates ``mud`` [m/s^2]
    and auxiliary rates ``bmu``; free-flight models: the body state
    ``flight`` (:class:`~strainbeam_ros.beam.free_flight.BodyStep`)."""

    t: float
    q: np.ndarray
    v: np.ndarray
    qdd: np.ndarray
    a: np.ndarray
    lam: np.ndarray
    qdd_prev: np.ndarray = None
    h_prev: float = None
    mu: np.ndarray = None
    mud: np.ndarray = None
    bmu: np.ndarray = None
    flight: object = None
    #: the accelerations of the step before the last when it had the same
    #: size, and an aero model's last inflow rates (the aeroelastic
    #: predictor: docs/theory/time-integration.md Sec. 3; None without)
    qdd_prev2: np.ndarray = None
    mud_prev: np.ndarray = None


def mass_null_space(sys, q):
    """Orthonormal basis (n_s, k) of the strains that move no mass at q."""
    st = sys.kin.evaluate(q.reshape(-1, 4), order=1)
    return sys.mass_null_space(sys.M_FF(st))


def settle_massless(sim, max_iter: int = 20):
    """The strains of ``sim.state`` with those that move no mass (massless
    elements between lumped masses) at their quasi-static equilibrium under
    the current state and loads: they have no dynamics of their own, so an
    initial state that leaves them out of balance would make the first step
    jump.  Their equations ``Z^T r = 0`` hold no inertia (M J Z = 0), so
    this is a small static solve on the null space ``Z`` of M_FF, to
    ``policy.settle_tol * tol`` of the force scale.  Models with
    constraints are left as given (the multipliers couple in).  sim: the
    Transient; returns q (n_s,)."""
    s = sim.state
    if sim.cons.m:
        return s.q
    Z = mass_null_space(sim.sys, s.q)
    if not Z.shape[1]:
        return s.q
    q = s.q
    for _ in range(max_iter):
        st, r, scale = sim._residual(q, s.v, np.zeros_like(q), s.t)
        rz = Z.T @ r
        if np.abs(rz).max() <= sim.policy.settle_tol * sim.tol * scale:
            break
        st2 = sim.sys.kin.evaluate(q.reshape(-1, 4), order=2)
        _, dR, _ = sim.sys.external_force(st2, sim.loads, s.t, tangent=True)
        Kz = Z.T @ (sim.sys.K - dR) @ Z
        q = q - Z @ np.linalg.solve(Kz, rz)
    return q if np.all(np.isfinite(q)) else s.q


def initial_acceleration(sim):
    """Accelerations (n_s,) that satisfy Eq. 68 at ``sim.state``.  Where
    M_FF is singular (strains that move no mass) the equations are solved
    on the massive subspace: the minimum-norm (least-squares) solution,
    whose massless part is zero; those rows never need M_FF^-1 (their
    balance is static, see :func:`settle_massless`).  Aero models: the
    apparent mass of the strips joins M_FF."""
    sys = sim.sys
    s = sim.state
    st, r, _ = sim._residual(s.q, s.v, np.zeros_like(s.q), s.t)
    if sim.aero is not None:
        # (M_FF + M_A) qdd = -r(qdd = 0): the residual is affine in qdd,
        # apparent mass included
        aero = sim.aero
        st2 = sys.kin.evaluate(s.q.reshape(-1, 4), order=2)
        Hd, _ = sim._last_rates
        jac = aero.node_jacobians(st2.H[aero.nodes], Hd[aero.nodes], None, s.mu,
                                  wrt=("Hdd",), body=sim._air(s.t))
        Jn = st2.J[aero.nodes].reshape(aero.n, 12, -1)
        return sla.solve(sys.M_FF(st2) - aero.chain(Jn, jac["Hdd"][0]), -r)
    M = sys.M_FF(st)
    Z = sys.mass_null_space(M)
    singular = Z.shape[1] > 0
    m = sim.cons.m
    if m:
        # accelerations compatible with the constraints: A qdd = -A' qd (0 at rest)
        _, A = sim.cons.evaluate(st)
        T = np.block([[M, A.T], [A, np.zeros((m, m))]])
        rhs = np.concatenate([-r - A.T @ s.lam, np.zeros(m)])
        if singular:
            # scaled so that the cut-off does not depend on units
            d = np.concatenate([np.sqrt(np.maximum(np.abs(np.diag(M)), 1e-300)),
                                np.ones(m)])
            y = sla.lstsq(T / np.outer(d, d), rhs / d, cond=1e-12)[0]
            return (y / d)[:sys.ns]
        return sla.solve(T, rhs)[:sys.ns]
    if singular:
        Y = sla.null_space(Z.T)            # the strains that move mass
        return Y @ sla.solve(Y.T @ M @ Y, -(Y.T @ r), assume_a="sym")
    return sla.solve(M, -r, assume_a="sym")
