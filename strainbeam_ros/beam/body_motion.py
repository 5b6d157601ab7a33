"""Prescribed motion of the body frame B and the inertial terms it adds.

The beam is described in the body frame B (paper Sec. 2.1, Fig. 1).  When
B itself moves (the aircraft manoeuvres), every material point's inertial
acceleration, in B components, gains (Shearer & Cesnik 2007; Su & Cesnik
2010, the M_FB / C_FB terms with the body motion prescribed)

    A_p  = p'' + a + alpha x p + w x (w x p) + 2 w x p'
    A_wi = w_i'' +   alpha x w_i + w x (w x w_i) + 2 w x w_i'    (i = x, y, z)

(w angular velocity, alpha angular acceleration, a inertial linear
acceleration of B's origin, all in B components; primes are time
derivatives seen in B).  A cross product with a row vector h is ``h @
X^T`` with X the skew matrix, so for the node matrices H (N, 4, 3)

    H_b = e_0 a + H P^T + 2 H' Omega^T,    P = skew(alpha) + Omega Omega,

and the generalized inertial force is ``-J_he^T M H_b`` (lumped masses and
their cg offsets included: they live in the 4x4 nodal blocks of M).  Its
exact strain derivative (added to the tangent stiffness) is

    K_b = sum_n <(M H_b)_n, d2 H_n/d eps2> + J^T (M x P) J

(the first term from d J^T / d eps: centrifugal tension stiffening, the
second the centrifugal softening / Euler term, non-symmetric when alpha !=
0), and its rate derivative is the gyroscopic (Coriolis) matrix
``G = 2 J^T (M x Omega) J`` (skew-symmetric), which goes with the damping
in the gamma' slot of the iteration matrix.

Gravity and specific force: ``M e_0 a`` equals ``N a`` exactly (the nodal
weights of gravity are the row sums of the mass blocks), so a body
acceleration a is the same as a gravity -a.  A flight stack's IMU reports
the specific force f = A_0 - g (inertial acceleration minus gravity, body
frame: +9.81 m/s^2 up at rest); given f (``specific_force=True``) the
model's gravity g_m is cancelled by using a = f + g_m, so the net
translational load is -N f whatever the model's gravity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _eom_kernels as _eom
from . import _kernels as _k

__all__ = ["BodyMotion", "BodyState", "skew", "body_accel", "body_force", "body_tangent",
           "gyroscopic"]


def skew(v) -> np.ndarray:
    """3x3 matrix X with X @ u = v x u."""
    x, y, z = np.asarray(v, float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass(frozen=True)
class BodyState:
    """Body motion at one instant (B components): w [rad/s], alpha
    [rad/s^2], a [m/s^2] the inertial linear acceleration of B's origin
    actually used in the inertial terms (for a specific-force input already
    f + g_model), and f0 = a - g_model, the specific force of B's origin."""

    w: np.ndarray
    alpha: np.ndarray
    a: np.ndarray
    f0: np.ndarray

    @property
    def Omega(self) -> np.ndarray:
        return skew(self.w)

    @property
    def P(self) -> np.ndarray:
        """skew(alpha) + Omega Omega: H @ P.T = alpha x h + w x (w x h)."""
        Om = skew(self.w)
        return skew(self.alpha) + Om @ Om

    @property
    def rotating(self) -> bool:
        return bool(np.any(self.w != 0.0))

    @property
    def is_zero(self) -> bool:
        return not (np.any(self.w) or np.any(self.alpha) or np.any(self.a))


class BodyMotion:
    """Prescribed motion of the body frame B: constant or a time table.

    Constant: ``BodyMotion(angular_velocity, angular_acceleration,
    linear_acceleration)`` with 3-vectors (defaults zero).  Table: give
    ``t`` (n,) strictly increasing [s] and rows (n, 3); values are
    piecewise linear in t and held outside the table;
    ``angular_acceleration`` defaults to the slope of the angular velocity
    (piecewise constant, zero outside the table).  Units rad/s, rad/s^2,
    m/s^2, body-frame components.

    ``specific_force=True``: ``linear_acceleration`` is the specific force
    an IMU at B's origin reads (inertial acceleration minus gravity, +9.81
    up at rest); while it is given the model's gravity is not applied (see
    the module docstring).  That is what a flight stack publishes.
    """

    def __init__(self, angular_velocity=(0.0, 0.0, 0.0), angular_acceleration=None,
                 linear_acceleration=None, t=None, specific_force=False):
        self.specific_force = bool(specific_force)
        self.t = None if t is None else np.asarray(t, float).ravel()
        if self.t is None:
            shape = (3,)
        else:
            n = self.t.size
            if n < 1 or np.any(np.diff(self.t) <= 0):
                raise ValueError("BodyMotion: t must be a non-empty strictly increasing list")
            shape = (n, 3)
        self.w = np.broadcast_to(np.asarray(angular_velocity, float), shape).copy()
        self.alpha_given = angular_acceleration is not None
        self.alpha = (np.zeros(shape) if angular_acceleration is None else
                      np.broadcast_to(np.asarray(angular_acceleration, float), shape).copy())
        self.a = (np.zeros(shape) if linear_acceleration is None else
                  np.broadcast_to(np.asarray(linear_acceleration, float), shape).copy())
        for name, v in (("angular_velocity", self.w), ("angular_acceleration", self.alpha),
                        ("linear_acceleration", self.a)):
            if not np.all(np.isfinite(v)):
                raise ValueError(f"BodyMotion: {name} must be finite")

    @classmethod
    def hold(cls, angular_velocity, angular_acceleration, specific_force):
        """Sample-and-hold of flight-stack data: w, alpha and the specific
        force f (IMU convention), constant until replaced."""
        return cls(angular_velocity, angular_acceleration, specific_force, specific_force=True)

    @property
    def is_table(self) -> bool:
        return self.t is not None

    def values(self, t: float = 0.0):
        """(w, alpha, a) at time t [s] as given (a: linear acceleration, or
        the specific force when ``specific_force``)."""
        if self.t is None:
            return self.w, self.alpha, self.a
        tt = self.t
        w = np.array([np.interp(t, tt, self.w[:, j]) for j in range(3)])
        a = np.array([np.interp(t, tt, self.a[:, j]) for j in range(3)])
        if self.alpha_given:
            al = np.array([np.interp(t, tt, self.alpha[:, j]) for j in range(3)])
        elif tt.size > 1 and tt[0] <= t < tt[-1]:
            # the exact derivative of the piecewise-linear angular velocity
            k = min(int(np.searchsorted(tt, t, side="right")) - 1, tt.size - 2)
            al = (self.w[k + 1] - self.w[k]) / (tt[k + 1] - tt[k])
        else:
            al = np.zeros(3)
        return w, al, a

    def state(self, t: float, gravity) -> BodyState:
        """:class:`BodyState` at t for a model of gravity ``gravity`` (3,)."""
        w, al, a = self.values(t)
        g = np.asarray(gravity, float)
        if self.specific_force:
            return BodyState(w.copy(), al.copy(), a + g, a.copy())
        return BodyState(w.copy(), al.copy(), a.copy(), a - g)

    def __repr__(self):
        kind = f"table of {self.t.size}" if self.is_table else "constant"
        return f"BodyMotion({kind}{', specific force' if self.specific_force else ''})"


# ----------------------------------------------------------------------
# inertial terms (vectorized over nodes)

def body_accel(bs: BodyState, H, Hdot=None) -> np.ndarray:
    """H_b (N, 4, 3) [m/s^2]: the body-motion part of the inertial
    acceleration of every node row (positions and frame vectors)."""
    H = np.ascontiguousarray(H, float)
    Hd = H if Hdot is None else np.ascontiguousarray(Hdot, float)
    Om = bs.Omega if Hdot is not None else np.zeros((3, 3))
    out = np.empty_like(H)
    _eom.body_acc_kernel(H, Hd, np.ascontiguousarray(bs.P), Om, np.asarray(bs.a, float), out)
    return out


def _jtmj(system, st, X) -> np.ndarray:
    """sum J[n,a,c,t] M[(n,a),(m,b)] J[m,b,d,s] X[c,d]  (n_s, n_s)."""
    N, ns = system.N, system.ns
    # the compiled CSR product and a broadcast matmul: scipy's sparse
    # product and an optimized einsum cost ten times more at this size
    J = np.ascontiguousarray(st.J, float).reshape(4 * N, 3 * ns)
    MJ = np.empty_like(J)
    _k.csr_matmul(*system._M4_csr, J, MJ)
    MJX = np.matmul(X, MJ.reshape(4 * N, 3, ns))
    return st.J_flat().T @ MJX.reshape(12 * N, ns)


def body_force(system, st, bs: BodyState, Hdot=None):
    """Generalized inertial force of the body motion, -J^T M H_b (n_s,),
    and the node loads -M H_b (N, 4, 3) [N-type loads conjugate to H]."""
    f = -system.mass_times(body_accel(bs, st.H, Hdot))
    return st.adjoint(f), f


def body_tangent(system, st, bs: BodyState, Hdot=None, gp: float = 0.0) -> np.ndarray:
    """d(J^T M H_b)/d eps at fixed strain rate (n_s, n_s): the stiffness
    the body motion adds (st of order 2).  The Coriolis load enters the
    d J^T/d eps part; the strain derivative of H' itself (like that of
    J' eps' in the transient's tangent) is left out.  With ``gp`` [1/s]
    (an iteration matrix's gamma'): plus ``gp`` times :func:`gyroscopic`,
    in the same product (J^T (M x X) J is linear in X)."""
    MHb = system.mass_times(body_accel(bs, st.H, Hdot))
    X = bs.P + (2.0 * gp) * bs.Omega if gp and bs.rotating else bs.P
    return st.hessian_contract(MHb) + _jtmj(system, st, X)


def gyroscopic(system, st, bs: BodyState) -> np.ndarray:
    """G = d(J^T M H_b)/d eps' = 2 J^T (M x Omega) J (n_s, n_s),
    skew-symmetric; zero without rotation."""
    if not bs.rotating:
        return np.zeros((system.ns, system.ns))
    return 2.0 * _jtmj(system, st, bs.Omega)


def quadratic_modes(K, G, M, count):
    """Lowest ``count`` modes of ``M x'' + G x' + K x = 0`` (gyroscopic
    G) through the first-order form ``[[I, 0], [0, M]] z' = [[0, I], [-K,
    -G]] z`` (a singular M gives infinite eigenvalues, dropped).
    Returns (omega (count,) [rad/s], shapes (n, count) real): omega is the
    imaginary part of the eigenvalue of each oscillating pair, and minus
    the growth rate of a non-oscillating unstable one (the sign convention
    of :func:`~strainbeam_ros.beam.modal.solve_modes`); each shape is the
    complex eigenvector turned so that its largest entry is real."""
    import scipy.linalg as sla

    n = K.shape[0]
    I = np.eye(n)
    Z = np.zeros((n, n))
    A = np.block([[Z, I], [-K, -G]])
    B = np.block([[I, Z], [Z, M]])
    lam, vec = sla.eig(A, B)
    ok = np.isfinite(lam)
    lam, vec = lam[ok], vec[:, ok]
    mag = np.abs(lam)
    tiny = 1e-9 * max(float(mag.max()) if mag.size else 1.0, 1.0)
    osc = lam.imag > tiny
    div = (np.abs(lam.imag) <= tiny) & (lam.real > tiny)
    keep = np.flatnonzero(osc | div)
    omega = np.where(osc[keep], lam.imag[keep], -lam.real[keep])
    order = np.argsort(np.abs(omega), kind="stable")[:count]
    omega = omega[order]
    x = vec[:n, keep[order]]
    big = np.abs(x).argmax(axis=0)
    x = x * np.exp(-1j * np.angle(x[big, np.arange(x.shape[1])]))[None, :]
    return omega.real, x.real
